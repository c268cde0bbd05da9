"""Wall time of the static collapse-pressure predictor of a coupled case (JSON under
benchmarks/results/).

``IK.predict(case)``, the volume-controlled Newton path following that every ``jaximplode
run`` of an implosion case does first (float64, whatever the run's dtype), repeated
`--repeats` times in one process: the first repeat includes the compiles. Each Newton
iteration is timed (the jitted ``newton_iteration``, blocked on its result), so the JSON
has the first call (compile + run), the median iteration and the iteration count. Then the
iteration's parts are timed on the path's peak state (medians of 9): the bordered matrix's
assembly (``bordered_matrix``: the coloured JVPs and the scatter), the JVPs alone, the bordered
matrix's LU and one Cholesky of its stiffness block (two of them at a converged point).

    python benchmarks/predictor.py [--case experiment] [--repeats 2] [--out predictor.json]

To compare with another version of the code, run this script with ``PYTHONPATH`` pointing
at that version's tree (one with ``jaximplode.shell.newton``, whose names it times).
"""

import argparse
import json
import os
import pathlib
import statistics
import time

import jax
import jax.numpy as jnp
import numpy as np


def _median(f, *a, n=9):
    jax.block_until_ready(f(*a))
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        jax.block_until_ready(f(*a))
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="experiment")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out", default="predictor.json")
    a = ap.parse_args()
    import equinox as eqx

    import jaximplode
    import jaximplode.shell.static as S
    from jaximplode.cases import implosion_kind as IK
    from jaximplode.cases import shell_cases as SC
    from jaximplode.cases.registry import KINDS
    from jaximplode.config import resolve_case
    from jaximplode.shell import colouring, newton

    case = resolve_case(KINDS["implosion"], a.case)
    newton_iteration = S.newton_iteration
    calls = []

    def timed(*args, **kw):
        t0 = time.perf_counter()
        out = jax.block_until_ready(newton_iteration(*args, **kw))
        calls.append(time.perf_counter() - t0)
        return out

    S.newton_iteration = timed
    runs = []
    try:
        for _ in range(a.repeats):
            calls.clear()
            t0 = time.perf_counter()
            r = IK.predict(case)
            wall = time.perf_counter() - t0
            runs.append(
                {
                    "wall_s": wall,
                    "newton_s": float(np.sum(calls)),
                    "first_iteration_s": calls[0],
                    "median_iteration_s": statistics.median(calls[1:]),
                    "iterations": int(r.history["iterations"]),
                    "increments": int(r.steps),
                    "collapse_pressure_Pa": float(r.collapse_pressure),
                    "status": str(r.history["status"]),
                }
            )
            print(json.dumps(runs[-1]), flush=True)
    finally:
        S.newton_iteration = newton_iteration

    with SC.x64_context(case):
        model = SC.build_model(case, contact=False)
        pat = colouring.jacobian_pattern(model)
        sp = r.state_at_peak
        x, hist, p = sp.x, sp.hist, sp.p
        bordered = eqx.filter_jit(newton.bordered_matrix)
        A = bordered(model, pat, x, p, hist)[0]
        n = A.shape[0] - 1
        T = jnp.asarray(pat.tangents, x.dtype)

        def jvps(m, y, h):
            _, lin = jax.linearize(lambda yy: m.internal_force(yy, h)[0], y)
            return jax.vmap(lin)(T)

        parts = {
            "newton_iteration_s": _median(
                newton_iteration, model, pat, x, p, hist, model.volume(x), jnp.zeros(2, x.dtype)
            ),
            "bordered_s": _median(bordered, model, pat, x, p, hist),
            "jvps_s": _median(eqx.filter_jit(jvps), model, x, hist),
            "lu_s": _median(jax.jit(jax.scipy.linalg.lu_factor), A),
            "cholesky_s": _median(jax.jit(jnp.linalg.cholesky), -0.5 * (A + A.T)[:n, :n]),
        }
    out = {
        "case": a.case,
        "device": str(jax.devices()[0]),
        "dtype": "float64",
        "cpu_cores": os.cpu_count(),
        "jaximplode": str(pathlib.Path(jaximplode.__file__).parent),
        "nodes": [model.n_theta, model.n_z],
        "unknowns": int(pat.n_red) + 1,
        "jvps_per_iteration": int(pat.tangents.shape[0]),
        "runs": runs,
        "median_wall_s": statistics.median(q["wall_s"] for q in runs),
        "parts_at_peak": parts,
    }
    print(json.dumps(out, indent=1))
    d = pathlib.Path(__file__).parent / "results"
    d.mkdir(exist_ok=True)
    (d / (a.out + ".tmp")).write_text(json.dumps(out, indent=1))
    os.replace(d / (a.out + ".tmp"), d / a.out)


if __name__ == "__main__":
    main()
