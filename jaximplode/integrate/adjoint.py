"""How :func:`~jaximplode.integrate.simulate` loops over its steps: the memory policy of
its derivatives, as strategy objects (diffrax's ``adjoint=`` argument).

The loop always has a static number of steps, ``max_steps``; the steps after the end time
are no-ops. Each strategy gets the pieces of one run from ``simulate``:

- ``step(carry) -> carry``: one step;
- ``record(carry) -> (carry, y)``: one history record (None when nothing is recorded);
- ``done(carry) -> bool``: no further step changes anything;
- ``every`` the steps per record (``None``: no records) and ``max_steps``;

and returns ``(carry, ys)``, the records stacked on a leading axis ``max_steps // every``.
All three give the same values; they differ in what reverse and forward mode cost.

- :class:`DirectAdjoint`: nested ``lax.scan`` s. Reverse mode stores every step's
  residuals: memory grows with ``max_steps``.
- :class:`CheckpointAdjoint`: an outer scan over blocks of `every` steps, each block under
  ``jax.checkpoint``: reverse mode stores the carries at the ``max_steps / every`` block
  starts and recomputes one block at a time, memory ``~ max_steps / every + every`` steps
  (the two-level scheme of Griewank & Walther, *Evaluating Derivatives*, 2008;
  ``every ~ sqrt(max_steps)`` is the optimum, the default).
- :class:`ForwardAdjoint`: a ``lax.while_loop`` that stops once the run is done: no
  residuals and no wasted no-op steps, for ``jax.jvp`` / ``jax.jacfwd`` and plain runs.
  It cannot be reverse-differentiated (``jax.grad`` raises).
"""

from __future__ import annotations

import abc
import math

import equinox as eqx
import jax
import jax.numpy as jnp

from ..errors import InputError

__all__ = ["AbstractAdjoint", "DirectAdjoint", "CheckpointAdjoint", "ForwardAdjoint"]


def _repeat(f, length: int):
    """``carry -> carry``: `f` applied `length` times (a scan for more than one)."""
    if length == 1:
        return f
    return lambda c: jax.lax.scan(lambda c, _: (f(c), None), c, None, length=length)[0]


def _scan_records(block, record, n_records: int):
    """`n_records` times: `block` then one record; the records stacked."""

    def body(c, _):
        return record(block(c))

    return lambda c: jax.lax.scan(body, c, None, length=n_records)


def _check_steps(max_steps, every, name):
    if not isinstance(max_steps, int) or isinstance(max_steps, bool) or max_steps < 1:
        raise InputError("max_steps", max_steps, "an int >= 1 (static)")
    if every is not None and max_steps % every:
        raise InputError("max_steps", max_steps, f"a multiple of {name} = {every}")


class AbstractAdjoint(eqx.Module):
    """A loop strategy: ``loop(step, record, done, every, max_steps, carry)`` returns
    ``(carry, ys)`` (see the module docstring)."""

    @abc.abstractmethod
    def loop(self, step, record, done, every, max_steps: int, carry):
        raise NotImplementedError


class DirectAdjoint(AbstractAdjoint):
    """A plain ``lax.scan`` over all ``max_steps`` steps (records every `every` steps)."""

    def loop(self, step, record, done, every, max_steps: int, carry):
        _check_steps(max_steps, every, "saveat.steps")
        if every is None:
            return _repeat(step, max_steps)(carry), None
        return _scan_records(_repeat(step, every), record, max_steps // every)(carry)


class CheckpointAdjoint(AbstractAdjoint):
    """Blocks of `every` steps under ``jax.checkpoint`` in an outer scan.

    **Arguments:** `every` the steps per checkpointed block (static), or None for the
    divisor of ``max_steps`` nearest ``sqrt(max_steps)`` that fits the records. The
    records and the blocks must nest: `every` a multiple or a divisor of
    ``saveat.steps``, and ``max_steps`` a multiple of both.
    """

    every: int | None = eqx.field(static=True, default=None)

    def __check_init__(self):
        if self.every is not None and (
            not isinstance(self.every, int) or isinstance(self.every, bool) or self.every < 1
        ):
            raise InputError("adjoint.every", self.every, "an int >= 1 or None")

    def block_steps(self, every, max_steps: int) -> int:
        """The block length used with records every `every` steps (None: no records)."""
        if self.every is not None:
            return self.every
        small = [d for d in range(1, math.isqrt(max_steps) + 1) if max_steps % d == 0]
        divisors = set(small) | {max_steps // d for d in small}
        fits = [d for d in divisors if every is None or d % every == 0 or every % d == 0]
        return min(fits, key=lambda d: (abs(math.log(d) - 0.5 * math.log(max_steps)), d))

    def loop(self, step, record, done, every, max_steps: int, carry):
        _check_steps(max_steps, every, "saveat.steps")
        k = self.block_steps(every, max_steps)
        _check_steps(max_steps, k, "adjoint.every")
        if every is None:
            block = jax.checkpoint(_repeat(step, k))
            return _repeat(block, max_steps // k)(carry), None
        if k % every == 0:
            # records inside a block: each checkpointed block makes k / every records
            inner = jax.checkpoint(_scan_records(_repeat(step, every), record, k // every))
            carry, ys = jax.lax.scan(lambda c, _: inner(c), carry, None, length=max_steps // k)
            return carry, jax.tree.map(lambda y: y.reshape((-1,) + y.shape[2:]), ys)
        if every % k == 0:
            # blocks inside a record: every / k checkpointed blocks, then one record
            block = _repeat(jax.checkpoint(_repeat(step, k)), every // k)
            return _scan_records(block, record, max_steps // every)(carry)
        raise InputError("adjoint.every", k, f"a multiple or a divisor of saveat.steps = {every}")


class ForwardAdjoint(AbstractAdjoint):
    """A ``lax.while_loop`` over records (or steps) that stops once the run is done; the
    unused records are filled with the final state's, as the scans leave them. For
    forward mode (``jax.jvp``, ``jax.jacfwd``) and plain runs; not reverse mode."""

    def loop(self, step, record, done, every, max_steps: int, carry):
        _check_steps(max_steps, every, "saveat.steps")
        if every is None:
            cond = lambda ic: (ic[0] < max_steps) & ~done(ic[1])
            body = lambda ic: (ic[0] + 1, step(ic[1]))
            return jax.lax.while_loop(cond, body, (jnp.asarray(0), carry))[1], None
        n = max_steps // every
        block = _repeat(step, every)
        _, y_shape = jax.eval_shape(record, carry)
        buf = jax.tree.map(lambda s: jnp.zeros((n,) + s.shape, s.dtype), y_shape)

        def body(state):
            i, c, b = state
            c, y = record(block(c))
            return i + 1, c, jax.tree.map(lambda bb, yy: bb.at[i].set(yy), b, y)

        cond = lambda s: (s[0] < n) & ~done(s[1])
        i, carry, buf = jax.lax.while_loop(cond, body, (jnp.asarray(0), carry, buf))
        # the records a scan would have made of the stopped run: the final state's
        carry, last = record(carry)
        unused = jnp.arange(n) >= i
        fill = lambda b, y: jnp.where(unused.reshape((n,) + (1,) * y.ndim), y[None], b)
        return carry, jax.tree.map(fill, buf, last)
