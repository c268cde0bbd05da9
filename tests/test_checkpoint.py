"""Checkpoints and resume (``jaximplode.checkpoint``, ``jaximplode run --resume``), and the
determinism of each kind of run, in float64.

- A ``sod`` run interrupted by Ctrl-C (the driver's block made to raise
  ``KeyboardInterrupt`` in its third call) and resumed with ``--resume`` writes a
  ``results.h5`` whose every dataset and summary attribute equals the uninterrupted run's
  bit for bit; the same run twice is bit-identical too. What ``--resume`` cannot continue
  exits 2 before any compile.
- SIGKILL of a ``jaximplode run`` subprocess (a checkpoint every block) at a random
  (seeded) moment, 0 to 50 ms after its first to fifth checkpoint, leaves a readable
  ``checkpoint.h5`` and no other file than it (a complete ``checkpoint.h5.new`` allowed)
  and ``case.toml``; resuming from it (in this process) gives the uninterrupted results bit
  for bit. The slow variant kills three times in a row, resuming in a subprocess.
- Determinism, the same float64 run twice: 1D fluid (above), 2D axisymmetric fluid, the
  shell alone (a ring under a pressure ramp; also interrupted and resumed through the
  Python route, :func:`jaximplode.integrate.drive` with a
  :class:`~jaximplode.checkpoint.RunCheckpoint`). The coupled run: the slow
  ``tests/coupling/test_resume_coupled.py``. Twice in one process means one compiled
  program run twice: this checks the execution (threads, reduction order), not that two
  compiles give the same program.
"""

import os
import signal
import subprocess
import sys
import time

import h5py
import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode.checkpoint import CHECKPOINT_NAME, RunCheckpoint
from jaximplode.cli import main
from jaximplode.integrate import ShellSystem, drive
from jaximplode.integrate import driver as D

# the grid of tests/test_cli_fluid.py (its compiled block may be in the compile cache): 100
# steps a block, four snapshot times, so a run of four blocks or more
SOD = ["sod", "--set", "grid.cells=60"]
FLAGS = ["--no-progress", "--dtype", "float64"]
# the SIGKILL runs: the same compiled block, a run of about 70 blocks
LONG = [*SOD, "--set", "run.t_end=50.0"]


def _contents(path):
    """Every dataset and the summary and root attributes of a results.h5 (no wall time)."""
    out = {}
    with h5py.File(path) as f:
        f.visititems(lambda n, d: out.update({n: d[()]}) if isinstance(d, h5py.Dataset) else 0)
        out.update({f"summary@{k}": v for k, v in f["summary"].attrs.items()})
        out.update({f"@{k}": f.attrs[k] for k in ("case", "dtype", "status")})
    return out


def _assert_same_results(a, b):
    ca, cb = _contents(a), _contents(b)
    assert ca.keys() == cb.keys()
    for k in ca:
        np.testing.assert_array_equal(ca[k], cb[k], err_msg=k)


def _interrupt_at(monkeypatch, call):
    block, calls = D._block, []

    def interrupted(*args):
        calls.append(1)
        if len(calls) == call:
            raise KeyboardInterrupt
        return block(*args)

    monkeypatch.setattr(D, "_block", interrupted)
    return lambda: monkeypatch.setattr(D, "_block", block)


