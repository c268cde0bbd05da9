"""The coupled implosion (mode (b): the 3D shell in axisymmetric water) as a traced function
of its parameters.

:func:`coupled_solver` assembles the :class:`~jaximplode.coupling.CoupledSolver`, its
initial :class:`~jaximplode.coupling.CoupledState` and the
:class:`~jaximplode.fluid.diagnostics.Sensors` from :class:`~jaximplode.params.Params` and a
:class:`~jaximplode.discretisation.Discretisation`: the fluid grid
(:func:`~jaximplode.builders.fluid_nodes`), the water's EOS, the loading boundary's trigger,
the shell (:func:`~jaximplode.builders.shell_model`) moved into the fluid's frame, the row and
column maps between them, the added mass, the elastic confinement and the water at rest at
the hold pressure. All of it traced in every leaf of ``Params``; shapes, counts and the
shell's sub-step count come from the discretisation.

The row-column maps (:func:`~jaximplode.coupling.column_maps`, the caps' columns) depend on
the counts alone: the caps lie on fluid nodes and the cells between them are uniform, so the
fraction of each fluid cell that each shell segment covers does not change with the tube's
length. Under a trace they are built from the counts (an index-space grid); with host
parameters from the grid itself, as the case builder does.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..errors import InputError
from ..params import Params
from .grid import fluid_nodes
from .shell import shell_model

__all__ = ["coupled_solver"]

_LIMITERS = ("van-leer", "minmod", "mc")


def _is_concrete(*xs) -> bool:
    return not any(isinstance(v, jax.core.Tracer) for v in jax.tree.leaves(xs))


def _index_nodes(disc):
    """An index-space axial grid with the counts of `disc` (uniform cells of width 1):
    ``(z_nodes, z_a, length)`` for the count-only row-column maps."""
    zc = np.cumsum((0,) + tuple(disc.z_cells)).astype(float)
    seg = 0 if disc.setup == "semi-confined" else (1 if disc.graded_z else 0)
    # the tube is segment 1 of the semi-confined layout (base, tube, refined[, graded]) and
    # of the free field's (refined, tube, refined) core, after a graded segment if present
    seg = 1 if disc.setup == "semi-confined" else seg + 1
    z_a, z_b = zc[seg], zc[seg + 1]
    return np.arange(zc[-1] + 1.0), z_a, z_b - z_a


def _water_at(water, p):
    from ..cases.implosion_kind import water_density_at

    return water_density_at(water, p)


def coupled_solver(
    params: Params, disc, shell_x0, shell_hist0, p_hold, *, nodes=None, reference=None
):
    """``(CoupledSolver, CoupledState, Sensors)`` for `params` at `disc`: the shell starts at
    `shell_x0` (m, ``(n_theta, n_z, 3)`` in its own frame, e.g. the predictor's pre-collapse
    equilibrium) with plastic history `shell_hist0`, the water at rest at `p_hold` (Pa,
    absolute).

    `nodes`: optional host ``(r_nodes, z_nodes, z_a, z_b)`` to use instead of
    :func:`fluid_nodes`. `reference`: optional host function ``(shell, z_a) -> (shell, x0,
    x_lo)`` replacing the shell (in the fluid's frame) and its start, e.g. the float32 run's
    exact reference metrics and split start of
    :func:`jaximplode.cases.implosion_kind.build_coupled`."""
    from ..cases.fluid_kind import RIEMANN_SOLVERS
    from ..coupling import AddedMass, CoupledSolver, column_maps
    from ..coupling.caps import CapColumns
    from ..coupling.confinement import ElasticConfinement, lame_compliance
    from ..fluid import boundary as B
    from ..fluid.diagnostics import Sensors
    from ..fluid.model import FluidModel
    from ..fluid.reconstruction import MUSCL, FirstOrder, Minmod, MonotonizedCentral, VanLeer
    from ..fluid.solver import FluidSolver
    from ..grid import Grid
    from ..shell.dynamics import init_state

    if disc.fluid != "axisymmetric":
        raise InputError("coupling.fluid", disc.fluid, '"axisymmetric" (mode (b))')
    if disc.limiter not in _LIMITERS:
        raise InputError("numerics.limiter", disc.limiter, ", ".join(_LIMITERS))
    if disc.reconstruction not in ("muscl", "first-order"):
        raise InputError("numerics.reconstruction", disc.reconstruction, "muscl, first-order")
    dt_ = jnp.float64 if disc.dtype == "float64" else jnp.float32
    cast = lambda v: jnp.asarray(v, dt_)
    rn, zn, za, zb = fluid_nodes(params, disc) if nodes is None else nodes
    grid = Grid((cast(rn), cast(zn)), "axisymmetric")
    water = jax.tree.map(lambda v: cast(v) if eqx.is_inexact_array(v) else v, params.water)
    model = FluidModel((water,), ("water",), 2)
    ld = params.loading
    p_hold = cast(p_hold)
    times = jnp.stack([cast(0.0), cast(ld.trigger_time)])
    p_t = p_hold * jnp.stack([cast(1.0), cast(1.0 + ld.trigger_overpressure)])
    if disc.setup == "semi-confined":
        top = (
            B.Reservoir(p_res=p_t, times=times)
            if disc.open_end == "reservoir"
            else B.PressureInlet(p_far=p_t, times=times)
        )
        bcs = ((B.Axis(), B.Wall()), (B.Wall(), top))
    else:
        far = B.PressureInlet(p_far=p_t, times=times)
        bcs = ((B.Axis(), far), (far, far))
    lim = {"van-leer": VanLeer, "minmod": Minmod, "mc": MonotonizedCentral}[disc.limiter]
    rec = MUSCL(lim()) if disc.reconstruction == "muscl" else FirstOrder()
    fluid = FluidSolver(
        model, grid, bcs, reconstruction=rec, riemann=RIEMANN_SOLVERS[disc.riemann](), cfl=disc.cfl
    )
    # the shell, in the fluid's frame (its axis the fluid's axis, its low cap at z_a)
    shell = shell_model(params, disc)
    shift = jnp.stack([cast(0.0), cast(0.0), cast(za)])
    shell = eqx.tree_at(lambda m: m.X, shell, shell.X + shift)
    x0 = cast(shell_x0) + shift
    x_lo = None
    if reference is not None:
        shell, x0, x_lo = reference(shell, za)
    hist0 = jax.tree.map(cast, shell_hist0)
    L = params.tube.length
    if _is_concrete(zn, za, L):
        Wc, Wr, _, _ = column_maps(zn, za, L, shell.n_z)
        caps_nodes = (zn, za, L)
    else:
        zi, zai, Li = _index_nodes(disc)
        Wc, Wr, _, _ = column_maps(zi, zai, Li, shell.n_z)
        caps_nodes = (zi, zai, Li)
    am = AddedMass.build(shell, water.rho0, enabled=disc.added_mass)
    n_sub = disc.shell_substeps
    if n_sub <= 0:
        if not _is_concrete(params, zn):
            raise InputError(
                "coupling.shell_substeps",
                n_sub,
                ">= 1 for a traced build (the count is static: see Discretisation.with_substeps)",
            )
        dtf = disc.cfl * float(np.min(np.diff(np.asarray(zn)))) / float(water.C)
        dts = float(shell.stable_dt(disc.shell_safety))
        n_sub = max(1, math.ceil(dtf / dts))
    caps = CapColumns.build(*caps_nodes, shell.X) if disc.cap_load == "columns" else None
    conf = None
    if disc.setup == "semi-confined" and disc.confinement_wall == "elastic":
        cf = params.confinement
        a, h = 0.5 * cf.inner_diameter, cf.wall_thickness
        if _is_concrete(cf):  # the checks of the case's numbers
            conf = ElasticConfinement.tube(a, h, cf.wall_E, cf.wall_nu, cf.wall_rho)
        else:
            b = a + h
            conf = ElasticConfinement(
                lame_compliance(a, b, cf.wall_E, cf.wall_nu),
                cf.wall_rho * (b * b - a * a) / (2.0 * a),
            )
        conf = jax.tree.map(lambda v: cast(v) if eqx.is_inexact_array(v) else v, conf)
    cs = CoupledSolver(
        fluid,
        shell,
        cast(za),
        cast(Wc),
        cast(Wr),
        am,
        cast(disc.shell_safety),
        n_sub=n_sub,
        phi_mix=disc.phi_mix,
        confinement=conf,
        caps=caps,
    )
    rho_w = _water_at(water, p_hold)
    q = jnp.stack(
        [
            jnp.full(grid.shape, rho_w, dt_),
            jnp.zeros(grid.shape, dt_),
            jnp.zeros(grid.shape, dt_),
            jnp.full(grid.shape, p_hold, dt_),
        ]
    )
    U0 = model.prim_to_cons(q)
    s0 = init_state(
        shell, cs.station_load(jnp.full(grid.shape[1:], p_hold)), x0=x0, dt=1e-7, hist0=hist0
    )
    state = cs.init(U0, s0, x_lo=x_lo)
    return cs, state, Sensors(cast(params.sensors), disc.sensor_names)
