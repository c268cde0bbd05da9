"""One entry point for every system: :func:`simulate`.

One filtered-jit call with static shapes: ``max_steps`` steps (static), those after the end
time no-ops, so the same call is jit-, vmap-, jvp- and grad-friendly. What is saved is a
:class:`~jaximplode.integrate.SaveAt`; how the loop is scanned (and so what derivatives
cost) is an adjoint strategy (:mod:`jaximplode.integrate.adjoint`). A batch under
``jax.vmap`` advances each member with its own step; a member that is done is held (its
steps are no-ops) while the others go on.
"""

from __future__ import annotations

import dataclasses
import sys

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import results as R
from .adjoint import AbstractAdjoint, CheckpointAdjoint
from .base import AbstractSystem
from .saveat import SaveAt
from .solution import Solution

__all__ = ["simulate"]


class _Carry(eqx.Module):
    """The loop's carry: the system's state and the loop's own bookkeeping."""

    state: object
    n_steps: jax.Array  # steps that advanced the time
    n_recorded: jax.Array  # n_steps at the last history record
    stalled: jax.Array  # a step short of its target did not advance the time
    k_ts: jax.Array  # the next save time's index
    fields: object  # (T, ...) buffers, or None
    values: object


def _progress(t, t1):
    frac = float(np.min(np.asarray(t) / np.asarray(t1)))
    print(f"\rsimulate: {100.0 * min(max(frac, 0.0), 1.0):5.1f} %", end="", file=sys.stderr)


def _progress_end():
    print(file=sys.stderr)


def simulate(
    system: AbstractSystem,
    state0,
    params=None,
    *,
    t1,
    saveat: SaveAt = SaveAt(),
    adjoint: AbstractAdjoint = CheckpointAdjoint(),
    max_steps: int,
    progress: bool = False,
) -> Solution:
    """Advance `state0` of `system` towards `t1` in at most `max_steps` steps.

    **Arguments:**

    - `system`: an :class:`~jaximplode.integrate.AbstractSystem` (e.g.
      :class:`~jaximplode.integrate.FluidSystem`); `state0` its initial state.
    - `params`: a parameter pytree applied by ``system.bind(params)`` inside the trace
      (differentiable); None for systems that hold their inputs themselves.
    - `t1`: the end time (s), traced (a scalar).
    - `saveat`: what to save (:class:`~jaximplode.integrate.SaveAt`; default: the
      reductions after every step).
    - `adjoint`: the loop strategy (default :class:`CheckpointAdjoint`, blocks of about
      ``sqrt(max_steps)`` steps).
    - `max_steps`: the number of loop steps (static int): the run stops there if it has
      not reached `t1` (``Solution.result`` is then ``MAX_STEPS``).
    - `progress`: print the fraction of `t1` reached to stderr after each history record
      (a ``jax.debug.callback``; for a progress bar use the host driver,
      :func:`~jaximplode.integrate.drive`).

    Returns a :class:`~jaximplode.integrate.Solution`. Failures are data: nothing raises
    inside; check ``Solution.result``.
    """
    return _simulate(system, state0, params, t1, saveat, adjoint, max_steps, progress)


@eqx.filter_jit
def _simulate(system, state0, params, t1, saveat, adjoint, max_steps, progress):
    system = system.bind(params)
    t1 = jnp.asarray(t1, jnp.result_type(system.time(state0)))
    n_ts = saveat.n_ts
    ts = None if saveat.ts is None else jnp.asarray(saveat.ts, t1.dtype)

    def zeros(fn):
        shapes = jax.eval_shape(fn, state0)
        return jax.tree.map(lambda s: jnp.zeros((n_ts,) + s.shape, s.dtype), shapes)

    save_fields = n_ts > 0 and saveat.fields
    save_values = n_ts > 0 and saveat.fn is not None
    fn_values = lambda s: saveat.fn(system, s)
    z = jnp.asarray(0, jnp.int32)
    carry = _Carry(
        state=state0,
        n_steps=z,
        n_recorded=z,
        stalled=jnp.asarray(False),
        k_ts=z,
        fields=zeros(system.fields) if save_fields else None,
        values=zeros(fn_values) if save_values else None,
    )

    def save_if_reached(c: _Carry) -> _Carry:
        if n_ts == 0:
            return c
        k = jnp.minimum(c.k_ts, n_ts - 1)
        hit = (c.k_ts < n_ts) & (system.time(c.state) >= ts[k])

        def put(buf, fn):
            if buf is None:
                return None
            new = fn(c.state)
            return jax.tree.map(lambda b, v: b.at[k].set(jnp.where(hit, v, b[k])), buf, new)

        return dataclasses.replace(
            c,
            fields=put(c.fields, system.fields),
            values=put(c.values, fn_values),
            k_ts=c.k_ts + hit,
        )

    def step(c: _Carry) -> _Carry:
        state = c.state
        if n_ts == 0:
            target = t1
        else:
            nxt = ts[jnp.minimum(c.k_ts, n_ts - 1)]
            target = jnp.where(c.k_ts < n_ts, jnp.minimum(nxt, t1), t1)
        new = system.step(state, target)
        t_old, t_new = system.time(state), system.time(new)
        advanced = t_new > t_old
        ok = (system.result(state) == R.OK) & (system.result(new) == R.OK)
        stalled = c.stalled | (ok & (t_old < target) & ~advanced)
        n = c.n_steps + advanced.astype(jnp.int32)
        return save_if_reached(dataclasses.replace(c, state=new, n_steps=n, stalled=stalled))

    def record(c: _Carry):
        s = c.state
        y = (system.reductions(s), system.time(s), c.n_steps > c.n_recorded)
        if progress:
            jax.debug.callback(_progress, system.time(s), t1)
        return dataclasses.replace(c, n_recorded=c.n_steps), y

    def done(c: _Carry):
        s = c.state
        return (system.result(s) != R.OK) | (system.time(s) >= t1) | c.stalled

    carry, ys = adjoint.loop(step, record, done, saveat.steps, max_steps, carry)
    # the save times reached by the last steps (or repeated): at most one is taken per step
    if n_ts:
        carry = jax.lax.fori_loop(0, n_ts, lambda _, c: save_if_reached(c), carry)
    if progress:
        jax.debug.callback(_progress_end)
    s = carry.state
    code = system.result(s)
    code = jnp.where(
        code != R.OK,
        code,
        jnp.where(system.time(s) >= t1, R.OK, jnp.where(carry.stalled, R.STALLED, R.MAX_STEPS)),
    ).astype(jnp.int32)
    hist = (None, None, None) if ys is None else ys
    return Solution(
        state=s,
        result=code,
        n_steps=carry.n_steps,
        history=hist[0],
        history_t=hist[1],
        history_valid=hist[2],
        ts=ts,
        ts_valid=None if ts is None else jnp.arange(n_ts) < carry.k_ts,
        fields=carry.fields,
        values=carry.values,
    )