def test_a_resumed_sod_run_is_bit_identical_and_so_is_a_rerun(tmp_path, monkeypatch, capsys):
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    assert main(["run", *SOD, "--out", str(a), *FLAGS]) == 0
    assert not (a / CHECKPOINT_NAME).exists()  # an ended run leaves none
    restore = _interrupt_at(monkeypatch, 3)
    assert main(["run", *SOD, "--out", str(b), *FLAGS, "--checkpoint-every", "1"]) == 130
    restore()
    assert "--resume" in capsys.readouterr().err
    with h5py.File(b / CHECKPOINT_NAME) as f:
        n, i = int(f.attrs["n_steps"]), int(f.attrs["i_target"])
        snaps = f["snapshots/time"].shape[0]
    with h5py.File(a / "results.h5") as f:
        n_all = int(f["summary"].attrs["steps"])
    print(f"\ncheckpoint at step {n} of {n_all}, snapshot time {i}, {snaps} snapshots")
    assert 0 < n < n_all and i >= 1 and snaps == i + 1  # past a snapshot, mid-run

    # what --resume refuses, before anything is compiled
    def refused(*argv):
        rc = main(["run", *argv])
        err = capsys.readouterr().err
        assert rc == 2, err
        return err

    assert "float64" in refused("--resume", str(b), "--dtype", "float32", "--no-progress")
    assert "CASE" in refused("sod", "--resume", str(b))
    assert "--set" in refused("--resume", str(b), "--set", "grid.cells=50")
    assert "checkpoint.h5" in refused("sod", "--out", str(b), *FLAGS)  # and results.h5
    assert "case.toml" in refused("--resume", str(tmp_path), "--no-progress")
    toml = (b / "case.toml").read_text()
    (b / "case.toml").write_text(toml.replace("t_end = 0.2", "t_end = 0.3"))
    assert "case.toml differs" in refused("--resume", str(b), "--no-progress")
    (b / "case.toml").write_text(toml)

    from jaximplode.checkpoint import DEFAULT_MINUTES

    assert main(["run", "--help"]) == 0  # the help states the default cadence
    assert f"(default: {DEFAULT_MINUTES:g};" in " ".join(capsys.readouterr().out.split())
    assert main(["run", "--resume", str(b), "--no-progress"]) == 0
    assert sorted(p.name for p in b.iterdir() if "checkpoint" in p.name) == []
    _assert_same_results(a / "results.h5", b / "results.h5")
    assert "no checkpoint.h5" in refused("--resume", str(b), "--no-progress")
    # determinism: the same float64 run again
    assert main(["run", *SOD, "--out", str(c), *FLAGS]) == 0
    _assert_same_results(a / "results.h5", c / "results.h5")


