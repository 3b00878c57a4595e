"""Where a study's runs execute: one interface, three backends.

* :class:`SerialBackend` - this process, one chunk after the other.
* :class:`ProcessBackend` - a local :class:`concurrent.futures.ProcessPoolExecutor`
  (the default; all cores). On Linux the workers are forked from the parent,
  which has already loaded the compiled simulation loops, so no worker
  compiles anything.
* :class:`DaskBackend` - a ``dask.distributed`` cluster: an existing scheduler
  (``tcp://HOST:PORT``, :class:`distributed.Client`) or a local cluster,
  started on first use and kept for the rest of the process (so that the
  studies of one report or one session share its workers). Workers import the
  workbench and load numba's disk cache (compiling once per worker process
  where the cache is cold). The simulator holds the GIL, so give Dask workers
  one thread each and scale by processes. Every task first checks that its
  worker runs the same code as this process (:func:`code_identity`), so that a
  worker started from another version of the workbench is refused instead of
  silently giving other rows.

:class:`SharedPool` is one process pool for a whole program of studies (the report's): while it
is active, :func:`parallel_map` and :class:`SharedPoolBackend` submit to it, from any thread,
and it dispatches their tasks by priority.

A backend is a context manager; :meth:`~SerialBackend.map_unordered` applies
``fn(study, chunk)`` to each chunk and yields the results as they finish;
after an interruption :meth:`~SerialBackend.salvage` yields the results that
finished meanwhile and cancels the rest. Results are the same on every
backend: each run depends only on the study and its index.
"""

from __future__ import annotations

import ctypes
import heapq
import multiprocessing
import os
import re
import signal
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from functools import partial

from threadpoolctl import threadpool_limits

from safeio import audit
from safeio.errors import ConfigError, WorkbenchError, unknown_name

BACKENDS = ("serial", "processes", "dask")


def default_workers() -> int:
    """Cores available to this process.

    Returns
    -------
    int
        The number of cores this process may run on.
    """
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


#: local worker processes per core at most (a pool larger than that only adds memory)
WORKERS_PER_CORE = 4
#: seconds to wait for a Dask scheduler to answer
SCHEDULER_TIMEOUT_S = 20.0
_ADDRESS = re.compile(
    r"^(tcp|tls)://(?P<host>\[[0-9a-fA-F:]+\]|[A-Za-z0-9_.-]+):(?P<port>\d{1,5})$"
)


def worker_count(workers: int | None) -> int:
    """``workers`` checked: an integer in [1, WORKERS_PER_CORE x cores]; None is every core.

    Parameters
    ----------
    workers : int or None

    Returns
    -------
    int

    Raises
    ------
    ConfigError
        Naming ``workers`` and the allowed range.
    """
    if workers is None:
        return default_workers()
    cores = default_workers()
    limit = WORKERS_PER_CORE * cores
    if not isinstance(workers, int) or isinstance(workers, bool) or not 1 <= workers <= limit:
        raise ConfigError(
            "workers",
            f"must be an integer in [1, {limit}] ({WORKERS_PER_CORE} x the {cores} cores "
            "of this machine)",
            workers,
        )
    return workers


def check_scheduler(address) -> str:
    """A Dask scheduler address ``tcp://HOST:PORT`` (or ``tls://``), checked before any connection.

    Parameters
    ----------
    address : str
        The address given.

    Returns
    -------
    str
        The same address, checked.

    Raises
    ------
    ConfigError
        On ``scheduler`` for anything else (``foo``, ``tcp://``, ``http://...``, a port outside
        1-65535).
    """
    match = _ADDRESS.match(address) if isinstance(address, str) else None
    if match is None or not 1 <= int(match["port"]) <= 65535:
        raise ConfigError(
            "scheduler",
            "must be a Dask scheduler address tcp://HOST:PORT (or tls://HOST:PORT), port 1-65535",
            address,
        )
    return address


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


_PR_SET_PDEATHSIG = 1  # prctl option (linux/prctl.h)
#: the variable OpenBLAS reads for its number of threads as it loads
_BLAS_THREADS = "OPENBLAS_NUM_THREADS"


