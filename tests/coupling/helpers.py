"""Small coupled set-ups for the coupling tests (float64 is on, see tests/conftest.py)."""

from __future__ import annotations

import copy

import jax.numpy as jnp

from jaximplode.cases.registry import KINDS
from jaximplode.config import apply_overrides, resolve_case
from jaximplode.eos import MieGruneisen
from jaximplode.fluid import boundary as B
from jaximplode.fluid.model import FluidModel
from jaximplode.fluid.solver import FluidSolver
from jaximplode.grid import Grid, uniform_nodes


def water_solver(nr, nz, r1, z1, bcs=None, z0=0.0):
    """A 2D axisymmetric water solver on a uniform grid (closed box by default)."""
    grid = Grid((uniform_nodes(0.0, r1, nr), uniform_nodes(z0, z1, nz)), "axisymmetric")
    water = MieGruneisen(rho0=1000.0, C=1490.0, S1=1.79, S2=0.0, S3=0.0, gamma0=0.11, a=0.0)
    model = FluidModel((water,), ("water",), 2)
    bcs = bcs or ((B.Axis(), B.Wall()), (B.Wall(), B.Wall()))
    return FluidSolver(model, grid, bcs, cfl=0.5)


def water_at(solver, p, rho=1000.0, u=None):
    shape = solver.grid.shape
    z = jnp.zeros(shape)
    ur, uz = (z, z) if u is None else u
    q = jnp.stack([jnp.full(shape, rho), ur, uz, jnp.full(shape, p)])
    return solver.model.prim_to_cons(q)


# the coarse free-field set-up of the design-gradient tests (test_gradients.py)
COARSE_FREE_FIELD = (
    "grid.cell_size=0.0045",
    "mesh.n_theta=16",
    "mesh.n_z=9",
    "setup.domain_radius=0.15",
    "setup.domain_half_length=0.3",
    "grid.ratio=1.08",
    "loading.trigger_overpressure=0.05",
    "coupling.shell_substeps=3",
    "shell_contact.enabled=false",
)


def implosion_case(name="experiment", *sets):
    c = copy.deepcopy(resolve_case(KINDS["implosion"], name))
    apply_overrides(c, list(sets))
    return c
