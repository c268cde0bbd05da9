"""Shared pieces of the plots (host side): saving, the case's geometry as drawn, and the
scene a 2D snapshot is drawn in.

A 2D axisymmetric ``(r, z)`` snapshot is drawn as the meridian plane mirrored about the axis
(z across, r up, both sides), the way a tube standing in its confinement is seen from the
side; a plane ``(x, y)`` snapshot as it is. A domain much longer than it is wide (a 1.27 m
confinement of 178 mm bore) is cut to a window around the shell and the sensors, so that at
equal axis scales the region where the implosion happens fills the panel.
"""

from __future__ import annotations

import dataclasses
import pathlib
import tomllib

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from ..io import atomic_path

DPI = 120
# A shown window is at most this many times longer than it is wide; a longer domain is cut.
MAX_ASPECT = 3.0
# Colour limits of a field: these percentiles of its shown values over all times (a single
# cell's spike does not wash out the map; the colour bar's arrows say what is beyond).
CLIP_PERCENTILES = (0.5, 99.5)


def save(fig: Figure, path: pathlib.Path, dpi: int = DPI) -> pathlib.Path:
    """Write `fig` to `path` as PNG, atomically (temporary file, then rename)."""
    FigureCanvasAgg(fig)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    return path


def read_case(outdir: pathlib.Path) -> dict | None:
    """The resolved case that ``jaximplode run`` writes to ``outdir/case.toml``, or None."""
    path = pathlib.Path(outdir) / "case.toml"
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError):
        return None


def ms(t) -> np.ndarray:
    """Seconds to milliseconds, float64."""
    return np.asarray(t, dtype=np.float64) * 1e3


def time_unit(t) -> tuple[float, str]:
    """``(factor, name)`` of the unit a record of times `t` (s) reads best in: ms for the
    implosion runs, µs for a bubble's collapse, s for a nondimensional shock tube."""
    t = np.asarray(t, dtype=np.float64)
    end = float(np.nanmax(np.abs(t))) if t.size and np.isfinite(t).any() else 0.0
    if end >= 1.0:
        return 1.0, "s"
    return (1e3, "ms") if end >= 1e-3 or end == 0.0 else (1e6, "µs")


def pressure_unit(p) -> tuple[float, str]:
    """``(factor, name)`` of the unit pressures `p` (Pa) read best in: MPa from 0.1 MPa up
    (water under load), else kPa or Pa (a nondimensional shock tube)."""
    p = np.asarray(p, dtype=np.float64)
    top = float(np.nanmax(np.abs(p))) if p.size and np.isfinite(p).any() else 0.0
    if top >= 1e5 or top == 0.0:
        return 1e-6, "MPa"
    return (1e-3, "kPa") if top >= 1e2 else (1.0, "Pa")


def snapshot_indices(ns: int, most: int) -> list[int]:
    """At most `most` snapshot indices out of `ns`, evenly spread, first and last included."""
    if ns <= most:
        return list(range(ns))
    return sorted({int(round(i)) for i in np.linspace(0, ns - 1, most)})


def first_sector(fields: dict) -> dict:
    """A polar snapshot set ``(snap, r, theta, z)`` cut to its first theta sector, with the
    ``(r, z)`` coordinates of an axisymmetric one."""
    out = dict(fields)
    for key in ("pressure", "density"):
        if key in fields:
            out[key] = np.asarray(fields[key])[:, :, 0]
    if "velocity" in fields:  # all three components: the speed is |u|
        out["velocity"] = np.asarray(fields["velocity"])[:, :, 0]
    vf = fields.get("volume_fraction") or {}
    out["volume_fraction"] = {k: np.asarray(v)[:, :, 0] for k, v in vf.items()}
    c = fields["coords"]
    out["coords"] = {"r": c["r"], "z": c["z"]}
    return out


def planar_fields(fields: dict) -> dict | None:
    """The snapshots as a 2D set (a polar one cut to its first sector), or None (1D, 3D
    Cartesian, or none)."""
    coords = fields.get("coords") or {}
    names = list(coords)
    if names == ["r", "theta", "z"]:
        return first_sector(fields)
    return fields if len(names) == 2 else None


def volume_fraction_shown(fields: dict) -> tuple[str, np.ndarray] | None:
    """The material whose volume fraction a map shows: of several, the one that fills the
    least of the first snapshot (the inclusion: air in water), else the only one;
    ``(name, (ns, *grid))`` or None."""
    vf = fields.get("volume_fraction") or {}
    if not vf:
        return None
    arrays = {k: np.asarray(v, dtype=np.float64) for k, v in vf.items()}
    name = min(arrays, key=lambda k: float(np.nanmean(arrays[k][0])) if arrays[k].size else 0.0)
    return name, arrays[name]


