"""Spherical air-bubble collapse against a Keller–Miksis solution."""

import numpy as np
import pytest

from tests.fluid.helpers import built, case, run_to
from tests.reference.keller_miksis import keller_miksis


@pytest.mark.slow  # 29 s; slow to keep CI in time
def test_bubble_minimum_radius_time_matches_keller_miksis():
    # The built-in case: 10 um cells over 0-2 mm, progressive to 40 mm, Kapila's model,
    # van Leer. Measured (float64): t_min 92.76 us vs 93.01 us (-0.3 %). Allaire's model (no
    # K term) stalls at R ~ 0.87 R0: the gas in mixture cells is not compressed along its own
    # isentrope. R is the radius of the gas volume sum(alpha_air dV); the diffused interface
    # cannot resolve R_min (~60 um, 6 cells), so only the time of the minimum is compared.
    c = case("bubble-collapse")
    assert c["numerics"]["kapila"] is True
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