def _cli(*argv):
    import jax

    # the tests' compile cache (conftest.py), so the subprocess may read its programs
    env = dict(os.environ, JAX_PLATFORMS="cpu")
    env["JAXIMPLODE_CACHE_DIR"] = str(jax.config.jax_compilation_cache_dir)
    code = "import sys; from jaximplode.cli import main; sys.exit(main())"
    return subprocess.Popen(
        [sys.executable, "-c", code, "run", *argv],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def _kill_after_checkpoints(proc, folder, k, delay):
    """SIGKILL `proc` `delay` s after it has been seen to write its `k`-th checkpoint (each
    rename gives checkpoint.h5 a new inode; polling may miss some, so at least `k`).
    True if it was killed (and not ended first)."""
    path, seen, last = folder / CHECKPOINT_NAME, 0, None
    deadline = time.monotonic() + 600
    while seen < k:
        if proc.poll() is not None or time.monotonic() > deadline:
            return False
        try:
            ino = path.stat().st_ino
        except FileNotFoundError:
            ino = None
        if ino is not None and ino != last:
            seen, last = seen + 1, ino
        time.sleep(0.001)
    time.sleep(delay)
    if proc.poll() is not None:
        return False
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    return True


def _check_what_a_kill_left(folder):
    names = {p.name for p in folder.iterdir()}
    assert names - {"case.toml", CHECKPOINT_NAME, CHECKPOINT_NAME + ".new"} == set(), names
    for name in names & {CHECKPOINT_NAME, CHECKPOINT_NAME + ".new"}:
        with h5py.File(folder / name) as f:  # readable, every array whole
            f.visititems(lambda n, d: d[()] if isinstance(d, h5py.Dataset) else None)
            n = int(f.attrs["n_steps"])
            assert f["history/0"].shape[0] >= 1 and f.attrs["dtype"] == "float64"
    toml = (folder / "case.toml").read_text()
    RunCheckpoint(folder / CHECKPOINT_NAME, case_toml=toml, dtype="float64").check()
    return n


def _killed_runs(tmp_path, moments):
    """The long run killed at each moment ``(k, delay)`` in turn (:func:`_kill_after_checkpoints`;
    the first from a fresh start, the others resumed), then resumed to its end in this
    process. Returns the folder."""
    out = tmp_path / "killed"
    for i, (k, delay) in enumerate(moments):
        argv = [*LONG, "--out", str(out)] if i == 0 else ["--resume", str(out)]
        proc = _cli(*argv, *FLAGS, "--checkpoint-every", "1")
        killed = _kill_after_checkpoints(proc, out, k, delay)
        err = proc.stderr.read()
        proc.stderr.close()
        assert killed, f"the run ended before its kill ({proc.returncode}): {err[-400:]}"
        n = _check_what_a_kill_left(out)
        print(f"\nkilled {delay * 1e3:.1f} ms after checkpoint {k} or later: at step {n}")
    assert main(["run", "--resume", str(out), "--no-progress"]) == 0
    return out


def _moments(seed, n):
    rng = np.random.default_rng(seed)
    return [(int(rng.integers(1, 6)), float(rng.uniform(0.0, 0.05))) for _ in range(n)]


def test_sigkill_leaves_a_readable_checkpoint_and_the_resumed_run_matches(tmp_path):
    out = _killed_runs(tmp_path, _moments(31, 1))
    ref = tmp_path / "ref"
    assert main(["run", *LONG, "--out", str(ref), *FLAGS]) == 0
    _assert_same_results(ref / "results.h5", out / "results.h5")


@pytest.mark.slow  # four subprocess starts
def test_sigkill_three_times_in_a_row(tmp_path):
    out = _killed_runs(tmp_path, _moments(5, 3))
    ref = tmp_path / "ref"
    assert main(["run", *LONG, "--out", str(ref), *FLAGS]) == 0
    _assert_same_results(ref / "results.h5", out / "results.h5")


def _tree_equal(a, b):
    import jax

    la, lb = jax.tree.leaves(a), jax.tree.leaves(b)
    assert len(la) == len(lb)
    for x, y in zip(la, lb, strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def test_a_2d_axisymmetric_fluid_run_twice_is_bit_identical(tmp_path):
    from jaximplode.cases.fluid_kind import run
    from jaximplode.config import apply_overrides, load_case

    from .test_cli_fluid import AXI  # an air bubble in water, axisymmetric

    path = tmp_path / "axi.toml"
    path.write_text(AXI)
    case = load_case(str(path))
    # a smaller program than the default scheme's (the compile is most of this test)
    apply_overrides(case, ["numerics.reconstruction=first-order", "numerics.stepper=euler"])
    a, b = run(case, dtype="float64"), run(case, dtype="float64")
    assert a.status == "done" and len(a.time) > 2
    _tree_equal(
        (a.time, a.sensors, a.energy, a.totals, a.fields),
        (b.time, b.sensors, b.energy, b.totals, b.fields),
    )


def test_the_shell_alone_resumes_bit_identical_and_runs_deterministically(tmp_path, monkeypatch):
    from jaximplode.shell import PressureRamp, aluminium_6061_t6, init_state, make_ring

    ring = make_ring(0.02, 0.001, aluminium_6061_t6(elastic=True), 24, ovality=0.01)
    load = PressureRamp(0.0, 2e11, 1e7)
    dt = float(ring.stable_dt(0.8))
    s0 = init_state(ring, load, dt=dt)
    system = ShellSystem(ring, load, dt, damping=50.0)
    kw = dict(t1=60 * dt, ts=(20 * dt, 40 * dt), block_steps=8)
    ref = drive(system, s0, **kw)
    assert ref.status == "done" and ref.n_steps >= 60
    _tree_equal(
        (ref.state, ref.history, ref.snapshots),
        (lambda r: (r.state, r.history, r.snapshots))(drive(system, s0, **kw)),
    )

    sink = RunCheckpoint(
        tmp_path / CHECKPOINT_NAME, case_toml="ring", dtype="float64", every_steps=8
    )
    restore = _interrupt_at(monkeypatch, 5)
    with pytest.raises(KeyboardInterrupt):
        drive(system, s0, **kw, checkpoint=sink)
    restore()
    assert sink.written >= 4
    sink = RunCheckpoint(sink.path, case_toml="ring", dtype="float64")
    res = drive(system, s0, **kw, checkpoint=sink, resume=True)
    assert res.status == "done" and res.n_steps == ref.n_steps
    _tree_equal((ref.state, ref.history, ref.snapshots), (res.state, res.history, res.snapshots))
    # a checkpoint of another run is refused
    from jaximplode.errors import InputError

    with pytest.raises(InputError, match="case"):
        other = RunCheckpoint(sink.path, case_toml="another ring", dtype="float64")
        drive(system, s0, **kw, checkpoint=other, resume=True)
    with pytest.raises(InputError, match="snapshot"):
        drive(system, s0, **dict(kw, ts=(30 * dt,)), checkpoint=sink, resume=True)
    assert jnp.all(jnp.isfinite(res.state.x))


def test_atomic_writes_with_and_without_an_unnamed_file(tmp_path, monkeypatch):
    import jaximplode.checkpoint as C

    path = tmp_path / CHECKPOINT_NAME
    for unnamed in (True, False):
        if not unnamed:  # a file system without O_TMPFILE: a named temporary file
            monkeypatch.setattr(C, "_write_unnamed", lambda *a: False)
            (tmp_path / f".{CHECKPOINT_NAME}.left-by-a-kill.tmp").write_bytes(b"partial")
        for data in (b"first", b"second"):
            C.write_atomic(path, data)
            assert path.read_bytes() == data
            assert [p.name for p in tmp_path.iterdir()] == [CHECKPOINT_NAME]
