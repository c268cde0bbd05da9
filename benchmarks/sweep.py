"""The parametric study's eight configurations as one ``jaximplode`` sweep, against the loop.

CASES.md section 4's eight configurations (two materials, two confinement diameters, two
L/D) as one :func:`jaximplode.workflows.sweep.sweep` call over the ``case`` axis, sharing
the reference ``Al_150_5``'s discretisation (its counts at ``--cell-size``, the shell on
``--mesh``, no self-contact: a short run ends long before the walls meet), ``--steps``
coupled steps from the unloaded shells in water at rest at ``--hold-pressure`` (or, with
``--predictor``, from each member's predicted collapse). Timed in the same process, compile
apart: the batched run (:func:`~jaximplode.workflows.sweep.run_batch`, all members in one
``jax.vmap``ped call unless ``--chunk``) and the eight members one after another through one
compiled single-member run (:func:`~jaximplode.workflows.sweep.run_member`), each the
median of ``--repeats``; the ratio is sequential over batched. The batched and sequential
histories are compared (the largest relative difference of the sensor pressures). JSON
with the device, dtype, sizes, the memory estimate and the process's peak resident memory
under benchmarks/results/.

    python benchmarks/sweep.py [--cell-size 0.003] [--mesh 24 9] [--steps 50]
                               [--dtype float32] [--repeats 3] [--chunk N] [--predictor]
                               [--out NAME.json]
"""

from __future__ import annotations

import argparse
import json
import pathlib
import resource
import statistics
import time

import jax
import numpy as np

CONFIGS = [f"{m}_{d}_{ld}" for m in ("Al", "Ti") for d in (150, 250) for ld in (2, 5)]


def _median(fn, repeats):
    """``(median wall time of `repeats` warm calls, first call's excess: the compile)``."""
    t0 = time.perf_counter()
    out = jax.block_until_ready(fn())
    first = time.perf_counter() - t0
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        ts.append(time.perf_counter() - t0)
    med = statistics.median(ts)
    return med, max(first - med, 0.0), out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cell-size", type=float, default=0.003)
    ap.add_argument("--mesh", type=int, nargs=2, default=(24, 9))
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--dtype", default="float32", choices=("float32", "float64"))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--chunk", type=int, default=None)
    ap.add_argument("--hold-pressure", type=float, default=2.0e6)
    ap.add_argument("--predictor", action="store_true")
    ap.add_argument("--out", default="sweep.json")
    a = ap.parse_args(argv)
    if a.dtype == "float64":
        jax.config.update("jax_enable_x64", True)
    from jaximplode.workflows import sweep as S

    sets = [
        f"grid.cell_size={a.cell_size}",
        f"mesh.n_theta={a.mesh[0]}",
        f"mesh.n_z={a.mesh[1]}",
        "shell_contact.enabled=false",
        # the L/D = 2 cases' between-rows contact option, off with the contact itself, so
        # that all eight share the static discretisation
        "shell_contact.rows=false",
    ]
    t0 = time.perf_counter()
    members = S.resolve(
        "Al_150_5",
        {"case": CONFIGS},
        sets=sets,
        dtype=a.dtype,
        hold_pressure=None if a.predictor else a.hold_pressure,
        max_steps=a.steps,
    )
    chunk, memory = S.plan_chunk(members, None, a.chunk)
    batch = S.start(members)
    t_start = time.perf_counter() - t0

    t_batch, c_batch, out = _median(lambda: S.run_batch(batch, chunk)[0], a.repeats)
    n = len(batch)
    t_seq, c_seq, seq = _median(lambda: [S.run_member(batch, i) for i in range(n)], a.repeats)
    res = S.summarise(batch, out, chunk=chunk, wall_s={}, memory=memory)
    diff = max(
        float(
            np.max(
                np.abs(out["history"]["sensors"][i] - seq[i]["history"]["sensors"])
                / np.abs(seq[i]["history"]["sensors"])
            )
        )
        for i in range(n)
    )
    record = {
        "device": str(jax.devices()[0]),
        "dtype": a.dtype,
        "configs": CONFIGS,
        "reference": "Al_150_5",
        "fluid_cells": list(batch.disc.n_cells),
        "own_cells": [list(c) for c in batch.own_cells],
        "shell_nodes": [batch.disc.n_theta, batch.disc.n_z],
        "shell_substeps": batch.disc.shell_substeps,
        "steps": a.steps,
        "start": "predictor" if a.predictor else f"{a.hold_pressure} Pa at rest",
        "chunk": chunk,
        "repeats": a.repeats,
        "start_s": t_start,
        "batched_s": t_batch,
        "batched_compile_s": c_batch,
        "sequential_s": t_seq,
        "sequential_compile_s": c_seq,
        "sequential_over_batched": t_seq / t_batch,
        "batched_step_ms": 1e3 * t_batch / a.steps,
        "max_relative_difference_sensors": diff,
        "status": res.status,
        "n_steps": [int(v) for v in res.n_steps],
        "collapse_pressure_Pa": [v if np.isfinite(v) else None for v in res.collapse_pressure],
        "memory_estimate_bytes": memory,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }
    print(json.dumps(record, indent=1))
    d = pathlib.Path(__file__).resolve().parent / "results"
    d.mkdir(exist_ok=True)
    (d / a.out).write_text(json.dumps(record, indent=1))


if __name__ == "__main__":
    main()
