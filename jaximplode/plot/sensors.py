"""The sensor figure (``pressure.png``): each sensor's absolute pressure (MPa) against the
time from the start of the dynamic run (ms), one panel per sensor, with the implosion
pulse's features marked and, where the case is the validation experiment, the measurement.

The features are those of :func:`jaximplode.analysis.pulse_features` (the method:
``docs/method/pulse.md``): the collapse onset (a dashed line), the collapse spike (▲), the
cavitation trough (▼) and the first water-hammer peak (◆), read from the run's summary
(``spike_time_<sensor>`` and its kin), or computed from the history where an older summary
lacks them. A feature flagged ``at_edge`` (the record ends before the pressure comes back
from its extreme, so the feature may lie past the end) is not marked; the legend says so. A
fluid run marks its maximum and minimum, unless at the record's first or last sample; an
implosion run that has not collapsed marks nothing.

**The measurement** (the semi-confined validation experiment; its data in
``docs/reference-cases.md``): the first water-hammer peak, 8.52 MPa (absolute) at sensor 2,
between 2.5 and 4 ms after the collapse; drawn as a band over that window from the run's own
collapse onset and a bar at 8.52 MPa. The overlay is drawn for a case with the experiment's
geometry (the 38.1 x 302 mm Al 6061-T6 tube in the 178 mm confinement, any wall thickness, so
the calibrated run too) at a sensor within 5 mm of sensor 2's place.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from matplotlib.figure import Figure

from ..analysis import pulse_features
from ._common import pressure_unit, time_unit

# (summary name, legend name, marker, colour)
FEATURES = (
    ("spike", "collapse spike", "^", "C3"),
    ("trough", "cavitation trough", "v", "C0"),
    ("water_hammer", "first water-hammer peak", "D", "C2"),
)


@dataclasses.dataclass(frozen=True)
class Measurement:
    """A measured feature of a sensor's history: `value` (Pa, absolute), its `window`
    ``(a, b)`` (s after the collapse onset), the `sensor` name and its `position` (m,
    ``(r, z)``), and a `label`."""

    sensor: str
    position: tuple[float, float]
    value: float
    window: tuple[float, float]
    label: str


# docs/reference-cases.md, the validation experiment
EXPERIMENT = Measurement(
    sensor="sensor2",
    position=(0.089, 0.305),
    value=8.52e6,
    window=(2.5e-3, 4.0e-3),
    label="measured first peak: 8.52 MPa, 2.5-4 ms after the collapse",
)


def _close(a, b, tol):
    try:
        return abs(float(a) - float(b)) <= tol
    except (TypeError, ValueError):
        return False


def case_measurement(case: dict | None) -> Measurement | None:
    """The measurement of a case with the validation experiment's geometry, or None."""
    if not case:
        return None
    tube, setup = case.get("tube") or {}, case.get("setup") or {}
    material = (case.get("material") or {}).get("name")
    ok = (
        setup.get("kind") == "semi-confined"
        and _close(setup.get("confinement_inner_diameter"), 0.178, 1e-4)
        and _close(setup.get("mid_height"), 0.305, 1e-4)
        and _close(tube.get("outer_diameter"), 0.0381, 1e-5)
        and _close(tube.get("length"), 0.302, 1e-4)
        and material == "Al6061-T6"
    )
    return EXPERIMENT if ok else None


def _features(out, name, t, p, case):
    """``{feature: (time (s), value (Pa)) | "edge" | None}`` and the onset (s or None)."""
    s = out.summary or {}
    onset = s.get("collapse_time")
    onset = float(onset) if onset is not None and math.isfinite(float(onset)) else None
    got = {}
    if f"spike_time_{name}" in s:
        for key, *_ in FEATURES:
            tt, v = float(s[f"{key}_time_{name}"]), float(s[f"{key}_pressure_{name}"])
            if s.get(f"{key}_at_edge_{name}"):
                got[key] = "edge"
            elif math.isfinite(tt) and math.isfinite(v):
                got[key] = (t[0] + tt, v)  # the summary's times are from the record's start
            else:
                got[key] = None
        return got, onset
    if onset is None:
        return None, None
    finite = np.isfinite(p)
    n = int(np.argmin(finite)) if not finite.all() else p.size
    if n < 3:
        return {}, onset
    confined = ((case or {}).get("setup") or {}).get("kind", "semi-confined") == "semi-confined"
    f = pulse_features(t[:n], p[:n], onset=onset, water_hammer=confined)
    for key, *_ in FEATURES:
        e = getattr(f, key)
        got[key] = "edge" if e.at_edge else ((t[0] + e.time, e.value) if e.found else None)
    return got, onset


