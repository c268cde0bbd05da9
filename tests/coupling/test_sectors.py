"""Sector areas of a cross-section against an independent polygon clipping (Sutherland &
Hodgman, Commun. ACM 17, 1974: a polygon clipped to a convex wedge), their sum, and their
gradient against central differences."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode.coupling.sectors import equivalent_radii, sector_areas


def _clip_half_plane(poly, normal):
    """The part of `poly` ``(m, 2)`` with ``normal . x >= 0`` (a line through the origin)."""
    out = []
    m = len(poly)
    for i in range(m):
        P, Q = poly[i], poly[(i + 1) % m]
        dP, dQ = normal @ P, normal @ Q
        if dP >= 0:
            out.append(P)
        if (dP >= 0) != (dQ >= 0):
            s = dP / (dP - dQ)
            out.append(P + s * (Q - P))
    return np.asarray(out).reshape(-1, 2)


def _shoelace(poly):
    if len(poly) < 3:
        return 0.0
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)


def reference_sector_areas(poly, theta_nodes):
    areas = []
    for a, b in zip(theta_nodes[:-1], theta_nodes[1:], strict=True):
        assert b - a < np.pi
        # left of the ray at a, right of the ray at b
        p = _clip_half_plane(poly, np.array([-np.sin(a), np.cos(a)]))
        p = _clip_half_plane(p, np.array([np.sin(b), -np.cos(b)]))
        areas.append(_shoelace(p))
    return np.asarray(areas)


def ellipse(n, a, b, c=(0.0, 0.0), rot=0.3):
    s = 2 * np.pi * np.arange(n) / n
    x, y = a * np.cos(s), b * np.sin(s)
    cr, sr = np.cos(rot), np.sin(rot)
    return np.stack([cr * x - sr * y + c[0], sr * x + cr * y + c[1]], axis=-1)


def crescent(n):
    """A thick arc (radii 10-20 mm about (15 mm, 0), open towards the axis): rays from the
    axis cross it up to four times, so it is not star-shaped about the axis."""
    s = np.linspace(-0.8 * np.pi, 0.8 * np.pi, n)
    outer = np.stack([0.02 * np.cos(s), 0.02 * np.sin(s)], -1)
    inner = np.stack([0.01 * np.cos(s[::-1]), 0.01 * np.sin(s[::-1])], -1)
    return np.concatenate([outer, inner]) + np.array([0.015, 0.0])


@pytest.mark.parametrize(
    "poly",
    [ellipse(48, 0.02, 0.012), ellipse(40, 0.02, 0.01, c=(0.004, -0.003)), crescent(40)],
    ids=["ellipse", "off-centre", "crescent"],
)
def test_sector_areas_match_polygon_clipping(poly):
    nodes = np.linspace(0.0, 2 * np.pi, 17) + 0.1
    got = np.asarray(sector_areas(jnp.asarray(poly), jnp.asarray(nodes)))
    ref = reference_sector_areas(poly, nodes)
    total = _shoelace(poly)
    assert abs(np.sum(got) / total - 1) < 1e-12
    assert np.max(np.abs(got - ref)) < 1e-12 * total, np.max(np.abs(got - ref)) / total


def test_batch_axes_and_equivalent_radius_of_a_circle():
    n = 720
    s = 2 * np.pi * (np.arange(n) + 0.5) / n
    rows = np.stack([np.stack([r * np.cos(s), r * np.sin(s)], -1) for r in (0.01, 0.02)], 1)
    nodes = jnp.linspace(0.0, 2 * np.pi, 9)
    A = sector_areas(jnp.asarray(rows), nodes)
    assert A.shape == (8, 2)
    R = np.asarray(equivalent_radii(A, jnp.diff(nodes)))
    # a regular 720-gon's area is that of the circle times sin(2π/n) n / 2π
    f = np.sqrt(np.sin(2 * np.pi / n) * n / (2 * np.pi))
    np.testing.assert_allclose(R, np.array([[0.01, 0.02]] * 8) * f, rtol=1e-9)


def test_sector_area_gradient_matches_central_differences():
    poly = jnp.asarray(ellipse(24, 0.02, 0.013, c=(0.002, 0.001)))
    nodes = jnp.linspace(0.0, 2 * np.pi, 13) + 0.05
    p = jnp.asarray(np.random.default_rng(0).uniform(1.0, 2.0, 12))
    f = lambda x: jnp.sum(p * sector_areas(x, nodes))
    g = np.asarray(jax.grad(f)(poly))
    rng = np.random.default_rng(1)
    for _ in range(6):
        d = jnp.asarray(rng.normal(size=poly.shape)) * 1e-3
        h = 1e-4
        fd = (f(poly + h * d) - f(poly - h * d)) / (2 * h)
        assert abs(float(fd) - float(np.sum(g * np.asarray(d)))) < 1e-8 * abs(float(fd))
