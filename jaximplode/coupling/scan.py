"""Scans of coupled steps with their per-step reductions."""

from __future__ import annotations

import equinox as eqx
import jax

from .solver import CoupledSolver
from .state import CoupledState

__all__ = ["advance", "block"]


def block(cs: CoupledSolver, sensors, t1, n_steps: int):
    """`n_steps` coupled steps towards `t1` (s), recording :meth:`reductions` each step."""

    def body(st, _):
        new = cs.step(st, t1)
        out = cs.reductions(new, sensors)
        out["valid"] = new.fluid.step > st.fluid.step
        return new, out

    def run(st):
        return jax.lax.scan(body, st, None, length=n_steps)

    return run


@eqx.filter_jit
def advance(cs: CoupledSolver, st: CoupledState, t_stop, sensors, n_steps: int):
    """:func:`block` from `st`, compiled: ``(state, records)`` after `n_steps` coupled steps
    towards `t_stop` (s)."""
    return block(cs, sensors, t_stop, n_steps)(st)
