"""Checkpoints of a run: ``DIR/checkpoint.h5`` (host side, h5py; never traced).

:class:`RunCheckpoint` is the sink of :func:`jaximplode.integrate.drive` that
``jaximplode run`` uses: it stores the driver's whole loop state
(:class:`~jaximplode.integrate.driver.DriveCheckpoint`: the system's state pytree, the
histories and snapshots so far, the step count, the snapshot time being run to) with the
resolved case (TOML text) and the dtype, and reads it back for ``jaximplode run --resume``.

**Layout.** Root attributes ``format`` (``"jaximplode-checkpoint"``), ``format_version``,
``jaximplode_version``, ``case``, ``dtype``, ``n_steps``, ``i_target``, ``targets`` (s)
and the caller's ``meta`` entries as ``meta_<name>``; groups ``state``,
``history`` and ``snapshots`` of datasets ``0``, ``1``, ... (the array leaves in
``jax.tree.flatten`` order, each with its key path in the attribute ``path``), the snapshots
stacked along a first axis, with ``snapshots/time``. Nothing is pickled: the pytree
structure comes from the run's start, rebuilt from the case (a like-shaped template), and
every leaf is checked against it (count, dtype, shape).

**Atomicity.** The file is built in memory (HDF5's core driver), written into an unnamed
file in the same folder (``O_TMPFILE``), fsynced, linked as ``checkpoint.h5.new`` and
renamed onto ``checkpoint.h5``; the folder is then fsynced. A process killed at any moment
leaves the previous checkpoint whole, and never a partial file: an unnamed file vanishes
with the process, and ``checkpoint.h5.new`` is complete before it has its name (if a kill
leaves it, it is the newer checkpoint; :meth:`RunCheckpoint.read` takes it). Where the
file system has no ``O_TMPFILE``, a named temporary file ``.checkpoint.h5.*.tmp`` is used
instead and removed on failure; one a kill leaves is removed by the next write or read.
"""

from __future__ import annotations

import contextlib
import os
import pathlib

import equinox as eqx
import h5py
import jax
import numpy as np

from .errors import InputError
from .integrate.driver import AbstractCheckpointSink, DriveCheckpoint

__all__ = [
    "CHECKPOINT_FILES",
    "CHECKPOINT_NAME",
    "DEFAULT_MINUTES",
    "RunCheckpoint",
    "stored_dtype",
    "write_atomic",
]

CHECKPOINT_NAME = "checkpoint.h5"
# every name a checkpoint can have in a run folder (what `jaximplode run --overwrite` removes)
CHECKPOINT_FILES = (CHECKPOINT_NAME, CHECKPOINT_NAME + ".new")
# The default cadence of `jaximplode run`: a checkpoint costs a fraction of a second (the
# state and histories of the default experiment run are a few MB), so every 10 minutes
# costs nothing measurable and loses at most 10 minutes of a long run; the default
# `experiment` run (about 4 minutes) writes none until Ctrl-C.
DEFAULT_MINUTES = 10.0

_FORMAT = "jaximplode-checkpoint"
_FORMAT_VERSION = 1


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("jaximplode")
    except PackageNotFoundError:
        return "unknown"


def _arrays(tree):
    """The array leaves of `tree` with their key paths (``jax.tree.flatten`` order)."""
    arrays, _ = eqx.partition(tree, eqx.is_array)
    flat = jax.tree_util.tree_flatten_with_path(arrays)[0]
    return [(jax.tree_util.keystr(k), v) for k, v in flat]


def _put(group: h5py.Group, leaves, stack: bool = False) -> None:
    for i, (path, v) in enumerate(leaves):
        d = group.create_dataset(str(i), data=np.stack(v) if stack else np.asarray(v))
        d.attrs["path"] = path


def _image(ck: DriveCheckpoint, attrs: dict) -> bytes:
    """The checkpoint as the bytes of an HDF5 file (built in memory)."""
    fid = h5py.File(f"checkpoint-{os.getpid()}-{id(ck)}", "w", driver="core", backing_store=False)
    with fid as f:
        for k, v in attrs.items():
            f.attrs[k] = v
        f.attrs["n_steps"] = int(ck.n_steps)
        f.attrs["i_target"] = int(ck.i_target)
        f.attrs["targets"] = np.asarray(ck.targets, np.float64)
        _put(f.create_group("state"), _arrays(ck.state))
        _put(f.create_group("history"), _arrays(ck.history))
        g = f.create_group("snapshots")
        g.create_dataset("time", data=np.asarray([t for t, _ in ck.snapshots], np.float64))
        per = [_arrays(fields) for _, fields in ck.snapshots]
        _put(g, [(per[0][j][0], [p[j][1] for p in per]) for j in range(len(per[0]))], True)
        f.flush()
        return f.id.get_file_image()


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]
    os.fsync(fd)


