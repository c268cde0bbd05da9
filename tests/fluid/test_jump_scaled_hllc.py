"""``JumpScaledHLLC`` (mode (a)'s Riemann solver): the same fluxes as HLLC where the jump is
acoustic, and the same shocks, contacts and rarefactions against the exact Riemann solution
(tests/reference/exact_riemann.py). Its point, the lobe added mass at a low Helmholtz
number, is tested in tests/coupling/test_embedded_polar.py (slow)."""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode.fluid.riemann import HLLC, JumpScaledHLLC
from tests.fluid.helpers import built, case, run_to
from tests.reference.exact_riemann import SGState, solution, star_state

WATER = {"eos": "stiffened-gas", "gamma": 4.4, "p_inf": 6.0e8, "rho_ref": 1000.0}


def _water_pair(p_l, u_l, p_r, u_r):
    """Primitive face states ``(rho, u, p)`` of water (stiffened gas) on a 1D model."""
    model = _water_case(400)[0].model
    return model, jnp.array([[1000.0], [u_l], [p_l]]), jnp.array([[1000.0], [u_r], [p_r]])


def test_acoustic_jump_keeps_the_hllc_flux_and_a_pure_velocity_jump_is_removed():
    model0, qL, _ = _water_pair(1.0e6, 0.0, 1.0e6, 0.0)
    Z = float(model0.density(qL)[0] * model0.sound_speed_prim(qL)[0])
    # a right-running simple wave: p_L - p_R = Z (u_L - u_R) (a little more: z = 1)
    model, qL, qR = _water_pair(1.0e6 + 1.001 * Z * 0.5, 0.5, 1.0e6, 0.0)
    F0, u0 = HLLC()(model, qL, qR, 0)
    F1, u1 = JumpScaledHLLC()(model, qL, qR, 0)
    np.testing.assert_array_equal(np.asarray(F1), np.asarray(F0))
    # a velocity jump with no pressure jump: HLLC of the mean velocity on both sides
    model, qL, qR = _water_pair(1.0e6, 0.3, 1.0e6, -0.1)
    F1, _ = JumpScaledHLLC()(model, qL, qR, 0)
    mean = lambda q: q.at[1].set(0.1)
    F2, _ = HLLC()(model, mean(qL), mean(qR), 0)
    np.testing.assert_allclose(np.asarray(F1), np.asarray(F2), rtol=1e-14)
    with pytest.raises(ValueError, match="sensor"):
        JumpScaledHLLC(sensor="other")


def _water_case(n, length=1.0, pressure=1.0e5, regions=None):
    """Water (stiffened gas) at rest at `pressure` (Pa) in `n` cells over `length` (m), by
    default with the 100 MPa | 0.1 MPa shock tube's high-pressure left half."""
    if regions is None:
        regions = [
            {
                "shape": "box",
                "lo": [0.0],
                "hi": [0.5],
                "material": "water",
                "density": 1050.0,
                "pressure": 1.0e8,
                "velocity": [0.0],
            }
        ]
    c = case(
        "water-air-shock-tube",
        grid={"x": {"points": [0.0, length], "cells": [n], "ratios": [1.0]}},
        materials={"water": dict(WATER)},
        initial={"material": "water", "density": 1000.0, "pressure": pressure, "velocity": [0.0]},
        regions=regions,
        sensors={},
    )
    return built(c)[:2]


def _water_shock_tube(riemann, n=400):
    solver, U0 = _water_case(n)
    solver = eqx.tree_at(lambda s: s.riemann, solver, riemann)
    t1 = 100e-6
    st, _ = run_to(solver, U0, t1)
    q = np.asarray(solver.model.cons_to_prim(st.U))
    x = np.asarray(solver.grid.centres(0))
    left, right = SGState(1050.0, 0.0, 1.0e8, 4.4, 6.0e8), SGState(1000.0, 0.0, 1.0e5, 4.4, 6.0e8)
    ex = solution(left, right, x, 0.5, t1)
    p_star, _ = star_state(left, right)
    return q, ex, p_star


def test_water_hammer_shock_tube_against_the_exact_solution():
    """100 MPa | 0.1 MPa water, 400 cells: a 50 MPa shock (flow Mach number 0.02) and a
    rarefaction, with HLLC and with the jump-scaled HLLC (measured L1 of p: 8.2e-3 and 7.8e-3
    of p*)."""
    l1 = {}
    for name, riemann in (("hllc", HLLC()), ("jump-scaled", JumpScaledHLLC())):
        q, ex, p_star = _water_shock_tube(riemann)
        p = q[2]
        l1[name] = np.mean(np.abs(p - ex["p"])) / p_star
        over = (np.max(p) - 1.0e8) / (1.0e8 - p_star)
        star = np.abs(ex["p"] - p_star) < 1e-6 * p_star
        plateau = np.max(np.abs(p[star][10:-10] / p_star - 1))  # 10 cells off the waves
        print(f"\n{name}: L1(p)/p* = {l1[name]:.2e}, overshoot {over:.1e}, plateau {plateau:.1e}")
        assert over < 1e-3
        assert plateau < 0.02
    assert l1["hllc"] < 0.012
    assert l1["jump-scaled"] < 1.1 * l1["hllc"]


def test_a_velocity_checkerboard_is_neutral_with_the_acoustic_sensor_and_never_grows():
    """The sensor's known cost: a grid-scale checkerboard of the normal velocity on a uniform
    pressure has ``dp = 0`` at every face, so ``z = 0`` and no velocity-jump dissipation acts
    on it (the velocity part of Li & Gu's checkerboard analysis of low-Mach Roe fixes): away
    from the walls it keeps its amplitude, where plain HLLC removes it in a few steps. It is
    damped only as the walls' reflections reach it. What must hold for both: the water's
    kinetic energy never grows. 64 cells of water at 1 MPa in a closed 64 mm box, a 1 cm/s
    checkerboard; amplitudes over the middle 32 cells."""
    n = 64
    solver, U0 = _water_case(n, length=0.064, pressure=1.0e6, regions=[])
    m = solver.model
    sgn = (-1.0) ** np.arange(n)
    U0 = m.prim_to_cons(m.cons_to_prim(U0).at[m.i_mom].set(0.01 * sgn))
    mid = slice(n // 4, 3 * n // 4)
    ke0 = n * 0.5 * 1000.0 * 0.01**2  # the sum of the cells' 0.5 rho u^2 at the start
    amp, ke = {}, {}
    for name, riemann in (("hllc", HLLC()), ("acoustic", JumpScaledHLLC())):
        s = eqx.tree_at(lambda s: s.riemann, solver, riemann)
        for t1 in (2e-6, 1e-4):  # about 5 and 260 steps; the box's acoustic transit is 43 us
            st, _ = run_to(s, U0, t1)
            q = np.asarray(m.cons_to_prim(st.U))
            amp[name, t1] = abs(np.mean(q[m.i_mom][mid] * sgn[mid])) / 0.01
            ke[name, t1] = float(np.sum(0.5 * q[0] * q[m.i_mom] ** 2))
        print(
            f"\n{name}: checkerboard amplitude {amp[name, 2e-6]:.4f} at 2 us, "
            f"{amp[name, 1e-4]:.2e} at 100 us; kinetic energy / initial "
            f"{ke[name, 2e-6] / ke0:.4f}, {ke[name, 1e-4] / ke0:.2e}"
        )
    for k, v in ke.items():
        assert v <= ke0 * (1 + 1e-9), k
    assert amp["hllc", 2e-6] < 0.1
    assert amp["acoustic", 2e-6] > 0.99
