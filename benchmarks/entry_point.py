"""The coupled step's compile time and per-step time before and after the single entry point.

One run times the same coarse coupled case on two trees of the code, each in its own
subprocess (``PYTHONPATH=ROOT``): this checkout and a ``git worktree`` of the revision
before ``Params`` and :func:`jaximplode.simulate` came in (``--before``, default the parent
of the commit that added ``jaximplode/params.py``). Both build the solver the way their tree
does (``cases.implosion_kind.build_coupled``) from the same case, the shell at its reference
shape and at rest in water at ``--p-hold`` (no predictor, so only the coupled step is
timed), and time ``--steps`` coupled steps of ``coupling.coupled.block`` (a ``lax.scan`` of
the step and its reductions) as one jitted call: XLA's compile apart (``lower().compile()``),
then the median of ``--repeats`` calls, per step. This tree also times the same steps through
the public entry point, :func:`jaximplode.simulate` of a ``CoupledSystem`` (the built
solver) and of an ``ImplosionSystem`` (the solver built from ``Params`` inside the trace).
The JSON (under ``benchmarks/results/``) holds the device, dtype, sizes, every timing and
the after/before ratios.

    python benchmarks/entry_point.py [--case free-field] [--set KEY=VALUE ...]
                                     [--steps 20] [--repeats 5] [--dtype float32]
                                     [--before REV] [--out NAME.json]
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
COARSE = (
    "grid.cell_size=0.0045",
    "mesh.n_theta=16",
    "mesh.n_z=9",
    "setup.domain_radius=0.15",
    "setup.domain_half_length=0.3",
    "grid.ratio=1.08",
    "shell_contact.enabled=false",
)


def _timed(fn, args, repeats):
    """``(compile s, median s per call)`` of ``jax.jit(fn)`` on the array pytree `args`."""
    import jax

    t0 = time.perf_counter()
    compiled = jax.jit(fn).lower(args).compile()
    compile_s = time.perf_counter() - t0
    jax.block_until_ready(compiled(args))  # the first call's allocations, not timed
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(compiled(args))
        ts.append(time.perf_counter() - t0)
    return compile_s, statistics.median(ts)


def worker(args) -> dict:
    """The timings of the tree on ``sys.path`` (run in a subprocess)."""
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    if args.dtype == "float64":
        jax.config.update("jax_enable_x64", True)
    from jaximplode.cases import implosion_kind as IK
    from jaximplode.cases import shell_cases as SC
    from jaximplode.config import apply_overrides, load_case
    from jaximplode.coupling.coupled import block
    from jaximplode.shell.dynamics import PressureRamp, init_state

    case = load_case(args.case)
    apply_overrides(case, [*COARSE, *args.set, f"solver.dtype={args.dtype}"])
    IK.validate(case)
    model = SC.build_model(case, contact=False)
    hist0 = init_state(model, PressureRamp(0.0), dt=1e-7).hist
    cs, st, sensors = IK.build_coupled(case, args.dtype, model.X, hist0, args.p_hold)
    t1 = jnp.asarray(1.0, st.fluid.t.dtype)  # far beyond the steps: each a full CFL step
    n = args.steps
    dyn, static = eqx.partition((cs, st), eqx.is_array)

    def run_block(d):
        c, s = eqx.combine(d, static)
        return block(c, sensors, t1, n)(s)

    import jaximplode

    out = {"version": "before" if args.before_tree else "after", "package": jaximplode.__file__}
    c_s, run_s = _timed(run_block, dyn, args.repeats)
    out["block"] = {"compile_s": c_s, "step_s": run_s / n}
    if not args.before_tree:
        from jaximplode import DirectAdjoint, Discretisation, Params, SaveAt, simulate
        from jaximplode.integrate import CoupledSystem, ImplosionSystem

        def run_simulate(d):
            c, s = eqx.combine(d, static)
            sol = simulate(
                CoupledSystem(c, sensors),
                s,
                t1=t1,
                saveat=SaveAt(steps=1),
                adjoint=DirectAdjoint(),
                max_steps=n,
            )
            return sol.state, sol.history

        c_s, run_s = _timed(run_simulate, dyn, args.repeats)
        out["simulate_coupled_system"] = {"compile_s": c_s, "step_s": run_s / n}
        disc = Discretisation.from_case(case, args.dtype).with_substeps(cs.n_sub)
        params = Params.from_case(case).astype(args.dtype)
        p_hold = jnp.asarray(args.p_hold, st.fluid.t.dtype)

        def run_params(p):
            system = ImplosionSystem(disc, model.X, hist0, p_hold)
            sol = simulate(
                system,
                system.init(p),
                p,
                t1=t1,
                saveat=SaveAt(steps=1),
                adjoint=DirectAdjoint(),
                max_steps=n,
            )
            return sol.state, sol.history

        c_s, run_s = _timed(run_params, params, args.repeats)
        out["simulate_implosion_system"] = {"compile_s": c_s, "step_s": run_s / n}
    out["n_cells"] = int(st.fluid.U[0].size)
    out["fluid_shape"] = list(st.fluid.U.shape[1:])
    out["shell_nodes"] = list(st.shell.x.shape[:2])
    out["n_sub"] = int(cs.n_sub)
    out["device"] = str(jax.devices()[0])
    return out


def _run_tree(tree: pathlib.Path, argv, before: bool) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree), "JAXIMPLODE_CACHE_DIR": "off"}
    with tempfile.NamedTemporaryFile(suffix=".json") as f:
        cmd = [sys.executable, __file__, "--worker", f.name, *argv]
        if before:
            cmd.append("--before-tree")
        # the tree's own package first: the subprocess runs from the tree's root
        subprocess.run(cmd, env=env, cwd=tree, check=True)
        return json.loads(pathlib.Path(f.name).read_text())


def _before_rev(rev):
    if rev:
        return rev
    added = subprocess.run(
        ["git", "log", "--format=%H", "--diff-filter=A", "--", "jaximplode/params.py"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    return added[-1] + "~1"


def _sha(rev):
    return subprocess.run(
        ["git", "rev-parse", rev], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.strip()


def _in_worktree(sha, argv, before):
    """:func:`_run_tree` on a detached ``git worktree`` of `sha`, removed afterwards."""
    with tempfile.TemporaryDirectory() as tmp:
        tree = pathlib.Path(tmp) / sha[:12]
        subprocess.run(["git", "worktree", "add", "--detach", str(tree), sha], cwd=ROOT, check=True)
        try:
            return _run_tree(tree, argv, before)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="free-field")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE")
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--dtype", default="float32", choices=("float32", "float64"))
    ap.add_argument("--p-hold", type=float, default=2.0e6, help="Pa, the water at rest")
    ap.add_argument("--before", default=None, help="revision (default: before Params)")
    ap.add_argument("--after", default=None, help="revision (default: this checkout)")
    ap.add_argument("--out", default=None)
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--before-tree", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        result = worker(args)
        pathlib.Path(args.worker).write_text(json.dumps(result))
        return
    shared = [
        f"--case={args.case}",
        f"--steps={args.steps}",
        f"--repeats={args.repeats}",
        f"--dtype={args.dtype}",
        f"--p-hold={args.p_hold}",
    ]
    if args.set:
        shared += ["--set", *args.set]
    rev = _before_rev(args.before)
    sha = _sha(rev)
    t_all = time.perf_counter()
    before = _in_worktree(sha, shared, before=True)
    after = _run_tree(ROOT, shared, False) if args.after is None else None
    if after is None:
        after = _in_worktree(_sha(args.after), shared, before=False)
    b, a = before["block"], after["block"]
    out = {
        "case": args.case,
        "overrides": [*COARSE, *args.set],
        "dtype": args.dtype,
        "steps": args.steps,
        "repeats": args.repeats,
        "device": after["device"],
        "sizes": {k: after[k] for k in ("n_cells", "fluid_shape", "shell_nodes", "n_sub")},
        "before_rev": sha,
        "after_rev": "working tree" if args.after is None else _sha(args.after),
        "before": before,
        "after": after,
        "ratio_after_over_before": {
            "compile": a["compile_s"] / b["compile_s"],
            "step": a["step_s"] / b["step_s"],
            "simulate_step": after["simulate_coupled_system"]["step_s"] / b["step_s"],
            "params_step": after["simulate_implosion_system"]["step_s"] / b["step_s"],
        },
        "wall_s": time.perf_counter() - t_all,
    }
    path = ROOT / "benchmarks" / "results" / (args.out or f"entry_point_{args.dtype}.json")
    from jaximplode.io import atomic_write_text

    print(atomic_write_text(path, json.dumps(out, indent=2)).read_text())


if __name__ == "__main__":
    main()
