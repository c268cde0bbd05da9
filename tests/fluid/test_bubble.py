"""Spherical air-bubble collapse against a Keller–Miksis solution."""

import numpy as np
import pytest

from tests.fluid.helpers import built, case, run_to
from tests.reference.keller_miksis import keller_miksis


@pytest.mark.xfail(
    strict=True,
    reason="target missed: measured t_min = 101 us vs Keller-Miksis 93.0 us (+8.6 %) with "
    "Kapila's model at 25 um cells (Allaire's model: the bubble stalls at R = 0.87 R0)",
)
def test_bubble_minimum_radius_time_matches_keller_miksis():
    c = case(
        "bubble-collapse",
        grid={"r": {"points": [0.0, 2.0e-3, 20.0e-3], "cells": [80, 60], "ratios": [1.0, 1.04]}},
        run={"t_end": 110e-6},
        numerics={"kapila": True},
    )
    solver, U0, sensors, _ = built(c)
    st, hist = run_to(solver, U0, 110e-6, sensors, block=500)
    assert int(st.result) == 0
    t = hist["t"]
    vol_air = hist["volume"][:, 1]
    R = (3 * vol_air / (4 * np.pi)) ** (1 / 3)
    i = int(np.argmin(R))
    km = keller_miksis(1e-3, 1e3, 1e5, 1000.0, 1490.0)
    print("t_min sim", t[i], "KM", km["t_min"], "R_min sim", R[i], "KM", km["R_min"])
    assert abs(t[i] / km["t_min"] - 1) < 0.03
