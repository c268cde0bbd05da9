"""The fluid steppers' increment forms, stage by stage, for a step around a moving body.

:func:`~jaximplode.coupling.embedded_step.advance_embedded` takes the fluid's configured
stepper (:class:`~jaximplode.fluid.solver.FluidSolver`'s ``stepper``) but cannot call it as
a black box: each stage needs the body's geometry at its own time, the mixing of small cut
cells after it, and the stepper's effective weight of each stage operator (the wall pressure
and the work the fluid exchanges are stage-weighted with them, so both sides see the same
work). :class:`EmbeddedStages` holds that table, written in the increment form of
:class:`~jaximplode.fluid.solver.SSPRK3` (``U_k = U + D_k``, ``D_{k+1} = a_k (D_k + dt L_k)``,
``D_0 = 0``) so that the float32 state is not rounded where nothing changes.
"""

from __future__ import annotations

import equinox as eqx

from ..fluid.solver import SSPRK2, SSPRK3, AbstractStepper, ForwardEuler

__all__ = ["EmbeddedStages", "embedded_stages"]


class EmbeddedStages(eqx.Module):
    """A stepper's stages in increment form (all static).

    **Fields:** `scale` ``a_k`` of each stage (the first, 1, is not applied: ``D_1 = dt
    L_0``); `times` each stage's time as a fraction of the step (0, 1/2 or 1: the body's
    geometry at the step's start, middle and end); `weights` the integer numerators of the
    stages' effective weights in ``U^{n+1} = U + dt sum_k b_k L_k`` over `denominator`
    (``b_k = prod_{j >= k} a_j``)."""

    scale: tuple[float, ...] = eqx.field(static=True)
    times: tuple[float, ...] = eqx.field(static=True)
    weights: tuple[float, ...] = eqx.field(static=True)
    denominator: float = eqx.field(static=True)

    def __check_init__(self):
        n = len(self.scale)
        if not (n == len(self.times) == len(self.weights) and n > 0 and self.scale[0] == 1.0):
            raise ValueError("EmbeddedStages: one scale, time and weight per stage, a_0 = 1")
        if any(c not in (0.0, 0.5, 1.0) for c in self.times) or self.times[0] != 0.0:
            raise ValueError("EmbeddedStages: stage times 0, 1/2 or 1 of the step, first 0")

    def weighted(self, xs):
        """The stage-weighted mean ``sum_k b_k x_k`` of per-stage values `xs` (any units)."""
        acc = None
        for b, x in zip(self.weights, xs, strict=True):
            term = x if b == 1.0 else b * x
            acc = term if acc is None else acc + term
        return acc if self.denominator == 1.0 else acc / self.denominator


_STAGES = {
    ForwardEuler: EmbeddedStages((1.0,), (0.0,), (1.0,), 1.0),
    # Heun: D2 = (D1 + dt L1) / 2, weights 1/2, 1/2
    SSPRK2: EmbeddedStages((1.0, 0.5), (0.0, 1.0), (1.0, 1.0), 2.0),
    # D2 = (D1 + dt L1) / 4 at t + dt, D3 = 2 (D2 + dt L2) / 3 at t + dt/2: weights 1/6,
    # 1/6, 2/3
    SSPRK3: EmbeddedStages((1.0, 0.25, 2.0 / 3.0), (0.0, 1.0, 0.5), (1.0, 1.0, 4.0), 6.0),
}


def embedded_stages(stepper: AbstractStepper) -> EmbeddedStages:
    """The :class:`EmbeddedStages` of a fluid `stepper` (:class:`ForwardEuler`,
    :class:`SSPRK2` or :class:`SSPRK3`); a ``TypeError`` for another stepper."""
    stages = _STAGES.get(type(stepper))
    if stages is None:
        known = ", ".join(c.__name__ for c in _STAGES)
        raise TypeError(
            f"the coupled fluid step has no stage table for {type(stepper).__name__}: "
            f"use one of {known}"
        )
    return stages
