"""Conformal radius (logarithmic capacity) against the equivalent-area radius of the shell's
mid-length section in the snapshots of a results file (a diagnostic for the axisymmetric
coupling: the far field of a section's volume change is that of a circle of its conformal
radius, while the fluid sees one of its equivalent-area radius).

The capacity solves ``int sigma ln|z - zeta| ds = ln c`` on the boundary with unit total
charge, by panel collocation; checked here on an ellipse, ``c = (a + b) / 2``.

    python benchmarks/conformal_radius.py runs/experiment/results.h5
"""

import sys

import h5py
import numpy as np


def capacity(P, refine=8):
    """Logarithmic capacity (m) of the closed polygon `P` ``(n, 2)`` (m)."""
    frac = (np.arange(refine) + 0.5) / refine
    Q = (P[:, None, :] + (np.roll(P, -1, 0) - P)[:, None, :] * frac[None, :, None]).reshape(-1, 2)
    ell = np.linalg.norm(np.roll(Q, -1, 0) - Q, axis=1)
    ell = 0.5 * (ell + np.roll(ell, 1))
    d = np.linalg.norm(Q[:, None] - Q[None], axis=-1)
    np.fill_diagonal(d, 1.0)
    G = np.log(d) * ell[None, :]
    np.fill_diagonal(G, ell * (np.log(ell / 2) - 1))
    m = len(Q)
    A = np.zeros((m + 1, m + 1))
    A[:m, :m], A[:m, m], A[m, :m] = G, -1.0, ell
    rhs = np.zeros(m + 1)
    rhs[m] = 1.0
    return float(np.exp(np.linalg.solve(A, rhs)[m]))


def main(path):
    th = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    c = capacity(np.stack([2 * np.cos(th), 0.5 * np.sin(th)], -1))
    print(f"check: ellipse 2 x 0.5, capacity {c:.4f} (exact 1.25)")
    with h5py.File(path) as f:
        ts, X = f["shell/time"][()], f["shell/positions"][()]
    for t, x in zip(ts, X, strict=True):
        xs = x[:, x.shape[1] // 2, :2]
        xs = xs - xs.mean(0)
        area = 0.5 * np.sum(xs[:, 0] * np.roll(xs[:, 1], -1) - np.roll(xs[:, 0], -1) * xs[:, 1])
        r_eq = np.sqrt(abs(area) / np.pi)
        print(
            f"t = {t * 1e3:6.2f} ms: equivalent radius {r_eq * 1e3:6.2f} mm, "
            f"conformal radius {capacity(xs) * 1e3:6.2f} mm"
        )


if __name__ == "__main__":
    main(sys.argv[1])
