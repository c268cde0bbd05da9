"""Uniform states stay uniform in every geometry; totals are conserved inside walls."""

import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode.eos import IdealGas, MieGruneisen
from jaximplode.fluid import boundary as B
from jaximplode.fluid.diagnostics import Sensors, reductions
from jaximplode.fluid.fill import Sphere, volume_fraction
from jaximplode.fluid.model import FluidModel
from jaximplode.fluid.solver import FluidSolver
from jaximplode.grid import Grid, progressive_nodes, uniform_nodes
from jaximplode.simulate import advance

GEOMS = [
    ("planar", 1),
    ("cylindrical", 1),
    ("spherical", 1),
    ("planar", 2),
    ("axisymmetric", 2),
    ("planar", 3),
]


def _grid(geom, nd, n=12):
    ax = [progressive_nodes([0.0, 0.5, 1.0], [n // 2, n // 2], [1.0, 1.1]) for _ in range(nd)]
    return Grid(tuple(ax), geom)


def _solver(grid, walls=True):
    model = FluidModel((MieGruneisen(), IdealGas(1.4)), ("water", "air"), grid.ndim)
    bcs = []
    for a in range(grid.ndim):
        lo = B.Axis() if (a == 0 and grid.radial) else B.Wall()
        bcs.append((lo, B.Wall()))
    return FluidSolver(model, grid, tuple(bcs))


def _state(solver, bubble):
    g, m = solver.grid, solver.model
    shape = g.shape
    if bubble:
        c = [0.0] * g.ndim if g.radial else [0.5] * g.ndim
        f = volume_fraction(g, Sphere(jnp.asarray(c), 0.3))
    else:
        f = jnp.full(shape, 0.3)
    a_w = jnp.clip(1 - f, 1e-6, 1 - 1e-6)
    p = 1e5 + 4e5 * (1 - a_w) if bubble else jnp.full(shape, 1e5)
    q = jnp.stack(
        [jnp.full(shape, 1000.0), jnp.full(shape, 1.2)] + [jnp.zeros(shape)] * g.ndim + [p, a_w]
    )
    return m.prim_to_cons(q)


@pytest.mark.parametrize("geom, nd", GEOMS)
def test_uniform_state_at_rest_stays_uniform(geom, nd):
    s = _solver(_grid(geom, nd))
    U0 = _state(s, bubble=False)
    # 30 steps, as the test below: one compile serves both
    st, _ = advance(s, s.init(U0), jnp.inf, Sensors(jnp.zeros((0, nd))), 30)
    assert int(st.result) == 0 and int(st.step) == 30
    q = s.model.cons_to_prim(st.U)
    # Round-off: the water energy density is ~10 p, over 30 steps of 3 stages.
    assert float(jnp.max(jnp.abs(q[s.model.i_E] / 1e5 - 1))) < 1e-10
    assert float(jnp.max(jnp.abs(q[s.model.i_mom : s.model.i_mom + nd]))) < 1e-9


@pytest.mark.parametrize("geom, nd", GEOMS)
def test_mass_and_energy_conserved_inside_walls(geom, nd):
    s = _solver(_grid(geom, nd))
    U0 = _state(s, bubble=True)
    sens = Sensors(jnp.zeros((0, nd)))
    r0 = reductions(s, U0, sens)
    st, _ = advance(s, s.init(U0), jnp.inf, sens, 30)
    assert int(st.result) == 0
    r1 = reductions(s, st.U, sens)
    q = s.model.cons_to_prim(st.U)
    assert float(jnp.max(jnp.abs(q[s.model.i_mom]))) > 1e-2  # the flow did move
    np.testing.assert_allclose(r1["mass"], r0["mass"], rtol=1e-12)
    np.testing.assert_allclose(r1["energy"], r0["energy"], rtol=1e-12)


def test_momentum_conserved_along_periodic_axis():
    g = Grid((uniform_nodes(0, 1, 16), uniform_nodes(0, 1, 16)), "axisymmetric")
    m = FluidModel((MieGruneisen(), IdealGas(1.4)), ("water", "air"), 2)
    s = FluidSolver(m, g, ((B.Axis(), B.Wall()), (B.Periodic(), B.Periodic())))
    q = m.cons_to_prim(_state(_solver(g), bubble=True))
    U0 = m.prim_to_cons(q.at[m.i_mom + 1].set(50.0))
    sens = Sensors(jnp.zeros((0, 2)))
    r0 = reductions(s, U0, sens)
    st, _ = advance(s, s.init(U0), jnp.inf, sens, 30)
    assert int(st.result) == 0
    r1 = reductions(s, st.U, sens)
    np.testing.assert_allclose(r1["momentum"][1], r0["momentum"][1], rtol=1e-12)
    np.testing.assert_allclose(r1["mass"], r0["mass"], rtol=1e-12)
