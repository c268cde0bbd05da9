"""The host driver ``jaximplode.integrate.drive``: a run that stops before its end time is
never ``done``.

A state whose CFL step is not finite while its conserved state is (here a cell emptied of
mass: both partial densities 0, so its velocity, pressure and sound speed are 0/0) makes
every step a no-op that sets no failure code: a NaN step is not ``> 0``. The driver must
call that ``stalled``, not take "no progress" for the end of the run.
"""

import warnings

import numpy as np
import pytest

from jaximplode import results as R
from jaximplode.integrate import FluidSystem, drive
from jaximplode.integrate import driver as D
from jaximplode.simulate import diagnose, run_host

from .test_integrate import tube

BLOCK = 5


def _system(stall=False):
    solver, st0, sens = tube(simple=True)
    if stall:
        # cell 30 emptied of mass (finite conserved state): velocity and pressure NaN
        U = st0.U.at[0, 30].set(0.0).at[1, 30].set(0.0)
        st0 = solver.init(U)
    return FluidSystem(solver, sens), st0


def test_a_stalled_time_step_is_its_own_status_with_a_diagnosis():
    system, st0 = _system(stall=True)
    res = drive(system, st0, t1=1e-4, block_steps=BLOCK)
    assert res.status == "stalled" and res.result == R.STALLED
    assert float(res.state.t) == 0.0 and res.n_steps == 0
    assert res.history["t"].shape == (1,)  # the start only
    assert "no longer advances" in res.message
    # the fluid's host loop writes the code into the state, and diagnose names the cell
    state, hist, snaps = run_host(
        system.solver, st0, t1=1e-4, sensors=system.sensors, block_steps=BLOCK
    )
    assert int(state.result) == R.STALLED
    msg = diagnose(system.solver, state)
    print("\n" + msg)
    assert "cell (30,)" in msg and "nan" in msg


def test_step_limit_done_snapshots_and_a_clean_progress_bar(capsys):
    system, st0 = _system()
    res = drive(system, st0, t1=1.0, block_steps=BLOCK, max_steps=2 * BLOCK)
    assert res.status == "max-steps" and res.result == R.MAX_STEPS
    assert res.n_steps == 2 * BLOCK and res.history["t"].shape == (1 + 2 * BLOCK,)
    capsys.readouterr()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # tqdm's clamping warning, for one
        res = drive(system, st0, t1=1e-4, ts=(3e-5, 6e-5, 2.0), block_steps=BLOCK, progress=True)
    err = capsys.readouterr().err
    assert res.status == "done" and res.result == R.OK and res.message == "ok"
    assert float(res.state.t) == 1e-4
    assert [t for t, _ in res.snapshots] == [0.0, 3e-5, 6e-5, 1e-4]
    t = res.history["t"]
    assert t[0] == 0.0 and t[-1] == 1e-4 and np.all(np.diff(t) > 0)
    assert 3e-5 in t and 6e-5 in t  # the steps land on the snapshot times
    assert "run:" in err and "-00:" not in err  # the bar was shown, never past its end


def test_ctrl_c_carries_the_partial_results(monkeypatch):
    system, st0 = _system()
    calls = []
    block = D._block

    def interrupted(*args):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return block(*args)

    monkeypatch.setattr(D, "_block", interrupted)
    with pytest.raises(KeyboardInterrupt) as e:
        drive(system, st0, t1=1.0, block_steps=BLOCK)
    res = e.value.args[0]
    assert res.status == "interrupted" and res.result == R.INTERRUPTED
    assert res.n_steps == BLOCK and res.history["t"].shape == (1 + BLOCK,)
    assert float(res.state.t) == float(res.history["t"][-1]) > 0


def test_a_fluid_case_stopped_by_its_step_limit_is_not_done():
    from jaximplode.cases.fluid_kind import run

    from .fluid.helpers import case

    c = case("sod", grid={"x": {"cells": [40]}}, numerics={"block_steps": 4})
    c["run"]["max_steps"] = 8
    out = run(c, dtype="float64")
    print(f"\n{out.status}: {out.diagnosis}")
    assert out.status == "max-steps" and out.summary["steps"] == 8
    assert "max_steps" in out.diagnosis and out.summary["final_time"] < 0.2


@pytest.mark.slow  # about 4 minutes: the default case, float64, in a subprocess
def test_default_bubble_collapse_run_reaches_its_end_time(tmp_path):
    """The command line's default run (the case's ``numerics.dtype``, float64), in a
    process of its own: the tests' x64 setting is not the command line's. Measured: done
    at 110 us in 237 s (float32 stops unphysical at 36 us, see the case's comment)."""
    import subprocess
    import sys

    import h5py

    out = tmp_path / "bubble"
    cmd = [sys.executable, "-c", "import sys; from jaximplode.cli import main; sys.exit(main())"]
    p = subprocess.run(
        cmd + ["run", "bubble-collapse", "--out", str(out), "--no-progress"],
        capture_output=True,
        text=True,
        timeout=1800,
    )
    print(f"\nexit {p.returncode}: {p.stderr.strip()[-400:]}")
    with h5py.File(out / "results.h5") as f:
        status, t_last, dtype = f.attrs["status"], float(f["time"][-1]), f.attrs["dtype"]
    assert dtype == "float64"
    assert status == "done" and p.returncode == 0
    assert t_last == pytest.approx(110e-6, rel=1e-9)
