"""Two implosion runs side by side: sensor 2, the energies, the air volume and the
mid-section's radius at 30 times from 0.5 ms to the shorter run's end, each as ``A`` and
``(A - B) / |B|`` (e.g. a float32 run against its float64 twin).

    python benchmarks/compare_runs.py A/results.h5 B/results.h5 [N_TIMES]
"""

import sys

import numpy as np

KEYS = (
    ("sensors", "sensor2"),
    ("energy", "fluid_kinetic"),
    ("energy", "shell_plastic"),
    ("energy", "shell_strain"),
    ("energy", "shell_kinetic"),
    ("energy", "external_work"),
    ("totals", "air_volume"),
    ("totals", "r_min"),
)


def _get(d, group, name):
    return d["sensors"][name]["pressure"] if group == "sensors" else d[group][name]


def main(argv):
    from jaximplode.io import read_results

    a, b = read_results(argv[0]), read_results(argv[1])
    n = int(argv[2]) if len(argv) > 2 else 30
    ta, tb = np.asarray(a["time"]), np.asarray(b["time"])
    print("t (ms) " + " ".join(f"{k:>20s}" for _, k in KEYS))
    for t in np.linspace(0.5e-3, min(ta[-1], tb[-1]), n):
        row = []
        for group, k in KEYS:
            va = np.interp(t, ta, _get(a, group, k))
            vb = np.interp(t, tb, _get(b, group, k))
            row.append(f"{va:10.4g} {(va - vb) / (abs(vb) + 1e-30):+9.1e}")
        print(f"{t * 1e3:6.3f} " + " ".join(row))


if __name__ == "__main__":
    main(sys.argv[1:])
