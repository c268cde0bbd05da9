"""The area of a polygon inside each angular sector about the axis (mode (a)'s map from the
shell's cross-sections to the 3D polar fluid's sector columns).

The area of a simple polygon is the sum over its edges ``P -> Q`` of the signed triangles
``(O, P, Q)``; the part of that sum inside the wedge ``a <= θ < b`` is the sum of the same
triangles clipped to the wedge, and a triangle ``(O, P, Q)`` clipped to a wedge is the
triangle ``(O, X(φ1), X(φ2))`` with ``X(φ)`` the point of the line ``PQ`` at polar angle
``φ`` and ``φ1, φ2`` the edge's end angles clamped to ``[a, b]``. So the sector areas are
exact for any simple polygon whose edges each subtend less than π at the axis (star-shaped
or not), they sum to the polygon's area to round-off, and they are differentiable in the
vertices wherever no vertex lies on a sector boundary ray (where they are still continuous).

For a section that is not star-shaped about the axis (a collapsed lobe folded back), a
sector may hold two pieces of the section; the fluid then sees their total area, as a
circular sector of equal area (see :func:`equivalent_radii`).
"""

from __future__ import annotations

import jax.numpy as jnp

__all__ = ["sector_areas", "equivalent_radii"]


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def sector_areas(xy, theta_nodes):
    """Areas (m^2) of the polygons `xy` inside the sectors ``theta_nodes[k] <= θ <
    theta_nodes[k+1]``.

    **Arguments:**

    - `xy`: vertices (m) ``(n_c, ..., 2)``, ordered counter-clockwise along axis 0, the
      polygon closed from the last vertex back to the first; the trailing axes (e.g. the
      shell's rows) are batch axes.
    - `theta_nodes`: sector boundaries (rad) ``(nθ + 1,)``, increasing, spanning at most
      2π.

    **Returns:** ``(nθ, ...)``.
    """
    P = xy
    Q = jnp.roll(xy, -1, axis=0)
    E = Q - P
    thP = jnp.arctan2(P[..., 1], P[..., 0])
    thQ = jnp.arctan2(Q[..., 1], Q[..., 0])
    dth = jnp.mod(thQ - thP + jnp.pi, 2 * jnp.pi) - jnp.pi  # the edge's turn, (-π, π]
    t0 = theta_nodes[0]
    start = t0 + jnp.mod(thP - t0, 2 * jnp.pi)  # in [t0, t0 + 2π)
    end = start + dth
    bshape = (-1,) + (1,) * P[..., 0].ndim
    a = theta_nodes[:-1].reshape(bshape)
    b = theta_nodes[1:].reshape(bshape)
    total = 0.0
    # an edge may cross t0 or t0 + 2π: its copies shifted by one turn cover the rest
    for shift in (-2 * jnp.pi, 0.0, 2 * jnp.pi):
        p1 = jnp.clip(start[None] + shift, a, b)
        p2 = jnp.clip(end[None] + shift, a, b)
        X1 = _on_line(P, E, p1)
        X2 = _on_line(P, E, p2)
        total = total + 0.5 * _cross(X1, X2)
    return jnp.sum(total, axis=1)


def _on_line(P, E, phi):
    """The point of the line ``P + s E`` at polar angle `phi` ``(nθ, n_c, ...)``."""
    d = jnp.stack([jnp.cos(phi), jnp.sin(phi)], axis=-1)
    den = _cross(d, E[None])
    num = -_cross(d, P[None])
    # a radial edge (den = 0) has equal clamped angles, so its triangle is empty: any
    # finite point will do
    ok = jnp.abs(den) > 0
    s = jnp.where(ok, num / jnp.where(ok, den, 1.0), 0.0)
    return P[None] + s[..., None] * E[None]


def equivalent_radii(areas, dtheta):
    """Radius (m) of the circular sector of angle `dtheta` (rad, ``(nθ,)``) with the given
    `areas` (m^2, ``(nθ, ...)``): ``sqrt(2 A / Δθ)``, 0 where the area is not positive."""
    dth = jnp.reshape(dtheta, (-1,) + (1,) * (jnp.ndim(areas) - 1))
    safe = jnp.where(areas > 0, areas, 1.0)
    return jnp.where(areas > 0, jnp.sqrt(2.0 * safe / dth), 0.0)
