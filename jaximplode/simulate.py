"""The fluid's runners in their original call forms, over :mod:`jaximplode.integrate`.

``simulate`` is one jitted call (for gradients and vmap): an outer ``lax.scan`` over save
blocks, each block a :func:`jaximplode.integrate.simulate` of `save_every` steps saving
the reductions of every step, and one field snapshot per block. With ``checkpoint=True``
the block is rematerialised in reverse mode (``jax.checkpoint``), so reverse-mode memory
grows with the number of blocks plus the block length, not with their product (Griewank &
Walther, *Evaluating Derivatives*, 2008).

``advance`` is a jitted block of steps that stops exactly at a target time; ``run_host``
the host loop (:func:`jaximplode.integrate.drive`) with the fluid's result codes.
"""

from __future__ import annotations

import equinox as eqx
import jax
import numpy as np

from . import results as R
from .errors import UnphysicalError
from .fluid.diagnostics import Sensors
from .fluid.solver import FluidSolver, FluidState
from .integrate import DirectAdjoint, FluidSystem, SaveAt
from .integrate import simulate as _integrate
from .integrate.driver import drive_coded


class Solution(eqx.Module):
    """Output of :func:`simulate`.

    **Fields:** `state` the final `FluidState`; `history` dict of per-step arrays (leading
    axis ``n_blocks * save_every``) with ``"t"`` and ``"valid"`` (False for steps that did not
    advance); `snapshots` primitive fields at block ends ``(n_blocks, nvar, *grid)`` or None.
    """

    state: FluidState
    history: dict
    snapshots: jax.Array | None


def _steps(system, state, t1, n_steps):
    sol = _integrate(
        system, state, t1=t1, saveat=SaveAt(steps=1), adjoint=DirectAdjoint(), max_steps=n_steps
    )
    return sol.state, {**sol.history, "t": sol.history_t, "valid": sol.history_valid}


def simulate(
    solver: FluidSolver,
    state0: FluidState,
    *,
    t1,
    n_blocks: int,
    save_every: int,
    sensors: Sensors | None = None,
    save_fields: bool = True,
    checkpoint: bool = True,
) -> Solution:
    """Run ``n_blocks * save_every`` steps (or until `t1` (s); later steps are no-ops).

    **Arguments:** `solver`, `state0` (problem data); keyword-only: `t1` end time (s),
    `n_blocks` and `save_every` (static), `sensors`, `save_fields`, `checkpoint`.
    Differentiable (reverse and forward mode) and vmappable.
    """
    system = FluidSystem(solver, sensors)

    def block(st):
        return _steps(system, st, t1, save_every)

    if checkpoint:
        block = jax.checkpoint(block)

    def outer(st, _):
        st, hist = block(st)
        snap = solver.model.cons_to_prim(st.U) if save_fields else None
        return st, (hist, snap)

    st, (hist, snaps) = jax.lax.scan(outer, state0, None, length=n_blocks)
    hist = jax.tree_util.tree_map(lambda x: x.reshape((-1,) + x.shape[2:]), hist)
    return Solution(st, hist, snaps)


@eqx.filter_jit
def advance(solver: FluidSolver, state: FluidState, t_stop, sensors: Sensors, n_steps: int):
    """`n_steps` steps towards `t_stop` (s); steps after reaching it are no-ops. Returns
    ``(state, history)``, the history per step with ``"t"`` and ``"valid"``."""
    return _steps(FluidSystem(solver, sensors), state, t_stop, n_steps)


def diagnose(solver: FluidSolver, state: FluidState) -> str:
    """Human-readable diagnosis of a failed state: quantity, cell, step, time."""
    code = int(state.result)
    if code == R.OK:
        return "ok"
    if code == R.STALLED:
        return diagnose_stall(solver, state)
    if code == R.MAX_STEPS:  # set by a host loop: no failed step to name
        return f"{R.MESSAGES[code]}: at step {int(state.step)}, t = {float(state.t):.6g} s"
    cell = int(state.fail_cell)
    where = _where(solver, cell) if cell >= 0 else ""
    return (
        f"{R.MESSAGES[code]}{where}, at step {int(state.fail_step)}, "
        f"t = {float(state.fail_time):.6g} s"
    )


def _where(solver, cell):
    shape = solver.grid.shape
    idx = np.unravel_index(cell, shape)
    pos = [float(np.asarray(solver.grid.centres(a))[i]) for a, i in enumerate(idx)]
    names = solver.grid.axis_names
    return f" in cell {tuple(int(i) for i in idx)} at " + ", ".join(
        f"{n} = {p:.6g} m" for n, p in zip(names, pos, strict=True)
    )


def diagnose_stall(solver: FluidSolver, state: FluidState) -> str:
    """Why the time step of `state` does not advance the time: the step (s), and the first
    cell whose signal rate (and pressure) is not finite, if any."""
    dt = float(solver.time_step(state.U))
    rate = np.asarray(solver.signal_rates(state.U)).reshape(-1)
    p = np.asarray(solver.model.cons_to_prim(state.U)[solver.model.i_E]).reshape(-1)
    bad = np.nonzero(~np.isfinite(rate) | (rate <= 0))[0]
    msg = f"{R.MESSAGES[R.STALLED]}: time step {dt:.6g} s at t = {float(state.t):.6g} s"
    if bad.size:
        c = int(bad[0])
        msg += (
            f"; the signal rate is {rate[c]:.6g} 1/s and the pressure {p[c]:.6g} Pa"
            f"{_where(solver, c)} ({bad.size} such cells), though the conserved state is finite"
        )
    return msg + f", after {int(state.step)} steps"


def run_host(
    solver: FluidSolver,
    state0: FluidState,
    *,
    t1: float,
    sensors: Sensors,
    snapshot_times=(),
    block_steps: int = 100,
    max_steps: int = 10_000_000,
    progress: bool = False,
    throw: bool = False,
):
    """Host loop over jitted blocks (:func:`jaximplode.integrate.drive`). Returns ``(state,
    history (numpy, valid steps only), snapshots list of (t, prim numpy))``; stops at `t1`,
    at a failure, at `max_steps` (the state's result then ``MAX_STEPS``) or where the time
    step stops advancing the time (``STALLED``).

    A ``KeyboardInterrupt`` is re-raised with ``args = (partial results,)``.
    """
    res = drive_coded(
        FluidSystem(solver, sensors),
        state0,
        code_at=lambda s: s.result,
        pack=lambda r: (r.state, _steps_only(r.history), r.snapshots),
        t1=t1,
        ts=snapshot_times,
        block_steps=block_steps,
        max_steps=max_steps,
        progress=progress,
        desc="fluid",
    )
    state = res.state
    hist = _steps_only(res.history)
    if throw and int(state.result) != R.OK:
        raise UnphysicalError(diagnose(solver, state), partial=(state, hist, res.snapshots))
    return state, hist, res.snapshots


def _steps_only(history):
    """The driver's history without its initial record (the steps' records)."""
    return {k: v[1:] for k, v in history.items()}
