"""Shell tests: ``slow``-marked validation runs are skipped unless selected with ``-m slow``."""

import pytest


def pytest_collection_modifyitems(config, items):
    if "slow" in (config.getoption("-m") or ""):
        return
    skip = pytest.mark.skip(reason="slow validation run: select with -m slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)
