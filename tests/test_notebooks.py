"""The notebooks run (small resolution) and their own checks pass."""

import pathlib
import runpy

import pytest

NB = sorted((pathlib.Path(__file__).resolve().parent.parent / "notebooks").glob("*.py"))


@pytest.mark.parametrize("path", NB, ids=[p.stem for p in NB])
def test_notebook_runs(path, monkeypatch):
    monkeypatch.setenv("JAXIMPLODE_NB_CELLS", "100")
    runpy.run_path(str(path), run_name="__main__")
