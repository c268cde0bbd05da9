"""The field snapshots (``fields.png``): pressure, speed and volume fraction at several
times.

2D (axisymmetric, plane, or a polar grid's first sector): a row per time (at most
:data:`MAX_MAPS`, first and last included), a column per field, at equal axis scales
(``set_aspect("equal")``) and one colour scale per field for all times (its colour bar under
the column); the shell's nodes' extent per row (solid: farthest from the axis, dashed:
nearest), the confinement's wall (hatched) and the sensors drawn on every map. Cells that
hold no fluid (inside the shell) are grey. 1D: density, pressure, velocity and volume
fractions as lines, the times overlaid (at most :data:`MAX_PROFILES`), the sensors as dotted
verticals.
"""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from . import _common as C

MAX_MAPS = 4
MAX_PROFILES = 6


def speed(velocity) -> np.ndarray:
    """|u| (m/s) of ``(..., ndim)`` velocities."""
    return np.linalg.norm(np.asarray(velocity, dtype=np.float64), axis=-1)


def map_panels(fields: dict) -> list[tuple[str, str, np.ndarray, str]]:
    """``(key, title, (ns, *grid) values, colour map)`` of the maps a 2D snapshot set has."""
    panels = []
    if "pressure" in fields:
        p = np.asarray(fields["pressure"], dtype=np.float64)
        pf, pu = C.pressure_unit(p)
        panels.append(("pressure", f"pressure ({pu})", p * pf, "viridis"))
    if "velocity" in fields:
        panels.append(("speed", "speed (m/s)", speed(fields["velocity"]), "magma"))
    vf = C.volume_fraction_shown(fields)
    if vf is not None:
        panels.append(("volume_fraction", f"volume fraction of {vf[0]}", vf[1], "cividis"))
    return panels


def map_rows(out, times, ns: int) -> tuple[list[int], dict[int, str]]:
    """The snapshots a map figure shows (at most :data:`MAX_MAPS`) and a tag for some: in
    an implosion run those nearest the collapse onset and the first sensor's trough, spike
    and first water-hammer peak (the summary's, :mod:`jaximplode.plot.sensors`), filled up
    with evenly spread ones; otherwise evenly spread, first and last included."""
    s = out.summary or {}
    onset = s.get("collapse_time")
    if onset is None or times.size != ns or not out.sensors:
        return C.snapshot_indices(ns, MAX_MAPS), {}
    name = next(iter(out.sensors))
    t0 = float(np.asarray(out.time, dtype=np.float64)[0]) if np.size(out.time) else 0.0
    wanted = [("nearest the collapse onset", float(onset))]
    for key, label in (
        ("trough", "the trough"),
        ("spike", "the spike"),
        ("water_hammer", "the water hammer"),
    ):
        t = s.get(f"{key}_time_{name}")
        if t is not None and np.isfinite(float(t)):
            wanted.append((f"nearest {label} at {name}", t0 + float(t)))
    tags = {}
    for tag, t in wanted:
        k = int(np.argmin(np.abs(times - t)))
        tags.setdefault(k, tag)
    rows = sorted(tags)[:MAX_MAPS]
    for k in C.snapshot_indices(ns, MAX_MAPS + len(rows)):
        if len(rows) >= MAX_MAPS:
            break
        if k not in rows:
            rows.append(k)
    return sorted(rows), {k: v for k, v in tags.items() if k in rows}


def colour_limits(sc: C.Scene, images: list[np.ndarray], key: str) -> tuple[float, float]:
    """One colour scale for a field over all its shown times (volume fractions 0 to 1)."""
    if key == "volume_fraction":
        return 0.0, 1.0
    vals = np.concatenate([sc.in_view(im).ravel() for im in images])
    vals = vals[np.isfinite(vals)]
    if vals.size == 0:
        return 0.0, 1.0
    lo, hi = (float(v) for v in np.percentile(vals, C.CLIP_PERCENTILES))
    if hi <= lo:
        pad = max(abs(lo) * 1e-3, 1e-12)
        lo, hi = lo - pad, hi + pad
    return lo, hi


def cmap(name: str):
    """A colour map with no-fluid (NaN) cells grey."""
    return colormaps[name].with_extremes(bad="0.82")


