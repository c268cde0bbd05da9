"""The diagnostic tools in ``benchmarks/`` run on tiny inputs: the energy ledger of a results
file (``energy_ledger.py RESULTS.h5``) and the short tube crushed alone
(``short_tube_crush.py``)."""

import importlib.util
import pathlib

import numpy as np
import pytest

from jaximplode.io import write_results
from jaximplode.output import RunOutput

BENCHMARKS = pathlib.Path(__file__).resolve().parents[1] / "benchmarks"


def _script(name):
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_energy_ledger_of_a_results_file(tmp_path, capsys):
    """A ledger whose terms add up to 99 % of the loading work: 1 % residual."""
    nt = 21
    s = np.sin(np.linspace(0.0, np.pi / 2, nt)) ** 2
    energy = {
        "external_work": 10.0 * s,
        "fluid_kinetic": 3.0 * s,
        "fluid_kinetic_lobes": 0.2 * s,
        "shell_strain": 1.0 + s,
        "shell_plastic": 4.0 * s,
        "shell_kinetic": 0.5 * s,
        "contact": 0.1 * s,
        "air_internal": 0.3 + 0.1 * s,
        "fluid_work_on_shell": 6.0 * s,
    }
    totals = {
        "energy": 100.0 + 4.0 * s,
        "shell_external_work": 5.9 * s,
        "shell_radiation_work": 0.0 * s,
    }
    out = RunOutput("done", np.linspace(0.0, 1e-3, nt), energy=energy, totals=totals)
    path = write_results(
        tmp_path / "results.h5", out, case_toml="", dtype="float64", device="cpu", wall_time_s=0.0
    )
    worst = _script("energy_ledger").main([str(path)])
    assert worst == pytest.approx(0.01, rel=1e-9)
    assert "max |residual| 0.10 J of 10.0 J" in capsys.readouterr().out


@pytest.mark.slow
def test_short_tube_crush_on_a_coarse_mesh(capsys):
    """The first rows of the crush of a coarse ``Al_150_2`` shell: the energy the load puts
    in is accounted for, and the tube has barely shortened. Slow: the shell step's compile
    (2.5 minutes on the shared 2-core machine)."""
    rows = _script("short_tube_crush").main(["--mesh", "8", "5", "--t-end", "1e-5"])
    assert rows and rows[-1]["t_s"] >= 1e-5
    last = rows[-1]
    assert last["external_work_J"] > 0
    assert abs(last["energy_residual_J"]) < 0.01 * last["external_work_J"]
    assert 0.99 < last["length_ratio"] <= 1.0 + 1e-9 and last["wall_crossings"] == 0
    assert capsys.readouterr().out.count("\n") == len(rows)
