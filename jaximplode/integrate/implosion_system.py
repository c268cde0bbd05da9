"""The coupled implosion as a system of its parameters: :class:`ImplosionSystem`.

A :class:`~jaximplode.integrate.CoupledSystem` holds a built solver, whose physical numbers
are fixed leaves. An :class:`ImplosionSystem` holds only the static
:class:`~jaximplode.discretisation.Discretisation` and the start (the shell's pre-collapse
positions and plastic history, the hold pressure); :meth:`~ImplosionSystem.bind` builds the
solver from a :class:`~jaximplode.params.Params` pytree inside the trace
(:func:`jaximplode.builders.coupled_solver`), so every leaf of ``Params`` is differentiable
and batches under ``jax.vmap``::

    system = ImplosionSystem(disc, x0, hist0, p_hold)
    sol = simulate(system, system.init(params), params, t1=t1, max_steps=n)
"""

from __future__ import annotations

import equinox as eqx
import jax

from ..discretisation import Discretisation
from ..errors import InputError
from .base import AbstractSystem
from .coupled_system import CoupledSystem

__all__ = ["ImplosionSystem"]


class ImplosionSystem(AbstractSystem):
    """Mode (b) built from ``Params``. **Arguments:** `disc` (a
    :class:`~jaximplode.discretisation.Discretisation` with ``shell_substeps >= 1``),
    `shell_x0` ``(n_theta, n_z, 3)`` (m, the shell's start in its own frame), `shell_hist0`
    (its plastic history), `p_hold` (Pa, the water's pressure at rest at the start). The
    start may depend on the parameters too (e.g. the predictor's equilibrium of a traced
    design): pass it traced."""

    disc: Discretisation = eqx.field(static=True)
    shell_x0: jax.Array
    shell_hist0: object
    p_hold: jax.Array

    def __check_init__(self):
        if self.disc.shell_substeps < 1:
            raise InputError(
                "coupling.shell_substeps",
                self.disc.shell_substeps,
                ">= 1 (a static count: Discretisation.with_substeps)",
            )

    def _built(self, params):
        from ..builders import coupled_solver

        if params is None:
            raise InputError("params", None, "a Params pytree (ImplosionSystem builds from it)")
        return coupled_solver(params, self.disc, self.shell_x0, self.shell_hist0, self.p_hold)

    def bind(self, params) -> CoupledSystem:
        """The :class:`~jaximplode.integrate.CoupledSystem` of `params` (traced)."""
        cs, _, sensors = self._built(params)
        return CoupledSystem(cs, sensors)

    def init(self, params):
        """The initial :class:`~jaximplode.coupling.coupled.CoupledState` of `params`: the
        shell at the start, the water at rest at ``p_hold``."""
        return self._built(params)[1]

    def _unbound(self, *_):
        raise InputError(
            "params", None, "an ImplosionSystem steps once bound: simulate(system, state0, params)"
        )

    step = stable_dt = reductions = time = result = fields = _unbound
