"""Reverse-mode memory of `simulate`: plain scan vs checkpointed blocks (JSON output).

Compiles ``jax.grad`` of the peak sensor pressure of a 1D water|air tube (80 cells, float64)
for several numbers of steps and reads XLA's own memory analysis (temporary buffers), so the
numbers are exact for the compiled program and do not depend on machine load.

Usage: ``python benchmarks/grad_memory.py [--out FILE]``
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

import jax

jax.config.update("jax_enable_x64", True)
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))

from jaximplode.io import atomic_write_text  # noqa: E402
from tests.fluid.test_gradients_transforms import peak_pressure  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="benchmarks/results/grad_memory.json")
    args = ap.parse_args(argv)
    rows = []
    for n_blocks in (4, 16, 64):
        for ck in (False, True):
            t0 = time.perf_counter()
            f = jax.jit(jax.grad(lambda r, ck=ck, nb=n_blocks: peak_pressure(r, 1.4, ck, nb)[0]))
            mem = f.lower(10.0).compile().memory_analysis()
            rows.append(
                {
                    "steps": 20 * n_blocks,
                    "n_blocks": n_blocks,
                    "save_every": 20,
                    "checkpoint": ck,
                    "temp_MB": mem.temp_size_in_bytes / 1e6,
                    "compile_s": time.perf_counter() - t0,
                }
            )
            print(json.dumps(rows[-1]), file=sys.stderr)
    out = {"device": str(jax.devices()[0]), "dtype": "float64", "cells": 80, "rows": rows}
    print(atomic_write_text(args.out, json.dumps(out, indent=2)).read_text())


if __name__ == "__main__":
    main()