def one_blas_thread() -> None:
    """Run every BLAS library of this process on one thread, those loaded later included.

    threadpoolctl limits the libraries loaded so far; OpenBLAS reads ``OPENBLAS_NUM_THREADS``
    as it loads, which covers the copies that other packages bring and load on first use
    (slycot's, for python-control, and scs's).
    """
    os.environ[_BLAS_THREADS] = "1"
    threadpool_limits(limits=1, user_api="blas")


def _worker_start(parent_pid: int) -> None:
    """Workers leave Ctrl-C to the parent, which saves the finished chunks and stops them; they
    end when the parent dies (Linux: the kernel sends SIGTERM), instead of living on; and their
    BLAS libraries run on one thread (:func:`one_blas_thread`).

    A pool has one worker per core it is given, so a BLAS call that spreads over several threads
    only takes cores from the other workers, and its threads' spinning while they wait costs CPU:
    an ``lpv_of`` design used 1.19x the CPU with two threads as with one, for the same wall time.
    """
    one_blas_thread()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != parent_pid:  # the parent died before the request took effect
        os._exit(1)


def forked_workers(processes: int):
    """A :class:`multiprocessing.pool.Pool` of ``processes`` workers started as every backend's.

    Forked on Linux (spawned elsewhere), so that they inherit what this process holds; each
    started by :func:`_worker_start`. Unlike a :class:`~concurrent.futures.ProcessPoolExecutor`,
    the pool's :meth:`~multiprocessing.pool.Pool.terminate` stops a task that is still running.

    Parameters
    ----------
    processes : int
        Worker processes, at least 1.

    Returns
    -------
    multiprocessing.pool.Pool
        Started; the caller terminates it.
    """
    context = multiprocessing.get_context("fork" if sys.platform.startswith("linux") else "spawn")
    return context.Pool(
        processes=max(1, int(processes)), initializer=_worker_start, initargs=(os.getpid(),)
    )


class ProcessBackend(_FutureBackend):
    """A local process pool of ``workers`` processes (default: all cores).

    Parameters
    ----------
    workers : int, optional
        Number of processes (default: all cores).
    """

    def __init__(self, workers: int | None = None):
        super().__init__()
        self.workers = worker_count(workers)
        self._pool = None

    def __enter__(self):
        return self

    def _start(self, tasks: int) -> None:
        """The pool, of no more processes than there are tasks."""
        context = multiprocessing.get_context(
            "fork" if sys.platform.startswith("linux") else "spawn"
        )
        self._pool = ProcessPoolExecutor(
            max_workers=max(1, min(self.workers, tasks)),
            mp_context=context,
            initializer=_worker_start,
            initargs=(os.getpid(),),
        )

    def __exit__(self, *exc):
        for future in self._pending:
            future.cancel()
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        return False

    def _finished_ok(self, future) -> bool:
        return future.done() and not future.cancelled() and future.exception() is None

    def map_unordered(self, fn, study, chunks):
        """Submit every chunk; yield results in order of completion."""
        chunks = list(chunks)
        self._start(len(chunks))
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
        omitted, the process's :class:`distributed.LocalCluster` of ``workers``
        one-thread processes (started on first use, reused by later studies and
        stopped when the process exits, :func:`close_local_clusters`).
    workers : int, optional
        Processes of the local cluster (default: all cores).
    """

    def __init__(self, scheduler=None, workers: int | None = None):
        super().__init__()
        self._scheduler = scheduler
        self._local_workers = worker_count(workers)
        self._client = None
        self._own_client = False
        self.workers = self._local_workers

    def __enter__(self):
        import distributed

        if isinstance(self._scheduler, distributed.Client):
            self._client = self._scheduler
        elif self._scheduler is None:
            self._client = _local_client(self._local_workers)
        else:
            self._client, self._own_client = _connect(check_scheduler(self._scheduler)), True
        self.workers = max(1, sum(self._client.nthreads().values()))
        return self

    def __exit__(self, *exc):
        for future in self._pending:
            future.cancel()
        if self._own_client:
            self._client.close()
        return False

    def _finished_ok(self, future) -> bool:
        return future.status == "finished"

    def map_unordered(self, fn, study, chunks):
        """Submit every chunk to the cluster; yield results in order of completion.

        Each task runs :func:`_same_code_then` on its worker, which refuses a worker whose code
        differs from this process's. A worker that dies, or a scheduler that goes away, ends the
        study with one :class:`~safeio.errors.ConfigError` on ``scheduler``.
        """
        import distributed

        expected = _code_identity()
        try:
            study_on_cluster = self._client.scatter(study, broadcast=True)
            self._pending = [
                self._client.submit(
                    _same_code_then, expected, fn, study_on_cluster, chunk, pure=False
                )
                for chunk in chunks
            ]
            for future in distributed.as_completed(list(self._pending)):
                self._pending.remove(future)
                yield future.result()
        except WorkbenchError:
            raise
        except (
            distributed.client.FutureCancelledError,
            distributed.scheduler.KilledWorker,
            distributed.comm.CommClosedError,
            OSError,
            TimeoutError,
        ) as exc:
            raise ConfigError(
                "scheduler",
                "the cluster stopped running the study (a worker died or the "
                f"scheduler dropped its tasks): {type(exc).__name__}: "
                f"{_first_line(exc)}",
            ) from None


def _code_identity() -> dict:
    """This process's code identity (package version and source digest)."""
    from analysis.study.definition import code_identity

    return code_identity()


