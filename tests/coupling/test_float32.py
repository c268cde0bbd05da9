"""float32 round-off: water at rest stays at rest, and the wall velocity is not quantised.

Water's stiffness makes one float32 rounding of its density (6.1e-5 kg/m^3 at 1000 kg/m^3)
a pressure step of ``rho0 C^2 * 2^-24 ... 2^-23`` ≈ 135 Pa. An update that rounds the state
where nothing changes therefore walks the pressure by that quantum: SSP-RK3's convex form
(``3U/4 + U/4``, ``U/3 + 2U/3``) and the embedded boundary's round trip through extensive
amounts (``U V / V``) moved a uniform state at rest by 13 kPa in 800 steps on the
experiment's grid, and the validation runs' float32 and float64 results apart by 1.2 %.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode.cases import implosion_kind as IK
from jaximplode.coupling.coupled import station_area_change, station_areas
from jaximplode.eos import MieGruneisen
from jaximplode.fluid import boundary as B
from jaximplode.fluid.model import FluidModel
from jaximplode.fluid.solver import FluidSolver
from jaximplode.grid import Grid, uniform_nodes

from .helpers import implosion_case

P0 = 3.69e6  # Pa, the experiment's hydrostatic level
STEPS = 400


def _quantum(water):
    """Pressure step (Pa) of one float32 rounding unit of the density at rho0."""
    ulp = float(np.spacing(np.float32(float(water.rho0))))
    return float(water.rho0) * float(water.C) ** 2 * ulp / float(water.rho0)


def _f32(tree):
    return jax.tree.map(
        lambda v: jnp.asarray(v, jnp.float32) if isinstance(v, jax.Array) else v, tree
    )


def test_water_at_rest_stays_at_rest_in_float32():
    """The plain solver, axisymmetric, 400 SSP-RK3 steps: the pressure stays within one
    density quantum of where it started (the convex form walked it by tens of quanta)."""
    with jax.enable_x64(False):
        water = _f32(MieGruneisen())
        r = jnp.asarray(uniform_nodes(0.0, 0.09, 24), jnp.float32)
        z = jnp.asarray(uniform_nodes(0.0, 0.3, 80), jnp.float32)
        grid = Grid((r, z), "axisymmetric")
        model = FluidModel((water,), ("water",), 2)
        solver = FluidSolver(model, grid, ((B.Axis(), B.Wall()), (B.Wall(), B.Wall())))
        rho = 1000.0 + P0 / float(water.C) ** 2
        q = jnp.stack(
            [
                jnp.full(grid.shape, rho),
                jnp.zeros(grid.shape),
                jnp.zeros(grid.shape),
                jnp.full(grid.shape, P0),
            ]
        ).astype(jnp.float32)
        U0 = model.prim_to_cons(q)
        p0 = np.asarray(model.cons_to_prim(U0)[model.i_E])

        @jax.jit
        def run(s):
            def body(s, _):
                return solver.step(s, jnp.asarray(1.0, jnp.float32)), None

            return jax.lax.scan(body, s, None, length=STEPS)[0]

        s = run(solver.init(U0))
        assert s.U.dtype == jnp.float32
        p = np.asarray(model.cons_to_prim(s.U)[model.i_E])
    drift = float(np.max(np.abs(p - p0)))
    print(
        f"\nplain solver, float32, {STEPS} steps: max drift {drift:.2f} Pa "
        f"(quantum {_quantum(water):.1f} Pa)"
    )
    assert drift < _quantum(water)


# the 3.81 mm grid (the experiment's default, where the pooled cut cells drifted) runs in
# CI; the 4.5 mm one (the CI collapse's grid) is slow, to keep CI in time
@pytest.mark.parametrize("cell", [pytest.param(0.0045, marks=pytest.mark.slow), 0.00381])
def test_embedded_boundary_keeps_water_at_rest_in_float32(cell):
    """The coupled fluid step with the CI tube as a fixed body (no trigger), 400 steps. The
    cut cells' noise reaches the neighbours as sound: measured 2 quanta in the full cells
    and 2 in all, where the convex form with the extensive round trip gave 77 in both
    (10.4 kPa). With 4.5 mm cells the cut cells (88 % water) stand alone; with 3.81 mm
    (D/10, the tube's outer radius on a cell face) they are 27 % water and pooled with the
    next cell out, whose pooled average ``sum(Q) / sum(V)`` rounded every stage until the
    mixing was written about the pool's state (8 quanta, 1.06 kPa, in the full cells). The
    bound is that this noise stays at a few quanta."""
    case = implosion_case(
        "experiment",
        f"grid.cell_size={cell}",
        "mesh.n_theta=16",
        "mesh.n_z=9",
        "setup.confinement_length=0.7",
        "loading.trigger_overpressure=0.0",
    )
    with jax.enable_x64(False):
        pred = IK.predict(case)
        sp = pred.state_at_peak
        cs, st, _ = IK.build_coupled(
            case, "float32", sp.x, sp.hist, pred.collapse_pressure_absolute
        )
        R = st.R
        geo = cs.geometry(R)
        dt = cs.time_step(st.fluid.U, R)[0]

        @jax.jit
        def run(U):
            def body(U, i):
                t = i.astype(U.dtype) * dt
                return cs.advance_fluid(U, t, R, R, jnp.zeros_like(R), dt)[0], None

            return jax.lax.scan(body, U, jnp.arange(STEPS))[0]

        m = cs.fluid.model
        U = run(st.fluid.U)
        assert U.dtype == jnp.float32
        p0 = np.asarray(m.cons_to_prim(st.fluid.U)[m.i_E])
        p = np.asarray(m.cons_to_prim(U)[m.i_E])
    phi = np.asarray(geo.phi)
    full = phi >= 1.0
    d_full = float(np.max(np.abs(p - p0)[full]))
    d_cut = float(np.max(np.abs(p - p0)[phi > 0]))
    q = _quantum(cs.fluid.model.materials[0])
    pooled = int(np.sum((phi > 0) & (phi < 0.5)))
    print(
        f"\nembedded, float32, {cell * 1e3:.2f} mm cells ({pooled} pooled cut cells), "
        f"{STEPS} steps: full cells {d_full:.2f} Pa, all {d_cut:.1f} Pa"
    )
    assert d_full < 3 * q
    assert d_cut < 6 * q


def test_wall_velocity_area_change_is_exact_in_float32():
    """The rows' area change from the displacement, against the float64 difference of the
    areas: the float32 difference of two rounded areas is off by percent for a one-step
    displacement (1 um), the expansion by far less."""
    th = np.linspace(0.0, 2 * np.pi, 32, endpoint=False)
    x = np.zeros((32, 5, 3))
    x[..., 0] = 0.019 * np.cos(th)[:, None]
    x[..., 1] = 0.019 * np.sin(th)[:, None]
    d = np.random.default_rng(0).normal(size=x.shape) * 1e-6
    exact = np.asarray(
        station_areas(None, jnp.asarray(x + d)) - station_areas(None, jnp.asarray(x))
    )
    x32, d32 = jnp.asarray(x, jnp.float32), jnp.asarray(d, jnp.float32)
    naive = np.asarray(station_areas(None, x32 + d32) - station_areas(None, x32))
    ours = np.asarray(station_area_change(x32, d32))
    err_naive = np.max(np.abs(naive - exact)) / np.max(np.abs(exact))
    err_ours = np.max(np.abs(ours - exact)) / np.max(np.abs(exact))
    print(f"\narea change, float32: difference of areas {err_naive:.1e}, expansion {err_ours:.1e}")
    assert err_ours < 1e-4
    assert err_naive > 10 * err_ours  # the case the expansion exists for


@pytest.mark.slow  # 26 s; slow to keep CI in time
def test_float32_coupled_start_has_the_float64_strains():
    """The float32 coupled run starts from the float64 predictor's equilibrium with the
    same strains: the reference metrics are the float64 ones and the start keeps its
    low-order part (``CoupledState.x_lo``), from which the strains' stencils are taken
    apart (``ShellModel.strains(x, x_lo=...)``). Rounding the shifted positions instead gave
    a strain error of 7.6e-6, 0.9 % of the largest strain (the specimen, measured)."""
    # free end rings: the cheaper predictor path (bifurcation and a short dynamic run); the
    # start's float32 strains do not depend on the end condition
    case = implosion_case("experiment", "mesh.n_theta=16", "mesh.n_z=9", "ends.condition=free")
    pred = IK.predict(case)
    sp = pred.state_at_peak
    p = pred.collapse_pressure_absolute
    cs64, st64, _ = IK.build_coupled(case, "float64", sp.x, sp.hist, p)
    em64 = np.asarray(cs64.shell.strains(st64.shell.x)[0])
    with jax.enable_x64(False):
        cs, st, _ = IK.build_coupled(case, "float32", sp.x, sp.hist, p)
        assert st.shell.x.dtype == jnp.float32
        em_split = np.asarray(cs.shell.strains(st.shell.x, x_lo=st.x_lo)[0], float)
        em_round = np.asarray(cs.shell.strains(st.shell.x + st.x_lo)[0], float)
    e_split = float(np.max(np.abs(em_split - em64)))
    e_round = float(np.max(np.abs(em_round - em64)))
    scale = float(np.max(np.abs(em64)))
    print(
        f"\nfloat32 start strain error: split {e_split:.1e}, rounded {e_round:.1e}, "
        f"largest strain {scale:.1e}"
    )
    assert e_split < 1e-3 * scale
    assert e_round > 10 * e_split
