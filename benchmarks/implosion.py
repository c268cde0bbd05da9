"""Wall time and memory of the coupled ``experiment`` case (JSON under benchmarks/results/).

For each fluid cell size: the per-step cost of the coupled step and of its parts, timed in
isolation on the initial state (median of repeats of jitted 20-step scans, compile time
separately): the fluid's SSP-RK3 step with the embedded body, the shell's sub-steps, and the
whole coupled step (the difference is the coupling: geometry, interface loads, mixing); the
ratio to the plain fluid solver's step on the same grid without a body, measured in the same
run. With ``--full`` (default for the default resolution) it also runs the whole case
(predictor + coupled run) as ``jaximplode run`` does and records its wall time, steps and
peak resident memory.

    python benchmarks/implosion.py [--case experiment] [--cells 0 0.002] [--full-cells 0]
                                   [--t-end S] [--dtype float32] [--out NAME.json]
                                   [--parts-at S]

``--parts-at 0.0025`` times the parts on the run's state 2.5 ms in (the experiment's
collapse onset: the shell plastic, the Newton iterations of its return map active) instead
of its initial, elastic state; ``--full-cells`` with no value skips the whole run::

    python benchmarks/implosion.py --cells 0 --full-cells --parts-at 0.0025

The convergence study's finest resolution (16 cells across the specimen's 38.1 mm), alone in
its own process so that its peak memory is its own::

    python benchmarks/implosion.py --cells 0.00238125 --full-cells 0.00238125 \
        --out implosion_experiment_float32_16cells.json
"""

from __future__ import annotations

import argparse
import copy
import json
import pathlib
import resource
import statistics
import time

import jax
import jax.numpy as jnp


def _rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _time(fn, *args, repeats=5):
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    first = time.perf_counter() - t0
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        ts.append(time.perf_counter() - t0)
    med = statistics.median(ts)
    return med, first - med


