"""Strict numerics test environment: x64 on, persistent compilation cache.

x64 is switched on here (never at import of the library). Tests that check float32
behaviour build float32 arrays explicitly.
"""

import os
import pathlib

import jax

jax.config.update("jax_enable_x64", True)
_cache = os.environ.get(
    "JAXIMPLODE_TEST_CACHE", str(pathlib.Path(__file__).resolve().parent.parent / ".jax_cache")
)
jax.config.update("jax_compilation_cache_dir", _cache)
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


def pytest_collection_modifyitems(config, items):
    """``slow``-marked validation runs are skipped unless selected with ``-m slow``."""
    import pytest

    if "slow" in (config.getoption("-m") or ""):
        return
    skip = pytest.mark.skip(reason="slow validation run: select with -m slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


def pytest_runtest_teardown(item, nextitem):
    """Drop the in-memory compiled executables when a test module ends (the persistent
    cache keeps them on disk). Each executable holds its own code mappings, and one
    process compiling the whole suite came near the kernel's limit on mappings
    (vm.max_map_count, 65530 here): a clean-clone run crashed (SIGSEGV) inside an XLA
    compile late in the suite, while the same test passed on its own."""
    if nextitem is None or nextitem.module is not item.module:
        jax.clear_caches()
