"""The README's Python quickstart runs as written (slow: a coarse coupled compile, the
predictor and a forward-mode derivative, minutes on 2 cores). Run in its own process, so
that the test session's x64 setting does not change what a user's session does."""

import pathlib
import re
import subprocess
import sys

import pytest

README = pathlib.Path(__file__).resolve().parent.parent / "README.md"


@pytest.mark.slow
def test_readme_quickstart_runs():
    code = re.search(r"## Python.*?```python\n(.*?)```", README.read_text(), re.S).group(1)
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=3000, check=False
    )
    assert out.returncode == 0, out.stderr[-3000:]
    p, dp = (float(v) for v in out.stdout.split()[-2:])
    assert 1e6 < p < 1e7 and dp != 0.0
