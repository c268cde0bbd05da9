"""The persistent compilation cache of the command line (:mod:`jaximplode.cache`).

Each check runs in a fresh interpreter: the test session has its own cache configured
(tests/conftest.py), which :func:`~jaximplode.cache.enable_compilation_cache` leaves alone.
"""

import json
import os
import subprocess
import sys


def _python(code, tmp_path, **env_extra):
    env = {
        k: v
        for k, v in os.environ.items()
        if not k.startswith("JAXIMPLODE_CACHE") and k != "XDG_CACHE_HOME"
    }
    env.update(JAX_PLATFORMS="cpu", HOME=str(tmp_path / "home"), **env_extra)
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600
    )
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


# one interpreter tries each environment in turn, clearing the configured folder between
FOLDERS = """
import json, os, sys
import jax
from jaximplode.cache import enable_compilation_cache
got = []
for env in json.loads(sys.argv[1]):
    for k in ("JAXIMPLODE_CACHE_DIR", "XDG_CACHE_HOME"):
        os.environ.pop(k, None)
    os.environ.update(env)
    jax.config.update("jax_compilation_cache_dir", None)
    got.append(enable_compilation_cache())
jax.config.update("jax_compilation_cache_dir", "/x/y")
os.environ["JAXIMPLODE_CACHE_DIR"] = os.path.join(os.environ["HOME"], "unused")
got.append(enable_compilation_cache())
print(json.dumps(got))
"""


def test_cache_folder_follows_the_environment(tmp_path):
    envs = [
        {},
        {"JAXIMPLODE_CACHE_DIR": str(tmp_path / "mine")},
        {"JAXIMPLODE_CACHE_DIR": "off"},
        {"XDG_CACHE_HOME": str(tmp_path / "xdg")},
    ]
    code = FOLDERS.replace("sys.argv[1]", repr(json.dumps(envs)))
    got = json.loads(_python(code, tmp_path))
    home = tmp_path / "home"
    assert got == [
        str(home / ".cache/jaximplode/jax"),
        str(tmp_path / "mine"),
        None,
        str(tmp_path / "xdg/jaximplode/jax"),
        "/x/y",  # a folder configured before is left as it is
    ]
    assert all(os.path.isdir(g) for g in got[:2] + got[3:4])
    assert not (home / "unused").exists()


def test_the_cli_writes_and_reuses_the_cache(tmp_path):
    """A run stores its compiled executables; a second process reads them back."""
    cache = tmp_path / "cache"
    out = repr(str(tmp_path / "out"))
    code = (
        "import sys; from jaximplode.cli import main; "
        "sys.exit(main(['run', 'sod', '--set', 'grid.cells=40', '--quiet', "
        f"'--out', {out}, '--overwrite']))"
    )
    env = {"JAXIMPLODE_CACHE_DIR": str(cache), "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0"}
    _python(code, tmp_path, **env)
    entries = sorted(p.name for p in cache.iterdir())
    assert entries, "no compiled executable was cached"
    _python(code, tmp_path, **env)
    # the second start found every executable it needed: nothing was added
    assert sorted(p.name for p in cache.iterdir()) == entries
