"""Positivity: near-vacuum double rarefaction, and water cavitating at its cutoff."""

import numpy as np

from jaximplode.fluid.diagnostics import Sensors
from jaximplode.simulate import advance
from tests.fluid.helpers import built, case, run_to
from tests.reference.exact_riemann import SGState, solution


def test_toro_123_double_rarefaction_stays_positive():
    c = case(
        "sod",
        initial={"material": "gas", "density": 1.0, "pressure": 0.4, "velocity": [2.0]},
        regions=[
            {
                "shape": "box",
                "lo": [0.0],
                "hi": [0.5],
                "material": "gas",
                "density": 1.0,
                "pressure": 0.4,
                "velocity": [-2.0],
            }
        ],
        grid={"cells": 200},
    )
    solver, U0, _, _ = built(c)
    st, hist = run_to(solver, U0, 0.15)
    assert int(st.result) == 0
    q = np.asarray(solver.model.cons_to_prim(st.U))
    assert q[0].min() > 0 and q[2].min() > 0
    x = np.asarray(solver.grid.centres(0))
    ex = solution(SGState(1, -2, 0.4, 1.4), SGState(1, 2, 0.4, 1.4), x, 0.5, 0.15)
    err = np.mean(np.abs(q[0] - ex["rho"]))
    print("Toro 123 L1 density error", err, "min density", q[0].min(), "exact", ex["rho"].min())
    assert err < 0.02


def test_water_pulled_apart_cavitates_at_the_cutoff_without_failing():
    water = {"eos": "mie-gruneisen", "cutoff": 0.0}
    c = case(
        "sod",
        materials={"water": water},
        initial={"material": "water", "density": 1000.0, "pressure": 1e5, "velocity": [20.0]},
        regions=[
            {
                "shape": "box",
                "lo": [0.0],
                "hi": [0.5],
                "material": "water",
                "density": 1000.0,
                "pressure": 1e5,
                "velocity": [-20.0],
            }
        ],
        grid={"cells": 200},
        sensors={"mid": [0.5]},
    )
    solver, U0, sensors, _ = built(c)
    st, hist = run_to(solver, U0, 2e-4, sensors)
    assert int(st.result) == 0
    p = np.asarray(solver.model.cons_to_prim(st.U)[solver.model.i_E])
    # Acoustic estimate p0 - rho c u = 1e5 - 1000*1490*20 < 0: the cutoff must hold it at 0.
    assert p.min() >= 0.0
    assert hist["sensors"][:, 0].min() == 0.0


def test_positivity_fallback_is_needed_and_harmless():
    import dataclasses

    c = case("water-air-shock-tube", grid={"cells": 100})
    solver, U0, _, _ = built(c)
    off = dataclasses.replace(solver, positivity_fallback=False)
    a, _ = run_to(solver, U0, 5e-5)
    b, _ = run_to(off, U0, 5e-5)
    assert int(a.result) == 0 and int(b.result) == 0
    # Where nothing is inadmissible the fallback changes nothing.
    np.testing.assert_allclose(np.asarray(a.U), np.asarray(b.U), rtol=1e-12, atol=1e-9)
    # A wall-bounded air bubble at 5 bar in 1 bar water needs it (trace phase densities).
    from tests.fluid.test_uniform_conservation import _grid, _solver, _state

    s = _solver(_grid("planar", 1))
    U = _state(s, bubble=True)

    sens = Sensors(np.zeros((0, 1)))
    with_fb, _ = advance(s, s.init(U), np.inf, sens, 30)
    s_off = dataclasses.replace(s, positivity_fallback=False)
    without, _ = advance(s_off, s_off.init(U), np.inf, sens, 30)
    assert int(with_fb.result) == 0
    assert int(without.result) != 0
