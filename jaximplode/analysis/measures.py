"""Differentiable measures of the implosion pulse (traced, ``jax.numpy``).

The host rule of :mod:`jaximplode.analysis.pulse` finds each feature by searching the whole
history; a traced run cannot branch on its values, so here each feature is read inside a
fixed time window (:class:`PulseWindows`, chosen on the host from a nominal run by
:func:`pulse_windows`) that holds the nominal feature and no other extremum of its kind:

- **hard**: the largest (smallest) sample in the window. Its derivative is the derivative
  of that sample's pressure: it exists while the extreme sample stays the same one and
  inside its window, and then equals the derivative of the reported number. The right
  choice for a reading to compare with a gauge, and for gradients of small design changes
  (a finite-difference check, a local sensitivity).
- **smooth**: a log-sum-exp over the window, ``w log sum exp(p_i / w)``, of width `w` (Pa):
  at least the hard maximum and at most ``w ln n`` above it (``n`` samples within about
  ``w`` of the top contribute). Its gradient is the softmax-weighted mean of the samples'
  gradients, so it moves continuously where the hard maximum's sample jumps (two peaks of
  nearly equal height trading places, contact chatter). The right choice inside an
  optimiser that takes large steps, and where the hard measure's gradient does not exist;
  not a reading (it is biased high). The default width is 0.5 % of the nominal pulse's
  range ``max |p - p0|`` (:func:`pulse_windows`).
- **smooth time**: the softmax-weighted mean time ``sum softmax(p / w)_i t_i`` (s): a
  differentiable arrival time (the hard time is piecewise constant in the parameters).
- **impulse**: ``int (p - p0) dt`` over its window (Pa s), the trapezoid rule with each
  interval clipped to the window (continuous as the samples' times move), p0 the trace's
  first sample; and the positive impulse, ``int max(p - p0, 0) dt``.

The smooth minimum is ``-lse(-p)``. Windows are dynamic leaves (no recompile for new ones)
and carry no derivative.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..errors import InputError
from .prominence import prominent_maxima, prominent_minima
from .pulse import PulseFeatures, clipped_pieces

__all__ = [
    "PulseWindows",
    "PulseMeasures",
    "pulse_windows",
    "pulse_measures",
    "window_max",
    "smooth_max",
    "smooth_time",
    "window_impulse",
]

# the default smooth width, a fraction of the pulse's range max |p - p0| (a twentieth of
# the prominence rule's 0.1: the smooth peak stays within a few per mille of the hard one)
SMOOTH_FRACTION = 0.005


def _mask(t, valid, window):
    lo, hi = jax.lax.stop_gradient(window[0]), jax.lax.stop_gradient(window[1])
    return valid & (t >= lo) & (t <= hi)


def window_max(t, p, valid, window):
    """The largest `p` (Pa) of the samples with ``window[0] <= t <= window[1]`` (s) and
    `valid`; -inf if none."""
    return jnp.max(jnp.where(_mask(t, valid, window), p, -jnp.inf))


def smooth_max(t, p, valid, window, width):
    """``width * log sum exp(p / width)`` (Pa) over the window's samples: the smooth
    maximum of width `width` (Pa, > 0); NaN for an empty window."""
    m = _mask(t, valid, window)
    some = jnp.any(m)
    # an empty window gives NaN without sending NaN into a reverse pass (the double where)
    m = jnp.where(some, m, jnp.ones_like(m))
    top = jax.lax.stop_gradient(jnp.max(jnp.where(m, p, -jnp.inf)))
    z = jnp.where(m, (p - top) / width, -jnp.inf)
    return jnp.where(some, top + width * jax.scipy.special.logsumexp(z), jnp.nan)


def smooth_time(t, p, valid, window, width):
    """The softmax-in-pressure weighted mean time (s) of the window's samples, width
    `width` (Pa); NaN for an empty window."""
    m = _mask(t, valid, window)
    some = jnp.any(m)
    m = jnp.where(some, m, jnp.ones_like(m))
    top = jax.lax.stop_gradient(jnp.max(jnp.where(m, p, -jnp.inf)))
    z = jnp.where(m, (p - top) / width, -jnp.inf)
    return jnp.where(some, jnp.sum(jax.nn.softmax(z) * jnp.where(m, t, 0.0)), jnp.nan)


def window_impulse(t, p, valid, window, p_ref):
    """``(int (p - p_ref) dt, int max(p - p_ref, 0) dt)`` (Pa s) over the window (s), the
    trapezoid rule with each interval clipped to it (host twin:
    :func:`jaximplode.analysis.pulse.impulse`). Intervals touching an invalid sample are
    left out."""
    a, b = (jax.lax.stop_gradient(w) for w in window)
    use = valid[:-1] & valid[1:] & (t[1:] > t[:-1])
    net, pos = clipped_pieces(jnp, t, p - p_ref, a, b, use)
    return jnp.sum(jnp.where(use, net, 0.0)), jnp.sum(jnp.where(use, pos, 0.0))


class PulseWindows(eqx.Module):
    """Where each feature is read (s, the trace's own times, ``(lo, hi)``) and the smooth
    measures' widths (Pa): `spike`, `trough`, `water_hammer`, `impulse` windows;
    `spike_width`, `trough_width`, `water_hammer_width`; `sensor` (static) the column of
    ``trace["sensors"]``. A feature absent from the nominal run has the window ``(0, -1)``
    (empty: its measures are NaN)."""

    spike: jax.Array
    trough: jax.Array
    water_hammer: jax.Array
    impulse: jax.Array
    spike_width: jax.Array
    trough_width: jax.Array
    water_hammer_width: jax.Array
    sensor: int = eqx.field(static=True, default=0)


class PulseMeasures(eqx.Module):
    """The traced features of one sensor (Pa, absolute, unless said; NaN where the run
    went unphysical or the window is empty). Hard: `spike`, `trough`, `water_hammer`;
    their rises above the start, `spike_rise`, `trough_rise`, `water_hammer_rise`; smooth
    (log-sum-exp, biased outwards by at most ``width ln n``): `spike_smooth`,
    `trough_smooth`, `water_hammer_smooth`; smooth times (s): `spike_time`,
    `trough_time`, `water_hammer_time`; `impulse`, `positive_impulse` (Pa s); `start`
    (Pa, the first sample)."""

    spike: jax.Array
    trough: jax.Array
    water_hammer: jax.Array
    spike_rise: jax.Array
    trough_rise: jax.Array
    water_hammer_rise: jax.Array
    spike_smooth: jax.Array
    trough_smooth: jax.Array
    water_hammer_smooth: jax.Array
    spike_time: jax.Array
    trough_time: jax.Array
    water_hammer_time: jax.Array
    impulse: jax.Array
    positive_impulse: jax.Array
    start: jax.Array


def pulse_measures(trace: dict, windows: PulseWindows) -> PulseMeasures:
    """The :class:`PulseMeasures` of a traced run: `trace` a dict with ``t`` ``(n,)``
    (s), ``sensors`` ``(n, n_sensors)`` (Pa), optionally ``valid`` ``(n,)`` and ``result``
    (nonzero: the run went unphysical; every measure is then NaN, so that an optimiser
    cannot take it for a value), e.g. :meth:`jaximplode.ImplosionDesign.trace`."""
    t = trace["t"]
    p = trace["sensors"][:, windows.sensor]
    valid = trace.get("valid", jnp.ones(t.shape, bool))
    p0 = p[0]
    w = windows

    def hard_max(q, win):
        v = window_max(t, q, valid, win)
        return jnp.where(jnp.isfinite(v), v, jnp.nan)

    spike = hard_max(p, w.spike)
    trough = -hard_max(-p, w.trough)
    hammer = hard_max(p, w.water_hammer)
    net, pos = window_impulse(t, p, valid, w.impulse, p0)
    out = PulseMeasures(
        spike=spike,
        trough=trough,
        water_hammer=hammer,
        spike_rise=spike - p0,
        trough_rise=trough - p0,
        water_hammer_rise=hammer - p0,
        spike_smooth=smooth_max(t, p, valid, w.spike, w.spike_width),
        trough_smooth=-smooth_max(t, -p, valid, w.trough, w.trough_width),
        water_hammer_smooth=smooth_max(t, p, valid, w.water_hammer, w.water_hammer_width),
        spike_time=smooth_time(t, p, valid, w.spike, w.spike_width),
        trough_time=smooth_time(t, -p, valid, w.trough, w.trough_width),
        water_hammer_time=smooth_time(t, p, valid, w.water_hammer, w.water_hammer_width),
        impulse=net,
        positive_impulse=pos,
        start=p0,
    )
    if "result" not in trace:
        return out
    ok = trace["result"] == 0
    return jax.tree.map(lambda v: jnp.where(ok, v, jnp.nan), out)


def pulse_windows(
    t,
    p,
    features: PulseFeatures,
    *,
    sensor: int = 0,
    smooth_fraction: float = SMOOTH_FRACTION,
    dtype=None,
) -> PulseWindows:
    """Host side: the :class:`PulseWindows` of a nominal run's `features` (from
    :func:`~jaximplode.analysis.pulse_features` on the same `t` (s), `p` (Pa)). A maximum's
    window runs from the prominent minimum before it (or the onset) to the one after it (or
    the record's end); the trough's is its own search range (from the onset to the
    water-hammer peak; without one, from the spike to the next prominent maximum); the
    impulse's is the features' own. Each window's extreme sample is checked to be the
    host's feature, and a window that fails is narrowed to the midpoints between its
    feature and its ends. Widths (Pa): `smooth_fraction` (-) of the pulse's range
    ``features.scale``. `sensor`: the column of ``trace["sensors"]`` the windows are for;
    `dtype`: the arrays' (default JAX's default float)."""
    t = np.asarray(t, float)
    p = np.asarray(p, float)
    if not 0 < smooth_fraction < 1:
        raise InputError("smooth_fraction", smooth_fraction, "0 < smooth_fraction < 1")
    f = features
    empty = (0.0, -1.0)
    if not np.isfinite(f.onset):
        wins = {k: empty for k in ("spike", "trough", "water_hammer")}
        return _windows(wins, f.impulse_window, 1.0, sensor, dtype)
    i0 = int(np.searchsorted(t, f.onset, side="left"))
    seg = p[i0:]
    M = i0 + prominent_maxima(seg, f.threshold)
    m = i0 + prominent_minima(seg, f.threshold)
    last = t.size - 1

    def around(i, marks, lo_default):
        before = marks[marks < i]
        after = marks[marks > i]
        lo = int(before[-1]) if before.size else lo_default
        hi = int(after[0]) if after.size else last
        return lo, hi

    def narrowed(i, lo, hi, maximum):
        q = p if maximum else -p
        if int(lo + np.argmax(q[lo : hi + 1])) == i:
            return float(t[lo]), float(t[hi])
        return 0.5 * float(t[lo] + t[i]), 0.5 * float(t[i] + t[hi])

    wins = {}
    for name, maximum in (("spike", True), ("water_hammer", True)):
        e = getattr(f, name)
        if e.found:
            lo, hi = around(e.index, m, i0)
            wins[name] = narrowed(e.index, lo, hi, maximum)
        else:
            wins[name] = empty
    if f.trough.found:
        # the trough's own search range (pulse_features, point 5)
        if f.water_hammer.found:
            lo, hi = i0, f.water_hammer.index
        else:
            lo = f.spike.index if f.spike.found else i0
            after = M[M > f.trough.index]
            hi = int(after[0]) if after.size else last
        wins["trough"] = narrowed(f.trough.index, lo, hi, False)
    else:
        wins["trough"] = empty
    width = smooth_fraction * max(f.scale, 1e-30)
    return _windows(wins, f.impulse_window, width, sensor, dtype)


def _windows(wins, imp, width, sensor, dtype):
    a = lambda v: jnp.asarray(np.asarray(v, float), dtype)
    return PulseWindows(
        spike=a(wins["spike"]),
        trough=a(wins["trough"]),
        water_hammer=a(wins["water_hammer"]),
        impulse=a(imp),
        spike_width=a(width),
        trough_width=a(width),
        water_hammer_width=a(width),
        sensor=int(sensor),
    )
