"""Progress on stderr: each phase of a run has its line, ``--quiet`` prints nothing, no
warning is raised, and the results are the same bits either way.

The CLI test runs the Sod tube at the 60 cells of ``test_cli_fluid.py`` (the same compiled
step); the predictor and the calibration are checked through their host loops with a
stand-in for the shell's Newton solve (its compile takes minutes on 2 cores), and through
the real shell in ``test_progress_workflows.py``.
"""

import math
import warnings

import h5py
import numpy as np
import pytest

from jaximplode import plot
from jaximplode.cases.implosion import predict as P
from jaximplode.cli import main
from jaximplode.progress import Progress, seconds

SOD = ["run", "sod", "--set", "grid.cells=60"]


def _datasets(path):
    out = {}

    def take(name, obj):
        if isinstance(obj, h5py.Dataset):
            out[name] = obj[()]

    with h5py.File(path) as f:
        f.visititems(take)
    return out


def test_run_prints_each_phase_quiet_prints_nothing_same_bits(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    # the figures have their own tests; here only their phase's line is checked
    monkeypatch.setattr(plot, "make_plots", lambda out, outdir, **kw: [])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # tqdm's clamping warning, for one
        assert main([*SOD, "--out", "q", "--quiet", "--xdmf"]) == 0
        quiet = capsys.readouterr()
        assert main([*SOD, "--out", "p", "--xdmf"]) == 0
        shown = capsys.readouterr()
    assert quiet.err == "" and quiet.out == ""
    err = shown.err
    for line in (
        "compiling the fluid step ...\n",
        "compiling the fluid step: done in ",
        "fluid:   0%|",
        "steps to t = 0.2 s of 0.2 s in ",
        "writing p/results.h5 ...\n",
        "writing p/results.h5: done in ",
        "drawing the figures: done in ",
        "writing the ParaView files: done in ",
        "done: wrote p (",
    ):
        assert line in err, line
    assert "-00:" not in err and "warning" not in err.lower()
    # phases in the order they run
    order = ["compiling the fluid step: done", "steps to t =", "results.h5: done", "ParaView"]
    assert sorted(order, key=err.index) == order
    a, b = _datasets("q/results.h5"), _datasets("p/results.h5")
    assert a.keys() == b.keys() and len(a) > 10
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


class _Pred:
    def __init__(self, p):
        self.collapse_pressure = p


def _fake_predict(case, *, method=None, log=None):
    """The static path's lines as predict_collapse_static gives them, and p_c = k t^2."""
    if log:
        log("compiling the Newton iteration ...")
        log("compiling the Newton iteration: done in 0.0 s")
        for k in range(1, 4):
            log(f"increment {k}: withdrawn {k}e-07 m^3, p {k}e+06 Pa, 2 iterations")
    return _Pred(3e12 * float(case["tube"]["thickness"]) ** 2)


def _case():
    return {
        "tube": {"thickness": 1e-3},
        "solver": {"method": "static"},
        "calibration": {
            "target_collapse_pressure": 4e6,
            "tolerance": 1e-6,
            "slope_step": 0.01,
            "max_iterations": 8,
        },
    }


def test_calibration_and_predictor_lines(capsys, monkeypatch):
    monkeypatch.setattr(P, "predict", _fake_predict)
    shown = Progress()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        t, hist = P.calibrate(_case(), log=shown, progress=shown)
    err = capsys.readouterr().err
    assert t == pytest.approx(math.sqrt(4e6 / 3e12), rel=1e-5)
    steps = [ln for ln in err.splitlines() if ln.startswith("calibration: t = ")]
    assert len(steps) == len(hist) >= 2
    # one predictor run per thickness tried, each counted (3 increments) and its compile
    # printed as a line
    runs = err.count("calibration predictor (t = ")
    summaries = [ln for ln in err.splitlines() if ln.endswith(" s") and "3 increments in" in ln]
    assert len(summaries) == err.count("compiling the Newton iteration: done in 0.0 s\n") >= 3
    assert runs >= len(summaries)
    # quiet: nothing, and the same thickness
    t2, _ = P.calibrate(_case(), log=None, progress=Progress(False))
    assert capsys.readouterr().err == "" and t2 == t


def test_ctrl_c_while_compiling_keeps_the_start(monkeypatch, capsys):
    from jaximplode.integrate import drive

    from .test_driver import BLOCK, _system

    def interrupted(self, what, jitted, *args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(Progress, "compile", interrupted)
    system, st0 = _system()
    with pytest.raises(KeyboardInterrupt) as exc:
        drive(system, st0, t1=1e-4, block_steps=BLOCK, progress=True)
    res = exc.value.args[0]
    assert res.status == "interrupted" and res.n_steps == 0 and float(res.state.t) == 0.0
    assert [t for t, _ in res.snapshots] == [0.0]


class _Never:
    def lower(self, *args):
        raise AssertionError("compiled ahead while disabled")


def test_progress_phase_counter_and_disabled(capsys):
    shown = Progress()
    with shown.phase("writing x"):
        pass
    with shown.counter("loop", unit="step", counts=lambda m: m.startswith("step")) as tick:
        tick("step 1")
        tick("a line of its own")
        tick("step 2")
    err = capsys.readouterr().err
    assert "writing x ...\nwriting x: done in 0.00 s\n" in err
    assert "a line of its own\n" in err and "loop: 2 steps in 0.0" in err
    off = Progress(False)
    with off.phase("x"), off.counter("y", unit="z") as tick:
        tick("z 1")
        off.compile("never compiled", _Never())
    assert capsys.readouterr().err == ""
    assert [seconds(v) for v in (0.421, 12.34, 185.0)] == ["0.42 s", "12.3 s", "3 min 05 s"]
