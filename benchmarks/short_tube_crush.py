"""The `Al_150_2` shell alone crushed in vacuum (the set-up of
tests/shell/test_collapse.py::test_plastic_short_tube_collapse_closes_its_energy_balance):
its length, the caps' axial speed and the section's lobe count over time, for a chosen mesh
and cap mass. It shows how much of a short tube's shortening is the shell's own response
to the caps' dead load, and whether the final lobe count is mesh-converged. JSON lines on
stdout (float64, or ``--dtype float32``).

    python benchmarks/short_tube_crush.py [--mesh 32 17] [--cap-mass 0] [--load 1.1]
        [--t-end 2.2e-4] [--ends free|rigid] [--rows] [--dtype float32]

Each line also gives the energy residual (external work against strain + plastic +
kinetic + contact energy, J) and the wall's self-crossings
(:func:`jaximplode.shell.enclosure.wall_crossings`).
"""

from __future__ import annotations

import argparse
import json

import jax
import numpy as np


def main(argv=None):
    """Run the crush of the command line `argv`; print and return its rows (dicts)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mesh", type=int, nargs=2, default=[32, 17], help="n_theta n_z")
    ap.add_argument("--cap-mass", type=float, default=0.0, help="kg per cap")
    ap.add_argument("--load", type=float, default=1.1, help="times the 25 MPa collapse")
    ap.add_argument("--t-end", type=float, default=2.2e-4, help="s")
    ap.add_argument("--ends", default="free", choices=["free", "rigid"], help="ends.condition")
    ap.add_argument("--rows", action="store_true", help="the between-rows contact as well")
    ap.add_argument("--dtype", default="float64", choices=["float32", "float64"])
    args = ap.parse_args(argv)
    if args.dtype == "float64":
        jax.config.update("jax_enable_x64", True)
    from jaximplode.cases import implosion_kind as IK
    from jaximplode.cases import shell_cases as SC
    from jaximplode.config import load_case
    from jaximplode.shell import PressureRamp, init_state, lobe_count, simulate
    from jaximplode.shell.enclosure import wall_crossings

    case = load_case("Al_150_2")
    IK.validate(case)
    case["solver"]["dtype"] = args.dtype
    case["mesh"]["n_theta"], case["mesh"]["n_z"] = args.mesh
    case["ends"]["cap_mass"] = args.cap_mass
    case["ends"]["condition"] = args.ends
    m = SC.build_model(case, contact=True, contact_rows=args.rows)
    load = PressureRamp(p0=float(m.gas_pressure) + args.load * 25e6)
    dt = float(m.stable_dt(0.8))
    s = init_state(m, load, dt=dt)
    L0 = float(np.mean(s.x[:, -1, 2]) - np.mean(s.x[:, 0, 2]))
    every, n_save = int(np.ceil(2e-5 / dt / 10)), 10
    rows = []
    while float(s.t) < args.t_end:
        s, h = simulate(m, s, load, dt=dt, n_save=n_save, save_every=every)
        row = {
            "t_s": float(s.t),
            "length_ratio": (float(np.mean(s.x[:, -1, 2]) - np.mean(s.x[:, 0, 2]))) / L0,
            "cap_speed_m_s": float(np.mean(s.v[:, -1, 2])),
            "lobes": int(lobe_count(m, s.x)),
            "r_min_m": float(h["r_min"][-1]),
            "plastic_work_J": float(h["Wp"][-1]),
            "external_work_J": float(h["Wext"][-1]),
            "energy_residual_J": float(
                h["Wext"][-1] - (h["U"][-1] + h["Wp"][-1] + h["K"][-1] + h["Ec"][-1] + h["Wd"][-1])
            ),
            "wall_crossings": wall_crossings(np.asarray(s.x)),
            "ends": args.ends,
            "rows": args.rows,
            "mesh": args.mesh,
            "cap_mass_kg": args.cap_mass,
            "dtype": args.dtype,
        }
        print(json.dumps(row), flush=True)
        rows.append(row)
    return rows


if __name__ == "__main__":
    main()
