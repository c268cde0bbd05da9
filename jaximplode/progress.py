"""Progress on stderr for the host-side phases of a run (host side only, never traced).

A :class:`Progress` prints a line when a phase starts and one with its wall time when it
ends (:meth:`Progress.phase`), times the compile of a jitted function ahead of its first
call (:meth:`Progress.compile`: ``lower(...).compile()``, whose executable the first call
then reuses, so results are the same bits with or without it), and shows host loops as
tqdm bars (:meth:`Progress.counter` for loops of unknown length, such as the predictor's
load increments). Disabled (``Progress(False)``, the ``--quiet`` of the command line), it
prints nothing and compiles nothing ahead.

It depends on nothing else in jaximplode, so the host loops of every layer (the
predictor's path following, the driver's blocks, the case runners and the command line)
take it or a plain ``log`` callable without importing the command line.
"""

from __future__ import annotations

import contextlib
import sys
import time

__all__ = ["Progress", "seconds"]


def seconds(dt: float) -> str:
    """A wall time as the progress lines write it: ``0.42 s``, ``12.3 s``, ``3 min 05 s``."""
    if dt < 1.0:
        return f"{dt:.2f} s"
    if dt < 120.0:
        return f"{dt:.1f} s"
    m, s = divmod(int(round(dt)), 60)
    return f"{m} min {s:02d} s"


class _NullCounter:
    """The counter of a disabled :class:`Progress`: takes messages, shows nothing."""

    n = 0

    def __call__(self, msg: str = "") -> None:
        pass


class _Counter:
    """A tqdm bar without a total: each message that `counts` ticks it and becomes its
    postfix; any other message is printed as a line above it."""

    def __init__(self, progress, bar, counts):
        self._progress, self._bar, self._counts = progress, bar, counts
        self.n = 0

    def __call__(self, msg: str = "") -> None:
        if self._counts(msg):
            self.n += 1
            self._bar.set_postfix_str(msg, refresh=False)
            self._bar.update(1)
        else:
            self._progress.line(msg)


class Progress:
    """Progress lines and bars on stderr, or nothing.

    **Arguments:** `enabled` (False: every method does nothing, :meth:`compile` included);
    `file` the stream (default: ``sys.stderr`` as it is when a line is written).
    """

    def __init__(self, enabled: bool = True, file=None):
        self.enabled = bool(enabled)
        self._file = file

    @property
    def file(self):
        return self._file if self._file is not None else sys.stderr

    def line(self, msg: str) -> None:
        """Print `msg` as one line (above any bar that is showing)."""
        if self.enabled:
            from tqdm import tqdm

            tqdm.write(msg, file=self.file)

    __call__ = line  # a Progress is a ``log`` callable

    @contextlib.contextmanager
    def phase(self, what: str):
        """``what ...`` now and ``what: done in T`` when the block ends without raising."""
        self.line(f"{what} ...")
        t0 = time.perf_counter()
        yield
        self.line(f"{what}: done in {seconds(time.perf_counter() - t0)}")

    def compile(self, what: str, jitted, *args, **kwargs) -> None:
        """Trace and compile `jitted` (a ``jax.jit`` or ``equinox.filter_jit`` function) for
        `args` ahead of its first call, as the phase ``compiling WHAT``. JAX keeps the
        executable, so the first call runs it without compiling again; disabled, nothing is
        done and the first call compiles as it would anyway, and so does a function with no
        ``lower`` (not jitted, e.g. a test's stand-in)."""
        lower = getattr(jitted, "lower", None)
        if not self.enabled or lower is None:
            return
        with self.phase(f"compiling {what}"):
            lower(*args, **kwargs).compile()

    @contextlib.contextmanager
    def counter(self, desc: str, *, unit: str, counts=lambda msg: True):
        """A bar without a total (``desc: N units [elapsed]``), closed and cleared when the
        block ends; yields a ``log(msg)`` callable that ticks it where ``counts(msg)`` and
        prints any other message as a line. On leaving without an exception, the line
        ``desc: N units in T`` is printed."""
        if not self.enabled:
            yield _NullCounter()
            return
        from tqdm import tqdm

        t0 = time.perf_counter()
        bar = tqdm(
            desc=desc,
            unit=f" {unit}s",
            file=self.file,
            leave=False,
            bar_format="{desc}: {n_fmt}{unit} [{elapsed}]{postfix}",
        )
        tick = _Counter(self, bar, counts)
        try:
            yield tick
        finally:
            bar.close()
        wall = time.perf_counter() - t0
        units = unit if tick.n == 1 else f"{unit}s"
        self.line(f"{desc}: {tick.n} {units} in {seconds(wall)}")
