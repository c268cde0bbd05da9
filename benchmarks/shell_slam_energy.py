"""Energy balance of the shell alone through a violent wall contact: the calibrated specimen
of run (ii) (38.1 x 1.0404 mm Al 6061-T6, 302 mm, the measured imperfections, 32 x 17
nodes) crushed in vacuum, undamped, at 1.15 x the measured 3.59 MPa, to 1.8 ms (its walls
slam together at about 1.35 ms with 340 J of kinetic energy).

It prints, at a few times, the external work, the strain, plastic, kinetic and contact
energies and the residual ``W_ext - (U + W_p + K + E_c + W_d)`` (J), for a given step safety
(the fraction of the stable-step estimate ``ShellModel.stable_dt``) and contact penalty
factor, and one JSON line at the end. float64 unless ``--dtype float32`` (x64 is on either
way; the model's arrays take the dtype).

    python benchmarks/shell_slam_energy.py [--safety 0.8] [--contact-stiffness 1] [--dtype float32]

This is a diagnostic, not a product path: in the coupled runs the water slows the slam and
the shell's own integrator closes to 0.04 J (``benchmarks/energy_ledger.py RESULTS.h5``,
column "own").
"""

from __future__ import annotations

import argparse
import copy
import json

import jax
import numpy as np

THICKNESS = 0.0010403990060637415  # m, the calibrated wall of run (ii) with free end rings


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--safety", type=float, default=0.8, help="fraction of the stable step")
    ap.add_argument("--contact-stiffness", type=float, default=1.0, help="penalty factor")
    ap.add_argument("--load", type=float, default=1.15, help="times 3.59 MPa")
    ap.add_argument("--t-end", type=float, default=1.8e-3, help="s")
    ap.add_argument("--dtype", choices=("float32", "float64"), default="float64")
    ap.add_argument("--ends", choices=("free", "rigid"), default="free", help="ends.condition")
    a = ap.parse_args()
    jax.config.update("jax_enable_x64", True)
    from jaximplode.cases import shell_cases as SC
    from jaximplode.config import load_case
    from jaximplode.shell.dynamics import PressureRamp, init_state, simulate

    case = copy.deepcopy(load_case("experiment"))
    case["tube"]["thickness"] = THICKNESS
    # the record of this benchmark (README) is of the end rings free to warp axially, the
    # model of its time; `--ends rigid` for the rigid caps of the default case
    case["ends"]["condition"] = a.ends
    case["solver"]["dtype"] = a.dtype
    m = SC.build_model(case, contact=True, contact_stiffness=a.contact_stiffness)
    load = PressureRamp(p0=float(m.gas_pressure) + a.load * 3.59e6)
    dt = float(m.stable_dt(a.safety))
    n_save = 24
    s0 = init_state(m, load, dt=dt)
    every = int(np.ceil(a.t_end / dt / n_save))
    s, h = simulate(m, s0, load, dt=dt, n_save=n_save, save_every=every)
    h = jax.tree.map(lambda v: np.asarray(v, np.float64), h)
    res = h["Wext"] - (h["U"] + h["Wp"] + h["K"] + h["Ec"] + h["Wd"])
    print(" t (ms)   W_ext      U      W_p        K    E_c   resid  r_min (mm)")
    for i in range(n_save // 2, len(h["t"])):
        print(
            f"{h['t'][i] * 1e3:7.3f} {h['Wext'][i]:7.1f} {h['U'][i]:6.1f} {h['Wp'][i]:8.1f} "
            f"{h['K'][i]:8.2f} {h['Ec'][i]:6.2f} {res[i]:7.2f} {h['r_min'][i] * 1e3:8.3f}"
        )
    out = {
        "safety": a.safety,
        "contact_stiffness": a.contact_stiffness,
        "dtype": a.dtype,
        "dt_s": dt,
        "max_abs_residual_J": float(np.max(np.abs(res))),
        "external_work_J": float(np.max(np.abs(h["Wext"]))),
        "min_gap_over_t": float(m.min_wall_gap(s.x)) / float(np.max(m.thickness)),
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
