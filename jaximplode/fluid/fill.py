r"""Filling materials from geometric primitives with cut-cell volume fractions.

- 1D (planar, cylindrical, spherical): every shape is an interval; the fraction is the
  exact ratio of weighted lengths, with weight 1, r or r².
- 2D (planar, axisymmetric): every shape is a closed polygon (a box is 4 vertices, a circle
  or sphere section is an inscribed polygon of `segments` vertices, a half-space is clipped to
  a bounding box, a closed surface given by nodes is used as is). The area (weight 1, or r for
  axisymmetric volume per radian) of a polygon inside each cell is computed *exactly* by
  inclusion–exclusion of quadrant integrals :math:`Q(a, b) = \iint_P H(a-x)H(b-y)w\,dA
  = \oint_{\partial P} H(b - y)\,W(\min(x, a))\,dy` (Green's theorem), integrated edge by edge
  in closed form (Simpson's rule is exact on each piece, whose integrand is polynomial of
  degree <= 2). Differentiable almost everywhere in the vertices and the grid nodes.
- 3D: boxes and axis-aligned half-spaces are exact (products of 1D overlaps); spheres,
  cylinders and other half-spaces use `supersample`³ points per cell (second-order accurate,
  documented as approximate).
"""

from __future__ import annotations

import abc

import equinox as eqx
import jax
import jax.numpy as jnp

from ..eos.base import as_leaf
from ..grid import Grid


class AbstractShape(eqx.Module):
    """A region of space (coordinates in m; in axisymmetric grids, (r, z))."""

    @abc.abstractmethod
    def interval(self, grid: Grid):
        """1D: ``(a, b)`` such that the region is ``a <= x <= b``."""

    @abc.abstractmethod
    def polygon(self, grid: Grid):
        """2D: vertices ``(n, 2)`` of a closed polygon, counter-clockwise."""

    @abc.abstractmethod
    def contains(self, pts):
        """3D: boolean of points ``(..., 3)`` inside."""


def _bbox(grid):
    lo = jnp.stack([grid.nodes[a][0] for a in range(grid.ndim)])
    hi = jnp.stack([grid.nodes[a][-1] for a in range(grid.ndim)])
    pad = hi - lo
    return lo - pad, hi + pad


class Box(AbstractShape):
    """Axis-aligned box ``lo <= x <= hi`` (m)."""

    lo: jax.Array = eqx.field(converter=as_leaf)
    hi: jax.Array = eqx.field(converter=as_leaf)

    def interval(self, grid):
        return self.lo[0], self.hi[0]

    def polygon(self, grid):
        (x0, y0), (x1, y1) = self.lo, self.hi
        return jnp.stack([jnp.stack(v) for v in [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]])

    def contains(self, pts):
        return jnp.all((pts >= self.lo) & (pts <= self.hi), axis=-1)


class Sphere(AbstractShape):
    """Sphere (3D), disc (2D planar), sphere on the axis (axisymmetric) or interval (1D).

    **Arguments:** `centre` (m), `radius` (m), `segments` polygon vertices in 2D (static).
    """

    centre: jax.Array = eqx.field(converter=as_leaf)
    radius: jax.Array = eqx.field(converter=as_leaf)
    segments: int = eqx.field(static=True, default=512)

    def interval(self, grid):
        return self.centre[0] - self.radius, self.centre[0] + self.radius

    def polygon(self, grid):
        th = jnp.linspace(0.0, 2 * jnp.pi, self.segments, endpoint=False)
        return self.centre + self.radius * jnp.stack([jnp.cos(th), jnp.sin(th)], axis=-1)

    def contains(self, pts):
        return jnp.sum((pts - self.centre) ** 2, axis=-1) <= self.radius**2