def _same_code_then(expected: dict, fn, study, chunk):
    """``fn(study, chunk)`` on a worker whose code is ``expected``; a ConfigError otherwise."""
    here = _code_identity()
    if here != expected:
        raise ConfigError(
            "scheduler",
            f"a worker runs other code (version {here['version']}, sources "
            f"{here['sources']}) than this process (version {expected['version']}, "
            f"sources {expected['sources']}): start the workers from the same "
            "installation of the workbench",
        )
    return fn(study, chunk)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else "no message"


#: worker count -> (cluster, client) of this process's local Dask clusters
_LOCAL_CLUSTERS: dict = {}


def _local_client(workers: int):
    """The client of this process's local cluster of ``workers`` processes, started on first use."""
    import atexit

    import distributed

    entry = _LOCAL_CLUSTERS.get(workers)
    if entry is not None and entry[1].status == "running":
        return entry[1]
    if not _LOCAL_CLUSTERS:
        atexit.register(close_local_clusters)
    cluster = distributed.LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
    )
    _LOCAL_CLUSTERS[workers] = (cluster, distributed.Client(cluster))
    return _LOCAL_CLUSTERS[workers][1]


def close_local_clusters() -> None:
    """Stop this process's local Dask clusters (also run when the process exits).

    The client is closed first and the cluster then asked to stop its workers, which it waits
    for, so that no worker is left to be killed at interpreter shutdown.
    """
    while _LOCAL_CLUSTERS:
        _, (cluster, client) = _LOCAL_CLUSTERS.popitem()
        client.close()
        cluster.close()


def _connect(address: str):
    """A client of the scheduler at ``address``, or a ConfigError within the timeout.

    The connection runs in a daemon thread, so that a listener which accepts the connection but
    never speaks Dask cannot hold the command past :data:`SCHEDULER_TIMEOUT_S`.
    """
    import distributed

    outcome = {}

    def connect():
        try:
            outcome["client"] = distributed.Client(address, timeout=f"{SCHEDULER_TIMEOUT_S:g}s")
        except Exception as exc:  # noqa: BLE001  (a listener that is no scheduler fails in many ways)
            outcome["error"] = f"{type(exc).__name__}: {_first_line(exc)}"

    thread = threading.Thread(target=connect, daemon=True, name="dask-connect")
    thread.start()
    thread.join(SCHEDULER_TIMEOUT_S + 2.0)
    if "client" in outcome:
        return outcome["client"]
    reason = outcome.get("error") or f"no answer within {SCHEDULER_TIMEOUT_S:g} s"
    raise ConfigError("scheduler", f"cannot reach a Dask scheduler there: {reason}", address)


def make_backend(backend="processes", *, workers: int | None = None, scheduler=None):
    """A backend by name (``"serial"``, ``"processes"``, ``"dask"``), or ``backend`` itself
    when it is already one. A ``scheduler`` implies ``"dask"``.

    Parameters
    ----------
    backend : str or backend, optional
        ``"serial"``, ``"processes"`` or ``"dask"``, or a backend object.
    workers : int, optional
        Worker processes (default: all cores).
    scheduler : str, optional
        Dask scheduler address ``tcp://HOST:PORT``.

    Returns
    -------
    backend
        An object with ``map``, ready to run; ``"processes"`` while a :class:`SharedPool` is
        active is a :class:`SharedPoolBackend` on it.
    """
    if isinstance(backend, (SerialBackend, _FutureBackend)):
        return backend
    if scheduler is not None:
        if backend not in ("processes", "dask"):
            raise ConfigError("scheduler", f"needs the 'dask' backend, not {backend!r}", scheduler)
        if not _is_client(scheduler):
            check_scheduler(scheduler)
        return DaskBackend(scheduler, workers)
    if backend == "serial":
        return SerialBackend()
    if backend == "processes":
        pool = active_pool()
        return ProcessBackend(workers) if pool is None else SharedPoolBackend(pool)
    if backend == "dask":
        return DaskBackend(None, workers)
    raise unknown_name("backend", backend, BACKENDS)


