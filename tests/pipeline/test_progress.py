"""Progress lines/bar with elapsed time and ETA; the serial and local executors."""

import io
import math
import os
import time

import pytest

from graspaff.pipeline.executors import check_executor_spec, make_executor
from graspaff.pipeline.progress import Progress, format_duration


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_line_mode_eta():
    out, clock = io.StringIO(), FakeClock()
    bar = Progress(4, "exp", stream=out, tty=False, clock=clock)
    clock.t += 10
    bar.advance("hammer run 0 learned")
    clock.t += 10
    bar.advance("hammer run 0 fixed")
    lines = out.getvalue().splitlines()
    assert lines[0] == "exp [1/4] hammer run 0 learned (elapsed 0:00:10, ETA 0:00:30)"
    assert lines[1] == "exp [2/4] hammer run 0 fixed (elapsed 0:00:20, ETA 0:00:20)"


def test_bar_mode_and_disabled():
    out, clock = io.StringIO(), FakeClock()
    bar = Progress(2, stream=out, tty=True, clock=clock)
    clock.t += 3
    bar.advance()
    assert "\r" in out.getvalue() and "[############------------] 1/2" in out.getvalue()
    bar.advance()
    assert out.getvalue().endswith("\n")
    quiet = io.StringIO()
    Progress(1, stream=quiet, enabled=False).advance("x")
    assert quiet.getvalue() == ""
    assert format_duration(3725) == "1:02:05" and format_duration(math.inf) == "--:--:--"
    with pytest.raises(ValueError, match="total"):
        Progress(-1)


def test_executor_specs_and_local_pool():
    assert check_executor_spec("ray://10.0.0.1:10001") == "ray://10.0.0.1:10001"
    for bad in ("dask", "ray://", ""):
        with pytest.raises(ValueError, match="executor"):
            check_executor_spec(bad)
    with pytest.raises(ValueError, match="workers"):
        make_executor("local", 0)
    items = list(range(6))
    with make_executor("serial") as ex:
        serial = dict(ex.imap_unordered(math.factorial, items))
    with make_executor("local", 2) as ex:
        local = dict(ex.imap_unordered(math.factorial, items))
    assert serial == local == {i: math.factorial(i) for i in items}


def test_an_interrupted_pool_stops_its_running_tasks():
    """Ctrl-C or SIGTERM ends the with block with an exception: the pool's running tasks are
    stopped, not waited for (their results would be dropped), so the command ends at once."""
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        with make_executor("local", 2) as ex:
            for _ in ex.imap_unordered(time.sleep, [0.0, 120.0, 120.0]):
                workers = list(ex._pool._processes.values())
                raise KeyboardInterrupt
    assert time.monotonic() - t0 < 60  # the tasks sleep 120 s
    assert workers and not any(p.is_alive() for p in workers)


def _blas_threads(_):
    from threadpoolctl import threadpool_info

    return max((i["num_threads"] for i in threadpool_info()), default=1)


def test_one_blas_thread_per_task():
    # a multi-threaded BLAS changes the last bits of a fit: every executor must run tasks with one
    with make_executor("serial") as ex:
        assert [r for _, r in ex.imap_unordered(_blas_threads, [0])] == [1]
    with make_executor("local", 2) as ex:
        env = dict(ex.imap_unordered(os.getenv, ["OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"]))
    assert env == {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
