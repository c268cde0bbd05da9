"""The parametric study of CASES.md section 4: the eight built-in configurations, as run.

Each configuration is one ``jaximplode run NAME`` (its own process, default resolution and
settings, float32 unless ``--dtype``; 6 ms as CASES.md asks for the sensor-2 history). From
each ``results.h5`` it reads what CASES.md reports per configuration: the collapse pressure,
sensor 2's cavitation trough (the minimum between the collapse onset and the first peak),
its first overpressure peak (the run's maximum) and the peak's time, the peak fluid speed,
the largest fluid kinetic energy and the shell's strain energy (elastic + plastic work) at
the end, and the collapse mode (the predictor's lobes, the mid-section's at the collapse
onset and the last snapshot's). It adds the checks ``docs/validation.md`` quotes for the
coupled runs:
the energy balance's largest residual over the loading work (``energy_ledger.residual``),
the enclosed air's mass change, the wall crossings, the leakage and the shortening, and the
process's wall time and peak resident memory (``os.wait4``).

One JSON per configuration (``OUT/NAME/measured.json``, written when its run ends, so two
queues can run side by side on different configurations), gathered by ``--table`` into
``benchmarks/results/parametric_study.json``, a Markdown table on stdout and a figure of the
eight sensor-2 histories, fluid kinetic energies and shell strain energies
(``benchmarks/results/parametric_study.png``).

    python benchmarks/parametric_study.py                        # all eight (~2 h, 2 cores)
    python benchmarks/parametric_study.py --only Al_150_2 Ti_250_5
    python benchmarks/parametric_study.py --table                # gather finished runs
"""

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from energy_ledger import residual  # noqa: E402
from validation_study import SENSOR  # noqa: E402
from validation_study import measure as validation_measure  # noqa: E402

NAMES = [f"{m}_{d}_{ld}" for m in ("Al", "Ti") for d in (150, 250) for ld in (2, 5)]


def measure(path):
    """CASES.md section 4's quantities and docs/validation.md's checks from one results file: the
    validation study's (onset, trough, first peak, rise, energy residual, ...) and more."""
    from jaximplode.io import read_results

    row = validation_measure(path)
    d = read_results(path)
    s, E = d["summary"], d["energy"]
    _, scale = residual(E, d["totals"])
    strain = np.asarray(E["shell_strain"]) + np.asarray(E["shell_plastic"])
    row.update(
        lobes_predictor=int(s.get("lobes_predictor", -1)),
        start_Pa=float(np.asarray(d["sensors"][SENSOR]["pressure"])[0]),
        peak_fluid_speed_m_s=float(s["peak_fluid_speed"]),
        max_fluid_kinetic_J=float(np.max(E["fluid_kinetic"])),
        shell_strain_energy_end_J=float(strain[-1]),
        shell_plastic_end_J=float(np.asarray(E["shell_plastic"])[-1]),
        loading_work_J=float(scale),
        air_mass_change=float(s.get("air_mass_change", float("nan"))),
        wall_crossings=int(s.get("wall_crossings", -1)),
        leakage=float(s.get("leakage", float("nan"))),
        max_shortening_m=float(s.get("max_shortening", float("nan"))),
        shell_substeps=int(s.get("shell_substeps", -1)),
    )
    return row


def run_one(name, out, dtype, sets):
    """One ``jaximplode run`` in its own process: (wall time s, peak RSS bytes)."""
    cmd = ["jaximplode", "run", name, "--out", out, "--dtype", dtype]
    cmd += ["--no-progress", "--overwrite"]  # a rerun of the study replaces its runs
    cmd += [x for s in sets for x in ("--set", s)]
    print(" ".join(cmd), flush=True)
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd)
    _, status, usage = os.wait4(proc.pid, 0)  # the child's own rusage, for its peak RSS
    wall = time.perf_counter() - t0
    rc = os.waitstatus_to_exitcode(status)
    if rc not in (0, 3):  # 3: unphysical, results up to then saved
        raise SystemExit(f"{name}: jaximplode run exited with {rc}")
    return wall, usage.ru_maxrss * 1024  # ru_maxrss is in KiB on Linux


