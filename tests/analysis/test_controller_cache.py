"""analysis.runs.cached_controller: one instance per (name, nominal, parameters), least recently
used dropped first, so the instances every stage flies keep their identity (their kept runs)."""

from __future__ import annotations

import pytest

from analysis import runs


@pytest.fixture
def counted_builds(monkeypatch):
    """cached_controller over a stand-in builder that counts its calls, with room for 3."""
    built = []

    def make(name, nominal, **params):
        built.append((name, dict(params)))
        return object()

    monkeypatch.setattr(runs, "make_controller", make)
    monkeypatch.setattr(runs, "_CONTROLLER_CACHE", runs.OrderedDict())
    monkeypatch.setattr(runs, "_CACHE_SIZE", 3)
    return built


def test_the_same_controller_is_built_once(counted_builds):
    from nonlinear.vehicle import VehicleModel

    nominal = VehicleModel()
    first = runs.cached_controller("pd", nominal, {"k": 1.0})
    assert runs.cached_controller("pd", VehicleModel(), {"k": 1.0}) is first
    assert runs.cached_controller("pd", nominal, {"k": 2.0}) is not first
    assert (
        runs.cached_controller("pd", nominal.replace(m1=1.5 * nominal.m1), {"k": 1.0}) is not first
    )
    assert len(counted_builds) == 3


def test_a_full_cache_drops_the_least_recently_used_only(counted_builds):
    from nonlinear.vehicle import VehicleModel

    nominal = VehicleModel()
    flown = runs.cached_controller("pd", nominal, {"k": 0.0})  # used by every stage
    for k in range(1, 10):  # a family's members, each used once
        runs.cached_controller("pd", nominal, {"k": float(k)})
        assert runs.cached_controller("pd", nominal, {"k": 0.0}) is flown
    assert len(runs._CONTROLLER_CACHE) == 3
    assert len(counted_builds) == 10  # the flown one built once
    # the oldest member was dropped and is built again; the two latest are still there
    runs.cached_controller("pd", nominal, {"k": 9.0})
    runs.cached_controller("pd", nominal, {"k": 1.0})
    assert counted_builds[-1] == ("pd", {"k": 1.0})
    assert len(counted_builds) == 11


def test_compile_loops_compiles_in_workers_and_builds_each_controller_here_too(
    monkeypatch, tmp_path
):
    # the workers start compiling at once, each flying a controller it builds itself; this
    # process builds every job's controller too (the processes it forks later inherit those)
    import os

    from nonlinear.scenario import build_scenario

    log = tmp_path / "builds.txt"
    real = runs.make_controller

    def make(name, nominal, **params):
        with log.open("a") as out:  # a forked worker writes here too
            out.write(f"{os.getpid()} {name}\n")
        return real(name, nominal, **params)

    monkeypatch.setattr(runs, "make_controller", make)
    monkeypatch.setattr(runs, "_CONTROLLER_CACHE", runs.OrderedDict())
    scenario = build_scenario("paper")
    runs.compile_loops(scenario, [("pd", {}), ("esoft", {})], workers=2)
    built = [line.split() for line in log.read_text().splitlines()]
    here = sorted(name for pid, name in built if int(pid) == os.getpid())
    elsewhere = sorted(name for pid, name in built if int(pid) != os.getpid())
    assert here == ["esoft", "pd"]
    assert elsewhere == ["esoft", "pd"]


