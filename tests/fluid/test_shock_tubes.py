"""Shock tubes against the exact Riemann solution (tests/reference/exact_riemann.py)."""

import numpy as np
import pytest

from tests.fluid.helpers import built, case, run_to
from tests.reference.exact_riemann import SGState, solution, star_state


def _sod_l1(n):
    solver, U0, _, opts = built(case("sod", grid={"cells": n}))
    st, _ = run_to(solver, U0, 0.2)
    x = np.asarray(solver.grid.centres(0))
    ex = solution(SGState(1, 0, 1, 1.4), SGState(0.125, 0, 0.1, 1.4), x, 0.5, 0.2)
    rho = np.asarray(solver.model.density(solver.model.cons_to_prim(st.U)))
    return np.mean(np.abs(rho - ex["rho"]))


def test_sod_l1_density_converges_at_first_order_rate():
    """Second-order MUSCL on a flow with a shock and a contact: L1 error ~ h^(2/3..1)."""
    ns = [100, 200, 400]
    err = [_sod_l1(n) for n in ns]
    slope = -np.polyfit(np.log(ns), np.log(err), 1)[0]
    print("Sod L1 errors", err, "observed order", slope)
    assert err[0] > err[1] > err[2]
    assert 0.65 <= slope <= 1.2
    assert err[-1] < 2.5e-3


@pytest.mark.parametrize("kapila", [True, False])
def test_water_air_contact_pressure_velocity_and_no_oscillation(kapila):
    left = SGState(1000.0, 0.0, 1e9, 4.4, 6e8)
    right = SGState(50.0, 0.0, 1e5, 1.4, 0.0)
    p_star, u_star = star_state(left, right)
    solver, U0, _, _ = built(
        case("water-air-shock-tube", grid={"cells": 400}, numerics={"kapila": kapila})
    )
    st, _ = run_to(solver, U0, 240e-6)
    m = solver.model
    q = np.asarray(m.cons_to_prim(st.U))
    x = np.asarray(solver.grid.centres(0))
    alpha_w = q[m.i_alpha]
    i = int(np.argmin(np.abs(alpha_w - 0.5)))
    p, u = q[m.i_E], q[m.i_mom]
    print("contact at x =", x[i], "p/p* =", p[i] / p_star, "u/u* =", u[i] / u_star)
    assert abs(p[i] / p_star - 1) < 0.02
    assert abs(u[i] / u_star - 1) < 0.02
    # No oscillation: across the smeared interface (0.05 < alpha < 0.95, plus 3 cells each
    # side) p and u stay within 2 % of the star state.
    mix = np.where((alpha_w > 0.05) & (alpha_w < 0.95))[0]
    sl = slice(mix[0] - 3, mix[-1] + 4)
    assert np.max(np.abs(p[sl] / p_star - 1)) < 0.02
    assert np.max(np.abs(u[sl] / u_star - 1)) < 0.02
    ex = solution(left, right, x, 0.7, 240e-6)
    rho = np.asarray(m.density(q))
    assert np.mean(np.abs(rho - ex["rho"])) < 15.0
