"""Compile time of the main cases, cold and warm (JAX's persistent compilation cache).

Each case runs twice as ``jaximplode run`` in a fresh interpreter against one fresh cache
folder (``JAXIMPLODE_CACHE_DIR``): the first start compiles everything (cold), the second
reads the executables back (warm). Inside each process a ``jax.monitoring`` listener sums
the backend-compile durations (``/jax/core/compile/backend_compile_duration``: compiling,
or reading the cache) and counts the cache's hits and misses. The runs are shortened
(``--set`` below) so that compile time, not stepping, is what is measured; the wall time
of each process is reported beside it.

    python benchmarks/compile_cache.py [--cases sod,experiment] [--out FILE.json]

Writes ``benchmarks/results/compile_cache.json`` by default.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import subprocess
import sys
import tempfile
import time

# the short variants: a run of a few steps, the compile the same as the full run's
SHORT = {
    "sod": ["run.t_end=0.01"],
    "water-air-shock-tube": ["run.t_end=1e-5"],
    "bubble-collapse": ["run.t_end=1e-6"],
    "free-field": ["run.t_end=2e-5"],
    "experiment": ["run.t_end=2e-5"],
}

CHILD = r"""
import json, sys, time
import jax
from jax import monitoring
totals = {"compile_s": 0.0, "hits": 0, "misses": 0}
def on_duration(event, duration, **kw):
    if event == "/jax/core/compile/backend_compile_duration":
        totals["compile_s"] += duration
def on_event(event, **kw):
    if event == "/jax/compilation_cache/cache_hits":
        totals["hits"] += 1
    elif event == "/jax/compilation_cache/cache_misses":
        totals["misses"] += 1
monitoring.register_event_duration_secs_listener(on_duration)
monitoring.register_event_listener(on_event)
from jaximplode.cli import main
t0 = time.perf_counter()
code = main(sys.argv[1:])
totals["wall_s"] = time.perf_counter() - t0
totals["exit"] = code
print("COMPILE_CACHE " + json.dumps(totals))
"""


def _run(case, sets, cache, out):
    env = dict(os.environ, JAXIMPLODE_CACHE_DIR=str(cache), JAX_PLATFORMS="cpu")
    argv = ["run", case, "--quiet", "--overwrite", "--out", str(out)]
    for s in sets:
        argv += ["--set", s]
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", CHILD, *argv], env=env, capture_output=True, text=True
    )
    wall = time.perf_counter() - t0
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("COMPILE_CACHE ")]
    if not line:
        raise RuntimeError(f"{case}: no result (exit {proc.returncode}): {proc.stderr[-2000:]}")
    res = json.loads(line[-1].split(" ", 1)[1])
    res["process_wall_s"] = wall
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=",".join(SHORT))
    ap.add_argument(
        "--out", default=str(pathlib.Path(__file__).parent / "results/compile_cache.json")
    )
    args = ap.parse_args(argv)
    import jax

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for case in args.cases.split(","):
            cache = pathlib.Path(tmp) / f"cache-{case}"
            cold = _run(case, SHORT[case], cache, pathlib.Path(tmp) / f"cold-{case}")
            warm = _run(case, SHORT[case], cache, pathlib.Path(tmp) / f"warm-{case}")
            row = {
                "case": case,
                "sets": SHORT[case],
                "cold": cold,
                "warm": warm,
                "compile_ratio_warm_over_cold": warm["compile_s"] / max(cold["compile_s"], 1e-9),
                "wall_ratio_warm_over_cold": warm["process_wall_s"] / cold["process_wall_s"],
            }
            rows.append(row)
            print(
                f"{case}: compile {cold['compile_s']:.1f} s cold, {warm['compile_s']:.1f} s "
                f"warm ({warm['hits']} hits, {warm['misses']} misses); process "
                f"{cold['process_wall_s']:.1f} s / {warm['process_wall_s']:.1f} s",
                flush=True,
            )
    result = {
        "benchmark": "compile_cache",
        "device": str(jax.devices()[0]),
        "cpu": platform.processor() or platform.machine(),
        "cores": os.cpu_count(),
        "dtype": "float32",
        "repeats": 1,
        "note": "cold and warm are one process each: the warm run's compile is the cache read",
        "cases": rows,
    }
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(out)


if __name__ == "__main__":
    main()
