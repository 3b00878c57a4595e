"""The shared pool and the schedule of studies: priorities, dependencies, errors, CPU accounts,
and the kept runs that a later identical run returns."""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import pytest

from analysis.backends import (SharedPool, SharedPoolBackend, make_backend, parallel_map, shared_pool,
                               stage)
from analysis.study.schedule import Schedule
from safeio.errors import ConfigError


def _wait_for(path: str) -> int:
    """Hold a worker until ``path`` exists (at most 60 s), then return its pid."""
    deadline = time.monotonic() + 60.0
    while not Path(path).exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    return os.getpid()


def _tag(tag: str) -> str:
    return tag


def _square(x: int) -> int:
    return x * x


def _pid(_item) -> int:
    return os.getpid()


def _spin(seconds: float) -> float:
    """Burn ``seconds`` of this process's CPU time; return the CPU time it measured [s]."""
    start = time.process_time()
    while time.process_time() - start < seconds:
        pass
    return time.process_time() - start


def _fail(_item):
    raise ConfigError("report.seed", "must be >= 0", -1)


def test_waiting_tasks_go_out_by_priority_then_in_order(tmp_path):
    gate = tmp_path / "open"
    order = []
    with shared_pool(1) as pool:
        with stage("blocker", 0):
            blocker = pool.submit(_wait_for, str(gate))     # holds the only worker
        with stage("filler", 5):
            low = [pool.submit(_tag, f"low{i}") for i in range(2)]
        with stage("critical", 0):
            high = pool.submit(_tag, "high")
        for future in (high, *low):
            future.add_done_callback(lambda f: order.append(f.result()))
        gate.touch()
        blocker.result()
        for future in (high, *low):
            future.result()
    assert order == ["high", "low0", "low1"]


def test_parallel_map_on_the_shared_pool_gives_the_same_list_from_its_workers():
    expected = [x * x for x in range(9)]
    with shared_pool(2) as pool:
        assert parallel_map(_square, range(9), workers=2) == expected
        pids = set(parallel_map(_pid, [0], workers=2))      # one item still goes to the pool
        assert os.getpid() not in pids
        assert parallel_map(_pid, [0], workers=1) == [os.getpid()]   # one worker asked: here
        assert isinstance(make_backend("processes", workers=2), SharedPoolBackend)
        assert pool.workers == 2
    assert parallel_map(_square, range(9), workers=2) == expected   # and after it, its own pool


def test_a_worker_error_arrives_as_itself_through_the_shared_pool():
    with shared_pool(2), pytest.raises(ConfigError, match=r"^report.seed: must be >= 0 \(got -1\)$"):
        parallel_map(_fail, [0, 1], workers=2)


def test_the_pool_counts_each_stage_cpu_time():
    """Known answer: a task that burns 0.3 s of CPU in its worker is counted at least 0.3 s in
    its stage, and a task that sleeps is counted almost nothing in its own."""
    with shared_pool(2) as pool:
        with stage("busy"):
            burnt = parallel_map(_spin, [0.3], workers=2)[0]
        with stage("idle"):
            parallel_map(time.sleep, [0.3], workers=2)
    assert pool.cpu_s["busy"] >= burnt >= 0.3
    assert pool.cpu_s["idle"] < 0.1


def test_independent_stages_run_together_and_dependent_ones_get_their_results():
    """Two stages that each wait for the other can only finish if they run at the same time."""
    a_started, b_started = threading.Event(), threading.Event()

    def a(_):
        a_started.set()
        return b_started.wait(60.0)

    def b(_):
        b_started.set()
        return a_started.wait(60.0)

    with shared_pool(2) as pool:
        plan = Schedule(pool)
        plan.add("a", a)
        plan.add("b", b)
        plan.add("sum", lambda done: parallel_map(_square, [int(done["a"]) + int(done["b"])], workers=2),
                 after=("a", "b"))
        done = plan.run()
    assert done == {"a": True, "b": True, "sum": [4]}
    timings = plan.timings()
    assert list(timings) == ["a", "b", "sum"]
    assert timings["sum"]["start_s"] >= max(timings["a"]["end_s"], timings["b"]["end_s"])


