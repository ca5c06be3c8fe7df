"""Suite-wide hooks."""


def pytest_terminal_summary(terminalreporter, config):
    # pytest -q hides the header where pytest-randomly names the order's seed; a failure that
    # only one order shows must be reproducible from the log alone.
    seed = getattr(config.option, "randomly_seed", None)
    if config.pluginmanager.hasplugin("randomly") and seed is not None:
        terminalreporter.write_line(f"test order: random, --randomly-seed={seed} repeats it")
