"""The output of :func:`~jaximplode.integrate.simulate`."""

from __future__ import annotations

import equinox as eqx
import jax

__all__ = ["Solution"]


class Solution(eqx.Module):
    """What one :func:`~jaximplode.integrate.simulate` call returns (all arrays; shapes
    with ``R = max_steps // saveat.steps`` records and ``T = len(saveat.ts)``).

    **Fields:**

    - `state`: the final state (the system's own result code in it is left as the system
      set it).
    - `result`: the run's int32 code (:mod:`jaximplode.results`): the state's failure code
      if it failed; else ``OK`` if it reached `t1`; else ``STALLED`` if a step short of `t1`
      did not advance the time (a zero or non-finite stable step); else ``MAX_STEPS``.
    - `n_steps`: the number of steps that advanced the time (int32).
    - `history`: the dict of ``system.reductions`` with a leading axis ``R``, or None
      (``saveat.steps=None``); `history_t` ``(R,)`` the time of each record (s);
      `history_valid` ``(R,)`` (bool) True where one of the record's steps advanced.
    - `ts` ``(T,)`` the save times (s), `ts_valid` ``(T,)`` True where reached; `fields`
      ``system.fields`` at `ts` (leading axis ``T``) or None; `values` ``saveat.fn`` at
      `ts` or None.
    """

    state: object
    result: jax.Array
    n_steps: jax.Array
    history: dict | None = None
    history_t: jax.Array | None = None
    history_valid: jax.Array | None = None
    ts: jax.Array | None = None
    ts_valid: jax.Array | None = None
    fields: object = None
    values: object = None
