"""Backends: an error raised in a worker reaches the caller as the same one-line project error."""

from __future__ import annotations

import ast
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from analysis.backends import SerialBackend, default_workers, make_backend, parallel_map
from safeio.errors import ConfigError, DivergenceError


def _fail(study, chunk):
    if chunk == [1]:
        raise ConfigError("reference.sweep_end_deg", "must lie in the design's sweep range [5, 25] deg", 27.5)
    if chunk == [2]:
        raise DivergenceError(0.5, "phi", "is not finite", {"phi": 1.0})
    return chunk


@pytest.fixture(scope="module")
def dask_client():
    """The client of this process's local Dask cluster of one worker, shared by the module's tests.

    It is the cluster that ``make_backend("dask", workers=1)`` finds and reuses, started once
    (each worker start imports the workbench) and stopped when the module ends, so that its idle
    worker does not run beside the rest of the session. Its scheduler gives a task up at the
    first death of its worker (``allowed-failures`` 0, default 3): the killed-worker test then
    kills one worker instead of four, each restarted by its nanny before the next try.
    """
    pytest.importorskip("distributed")
    import dask

    import analysis.backends as backends

    backends.close_local_clusters()
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        client = backends._local_client(1)
    yield client
    backends.close_local_clusters()


@pytest.mark.parametrize("backend", ["serial", "processes", "dask"])
def test_a_worker_error_arrives_as_itself(backend, request):
    if backend == "dask":
        # the process's local cluster (no scheduler given), here the module's shared one
        request.getfixturevalue("dask_client")
    engine = make_backend(backend, workers=1 if backend == "dask" else 2)
    with pytest.raises((ConfigError, DivergenceError)) as info:
        with engine:
            list(engine.map_unordered(_fail, None, [[0], [1], [2]]))
    error = info.value
    if isinstance(error, ConfigError):
        assert str(error) == ("reference.sweep_end_deg: must lie in the design's sweep range [5, 25] deg "
                              "(got 27.5)")
    else:
        assert error.time_s == 0.5 and error.signal == "phi"


def _identity(study, chunk):
    return chunk


def _square(x):
    return x * x


def test_parallel_map_keeps_the_order_of_its_items():
    assert parallel_map(_square, range(7), workers=2) == [x * x for x in range(7)]
    assert parallel_map(_square, range(3), workers=1) == [0, 1, 4]


def test_serial_backend_is_the_one_for_one_worker():
    assert isinstance(make_backend("serial"), SerialBackend)


@pytest.mark.parametrize("workers", [0, -1, 1000, 2.5, True, "2"])
def test_worker_counts_outside_the_limit_are_refused(workers):
    with pytest.raises(ConfigError, match=r"workers: must be an integer in \[1, \d+\]"):
        make_backend("processes", workers=workers)


def test_a_pool_has_no_more_processes_than_tasks():
    engine = make_backend("processes", workers=min(4, 4 * default_workers()))
    with engine:
        assert list(engine.map_unordered(_identity, None, [[7]])) == [[7]]
        assert engine._pool._max_workers == 1


@pytest.mark.parametrize("address", ["foo", "tcp://", "http://127.0.0.1:8786", "tcp://host:0",
                                     "tcp://host:70000", "tcp://a b:1", 5])
def test_bad_scheduler_addresses_are_refused_before_connecting(address):
    with pytest.raises(ConfigError, match="scheduler: must be a Dask scheduler address"):
        make_backend("dask", scheduler=address)


def test_a_listener_that_never_speaks_dask_times_out(monkeypatch):
    import analysis.backends as backends

    monkeypatch.setattr(backends, "SCHEDULER_TIMEOUT_S", 1.0)
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()
        port = server.getsockname()[1]
        start = time.monotonic()
        with pytest.raises(ConfigError, match="scheduler: cannot reach a Dask scheduler there"):
            with make_backend("dask", scheduler=f"tcp://127.0.0.1:{port}"):
                pass
        # a deadline that only stops a hang, not a timing assertion
        assert time.monotonic() - start < 120.0


_ORPHAN = """
import threading, time
from analysis.backends import ProcessBackend
def task(study, chunk):
    time.sleep(120)
with ProcessBackend(1) as engine:
    waiting = threading.Thread(target=lambda: list(engine.map_unordered(task, None, [[0]])), daemon=True)
    waiting.start()
    while not (engine._pool and engine._pool._processes):
        time.sleep(0.05)
    print(list(engine._pool._processes)[0], flush=True)
    waiting.join()
"""