def _maps(fields, out, case) -> Figure | None:
    conf = C.confinement(case)
    sc = C.scene(fields, out, conf)
    panels = map_panels(fields)
    ns = int(panels[0][2].shape[0]) if panels else 0
    if not ns:
        return None
    times = np.asarray(fields.get("time", []), dtype=np.float64)
    rows, tags = map_rows(out, times, ns)
    tf, tu = C.time_unit(times)
    pw = 4.2 if sc.aspect >= 1.5 else 3.2
    ph = float(np.clip(pw / sc.aspect, 0.9, 4.0))
    fig = Figure(figsize=(pw * len(panels) + 0.8, ph * len(rows) + 1.1), layout="compressed")
    axes = fig.subplots(len(rows), len(panels), sharex=True, sharey=True, squeeze=False)
    for j, (key, title, values, cm) in enumerate(panels):
        images = [sc.image(values[k]) for k in rows]
        lo, hi = colour_limits(sc, images, key)
        mesh = None
        for i, (k, im) in enumerate(zip(rows, images, strict=True)):
            ax = axes[i, j]
            mesh = ax.pcolormesh(
                sc.h_edges, sc.v_edges, im, cmap=cmap(cm), vmin=lo, vmax=hi, shading="flat"
            )
            C.draw_geometry(ax, sc, out, k, conf, names=(i == 0 and j == 0))
            if i == 0:
                ax.set_title(title)
            label = f"t = {times[k] * tf:.4g} {tu}" if k < times.size else f"snapshot {k}"
            if j == 0 and k in tags:
                label += f", {tags[k]}"
            # the lower left: in a confinement the wall and its base, away from the sensors
            ax.text(
                0.01,
                0.03,
                label,
                transform=ax.transAxes,
                va="bottom",
                fontsize=8,
                bbox=dict(boxstyle="round,pad=0.2", fc="w", ec="none", alpha=0.8),
                zorder=7,
            )
            ax.xaxis.set_major_locator(MaxNLocator(5))
            ax.yaxis.set_major_locator(MaxNLocator(4))
            ax.tick_params(labelsize=7)
        extend = "neither" if key == "volume_fraction" else "both"
        fig.colorbar(mesh, ax=axes[:, j], location="bottom", shrink=0.85, aspect=30, extend=extend)
    for ax in axes[-1]:
        ax.set_xlabel(f"{sc.h_name} (m)")
    v_label = f"{sc.v_name} (m), mirrored about the axis" if sc.axisymmetric else f"{sc.v_name} (m)"
    fig.supylabel(v_label, fontsize=9)
    for ax in axes.flat:
        ax.label_outer()
    return fig


def _profiles(fields, axis, x, out) -> Figure | None:
    times = np.asarray(fields.get("time", []), dtype=np.float64)
    vf = fields.get("volume_fraction", {}) or {}
    if len(vf) < 2:  # one material fills every cell: its fraction is 1 throughout
        vf = {}
    tf, tu = C.time_unit(times)
    pf, pu = C.pressure_unit(fields.get("pressure", []))
    spec = [
        ("density", "density (kg/m³)", 1.0),
        ("pressure", f"pressure ({pu})", pf),
        ("velocity", "velocity (m/s)", 1.0),
    ]
    spec = [s for s in spec if s[0] in fields]
    n = len(spec) + (1 if vf else 0)
    if n == 0:
        return None
    first = np.asarray(fields[spec[0][0]] if spec else next(iter(vf.values())))
    idx = C.snapshot_indices(int(first.shape[0]), MAX_PROFILES)
    fig = Figure(figsize=(8.5, 2.2 * n + 0.8), layout="constrained")
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    colours = colormaps["viridis"](np.linspace(0.0, 0.9, len(idx)))
    styles = ["-", "--", ":", "-."]
    for c, i in zip(colours, idx, strict=True):
        label = f"t = {times[i] * tf:.4g} {tu}" if i < times.size else f"snapshot {i}"
        for ax, (name, ylabel, scale) in zip(axes, spec, strict=False):
            data = np.asarray(fields[name], dtype=np.float64)[i]
            if data.ndim == 2:  # velocity: the one component of a 1D run, last
                data = data[..., 0]
            ax.plot(x, data * scale, color=c, lw=1.1, label=label)
            ax.set_ylabel(ylabel)
        if vf:
            for j, (material, alpha) in enumerate(vf.items()):
                axes[-1].plot(
                    x,
                    np.asarray(alpha, dtype=np.float64)[i],
                    styles[j % 4],
                    color=c,
                    lw=1.1,
                    label=material if i == idx[0] else None,
                )
            axes[-1].set_ylabel("volume fraction")
    for name, pos in C.sensor_points(out).items():
        for ax in axes:
            ax.axvline(pos[0], color="0.4", ls=":", lw=0.8)
        axes[0].annotate(
            name,
            (pos[0], 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(2, -10),
            textcoords="offset points",
            fontsize=7,
            color="0.3",
        )
    axes[0].legend(fontsize=7, loc="best")
    if vf:
        axes[-1].legend(fontsize=7, loc="best")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel(f"{axis} (m)")
    fig.suptitle("Field snapshots")
    return fig


def fields_figure(out, case: dict | None = None) -> Figure | None:
    """The snapshots of `out` (a :class:`~jaximplode.output.RunOutput`): maps in 2D,
    profiles in 1D; None without snapshots (or for a 3D Cartesian grid)."""
    fields = out.fields or {}
    coords = fields.get("coords") or {}
    if len(coords) == 1:
        ((axis, x),) = coords.items()
        return _profiles(fields, axis, np.asarray(x, dtype=np.float64), out)
    planar = C.planar_fields(fields)
    return None if planar is None else _maps(planar, out, case)
