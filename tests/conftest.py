"""Suite-wide hooks."""

import os

import pytest


@pytest.fixture(scope="session", autouse=True)
def _bounds_cache_in_tmp(tmp_path_factory):
    # Experiments default to the user's bounds cache (~/.cache/graspaff); the suite must never
    # write there. Set in os.environ so the CLI's subprocesses and workers inherit it.
    old = os.environ.get("GRASPAFF_CACHE")
    os.environ["GRASPAFF_CACHE"] = str(tmp_path_factory.mktemp("graspaff-cache"))
    yield
    if old is None:
        del os.environ["GRASPAFF_CACHE"]
    else:
        os.environ["GRASPAFF_CACHE"] = old


def pytest_collection_modifyitems(items):
    # The suite runs on every core (pytest-xdist, `-n auto --dist loadgroup` in pyproject.toml).
    # A module whose tests share a module-scoped fixture (a calibration, a tiny experiment) runs
    # on one worker, so the fixture is built once; every other test goes wherever a worker is free.
    for item in items:
        defs = getattr(item, "_fixtureinfo", None)
        scopes = {d[-1].scope for d in defs.name2fixturedefs.values() if d} if defs else set()
        if "module" in scopes:
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))


def pytest_terminal_summary(terminalreporter, config):
    # pytest -q hides the header where pytest-randomly names the order's seed; a failure that
    # only one order shows must be reproducible from the log alone.
    seed = getattr(config.option, "randomly_seed", None)
    if config.pluginmanager.hasplugin("randomly") and seed is not None:
        terminalreporter.write_line(f"test order: random, --randomly-seed={seed} repeats it")