def test_without_a_pool_the_stages_run_here_in_the_order_added():
    ran, finished = [], []
    plan = Schedule(None, on_done=lambda name, timing: finished.append((name, timing["wall_s"] >= 0)))
    plan.add("first", lambda _: ran.append(threading.current_thread().name) or 1)
    plan.add("second", lambda done: done["first"] + 1, after=("first",))
    assert plan.run() == {"first": 1, "second": 2}
    assert ran == [threading.current_thread().name]
    assert finished == [("first", True), ("second", True)]


def test_a_failing_stage_raises_and_its_dependants_never_start():
    started = []
    with shared_pool(2) as pool:
        plan = Schedule(pool)
        plan.add("bad", lambda _: parallel_map(_fail, [0, 1], workers=2))
        plan.add("after bad", lambda _: started.append("after bad"), after=("bad",))
        with pytest.raises(ConfigError, match="report.seed"):
            plan.run()
    assert started == []


@pytest.mark.parametrize("name, after, message", [
    ("a", (), "stage 'a' is already scheduled"),
    ("b", ("missing",), r"stage 'b' comes after unknown stages \['missing'\]"),
])
def test_a_schedule_refuses_a_repeated_or_dangling_stage(name, after, message):
    plan = Schedule(None)
    plan.add("a", lambda _: None)
    with pytest.raises(ValueError, match=message):
        plan.add(name, lambda _: None, after=after)


def test_a_kept_run_is_returned_for_the_same_controller_and_scenario_only():
    from analysis.runs import cached_controller, forget_runs, keep_runs, simulate_quietly
    from nonlinear.scenario import build_scenario

    scenario = build_scenario("paper").replace(duration_s=0.05)
    controller = cached_controller("pd", scenario.vehicle, {})
    outcome = simulate_quietly(scenario, controller)
    keep_runs(scenario, {"pd": controller}, {"pd": outcome})
    try:
        assert simulate_quietly(scenario, controller) is outcome
        assert simulate_quietly(scenario, controller, log_every=2) is not outcome
        other = scenario.replace(duration_s=0.06)
        assert simulate_quietly(other, controller) is not outcome
    finally:
        forget_runs()
    again = simulate_quietly(scenario, controller)
    assert again is not outcome
    assert (again.result["u_x"] == outcome.result["u_x"]).all()   # the same run, made again


def test_an_interrupted_stage_stops_the_others_at_their_next_task():
    """A stage interrupted (KeyboardInterrupt) ends the schedule: the stage beside it, which would
    submit 200 tasks one after another, ends at its next one instead of running them all."""
    submitted = []

    def long(_):
        for _ in range(200):
            parallel_map(time.sleep, [0.01], workers=2)
            submitted.append(1)

    def interrupted(_):
        while len(submitted) < 3:
            time.sleep(0.01)
        raise KeyboardInterrupt

    with shared_pool(2) as pool:
        plan = Schedule(pool)
        plan.add("long", long)
        plan.add("interrupted", interrupted)
        with pytest.raises(KeyboardInterrupt):
            plan.run()
    assert 3 <= len(submitted) < 200


class _FinishedAtOnce:
    """An executor whose tasks have finished before ``submit`` returns: the race in which a
    worker answers before the pool adds its callback, made certain."""

    def submit(self, fn, *args):
        from concurrent.futures import Future

        done = Future()
        done.set_result(fn(*args))
        return done


def test_a_task_finished_before_its_callback_is_added_does_not_hang_the_pool():
    """The callback of a finished task runs at once in the thread that adds it; the pool must not
    hold its lock then (it did, and a stage of the schedule waited for ever). Checked on the
    pool's own code with an executor whose tasks are always finished first; on a deadlock the
    processes are stopped without the pool's lock, so the test fails instead of hanging."""
    pool = SharedPool(1)
    real, pool._pool = pool._pool, _FinishedAtOnce()
    results = []
    worker = threading.Thread(target=lambda: results.extend(
        f.result() for f in [pool.submit(_square, k) for k in range(5)]), daemon=True)
    worker.start()
    worker.join(30.0)
    deadlocked = worker.is_alive()
    pool._pool = real
    if deadlocked:
        real.shutdown(wait=True, cancel_futures=True)
    else:
        pool.close()
    assert not deadlocked, "the pool deadlocked on its own lock"
    assert results == [0, 1, 4, 9, 16]
