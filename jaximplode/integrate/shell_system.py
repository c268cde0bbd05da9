"""The shell alone as an :class:`~jaximplode.integrate.AbstractSystem`."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .. import results as R
from ..shell.dynamics import AbstractLoad, ShellState, record, step
from ..shell.model import ShellModel
from .base import AbstractSystem

__all__ = ["ShellSystem"]


class ShellSystem(AbstractSystem):
    """A :class:`~jaximplode.shell.ShellModel` under a load, stepped by the central-difference
    step of :func:`jaximplode.shell.dynamics.step`.

    **Arguments:** `model`; `load` an :class:`~jaximplode.shell.dynamics.AbstractLoad`;
    `dt` the step (s); `damping` the mass-proportional damping (1/s, default 0). The state
    is a :class:`~jaximplode.shell.dynamics.ShellState`.

    - `step`: one step of ``min(dt, t1 - t)``: full steps of exactly `dt` while they fit,
      then one shorter step that lands on `t1`; a no-op at `t1` or once the node positions
      are not finite.
    - `result`: ``SHELL_INVALID`` when a node position is not finite, else ``OK``. The shell
      has no other failure; a failed state is kept as it is (not the last good one).
    - `reductions`: :func:`jaximplode.shell.dynamics.record`: ``t`` (s), ``p`` (Pa), ``V``
      (m^3), the energies ``U, Wp, K, Ec, Wext, Wd`` (J) and the mid-length ``r_min,
      r_max`` (m).
    - `fields`: the node positions ``(n_theta, n_z, 3)`` (m).
    """

    model: ShellModel
    load: AbstractLoad
    dt: jax.Array
    damping: jax.Array

    def __init__(self, model: ShellModel, load: AbstractLoad, dt, damping=0.0):
        self.model, self.load = model, load
        self.dt = jnp.asarray(dt, model.X.dtype)
        self.damping = jnp.asarray(damping, model.X.dtype)

    def step(self, state: ShellState, t1) -> ShellState:
        h = jnp.minimum(self.dt, t1 - state.t)
        active = (h > 0) & (self.result(state) == R.OK)
        # a branch: a step at t1 or after a failure is not computed (under vmap, both are)
        return jax.lax.cond(
            active,
            lambda s: step(self.model, s, self.load, h, self.damping),
            lambda s: s,
            state,
        )

    def stable_dt(self, state: ShellState):
        return self.dt

    def reductions(self, state: ShellState) -> dict:
        return record(self.model, state)

    def time(self, state: ShellState):
        return state.t

    def result(self, state: ShellState):
        ok = jnp.all(jnp.isfinite(state.x))
        return jnp.where(ok, R.OK, R.SHELL_INVALID).astype(jnp.int32)

    def fields(self, state: ShellState):
        return state.x
