"""Plots of a run (host side, matplotlib; never traced).

Figures are drawn on the Agg canvas through ``matplotlib.figure.Figure`` directly, so nothing
here touches pyplot's global state or the user's chosen backend. Each PNG is written
atomically (temporary file, then ``os.replace``).

Plot names a case may ask for in ``RunOutput.plots``:

- ``"sensors"`` → ``pressure.png``: pressure history of each sensor, peak (▲) and minimum (▼) marked
  and given in the legend;
- ``"energy"`` → ``energy.png``: energy histories (and the relative drift of conserved totals);
- ``"fields"`` → ``fields.png``: 1D profiles at the snapshot times, or 2D maps of pressure and
  the first material's volume fraction at the last snapshot.
"""

from __future__ import annotations

import pathlib

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .io import atomic_path
from .output import RunOutput

__all__ = ["make_plots", "PLOTS"]

# At most this many snapshot profiles are drawn in a 1D fields plot.
_MAX_PROFILES = 6


def _save(fig: Figure, path: pathlib.Path) -> pathlib.Path:
    FigureCanvasAgg(fig)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png", dpi=120)
    return path


def _plot_sensors(out: RunOutput, outdir: pathlib.Path) -> pathlib.Path | None:
    if not out.sensors:
        return None
    fig = Figure(figsize=(8, 4.5), layout="constrained")
    ax = fig.add_subplot()
    t_ms = np.asarray(out.time, dtype=np.float64) * 1e3
    for name, (position, pressure) in out.sensors.items():
        p_mpa = np.asarray(pressure, dtype=np.float64) / 1e6
        where = ", ".join(f"{float(v):g}" for v in np.atleast_1d(position))
        label = f"{name} at ({where}) m"
        finite = np.isfinite(p_mpa).any()
        if finite:
            i_max, i_min = int(np.nanargmax(p_mpa)), int(np.nanargmin(p_mpa))
            label += (
                f": peak {p_mpa[i_max]:.4g} MPa at {t_ms[i_max]:.4g} ms,"
                f" min {p_mpa[i_min]:.4g} MPa at {t_ms[i_min]:.4g} ms"
            )
        (line,) = ax.plot(t_ms, p_mpa, lw=1.2, label=label)
        if finite:
            color = line.get_color()
            ax.plot(t_ms[i_max], p_mpa[i_max], "^", color=color, ms=7)
            ax.plot(t_ms[i_min], p_mpa[i_min], "v", color=color, ms=7)
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("pressure (MPa)")
    ax.set_title("Sensor pressure histories")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, outdir / "pressure.png")


def _plot_energy(out: RunOutput, outdir: pathlib.Path) -> pathlib.Path | None:
    if not out.energy:
        return None
    t_ms = np.asarray(out.time, dtype=np.float64) * 1e3
    fig = Figure(figsize=(8, 7 if out.totals else 4.5), layout="constrained")
    axes = fig.subplots(2 if out.totals else 1, 1, squeeze=False)[:, 0]
    ax = axes[0]
    for name, history in out.energy.items():
        ax.plot(t_ms, np.asarray(history, dtype=np.float64), lw=1.2, label=name)
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("energy (J)")
    ax.set_title("Energies")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    if out.totals:
        ax = axes[1]
        for name, history in out.totals.items():
            h = np.asarray(history, dtype=np.float64)
            scale = np.abs(h[0]) if h.size and np.abs(h[0]) > 0 else 1.0
            ax.plot(t_ms, (h - h[0]) / scale if h.size else h, lw=1.2, label=name)
        ax.set_xlabel("time (ms)")
        ax.set_ylabel("relative change")
        ax.set_title("Conserved totals")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return _save(fig, outdir / "energy.png")


def _snapshot_indices(ns: int) -> list[int]:
    if ns <= _MAX_PROFILES:
        return list(range(ns))
    return sorted({int(round(i)) for i in np.linspace(0, ns - 1, _MAX_PROFILES)})


