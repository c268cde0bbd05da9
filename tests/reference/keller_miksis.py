"""Keller-Miksis equation for a spherical gas bubble in a weakly compressible liquid.

The bubble radius ``R(t)`` [m] obeys

    (1 - Rdot/c) R Rddot + 3/2 (1 - Rdot/(3c)) Rdot^2
        = (1 + Rdot/c) (p_B - p_inf) / rho_l + R / (rho_l c) dp_B/dt,

with the liquid density ``rho_l`` [kg/m^3], sound speed ``c`` [m/s], far-field pressure
``p_inf`` [Pa] and the liquid pressure at the bubble wall

    p_B = p_g(R) - 2 sigma / R - 4 mu Rdot / R,    p_g = p_g0 (R0 / R)^(3 kappa),

where ``sigma`` is the surface tension [N/m], ``mu`` the dynamic viscosity [Pa s] and
``kappa`` the polytropic exponent of the gas [-] (``kappa = gamma`` is adiabatic).  The
bubble starts at rest, ``R(0) = R0``, ``Rdot(0) = 0``.  With ``c_l = inf`` the equation
reduces to the (incompressible) Rayleigh-Plesset equation.

Internally the problem is made dimensionless with the length ``R0``, the pressure
``p_inf`` and the time ``R0 sqrt(rho_l / p_inf)`` so that the integration tolerances are
scale-free.  Pure numpy/scipy, independent of the JAX solver it verifies.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

__all__ = ["RAYLEIGH_FACTOR", "rayleigh_collapse_time", "keller_miksis"]

#: Rayleigh collapse time of an empty cavity is RAYLEIGH_FACTOR * R0 * sqrt(rho / dp);
#: RAYLEIGH_FACTOR = sqrt(3/2) * B(5/6, 1/2) / 3 ~= 0.914681.
RAYLEIGH_FACTOR = (
    math.sqrt(1.5) * math.gamma(5.0 / 6.0) * math.gamma(0.5) / (3.0 * math.gamma(4.0 / 3.0))
)


def rayleigh_collapse_time(R0: float, rho_l: float, dp: float) -> float:
    """Rayleigh collapse time [s] of an empty cavity of radius ``R0`` [m].

    ``rho_l`` is the liquid density [kg/m^3] and ``dp`` the driving pressure difference [Pa].
    """
    return RAYLEIGH_FACTOR * R0 * math.sqrt(rho_l / dp)


def keller_miksis(
    R0: float,
    p_g0: float,
    p_inf: float,
    rho_l: float,
    c_l: float,
    kappa: float = 1.4,
    sigma: float = 0.0,
    mu: float = 0.0,
    t_end: float | None = None,
    *,
    t_eval: np.ndarray | None = None,
    rtol: float = 1e-10,
    method: str = "Radau",
) -> dict:
    """Integrate the Keller-Miksis equation from rest.

    Args:
        R0: initial radius [m].
        p_g0: initial gas pressure [Pa].
        p_inf: far-field liquid pressure [Pa], > 0.
        rho_l: liquid density [kg/m^3].
        c_l: liquid sound speed [m/s]; ``math.inf`` gives Rayleigh-Plesset.
        kappa: polytropic exponent of the gas [-].
        sigma: surface tension [N/m].
        mu: liquid dynamic viscosity [Pa s].
        t_end: final time [s]; default ``3 * 0.915 R0 sqrt(rho_l / |p_inf - p_g0|)``.
        t_eval: optional output times [s]; default: the solver's own steps.
        rtol: relative tolerance of the integrator (absolute tolerance is
            ``1e-3 * rtol`` in dimensionless units).
        method: ``solve_ivp`` method ("Radau" or "LSODA").

    Returns:
        dict with ``"t"`` [s], ``"R"`` [m], ``"Rdot"`` [m/s] arrays, ``"t_min"`` [s] and
        ``"R_min"`` [m] of the first minimum of ``R`` (the first ``Rdot = 0`` crossing from
        negative to positive; NaN if none occurs before ``t_end``) and ``"sol"``, a
        callable ``t -> (R, Rdot)`` dense interpolant in SI units.
    """
    if not (R0 > 0.0 and p_inf > 0.0 and rho_l > 0.0 and c_l > 0.0):
        raise ValueError("R0, p_inf, rho_l and c_l must be positive")
    # Scales: length R0, pressure p_inf, velocity sqrt(p_inf/rho_l), time R0/velocity.
    v_ref = math.sqrt(p_inf / rho_l)
    t_ref = R0 / v_ref
    pg = p_g0 / p_inf
    we = sigma / (p_inf * R0)  # inverse Weber number
    re = mu / (rho_l * v_ref * R0)  # inverse Reynolds number
    inv_c = 0.0 if math.isinf(c_l) else v_ref / c_l  # Mach number per unit velocity

    def rhs(_t: float, y: np.ndarray) -> list[float]:
        r, v = y
        p_gas = pg * r ** (-3.0 * kappa)
        p_b = p_gas - 2.0 * we / r - 4.0 * re * v / r
        # dp_B/dt = (part without Rddot) - 4 re Rddot / r
        dpb_part = -3.0 * kappa * p_gas * v / r + 2.0 * we * v / r**2 + 4.0 * re * v**2 / r**2
        lhs = (1.0 - v * inv_c) * r + 4.0 * re * inv_c
        rhs_val = (
            (1.0 + v * inv_c) * (p_b - 1.0)
            + r * inv_c * dpb_part
            - 1.5 * (1.0 - v * inv_c / 3.0) * v**2
        )
        return [v, rhs_val / lhs]

    def first_minimum(_t: float, y: np.ndarray) -> float:
        return y[1]

    first_minimum.direction = 1.0

    if t_end is None:
        dp = abs(p_inf - p_g0) or p_inf
        t_end = 3.0 * 0.915 * R0 * math.sqrt(rho_l / dp)
    tau_end = t_end / t_ref
    tau_eval = None if t_eval is None else np.asarray(t_eval, dtype=float) / t_ref

    res = solve_ivp(
        rhs,
        (0.0, tau_end),
        [1.0, 0.0],
        method=method,
        rtol=rtol,
        atol=1e-3 * rtol,
        t_eval=tau_eval,
        events=first_minimum,
        dense_output=True,
    )
    if not res.success:
        raise RuntimeError(f"Keller-Miksis integration failed: {res.message}")

    t_min = math.nan
    r_min = math.nan
    if res.t_events[0].size:
        tau0 = float(res.t_events[0][0])
        # Refine the event on the dense interpolant (brentq to ~1e-14 relative).
        lo, hi = tau0 * (1.0 - 1e-6), min(tau0 * (1.0 + 1e-6), tau_end)
        vel = lambda s: float(res.sol(s)[1])
        if vel(lo) < 0.0 < vel(hi):
            tau0 = brentq(vel, lo, hi, xtol=1e-15 * tau0, rtol=4.0 * np.finfo(float).eps)
        t_min = tau0 * t_ref
        r_min = float(res.sol(tau0)[0]) * R0

    dense = res.sol

    def sol(t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        y = dense(np.asarray(t, dtype=float) / t_ref)
        return y[0] * R0, y[1] * v_ref

    return {
        "t": res.t * t_ref,
        "R": res.y[0] * R0,
        "Rdot": res.y[1] * v_ref,
        "t_min": t_min,
        "R_min": r_min,
        "sol": sol,
    }
