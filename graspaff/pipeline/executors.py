"""Where the experiment's tasks run: serially, in a local process pool, or on a Ray cluster.

All executors expose one iterator, :meth:`imap_unordered`, yielding ``(item, result)`` as tasks
finish. Tasks carry their own seeds, so the numbers never depend on the executor, the worker
count or the finishing order. Worker processes are limited to one BLAS/OpenMP thread each:
the parallelism is over tasks, and nested threads only oversubscribe the cores.

Specs accepted by :func:`make_executor`:

``"serial"``
    In this process, in order (debugging, profiling).
``"local"`` (default)
    ``concurrent.futures.ProcessPoolExecutor`` with the ``spawn`` start method (MuJoCo and
    threads make ``fork`` unsafe); nothing to start.
``"ray"``
    Ray: reuses an initialised Ray session (e.g. one a test started), otherwise
    ``ray.init(num_cpus=workers)`` starts or joins the local instance. Needs ``pip install .[ray]``.
``"ray://host:port"``
    A remote Ray cluster through Ray Client; the cluster must have graspaff installed.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any, Callable, Iterable, Iterator

from graspaff.exceptions import InputError

#: Environment variables capping nested threads in worker processes.
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS")


def default_workers() -> int:
    """Cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


class Executor:
    """Base class: a context manager running ``fn(item)`` for many items."""

    name = "base"

    def __enter__(self) -> "Executor":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(abort=exc_type is not None)

    def close(self, abort: bool = False) -> None:
        """Release workers; ``abort`` (the ``with`` block ended by an exception: Ctrl-C, SIGTERM, a
        task that raised) stops the tasks still running instead of waiting for results nobody
        will read."""

    def imap_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[Any, Any]]:
        """Yield ``(item, fn(item))`` as each task finishes; a task's exception is re-raised."""
        raise NotImplementedError


class SerialExecutor(Executor):
    """Run tasks one after another in this process, with BLAS/OpenMP limited to one thread.

    The limit matters for reproducibility, not speed: a multi-threaded BLAS sums in another
    order and changes the last bits of a fit, so without it a serial run would not reproduce
    a pool's numbers exactly (``threadpoolctl`` sets the limit in the already-loaded libraries).
    """

    name = "serial"
    workers = 1

    def imap_unordered(self, fn, items):
        from threadpoolctl import threadpool_limits

        for item in items:
            with threadpool_limits(limits=1):
                result = fn(item)
            yield item, result


class LocalExecutor(Executor):
    """A process pool on this machine.

    Parameters
    ----------
    workers : int, optional
        Processes (default: the cores available).
    """

    name = "local"

    def __init__(self, workers: int | None = None):
        self.workers = default_workers() if workers is None else int(workers)
        if self.workers < 1:
            raise ValueError(f"workers: must be >= 1, got {workers}")
        self._saved = {v: os.environ.get(v) for v in THREAD_VARS}
        # Children are spawned lazily while tasks are submitted; they inherit this environment.
        for v in THREAD_VARS:
            os.environ[v] = "1"
        self._pool = ProcessPoolExecutor(
            max_workers=self.workers, mp_context=multiprocessing.get_context("spawn")
        )

    def close(self, abort: bool = False) -> None:
        if abort:
            # A running task cannot be cancelled, and shutdown() would wait for it (minutes of a
            # grasp test, under a scheduler's grace period) only to drop its result.
            terminate = getattr(self._pool, "terminate_workers", None)  # Python >= 3.14
            if terminate is not None:
                terminate()
            else:
                for process in list((self._pool._processes or {}).values()):
                    process.terminate()
        self._pool.shutdown(wait=True, cancel_futures=True)
        for v, old in self._saved.items():
            if old is None:
                os.environ.pop(v, None)
            else:
                os.environ[v] = old

    def imap_unordered(self, fn, items):
        futures = {self._pool.submit(fn, item): item for item in items}
        pending = set(futures)
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    yield futures[fut], fut.result()
        finally:
            for fut in pending:
                fut.cancel()


class RayExecutor(Executor):
    """Tasks as Ray remote functions (one CPU each).

    Parameters
    ----------
    address : str, optional
        ``ray://host:port`` for a remote cluster; ``None`` for the local instance.
    workers : int, optional
        CPUs of a local instance this executor starts (ignored when joining a cluster).
    """

    name = "ray"

    def __init__(self, address: str | None = None, workers: int | None = None):
        try:
            import ray
        except ImportError:
            raise ValueError(
                "executor: 'ray' needs the optional extra: pip install 'graspaff[ray]'"
            ) from None
        self._ray = ray
        self._owned = False
        # One thread per task; workers import the installed graspaff, models included.
        self._runtime_env = {"env_vars": {v: "1" for v in THREAD_VARS}}
        if not ray.is_initialized():
            if address is None:
                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
            else:
                ray.init(address=address, log_to_driver=False)
            self._owned = True
        self.workers = int(ray.cluster_resources().get("CPU", 1))

    def close(self, abort: bool = False) -> None:
        # imap_unordered has already cancelled what was still running (ray.cancel)
        if self._owned and self._ray.is_initialized():
            self._ray.shutdown()

    def imap_unordered(self, fn, items):
        ray = self._ray
        remote = ray.remote(num_cpus=1, max_retries=0, runtime_env=self._runtime_env)(fn)
        refs = {remote.remote(item): item for item in items}
        pending = list(refs)
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for ref in done:
                    yield refs[ref], ray.get(ref)
        finally:
            for ref in pending:
                ray.cancel(ref)


#: The executors by name, the default first (a Ray cluster is also named by ``ray://host:port``).
EXECUTORS = ("local", "serial", "ray")


def check_executor_spec(spec: str) -> str:
    """Validate an ``--executor`` value without starting anything; returns it normalised."""
    s = str(spec).strip()
    if s in EXECUTORS or (s.startswith("ray://") and len(s) > len("ray://")):
        return s
    raise InputError(
        f"unknown executor {spec!r}; expected {', '.join(map(repr, EXECUTORS))} or 'ray://host:port'",
        field="executor",
    )


def check_workers(workers: int | None) -> None:
    """Validate a ``--workers`` value (``None``: all cores)."""
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError(f"must be an integer >= 1, got {workers!r}", field="workers")


def make_executor(spec: str = "local", workers: int | None = None) -> Executor:
    """Build the executor named by ``spec`` (see the module docstring)."""
    s = check_executor_spec(spec)
    check_workers(workers)
    if s == "serial":
        return SerialExecutor()
    if s == "local":
        return LocalExecutor(workers)
    return RayExecutor(address=None if s == "ray" else s, workers=workers)

