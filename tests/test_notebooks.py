"""The notebooks run (small resolution) and their own checks pass."""

import pathlib
import runpy

import pytest

NB = sorted((pathlib.Path(__file__).resolve().parent.parent / "notebooks").glob("*.py"))


# 02_shell_collapse (30 s) is slow, to keep CI in time; 03_design_gradients
# (the coupled run's forward-mode gradient, finite differences, a vmap sweep and an optax fit;
# minutes) is slow from the start; 01_water_air_shock_tube (24 s, its physics is the shock-tube
# tests') is slow too
SLOW = {"01_water_air_shock_tube", "02_shell_collapse", "03_design_gradients"}
_NB = [pytest.param(p, marks=pytest.mark.slow) if p.stem in SLOW else p for p in NB]


@pytest.mark.parametrize("path", _NB, ids=[p.stem for p in NB])
def test_notebook_runs(path, monkeypatch):
    monkeypatch.setenv("JAXIMPLODE_NB_CELLS", "100")
    runpy.run_path(str(path), run_name="__main__")