def _plot_fields_1d(fields: dict, axis: str, x: np.ndarray, outdir: pathlib.Path):
    times = np.asarray(fields.get("time", []), dtype=np.float64)
    vf = fields.get("volume_fraction", {}) or {}
    panels = [
        ("density", "density (kg/m³)", 1.0),
        ("pressure", "pressure (MPa)", 1e-6),
        ("velocity", "velocity (m/s)", 1.0),
    ]
    panels = [p for p in panels if p[0] in fields]
    n = len(panels) + (1 if vf else 0)
    if n == 0:
        return None
    fig = Figure(figsize=(8, 2.4 * n + 0.6), layout="constrained")
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    ns = int(np.asarray(fields[panels[0][0]] if panels else next(iter(vf.values()))).shape[0])
    for i in _snapshot_indices(ns):
        label = f"t = {times[i] * 1e3:.4g} ms" if i < times.size else f"snapshot {i}"
        color = f"C{i % 10}"
        for ax, (name, ylabel, scale) in zip(axes, panels, strict=False):
            data = np.asarray(fields[name], dtype=np.float64)[i]
            if data.ndim == 2:  # velocity: components last
                data = data[..., 0]
            ax.plot(x, data * scale, color=color, lw=1.1, label=label)
            ax.set_ylabel(ylabel)
        if vf:
            ax = axes[-1]
            for j, (material, alpha) in enumerate(vf.items()):
                style = ["-", "--", ":", "-."][j % 4]
                ax.plot(
                    x,
                    np.asarray(alpha, dtype=np.float64)[i],
                    style,
                    color=color,
                    lw=1.1,
                    label=material if i == 0 else None,
                )
            ax.set_ylabel("volume fraction")
    axes[0].legend(fontsize=7)
    if vf:
        axes[-1].legend(fontsize=7, loc="best")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel(f"{axis} (m)")
    return _save(fig, outdir / "fields.png")


def _plot_fields_2d(fields: dict, axes_names, coords, outdir: pathlib.Path):
    (ax_x, ax_y), (x, y) = axes_names, coords
    times = np.asarray(fields.get("time", []), dtype=np.float64)
    vf = fields.get("volume_fraction", {}) or {}
    maps = []
    if "pressure" in fields:
        maps.append(("pressure (MPa)", np.asarray(fields["pressure"], np.float64)[-1] / 1e6))
    if vf:
        material, alpha = next(iter(vf.items()))
        maps.append((f"volume fraction: {material}", np.asarray(alpha, np.float64)[-1]))
    if not maps:
        return None
    fig = Figure(figsize=(5.5 * len(maps), 5), layout="constrained")
    axes = fig.subplots(1, len(maps), squeeze=False)[0]
    for ax, (title, data) in zip(axes, maps, strict=True):
        # data is (nx, ny); pcolormesh wants (ny, nx) against cell centres.
        mesh = ax.pcolormesh(x, y, data.T, shading="nearest", cmap="viridis")
        fig.colorbar(mesh, ax=ax, shrink=0.8)
        ax.set_aspect("equal")
        ax.set_xlabel(f"{ax_x} (m)")
        ax.set_ylabel(f"{ax_y} (m)")
        ax.set_title(title)
    if times.size:
        fig.suptitle(f"t = {times[-1] * 1e3:.4g} ms")
    return _save(fig, outdir / "fields.png")


def _plot_fields(out: RunOutput, outdir: pathlib.Path) -> pathlib.Path | None:
    fields = out.fields or {}
    coords = fields.get("coords") or {}
    names = list(coords)
    values = [np.asarray(coords[a], dtype=np.float64) for a in names]
    if len(names) == 1:
        return _plot_fields_1d(fields, names[0], values[0], outdir)
    if len(names) == 2:
        return _plot_fields_2d(fields, names, values, outdir)
    if names == ["r", "theta", "z"]:
        # a polar grid (mode (a)): the r-z half-plane of the first sector, the sensors'
        return _plot_fields_2d(_first_sector(fields), ["r", "z"], [values[0], values[2]], outdir)
    return None  # no snapshots, or 3D Cartesian: no plot


def _first_sector(fields: dict) -> dict:
    """A polar snapshot set cut to its first θ sector (arrays ``(snap, r, θ, z)``)."""
    out = dict(fields)
    for key in ("pressure", "density"):
        if key in fields:
            out[key] = np.asarray(fields[key])[:, :, 0]
    vf = fields.get("volume_fraction") or {}
    out["volume_fraction"] = {k: np.asarray(v)[:, :, 0] for k, v in vf.items()}
    return out


def implosion_markers(t, p, t_collapse, drop=0.5):
    """Host-side landmarks of a sensor history after the collapse onset `t_collapse` (s):
    ``(i_trough, i_peak)``. The pressure wave of the collapse has arrived once the pressure
    falls below `drop` (default one half) of its value at the onset; the first water-hammer
    peak is the highest pressure after that, the cavitation trough the lowest between the
    onset and that peak (None where absent). (The lowest pressure after the onset instead
    picked the second trough of a run long enough to see the rebound.)"""
    if t_collapse is None or not np.isfinite(p).any():
        return None, None
    after = np.nonzero(t >= t_collapse)[0]
    if after.size < 3:
        return None, None
    low = after[p[after] < drop * p[after[0]]]
    if low.size == 0:
        return int(after[np.nanargmin(p[after])]), None
    rest = after[after >= low[0]]
    i_pk = int(rest[np.nanargmax(p[rest])])
    before = after[after <= i_pk]
    i_tr = int(before[np.nanargmin(p[before])])
    return i_tr, (i_pk if i_pk > i_tr else None)