def _is_client(value) -> bool:
    return type(value).__name__ == "Client" and type(value).__module__.startswith("distributed")


def _apply(function, item):
    index, value = item
    return index, function(value)


class SharedPool:
    """One process pool for every parallel map of this process while it is active, with priorities.

    The workers are forked once, when the pool starts (before any thread of this process that
    submits to it), so that later maps fork nothing: threads that each run a study submit their
    items here (:func:`parallel_map` and :class:`SharedPoolBackend` do so while the pool is
    active) and the pool keeps every core busy across them. At most ``workers`` tasks are
    handed to the processes at a time; the others wait here and go out lowest ``priority`` first
    (then in order of submission), so that a study on the critical path overtakes a long
    study that only fills idle cores. Each task's CPU time (its process's user and system time)
    is added to its stage's account (:attr:`cpu_s`).

    Parameters
    ----------
    workers : int, optional
        Processes (default: all cores).
    """

    def __init__(self, workers: int | None = None):
        self.workers = worker_count(workers)
        self.owner = os.getpid()
        self.cpu_s: dict[str, float] = {}
        self._lock = threading.Lock()
        self._waiting: list = []
        self._running = 0
        self._counter = 0
        self._stopped = False
        context = multiprocessing.get_context(
            "fork" if sys.platform.startswith("linux") else "spawn"
        )
        self._pool = ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=context,
            initializer=_worker_start,
            initargs=(os.getpid(),),
        )
        # start every worker now (a forking pool starts them all at its first task), before
        # any thread of this process is started by its user
        self._pool.submit(os.getpid).result()

    def submit(self, fn, *args):
        """Queue ``fn(*args)`` at the calling thread's priority and stage (:func:`stage`).

        Parameters
        ----------
        fn : callable
            A picklable function.
        *args
            Its picklable arguments.

        Returns
        -------
        concurrent.futures.Future
            Its result, or the exception it raised.
        """
        from concurrent.futures import Future

        future = Future()
        priority, label = _stage_of_thread()
        with self._lock:
            if self._stopped:
                future.cancel()
                return future
            self._counter += 1
            heapq.heappush(self._waiting, (priority, self._counter, label, fn, args, future))
        self._dispatch()
        return future

    def _dispatch(self) -> None:
        with self._lock:
            ready = []
            while self._waiting and self._running < self.workers:
                ready.append(heapq.heappop(self._waiting))
                self._running += 1
        # handed out without the lock: a task that has already finished runs its callback
        # (_finished, which takes the lock) at once, in this thread
        for _, _, label, fn, args, future in ready:
            task = self._pool.submit(_timed, label, fn, *args)
            task.add_done_callback(partial(self._finished, label=label, future=future))

    def _finished(self, task, *, label: str, future) -> None:
        with self._lock:
            self._running -= 1
        try:
            value, cpu = task.result()
        except BaseException as exc:  # noqa: BLE001  (the task's own error, passed on as it is)
            future.set_exception(exc)
        else:
            with self._lock:
                self.cpu_s[label] = self.cpu_s.get(label, 0.0) + cpu
            future.set_result(value)
        self._dispatch()

    def stop(self) -> None:
        """Cancel the tasks not yet handed to a process, and every task submitted from now on
        (those running finish): the studies waiting for them end with
        :class:`concurrent.futures.CancelledError`."""
        with self._lock:
            self._stopped = True
            waiting, self._waiting = self._waiting, []
        for *_, future in waiting:
            future.cancel()

    def close(self) -> None:
        """Cancel the tasks still waiting and stop the processes."""
        self.stop()
        self._pool.shutdown(wait=True, cancel_futures=True)