class Cylinder(AbstractShape):
    """Cylinder of `radius` (m) around the line through `centre` parallel to the last axis,
    between ``z0`` and ``z1`` (m). In axisymmetric grids it is the box ``[0, R] x [z0, z1]``
    (its axis is the grid axis); in 2D planar it is a disc; in 1D an interval."""

    centre: jax.Array = eqx.field(converter=as_leaf)
    radius: jax.Array = eqx.field(converter=as_leaf)
    z0: jax.Array = eqx.field(converter=as_leaf, default=-1e30)
    z1: jax.Array = eqx.field(converter=as_leaf, default=1e30)
    segments: int = eqx.field(static=True, default=512)

    def interval(self, grid):
        return self.centre[0] - self.radius, self.centre[0] + self.radius

    def polygon(self, grid):
        if grid.geometry == "axisymmetric":
            lo, hi = _bbox(grid)
            z0 = jnp.maximum(self.z0, lo[1])
            z1 = jnp.minimum(self.z1, hi[1])
            return Box(jnp.stack([-self.radius, z0]), jnp.stack([self.radius, z1])).polygon(grid)
        return Sphere(self.centre, self.radius, self.segments).polygon(grid)

    def contains(self, pts):
        d2 = jnp.sum((pts[..., :2] - self.centre[:2]) ** 2, axis=-1)
        return (d2 <= self.radius**2) & (pts[..., 2] >= self.z0) & (pts[..., 2] <= self.z1)


class HalfSpace(AbstractShape):
    """Half-space ``normal · x <= offset`` (normal need not be unit; m)."""

    normal: jax.Array = eqx.field(converter=as_leaf)
    offset: jax.Array = eqx.field(converter=as_leaf)

    def interval(self, grid):
        big = 1e30
        b = self.offset / self.normal[0]
        return jnp.where(self.normal[0] > 0, -big, b), jnp.where(self.normal[0] > 0, b, big)

    def polygon(self, grid):
        # Clip the bounding box (padded) against the line n·x = d (Sutherland–Hodgman with a
        # static vertex count: each box vertex contributes itself or its crossing points).
        lo, hi = _bbox(grid)
        box = Box(lo, hi).polygon(grid)
        nxt = jnp.roll(box, -1, axis=0)
        f0 = box @ self.normal - self.offset
        f1 = nxt @ self.normal - self.offset
        t = jnp.clip(f0 / jnp.where(f0 == f1, 1.0, f0 - f1), 0.0, 1.0)
        cross = box + t[:, None] * (nxt - box)
        inside0 = f0 <= 0
        crosses = (f0 <= 0) != (f1 <= 0)
        # Vertex i is kept if inside, else replaced by its projection onto the line (points
        # on the line add no area); the crossing of edge i is inserted if it crosses.
        proj = box - (f0 / jnp.sum(self.normal**2))[:, None] * self.normal
        p0 = jnp.where(inside0[:, None], box, proj)
        p1 = jnp.where(crosses[:, None], cross, p0)
        pts = jnp.stack([p0, p1], axis=1).reshape(-1, 2)
        return pts

    def contains(self, pts):
        return pts @ self.normal <= self.offset


class ClosedCurve(AbstractShape):
    """A closed polygon given by its nodes ``(n, 2)`` (m): in axisymmetric grids ``(r, z)``
    of a meridian section of a body of revolution (e.g. a shell's cross-section outline)."""

    nodes: jax.Array = eqx.field(converter=as_leaf)

    def interval(self, grid):
        return jnp.min(self.nodes[:, 0]), jnp.max(self.nodes[:, 0])

    def polygon(self, grid):
        return self.nodes

    def contains(self, pts):
        raise NotImplementedError("ClosedCurve is a 2D shape")


# --------------------------------------------------------------------------------------
def _fraction_1d(grid: Grid, shape: AbstractShape):
    a, b = shape.interval(grid)
    x = grid.nodes[0]
    p = {"planar": 1, "cylindrical": 2, "spherical": 3}[grid.geometry]
    W = lambda s: s**p / p
    lo = jnp.clip(a, x[:-1], x[1:])
    hi = jnp.clip(b, x[:-1], x[1:])
    return (W(hi) - W(lo)) / (W(x[1:]) - W(x[:-1]))