def table(rows):
    print(
        "| case | p_c (MPa) | lobes: predictor / onset / end | onset (ms) | trough (MPa) at (ms) "
        "| first peak (MPa) at (ms) | rise (MPa) | peak speed (m/s) | max fluid KE (J) "
        "| shell strain energy (J) | energy residual | air mass | crossings | wall time, memory |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, r in rows.items():
        print(
            f"| {name} | {r['collapse_pressure_Pa'] / 1e6:.2f} | {r['lobes_predictor']} / "
            f"{r['lobes_collapse']} / {r['lobes']} | {r['onset_s'] * 1e3:.3f} | "
            f"{r['trough_Pa'] / 1e6:.2f} at {r['trough_time_s'] * 1e3:.2f} | "
            f"{r['peak_Pa'] / 1e6:.2f} at {r['peak_time_s'] * 1e3:.2f} | "
            f"{r['peak_rise_Pa'] / 1e6:.2f} | {r['peak_fluid_speed_m_s']:.0f} | "
            f"{r['max_fluid_kinetic_J']:.1f} | {r['shell_strain_energy_end_J']:.1f} | "
            f"{r['energy_residual'] * 100:.2f} % | {r['air_mass_change'] * 100:+.2f} % | "
            f"{r['wall_crossings']} | {r['process_wall_time_s']:.0f} s, "
            f"{r['peak_rss_bytes'] / 2**30:.2f} GiB |"
        )


def figure(rows, out_dir, path):
    """Sensor 2, the fluid's kinetic energy and the shell's strain energy of each run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from jaximplode.io import read_results

    fig, ax = plt.subplots(3, 1, figsize=(8, 10), sharex=True)
    for name in rows:
        d = read_results(os.path.join(out_dir, name, "results.h5"))
        t = np.asarray(d["time"]) * 1e3
        E = d["energy"]
        ls = "-" if name.startswith("Al") else "--"
        ax[0].plot(t, np.asarray(d["sensors"][SENSOR]["pressure"]) / 1e6, ls, lw=1, label=name)
        ax[1].plot(t, np.asarray(E["fluid_kinetic"]), ls, lw=1)
        ax[2].plot(t, np.asarray(E["shell_strain"]) + np.asarray(E["shell_plastic"]), ls, lw=1)
    ax[0].set_ylabel("sensor 2 pressure (MPa)")
    ax[1].set_ylabel("fluid kinetic energy (J)")
    ax[2].set_ylabel("shell strain energy,\nelastic + plastic (J)")
    ax[2].set_xlabel("time from the start of the dynamic run (ms)")
    ax[0].legend(ncol=4, fontsize=8)
    for a in ax:
        a.grid(alpha=0.3)
    fig.suptitle("CASES.md parametric study (jaximplode, default resolution)")
    fig.tight_layout()
    fig.savefig(path + ".tmp.png", dpi=110)
    os.replace(path + ".tmp.png", path)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", choices=NAMES, default=None)
    ap.add_argument("--out", default=os.path.join(HERE, "results", "parametric_study"))
    ap.add_argument("--dtype", default="float32", choices=["float32", "float64"])
    ap.add_argument("--set", action="append", default=[], help="KEY=VALUE for every run")
    ap.add_argument("--table", action="store_true", help="only gather finished runs")
    a = ap.parse_args(argv)
    for name in [] if a.table else a.only or NAMES:
        out = os.path.join(a.out, name)
        wall, rss = run_one(name, out, a.dtype, a.set)
        row = measure(os.path.join(out, "results.h5"))
        row.update(process_wall_time_s=wall, peak_rss_bytes=rss, sets=a.set)
        with open(os.path.join(out, "measured.json.tmp"), "w") as f:
            json.dump(row, f, indent=1)
        os.replace(os.path.join(out, "measured.json.tmp"), os.path.join(out, "measured.json"))
        print(json.dumps({name: row}), flush=True)
    rows = {}
    for name in NAMES:
        f = os.path.join(a.out, name, "measured.json")
        if os.path.exists(f):
            # measured again from the results (cheap), so a change here reaches old runs;
            # the process's wall time and memory are the run's own
            rows[name] = json.load(open(f))
            rows[name].update(measure(os.path.join(a.out, name, "results.h5")))
    if not rows:
        return
    js = os.path.join(os.path.dirname(a.out), "parametric_study.json")
    with open(js + ".tmp", "w") as f:
        json.dump(rows, f, indent=1)
    os.replace(js + ".tmp", js)
    table(rows)
    figure(rows, a.out, os.path.join(os.path.dirname(a.out), "parametric_study.png"))


if __name__ == "__main__":
    main()