def _timed(label: str, fn, *args):
    """``fn(*args)`` and the CPU time it took in this process [s] (user + system); what it
    does is recorded under its stage's ``label`` (:mod:`safeio.audit`)."""
    start = time.process_time()
    with audit.label(label):
        value = fn(*args)
    return value, time.process_time() - start


_ACTIVE: list = []  # the active SharedPool, at most one
_THREAD = threading.local()


def active_pool():
    """The :class:`SharedPool` active in this process (not one inherited by a forked worker).

    Returns
    -------
    SharedPool or None
    """
    pool = _ACTIVE[-1] if _ACTIVE else None
    return pool if pool is not None and pool.owner == os.getpid() else None


class shared_pool:
    """Context manager: a :class:`SharedPool` of ``workers`` processes, active inside the block.

    Parameters
    ----------
    workers : int, optional
        Processes (default: all cores).
    """

    def __init__(self, workers: int | None = None):
        self._workers = workers
        self.pool = None

    def __enter__(self) -> SharedPool:
        if active_pool() is not None:
            raise RuntimeError("a shared pool is already active in this process")
        self.pool = SharedPool(self._workers)
        _ACTIVE.append(self.pool)
        return self.pool

    def __exit__(self, *exc):
        _ACTIVE.remove(self.pool)
        self.pool.close()
        return False


class stage:
    """Context manager: the calling thread's tasks on the shared pool belong to stage ``label``
    and go out at ``priority`` (lower first); the work they record, here and in the worker that
    runs each, is recorded under ``label`` (:mod:`safeio.audit`).

    Parameters
    ----------
    label : str
        Name of the stage, the key of its CPU account (:attr:`SharedPool.cpu_s`).
    priority : int
        Dispatch order among the waiting tasks; 0 first.
    """

    def __init__(self, label: str, priority: int = 0):
        self._stage = (int(priority), str(label))
        self._saved = None
        self._label = None

    def __enter__(self):
        self._saved = getattr(_THREAD, "stage", None)
        _THREAD.stage = self._stage
        self._label = audit.label(self._stage[1]).__enter__()
        return self

    def __exit__(self, *exc):
        _THREAD.stage = self._saved
        self._label.__exit__(*exc)
        return False


def _stage_of_thread() -> tuple[int, str]:
    return getattr(_THREAD, "stage", None) or (0, "")


class SharedPoolBackend(_FutureBackend):
    """A study's backend that submits its chunks to the active :class:`SharedPool`.

    Parameters
    ----------
    pool : SharedPool
    """

    def __init__(self, pool: SharedPool):
        super().__init__()
        self._shared = pool
        self.workers = pool.workers

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        for future in self._pending:
            future.cancel()
        return False

    def _finished_ok(self, future) -> bool:
        return future.done() and not future.cancelled() and future.exception() is None

    def map_unordered(self, fn, study, chunks):
        """Submit every chunk; yield results in order of completion."""
        self._pending = [self._shared.submit(fn, study, chunk) for chunk in chunks]
        while self._pending:
            done, _ = wait(self._pending, return_when=FIRST_COMPLETED)
            for future in done:
                self._pending.remove(future)
                yield future.result()


def parallel_map(function, items, workers: int | None = None) -> list:
    """``[function(item) for item in items]``, on a :class:`ProcessBackend` when ``workers`` > 1.

    Each item must be an independent deterministic computation, so that the result is the same for
    any number of workers; it is returned in the order of ``items``. While a :class:`SharedPool`
    is active (:class:`shared_pool`), ``workers`` > 1 sends every item to it instead, at the
    calling thread's stage (:class:`stage`).

    Parameters
    ----------
    function : callable
        A picklable function of one item.
    items : iterable
        The items.
    workers : int, optional
        Worker processes (default 1: every item in this process, which is also what a worker that
        maps items of its own should use).

    Returns
    -------
    list
        The results, in the order of ``items``.
    """
    items = list(items)
    asked = worker_count(workers or 1)
    pool = active_pool()
    if pool is not None and asked > 1:
        futures = [pool.submit(function, item) for item in items]
        return [future.result() for future in futures]
    workers = min(asked, len(items))
    if workers <= 1:
        return [function(item) for item in items]
    with ProcessBackend(workers) as backend:
        results = dict(backend.map_unordered(_apply, function, list(enumerate(items))))
    return [results[i] for i in range(len(items))]
