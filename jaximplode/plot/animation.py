"""The animation (``animation.gif``): one frame per saved snapshot, written through
matplotlib's ``PillowWriter`` (Pillow; no ffmpeg needed).

Each frame: the pressure at that snapshot (a 2D map as in ``fields.png``, at one colour
scale for all frames, with the shell's extent, the confinement and the sensors; in 1D the
profile at fixed axis limits); the shell's mid-length section (its nodes' x, y in mm, the
start's dotted) where the run has a shell; and the sensor histories with the snapshot's time marked.
"""

from __future__ import annotations

import pathlib

import numpy as np
from matplotlib.animation import PillowWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from ..io import atomic_path
from . import _common as C
from .fields import cmap, colour_limits

FPS = 3
DPI = 80


def _layout(fig, has_map_section: bool, has_sensors: bool):
    rows = 2 if has_sensors else 1
    cols = 2 if has_map_section else 1
    gs = fig.add_gridspec(rows, cols, height_ratios=[2.2, 1][:rows], width_ratios=[2.6, 1][:cols])
    ax_field = fig.add_subplot(gs[0, 0])
    ax_sec = fig.add_subplot(gs[0, 1]) if has_map_section else None
    ax_sens = fig.add_subplot(gs[1, :]) if has_sensors else None
    return ax_field, ax_sec, ax_sens


def _sensors(ax, out, tf, tu):
    t = np.asarray(out.time, dtype=np.float64) * tf
    pf, pu = C.pressure_unit(np.concatenate([np.ravel(p) for _, p in out.sensors.values()]))
    dots = []
    for name, (_, p) in out.sensors.items():
        (line,) = ax.plot(t, np.asarray(p, dtype=np.float64) * pf, lw=1.0, label=name)
        (dot,) = ax.plot([], [], "o", color=line.get_color(), ms=5)
        dots.append((dot, np.asarray(p, dtype=np.float64) * pf))
    cursor = ax.axvline(t[0] if t.size else 0.0, color="k", lw=0.9)
    ax.set_xlabel(f"time ({tu})")
    ax.set_ylabel(f"pressure ({pu})")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    return t, dots, cursor


def animation_frames(out) -> int:
    """The number of frames :func:`write_animation` writes for `out`: its snapshots
    (0: none, or a 3D Cartesian grid)."""
    fields = out.fields or {}
    coords = fields.get("coords") or {}
    if "pressure" not in fields or not (len(coords) == 1 or C.planar_fields(fields)):
        return 0
    return int(np.asarray(fields["pressure"]).shape[0])


def write_animation(out, path, case: dict | None = None, fps: int = FPS, dpi: int = DPI):
    """Write the animation of `out` (a :class:`~jaximplode.output.RunOutput`; `case` its
    resolved case or None) to `path` as a GIF, atomically. Returns the path, or None when
    the run has no snapshots to animate."""
    ns = animation_frames(out)
    if ns == 0:
        return None
    path = pathlib.Path(path)
    fields = out.fields
    times = np.asarray(fields.get("time", []), dtype=np.float64)
    tf, tu = C.time_unit(out.time if np.size(out.time) else times)
    one_d = len(fields["coords"]) == 1
    planar = None if one_d else C.planar_fields(fields)
    has_shell = (out.shell or {}).get("positions") is not None
    aspect = 2.0 if one_d else C.scene(planar, out, C.confinement(case)).aspect
    width = float(np.clip(3.6 * aspect + 1.4 + (3.0 if has_shell else 0.0), 6.0, 12.0))
    fig = Figure(figsize=(width, 6.2 if out.sensors else 4.4), layout="compressed")
    FigureCanvasAgg(fig)
    ax_f, ax_s, ax_p = _layout(fig, has_shell, bool(out.sensors))
    if ax_p is not None:
        t_ms, dots, cursor = _sensors(ax_p, out, tf, tu)
    if one_d:
        ((axis, x),) = fields["coords"].items()
        x = np.asarray(x, dtype=np.float64)
        P = np.asarray(fields["pressure"], dtype=np.float64)
        pf, pu = C.pressure_unit(P)
        P = P * pf
        lo, hi = float(np.nanmin(P)), float(np.nanmax(P))
        pad = 0.05 * (hi - lo) or 1e-3
        (prof,) = ax_f.plot(x, P[0], color="C0", lw=1.3)
        ax_f.set(xlabel=f"{axis} (m)", ylabel=f"pressure ({pu})", ylim=(lo - pad, hi + pad))
        ax_f.grid(alpha=0.3)
    else:
        conf = C.confinement(case)
        sc = C.scene(planar, out, conf)
        P = np.asarray(planar["pressure"], dtype=np.float64)
        pf, pu = C.pressure_unit(P)
        P = P * pf
        images = [sc.image(P[k]) for k in range(ns)]
        lo, hi = colour_limits(sc, images, "pressure")
        norm = Normalize(lo, hi)
        fig.colorbar(
            ScalarMappable(norm, cmap("viridis")),
            ax=ax_f,
            location="right",
            label=f"pressure ({pu})",
            extend="both",
            shrink=0.9,
        )
    if ax_s is not None:
        X0 = C.mid_section(out, 0)
        reach = 1.15e3 * float(np.max(np.hypot(X0[:, 0], X0[:, 1])))  # mm
    title = fig.suptitle("")
    with atomic_path(path, suffix=".gif") as tmp:
        writer = PillowWriter(fps=fps)
        with writer.saving(fig, str(tmp), dpi):
            for k in range(ns):
                label = f"t = {times[k] * tf:.4g} {tu}" if k < times.size else f"snapshot {k}"
                title.set_text(f"{label}  (snapshot {k + 1} of {ns})")
                if one_d:
                    prof.set_ydata(P[k])
                else:
                    ax_f.clear()
                    ax_f.pcolormesh(
                        sc.h_edges, sc.v_edges, images[k], cmap=cmap("viridis"), norm=norm
                    )
                    C.draw_geometry(ax_f, sc, out, k, conf)
                    ax_f.set_xlabel(f"{sc.h_name} (m)")
                    mirrored = ", mirrored about the axis" if sc.axisymmetric else ""
                    ax_f.set_ylabel(f"{sc.v_name} (m){mirrored}")
                if ax_s is not None:
                    ax_s.clear()
                    ring0, ring = C.mid_section(out, 0), C.mid_section(out, k)
                    for ring_, style in ((ring0, ":"), (ring, "-")):
                        closed = 1e3 * np.vstack([ring_, ring_[:1]])
                        ax_s.plot(closed[:, 0], closed[:, 1], style, color="k", lw=1.0)
                    ax_s.set(xlim=(-reach, reach), ylim=(-reach, reach), aspect="equal")
                    ax_s.set_title("shell, mid-length section", fontsize=9)
                    ax_s.set_xlabel("x (mm)")
                    ax_s.set_ylabel("y (mm)")
                    ax_s.xaxis.set_major_locator(MaxNLocator(4))
                    ax_s.yaxis.set_major_locator(MaxNLocator(4))
                    ax_s.tick_params(labelsize=7)
                if ax_p is not None and k < times.size:
                    tk = times[k] * tf
                    cursor.set_xdata([tk, tk])
                    j = int(np.clip(np.searchsorted(t_ms, tk), 0, t_ms.size - 1))
                    for dot, p in dots:
                        dot.set_data([t_ms[j]], [p[j]])
                writer.grab_frame()
    return path