def _polygon_fraction(grid: Grid, poly):
    """Exact weighted area fraction of polygon `poly` in each cell of a 2D grid."""
    axi = grid.geometry == "axisymmetric"
    W = (lambda s: 0.5 * s * s) if axi else (lambda s: s)
    X, Y = grid.nodes
    A = X[:, None]
    B = Y[None, :]

    def edge_q(carry, e):
        (x0, y0), (x1, y1) = e[0], e[1]
        dx, dy = x1 - x0, y1 - y0
        ta = jnp.clip((A - x0) / jnp.where(dx == 0, 1e-300, dx), 0.0, 1.0)
        tb = jnp.clip((B - y0) / jnp.where(dy == 0, 1e-300, dy), 0.0, 1.0)
        t1 = jnp.minimum(ta, tb)
        t2 = jnp.maximum(ta, tb)
        total = 0.0
        for lo, hi in ((0.0, t1), (t1, t2), (t2, 1.0)):
            tm = 0.5 * (lo + hi)
            ym = y0 + tm * dy
            on = (ym <= B).astype(A.dtype)

            def g(t):
                return W(jnp.minimum(x0 + t * dx, A))

            # Simpson's rule is exact: on each piece the integrand has degree <= 2 in t.
            integ = (hi - lo) / 6.0 * (g(lo) + 4.0 * g(tm) + g(hi))
            total = total + on * integ * dy
        return carry + total, None

    poly = jnp.asarray(poly, X.dtype)
    edges = jnp.stack([poly, jnp.roll(poly, -1, axis=0)], axis=1)
    Q, _ = jax.lax.scan(edge_q, jnp.zeros((X.shape[0], Y.shape[0]), X.dtype), edges)
    area = Q[1:, 1:] - Q[:-1, 1:] - Q[1:, :-1] + Q[:-1, :-1]
    cell = (W(X[1:]) - W(X[:-1]))[:, None] * (Y[1:] - Y[:-1])[None, :]
    return jnp.clip(jnp.abs(area) / cell, 0.0, 1.0)


def _fraction_3d(grid: Grid, shape: AbstractShape, supersample: int):
    if isinstance(shape, Box):
        f = 1.0
        for a in range(3):
            x = grid.nodes[a]
            lo = jnp.clip(shape.lo[a], x[:-1], x[1:])
            hi = jnp.clip(shape.hi[a], x[:-1], x[1:])
            frac = (hi - lo) / (x[1:] - x[:-1])
            sh = [1, 1, 1]
            sh[a] = -1
            f = f * frac.reshape(sh)
        return f
    s = supersample
    off = (jnp.arange(s) + 0.5) / s
    axes = []
    for a in range(3):
        x = grid.nodes[a]
        pts = x[:-1, None] + (x[1:] - x[:-1])[:, None] * off[None, :]
        axes.append(pts)

    # Accumulate slab by slab along axis 0 to bound memory.
    def per_slab(px):
        P = jnp.stack(
            jnp.broadcast_arrays(
                px[:, None, None, None, None],
                axes[1][None, :, :, None, None],
                axes[2][None, None, None, :, :],
            ),
            axis=-1,
        )
        return jnp.mean(shape.contains(P).astype(px.dtype), axis=(0, 2, 4))

    return jax.lax.map(per_slab, axes[0])


def volume_fraction(grid: Grid, shape: AbstractShape, *, supersample: int = 8):
    """Volume fraction (-) of `shape` in each cell of `grid`, shape ``grid.shape``."""
    if grid.ndim == 1:
        return _fraction_1d(grid, shape)
    if grid.ndim == 2:
        return _polygon_fraction(grid, shape.polygon(grid))
    return _fraction_3d(grid, shape, supersample)
