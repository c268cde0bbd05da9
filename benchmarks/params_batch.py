"""The eight parametric configurations as one batch, against eight sequential runs.

CASES.md section 4's eight configurations (two materials, two confinement diameters, two
L/D) share one discretisation (Al_150_5's counts at ``--cell-size``, the shell on
``--mesh``), so their :class:`jaximplode.Params` stack into one ``jax.vmap``ped coupled run of
``--steps`` steps from the reference shell in water at rest at 2 MPa. Timed in the same
process: the batched run (compile apart, median of ``--repeats``) and the eight runs one
after another through one compiled single-member function (compile apart, the median of
``--repeats`` of the whole sequence); the ratio is sequential over batched. Also the
single-member coupled step's compile time and per-step time. JSON with the device, dtype
and sizes under benchmarks/results/.

    python benchmarks/params_batch.py [--cell-size 0.003] [--mesh 24 9] [--steps 50]
                                      [--dtype float32] [--repeats 3] [--out NAME.json]
"""

from __future__ import annotations

import argparse
import json
import pathlib
import resource
import time

import equinox as eqx
import jax
import jax.numpy as jnp
from implosion import _time  # benchmarks/implosion.py: median of repeats, compile apart

CONFIGS = [f"{m}_{d}_{ld}" for m in ("Al", "Ti") for d in (150, 250) for ld in (2, 5)]


def _setup(cell, mesh, dtype):
    from jaximplode import Discretisation, Params, shell_model
    from jaximplode.cases.implosion_kind import validate
    from jaximplode.cases.registry import KINDS
    from jaximplode.config import apply_overrides, resolve_case
    from jaximplode.shell.dynamics import PressureRamp, init_state

    cases = []
    for n in CONFIGS:
        c = resolve_case(KINDS["implosion"], n)
        apply_overrides(
            c,
            [
                f"grid.cell_size={cell}",
                f"mesh.n_theta={mesh[0]}",
                f"mesh.n_z={mesh[1]}",
                "shell_contact.enabled=false",
                f"solver.dtype={dtype}",
            ],
        )
        validate(c)
        cases.append(c)
    disc = Discretisation.from_case(cases[3]).with_substeps(4)
    ps = [Params.from_case(c).astype(dtype) for c in cases]
    batch = jax.tree.map(lambda *a: jnp.stack(a), *ps)
    hist0 = init_state(shell_model(ps[0], disc), PressureRamp(0.0), dt=1e-7).hist
    return ps, batch, disc, hist0


def _run(disc, hist0, n_steps):
    from jaximplode import coupled_solver, shell_model
    from jaximplode.coupling.coupled import block

    def run(p):
        cs, st, sensors = coupled_solver(p, disc, shell_model(p, disc).X, hist0, 2.0e6)
        st, h = block(cs, sensors, jnp.asarray(1.0, st.fluid.t.dtype), n_steps)(st)
        return h["sensors"], h["t"]

    return run


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cell-size", type=float, default=0.003)
    ap.add_argument("--mesh", type=int, nargs=2, default=(24, 9))
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--dtype", default="float32", choices=("float32", "float64"))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default="params_batch.json")
    a = ap.parse_args(argv)
    if a.dtype == "float64":
        jax.config.update("jax_enable_x64", True)
    ps, batch, disc, hist0 = _setup(a.cell_size, a.mesh, a.dtype)
    run = _run(disc, hist0, a.steps)
    batched = eqx.filter_jit(jax.vmap(run))
    single = eqx.filter_jit(run)
    t_batch, c_batch = _time(batched, batch, repeats=a.repeats)
    t0 = time.perf_counter()
    jax.block_until_ready(single(ps[0]))
    c_single = time.perf_counter() - t0

    def sequence():
        return [single(p) for p in ps]

    t_seq, _ = _time(sequence, repeats=a.repeats)
    t_one, _ = _time(single, ps[0], repeats=a.repeats)
    out = {
        "device": str(jax.devices()[0]),
        "dtype": a.dtype,
        "configs": CONFIGS,
        "fluid_cells": list(disc.n_cells),
        "shell_nodes": [disc.n_theta, disc.n_z],
        "shell_substeps": disc.shell_substeps,
        "steps": a.steps,
        "repeats": a.repeats,
        "batched_s": t_batch,
        "batched_compile_s": c_batch,
        "sequential_s": t_seq,
        "single_run_s": t_one,
        "single_compile_s": max(c_single - t_one, 0.0),
        "single_step_ms": 1e3 * t_one / a.steps,
        "sequential_over_batched": t_seq / t_batch,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }
    print(json.dumps(out, indent=1))
    d = pathlib.Path(__file__).resolve().parent / "results"
    d.mkdir(exist_ok=True)
    (d / a.out).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