def parts(case, dtype, n=20, t_at=0.0):
    """Median seconds per step of the fluid, shell and coupled steps (and compile times), on
    the coupled run's initial state, or with `t_at` > 0 (s) on its state at that time (the
    run advanced there first: on the initial state the shell is still elastic and its
    return map skips the Newton iterations a collapsing shell needs)."""
    import equinox as eqx

    from jaximplode import results as RC
    from jaximplode.cases import implosion_kind as IK
    from jaximplode.coupling.coupled import advance

    pred = IK.predict(case)
    sp = pred.state_at_peak
    cs, st, sens = IK.build_coupled(case, dtype, sp.x, sp.hist, pred.collapse_pressure_absolute)
    advance_s = 0.0
    if t_at > 0:
        t0 = time.perf_counter()
        t_stop = jnp.asarray(t_at, st.fluid.t.dtype)
        while float(st.fluid.t) < float(t_stop) and int(st.fluid.result) == RC.OK:
            st, _ = advance(cs, st, t_stop, sens, 200)
        advance_s = time.perf_counter() - t0
    U, R = st.fluid.U, st.R
    dt = cs.time_step(U, R)[0]
    J, Z = cs.shell_load(U, R, st.w)
    t = jnp.asarray(0.0, U.dtype)

    @eqx.filter_jit
    def fluid_only(cs, U):
        def body(U, _):
            return cs.advance_fluid(U, t, R, R, jnp.zeros_like(R), dt)[0], None

        return jax.lax.scan(body, U, None, length=n)[0]

    @eqx.filter_jit
    def shell_only(cs, s):
        def body(c, _):
            return cs.advance_shell(c[0], J, Z, dt, c[1]), None

        return jax.lax.scan(body, (s, st.x_lo), None, length=n)[0][0]

    @eqx.filter_jit
    def coupled(cs, st):
        def body(s, _):
            return cs.step(s, jnp.asarray(1.0, U.dtype)), None

        return jax.lax.scan(body, st, None, length=n)[0].fluid.U

    @eqx.filter_jit
    def plain(fl, fs):
        def body(s, _):
            return fl.step(s, jnp.asarray(1.0, U.dtype)), None

        return jax.lax.scan(body, fs, None, length=n)[0].U

    tf, cf = _time(fluid_only, cs, U)
    ts, cs_ = _time(shell_only, cs, st.shell)
    tc, cc = _time(coupled, cs, st)
    tp, cp = _time(plain, cs.fluid, cs.fluid.init(U))
    g = cs.fluid.grid
    return {
        "fluid_cells": int(g.shape[0] * g.shape[1]),
        "grid": list(g.shape),
        "shell_nodes": int(cs.shell.n_theta * cs.shell.n_z),
        "shell_substeps": int(cs.n_sub),
        "dt_s": float(dt),
        "s_per_step": {
            "fluid": tf / n,
            "shell": ts / n,
            "coupled": tc / n,
            "coupling": (tc - tf - ts) / n,
            "plain_fluid_no_body": tp / n,
        },
        "compile_s": {"fluid": cf, "shell": cs_, "coupled": cc, "plain_fluid_no_body": cp},
        "ratio_coupled_to_plain_fluid": tc / tp,
        "predictor_wall_s": pred.wall_time,
        "parts_at": {
            "t_s": float(st.fluid.t),
            "steps": int(st.fluid.step),
            "advance_wall_s": advance_s,
            "shell_plastic_work_J": float(st.shell.Wp),
        },
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--case", default="experiment")
    ap.add_argument("--cells", type=float, nargs="*", default=[0.0, 0.002])
    ap.add_argument("--full-cells", type=float, nargs="*", default=[0.0])
    ap.add_argument("--t-end", type=float, default=0.0)
    ap.add_argument(
        "--parts-at",
        type=float,
        default=0.0,
        help="time (s) of the coupled run at which to time the per-step parts (0: its start)",
    )
    ap.add_argument("--dtype", default="float32")
    ap.add_argument("--out", default="", help="JSON file name under benchmarks/results/")
    args = ap.parse_args()
    if args.dtype == "float64":
        jax.config.update("jax_enable_x64", True)
    from jaximplode.cases import implosion_kind as IK
    from jaximplode.cases.registry import KINDS
    from jaximplode.config import resolve_case

    base = resolve_case(KINDS["implosion"], args.case)
    out = {
        "case": args.case,
        "device": str(jax.devices()[0]),
        "dtype": args.dtype,
        "cpu_cores": __import__("os").cpu_count(),
        "runs": [],
    }
    for h in args.cells:
        c = copy.deepcopy(base)
        c["grid"]["cell_size"] = h
        r = {"cell_size_m": IK.cell_size(c)}
        r.update(parts(c, args.dtype, t_at=args.parts_at))
        steps_est = float(c["run"]["t_end"]) / r["dt_s"]
        r["estimated_coupled_run_s"] = steps_est * r["s_per_step"]["coupled"]
        if h in args.full_cells:
            if args.t_end > 0:
                c["run"]["t_end"] = args.t_end
            t0 = time.perf_counter()
            res = IK.run(c, dtype=args.dtype)
            r["full_run"] = {
                "wall_s": time.perf_counter() - t0,
                "t_end_s": float(c["run"]["t_end"]),
                "steps": res.summary["steps"],
                "predictor_s": res.summary["predictor_wall_time_s"],
                "coupled_s": res.summary["coupled_wall_time_s"],
                "status": res.status,
            }
        r["peak_rss_mb"] = _rss_mb()
        out["runs"].append(r)
        print(json.dumps(r), flush=True)
    d = pathlib.Path(__file__).parent / "results"
    d.mkdir(exist_ok=True)
    path = d / (args.out or f"implosion_{args.case}_{args.dtype}.json")
    path.write_text(json.dumps(out, indent=1))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
