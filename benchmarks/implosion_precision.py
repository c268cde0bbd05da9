"""float32 against float64 on a coarse coupled collapse (the CI configuration of
tests/coupling/test_collapse_coupled.py): collapse onset, cavitation trough, final sensor
pressure, plastic work, fluid kinetic energy and air volume, with their relative differences
(JSON lines on stdout).

    python benchmarks/implosion_precision.py
"""

from __future__ import annotations

import copy
import json

import jax

SETS = [
    "grid.cell_size=0.0045",
    "mesh.n_theta=16",
    "mesh.n_z=9",
    "setup.confinement_length=0.7",
    "loading.trigger_overpressure=0.05",
    "run.t_end=0.0032",
    "run.snapshots=1",
]


def metrics(dtype):
    jax.config.update("jax_enable_x64", dtype == "float64")
    from jaximplode.cases import implosion_kind as IK
    from jaximplode.cases.registry import KINDS
    from jaximplode.config import apply_overrides, resolve_case

    case = copy.deepcopy(resolve_case(KINDS["implosion"], "experiment"))
    apply_overrides(case, SETS)
    out = IK.run(case, dtype=dtype)
    p = out.sensors["sensor2"][1]
    return {
        "onset_s": float(out.summary["collapse_time"]),
        # the summary's cavitation trough (jaximplode.analysis.pulse_features)
        "trough_Pa": float(out.summary["trough_pressure_sensor2"]),
        "p_end_Pa": float(p[-1]),
        "plastic_end_J": float(out.energy["shell_plastic"][-1]),
        "fluid_kinetic_end_J": float(out.energy["fluid_kinetic"][-1]),
        "air_volume_end_m3": float(out.totals["air_volume"][-1]),
    }


def main():
    res = {d: metrics(d) for d in ("float32", "float64")}
    for d, m in res.items():
        print(json.dumps({"dtype": d, **m}))
    rel = {
        k: abs(res["float32"][k] - res["float64"][k]) / abs(res["float64"][k])
        for k in res["float64"]
    }
    print(json.dumps({"relative_difference": rel}))


if __name__ == "__main__":
    main()
