"""Cut-cell volume fractions are exact for the shapes they represent."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode.fluid.fill import Box, ClosedCurve, Cylinder, HalfSpace, Sphere, volume_fraction
from jaximplode.grid import Grid, progressive_nodes, uniform_nodes


def _total(grid, f):
    return float(jnp.sum(f * grid.volumes()) * grid.angular_factor)


@pytest.mark.parametrize(
    "geom, exact",
    [
        ("planar", 0.6),
        ("cylindrical", np.pi * 0.49),
        ("spherical", 4 / 3 * np.pi * 0.343),
    ],
)
def test_1d_intervals_exact(geom, exact):
    x = progressive_nodes([0.0, 0.33, 1.0], [7, 9], [1.0, 1.13])
    g = Grid((x,), geom)
    shape = Box([0.1], [0.7]) if geom == "planar" else Sphere([0.0], 0.7)
    assert _total(g, volume_fraction(g, shape)) == pytest.approx(exact, rel=1e-12)


def _polygon_area(nodes, axi):
    x, y = nodes[:, 0], nodes[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    if not axi:
        return 0.5 * np.sum(x * yn - xn * y)
    # Pappus: volume per radian = ∮ r^2/2 dz.
    return np.sum((yn - y) * (x * x + x * xn + xn * xn) / 6.0)


def test_2d_polygon_fraction_is_exact_planar_and_axisymmetric():
    rng = np.random.default_rng(0)
    th = np.sort(rng.uniform(0, 2 * np.pi, 40))
    rad = 0.3 + 0.1 * rng.uniform(size=40)
    nodes = np.stack([0.5 + rad * np.cos(th), 0.1 + rad * np.sin(th)], axis=1)
    x = progressive_nodes([0.0, 0.4, 1.0], [13, 11], [1.0, 1.1])
    y = progressive_nodes([-0.5, 0.6], [17], [0.95])
    for geom, axi in (("planar", False), ("axisymmetric", True)):
        g = Grid((x, y), geom)
        f = volume_fraction(g, ClosedCurve(nodes))
        assert float(f.min()) >= 0 and float(f.max()) <= 1
        exact = _polygon_area(nodes, axi) * (2 * np.pi if axi else 1.0)
        assert _total(g, f) == pytest.approx(exact, rel=1e-12)


def test_2d_primitives():
    g = Grid((uniform_nodes(0, 1, 20), uniform_nodes(-1, 1, 30)), "axisymmetric")
    f = volume_fraction(g, Cylinder([0.0, 0.0], 0.35, z0=-0.2, z1=0.45))
    assert _total(g, f) == pytest.approx(np.pi * 0.35**2 * 0.65, rel=1e-12)
    gp = Grid((uniform_nodes(0, 1, 20), uniform_nodes(-1, 1, 30)))
    f = volume_fraction(gp, HalfSpace([1.0, 1.0], 0.5))
    assert _total(gp, f) == pytest.approx(1.0, rel=1e-12)
    s = Sphere([0.0, 0.1], 0.5, segments=4096)
    f = volume_fraction(g, s)
    # An inscribed 4096-gon of revolution: within 1e-6 of the sphere.
    assert _total(g, f) == pytest.approx(4 / 3 * np.pi * 0.125, rel=1e-6)


def test_3d_box_exact_and_sphere_converges():
    g = Grid(tuple(uniform_nodes(0, 1, 12) for _ in range(3)))
    f = volume_fraction(g, Box([0.1, 0.2, 0.3], [0.55, 0.9, 0.62]))
    assert _total(g, f) == pytest.approx(0.45 * 0.7 * 0.32, rel=1e-12)
    errs = []
    for s in (4, 8):
        f = volume_fraction(g, Sphere([0.5, 0.5, 0.5], 0.3), supersample=s)
        errs.append(abs(_total(g, f) / (4 / 3 * np.pi * 0.027) - 1))
    assert errs[1] < errs[0] and errs[1] < 5e-3


def test_fraction_is_differentiable_in_the_shape():
    g = Grid((uniform_nodes(0, 1, 20), uniform_nodes(-1, 1, 30)), "axisymmetric")
    vol = lambda r: (
        jnp.sum(volume_fraction(g, Sphere(jnp.stack([0.0, 0.1]), r, 2048)) * g.volumes())
        * 2
        * jnp.pi
    )
    dv = jax.grad(vol)(0.4)
    area = 4 * np.pi * 0.4**2
    assert float(dv) == pytest.approx(area, rel=1e-4)
