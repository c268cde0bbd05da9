"""The host driver: one loop for the command line and for Python users.

:func:`drive` runs :func:`~jaximplode.integrate.simulate` in jitted blocks of
`block_steps` steps (one compile, reused), lands on each snapshot time, shows progress on
stderr (the compile's wall time, then a tqdm bar over the simulated time, then the steps
taken: :mod:`jaximplode.progress`), checks the result code between blocks and turns Ctrl-C
into a ``KeyboardInterrupt`` carrying the partial results. Host side only (numpy out).

A run that stops before its end time is never ``"done"``: its status says why
(``"unphysical"``, ``"max-steps"``, ``"stalled"``, ``"interrupted"``), with the result
code of :mod:`jaximplode.results`.

Checkpoints: between two blocks the loop's whole state is a :class:`DriveCheckpoint` (the
system's state, the histories and snapshots so far, the step count and the snapshot time
being run to). Given a `checkpoint` sink (:class:`AbstractCheckpointSink`, e.g.
:class:`jaximplode.checkpoint.RunCheckpoint`), :func:`drive` hands it one every
``every_steps`` steps and/or ``every_seconds`` of wall time, and on Ctrl-C; with
``resume=True`` it starts from the sink's last one. A block is a pure function of the
state, so a resumed run takes the same blocks on the same states as the uninterrupted
run: in float64 (or float32) its results are the same bits.
"""

from __future__ import annotations

import abc
import dataclasses
import sys
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import results as R
from ..errors import InputError
from ..progress import Progress, seconds
from .adjoint import ForwardAdjoint
from .base import AbstractSystem
from .saveat import SaveAt
from .simulate import simulate

__all__ = ["AbstractCheckpointSink", "DriveCheckpoint", "DriveResult", "drive", "status_of"]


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


@dataclasses.dataclass
class DriveCheckpoint:
    """The whole of a :func:`drive` loop between two blocks: what a resumed run needs.

    **Fields:** `state` the system's state (a pytree); `history` the histories so far (as
    :attr:`DriveResult.history`: the start and every step that advanced); `snapshots` those
    taken so far (``(t (s), fields)``); `n_steps` the steps taken; `i_target` the index in
    `targets` of the snapshot time being run to; `targets` the snapshot times and the end
    time (s), sorted.
    """

    state: object
    history: dict
    snapshots: list
    n_steps: int
    i_target: int
    targets: tuple


class AbstractCheckpointSink(abc.ABC):
    """Where :func:`drive` puts its checkpoints and finds the one to resume from.

    **Attributes:** `every_steps` (int or None) and `every_seconds` (s, float or None): a
    checkpoint is written once either has passed since the last one (checked between
    blocks, so at block granularity); both None: only on Ctrl-C.
    """

    every_steps: int | None = None
    every_seconds: float | None = None

    @abc.abstractmethod
    def write(self, checkpoint: DriveCheckpoint) -> None:
        """Store `checkpoint` (host side; numpy and jax arrays)."""

    @abc.abstractmethod
    def read(self, like: DriveCheckpoint) -> DriveCheckpoint:
        """The stored checkpoint, its pytrees shaped as those of `like` (the start of the
        run). Raises ``InputError`` when there is none or it does not match `like`."""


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


@dataclasses.dataclass(frozen=True)
class _Cursor:
    # the loop's position, replaced as one object so that a Ctrl-C between two statements
    # never pairs a state with the histories of another
    state: object
    n_steps: int
    n_chunks: int
    n_snaps: int
    i_target: int