def _measured_here(meas: Measurement | None, name: str, position) -> bool:
    if meas is None or name != meas.sensor or len(position) < 2:
        return False
    return all(abs(float(a) - b) <= 5e-3 for a, b in zip(position, meas.position, strict=False))


def _draw_sensor(ax, out, name, position, pressure, case, meas, units):
    (tf, tu), (pf, pu) = units
    t = np.asarray(out.time, dtype=np.float64)
    p = np.asarray(pressure, dtype=np.float64)
    where = ", ".join(f"{float(v):g}" for v in np.atleast_1d(position))
    ax.plot(t * tf, p * pf, color="k", lw=1.0, label=f"{name} at ({where}) m", gid="trace")
    if not np.isfinite(p).any():
        return
    ax.axhline(p[0] * pf, color="0.5", lw=0.7, ls=":", label=f"start {p[0] * pf:.4g} {pu}")
    got, onset = _features(out, name, t, p, case)
    if onset is not None:
        ax.axvline(
            onset * tf,
            color="0.3",
            ls="--",
            lw=0.9,
            label=f"collapse onset {onset * tf:.4g} {tu}",
            gid="onset",
        )
    if got is None and "collapse_pressure" in (out.summary or {}):
        ax.plot([], [], " ", label="no collapse onset in this record")
    elif got is None:  # a fluid run: the record's extremes, where inside the record
        for i, what, mk in (
            (int(np.nanargmax(p)), "maximum", "^"),
            (int(np.nanargmin(p)), "minimum", "v"),
        ):
            if 0 < i < p.size - 1:
                ax.plot(
                    t[i] * tf,
                    p[i] * pf,
                    mk,
                    color="C3" if what == "maximum" else "C0",
                    ms=7,
                    label=f"{what} {p[i] * pf:.4g} {pu} at {t[i] * tf:.4g} {tu}",
                    gid=what,
                )
    else:
        for key, label, mk, color in FEATURES:
            g = got.get(key)
            if g == "edge":
                ax.plot([], [], " ", label=f"{label}: past the record's end (not marked)")
            elif g is not None:
                tt, v = g
                ax.plot(
                    tt * tf,
                    v * pf,
                    mk,
                    color=color,
                    mec="k",
                    mew=0.6,
                    ms=8,
                    zorder=5,
                    label=f"{label} {v * pf:.4g} {pu} at {tt * tf:.4g} {tu}",
                    gid=key,
                )
    if _measured_here(meas, name, position):
        if onset is not None:
            a, b = ((onset + w) * tf for w in meas.window)
            ax.axvspan(a, b, color="C1", alpha=0.18, lw=0, label=meas.label, gid="measured-window")
            ax.hlines(meas.value * pf, a, b, colors="C1", lw=3, gid="measured-value")
        else:
            ax.axhline(meas.value * pf, color="C1", lw=1.5, label=meas.label, gid="measured-value")


def sensor_figure(out, case: dict | None = None) -> Figure | None:
    """The sensor figure of `out` (a :class:`~jaximplode.output.RunOutput`), `case` its
    resolved case (or None): one panel per sensor. None without sensors."""
    if not out.sensors:
        return None
    items = list(out.sensors.items())
    n = len(items)
    meas = case_measurement(case)
    p_all = np.concatenate(
        [np.ravel(np.asarray(p, dtype=np.float64)) for _, p in out.sensors.values()]
    )
    units = (time_unit(out.time), pressure_unit(p_all))
    fig = Figure(figsize=(8.5, 1.2 + 3.0 * n), layout="constrained")
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    for ax, (name, (position, pressure)) in zip(axes, items, strict=True):
        _draw_sensor(ax, out, name, position, pressure, case, meas, units)
        ax.set_ylabel(f"pressure ({units[1][1]}, absolute)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7.5, loc="best", framealpha=0.85)
    axes[-1].set_xlabel(f"time from the start of the dynamic run ({units[0][1]})")
    fig.suptitle("Sensor pressure")
    return fig
