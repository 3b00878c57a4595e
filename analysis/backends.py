"""Where a study's runs execute: one interface, three backends.

* :class:`SerialBackend` - this process, one chunk after the other.
* :class:`ProcessBackend` - a local :class:`concurrent.futures.ProcessPoolExecutor`
  (the default; all cores). On Linux the workers are forked from the parent,
  which has already loaded the compiled simulation loops, so no worker
  compiles anything.
* :class:`DaskBackend` - a ``dask.distributed`` cluster: an existing scheduler
  (``tcp://HOST:PORT``, :class:`distributed.Client`) or a local cluster
  started for the study. Workers import the workbench and load numba's disk
  cache (compiling once per worker process where the cache is cold). The
  simulator holds the GIL, so give Dask workers one thread each and scale by
  processes.

A backend is a context manager; :meth:`~SerialBackend.map_unordered` applies
``fn(study, chunk)`` to each chunk and yields the results as they finish;
after an interruption :meth:`~SerialBackend.salvage` yields the results that
finished meanwhile and cancels the rest. Results are the same on every
backend: each run depends only on the study and its index.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

from safeio.errors import ConfigError, unknown_name

BACKENDS = ("serial", "processes", "dask")


def default_workers() -> int:
    """Cores available to this process."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _workers(workers) -> int:
    if workers is None:
        return default_workers()
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise ConfigError("workers", "must be an integer >= 1", workers)
    return workers


class SerialBackend:
    """Runs every chunk in this process, in order."""

    workers = 1

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def map_unordered(self, fn, study, chunks):
        """Yield ``fn(study, chunk)`` for each chunk."""
        for chunk in chunks:
            yield fn(study, chunk)

    def salvage(self):
        """Nothing runs in the background: nothing to salvage."""
        return iter(())


class _FutureBackend:
    """Shared bookkeeping of the backends whose tasks are futures."""

    def __init__(self):
        self._pending = []

    def _finished_ok(self, future) -> bool:  # pragma: no cover - overridden
        raise NotImplementedError

    def salvage(self):
        """Results of chunks that finished but were not yielded; cancel the others."""
        pending, self._pending = self._pending, []
        for future in pending:
            if self._finished_ok(future):
                yield future.result()
            else:
                future.cancel()


def _ignore_interrupts() -> None:
    """Workers leave Ctrl-C to the parent, which saves the finished chunks and stops them."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class ProcessBackend(_FutureBackend):
    """A local process pool of ``workers`` processes (default: all cores)."""

    def __init__(self, workers: int | None = None):
        super().__init__()
        self.workers = _workers(workers)
        self._pool = None

    def __enter__(self):
        context = multiprocessing.get_context("fork" if sys.platform.startswith("linux") else "spawn")
        self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=context,
                                         initializer=_ignore_interrupts)
        return self

    def __exit__(self, *exc):
        for future in self._pending:
            future.cancel()
        self._pool.shutdown(wait=True, cancel_futures=True)
        return False

    def _finished_ok(self, future) -> bool:
        return future.done() and not future.cancelled() and future.exception() is None

    def map_unordered(self, fn, study, chunks):
        """Submit every chunk; yield results in order of completion."""
        self._pending = [self._pool.submit(fn, study, chunk) for chunk in chunks]
        while self._pending:
            done, _ = wait(self._pending, return_when=FIRST_COMPLETED)
            for future in done:
                self._pending.remove(future)
                yield future.result()


class DaskBackend(_FutureBackend):
    """A ``dask.distributed`` cluster.

    Parameters
    ----------
    scheduler : str or distributed.Client, optional
        Scheduler address (``tcp://HOST:PORT``) or a connected client; when
        omitted a :class:`distributed.LocalCluster` of ``workers`` one-thread
        processes is started for the study and stopped after it.
    workers : int, optional
        Processes of the local cluster (default: all cores).
    """

    def __init__(self, scheduler=None, workers: int | None = None):
        super().__init__()
        self._scheduler = scheduler
        self._local_workers = _workers(workers)
        self._client = self._cluster = None
        self._own_client = False
        self.workers = self._local_workers

    def __enter__(self):
        import distributed
        if isinstance(self._scheduler, distributed.Client):
            self._client = self._scheduler
        elif self._scheduler is None:
            self._cluster = distributed.LocalCluster(n_workers=self._local_workers, threads_per_worker=1,
                                                     processes=True, dashboard_address=None)
            self._client, self._own_client = distributed.Client(self._cluster), True
        else:
            try:
                self._client = distributed.Client(self._scheduler, timeout="20s")
            except OSError as exc:
                raise ConfigError("scheduler", f"cannot reach the Dask scheduler: {exc}", self._scheduler) from None
            self._own_client = True
        self.workers = max(1, sum(self._client.nthreads().values()))
        return self

    def __exit__(self, *exc):
        for future in self._pending:
            future.cancel()
        if self._own_client:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()
        return False

    def _finished_ok(self, future) -> bool:
        return future.status == "finished"

    def map_unordered(self, fn, study, chunks):
        """Submit every chunk to the cluster; yield results in order of completion."""
        import distributed
        study_on_cluster = self._client.scatter(study, broadcast=True)
        self._pending = [self._client.submit(fn, study_on_cluster, chunk, pure=False) for chunk in chunks]
        for future in distributed.as_completed(list(self._pending)):
            self._pending.remove(future)
            yield future.result()


def make_backend(backend="processes", *, workers: int | None = None, scheduler=None):
    """A backend by name (``"serial"``, ``"processes"``, ``"dask"``), or ``backend`` itself
    when it is already one. A ``scheduler`` implies ``"dask"``."""
    if isinstance(backend, (SerialBackend, _FutureBackend)):
        return backend
    if scheduler is not None:
        if backend not in ("processes", "dask"):
            raise ConfigError("scheduler", f"needs the 'dask' backend, not {backend!r}", scheduler)
        return DaskBackend(scheduler, workers)
    if backend == "serial":
        return SerialBackend()
    if backend == "processes":
        return ProcessBackend(workers)
    if backend == "dask":
        return DaskBackend(None, workers)
    raise unknown_name("backend", backend, BACKENDS)


def _apply(function, item):
    index, value = item
    return index, function(value)


def parallel_map(function, items, workers: int | None = None) -> list:
    """``[function(item) for item in items]``, on a :class:`ProcessBackend` when ``workers`` > 1.

    Each item must be an independent deterministic computation, so that the result is the same for
    any number of workers; it is returned in the order of ``items``.
    """
    items = list(items)
    workers = min(_workers(workers or 1), len(items))
    if workers <= 1:
        return [function(item) for item in items]
    with ProcessBackend(workers) as backend:
        results = dict(backend.map_unordered(_apply, function, list(enumerate(items))))
    return [results[i] for i in range(len(items))]