def test_a_design_made_by_a_compiling_worker_and_here_is_made_once(monkeypatch, tmp_path):
    # the worker compiling lqr's loop and this process both build lqr: the design cache lets
    # one of them design it and the other read it
    from lpv import cache as lpv_cache
    from nonlinear._jit import cache_base
    from nonlinear.scenario import build_scenario
    from safeio import audit

    monkeypatch.delenv(lpv_cache.ENV_SWITCH, raising=False)  # the design cache on
    # an empty design cache beside the compiled code already cached
    scratch = tmp_path / "cache"
    scratch.mkdir()
    (scratch / "numba").symlink_to(cache_base() / "numba", target_is_directory=True)
    monkeypatch.setenv("HMV_CACHE_DIR", str(scratch))
    monkeypatch.setattr(runs, "_CONTROLLER_CACHE", runs.OrderedDict())
    work = tmp_path / "audit"
    with audit.recording(work):
        runs.compile_loops(build_scenario("paper"), [("lqr", {})], workers=2)
    designs = [line for line in audit.read(work) if line["event"] == "design"]
    assert len({line["pid"] for line in designs}) == 2  # the worker's and this process's
    assert sum(line["solved"] for line in designs) == 1


def _builds_logged(monkeypatch, log, stand_in, *, hold_s: float = 0.0):
    """make_controller logging ``pid name`` to ``log`` (forked workers too); ``lpv_of`` is built
    as ``stand_in`` (a quick design flying another loop), after ``hold_s`` seconds."""
    import os
    import time

    real = runs.make_controller

    def make(name, nominal, **params):
        with log.open("a") as out:
            out.write(f"{os.getpid()} {name}\n")
        if name == "lpv_of":
            time.sleep(hold_s)
            return real(stand_in, nominal)
        return real(name, nominal, **params)

    monkeypatch.setattr(runs, "make_controller", make)
    monkeypatch.setattr(runs, "_CONTROLLER_CACHE", runs.OrderedDict())


def _first_build_of(log, name: str, timeout_s: float = 120.0) -> int:
    """The pid that logged building ``name``, waited for (the test fails after ``timeout_s``)."""
    import time

    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if log.is_file():
            for line in log.read_text().splitlines():
                pid, built = line.split()
                if built == name:
                    return int(pid)
        time.sleep(0.05)
    pytest.fail(f"{name} was not built within {timeout_s} s")


def test_a_long_design_starts_in_a_worker_before_this_process_builds_its_own(monkeypatch, tmp_path):
    import os

    from nonlinear.scenario import build_scenario

    log = tmp_path / "builds.txt"
    _builds_logged(monkeypatch, log, "pd")
    scenario = build_scenario("paper")
    with runs.LoopCompilation(
        scenario, [("esoft", {})], workers=2, built_by_workers=[("lpv_of", {})]
    ) as compiling:
        # before finish(): only a worker started at construction can have built it
        worker = _first_build_of(log, "lpv_of")
        assert worker != os.getpid()
        compiling.finish()
    built = log.read_text().splitlines()
    assert f"{worker} lpv_of" in built and f"{os.getpid()} esoft" in built
    assert [line for line in built if line.endswith("lpv_of")] == [f"{worker} lpv_of"]


def test_leaving_the_block_on_an_error_stops_the_worker_of_a_running_design(monkeypatch, tmp_path):
    import os

    from nonlinear.scenario import build_scenario

    log = tmp_path / "builds.txt"
    _builds_logged(monkeypatch, log, "pd", hold_s=600.0)
    with (
        pytest.raises(RuntimeError, match="a parameter error here"),
        runs.LoopCompilation(
            build_scenario("paper"), [("esoft", {})], workers=2, built_by_workers=[("lpv_of", {})]
        ),
    ):
        worker = _first_build_of(log, "lpv_of")
        raise RuntimeError("a parameter error here")
    with pytest.raises(ProcessLookupError):  # ended and reaped, not left designing
        os.kill(worker, 0)


def test_controllers_that_fly_the_same_law_share_one_compiled_loop():
    # the loop is made of the class's compiled output and derivative only, so classes that share
    # them fly the same code (asking for a loop compiles nothing: numba compiles at the first call)
    from hmv.registry import controller_class
    from lpv.controllers.lti_adapter import LtiGains, LtiSystems
    from nonlinear.simulator import compiled_loop, loop_key

    def loop(name):
        return compiled_loop(controller_class(name))

    assert loop("lpv_ref9") is loop("lqr") is loop("pdlf")
    assert loop("lpv_of") is compiled_loop(LtiSystems) is compiled_loop(LtiGains)
    distinct = {id(loop(name)) for name in ("pd", "ptadp", "esoft", "lpv_ref9", "lpv_of")}
    assert len(distinct) == 5
    assert loop_key(controller_class("lqr")) == loop_key(controller_class("lpv_ref9"))