def _check_sink(checkpoint):
    if checkpoint is None:
        return
    if not isinstance(checkpoint, AbstractCheckpointSink):
        raise InputError("checkpoint", type(checkpoint).__name__, "an AbstractCheckpointSink")
    n, s = checkpoint.every_steps, checkpoint.every_seconds
    if n is not None and (not isinstance(n, int | np.integer) or isinstance(n, bool) or n < 1):
        raise InputError("checkpoint.every_steps", n, "an int >= 1 or None")
    if s is not None and not (isinstance(s, int | float) and np.isfinite(s) and s > 0):
        raise InputError("checkpoint.every_seconds", s, "a finite number > 0 (s) or None")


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
    checkpoint: AbstractCheckpointSink | None = None,
    resume: bool = False,
) -> DriveResult:
    """Run `system` from `state0` to `t1` (s) on the host, in jitted blocks.

    **Arguments:** `system`, `state0`, `params` as for
    :func:`~jaximplode.integrate.simulate`; `t1` the end time (s); `ts` the snapshot times
    (s; those outside ``(t0, t1]`` are dropped); `block_steps` the steps per jitted block
    (static; one compile); `max_steps` the step limit, checked between blocks (a run may
    take up to ``block_steps - 1`` steps more); `progress` progress on stderr (the
    compile of the block, timed ahead of the first one; a bar over the simulated time; a
    line with the steps taken), none of which changes a result; `desc` its label;
    `checkpoint` a sink for :class:`DriveCheckpoint` s (see
    :class:`AbstractCheckpointSink`), or None; `resume` start from the sink's checkpoint
    (`state0` is then the run's start, the template the checkpoint is read against).

    Returns a :class:`DriveResult`. On Ctrl-C raises ``KeyboardInterrupt(DriveResult)``
    with status ``"interrupted"``, after handing the sink a checkpoint of the last block
    completed.
    """
    for name, v, lo in (("block_steps", block_steps, 1), ("max_steps", max_steps, 1)):
        if not isinstance(v, int | np.integer) or isinstance(v, bool) or v < lo:
            raise InputError(name, v, f"an int >= {lo}")
    t1 = float(t1)
    if not np.isfinite(t1):
        raise InputError("t1", t1, "a finite end time (s)")
    _check_sink(checkpoint)
    if resume and checkpoint is None:
        raise InputError("resume", resume, "False without a checkpoint sink")
    system = system.bind(params)
    t_dtype = jnp.result_type(system.time(state0))
    t0 = float(system.time(state0))
    targets = tuple(sorted({float(t) for t in ts if t0 < float(t) <= t1} | {t1}))
    r0 = _host(system.reductions(state0))
    chunks = [{**{k: np.asarray(v)[None] for k, v in r0.items()}, "t": np.asarray([t0])}]
    snaps = [(t0, _host(system.fields(state0)))]
    cur = _Cursor(state0, 0, 1, 1, 0)
    if resume:
        like = DriveCheckpoint(state0, chunks[0], snaps, 0, 0, targets)
        ck = checkpoint.read(like)
        if tuple(ck.targets) != targets:
            raise InputError(
                "resume", True, "a checkpoint of a run with the same snapshot and end times"
            )
        chunks, snaps = [ck.history], list(ck.snapshots)
        cur = _Cursor(ck.state, int(ck.n_steps), 1, len(snaps), int(ck.i_target))
    code = R.OK
    bar = None
    shown = Progress(progress)

    def start_display():
        # the first block's compile as a phase of its own (the block reuses the
        # executable), then the bar, whose time remaining is then that of the steps alone
        if float(system.time(cur.state)) < t1:
            first = jnp.asarray(targets[cur.i_target], t_dtype)
            shown.compile(f"the {desc} step", _block, system, cur.state, first, block_steps)
        if not (progress and t1 > t0):
            return None
        from tqdm import tqdm

        return tqdm(
            total=100,
            desc=desc,
            file=sys.stderr,
            leave=False,
            bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining}",
        )

    def show(t):
        if bar is not None:
            # the whole percent of the time reached, assigned (never a sum of float
            # increments, which can end a hair past the total: tqdm then warns and shows a
            # negative time remaining)
            new = int(min(100.0, max(0.0, 100.0 * (t - t0) / (t1 - t0))))
            if new != bar.n:
                bar.n = new
                bar.update(0)

    def snapshot_of(c):
        hist = _cat(chunks[: c.n_chunks])
        return DriveCheckpoint(c.state, hist, snaps[: c.n_snaps], c.n_steps, c.i_target, targets)

    last = [cur.n_steps, time.monotonic()]

    def due(c):
        n, s = checkpoint.every_steps, checkpoint.every_seconds
        return (n is not None and c.n_steps - last[0] >= n) or (
            s is not None and time.monotonic() - last[1] >= s
        )

    def partial(c, code, status=None):
        return DriveResult(
            c.state,
            _cat(chunks[: c.n_chunks]),
            snaps[: c.n_snaps],
            int(code),
            status or status_of(code),
            c.n_steps,
            _message(system, c.state, code, t1, c.n_steps),
        )

    wall0 = time.perf_counter()
    try:
        bar = start_display()  # in the try: a Ctrl-C while compiling keeps the start
        wall0 = time.perf_counter()
        show(float(system.time(cur.state)))
        for i in range(cur.i_target, len(targets)):
            # the target as the state's dtype rounds it: reached means that value
            target = jnp.asarray(targets[i], t_dtype)
            while code == R.OK and float(system.time(cur.state)) < float(target):
                if cur.n_steps >= max_steps:
                    code = R.MAX_STEPS
                    break
                new, *out = _block(system, cur.state, target, block_steps)
                c, n, h, ht, hv = _host(out)
                keep = hv.astype(bool)
                del chunks[cur.n_chunks :]  # a chunk a Ctrl-C left without its state
                chunks.append({**{k: v[keep] for k, v in h.items()}, "t": ht[keep]})
                cur = _Cursor(new, cur.n_steps + int(n), len(chunks), cur.n_snaps, i)
                show(float(system.time(cur.state)))
                if int(c) not in (R.OK, R.MAX_STEPS):  # MAX_STEPS: the block's, go on
                    code = int(c)
                elif checkpoint is not None and due(cur):
                    ck = snapshot_of(cur)
                    checkpoint.write(ck)
                    last[:] = [cur.n_steps, time.monotonic()]
                    # one chunk from here on: the next checkpoint concatenates less
                    chunks[:] = [ck.history]
                    cur = dataclasses.replace(cur, n_chunks=1)
            del snaps[cur.n_snaps :]
            snaps.append((float(system.time(cur.state)), _host(system.fields(cur.state))))
            cur = dataclasses.replace(cur, n_snaps=len(snaps), i_target=i + 1)
            if code != R.OK:
                break
    except KeyboardInterrupt as exc:
        at = cur
        if checkpoint is not None:
            checkpoint.write(snapshot_of(at))
        raise KeyboardInterrupt(partial(at, R.INTERRUPTED)) from exc
    finally:
        if bar is not None:
            if code == R.OK and float(system.time(cur.state)) >= float(jnp.asarray(t1, t_dtype)):
                show(t1)
            bar.close()
    t_end = float(system.time(cur.state))
    shown.line(
        f"{desc}: {cur.n_steps} steps to t = {t_end:.4g} s of {t1:.4g} s in "
        f"{seconds(time.perf_counter() - wall0)}"
    )
    return partial(cur, code)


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
