"""Exact Riemann solver for the 1D Euler equations with two stiffened-gas materials.

Each side of the initial discontinuity carries its own stiffened-gas equation of state

    p = (gamma - 1) * rho * e - gamma * p_inf,

with ``rho`` the density [kg/m^3], ``e`` the specific internal energy [J/kg], ``p`` the
pressure [Pa] and ``p_inf`` the stiffness constant [Pa] (``p_inf = 0`` is an ideal gas).
The sound speed is ``c = sqrt(gamma * (p + p_inf) / rho)`` [m/s].

The construction follows Toro, *Riemann Solvers and Numerical Methods for Fluid Dynamics*,
chapter 4.  For a stiffened gas the shifted pressure ``P = p + p_inf`` obeys the ideal-gas
isentrope and Hugoniot relations, so the ideal-gas wave curves carry over once every
absolute pressure of side ``K`` is replaced by ``p + p_inf_K`` (pressure *differences*
are unchanged).  The material interface is the contact discontinuity, which moves at the
star velocity ``u_star``; pressure and velocity are continuous across it.

The module is pure numpy and intentionally independent of the JAX solver it verifies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SGState", "star_state", "wave_speeds", "sample", "solution"]


@dataclass
class SGState:
    """Constant state of one stiffened-gas material.

    Attributes:
        rho: density [kg/m^3], > 0.
        u: velocity [m/s].
        p: pressure [Pa]; ``p + p_inf`` must be > 0.
        gamma: ratio of specific heats (stiffened-gas exponent) [-], > 1.
        p_inf: stiffness constant [Pa]; 0 for an ideal gas.
    """

    rho: float
    u: float
    p: float
    gamma: float
    p_inf: float = 0.0

    @property
    def sound_speed(self) -> float:
        """Sound speed ``sqrt(gamma (p + p_inf) / rho)`` [m/s]."""
        return math.sqrt(self.gamma * (self.p + self.p_inf) / self.rho)

    def validate(self) -> None:
        """Raise ``ValueError`` for a non-physical state."""
        if not self.rho > 0.0:
            raise ValueError(f"density must be positive, got {self.rho}")
        if not self.gamma > 1.0:
            raise ValueError(f"gamma must exceed 1, got {self.gamma}")
        if not self.p + self.p_inf > 0.0:
            raise ValueError(f"p + p_inf must be positive, got {self.p + self.p_inf}")


def _wave_function(p: float, s: SGState) -> tuple[float, float]:
    """Toro's pressure function ``f_K(p)`` [m/s] and its derivative [m/(s Pa)] for side ``s``.

    ``p > s.p`` gives a shock (Rankine-Hugoniot curve), otherwise a rarefaction
    (isentrope).  Pressures are shifted by ``s.p_inf``.
    """
    g = s.gamma
    big_p = p + s.p_inf  # shifted star pressure [Pa]
    big_pk = s.p + s.p_inf  # shifted side pressure [Pa]
    if p > s.p:
        a = 2.0 / ((g + 1.0) * s.rho)
        b = (g - 1.0) / (g + 1.0) * big_pk
        root = math.sqrt(a / (big_p + b))
        f = (p - s.p) * root
        df = root * (1.0 - 0.5 * (p - s.p) / (big_p + b))
    else:
        c = s.sound_speed
        ratio = max(big_p, 0.0) / big_pk
        expo = (g - 1.0) / (2.0 * g)
        f = 2.0 * c / (g - 1.0) * (ratio**expo - 1.0)
        df = math.inf if ratio == 0.0 else ratio ** (-(g + 1.0) / (2.0 * g)) / (s.rho * c)
    return f, df


def star_state(
    left: SGState, right: SGState, *, tol: float = 1e-12, max_iter: int = 200
) -> tuple[float, float]:
    """Pressure and velocity in the star region between the two non-linear waves.

    Solves ``f_L(p) + f_R(p) + (u_R - u_L) = 0`` by Newton's method safeguarded with a
    bisection bracket (``f`` is monotone increasing and concave, so the bracket always
    exists unless the data generate vacuum / cavitation).  The initial guess is the
    primitive-variable (PVRS) estimate clipped into the admissible range.

    Args:
        left: state for ``x < x0``.
        right: state for ``x > x0``.
        tol: relative convergence tolerance on the pressure increment.
        max_iter: maximum number of iterations.

    Returns:
        ``(p_star, u_star)`` in [Pa] and [m/s].

    Raises:
        ValueError: for non-physical input or when the data create a vacuum (negative
            shifted pressure would be required in the star region).
        RuntimeError: if the iteration fails to converge.
    """
    left.validate()
    right.validate()
    du = right.u - left.u

    def func(p: float) -> tuple[float, float]:
        fl, dfl = _wave_function(p, left)
        fr, dfr = _wave_function(p, right)
        return fl + fr + du, dfl + dfr

    # Admissible star pressures satisfy p + p_inf_K > 0 on both sides.
    p_min = -min(left.p_inf, right.p_inf)
    f_min, _ = func(p_min)
    if f_min >= 0.0:
        raise ValueError("Riemann data generate a vacuum / cavitation region")

    scale = max(abs(left.p), abs(right.p), left.p_inf, right.p_inf)
    cl, cr = left.sound_speed, right.sound_speed
    p_pvrs = 0.5 * (left.p + right.p) - 0.125 * du * (left.rho + right.rho) * (cl + cr)
    p_lo, p_hi = p_min, max(left.p, right.p, p_pvrs)
    # Expand the upper end of the bracket until f changes sign.
    while func(p_hi)[0] < 0.0:
        p_hi = p_min + 4.0 * (p_hi - p_min)
    p = min(max(p_pvrs, p_min + 1e-6 * (p_hi - p_min)), p_hi)

    for _ in range(max_iter):
        f, df = func(p)
        if f == 0.0:
            break
        if f < 0.0:
            p_lo = p
        else:
            p_hi = p
        p_new = p - f / df if math.isfinite(df) and df > 0.0 else math.nan
        if not (p_lo < p_new < p_hi):
            p_new = 0.5 * (p_lo + p_hi)  # bisection fallback
        converged = abs(p_new - p) <= tol * max(abs(p_new), 1e-14 * scale)
        p = p_new
        if converged:
            break
    else:
        raise RuntimeError("star-state iteration did not converge")

    fl, _ = _wave_function(p, left)
    fr, _ = _wave_function(p, right)
    u = 0.5 * (left.u + right.u) + 0.5 * (fr - fl)
    return p, u


def _star_density(p_star: float, s: SGState) -> float:
    """Density [kg/m^3] behind the wave on side ``s`` (shock or rarefaction)."""
    g = s.gamma
    ratio = (p_star + s.p_inf) / (s.p + s.p_inf)
    if p_star > s.p:
        gm = (g - 1.0) / (g + 1.0)
        return s.rho * (ratio + gm) / (gm * ratio + 1.0)
    return s.rho * ratio ** (1.0 / g)


def _shock_speed(p_star: float, s: SGState, sign: float) -> float:
    """Shock speed [m/s]; ``sign = -1`` for the left wave, ``+1`` for the right wave."""
    g = s.gamma
    ratio = (p_star + s.p_inf) / (s.p + s.p_inf)
    return s.u + sign * s.sound_speed * math.sqrt(
        (g + 1.0) / (2.0 * g) * ratio + (g - 1.0) / (2.0 * g)
    )


def wave_speeds(left: SGState, right: SGState) -> dict:
    """Characteristic speeds [m/s] bounding every wave of the solution.

    Returns a dict with ``"p_star"``, ``"u_star"``, ``"rho_star_left"``, ``"rho_star_right"``,
    ``"left_kind"``/``"right_kind"`` (``"shock"`` or ``"rarefaction"``) and
    ``"left_head"``, ``"left_tail"``, ``"contact"``, ``"right_tail"``, ``"right_head"``.
    For a shock, head and tail coincide with the shock speed.
    """
    p_star, u_star = star_state(left, right)
    out = {
        "p_star": p_star,
        "u_star": u_star,
        "contact": u_star,
        "rho_star_left": _star_density(p_star, left),
        "rho_star_right": _star_density(p_star, right),
    }
    for side, s, sign in (("left", left, -1.0), ("right", right, 1.0)):
        if p_star > s.p:
            speed = _shock_speed(p_star, s, sign)
            out[f"{side}_kind"] = "shock"
            out[f"{side}_head"] = out[f"{side}_tail"] = speed
        else:
            rho_star = out[f"rho_star_{side}"]
            c_star = math.sqrt(s.gamma * (p_star + s.p_inf) / rho_star)
            out[f"{side}_kind"] = "rarefaction"
            out[f"{side}_head"] = s.u + sign * s.sound_speed
            out[f"{side}_tail"] = u_star + sign * c_star
    return out


def sample(left: SGState, right: SGState, xi: np.ndarray) -> dict:
    """Evaluate the self-similar solution at ``xi = (x - x0) / t`` [m/s].

    Args:
        left: state for ``x < x0`` (material 0).
        right: state for ``x > x0`` (material 1).
        xi: similarity variable(s) [m/s], any shape.

    Returns:
        dict of arrays shaped like ``xi``: ``"rho"`` [kg/m^3], ``"u"`` [m/s], ``"p"`` [Pa] and
        ``"material"`` (int, 0 left of the contact, 1 right of it; ``xi == u_star`` is 0).
    """
    xi = np.asarray(xi, dtype=float)
    ws = wave_speeds(left, right)
    p_star, u_star = ws["p_star"], ws["u_star"]

    rho = np.empty_like(xi)
    u = np.empty_like(xi)
    p = np.empty_like(xi)
    on_left = xi <= u_star
    material = np.where(on_left, 0, 1).astype(np.int64)

    for side, s, sign, mask_side in (
        ("left", left, -1.0, on_left),
        ("right", right, 1.0, ~on_left),
    ):
        head, tail = ws[f"{side}_head"], ws[f"{side}_tail"]
        # Distance from the contact measured outward (positive towards the unperturbed state).
        outward = sign * xi
        undisturbed = mask_side & (outward >= sign * head)
        star = mask_side & (outward <= sign * tail)
        fan = mask_side & ~undisturbed & ~star

        rho[undisturbed], u[undisturbed], p[undisturbed] = s.rho, s.u, s.p
        rho[star], u[star], p[star] = ws[f"rho_star_{side}"], u_star, p_star
        if np.any(fan):
            g, c_k = s.gamma, s.sound_speed
            x = xi[fan]
            # Riemann invariant u -/+ 2c/(gamma-1) is constant through the fan, u + sign*c = xi.
            u_fan = 2.0 / (g + 1.0) * (-sign * c_k + 0.5 * (g - 1.0) * s.u + x)
            c_fan = 2.0 / (g + 1.0) * (c_k - sign * 0.5 * (g - 1.0) * (s.u - x))
            ratio = c_fan / c_k
            rho[fan] = s.rho * ratio ** (2.0 / (g - 1.0))
            u[fan] = u_fan
            p[fan] = (s.p + s.p_inf) * ratio ** (2.0 * g / (g - 1.0)) - s.p_inf
    return {"rho": rho, "u": u, "p": p, "material": material}


def solution(left: SGState, right: SGState, x: np.ndarray, x0: float, t: float) -> dict:
    """Exact solution at positions ``x`` [m] and time ``t`` [s] > 0 for a jump at ``x0`` [m].

    Returns the same dict as :func:`sample`.  For ``t == 0`` the initial data are returned.
    """
    x = np.asarray(x, dtype=float)
    if t < 0.0:
        raise ValueError("t must be non-negative")
    if t == 0.0:
        on_left = x <= x0
        return {
            "rho": np.where(on_left, left.rho, right.rho),
            "u": np.where(on_left, left.u, right.u),
            "p": np.where(on_left, left.p, right.p),
            "material": np.where(on_left, 0, 1).astype(np.int64),
        }
    return sample(left, right, (x - x0) / t)
