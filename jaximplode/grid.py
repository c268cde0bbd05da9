"""Structured rectilinear grids with progressive spacing (LS-DYNA structured-ALE style).

Each axis is built from control points: between consecutive points ``x_j`` and ``x_{j+1}``
there are ``cells_j`` cells whose widths grow geometrically by ``ratios_j`` (``Δ_{i+1} = r Δ_i``;
``r = 1`` is uniform, ``r > 1`` coarsens towards ``x_{j+1}``, ``r < 1`` refines). This is the
control-point mesh of LS-DYNA's ``*ALE_STRUCTURED_MESH_CONTROL_POINTS`` with a progression
ratio per segment. Cell counts are static; node coordinates are dynamic arrays, so a sweep may
change the domain size.

Geometries (one code path, finite volumes with exact metric terms):

- ``"planar"`` (1D, 2D, 3D Cartesian);
- ``"cylindrical"`` (1D radial, per radian and unit length) and ``"spherical"`` (1D radial,
  per steradian);
- ``"axisymmetric"`` (2D r–z, axis 0 is r, axis 1 is z, per radian);
- ``"polar"`` (3D cylindrical-polar r–θ–z: axis 0 is r (m), axis 1 the angle θ (rad), axis 2
  is z (m)); volumes and areas are physical (m^3, m^2) over the angles the θ axis spans, and
  the θ faces are the half-planes θ = const, of area Δr Δz.

Totals over the grid are multiplied by :attr:`Grid.angular_factor` (2π or 4π) to give the
physical quantity.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ._custom_types import Array
from .errors import InputError

GEOMETRIES = {
    1: ("planar", "cylindrical", "spherical"),
    2: ("planar", "axisymmetric"),
    3: ("planar", "polar"),
}


def _is_concrete(x) -> bool:
    try:
        np.asarray(x)
        return True
    except Exception:
        return False


def progressive_nodes(points, cells: Sequence[int], ratios, *, field: str = "grid") -> Array:
    """Node coordinates (m) of one axis from control points.

    **Arguments:**

    - `points`: control-point coordinates (m), strictly increasing, shape ``(m+1,)``.
    - `cells`: static number of cells in each of the ``m`` segments (ints >= 1).
    - `ratios`: spacing growth ratio per segment (> 0), shape ``(m,)``.
    - `field`: dotted name used in error messages.

    **Returns:** node coordinates, shape ``(sum(cells) + 1,)``.
    """
    cells = [int(c) for c in cells]
    if len(cells) == 0:
        raise InputError(f"{field}.cells", cells, "at least one segment")
    for j, c in enumerate(cells):
        if c < 1:
            raise InputError(f"{field}.cells[{j}]", c, "an integer >= 1")
    if _is_concrete(points):
        pts = np.asarray(points, dtype=float)
        if pts.shape != (len(cells) + 1,):
            raise InputError(
                f"{field}.points",
                list(pts),
                f"{len(cells) + 1} control points for {len(cells)} segments",
            )
        if not np.all(np.isfinite(pts)) or np.any(np.diff(pts) <= 0):
            raise InputError(f"{field}.points", list(pts), "strictly increasing finite coordinates")
    if _is_concrete(ratios):
        rts = np.asarray(ratios, dtype=float).reshape(-1)
        if rts.shape != (len(cells),):
            raise InputError(f"{field}.ratios", list(rts), f"one ratio per segment ({len(cells)})")
        for j, r in enumerate(rts):
            if not (np.isfinite(r) and r > 0):
                raise InputError(f"{field}.ratios[{j}]", float(r), "a spacing ratio > 0")
    points = jnp.asarray(points, dtype=float)
    ratios = jnp.asarray(ratios, dtype=float).reshape(-1)
    segs = []
    for j, n in enumerate(cells):
        i = jnp.arange(n + (1 if j == len(cells) - 1 else 0), dtype=points.dtype)
        r = ratios[j]
        uniform = jnp.abs(r - 1.0) < 1e-9
        r_safe = jnp.where(uniform, 2.0, r)
        frac = jnp.where(uniform, i / n, (r_safe**i - 1.0) / (r_safe**n - 1.0))
        segs.append(points[j] + (points[j + 1] - points[j]) * frac)
    return jnp.concatenate(segs)


def uniform_nodes(x0: float, x1: float, n: int, *, field: str = "grid") -> Array:
    """``n`` uniform cells between ``x0`` and ``x1`` (m)."""
    return progressive_nodes([x0, x1], [n], [1.0], field=field)


class Grid(eqx.Module):
    """A structured rectilinear grid.

    **Arguments:**

    - `nodes`: tuple of node-coordinate arrays (m), one per axis, each strictly increasing.
    - `geometry`: ``"planar"``, ``"cylindrical"``, ``"spherical"`` or ``"axisymmetric"``
      (static).
    """

    nodes: tuple
    geometry: str = eqx.field(static=True, default="planar")

    def __check_init__(self):
        nd = len(self.nodes)
        if nd not in GEOMETRIES:
            raise InputError("grid.ndim", nd, "1, 2 or 3 axes")
        if self.geometry not in GEOMETRIES[nd]:
            raise InputError("grid.geometry", self.geometry, f"one of {GEOMETRIES[nd]} in {nd}D")
        for a, x in enumerate(self.nodes):
            if x.ndim != 1 or x.shape[0] < 2:
                raise InputError(f"grid.axis{a}", x.shape, "at least one cell")
            if _is_concrete(x):
                xv = np.asarray(x)
                if np.any(np.diff(xv) <= 0):
                    raise InputError(f"grid.axis{a}.nodes", "non-monotone", "strictly increasing")
                if self.radial and a == 0 and xv[0] < 0:
                    raise InputError("grid.r.points[0]", float(xv[0]), ">= 0 (radial coordinate)")
                if self.geometry == "polar" and a == 1 and xv[-1] - xv[0] > 2 * math.pi + 1e-9:
                    raise InputError(
                        "grid.theta.points", [float(xv[0]), float(xv[-1])], "a span <= 2 pi rad"
                    )

    # -- structure (static) -------------------------------------------------
    @property
    def ndim(self) -> int:
        return len(self.nodes)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(x.shape[0] - 1 for x in self.nodes)

    @property
    def radial(self) -> bool:
        """Whether axis 0 is a radial coordinate."""
        return self.geometry != "planar"

    @property
    def angular_factor(self) -> float:
        """Multiplier from per-radian/steradian totals to physical totals."""
        return {
            "planar": 1.0,
            "polar": 1.0,
            "cylindrical": 2 * math.pi,
            "axisymmetric": 2 * math.pi,
        }.get(self.geometry, 4 * math.pi)

    @property
    def axis_names(self) -> tuple[str, ...]:
        if self.geometry == "axisymmetric":
            return ("r", "z")
        if self.geometry == "polar":
            return ("r", "theta", "z")
        if self.radial:
            return ("r",)
        return ("x", "y", "z")[: self.ndim]

    # -- metrics (dynamic) ----------------------------------------------------
    def _bc(self, v, a):
        shape = [1] * self.ndim
        shape[a] = v.shape[0]
        return v.reshape(shape)

    def centres(self, a: int) -> Array:
        x = self.nodes[a]
        return 0.5 * (x[1:] + x[:-1])

    def widths(self, a: int) -> Array:
        x = self.nodes[a]
        return x[1:] - x[:-1]

    def _radial_moments(self):
        r = self.nodes[0]
        if self.geometry == "spherical":
            return r**2, (r[1:] ** 3 - r[:-1] ** 3) / 3.0
        return r, 0.5 * (r[1:] ** 2 - r[:-1] ** 2)

    def volumes(self) -> Array:
        """Cell volumes, shape `shape` (m^d, per radian/steradian in curvilinear geometry)."""
        vol = jnp.ones(self.shape)
        for a in range(self.ndim):
            vol = vol * self._bc(self._cell_measure(a), a)
        return vol

    def _cell_measure(self, a: int, radial: bool = True) -> Array:
        """Axis `a`'s factor of a cell volume (or of a face normal to another axis): the
        radial moment of :meth:`_radial_moments` along a radial axis 0 (unless `radial` is
        False), else the widths (m)."""
        if a == 0 and self.radial and radial:
            return self._radial_moments()[1]
        return self.widths(a)

    def face_areas(self, a: int) -> Array:
        """Areas of the faces normal to axis `a`, broadcastable to the face array shape
        (``n_a + 1`` along `a`)."""
        area = jnp.ones([1] * self.ndim)
        for b in range(self.ndim):
            if b == a:
                if b == 0 and self.radial:
                    fa, _ = self._radial_moments()
                    area = area * self._bc(fa, b)
            else:
                # a polar grid's θ face is the flat strip Δr Δz
                flat = self.geometry == "polar" and a == 1
                area = area * self._bc(self._cell_measure(b, radial=not flat), b)
        return area

    def lengths(self, a: int) -> Array:
        """Physical cell extents (m) along axis `a`, broadcastable to `shape`: the widths,
        but ``r_c Δθ`` (the arc at the cell centre) along a polar grid's θ axis."""
        if self.geometry == "polar" and a == 1:
            return self._bc(self.centres(0), 0) * self._bc(self.widths(1), 1)
        return self._bc(self.widths(a), a)

    def min_width(self) -> Array:
        return jnp.min(jnp.stack([jnp.min(self.lengths(a)) for a in range(self.ndim)]))

    def bounds(self, a: int):
        return self.nodes[a][0], self.nodes[a][-1]
