"""The designer's worker processes: a fresh regional design's regions solved side by side.

Outside strict mode the regions' LMI problems are independent
(:func:`lpv.synthesis.regional.design_regional`'s ``mapper``); the designer's server starts a few
worker processes once (:func:`start`), and every fresh design of every page solves its regions on
them (:func:`mapper`). The design is the same bits as a serial one; only the wait is shorter.

The server is multi-threaded (the Panel/tornado loop, a design thread per page), and a process
forked from it could inherit a lock held by another thread: the workers are started by a fork
server (a clean single-threaded process that has imported the solvers), or spawned where there is
none. Each worker makes one tiny LMI design as it starts, so that the first change of a setting
does not pay the imports and the solver's first call; the server's warm-up then has every worker
solve the default design's regions (:func:`on_every_worker`), so that a worker's first region
does not build the LMI problems of the vehicle's sizes either. If the pool cannot start, or
breaks, the designs are solved in the server's process, one region after the other, as without
it.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

__all__ = ["MAX_WORKERS", "WARM_TIMEOUT_S", "mapper", "on_every_worker", "start", "stop", "workers"]

#: Largest number of worker processes (no more than the machine's cores) [-].
MAX_WORKERS = 2
#: How long :func:`start` waits for the workers to be ready before it gives up on them [s].
WARM_TIMEOUT_S = 120.0
#: What the fork server imports once, so that every worker starts with them imported.
PRELOAD = ("numpy", "cvxpy", "clarabel", "lpv.synthesis.lmi")

_lock = threading.Lock()
_pool: ProcessPoolExecutor | None = None
_size = 0
#: in a worker: the barrier every worker passes, at its start and in :func:`on_every_worker`
_barrier = None


def _context():
    """The fork server's context where there is one, else spawn (never a fork of the server)."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(list(PRELOAD))
        return context
    return multiprocessing.get_context("spawn")


def _warm_worker(barrier) -> None:
    """Import the solvers, make one tiny LMI design, then wait for the other workers.

    A worker's initialiser: the pool is ready once every worker has passed ``barrier``. A
    worker ignores Ctrl-C, which reaches every process of the terminal's group: the server
    stops its workers itself (:func:`stop`), and a worker whose server has ended without
    stopping it (killed) ends too.
    """
    global _barrier
    _barrier = barrier
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    server = multiprocessing.parent_process()
    if server is not None:
        threading.Thread(target=_end_with, args=(server,), daemon=True).start()
    from lpv.synthesis.lmi import LinearPlant, LmiSpec, synthesize

    plant = LinearPlant([[-2.0]], [[3.0]], [[1.0]], [[1.0], [0.0]], [[0.0], [1.0]], label="warm")
    synthesize([[plant], [plant]], LmiSpec(decay=0.0, gamma=None, epsilon=1e-8))
    barrier.wait(WARM_TIMEOUT_S)


def _end_with(server) -> None:
    """End this worker once ``server`` (its parent process) has ended."""
    server.join()
    os._exit(0)


def _worker_id() -> int:
    """The worker's process id (one task per worker shows that it is up)."""
    return os.getpid()


def start(n_workers: int | None = None) -> int:
    """Start the worker processes and wait until each has warmed up (once per server).

    Parameters
    ----------
    n_workers : int, optional
        Worker processes [-]; default ``min(MAX_WORKERS, cores)``. Fewer than 2 start none
        (one worker would only add the trips to it).

    Returns
    -------
    int
        The number of workers running (0: the designs are solved in this process). A pool that
        cannot start, or does not warm up within :data:`WARM_TIMEOUT_S`, is stopped and 0 is
        returned; nothing is raised.
    """
    global _pool, _size
    wanted = min(MAX_WORKERS, os.cpu_count() or 1) if n_workers is None else int(n_workers)
    with _lock:
        if _pool is not None:
            return _size
        if wanted < 2:
            return 0
        pool = None
        try:
            context = _context()
            pool = ProcessPoolExecutor(
                wanted,
                mp_context=context,
                initializer=_warm_worker,
                initargs=(context.Barrier(wanted),),
            )
            # one task per worker at once starts every worker; none answers before all are warm
            ready = [pool.submit(_worker_id) for _ in range(wanted)]
            for future in ready:
                future.result(timeout=WARM_TIMEOUT_S)
        except Exception:  # noqa: BLE001  (any failure to start means: design in this process)
            if pool is not None:
                pool.shutdown(wait=False, cancel_futures=True)
            return 0
        _pool, _size = pool, wanted
        return _size


def workers() -> int:
    """The number of worker processes running.

    Returns
    -------
    int
        Workers [-]; 0 before :func:`start`, after :func:`stop`, or after a worker died.
    """
    return _size if _pool is not None else 0


def _map_on_pool(function, items) -> list:
    """``[function(item) for item in items]`` on the workers, in order; in this process if the
    pool has stopped or broken (a broken pool is stopped)."""
    items = list(items)
    pool = _pool
    if pool is not None:
        try:
            return list(pool.map(function, items))
        except (BrokenProcessPool, RuntimeError):  # a worker died, or the pool was shut down
            if pool is _pool:
                stop()
    return [function(item) for item in items]


def _all_then_wait(function, items) -> list:
    """In a worker: ``[function(item) for item in items]``, then wait for every other worker.

    A worker waiting at the barrier takes no other task, so the tasks of
    :func:`on_every_worker`, one per worker, run on every worker once.
    """
    results = [function(item) for item in items]
    _barrier.wait(WARM_TIMEOUT_S)
    return results


def on_every_worker(function, items) -> list[list]:
    """Run ``[function(item) for item in items]`` on every worker, each the whole list once.

    What a worker keeps from such a run (the LMI problems it built for the items' sizes) is then
    kept by all of them. Without workers, or if the pool breaks (it is then stopped), the items
    are run once, in this process.

    Parameters
    ----------
    function : callable
        Picklable, ``function(item) -> result``.
    items : iterable

    Returns
    -------
    list of list
        Each run's results in the order of ``items``: one list per worker (one list when run
        in this process).
    """
    items = list(items)
    pool, size = _pool, _size
    if pool is not None:
        try:
            runs = [pool.submit(_all_then_wait, function, items) for _ in range(size)]
            return [future.result(timeout=WARM_TIMEOUT_S) for future in runs]
        except (BrokenProcessPool, RuntimeError, TimeoutError, threading.BrokenBarrierError):
            if pool is _pool:
                stop()
    return [[function(item) for item in items]]


def mapper():
    """The mapper of a fresh design: the workers' ``map``, or None without workers.

    Returns
    -------
    callable or None
        ``mapper(function, items) -> list`` (:func:`lpv.synthesis.regional.design_regional`), or
        None (solve in this process) when no pool is running.
    """
    return _map_on_pool if _pool is not None else None


def stop() -> None:
    """Stop the worker processes (when the server stops); the designs then run in this process."""
    global _pool, _size
    with _lock:
        pool, _pool, _size = _pool, None, 0
    if pool is not None:
        pool.shutdown(wait=True, cancel_futures=True)
