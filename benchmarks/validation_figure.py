r"""The validation experiment's figure in docs/validation.md (CASES.md section 3): runs (i), (ii).

Reads two finished ``results.h5`` files, (i) ``jaximplode run experiment`` (the specimen
as stated) and (ii) the calibrated run (``python benchmarks/validation_study.py --only
h10``, or ``jaximplode run experiment-calibrated``), and draws:

- sensor 2 against the time from the start of the dynamic run, both runs, with each run's
  collapse onset, cavitation trough and first water-hammer peak marked (the markers of
  ``validation_study.measure``, the numbers the tables of docs/validation.md quote);
- (ii)'s sensor 2 against the time from its collapse onset, with the measurement of
  CASES.md: the first peak's window (2.5 to 4 ms) and its 8.52 MPa, drawn twice, once read
  as an absolute pressure and once as a rise above the hydrostatic start (the gauge question
  in docs/validation.md). Nothing is fitted or shifted;
- (ii)'s energies: the loading's work, the water's kinetic energy, the shell's plastic work
  and strain energy, the air's internal energy change, and the balance's residual
  (``energy_ledger.residual``).

    python benchmarks/validation_figure.py STATED.h5 CALIBRATED.h5 \
        [--out docs/validation_experiment.png]
"""

import argparse
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from energy_ledger import residual  # noqa: E402
from validation_study import SENSOR, measure  # noqa: E402

# CASES.md section 3, the measurement
MEASURED_PEAK_PA = 8.52e6
MEASURED_WINDOW_S = (2.5e-3, 4.0e-3)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("stated", help="results.h5 of run (i)")
    ap.add_argument("calibrated", help="results.h5 of run (ii)")
    ap.add_argument("--out", default=os.path.join(HERE, "..", "docs", "validation_experiment.png"))
    a = ap.parse_args(argv)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from jaximplode.io import read_results

    runs = {"(i) as stated": a.stated, "(ii) calibrated": a.calibrated}
    data = {k: (read_results(v), measure(v)) for k, v in runs.items()}
    fig, ax = plt.subplots(1, 3, figsize=(16, 4.6))
    for (name, (d, m)), c in zip(data.items(), ("tab:orange", "tab:blue"), strict=True):
        t = np.asarray(d["time"]) * 1e3
        p = np.asarray(d["sensors"][SENSOR]["pressure"]) / 1e6
        wall, pc = m["wall_thickness_m"], m["collapse_pressure_Pa"]
        label = f"{name}: wall {wall * 1e3:.4g} mm, p_c {pc / 1e6:.3f} MPa"
        ax[0].plot(t, p, c=c, lw=1.1, label=label)
        ax[0].axvline(m["onset_s"] * 1e3, c=c, ls=":", lw=0.9)
        ax[0].plot(m["trough_time_s"] * 1e3, m["trough_Pa"] / 1e6, "v", c=c)
        if m["peak_time_s"] < t[-1] * 1e-3:
            ax[0].plot(m["peak_time_s"] * 1e3, m["peak_Pa"] / 1e6, "^", c=c)
    ax[0].set(xlabel="time from the start of the dynamic run (ms)", ylabel="sensor 2 (MPa)")
    ax[0].set_title("sensor 2; dotted: collapse onsets", fontsize=10)
    ax[0].legend(fontsize=7.5, loc="upper left")

    d, m = data["(ii) calibrated"]
    t = (np.asarray(d["time"]) - m["onset_s"]) * 1e3
    p = np.asarray(d["sensors"][SENSOR]["pressure"]) / 1e6
    p0 = p[0]
    w0, w1 = (x * 1e3 for x in MEASURED_WINDOW_S)
    ax[1].axvspan(w0, w1, color="0.88", label="measured window of the first peak")
    ax[1].hlines(MEASURED_PEAK_PA / 1e6, w0, w1, colors="k", label="8.52 MPa read as absolute")
    ax[1].hlines(
        p0 + MEASURED_PEAK_PA / 1e6,
        w0,
        w1,
        colors="k",
        linestyles="--",
        label=f"8.52 MPa read as a rise above the start ({p0:.2f} MPa)",
    )
    ax[1].plot(t, p, c="tab:blue", lw=1.1, label="(ii) calibrated")
    ax[1].plot(
        m["peak_after_onset_s"] * 1e3,
        m["peak_Pa"] / 1e6,
        "^",
        c="tab:blue",
        label=f"first peak {m['peak_Pa'] / 1e6:.2f} MPa (rise {m['peak_rise_Pa'] / 1e6:.2f})",
    )
    ax[1].set(xlabel="time from (ii)'s collapse onset (ms)", ylabel="sensor 2 (MPa)")
    ax[1].set_title("(ii) against the measurement (CASES.md)", fontsize=10)
    ax[1].legend(fontsize=7.5, loc="center left")

    E = d["energy"]
    t = np.asarray(d["time"]) * 1e3
    for key, label in (
        ("external_work", "loading work"),
        ("fluid_kinetic", "water kinetic"),
        ("shell_plastic", "shell plastic work"),
        ("shell_strain", "shell strain"),
        ("air_internal", "air internal (change)"),
    ):
        v = np.asarray(E[key])
        ax[2].plot(t, v - (v[0] if key == "air_internal" else 0.0), lw=1.1, label=label)
    res, scale = residual(E, d["totals"])
    ax[2].plot(
        t, res, c="k", lw=1.1, label=f"balance residual (max {np.max(np.abs(res)) / scale:.2%})"
    )
    ax[2].set(xlabel="time from the start of the dynamic run (ms)", ylabel="energy (J)")
    ax[2].set_title("(ii) energies", fontsize=10)
    ax[2].legend(fontsize=7.5, loc="upper left")
    for x in ax:
        x.grid(alpha=0.3)
    fig.tight_layout()
    out = os.path.abspath(a.out)
    os.makedirs(os.path.dirname(out), exist_ok=True)
    fig.savefig(out + ".tmp.png", dpi=110)
    os.replace(out + ".tmp.png", out)
    print(f"wrote {out}")
    for name, (_, m) in data.items():
        print(name, {k: m[k] for k in ("onset_s", "trough_Pa", "peak_Pa", "peak_time_s")})


if __name__ == "__main__":
    main()
