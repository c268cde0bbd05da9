"""The cost of a coupled run's derivatives against the run itself (JSON output).

On the coarse free field of the pulse-gradient tests (4.5 mm cells, 16 x 9 shell, float64),
:class:`jaximplode.ImplosionDesign` run for `--t-end` (default 0.2 ms: a few hundred coupled
steps after the predictor's ramp; the per-step cost, not the pulse, is what is measured), the
objective the sensor pressure's time integral. Each of

- the forward run,
- forward mode of one leaf (``jax.jvp``) and of `k` leaves (``jax.jacfwd``, thickness, E,
  yield stress),
- reverse mode (``jax.grad`` through the checkpointed blocks of the ramp and the coupled
  run),

is compiled ahead (``jit(...).lower(...).compile()``, its wall time apart), run `--repeats`
times (median), and its temporary memory read from XLA's memory analysis of the compiled
program. The ratios are against the forward run of the same process. The targets the
workflow issue sets: reverse <= 4x the forward time and <= 3x its memory, forward mode of k
leaves <= (1 + k)x, a gradient's compile <= 2x the forward's.

Usage: ``python benchmarks/gradient_cost.py [--t-end 2e-4] [--repeats 3] [--out FILE]``
"""

from __future__ import annotations

import argparse
import json
import pathlib
import statistics
import sys
import time

import jax

jax.config.update("jax_enable_x64", True)
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))

import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402

from jaximplode import ImplosionDesign  # noqa: E402
from jaximplode.io import atomic_write_text  # noqa: E402
from tests.analysis.test_pulse_gradients import FREE_FIELD  # noqa: E402
from tests.coupling.helpers import implosion_case  # noqa: E402

LEAVES = (
    lambda p: p.tube.thickness,
    lambda p: p.material.E,
    lambda p: p.material.yield_stress,
)


def _time(fn, *args, repeats):
    t0 = time.perf_counter()
    c = jax.jit(fn).lower(*args).compile()
    compile_s = time.perf_counter() - t0
    mem = c.memory_analysis()
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(c(*args))
        runs.append(time.perf_counter() - t0)
    return {
        "compile_s": compile_s,
        "run_s_median": statistics.median(runs),
        "runs_s": runs,
        "temp_MB": mem.temp_size_in_bytes / 1e6,
        "argument_MB": mem.argument_size_in_bytes / 1e6,
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=2e-4)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default="benchmarks/results/gradient_cost.json")
    args = ap.parse_args(argv)
    P = ImplosionDesign(implosion_case("free-field", *FREE_FIELD), t_end=args.t_end)
    p0 = P.nominal_params
    theta0 = jnp.stack([g(p0) for g in LEAVES])

    def objective(theta):
        p = p0
        for i, g in enumerate(LEAVES):
            p = eqx.tree_at(g, p, theta[i])
        h = P.trace(p)
        return jnp.sum(jnp.where(h["valid"], h["sensors"][:, 0], 0.0))

    e1 = jnp.zeros_like(theta0).at[0].set(1.0)
    rows = {
        "forward": _time(objective, theta0, repeats=args.repeats),
        "jvp_1_leaf": _time(
            lambda th: jax.jvp(objective, (th,), (e1,)), theta0, repeats=args.repeats
        ),
        f"jacfwd_{len(LEAVES)}_leaves": _time(jax.jacfwd(objective), theta0, repeats=args.repeats),
        "grad_reverse": _time(jax.grad(objective), theta0, repeats=args.repeats),
    }
    f = rows["forward"]
    for name, r in rows.items():
        r["time_ratio"] = r["run_s_median"] / f["run_s_median"]
        r["memory_ratio"] = r["temp_MB"] / f["temp_MB"]
        r["compile_ratio"] = r["compile_s"] / f["compile_s"]
        print(name, json.dumps(r), file=sys.stderr, flush=True)
    out = {
        "device": str(jax.devices()[0]),
        "dtype": "float64",
        "case": "free-field",
        "sets": list(FREE_FIELD),
        "t_end_s": args.t_end,
        "coupled_steps": P.n_steps,
        "predictor_steps": P.n_predictor_steps,
        "leaves": ["tube.thickness", "material.E", "material.yield_stress"],
        "rows": rows,
    }
    print(atomic_write_text(args.out, json.dumps(out, indent=2)).read_text())


if __name__ == "__main__":
    main()
