"""Local extrema of a sampled history and their topographic prominence (host side, numpy).

The definition is the one of ``scipy.signal.find_peaks`` / ``peak_prominences`` (itself the
topographer's: the height of a summit above the highest saddle that joins it to higher
ground). For a local maximum at sample ``i``: walk left until a sample higher than
``p[i]`` or the record's start, and take the lowest sample passed (the left base); the
same to the right; the prominence is ``p[i] - max(left base, right base)``. A flat top
(equal samples with lower neighbours on both sides) is one maximum, placed at its middle
sample. A record's first and last samples are never local extrema: where a history ends
while still rising, its maximum is not a peak (see :mod:`jaximplode.analysis.pulse`).
Minima are the maxima of ``-p``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["local_maxima", "prominences", "prominent_maxima", "prominent_minima"]


def local_maxima(p: np.ndarray) -> np.ndarray:
    """Indices of the interior local maxima of the 1-D array `p` (flat tops at their
    middle sample; the first and last samples excluded), increasing."""
    p = np.asarray(p, float)
    n = p.size
    if n < 3:
        return np.zeros(0, int)
    # runs of equal values: a run is a maximum if both neighbouring runs are lower
    change = np.flatnonzero(np.diff(p) != 0) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [n]]) - 1
    vals = p[starts]
    if vals.size < 3:
        return np.zeros(0, int)
    inner = (vals[1:-1] > vals[:-2]) & (vals[1:-1] > vals[2:])
    k = np.flatnonzero(inner) + 1
    return ((starts[k] + ends[k]) // 2).astype(int)


def prominences(p: np.ndarray, peaks: np.ndarray) -> np.ndarray:
    """The topographic prominence (units of `p`) of each local maximum in `peaks`."""
    p = np.asarray(p, float)
    out = np.empty(len(peaks))
    for m, i in enumerate(peaks):
        higher_left = np.flatnonzero(p[:i] > p[i])
        lo = higher_left[-1] + 1 if higher_left.size else 0
        higher_right = np.flatnonzero(p[i + 1 :] > p[i])
        hi = i + 1 + higher_right[0] if higher_right.size else p.size
        out[m] = p[i] - max(p[lo : i + 1].min(), p[i:hi].min())
    return out


def prominent_maxima(p: np.ndarray, threshold: float) -> np.ndarray:
    """Indices of the local maxima of `p` whose prominence is at least `threshold`."""
    k = local_maxima(p)
    if k.size == 0:
        return k
    return k[prominences(p, k) >= threshold]


def prominent_minima(p: np.ndarray, threshold: float) -> np.ndarray:
    """Indices of the local minima of `p` whose prominence (in ``-p``) is at least
    `threshold`."""
    return prominent_maxima(-np.asarray(p, float), threshold)
