"""The workflow notebooks (``notebooks/04_gradient_check`` ... ``07_optimize``) at full size.

Their tiny variants (``JAXIMPLODE_NB_CELLS`` set) run in CI through
``tests/test_notebooks.py``; the full variants compile the shell predictor or the coupled
step (minutes each on two cores), hence slow. Each notebook asserts its own checks.
"""

import pathlib
import runpy

import pytest

NB = pathlib.Path(__file__).resolve().parents[2] / "notebooks"
FULL = ("04_gradient_check", "05_sweep", "06_fit", "07_optimize")


@pytest.mark.slow
@pytest.mark.parametrize("stem", FULL)
def test_full_notebook_runs(stem, monkeypatch):
    monkeypatch.delenv("JAXIMPLODE_NB_CELLS", raising=False)
    runpy.run_path(str(NB / f"{stem}.py"), run_name="__main__")
