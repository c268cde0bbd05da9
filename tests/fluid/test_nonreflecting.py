"""A pressure pulse leaving through the non-reflecting boundary reflects < 2 %."""

import jax.numpy as jnp
import numpy as np

from jaximplode.eos import MieGruneisen
from jaximplode.fluid import boundary as B
from jaximplode.fluid.model import FluidModel
from jaximplode.fluid.solver import FluidSolver
from jaximplode.grid import Grid, uniform_nodes
from tests.fluid.helpers import run_to

P0, AMP, C = 1e5, 1e4, 1490.0


def _pulse_reflection(grid, axis):
    nd = grid.ndim
    m = FluidModel((MieGruneisen(),), ("water",), nd)
    bcs = []
    for a in range(nd):
        if a == axis:
            bcs.append((B.Wall(), B.Characteristic(P0)))
        else:
            bcs.append((B.Axis() if (a == 0 and grid.radial) else B.Wall(), B.Wall()))
    s = FluidSolver(m, grid, tuple(bcs), cfl=0.4)
    x = grid.centres(axis)
    shape = [1] * nd
    shape[axis] = -1
    x = x.reshape(shape)
    w = MieGruneisen()
    # A right-going simple wave: p' = Z u' (Z = rho0 c), Gaussian at x = 0.3 m.
    dp = AMP * jnp.exp(-(((x - 0.3) / 0.03) ** 2)) * jnp.ones(grid.shape)
    c0 = float(w.sound_speed(jnp.asarray(1000.0), jnp.asarray(P0)))
    rho = 1000.0 + dp / c0**2
    u = jnp.zeros((nd,) + grid.shape).at[axis].set(dp / (rho * c0))
    q = jnp.concatenate([rho[None], u, (P0 + dp)[None]], axis=0)
    U0 = m.prim_to_cons(q)
    # Incident peak reaches x = 1 at ~0.7/c; the reflection would be back at x ~ 0.6 by 1.1/c.
    st, _ = run_to(s, U0, 1.1 / c0)
    p = np.asarray(m.cons_to_prim(st.U)[m.i_E]) - P0
    return np.max(np.abs(p)) / AMP


def test_pulse_1d_planar_leaves_without_reflection():
    r = _pulse_reflection(Grid((uniform_nodes(0.0, 1.0, 200),)), 0)
    print("1D reflected fraction", r)
    assert r < 0.02


def test_pulse_2d_axisymmetric_normal_incidence_leaves_without_reflection():
    g = Grid((uniform_nodes(0.0, 0.1, 4), uniform_nodes(0.0, 1.0, 200)), "axisymmetric")
    r = _pulse_reflection(g, 1)
    print("2D axisymmetric reflected fraction", r)
    assert r < 0.02


def test_pressure_ramp_through_nonreflecting_face_loads_the_domain_quasistatically():
    """A slow ramp 0.1 -> 2 MPa over 10 acoustic transits, applied through the
    non-reflecting face, brings a closed water column to the applied pressure."""
    g = Grid((uniform_nodes(0.0, 1.0, 100),))
    m = FluidModel((MieGruneisen(),), ("water",), 1)
    ramp = B.PressureInlet(jnp.asarray([P0, 2e6, 2e6]), jnp.asarray([0.0, 7e-3, 1.0]))
    s = FluidSolver(m, g, ((B.Wall(), ramp),))
    x = g.centres(0)
    q = jnp.stack([jnp.full_like(x, 1000.0), 0 * x, jnp.full_like(x, P0)])
    st, hist = run_to(s, m.prim_to_cons(q), 9e-3)
    p = np.asarray(m.cons_to_prim(st.U)[m.i_E])
    print("wall pressure / applied", p[0] / 2e6)
    assert abs(p[0] / 2e6 - 1) < 0.01 and abs(p[-1] / 2e6 - 1) < 0.01


def test_wall_driven_into_water_gives_rho_c_w():
    """Piston at speed w into water at rest: p - p0 = rho0 Us w with Us = C + S1 w
    (the acoustic limit rho0 c w)."""
    w = 1.0
    g = Grid((uniform_nodes(0.0, 1.0, 200),))
    m = FluidModel((MieGruneisen(),), ("water",), 1)
    s = FluidSolver(m, g, ((B.Wall(velocity=w), B.Characteristic(P0)),))
    x = g.centres(0)
    q = jnp.stack([jnp.full_like(x, 1000.0), 0 * x, jnp.full_like(x, P0)])
    st, _ = run_to(s, m.prim_to_cons(q), 0.4 / 1490.0)
    p = np.asarray(m.cons_to_prim(st.U)[m.i_E])
    dp = np.median(p[5:100]) - P0
    print("p - p0 =", dp, "rho c w =", 1000 * 1490 * w)
    assert abs(dp / (1000 * 1490 * w) - 1) < 0.02
    assert abs(dp / (1000 * (1490 + 1.79 * w) * w) - 1) < 0.005