# --------------------------------------------------------------------------------------------
# the geometry the case gives: confinement, shell, sensors


@dataclasses.dataclass(frozen=True)
class Confinement:
    """A semi-confined set-up's tube: inner radius, wall thickness, length (m), closed at
    ``z = 0``."""

    radius: float
    thickness: float
    length: float


def confinement(case: dict | None) -> Confinement | None:
    """The confinement of an implosion case (``setup.kind = "semi-confined"``), or None."""
    setup = (case or {}).get("setup") or {}
    if setup.get("kind") != "semi-confined":
        return None
    try:
        return Confinement(
            0.5 * float(setup["confinement_inner_diameter"]),
            float(setup.get("confinement_thickness", 0.0254)),
            float(setup["confinement_length"]),
        )
    except (KeyError, TypeError, ValueError):
        return None


def shell_sections(out, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The shell at snapshot `k` as node rows: ``(z, r_min, r_max)`` (m) per row, the
    row's mean axial position and its nodes' least and greatest distance from the axis (a
    mode-2 section: r_min the lobes' flats, r_max their ends), or None without a shell."""
    shell = out.shell or {}
    if "positions" not in shell:
        return None
    X = np.asarray(shell["positions"], dtype=np.float64)  # (ns, n_theta, n_z, 3)
    if X.ndim != 4 or not 0 <= k < X.shape[0]:
        return None
    r = np.hypot(X[k, ..., 0], X[k, ..., 1])
    return X[k, ..., 2].mean(axis=0), r.min(axis=0), r.max(axis=0)


def mid_section(out, k: int) -> np.ndarray | None:
    """The shell's mid-length node row at snapshot `k`, ``(n_theta, 2)`` x, y (m), or None."""
    shell = out.shell or {}
    if "positions" not in shell:
        return None
    X = np.asarray(shell["positions"], dtype=np.float64)
    if X.ndim != 4 or not 0 <= k < X.shape[0]:
        return None
    return X[k, :, X.shape[2] // 2, :2]


def sensor_points(out) -> dict[str, tuple[float, ...]]:
    """``name -> position`` (m, in the grid's axis order)."""
    return {n: tuple(float(v) for v in np.atleast_1d(pos)) for n, (pos, _) in out.sensors.items()}


# --------------------------------------------------------------------------------------------
# the scene of a 2D snapshot


def _centres_to_edges(c: np.ndarray) -> np.ndarray:
    if c.size == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])


def _window(lo, hi, roi, width, edge_margin):
    """The part of ``[lo, hi]`` (m) shown across: all of it when it is at most MAX_ASPECT
    times `width`, else a window of that length (or the region of interest `roi` and a
    margin, if longer) centred on `roi`, reaching out to a domain edge that is within
    `edge_margin` of it."""
    if hi - lo <= MAX_ASPECT * width or roi is None:
        return lo, hi
    a, b = roi
    length = max(b - a + 2 * edge_margin, MAX_ASPECT * width)
    c = 0.5 * (a + b)
    w0, w1 = c - length / 2, c + length / 2
    if w0 < lo:
        w0, w1 = lo, lo + length
    if w1 > hi:
        w0, w1 = hi - length, hi
    w0 = lo if w0 - lo < edge_margin else w0
    w1 = hi if hi - w1 < edge_margin else w1
    return max(w0, lo), min(w1, hi)


@dataclasses.dataclass(frozen=True)
class Scene:
    """How a 2D snapshot is drawn: the axes across (`h`) and up (`v`), their names, the cell
    edges drawn (m), whether the grid is axisymmetric and mirrored about its axis, and the
    window shown (m)."""

    h_name: str
    v_name: str
    h_edges: np.ndarray
    v_edges: np.ndarray
    axisymmetric: bool
    hlim: tuple[float, float]
    vlim: tuple[float, float]

    @property
    def aspect(self) -> float:
        """Width over height of the window."""
        return (self.hlim[1] - self.hlim[0]) / max(self.vlim[1] - self.vlim[0], 1e-300)

    def image(self, data) -> np.ndarray:
        """A snapshot ``(n0, n1)`` in the grid's axis order as ``(n_v, n_h)`` for
        ``pcolormesh`` on (`h_edges`, `v_edges`), mirrored where axisymmetric."""
        data = np.asarray(data, dtype=np.float64)
        if self.axisymmetric:  # (r, z): r is up already
            return np.concatenate([data[::-1], data], axis=0)
        return data.T

    def point(self, position) -> tuple[float, float]:
        """A point given in the grid's axis order, as (across, up)."""
        a, b = float(position[0]), float(position[1])
        return (b, a) if self.axisymmetric else (a, b)

    def in_view(self, values) -> np.ndarray:
        """The samples of an `image` inside the window (for colour limits)."""
        hc = 0.5 * (self.h_edges[1:] + self.h_edges[:-1])
        vc = 0.5 * (self.v_edges[1:] + self.v_edges[:-1])
        hm = (hc >= self.hlim[0]) & (hc <= self.hlim[1])
        vm = (vc >= self.vlim[0]) & (vc <= self.vlim[1])
        return np.asarray(values)[..., vm, :][..., hm]


def scene(fields: dict, out, conf: Confinement | None) -> Scene:
    """The scene of a 2D snapshot set `fields` (coordinates ``(r, z)`` or a plane pair),
    its window cut around the shell and the sensors of `out` when the domain is long."""
    names = list(fields["coords"])
    c0, c1 = (np.asarray(fields["coords"][a], dtype=np.float64) for a in names)
    axisym = names == ["r", "z"]
    if axisym:
        r_e = _centres_to_edges(c0)
        r_e[0] = 0.0  # the axis: the two mirrored halves meet there
        h_e, v_e = _centres_to_edges(c1), np.concatenate([-r_e[::-1], r_e[1:]])
        h_name, v_name = "z", "r"
    else:
        h_e, v_e = _centres_to_edges(c0), _centres_to_edges(c1)
        h_name, v_name = names
    h0, h1, v0, v1 = h_e[0], h_e[-1], v_e[0], v_e[-1]
    if conf is not None and axisym:
        v1 = max(v1, conf.radius + conf.thickness)
        v0 = -v1
        h0 = min(h0, -conf.thickness)
    # the region of interest along each axis: the shell's extent and the sensors
    hs, vs = [], []
    sec = shell_sections(out, 0)
    if sec is not None:
        z, _, rmax = sec
        pts = [(z.min(), rmax.max()), (z.max(), rmax.max())]
        pts = [(a, b) if axisym else (b, a) for a, b in pts]
        hs += [p[0] for p in pts]
        vs += [p[1] for p in pts]
    for pos in sensor_points(out).values():
        if len(pos) >= 2:
            a, b = (pos[1], pos[0]) if axisym else (pos[0], pos[1])
            hs.append(a)
            vs.append(b)
    roi_h = (min(hs), max(hs)) if hs else None
    roi_v = (min(vs), max(vs)) if vs else None
    hlim = _window(h0, h1, roi_h, v1 - v0, 0.5 * (v1 - v0))
    vlim = _window(v0, v1, roi_v, hlim[1] - hlim[0], 0.5 * (hlim[1] - hlim[0]))
    return Scene(h_name, v_name, h_e, v_e, axisym, hlim, vlim)


def draw_geometry(ax, sc: Scene, out, k: int | None, conf: Confinement | None, names=True):
    """The confinement's wall (hatched), the shell at snapshot `k` (its nodes' extent per
    row, dashed) and the sensors (white-edged dots, named where `names`) on a map axes."""
    if conf is not None and sc.axisymmetric:
        style = dict(facecolor="0.55", edgecolor="0.25", hatch="///", lw=0.6, zorder=3)
        for sign in (1.0, -1.0):
            y0 = conf.radius if sign > 0 else -conf.radius - conf.thickness
            ax.add_patch(Rectangle((0.0, y0), conf.length, conf.thickness, **style))
        base = Rectangle(
            (-conf.thickness, -conf.radius - conf.thickness),
            conf.thickness,
            2 * (conf.radius + conf.thickness),
            **style,
        )
        ax.add_patch(base)
    sec = shell_sections(out, k) if k is not None else None
    if sec is not None:
        z, rmin, rmax = sec
        for r, ls in ((rmax, "-"), (rmin, "--")):
            for sign in (1.0, -1.0) if sc.axisymmetric else (1.0,):
                h, v = (z, sign * r) if sc.axisymmetric else (r, z)
                ax.plot(h, v, ls, color="k", lw=0.8, zorder=4)
    for name, pos in sensor_points(out).items():
        if len(pos) < 2:
            continue
        h, v = sc.point(pos)
        ax.plot(h, v, "o", ms=5, mfc="k", mec="w", mew=1.0, zorder=5)
        if names:
            ax.annotate(
                name,
                (h, v),
                xytext=(4, -10),
                textcoords="offset points",
                fontsize=7,
                color="k",
                bbox=dict(boxstyle="round,pad=0.15", fc="w", ec="none", alpha=0.7),
                zorder=6,
            )
    ax.set_xlim(*sc.hlim)
    ax.set_ylim(*sc.vlim)
    ax.set_aspect("equal")
