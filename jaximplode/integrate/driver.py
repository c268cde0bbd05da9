"""The host driver: one loop for the command line and for Python users.

:func:`drive` runs :func:`~jaximplode.integrate.simulate` in jitted blocks of
`block_steps` steps (one compile, reused), lands on each snapshot time, shows progress on
stderr (tqdm), checks the result code between blocks and turns Ctrl-C into a
``KeyboardInterrupt`` carrying the partial results. Host side only (numpy out).

A run that stops before its end time is never ``"done"``: its status says why
(``"unphysical"``, ``"max-steps"``, ``"stalled"``, ``"interrupted"``), with the result
code of :mod:`jaximplode.results`.
"""

from __future__ import annotations

import dataclasses
import sys

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import results as R
from ..errors import InputError
from .adjoint import ForwardAdjoint
from .base import AbstractSystem
from .saveat import SaveAt
from .simulate import simulate

__all__ = ["DriveResult", "drive", "status_of"]


def status_of(code: int) -> str:
    """The status string of a result code."""
    return {
        R.OK: "done",
        R.MAX_STEPS: "max-steps",
        R.STALLED: "stalled",
        R.INTERRUPTED: "interrupted",
    }.get(int(code), "unphysical")


@dataclasses.dataclass
class DriveResult:
    """What :func:`drive` returns (and a ``KeyboardInterrupt`` carries in ``args[0]``).

    **Fields:** `state` the last state (the last good one after a failure); `history` a dict
    of numpy arrays, ``system.reductions`` at the start and after every step that advanced,
    plus ``"t"`` (s); `snapshots` a list of ``(t (s), system.fields as numpy)`` at the start,
    at each snapshot time reached and where the run stopped; `result` the code
    (:mod:`jaximplode.results`); `status` (:func:`status_of`); `n_steps`; `message` a
    one-line account of why the run stopped (``"ok"`` when done).
    """

    state: object
    history: dict
    snapshots: list
    result: int
    status: str
    n_steps: int
    message: str


@eqx.filter_jit
def _block(system, state, target, block_steps):
    sol = simulate(
        system,
        state,
        t1=target,
        saveat=SaveAt(steps=1),
        adjoint=ForwardAdjoint(),
        max_steps=block_steps,
    )
    return sol.state, sol.result, sol.n_steps, sol.history, sol.history_t, sol.history_valid


def _host(tree):
    return jax.tree.map(np.asarray, tree)


def _cat(chunks):
    return {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}


def drive(
    system: AbstractSystem,
    state0,
    params=None,
    *,
    t1: float,
    ts=(),
    block_steps: int = 100,
    max_steps: int = 10_000_000,
    progress: bool = False,
    desc: str = "run",
) -> DriveResult:
    """Run `system` from `state0` to `t1` (s) on the host, in jitted blocks.

    **Arguments:** `system`, `state0`, `params` as for
    :func:`~jaximplode.integrate.simulate`; `t1` the end time (s); `ts` the snapshot times
    (s; those outside ``(t0, t1]`` are dropped); `block_steps` the steps per jitted block
    (static; one compile); `max_steps` the step limit, checked between blocks (a run may
    take up to ``block_steps - 1`` steps more); `progress` a tqdm bar on stderr; `desc`
    its label.

    Returns a :class:`DriveResult`. On Ctrl-C raises ``KeyboardInterrupt(DriveResult)``
    with status ``"interrupted"``.
    """
    for name, v, lo in (("block_steps", block_steps, 1), ("max_steps", max_steps, 1)):
        if not isinstance(v, int | np.integer) or isinstance(v, bool) or v < lo:
            raise InputError(name, v, f"an int >= {lo}")
    t1 = float(t1)
    if not np.isfinite(t1):
        raise InputError("t1", t1, "a finite end time (s)")
    system = system.bind(params)
    t_dtype = jnp.result_type(system.time(state0))
    t0 = float(system.time(state0))
    targets = sorted({float(t) for t in ts if t0 < float(t) <= t1} | {t1})
    r0 = _host(system.reductions(state0))
    chunks = [{**{k: np.asarray(v)[None] for k, v in r0.items()}, "t": np.asarray([t0])}]
    snaps = [(t0, _host(system.fields(state0)))]
    state, code, n_steps = state0, R.OK, 0
    bar = None
    if progress and t1 > t0:
        from tqdm import tqdm

        bar = tqdm(
            total=100.0,
            desc=desc,
            file=sys.stderr,
            leave=False,
            bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining}",
        )

    def show(t):
        if bar is not None:
            # set from the time reached (no sum of increments to overshoot 100 %)
            new = min(100.0, max(0.0, 100.0 * (t - t0) / (t1 - t0)))
            bar.update(new - bar.n)

    def partial(c, status=None):
        return DriveResult(
            state,
            _cat(chunks),
            snaps,
            int(c),
            status or status_of(c),
            n_steps,
            _message(system, state, c, t1, n_steps),
        )

    try:
        for tgt in targets:
            # the target as the state's dtype rounds it: reached means that value
            target = jnp.asarray(tgt, t_dtype)
            while code == R.OK and float(system.time(state)) < float(target):
                if n_steps >= max_steps:
                    code = R.MAX_STEPS
                    break
                state, *out = _block(system, state, target, block_steps)
                c, n, h, ht, hv = _host(out)
                keep = hv.astype(bool)
                chunks.append({**{k: v[keep] for k, v in h.items()}, "t": ht[keep]})
                n_steps += int(n)
                show(float(system.time(state)))
                if int(c) not in (R.OK, R.MAX_STEPS):  # MAX_STEPS: the block's, go on
                    code = int(c)
            snaps.append((float(system.time(state)), _host(system.fields(state))))
            if code != R.OK:
                break
    except KeyboardInterrupt as exc:
        raise KeyboardInterrupt(partial(R.INTERRUPTED)) from exc
    finally:
        if bar is not None:
            if code == R.OK and float(system.time(state)) >= float(jnp.asarray(t1, t_dtype)):
                show(t1)
            bar.close()
    return partial(code)


def drive_coded(system: AbstractSystem, state0, *, code_at, pack, **kw) -> DriveResult:
    """:func:`drive`, for the host loops that return plain tuples: the run's code is written
    into the last state at ``code_at(state)`` (its result leaf) where the state's own code
    is still ``OK`` (a step limit, a stall), and Ctrl-C raises ``KeyboardInterrupt(pack(r))``
    with `r` the interrupted :class:`DriveResult`. `kw` as for :func:`drive`."""
    try:
        res = drive(system, state0, **kw)
    except KeyboardInterrupt as exc:
        raise KeyboardInterrupt(pack(exc.args[0])) from exc
    if res.result != R.OK and int(code_at(res.state)) == R.OK:
        code = jnp.asarray(res.result, jnp.int32)
        res = dataclasses.replace(res, state=eqx.tree_at(code_at, res.state, code))
    return res


def _message(system, state, code, t1, n_steps) -> str:
    if code == R.OK:
        return "ok"
    t = float(system.time(state))
    dt = float(system.stable_dt(state))
    return (
        f"{R.MESSAGES.get(code, f'result code {code}')}: stopped at t = {t:.6g} s of "
        f"t1 = {t1:.6g} s after {n_steps} steps (stable time step {dt:.6g} s)"
    )
