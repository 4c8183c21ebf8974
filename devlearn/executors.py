"""Where batches are evaluated: any ``concurrent.futures.Executor``.

Built in: ``serial`` (in this process, no pickling), ``process`` (loky's reusable process pool:
a worker killed mid-batch is respawned and the chunk retried by the loop, where
``concurrent.futures.ProcessPoolExecutor`` breaks for good) and ``dask`` (Dask distributed: a
running scheduler, or a ``LocalCluster`` started for the purpose; calls are submitted with
``pure=False`` so identical calls are never deduplicated). Results are always gathered in
submission order, so records do not depend on the worker count or the engine.
"""

from __future__ import annotations

import os
import warnings
from concurrent.futures import Executor, Future
from typing import Any, Callable

from .errors import ConfigError, DevlearnWarning


def available_cpus() -> int:
    """CPUs this process may run on (its affinity mask where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # macOS, Windows
        return os.cpu_count() or 1


def cap_workers(workers: int, field: str = "--workers") -> int:
    """``workers`` capped at the CPU count, with a :class:`DevlearnWarning` when capped: more processes
    than CPUs only add memory and start-up time, and records do not depend on the count."""
    n = available_cpus()
    if workers > n:
        warnings.warn(DevlearnWarning(f"{field} {workers} is more than the {n} CPUs available; using {n}"),
                      stacklevel=2)
        return n
    return workers


class SerialExecutor(Executor):
    """Runs each submitted call immediately in the calling process."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        fut: Future = Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # delivered through the future, as any executor would
            fut.set_exception(exc)
        return fut


def exit_with_parent(parent_pid: int, period: float = 1.0) -> None:
    """Pool-worker initializer: exit as soon as the process that started the pool is gone.

    Without it, the workers of a process killed with ``kill -9`` idle until loky's timeout (minutes),
    holding their memory (a compiled simulator each)."""
    import os
    import threading
    import time

    def watch() -> None:
        while True:
            time.sleep(period)
            if os.getppid() != parent_pid:
                os._exit(0)

    threading.Thread(target=watch, name="devlearn-parent-watch", daemon=True).start()


class ReusablePoolExecutor(Executor):
    """loky's reusable process pool, fetched again at every submit.

    When a worker dies (``kill -9``, out of memory, a segfault in a simulator) loky marks that pool
    broken: every pending future fails with ``TerminatedWorkerError`` and a later ``submit`` on the
    same object raises. :func:`loky.get_reusable_executor` then hands out a fresh pool, so fetching
    it per submit lets the loop's retry of the failed chunk (:func:`devlearn.loop.evaluate_batch`)
    land on live workers instead of failing the run.
    """

    def __init__(self, workers: int, timeout: float = 300):
        self.workers = int(workers)
        self.timeout = timeout
        self._last: Any = None  # the pool of the last submit

    def _pool(self):
        import os

        from loky import get_reusable_executor

        self._last = get_reusable_executor(max_workers=self.workers, timeout=self.timeout,
                                           initializer=exit_with_parent, initargs=(os.getpid(),))
        return self._last

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        return self._pool().submit(fn, *args, **kwargs)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Leave the shared pool to loky (it idles out after ``timeout`` s); nothing to release here.
        ``cancel_futures=True`` (an interrupted run) kills its workers instead: a worker busy with a
        long evaluation would otherwise keep the process alive until it finished (loky joins its
        pool at exit), minutes after Ctrl-C."""
        if cancel_futures and self._last is not None:
            self._last.shutdown(wait=wait, kill_workers=True)
            self._last = None


def default_workers() -> int:
    """One process per CPU: the default layout of runs and campaigns.

    Each process steps its share of a batch on one MuJoCo thread, so no thread waits at the
    trolley's 50 Hz synchronisation for another; ``benchmarks/rollout_speed.py`` measures it
    against one process with a MuJoCo thread per CPU."""
    return available_cpus()


def make_executor(workers: int) -> Executor:
    """``workers <= 1``: a :class:`SerialExecutor`; otherwise loky's reusable process pool
    (a :class:`ReusablePoolExecutor`, which survives a killed worker)."""
    if workers <= 1:
        return SerialExecutor()
    return ReusablePoolExecutor(workers)


class DaskExecutor(Executor):
    """A ``concurrent.futures.Executor`` on Dask distributed.

    ``scheduler=None`` starts a ``LocalCluster`` of ``workers`` processes (one thread each) and
    closes it on :meth:`shutdown`; an address (``tcp://host:8786``) connects to a running cluster,
    which is left running. Submits go through ``client.get_executor(pure=False)``: with Dask's
    default ``pure=True`` two identical calls would be deduplicated into one. A task whose worker
    dies is rescheduled by Dask itself. Scripts that start a ``LocalCluster`` need an
    ``if __name__ == "__main__":`` guard (its workers are spawned processes that import ``__main__``).
    A scheduler that does not answer within ``connect_timeout`` s is a :class:`ConfigError`.
    """

    def __init__(self, scheduler: str | None = None, workers: int = 2, *, silence_logs: bool = True,
                 connect_timeout: float = 5.0):
        import logging

        from distributed import Client, LocalCluster

        if scheduler:
            self.cluster = None
            try:
                self.client = Client(scheduler, timeout=connect_timeout)
            except (OSError, TimeoutError, ValueError) as exc:
                raise ConfigError("--scheduler", f"cannot reach the Dask scheduler {scheduler} within "
                                  f"{connect_timeout:g} s ({type(exc).__name__})",
                                  "the address of a running scheduler (tcp://host:8786), or no --scheduler "
                                  "for a local cluster") from None
        else:
            if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
                raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
            self.cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                silence_logs=logging.ERROR if silence_logs else logging.WARNING,
            )
            self.client = Client(self.cluster)
        self._executor = self.client.get_executor(pure=False)

    @property
    def nthreads(self) -> int:
        """Worker threads in the cluster now (the natural number of chunks per batch)."""
        return max(1, sum(self.client.nthreads().values()))

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        return self._executor.submit(fn, *args, **kwargs)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def __enter__(self) -> "DaskExecutor":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.shutdown()
