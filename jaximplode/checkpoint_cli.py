"""The command line's checkpoint options of ``jaximplode run`` (host side; light imports,
so that building the parser stays fast): ``--resume DIR``, ``--checkpoint-every N`` and
``--checkpoint-minutes M``. The checkpoints themselves: :mod:`jaximplode.checkpoint`."""

from __future__ import annotations

import argparse
import math
import pathlib

from .errors import InputError

__all__ = ["add_arguments", "resume_folder", "sink_for"]


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not an int >= 1")
    return value


def _minutes(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not (0 <= value < math.inf):
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of minutes >= 0")
    return value


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``--resume``, ``--checkpoint-every`` and ``--checkpoint-minutes`` to `p`."""
    p.add_argument(
        "--resume",
        metavar="DIR",
        help="continue the run in DIR from DIR/checkpoint.h5 (its case.toml as is, no CASE "
        "or --set), to the same results as the run without a stop",
    )
    p.add_argument(
        "--checkpoint-every",
        metavar="N",
        type=_positive_int,
        default=None,
        help="also write DIR/checkpoint.h5 every N steps (at the end of a block of "
        "numerics.block_steps steps; default: by wall time only)",
    )
    p.add_argument(
        "--checkpoint-minutes",
        metavar="M",
        type=_minutes,
        default=None,
        help="write DIR/checkpoint.h5 every M minutes of wall time, and on Ctrl-C "
        "(default: 10; 0: only on Ctrl-C); removed when the run ends",
    )


def resume_folder(args) -> pathlib.Path:
    """The run folder of ``run --resume DIR``; raises ``InputError`` for what a resumed run
    cannot take (a case, --set, --out elsewhere, --overwrite) and for a folder without its
    case.toml."""
    outdir = pathlib.Path(args.resume)
    for flag, value, given in (
        ("CASE", args.case, args.case is not None),
        ("--set", args.set, bool(args.set)),
        ("--overwrite", True, args.overwrite),
        ("--out", args.out, args.out is not None and pathlib.Path(args.out) != outdir),
    ):
        if given:
            raise InputError(
                flag, value, "none with --resume (a resumed run takes DIR/case.toml as is)"
            )
    if not (outdir / "case.toml").is_file():
        raise InputError(
            "--resume", str(outdir), "a run folder with its case.toml", hint="no case.toml there"
        )
    return outdir


def sink_for(args, outdir: pathlib.Path, case_toml: str):
    """The :class:`~jaximplode.checkpoint.RunCheckpoint` of a run into `outdir` with the
    options in `args` (``args.dtype`` resolved). On ``--resume`` it is checked at once (a
    checkpoint there, of this case and dtype), before a predictor's minutes."""
    from .checkpoint import CHECKPOINT_NAME, DEFAULT_MINUTES, RunCheckpoint

    minutes = DEFAULT_MINUTES if args.checkpoint_minutes is None else args.checkpoint_minutes
    sink = RunCheckpoint(
        outdir / CHECKPOINT_NAME,
        case_toml=case_toml,
        dtype=args.dtype,
        every_steps=args.checkpoint_every,
        every_minutes=minutes if minutes > 0 else None,
    )
    if args.resume is not None:
        sink.check()
    return sink
