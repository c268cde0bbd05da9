"""Fluid throughput: cell-updates per second of the two-material model (JSON output).

Times full time steps (SSP-RK3, 3 right-hand sides each) of the water–air model in 1D, 2D
axisymmetric and 3D at several sizes, in float32 and float64, with compile time separately
and the median of repeats; also a minimal hand-written first-order single-material
``lax.scan`` baseline (Rusanov flux, ideal gas, forward Euler) on the same grid, so the
ratio is measured in the same run. Grind time is reported in MFC's unit: ns per cell per
equation per right-hand-side evaluation.

Usage: ``python benchmarks/fluid_throughput.py [--quick] [--out FILE]``
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import sys
import time

import jax


def _setup(dtype):
    jax.config.update("jax_enable_x64", dtype == "float64")


def _case(nd, n, dtype):
    import jax.numpy as jnp

    from jaximplode.eos import IdealGas, MieGruneisen
    from jaximplode.fluid import boundary as B
    from jaximplode.fluid.fill import Sphere, volume_fraction
    from jaximplode.fluid.model import FluidModel
    from jaximplode.fluid.solver import FluidSolver
    from jaximplode.grid import Grid, uniform_nodes

    dt = jnp.dtype(dtype)
    if nd == 1:
        g, geom = (uniform_nodes(0, 1, n),), "planar"
    elif nd == 2:
        g, geom = (uniform_nodes(0, 1, n), uniform_nodes(-0.5, 0.5, n)), "axisymmetric"
    else:
        g, geom = tuple(uniform_nodes(0, 1, n) for _ in range(3)), "planar"
    grid = Grid(tuple(x.astype(dt) for x in g), geom)
    m = FluidModel((MieGruneisen(), IdealGas(1.4)), ("water", "air"), nd)
    bcs = tuple(
        ((B.Axis() if (a == 0 and grid.radial) else B.Wall()), B.Characteristic(1e5))
        for a in range(nd)
    )
    s = FluidSolver(m, grid, bcs)
    c = [0.0] * nd if grid.radial else [0.5] * nd
    if nd == 2:
        c = [0.0, 0.0]
    f = volume_fraction(grid, Sphere(jnp.asarray(c, dt), 0.2))
    shape = grid.shape
    a = jnp.clip(1 - f, 1e-6, 1 - 1e-6)
    q = jnp.stack(
        [jnp.full(shape, 1000.0), jnp.full(shape, 1.2)]
        + [jnp.zeros(shape)] * nd
        + [1e5 + 1e6 * (1 - a), a]
    ).astype(dt)
    return s, m.prim_to_cons(q)


def _time(fn, *args, repeats):
    t0 = time.perf_counter()
    out = fn(*args)
    jax.block_until_ready(out)
    compile_s = time.perf_counter() - t0
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        ts.append(time.perf_counter() - t0)
    return compile_s, statistics.median(ts)


def bench_model(nd, n, dtype, steps, repeats):
    import equinox as eqx
    import jax.numpy as jnp

    s, U0 = _case(nd, n, dtype)
    st = s.init(U0)

    @eqx.filter_jit
    def run(s, st):
        return jax.lax.fori_loop(0, steps, lambda i, st: s.step(st, jnp.inf), st)

    compile_s, run_s = _time(run, s, st, repeats=repeats)
    cells = int(jnp.prod(jnp.asarray(s.grid.shape)))
    nvar = s.model.nvar
    rate = cells * steps / run_s
    return {
        "model": "five-equation two-material, MUSCL-van Leer, Kapila, HLLC, SSP-RK3",
        "ndim": nd,
        "shape": list(s.grid.shape),
        "cells": cells,
        "dtype": dtype,
        "steps": steps,
        "compile_s": compile_s,
        "run_s_median": run_s,
        "cell_updates_per_s": rate,
        "grind_ns_per_cell_eq_rhs": run_s / (cells * nvar * 3 * steps) * 1e9,
    }


def bench_baseline(nd, n, dtype, steps, repeats):
    """Minimal first-order single-material Euler (ideal gas, Rusanov, forward Euler)."""
    import jax.numpy as jnp

    dt_ = jnp.dtype(dtype)
    shape = (n,) * nd
    rho = jnp.ones(shape, dt_)
    U = jnp.stack([rho] + [jnp.zeros(shape, dt_)] * nd + [jnp.full(shape, 2.5, dt_)])
    h, dt, gam = 1.0 / n, 0.2 / n, 1.4

    def rhs(U):
        out = jnp.zeros_like(U)
        for a in range(nd):
            ax = a + 1
            Up = jnp.concatenate(
                [
                    jax.lax.slice_in_dim(U, 0, 1, axis=ax),
                    U,
                    jax.lax.slice_in_dim(U, n - 1, n, axis=ax),
                ],
                axis=ax,
            )
            r = Up[0]
            u = Up[1 : 1 + nd] / r
            E = Up[1 + nd]
            p = (gam - 1) * (E - 0.5 * r * jnp.sum(u**2, axis=0))
            F = jnp.concatenate([(r * u[a])[None], Up[1 : 1 + nd] * u[a], ((E + p) * u[a])[None]])
            F = F.at[1 + a].add(p)
            c = jnp.sqrt(gam * p / r) + jnp.abs(u[a])
            L = lambda x, a=a: jax.lax.slice_in_dim(x, 0, n + 1, axis=x.ndim - nd + a)
            R = lambda x, a=a: jax.lax.slice_in_dim(x, 1, n + 2, axis=x.ndim - nd + a)
            smax = jnp.maximum(L(c), R(c))
            Ff = 0.5 * (L(F) + R(F)) - 0.5 * smax * (R(Up) - L(Up))
            out = (
                out
                - (
                    jax.lax.slice_in_dim(Ff, 1, n + 1, axis=ax)
                    - jax.lax.slice_in_dim(Ff, 0, n, axis=ax)
                )
                / h
            )
        return out

    @jax.jit
    def run(U):
        return jax.lax.scan(lambda U, _: (U + dt * rhs(U), None), U, None, length=steps)[0]

    compile_s, run_s = _time(run, U, repeats=repeats)
    cells = n**nd
    return {
        "model": "baseline: first-order single-material Rusanov, forward Euler",
        "ndim": nd,
        "cells": cells,
        "dtype": dtype,
        "steps": steps,
        "compile_s": compile_s,
        "run_s_median": run_s,
        "cell_updates_per_s": cells * steps / run_s,
        "grind_ns_per_cell_eq_rhs": run_s / (cells * (nd + 2) * steps) * 1e9,
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes only")
    ap.add_argument("--out", default="benchmarks/results/fluid_throughput.json")
    ap.add_argument("--dtypes", default="float32,float64")
    args = ap.parse_args(argv)
    sizes = {1: [1000, 10000], 2: [128, 256, 512], 3: [32, 64]}
    if args.quick:
        sizes = {1: [1000], 2: [128], 3: [24]}
    results = []
    for dtype in args.dtypes.split(","):
        _setup(dtype)
        for nd, ns in sizes.items():
            for n in ns:
                cells = n**nd if nd > 1 else n
                steps = max(5, min(200, int(2e7 / cells)))
                r = bench_model(nd, n, dtype, steps, repeats=3)
                b = bench_baseline(nd, n, dtype, steps, repeats=3)
                r["baseline_cell_updates_per_s"] = b["cell_updates_per_s"]
                r["ratio_to_baseline"] = r["cell_updates_per_s"] / b["cell_updates_per_s"]
                results.append(r)
                print(
                    json.dumps(
                        {
                            k: r[k]
                            for k in (
                                "ndim",
                                "shape",
                                "dtype",
                                "cell_updates_per_s",
                                "grind_ns_per_cell_eq_rhs",
                                "ratio_to_baseline",
                                "compile_s",
                            )
                        }
                    ),
                    file=sys.stderr,
                )
    out = {
        "device": f"{jax.devices()[0].platform}: {jax.devices()[0].device_kind}",
        "jax": jax.__version__,
        "peak_rss_MiB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "results": results,
    }
    from jaximplode.io import atomic_write_text

    print(atomic_write_text(args.out, json.dumps(out, indent=2)).read_text())


if __name__ == "__main__":
    main()
