"""The breathing tube of ``tests/coupling/test_breathing.py`` (E = 1 GPa, between two
pressure-release planes, ends held), run long enough to see what the test's zero crossings
over 2.2 periods do not: whether the mid-length velocity is one clean mode.

It reports the zero-crossing frequency over 2.2 periods (the test's measure) and over the
whole run, a damped-sinusoid fit ``A exp(-d t) sin(w t + phi)`` with the rms of what the fit
leaves (as a fraction of ``A``, separately for the first and second halves of the run: a
second mode that grows shows there), and the rms axial displacement of the quarter-length
row in each half. All against the test's analytical fluid-loaded frequency.

    python benchmarks/breathing_trace.py [--mode a|b] [--sectors 2] [--wall riemann|flux]
        [--riemann hllc|acoustic] [--cap-load columns|fan] [--periods 4.2]

Mode (b)'s scheme is ``--mode b --wall riemann --riemann hllc``; mode (a)'s is ``--mode a
--wall flux --riemann acoustic`` (``to_polar``'s defaults). ``--cap-load fan`` drops the
caps' axial stretch from the columns (mode (a)'s only path before session 15). One JSON line
goes to stdout and to ``benchmarks/results/breathing_trace_<settings>.json``. Float64;
250-283 s per mode (a) run at 2 sectors and 114 s for mode (b) on the 2-core CPU, each with
another job on the second core (session 15).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import sys
import time

import jax

jax.config.update("jax_enable_x64", True)

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from scipy import optimize  # noqa: E402

from jaximplode.coupling.coupled import advance  # noqa: E402
from jaximplode.coupling.coupled_polar import to_polar  # noqa: E402
from jaximplode.fluid.riemann import JumpScaledHLLC  # noqa: E402
from tests.coupling.test_breathing import _frequency, breathing, breathing_frequencies  # noqa: E402


def damped_fit(t, v):
    """``(A, d, w, phi)`` of ``A exp(-d t) sin(w t + phi)`` fitted to `v(t)` by least
    squares, from a zero-crossing start."""
    w0 = _frequency(t, v)[0]
    model = lambda p: p[0] * np.exp(-p[1] * t) * np.sin(p[2] * t + p[3])
    best = None
    for ph in np.linspace(-np.pi, np.pi, 9):
        r = optimize.least_squares(lambda p: model(p) - v, [np.max(np.abs(v)), 0.0, w0, ph])
        if best is None or r.cost < best.cost:
            best = r
    return best.x, v - model(best.x)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--mode", choices=("a", "b"), default="a")
    ap.add_argument("--sectors", type=int, default=2)
    ap.add_argument("--wall", choices=("riemann", "flux"), default=None)
    ap.add_argument("--riemann", choices=("hllc", "acoustic"), default=None)
    ap.add_argument("--cap-load", choices=("columns", "fan"), default="columns")
    ap.add_argument("--periods", type=float, default=4.2)
    ap.add_argument("--block", type=int, default=50)
    a = ap.parse_args()
    wall = a.wall or ("flux" if a.mode == "a" else "riemann")
    rie = a.riemann or ("acoustic" if a.mode == "a" else "hllc")

    setup = breathing.__wrapped__()
    _, cs, st, sens = setup[:4]
    w0, w_an = breathing_frequencies(setup, cs, st, sens, coupled=False)[:2]
    if a.cap_load == "fan":
        cs = dataclasses.replace(cs, caps=None)
    cs = dataclasses.replace(cs, wall_model=wall)
    st = cs.init(st.fluid.U, st.shell, st.fluid.t, x_lo=st.x_lo)
    riemann = cs.fluid.riemann if rie == "hllc" else JumpScaledHLLC(base=cs.fluid.riemann)
    if a.mode == "a":
        cs, st, sens = to_polar(cs, st, a.sectors, sens, riemann=riemann, wall_model=wall)
    elif rie != "hllc":
        cs = _with_riemann(cs, riemann)
    X = np.asarray(st.shell.x)
    k = X.shape[1] // 4
    dt = float(cs.time_step(st.fluid.U, st.R)[0])
    n_blocks = int(a.periods * 2 * np.pi / w_an / dt / a.block) + 1
    ts, vs, uz = [], [], []
    t0 = time.perf_counter()
    for _ in range(n_blocks):
        st, h = advance(cs, st, jnp.asarray(1.0), sens, a.block)
        assert int(st.fluid.result) == 0
        ts.append(np.asarray(h["t"]))
        vs.append(np.asarray(h["v_mid"]))
        uz.append(float(np.mean(np.asarray(st.shell.x)[:, k, 2] - X[:, k, 2])))
    wall_s = time.perf_counter() - t0
    t, v, uz = np.concatenate(ts), np.concatenate(vs), np.asarray(uz)
    short = t < 2.2 * 2 * np.pi / w_an
    p, res = damped_fit(t, v)
    half = t > 0.5 * t[-1]
    hz = np.arange(len(uz)) >= len(uz) // 2
    out = {
        "mode": a.mode,
        "sectors": a.sectors if a.mode == "a" else None,
        "wall": wall,
        "riemann": rie,
        "cap_load": a.cap_load,
        "periods": a.periods,
        "steps": int(len(t)),
        "dt_s": dt,
        "wall_s": wall_s,
        "omega_in_vacuo": w0,
        "omega_analytical": w_an,
        "zero_crossings_2p2_periods_ratio": _frequency(t[short], v[short])[0] / w_an,
        "zero_crossings_all_ratio": _frequency(t, v)[0] / w_an,
        "fit_ratio": p[2] / w_an,
        "fit_decay_per_s": p[1],
        "fit_residual_rms_first_half": float(np.std(res[~half]) / abs(p[0])),
        "fit_residual_rms_second_half": float(np.std(res[half]) / abs(p[0])),
        "axial_rms_quarter_row_first_half_m": float(np.std(uz[~hz])),
        "axial_rms_quarter_row_second_half_m": float(np.std(uz[hz])),
    }
    line = json.dumps(out)
    print(line)
    res_dir = pathlib.Path(__file__).resolve().parent / "results"
    res_dir.mkdir(exist_ok=True)
    tag = f"{a.mode}{out['sectors'] or ''}_{wall}_{rie}_{a.cap_load}_{a.periods:g}"
    (res_dir / f"breathing_trace_{tag}.json").write_text(line + "\n")


def _with_riemann(cs, riemann):
    fluid = dataclasses.replace(cs.fluid, riemann=riemann)
    return dataclasses.replace(cs, fluid=fluid)


if __name__ == "__main__":
    main()