def _stale_temps(path: pathlib.Path):
    """The named temporary files of `path` that a killed write left (see write_atomic)."""
    return sorted(path.parent.glob(f".{path.name}.*.tmp"))


def _write_unnamed(folder: pathlib.Path, dirfd: int, name: str, data: bytes) -> bool:
    """Write `data` into an unnamed file in `folder` and link it as `name` once complete
    (Linux ``O_TMPFILE``); False where the file system cannot."""
    try:
        fd = os.open(folder, os.O_TMPFILE | os.O_WRONLY, 0o666)
    except (AttributeError, OSError):
        return False
    try:
        _write_all(fd, data)
        with contextlib.suppress(FileNotFoundError):
            os.unlink(name, dir_fd=dirfd)
        try:
            # linkat(AT_SYMLINK_FOLLOW) through /proc names the file (a dir_fd makes
            # Python call linkat, not link)
            os.link(f"/proc/self/fd/{fd}", name, dst_dir_fd=dirfd, follow_symlinks=True)
        except OSError:
            return False
    finally:
        os.close(fd)
    return True


def write_atomic(path, data: bytes) -> pathlib.Path:
    """Write `data` to `path` so that a kill at any moment leaves either the old file or the
    new one, whole, and no partial file (see the module docstring)."""
    import tempfile

    path = pathlib.Path(path)
    folder = path.parent
    new = path.name + ".new"
    dirfd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        if not _write_unnamed(folder, dirfd, new, data):
            for stale in _stale_temps(path):
                stale.unlink(missing_ok=True)
            tfd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=".tmp")
            try:
                _write_all(tfd, data)
                os.close(tfd)
                tfd = None
                os.chmod(tmp, 0o666 & ~_umask())
                os.replace(tmp, folder / new)
            except BaseException:
                if tfd is not None:
                    os.close(tfd)
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(tmp)
                raise
        os.replace(new, path.name, src_dir_fd=dirfd, dst_dir_fd=dirfd)
        os.fsync(dirfd)
    finally:
        os.close(dirfd)
    return path


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def stored_dtype(path) -> str | None:
    """The dtype a checkpoint at `path` (or its ``.new``) was written in; None if there is
    none or it cannot be read."""
    path = pathlib.Path(path)
    for p in (path.with_name(path.name + ".new"), path):
        if p.is_file():
            with contextlib.suppress(OSError), h5py.File(p, "r") as f:
                d = f.attrs.get("dtype")
                return d if isinstance(d, str) else None
    return None


