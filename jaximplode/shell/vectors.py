"""Small vector kernels of the shell: dot and cross products, norms with a floor, and the
point-segment and point-triangle distances of the self-contact.

The distance kernels take component tuples ``(x, y, z)`` of broadcastable arrays rather than
arrays with a trailing axis of 3, which vectorises poorly on the CPU. The point-triangle
distance is the normal distance where the projection falls inside the triangle (tested by the
signs of the three edge cross products against the normal), else the nearest edge (Ericson
2005, *Real-Time Collision Detection*, ch. 5). Squared distances are floored at the dtype's
smallest normal number, so a zero distance has a zero gradient, not 0/0.
All lengths m.
"""

from __future__ import annotations

import jax.numpy as jnp

__all__ = [
    "cross",
    "dot",
    "safe_norm",
    "unit",
    "triple",
    "point_segment_distance",
    "point_triangle_distance",
]


def cross(a, b):
    """Cross product of vectors ``(..., 3)`` along the last axis (units of a times b)."""
    return jnp.cross(a, b)


def dot(a, b):
    """Dot product of vectors ``(..., 3)`` along the last axis (units of a times b)."""
    return jnp.sum(a * b, axis=-1)


def safe_norm(a):
    """Euclidean norm along the last axis, floored at sqrt(tiny) (units of a)."""
    return jnp.sqrt(jnp.maximum(dot(a, a), jnp.finfo(a.dtype).tiny))


def unit(a):
    """`a` ``(..., 3)`` scaled to unit length along the last axis (dimensionless)."""
    return a / safe_norm(a)[..., None]


def triple(p, q, r):
    """Scalar triple product ``p . (q x r)`` (m^3 for positions in m)."""
    return dot(p, cross(q, r))


def _sub3(a, b):
    return tuple(u - v for u, v in zip(a, b, strict=True))


def _dot3(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross3(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def point_segment_distance(q, a, b):
    """Distance (m) from points `q` to the segments ``[a, b]``, all component tuples
    ``(x, y, z)`` (broadcast)."""
    e, w = _sub3(b, a), _sub3(q, a)
    tiny = jnp.finfo(e[0].dtype).tiny
    u = jnp.clip(_dot3(w, e) / jnp.maximum(_dot3(e, e), tiny), 0.0, 1.0)
    r = tuple(wi - u * ei for wi, ei in zip(w, e, strict=True))
    return jnp.sqrt(jnp.maximum(_dot3(r, r), tiny))


def point_triangle_distance(q, a, b, c):
    """Distance (m) from points `q` to the triangles ``(a, b, c)``, all component tuples
    ``(x, y, z)`` (broadcast): the normal distance where the projection falls inside, else
    the nearest edge."""
    ab, bc, ca = _sub3(b, a), _sub3(c, b), _sub3(a, c)
    n = _cross3(ab, _sub3(c, a))
    nn = _dot3(n, n)
    tiny = jnp.finfo(nn.dtype).tiny
    inside = (
        (_dot3(_cross3(ab, _sub3(q, a)), n) >= 0.0)
        & (_dot3(_cross3(bc, _sub3(q, b)), n) >= 0.0)
        & (_dot3(_cross3(ca, _sub3(q, c)), n) >= 0.0)
        & (nn > tiny)
    )
    dn = jnp.abs(_dot3(_sub3(q, a), n)) / jnp.sqrt(jnp.maximum(nn, tiny))
    de = jnp.minimum(
        jnp.minimum(point_segment_distance(q, a, b), point_segment_distance(q, b, c)),
        point_segment_distance(q, c, a),
    )
    return jnp.where(inside, dn, de)
