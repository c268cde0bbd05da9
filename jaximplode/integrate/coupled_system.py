"""The coupled shell and water as :class:`~jaximplode.integrate.AbstractSystem` s: mode (b)
(axisymmetric water, :class:`~jaximplode.coupling.coupled.CoupledSolver`) and mode (a)
(polar 3D water, :class:`~jaximplode.coupling.coupled_polar.PolarCoupledSolver`)."""

from __future__ import annotations

import equinox as eqx

from ..coupling.coupled import CoupledSolver, CoupledState
from ..coupling.coupled_polar import PolarCoupledSolver
from ..errors import InputError
from ..fluid.diagnostics import Sensors
from .base import AbstractSystem

__all__ = ["AbstractCoupledSystem", "CoupledSystem", "CoupledPolarSystem"]


class AbstractCoupledSystem(AbstractSystem):
    """What both coupled modes share: the solver's own step, stable step and reductions.
    The state is a :class:`~jaximplode.coupling.coupled.CoupledState`.

    - `step`: :meth:`CoupledSolver.step` (the fluid's CFL step, bounded by `n_sub` stable
      shell sub-steps, cut to land on `t1`).
    - `reductions`: :meth:`CoupledSolver.reductions` with the `sensors` (the dict of
      ``results.h5``'s coupled histories: ``t`` (s), ``sensors`` ``(ns,)`` (Pa), the
      energies (J), ``r_min`` (m), ...).
    - `fields`: ``(primitive fluid variables (nvar, *grid), shell node positions
      (n_theta, n_z, 3) (m))``.
    """

    solver: eqx.AbstractVar[CoupledSolver]
    sensors: eqx.AbstractVar[Sensors]

    def step(self, state: CoupledState, t1) -> CoupledState:
        return self.solver.step(state, t1)

    def stable_dt(self, state: CoupledState):
        return self.solver.time_step(state.fluid.U, state.R)[0]

    def reductions(self, state: CoupledState) -> dict:
        return self.solver.reductions(state, self.sensors)

    def time(self, state: CoupledState):
        return state.fluid.t

    def result(self, state: CoupledState):
        return state.fluid.result

    def fields(self, state: CoupledState):
        return self.solver.fluid.model.cons_to_prim(state.fluid.U), state.shell.x


class CoupledSystem(AbstractCoupledSystem):
    """Mode (b): the shell in axisymmetric water. **Arguments:** `solver` a
    :class:`~jaximplode.coupling.coupled.CoupledSolver` (not a polar one); `sensors`."""

    solver: CoupledSolver
    sensors: Sensors

    def __check_init__(self):
        if isinstance(self.solver, PolarCoupledSolver):
            raise InputError("solver", "PolarCoupledSolver", "a CoupledSolver (mode (b))")


class CoupledPolarSystem(AbstractCoupledSystem):
    """Mode (a): the shell in polar 3D water. **Arguments:** `solver` a
    :class:`~jaximplode.coupling.coupled_polar.PolarCoupledSolver` (built by
    :func:`~jaximplode.coupling.coupled_polar.to_polar`); `sensors` in ``(r, θ, z)``."""

    solver: PolarCoupledSolver
    sensors: Sensors

    def __check_init__(self):
        if not isinstance(self.solver, PolarCoupledSolver):
            raise InputError("solver", type(self.solver).__name__, "a PolarCoupledSolver")