class RunCheckpoint(AbstractCheckpointSink):
    """``DIR/checkpoint.h5`` for :func:`jaximplode.integrate.drive`.

    **Arguments:** `path` the checkpoint file (``DIR/checkpoint.h5``); `case_toml` the
    resolved case (TOML text) and `dtype` (``"float32"`` or ``"float64"``), both stored and
    both required to match on :meth:`read`; `every_steps` (int >= 1) and/or
    `every_minutes` (wall time, min > 0): the cadence (None: only on Ctrl-C); `meta` a dict
    of scalars or strings a kind stores beside them and requires to match on resume (e.g.
    the implosion's predictor pressure, which a resumed run recomputes).
    """

    def __init__(
        self,
        path,
        *,
        case_toml: str,
        dtype: str,
        every_steps: int | None = None,
        every_minutes: float | None = DEFAULT_MINUTES,
        meta: dict | None = None,
    ):
        if every_minutes is not None and not (
            isinstance(every_minutes, int | float) and 0 < every_minutes < float("inf")
        ):
            raise InputError("--checkpoint-minutes", every_minutes, "a number > 0 (min)")
        self.path = pathlib.Path(path)
        self.case_toml = case_toml
        self.dtype = dtype
        self.every_steps = every_steps
        self.every_seconds = None if every_minutes is None else 60.0 * float(every_minutes)
        self.meta = dict(meta or {})
        self.written = 0  # checkpoints written, and writes that failed
        self.failed = 0

    def _attrs(self) -> dict:
        out = {
            "format": _FORMAT,
            "format_version": _FORMAT_VERSION,
            "jaximplode_version": _version(),
            "case": self.case_toml,
            "dtype": self.dtype,
        }
        out.update({f"meta_{k}": v for k, v in self.meta.items()})
        return out

    def write(self, checkpoint: DriveCheckpoint) -> None:
        """Write `checkpoint` atomically. A write that fails (a full disk, a folder gone)
        warns on stderr and leaves the run going, with the previous checkpoint in place."""
        try:
            write_atomic(self.path, _image(checkpoint, self._attrs()))
        except OSError as exc:
            import sys

            self.failed += 1
            print(f"warning: checkpoint not written: {exc}", file=sys.stderr)
            return
        self.written += 1

    def exists(self) -> bool:
        return self.path.is_file() or self.path.with_name(self.path.name + ".new").is_file()

    def remove(self) -> None:
        """Remove the checkpoint (a run that ended has no use for it)."""
        for name in CHECKPOINT_FILES:
            (self.path.parent / name).unlink(missing_ok=True)
        for stale in _stale_temps(self.path):
            stale.unlink(missing_ok=True)

    def _bad(self, accepted: str, hint: str | None = None) -> InputError:
        return InputError("--resume", str(self.path.parent), accepted, hint=hint)

    def check(self) -> None:
        """Check that the checkpoint exists and is of this case and dtype (its attributes
        only; :meth:`read` checks the arrays too). Raises ``InputError``."""
        self._open(lambda f: self._check(f.attrs))

    def read(self, like: DriveCheckpoint) -> DriveCheckpoint:
        return self._open(lambda f: self._read(f, like))

    def _open(self, fn):
        new = self.path.with_name(self.path.name + ".new")
        if new.is_file():  # complete (named only once written): the newer of the two
            os.replace(new, self.path)
        for stale in _stale_temps(self.path):
            stale.unlink(missing_ok=True)
        if not self.path.is_file():
            raise self._bad(
                f"a run folder with a {CHECKPOINT_NAME}", hint=f"no {self.path.name} there"
            )
        try:
            with h5py.File(self.path, "r") as f:
                return fn(f)
        except (OSError, KeyError) as exc:
            raise self._bad("a readable checkpoint", hint=f"{self.path.name}: {exc}") from None

    def _check(self, a) -> None:
        if a.get("format") != _FORMAT:
            raise self._bad("a jaximplode checkpoint", hint=f"{self.path.name} is not one")
        if a.get("dtype") != self.dtype:
            raise self._bad(
                f"a checkpoint of a {self.dtype} run (or --dtype {a.get('dtype')})",
                hint=f"the checkpoint is of a {a.get('dtype')} run",
            )
        if a.get("case") != self.case_toml:
            raise self._bad(
                "a checkpoint of the case in case.toml",
                hint="case.toml differs from the case the checkpoint was written for",
            )

    def _read(self, f: h5py.File, like: DriveCheckpoint) -> DriveCheckpoint:
        a = f.attrs
        self._check(a)
        for k, v in self.meta.items():
            stored = a.get(f"meta_{k}")
            if stored is None or not np.array_equal(stored, v):
                raise self._bad(
                    f"a checkpoint whose {k} is that of the resumed run ({v!r})",
                    hint=f"the checkpoint has {stored!r}",
                )
        snap_like = like.snapshots[0][1]
        state = self._tree(f["state"], like.state, "state")
        history = self._tree(f["history"], like.history, "history", lead=True)
        g = f["snapshots"]
        times = np.asarray(g["time"])
        stacked = self._tree(g, snap_like, "snapshots", lead=True, skip=("time",), stacked=True)
        snaps = [
            (float(t), jax.tree.map(lambda x, i=i: np.asarray(x[i]), stacked))
            for i, t in enumerate(times)
        ]
        return DriveCheckpoint(
            state,
            history,
            snaps,
            int(a["n_steps"]),
            int(a["i_target"]),
            tuple(float(t) for t in np.asarray(a["targets"])),
        )

    def _tree(self, group, like, what, lead=False, skip=(), stacked=False):
        """`like` with its array leaves replaced by those of `group`, checked against them
        (dtype and shape; with `lead`, the shape past a first axis of any length, of `like`
        too unless `stacked`: then the stored arrays are `like`'s stacked)."""
        arrays, static = eqx.partition(like, eqx.is_array)
        leaves, treedef = jax.tree.flatten(arrays)
        names = [n for n in group if n not in skip]
        if len(names) != len(leaves):
            raise self._bad(
                "a checkpoint of this case's run",
                hint=f"{what}: {len(names)} arrays stored, {len(leaves)} expected",
            )
        out = []
        for i, ref in enumerate(leaves):
            d = group[str(i)]
            want = np.shape(ref)[1:] if lead and not stacked else np.shape(ref)
            got = d.shape[1:] if lead else d.shape
            if d.dtype != np.dtype(ref.dtype) or tuple(got) != tuple(want):
                raise self._bad(
                    "a checkpoint of this case's run",
                    hint=f"{what} {d.attrs.get('path', i)}: {d.dtype}{list(d.shape)} stored, "
                    f"{np.dtype(ref.dtype)}{list(np.shape(ref))} expected",
                )
            v = d[()]
            # the state goes back to the device as the run's start had it
            out.append(jax.numpy.asarray(v) if isinstance(ref, jax.Array) else v)
        return eqx.combine(jax.tree.unflatten(treedef, out), static)