def _blas_threads():
    from threadpoolctl import threadpool_info

    return sorted({pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"})


def test_pool_workers_run_blas_on_one_thread_and_leave_the_parents_alone():
    from threadpoolctl import threadpool_info, threadpool_limits

    import numpy  # noqa: F401  (its OpenBLAS is loaded, so there is a BLAS library to limit)

    assert any(pool["user_api"] == "blas" for pool in threadpool_info())
    with threadpool_limits(limits=2, user_api="blas"):  # two threads here, whatever the machine
        # (a single-threaded build, such as the one scs ships, stays at one)
        parent = _blas_threads()
        assert 2 in parent
        with make_backend("processes", workers=2) as backend:
            seen = [threads for _, threads in backend.map_unordered(_blas_chunk, None, [[0], [1]])]
        assert seen == [[1], [1]]
        assert _blas_threads() == parent


def _blas_chunk(study, chunk):
    return chunk, _blas_threads()


_LATE_BLAS = """
import sys
from analysis.backends import ProcessBackend
def task(study, chunk):
    assert "slycot" not in sys.modules
    import slycot  # noqa: F401  (it brings its own OpenBLAS, loaded only now)
    from threadpoolctl import threadpool_info
    return sorted({(p["filepath"], p["num_threads"]) for p in threadpool_info() if p["user_api"] == "blas"})
with ProcessBackend(1) as engine:
    print(list(engine.map_unordered(task, None, [[0]]))[0])
"""


def test_a_blas_library_a_worker_loads_late_runs_on_one_thread_too():
    # the environment asks for two threads, so that a library loaded without the limit shows 2
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "2"}
    done = subprocess.run(
        [sys.executable, "-c", _LATE_BLAS], capture_output=True, text=True, env=env, timeout=120
    )
    assert done.returncode == 0, done.stderr
    libraries = ast.literal_eval(done.stdout)
    assert any("slycot" in path for path, _ in libraries)
    assert {threads for _, threads in libraries} == {1}


def test_pool_workers_end_when_their_parent_is_killed():
    parent = subprocess.Popen([sys.executable, "-c", _ORPHAN], stdout=subprocess.PIPE, text=True)
    worker = int(parent.stdout.readline())
    os.kill(parent.pid, signal.SIGKILL)
    parent.wait()
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and _alive(worker):
        time.sleep(0.05)
    assert not _alive(worker)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as fh:   # a zombie has ended (only its reaping is left)
        return fh.read().split()[2] != "Z"


def _claim_other_code():
    import analysis.study.definition as definition

    definition.code_identity = lambda: {"version": "0.0.0", "sources": "0123456789abcdef"}


def _restore_code():
    import importlib

    import analysis.study.definition as definition

    importlib.reload(definition)


def test_a_dask_worker_running_other_code_is_refused(dask_client):
    engine = make_backend("dask", scheduler=dask_client)
    with engine:
        # the same code: the task runs
        assert list(engine.map_unordered(_identity, None, [[3]])) == [[3]]
    dask_client.run(_claim_other_code)
    try:
        with pytest.raises(ConfigError, match=r"scheduler: a worker runs other code \(version 0\.0\.0, "
                                              r"sources 0123456789abcdef\) than this process"):
            with engine:
                list(engine.map_unordered(_identity, None, [[3]]))
    finally:
        dask_client.run(_restore_code)
    with engine:
        # restored: the shared worker runs this process's code again
        assert list(engine.map_unordered(_identity, None, [[4]])) == [[4]]


def _die(study, chunk):
    os._exit(3)


def test_a_killed_dask_worker_ends_the_study_with_one_line(dask_client):
    engine = make_backend("dask", scheduler=dask_client)
    with pytest.raises(ConfigError) as info:
        with engine:
            list(engine.map_unordered(_die, None, [[0]]))
    message = str(info.value)
    # distributed reports the dead worker as KilledWorker or as a cancelled future, by timing
    assert message.startswith("scheduler: the cluster stopped running the study (a worker died or the "
                              "scheduler dropped its tasks): ")
    assert "\n" not in message
    with engine:
        # the nanny restarted the worker: the shared cluster runs the next study
        assert list(engine.map_unordered(_identity, None, [[5]])) == [[5]]


def test_a_listener_that_answers_garbage_gives_one_line_and_no_thread_traceback(tmp_path):
    script = """
import socket, threading
server = socket.socket(); server.bind(("127.0.0.1", 0)); server.listen()
def serve():
    while True:
        conn, _ = server.accept()
        conn.sendall(b"HTTP/1.1 200 OK\\r\\n\\r\\nnot a scheduler")
threading.Thread(target=serve, daemon=True).start()
import analysis.backends as backends
backends.SCHEDULER_TIMEOUT_S = 5.0
from workbench.cli import main
raise SystemExit(main(["study", "montecarlo", "--runs", "1", "--controllers", "pd",
                       "--scheduler", f"tcp://127.0.0.1:{server.getsockname()[1]}"]))
"""
    # in a folder of its own: the study's output folder (studies/montecarlo) must not be one that
    # an earlier run left in the work tree, which the study refuses before it connects
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300,
                         cwd=tmp_path)
    assert run.returncode == 2, run.stderr
    lines = [line for line in run.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, run.stderr
    assert lines[0].startswith("error: scheduler: cannot reach a Dask scheduler there:")
