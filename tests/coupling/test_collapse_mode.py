"""The collapse mode of a short tube, coupled: ``Ti_150_2`` (25.4 x 1 mm Ti-6Al-4V, L/D = 2,
in its 150 mm confinement) collapses in three lobes, against the specimen's two
(``test_collapse_coupled.py``).

Ti_150_2 is the parametric study's L/D = 2 tube whose collapse elastic buckling governs:
the predictor's 54.2 MPa on the default mesh (54.5 MPa on this test's) is within 3.3 % of
von Mises' 56.0 MPa for n = 3, and below hoop yield's 83 MPa. So its mode is a property of
the tube and not of the mesh. The Al L/D = 2 tubes are yield-governed and wrinkle at the
mesh's scale first (``docs/method/coupling.md``, "Short tubes: shortening and lobe count");
they are not checked here.

The coupled run starts from the predictor's pre-collapse state; what it checks is that the
dynamic collapse, with the water's added mass on every lobe mode, keeps the mode: the
mid-section's dominant wave number at the onset (``summary["lobes_collapse"]``, 10 % of R
inward) and after the walls meet (``lobes``).
"""

import numpy as np
import pytest

from jaximplode.cases import implosion_kind as IK
from jaximplode.shell.buckling import von_mises_minimum

from .helpers import implosion_case

SETS = (
    "grid.cell_size=0.003175",  # 8 cells across the 25.4 mm diameter
    "mesh.n_theta=24",  # 8 nodes per wave of n = 3
    "mesh.n_z=9",
    "setup.confinement_length=0.4",
    "loading.trigger_overpressure=0.05",
    "run.t_end=0.0005",
    "run.snapshots=1",
)


@pytest.mark.slow
def test_short_tube_collapses_in_three_lobes():
    """``-m slow``: 64 s alone from a cold cache, but the CI suite on two cores came to
    20 min 11 s with it (limit 20 min)."""
    case = implosion_case("Ti_150_2", *SETS)
    out = IK.run(case, dtype="float64")
    s = out.summary
    R, t, L, _ = IK.shell_geometry(case)
    p_vm, n_vm = von_mises_minimum(114e9, 0.33, R, t, L)  # Ti-6Al-4V, CASES.md
    r_min = float(np.min(out.totals["r_min"]))
    print(
        f"\nTi_150_2: predictor {s['collapse_pressure'] / 1e6:.2f} MPa, "
        f"n = {s['lobes_predictor']} (von Mises {p_vm / 1e6:.2f} MPa, n = {n_vm}); "
        f"onset {s.get('collapse_time', -1) * 1e3:.3f} ms in {s['lobes_collapse']} lobes; "
        f"final {s['lobes']} lobes, r_min/R {r_min / R:.3f}"
    )
    assert out.status == "done"
    assert n_vm == 3 and s["lobes_predictor"] == 3
    assert "collapse_time" in s
    assert s["lobes_collapse"] == 3
    assert r_min < 0.2 * R  # the walls have met
    assert s["lobes"] == 3
