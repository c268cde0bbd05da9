"""An interface advected at uniform (p, u) keeps p and u uniform (Abgrall's criterion)."""

import numpy as np
import pytest

from jaximplode.fluid.diagnostics import Sensors
from jaximplode.simulate import advance
from tests.fluid.helpers import built, case


@pytest.mark.parametrize(
    "limiter, kapila",
    [("van-leer", True), ("minmod", True), ("mc", True), ("minmod", False), ("van-leer", False)],
)
def test_mg_water_air_interface_keeps_p_u_uniform_over_1000_steps(limiter, kapila):
    c = case(
        "sod",
        grid={"x": {"points": [0.0, 1.0], "cells": [100], "ratios": [1.0]}, "cells": 0},
        materials={
            "water": {"eos": "mie-gruneisen"},
            "air": {"eos": "ideal-gas", "gamma": 1.4},
        },
        initial={"material": "air", "density": 1.2, "pressure": 1e5, "velocity": [100.0]},
        regions=[
            {
                "shape": "box",
                "lo": [0.2],
                "hi": [0.6],
                "material": "water",
                "density": 1000.0,
                "pressure": 1e5,
                "velocity": [100.0],
            }
        ],
        boundaries={"x_lo": "periodic", "x_hi": "periodic"},
        numerics={"cfl": 0.5, "limiter": limiter, "kapila": kapila},
    )
    solver, U0, _, _ = built(c)
    st = solver.init(U0)

    st, _ = advance(
        solver,
        st,
        np.inf,
        Sensors(np.zeros((0, 1))),
        1000,
    )
    assert int(st.step) == 1000 and int(st.result) == 0
    q = np.asarray(solver.model.cons_to_prim(st.U))
    p, u = q[solver.model.i_E], q[solver.model.i_mom]
    a = q[solver.model.i_alpha]
    assert a.max() > 0.99 and a.min() < 0.01  # the interface is still there
    assert not np.allclose(a, np.asarray(solver.model.cons_to_prim(U0))[solver.model.i_alpha])
    print("max |dp|/p", np.max(np.abs(p / 1e5 - 1)), "max |du|/u", np.max(np.abs(u / 100 - 1)))
    assert np.max(np.abs(p / 1e5 - 1)) < 1e-6
    assert np.max(np.abs(u / 100.0 - 1)) < 1e-6