def _plot_implosion(out: RunOutput, outdir: pathlib.Path) -> pathlib.Path | None:
    """Pressure at the sensors with the collapse onset, the cavitation trough and the first
    water-hammer peak marked; the shell's energies; the last pressure snapshot with the
    body's outline (water fraction 1/2)."""
    if not out.sensors:
        return None
    fig = Figure(figsize=(13, 4.8), layout="constrained")
    ax1, ax2, ax3 = fig.subplots(1, 3)
    t = np.asarray(out.time, dtype=np.float64)
    tc = out.summary.get("collapse_time")
    for name, (_, pressure) in out.sensors.items():
        p = np.asarray(pressure, dtype=np.float64)
        (line,) = ax1.plot(t * 1e3, p / 1e6, lw=1.0, label=name)
        i_tr, i_pk = implosion_markers(t, p, tc)
        if i_tr is not None:
            ax1.plot(
                t[i_tr] * 1e3,
                p[i_tr] / 1e6,
                "v",
                color=line.get_color(),
                ms=8,
                label=f"trough {p[i_tr] / 1e6:.3g} MPa",
            )
        if i_pk is not None:
            ax1.plot(
                t[i_pk] * 1e3,
                p[i_pk] / 1e6,
                "^",
                color=line.get_color(),
                ms=8,
                label=f"first peak {p[i_pk] / 1e6:.3g} MPa at {t[i_pk] * 1e3:.3g} ms",
            )
    if tc is not None:
        ax1.axvline(tc * 1e3, color="k", ls="--", lw=0.8, label=f"collapse onset {tc * 1e3:.3g} ms")
    ax1.set_xlabel("time (ms)")
    ax1.set_ylabel("pressure (MPa)")
    ax1.set_title("Sensor pressure")
    ax1.grid(alpha=0.3)
    ax1.legend(fontsize=7)
    for name in ("fluid_kinetic", "shell_strain", "shell_plastic", "shell_kinetic", "contact"):
        if name in out.energy:
            ax2.plot(t * 1e3, np.asarray(out.energy[name], dtype=np.float64), lw=1.0, label=name)
    ax2.set_xlabel("time (ms)")
    ax2.set_ylabel("energy (J)")
    ax2.set_title("Energies")
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=7)
    f = out.fields
    if f and "theta" in (f.get("coords") or {}):
        f = _first_sector(f)
    if f and "pressure" in f:
        r, z = (np.asarray(f["coords"][a], dtype=np.float64) for a in ("r", "z"))
        pr = np.asarray(f["pressure"][-1], dtype=np.float64)
        im = ax3.pcolormesh(z, r, pr / 1e6, shading="auto", cmap="viridis")
        fig.colorbar(im, ax=ax3, label="pressure (MPa)")
        phi = np.asarray(f["volume_fraction"]["water"][-1], dtype=np.float64)
        ax3.contour(z, r, phi, levels=[0.5], colors="w", linewidths=1.2)
        ax3.set_xlabel("z (m)")
        ax3.set_ylabel("r (m)")
        ax3.set_title(f"t = {float(f['time'][-1]) * 1e3:.3g} ms, shell outline in white")
    return _save(fig, outdir / "implosion.png")


PLOTS = {
    "sensors": _plot_sensors,
    "energy": _plot_energy,
    "fields": _plot_fields,
    "implosion": _plot_implosion,
}


def make_plots(out: RunOutput, outdir) -> list[pathlib.Path]:
    """Draw the plots ``out.plots`` asks for into ``outdir`` as PNG files.

    **Arguments:**

    - `out`: what the run produced.
    - `outdir`: the folder to write into (created if needed).

    **Returns:** the paths written (a plot with nothing to show is skipped; names in
    ``out.plots`` that are not in ``PLOTS`` are skipped too).
    """
    outdir = pathlib.Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    written = []
    for name in out.plots:
        plotter = PLOTS.get(name)
        if plotter is None:
            continue
        path = plotter(out, outdir)
        if path is not None:
            written.append(path)
    return written
