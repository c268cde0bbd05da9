"""Progress on stderr of the workflows and the shell predictor: ``jaximplode fit`` times its
step's compile; ``jaximplode sweep`` prints its members and its writing phase, and nothing
under ``--quiet``; ``jaximplode collapse`` (slow: the shell's Newton compile takes minutes
on 2 cores) prints the predictor's compile and increments, nothing under ``--quiet``, and
the same collapse pressure either way. The sweep's coupled run and figure are replaced by
stand-ins (their own tests are in ``tests/workflows/``).
"""

import json
import warnings

import numpy as np
import pytest

from jaximplode.cli import main


def test_fit_prints_its_compile(capsys):
    from jaximplode.workflows.fit import fit

    from .workflows.test_fit import _Linear

    t = np.linspace(0.05, 0.95, 30)
    p = 2e5 * (1 + t) + 5e4 * np.abs(t - 0.5) + 1e3 * np.sin(40 * t)
    kw = dict(params=("a", "b"), fit_offset=False)
    entries = []
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = fit(_Linear(1.5e5, 7.5e4), t, p, progress=entries.append, **kw)
    err = capsys.readouterr().err
    assert "compiling the fit step (the model and its Jacobian) ...\n" in err
    assert "compiling the fit step (the model and its Jacobian): done in " in err
    assert res.converged and len(entries) == len(res.path) >= 1


def test_sweep_lines_and_quiet(tmp_path, capsys, monkeypatch):
    from jaximplode.workflows import sweep as S
    from jaximplode.workflows import sweep_report

    from .workflows.test_sweep import HOLD, TINY, _synthetic

    monkeypatch.setattr(S, "run_batch", _synthetic)  # no coupled compile
    # the figure has its own test (tests/workflows/test_sweep.py); here only its phase
    monkeypatch.setattr(sweep_report, "plot_sweep", lambda res, path: path)
    argv = ["sweep", "free-field", *(a for s in TINY for a in ("--set", s))]
    argv += ["--hold-pressure", str(HOLD), "--vary", "tube.thickness=0.85e-3,0.9e-3"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main([*argv, "--out", str(tmp_path / "q"), "--quiet"]) == 0
        assert capsys.readouterr().err == ""
        assert main([*argv, "--out", str(tmp_path / "p")]) == 0
    err = capsys.readouterr().err
    for line in ("sweep: member 2/2 starts at 3 MPa", "writing the sweep files in ", "wrote"):
        assert line in err, line
    assert ": done in " in err.split("writing the sweep files in ")[-1]


@pytest.mark.slow  # the shell's Newton compile: minutes on 2 cores
def test_collapse_command_prints_the_predictor_and_quiet_nothing(tmp_path, capsys):
    argv = ["collapse", "specimen", "--set", "mesh.n_theta=16", "--set", "mesh.n_z=5"]
    argv += ["--set", "solver.linear_buckling=false"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main([*argv, "--quiet"]) == 0
        quiet = capsys.readouterr()
        assert main(argv) == 0
        shown = capsys.readouterr()
    assert quiet.err == ""
    assert "compiling the Newton iteration ...\n" in shown.err
    assert "compiling the Newton iteration: done in " in shown.err
    assert " increments in " in shown.err and "-00:" not in shown.err
    a, b = (json.loads(c.out) for c in (quiet, shown))
    assert a["collapse_pressure_Pa"] == b["collapse_pressure_Pa"]  # the same bits
    assert a["increments"] == b["increments"] and a["lobes"] == b["lobes"]