def test_compile_loops_compiles_each_distinct_loop_once(monkeypatch):
    from hmv.registry import controller_class
    from nonlinear.scenario import build_scenario

    sent = []

    def record(job, scenario):  # one worker: each loop's job is run here, in turn
        sent.append(job)
        return job[0]

    built_here = []

    def undesigned(name, nominal, params):  # an instance of the class, nothing designed
        built_here.append(name)
        cls = controller_class(name)
        return cls.__new__(cls)

    monkeypatch.setattr(runs, "_compile_loop", record)
    monkeypatch.setattr(runs, "cached_controller", undesigned)
    runs.compile_loops(
        build_scenario("paper"),
        [("lqr", {}), ("pd", {}), ("lpv_ref9", {})],
        built_by_workers=[("pdlf", {}), ("lpv_of", {"u_max_Nm": 100.0}), ("lti_systems", {})],
    )
    # pdlf flies lqr's loop and lti_systems lpv_of's: one job each distinct loop
    assert sent == [("lqr", {}), ("pd", {}), ("lpv_of", {"u_max_Nm": 100.0})]
    assert built_here == ["lqr", "pd", "lpv_ref9"]  # the workers build the others


def test_an_adopted_controller_is_kept_unless_one_is_kept_already(counted_builds):
    from nonlinear.vehicle import VehicleModel

    nominal = VehicleModel()
    sent = object()
    assert runs.adopt_controller("pd", nominal, {"k": 1.0}, sent) is sent
    assert runs.cached_controller("pd", nominal, {"k": 1.0}) is sent
    assert counted_builds == []  # adopted, not built
    other = object()
    assert runs.adopt_controller("pd", nominal, {"k": 1.0}, other) is sent  # the kept one wins


def test_an_implementation_job_flies_the_copy_it_carries_with_the_same_result(monkeypatch):
    import pickle

    from analysis import implementation_study as study

    built = runs.cached_controller("lqr", study._plant(), {})
    expected = study.gain_operating_command("lqr", {})
    monkeypatch.setattr(runs, "_CONTROLLER_CACHE", runs.OrderedDict())  # a worker's own cache
    sent = pickle.loads(pickle.dumps(built))  # what a worker receives

    def no_design(name, nominal, **params):
        raise AssertionError(f"{name} designed again in the worker")

    monkeypatch.setattr(runs, "make_controller", no_design)
    got = study._job(("u_star", "lqr", {}, None, sent))
    assert got == expected  # every component bit for bit
    assert runs.cached_controller("lqr", study._plant(), {}) is sent


def test_a_sweep_rate_job_flies_the_copy_it_carries_with_the_same_row(monkeypatch):
    import math
    import pickle

    from analysis import paper_studies
    from nonlinear.scenario import build_scenario

    scenario = build_scenario("paper")
    built = runs.cached_controller("lqr", scenario.vehicle, {})
    job = ("lqr", "lqr", {}, 1.0, built)
    expected = paper_studies._sweep_rate_point(job, scenario)
    monkeypatch.setattr(runs, "_CONTROLLER_CACHE", runs.OrderedDict())  # a worker's own cache
    sent = pickle.loads(pickle.dumps(built))

    def no_design(name, nominal, **params):
        raise AssertionError(f"{name} designed again in the worker")

    monkeypatch.setattr(runs, "make_controller", no_design)
    got = paper_studies._sweep_rate_point(job[:4] + (sent,), scenario)
    assert got["status"] == "ok" and math.isfinite(got["peak_error_deg"])
    assert got == expected  # every figure bit for bit
