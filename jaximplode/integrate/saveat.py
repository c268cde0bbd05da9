"""What :func:`~jaximplode.integrate.simulate` saves: a :class:`SaveAt`.

Two independent kinds of output, both decided in the loop so that full fields are never
stacked for every step (the design of diffrax's ``SaveAt``):

- a **history**: every `steps`-th step, the system's :meth:`reductions` (small per-step
  values), with the time and a validity mask;
- **snapshots at times** `ts`: the system's :meth:`fields` (if `fields`) and/or a user's
  reduction ``fn(system, state)`` (if `fn`). The steps are cut so that the run lands on
  each save time exactly, as it lands on its end time.
"""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..errors import InputError

__all__ = ["SaveAt"]


def _as_times(ts):
    return None if ts is None else jnp.asarray(ts)


class SaveAt(eqx.Module):
    """What to save, and when.

    **Arguments:**

    - `steps`: an int ``n >= 1``: save ``system.reductions(state)`` after every `n`-th
      step (1: every step); None: no history. With ``max_steps`` steps the history has
      ``max_steps // n`` records (``max_steps`` must be a multiple of `n`).
    - `ts`: save times (s), a 1-D non-decreasing array, or None. Times at or before the
      start are saved from the first step's state; times after ``t1`` are never reached.
    - `fields`: save ``system.fields(state)`` at each of `ts` (default True).
    - `fn`: a callable ``fn(system, state) -> pytree`` saved at each of `ts` (traced; static
      in the sense of equinox: it must be hashable, e.g. a module-level function).

    **What the :class:`~jaximplode.integrate.Solution` then holds** (``R = max_steps // n``
    records, ``T = len(ts)``):

    - `history`: the reductions dict, each value with a leading axis ``R``; `history_t`
      ``(R,)`` the state's time (s) at each record; `history_valid` ``(R,)`` True where at
      least one of the record's `n` steps advanced the time. Records after the run stopped
      repeat the final state's values and are not valid.
    - `fields` / `values`: the pytree of ``system.fields`` / of `fn`, each leaf with a
      leading axis ``T``; `ts` ``(T,)``; `ts_valid` ``(T,)`` True where the time was
      reached (the other entries are zeros).
    """

    steps: int | None = eqx.field(static=True, default=1)
    ts: jax.Array | None = eqx.field(default=None, converter=_as_times)
    fields: bool = eqx.field(static=True, default=True)
    fn: Callable | None = eqx.field(static=True, default=None)

    def __check_init__(self):
        if self.steps is not None and (
            not isinstance(self.steps, int | np.integer) or isinstance(self.steps, bool)
        ):
            raise InputError("saveat.steps", self.steps, "an int >= 1 or None")
        if self.steps is not None and self.steps < 1:
            raise InputError("saveat.steps", self.steps, "an int >= 1 or None")
        if self.ts is not None:
            if np.ndim(self.ts) != 1:
                raise InputError("saveat.ts", np.shape(self.ts), "a 1-D array of times (s)")
            if not isinstance(self.ts, jax.core.Tracer):
                ts = np.asarray(self.ts, float)
                if not np.all(np.isfinite(ts)) or np.any(np.diff(ts) < 0):
                    raise InputError("saveat.ts", ts.tolist(), "finite, non-decreasing times (s)")
        if self.fn is not None and not callable(self.fn):
            raise InputError("saveat.fn", self.fn, "a callable fn(system, state)")

    @property
    def n_ts(self) -> int:
        return 0 if self.ts is None else int(np.shape(self.ts)[0])
