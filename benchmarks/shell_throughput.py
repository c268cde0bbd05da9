"""Shell solver throughput (JSON on stdout).

Reports, for the 64 x 128 and 128 x 256 (n_theta x n_z) meshes of the CASES.md specimen in
float32 and float64: compile time (first call minus a steady call), the median over repeats
of node-steps per second of the explicit step (elastic-plastic material, self-contact on,
uniform pressure), the device and the peak resident memory; then the wall time of the
``specimen`` collapse prediction at the default case mesh (``jaximplode collapse specimen``).

    python benchmarks/shell_throughput.py [--quick] [--no-collapse]
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import sys
import time

import jax

jax.config.update("jax_enable_x64", True)  # a script: float64 must be available

import jax.numpy as jnp  # noqa: E402

from jaximplode.shell import (  # noqa: E402
    PressureRamp,
    aluminium_6061_t6,
    init_state,
    make_cylinder,
    simulate,
)


def _peak_memory_mb():
    try:
        stats = jax.devices()[0].memory_stats() or {}
        if "peak_bytes_in_use" in stats:
            return stats["peak_bytes_in_use"] / 2**20
    except Exception:  # noqa: BLE001 - CPU backends may not report
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def throughput(n_theta, n_z, dtype, steps, repeats):
    t = 0.00087
    R = (0.0381 - t) / 2
    mat = aluminium_6061_t6(dtype=dtype)
    m = make_cylinder(
        R,
        0.302,
        t,
        mat,
        n_theta,
        n_z,
        ovality=1e-4,
        eccentricity=0.0253,
        contact=True,
        gas_pressure=101325.0,
        dtype=dtype,
    )
    load = PressureRamp(p0=101325.0, rate=1e9)
    s = init_state(m, load)
    dt = float(m.stable_dt())
    t0 = time.perf_counter()
    s, h = simulate(m, s, load, dt=dt, n_save=1, save_every=steps)
    jax.block_until_ready(h)
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        s, h = simulate(m, s, load, dt=dt, n_save=1, save_every=steps)
        jax.block_until_ready(h)
        times.append(time.perf_counter() - t0)
    med = statistics.median(times)
    return {
        "mesh": [n_theta, n_z],
        "dtype": jnp.dtype(dtype).name,
        "nodes": n_theta * n_z,
        "steps_per_call": steps,
        "compile_s": max(first - med, 0.0),
        "median_step_s": med / steps,
        "node_steps_per_s": n_theta * n_z * steps / med,
        "repeats": repeats,
        "finite": bool(jnp.all(jnp.isfinite(s.x))),
    }


def specimen_collapse():
    from jaximplode.cases.registry import CASES, KINDS
    from jaximplode.cases.shell_cases import with_overrides

    case = with_overrides(CASES["specimen"].overrides)
    t0 = time.perf_counter()
    out = KINDS["shell"].collapse(case)
    out["wall_time_total_s"] = time.perf_counter() - t0
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer steps and repeats")
    ap.add_argument("--no-collapse", action="store_true", help="skip the specimen prediction")
    args = ap.parse_args(argv)
    steps, repeats = (10, 2) if args.quick else (50, 3)
    rows = []
    for nt, nz in ((64, 128), (128, 256)):
        for dtype in (jnp.float32, jnp.float64):
            rows.append(throughput(nt, nz, dtype, steps, repeats))
            print(json.dumps(rows[-1]), file=sys.stderr)
    out = {
        "benchmark": "shell_throughput",
        "device": str(jax.devices()[0]),
        "platform": jax.devices()[0].platform,
        "throughput": rows,
        "peak_memory_MB": _peak_memory_mb(),
    }
    if not args.no_collapse:
        out["specimen_collapse"] = specimen_collapse()
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
