"""The fluid alone as an :class:`~jaximplode.integrate.AbstractSystem`."""

from __future__ import annotations

import jax.numpy as jnp

from ..fluid.diagnostics import Sensors, reductions
from ..fluid.solver import FluidSolver, FluidState
from .base import AbstractSystem

__all__ = ["FluidSystem"]


class FluidSystem(AbstractSystem):
    """A :class:`~jaximplode.fluid.solver.FluidSolver` with its pressure `sensors`.

    **Arguments:** `solver`; `sensors` a :class:`~jaximplode.fluid.diagnostics.Sensors`
    (default: none). The state is a :class:`~jaximplode.fluid.solver.FluidState`.

    - `step`: :meth:`FluidSolver.step` (its CFL or prescribed step, cut to land on `t1`).
    - `reductions`: :func:`jaximplode.fluid.diagnostics.reductions`: ``sensors`` ``(ns,)``
      (Pa), ``fluid_kinetic`` (J), ``mass`` ``(n_materials,)`` (kg), ``momentum``
      ``(ndim,)`` (kg m/s), ``energy`` (J), ``volume`` ``(n_materials,)`` (m^3),
      ``max_speed`` (m/s), ``min_pressure`` (Pa).
    - `fields`: the primitive variables ``(nvar, *grid)`` (:meth:`FluidModel.cons_to_prim`).
    """

    solver: FluidSolver
    sensors: Sensors

    def __init__(self, solver: FluidSolver, sensors: Sensors | None = None):
        self.solver = solver
        if sensors is None:
            sensors = Sensors(jnp.zeros((0, solver.grid.ndim), solver.grid.nodes[0].dtype))
        self.sensors = sensors

    def step(self, state: FluidState, t1) -> FluidState:
        return self.solver.step(state, t1)

    def stable_dt(self, state: FluidState):
        return self.solver.time_step(state.U)

    def reductions(self, state: FluidState) -> dict:
        return reductions(self.solver, state.U, self.sensors)

    def time(self, state: FluidState):
        return state.t

    def result(self, state: FluidState):
        return state.result

    def fields(self, state: FluidState):
        return self.solver.model.cons_to_prim(state.U)
