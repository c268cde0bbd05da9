"""The fit's acceptance run: recover parameters from a synthetic record made finer.

The record: the coarse free-field specimen (``COARSE_FREE_FIELD`` of the design-gradient
tests) made finer, fluid cells 1.5x finer (4.5 -> 3 mm) and the shell one mesh finer
(16 x 9 -> 24 x 13 nodes, its sub-steps chosen for that mesh), run by
:class:`jaximplode.ImplosionDesign` at the case's ovality, eccentricity and wall thickness;
its sensor pressure sampled at ``--samples`` times over ``[--t0, --t1]``, delayed by
``--offset`` (s) and given Gaussian noise of ``--noise`` (a fraction of the clean record's
peak absolute pressure). The fit: :func:`jaximplode.workflows.fit.fit` on the coarse model,
from ``--start`` times each truth (the offset from ``--start`` times its truth too), in
``--dtype``. Written after each accepted iterate (so a run stopped early still says how far
it got): JSON with the device, dtype, sizes, wall times, iterations, estimates, sigmas,
truths and the acceptance checks (within 10 % and within 2 sigma, for what the fit reports
identified), the record and the fitted model, under benchmarks/results/; at the end the
fit's two figures beside it.

    python benchmarks/fit.py [--t0 2e-4] [--t1 2e-3] [--samples 400] [--noise 0.02]
                             [--offset 1e-4] [--start 1.5] [--max-steps 20]
                             [--dtype float64] [--out fit.json]
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

import jax
import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
COARSE = (
    "grid.cell_size=0.0045",
    "mesh.n_theta=16",
    "mesh.n_z=9",
    "setup.domain_radius=0.15",
    "setup.domain_half_length=0.3",
    "grid.ratio=1.08",
    "loading.trigger_overpressure=0.05",
    "coupling.shell_substeps=3",
    "shell_contact.enabled=false",
)
# one step finer: 1.5x finer cells, the next shell mesh, its own sub-step count
FINER = ("grid.cell_size=0.003", "mesh.n_theta=24", "mesh.n_z=13", "coupling.shell_substeps=0")
KEYS = ("imperfections.ovality", "imperfections.eccentricity", "tube.thickness")


def _case(*sets):
    from jaximplode.cases.registry import KINDS
    from jaximplode.config import apply_overrides, resolve_case

    c = resolve_case(KINDS["implosion"], "free-field")
    apply_overrides(c, list(COARSE) + list(sets))
    return c


def synthetic_record(args, dtype):
    """``(t, p_noisy, p_clean, truths, wall_s)`` of the finer run."""
    from jaximplode import ImplosionDesign

    t0 = time.perf_counter()
    fine = ImplosionDesign(_case(*FINER), t_end=args.t1 + 1.5 * args.offset, dtype=dtype)
    h = jax.jit(fine.trace)(fine.nominal_params)
    tm, sm = np.asarray(h["t"]), np.asarray(h["sensors"][:, 0])
    valid = np.asarray(h["valid"])
    if int(h["result"]) != 0:
        sys.exit(f"the finer record's run went unphysical (result {int(h['result'])})")
    t = np.linspace(args.t0, args.t1, args.samples)
    clean = np.interp(t - args.offset, tm[valid], sm[valid])
    rng = np.random.default_rng(args.seed)
    noisy = clean + rng.normal(0.0, args.noise * np.max(np.abs(clean)), t.shape)
    truths = {k: float(eval_key(fine.nominal_params, k)) for k in KEYS} | {"offset": args.offset}
    sizes = {"fine_steps": fine.n_steps, "fine_predictor_steps": fine.n_predictor_steps}
    return t, noisy, clean, truths, sizes, time.perf_counter() - t0


def eval_key(params, key):
    obj = params
    for part in key.split("."):
        obj = getattr(obj, part)
    return obj


def checks(res: dict, truths: dict) -> dict:
    out = {}
    for k, truth in truths.items():
        est, sig = res["estimate"][k], res["sigma"][k]
        out[k] = {
            "truth": truth,
            "estimate": est,
            "sigma": sig,
            "rel_error": abs(est - truth) / abs(truth),
            "in_sigmas": abs(est - truth) / sig if sig else None,
            "identified": res["identified"][k],
            "within_10pct": abs(est - truth) <= 0.1 * abs(truth),
            "within_2sigma": abs(est - truth) <= 2.0 * sig,
        }
        ok = out[k]["within_10pct"] and out[k]["within_2sigma"]
        # what the fit reports identified must be right; what it does not is reported so
        # (its sigma wide, or its correlation near one), which is the acceptance's ask
        out[k]["pass"] = bool(ok) if res["identified"][k] else True
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--t0", type=float, default=2e-4)
    ap.add_argument("--t1", type=float, default=2e-3)
    ap.add_argument("--samples", type=int, default=400)
    ap.add_argument("--noise", type=float, default=0.02)
    ap.add_argument("--offset", type=float, default=1e-4)
    ap.add_argument("--start", type=float, default=1.5)
    ap.add_argument("--max-steps", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--dtype", choices=("float32", "float64"), default="float64")
    ap.add_argument("--out", default="fit.json")
    args = ap.parse_args(argv)
    if args.dtype == "float64":
        jax.config.update("jax_enable_x64", True)
    from jaximplode.io import atomic_write_text
    from jaximplode.workflows.fit import fit

    out = HERE / "results" / args.out
    dev = jax.devices()[0]
    report = {
        "device": f"{dev.platform}: {dev.device_kind}",
        "dtype": args.dtype,
        "settings": vars(args),
        "model_sets": list(COARSE),
        "record_sets": list(COARSE) + list(FINER),
    }
    write = lambda: atomic_write_text(out, json.dumps(report, indent=1) + "\n")
    t, noisy, clean, truths, sizes, wall_rec = synthetic_record(args, args.dtype)
    report |= {"truths": truths, "record_wall_s": wall_rec, "sizes": sizes}
    print(f"record: {wall_rec:.1f} s, peak {np.max(clean):.4g} Pa", flush=True)
    report["record"] = {"t": t.tolist(), "p": noisy.tolist(), "clean": clean.tolist()}
    write()
    start = {k: args.start * v for k, v in truths.items()}
    case = _case(*(f"{k}={start[k]}" for k in KEYS))
    t_fit = time.perf_counter()
    report["path"] = []

    def progress(entry):
        report["path"].append(entry)
        report["fit_wall_s_so_far"] = time.perf_counter() - t_fit
        print(f"step {entry['step']}: cost {entry['cost']:.6g}, x {entry['x']}", flush=True)
        write()

    res = fit(
        case,
        t,
        noisy,
        x0={"offset": start["offset"]},
        bounds={"offset": (-2 * args.offset, 2 * args.offset)},
        max_steps=args.max_steps,
        dtype=args.dtype,
        progress=progress,
    )
    d = res.to_json()
    report |= {
        "fit": d,
        "fit_wall_s": time.perf_counter() - t_fit,
        "model": res.model.tolist(),
        "checks": checks(d, truths),
    }
    report["passed"] = all(c["pass"] for c in report["checks"].values())
    write()
    try:
        from jaximplode.workflows.fit_cli import plot_fit, plot_path

        plot_fit(res, out.with_suffix(".png"))
        plot_path(res, out.with_name(out.stem + "_path.png"))
    except Exception as exc:  # the JSON is saved; a plot failure must not hide it
        print(f"warning: plotting failed: {type(exc).__name__}: {exc}", file=sys.stderr)
    print(json.dumps(report["checks"], indent=1))
    print(f"fit {report['fit_wall_s']:.1f} s, {d['n_steps']} steps, passed {report['passed']}")


if __name__ == "__main__":
    main()
