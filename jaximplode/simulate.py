"""The scanned fluid simulation: in-loop saving, checkpointing and result codes.

``simulate`` is one jitted call (for gradients and vmap): an outer ``lax.scan`` over save
blocks and an inner ``lax.scan`` over steps; each step emits only reductions (sensor
pressures, energies, totals), each block one field snapshot, so full fields are never stacked
for every step. With ``checkpoint=True`` the inner block is rematerialised in reverse mode
(``jax.checkpoint``), so reverse-mode memory grows with the number of blocks plus the block
length, not with their product (the two-level scheme of Griewank & Walther, *Evaluating
Derivatives*, 2008, with √n blocks being optimal).

``advance`` is the host-loop building block: a jitted block of steps that stops exactly at a
target time; the host driver (:func:`run_host`) checks result codes between blocks, shows
progress and saves what was computed if a run fails or is interrupted.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from . import results as R
from .errors import UnphysicalError
from .fluid.diagnostics import Sensors, reductions
from .fluid.solver import FluidSolver, FluidState


class Solution(eqx.Module):
    """Output of :func:`simulate`.

    **Fields:** `state` the final `FluidState`; `history` dict of per-step arrays (leading
    axis ``n_blocks * save_every``) with ``"t"`` and ``"valid"`` (False for steps that did not
    advance); `snapshots` primitive fields at block ends ``(n_blocks, nvar, *grid)`` or None.
    """

    state: FluidState
    history: dict
    snapshots: jax.Array | None


def _block(solver, sensors, t1, save_every):
    def body(st, _):
        new = solver.step(st, t1)
        out = reductions(solver, new.U, sensors)
        out["t"] = new.t
        out["valid"] = new.step > st.step
        return new, out

    def run(st):
        return jax.lax.scan(body, st, None, length=save_every)

    return run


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
    sensors = sensors if sensors is not None else Sensors(jnp.zeros((0, solver.grid.ndim)))
    block = _block(solver, sensors, t1, save_every)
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
    """`n_steps` steps towards `t_stop` (s); steps after reaching it are no-ops."""
    return _block(solver, sensors, t_stop, n_steps)(state)


def diagnose(solver: FluidSolver, state: FluidState) -> str:
    """Human-readable diagnosis of a failed state: quantity, cell, step, time."""
    code = int(state.result)
    if code == R.OK:
        return "ok"
    shape = solver.grid.shape
    cell = int(state.fail_cell)
    where = ""
    if cell >= 0:
        idx = np.unravel_index(cell, shape)
        pos = [float(np.asarray(solver.grid.centres(a))[i]) for a, i in enumerate(idx)]
        names = solver.grid.axis_names
        where = f" in cell {tuple(int(i) for i in idx)} at " + ", ".join(
            f"{n} = {p:.6g} m" for n, p in zip(names, pos, strict=True)
        )
    return (
        f"{R.MESSAGES[code]}{where}, at step {int(state.fail_step)}, "
        f"t = {float(state.fail_time):.6g} s"
    )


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
    """Host loop over jitted blocks. Returns ``(state, history (numpy, valid steps only),
    snapshots list of (t, prim numpy))``; stops at `t1`, at a failure or at `max_steps`.

    A ``KeyboardInterrupt`` is re-raised with ``args = (partial results,)``.
    """
    targets = sorted(float(t) for t in snapshot_times if 0 < float(t) <= t1)
    if not targets or targets[-1] < t1:
        targets.append(float(t1))
    hist_chunks = []
    snaps = [(float(state0.t), np.asarray(solver.model.cons_to_prim(state0.U)))]
    state = state0
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(
            total=100.0,
            unit="%",
            desc="fluid",
            leave=False,
            bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining}",
        )
    try:
        for tgt in targets:
            while float(state.t) < tgt * (1 - 1e-12) and int(state.result) == R.OK:
                if int(state.step) >= max_steps:
                    state = eqx.tree_at(lambda s: s.result, state, jnp.asarray(R.MAX_STEPS))
                    break
                t_before = float(state.t)
                state, h = advance(
                    solver, state, jnp.asarray(tgt, state.t.dtype), sensors, block_steps
                )
                hist_chunks.append(jax.tree_util.tree_map(np.asarray, h))
                if bar is not None:
                    bar.update(100.0 * (float(state.t) - t_before) / float(t1))
                if float(state.t) == t_before and int(state.result) == R.OK:
                    break
            if int(state.result) != R.OK:
                # The frozen state is the last good one: save it as the final snapshot.
                snaps.append((float(state.t), np.asarray(solver.model.cons_to_prim(state.U))))
                break
            snaps.append((float(state.t), np.asarray(solver.model.cons_to_prim(state.U))))
    except KeyboardInterrupt as exc:
        raise KeyboardInterrupt((state, _cat(hist_chunks), snaps)) from exc
    finally:
        if bar is not None:
            bar.close()
    hist = _cat(hist_chunks)
    if throw and int(state.result) != R.OK:
        raise UnphysicalError(diagnose(solver, state), partial=(state, hist, snaps))
    return state, hist, snaps


def _cat(chunks):
    if not chunks:
        return {}
    hist = {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}
    keep = hist.pop("valid")
    return {k: v[keep] for k, v in hist.items()}
