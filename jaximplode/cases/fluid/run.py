"""Running a fluid case with the host driver (host side)."""

from __future__ import annotations

from ... import results as R
from ...output import RunOutput
from .build import build
from .report import to_output


def run(case, *, dtype="float32", progress=False, checkpoint=None, resume=False) -> RunOutput:
    """Run a fluid case with the host driver (:func:`jaximplode.integrate.drive`). The
    status says why a run stopped short of ``run.t_end``: ``unphysical``, ``max-steps``,
    ``stalled`` (a time step that no longer advances the time) or ``interrupted``.
    `checkpoint` (a :class:`jaximplode.checkpoint.RunCheckpoint`, or None) and `resume`
    as for :func:`~jaximplode.integrate.drive`: a resumed run rebuilds its start from the
    case and continues from the checkpoint."""
    from ...integrate import FluidSystem, drive
    from ...simulate import diagnose, diagnose_stall

    solver, U0, sensors, opts = build(case, dtype)
    state0 = solver.init(U0)
    t_end = opts["t_end"]
    snaps = [t_end * (i + 1) / opts["snapshots"] for i in range(opts["snapshots"])]
    try:
        res = drive(
            FluidSystem(solver, sensors),
            state0,
            t1=t_end,
            ts=snaps,
            block_steps=opts["block_steps"],
            max_steps=opts["max_steps"],
            progress=progress,
            desc="fluid",
            checkpoint=checkpoint,
            resume=resume,
        )
    except KeyboardInterrupt as exc:
        res = exc.args[0]
        hist = {k: v[1:] for k, v in res.history.items()}
        out = to_output(solver, sensors, state0, hist, res.snapshots, "interrupted", None)
        raise KeyboardInterrupt(out) from None
    diagnosis = None
    if res.result == R.STALLED:
        diagnosis = diagnose_stall(solver, res.state)
    elif int(res.state.result) != R.OK:
        diagnosis = diagnose(solver, res.state)
    elif res.result != R.OK:
        diagnosis = res.message
    hist = {k: v[1:] for k, v in res.history.items()}  # to_output adds the initial record
    return to_output(solver, sensors, state0, hist, res.snapshots, res.status, diagnosis)
