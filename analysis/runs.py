"""One run of a study or of the report: a controller built once per process, divergence caught.

Every study and the report simulate the same way: guard crossings are recorded in the result
(``meta["guards"]`` and the ``alpha_valid`` signal) rather than printed, and a run that diverges
is an outcome to tabulate, not an error. :func:`simulate_quietly` is that one way.
"""

from __future__ import annotations

import json
import math
import time
import warnings
from collections import OrderedDict
from dataclasses import dataclass
from functools import partial

from analysis.backends import forked_workers, worker_count
from analysis.metrics import stream_spec
from hmv.registry import controller_class, make_controller
from nonlinear.result import SimResult
from nonlinear.simulator import loop_key, simulate
from nonlinear.vehicle import VehicleModel
from safeio import audit
from safeio.errors import DivergenceError, GuardWarning

#: the controllers built in this process, least recently used first (:func:`cached_controller`)
_CONTROLLER_CACHE: OrderedDict = OrderedDict()
#: most controllers kept: a report's worker builds about 100 (a tuning family's members, the
#: studies' variants), each up to a few hundred kB with its design
_CACHE_SIZE = 256
#: the methods the report's margin and flight-computer tables compare (those registered run by
#: default)
REPORT_METHODS = ("ptadp", "esoft", "lpv_ref9", "lqr", "pd")


@dataclass(frozen=True)
class RunOutcome:
    """What one run gave.

    Attributes
    ----------
    result : SimResult or None
        The run's signals; None when it diverged.
    status : {"ok", "diverged"}
    message : str
        The divergence, else empty.
    diverged_at_s : float
        Time of the divergence [s]; NaN when ok.
    """

    result: SimResult | None
    status: str
    message: str = ""
    diverged_at_s: float = math.nan

    @property
    def ok(self) -> bool:
        return self.status == "ok"


#: runs kept for reuse (:func:`keep_runs`): (controller id, scenario JSON) -> (controller, outcome)
_KEPT_RUNS: dict = {}


def keep_runs(scenario, controllers: dict, outcomes: dict) -> None:
    """Keep runs made with the default log and stream, so that a later identical run returns them.

    :func:`simulate_quietly` then returns the kept outcome for the same controller instance
    (:func:`cached_controller`'s) on a scenario of the same JSON, logged at every step with the
    default stream, instead of simulating it again; a process forked afterwards (the shared
    pool's workers, :class:`analysis.backends.SharedPool`) inherits them. The kept entries hold
    their controllers, so that no other object takes an instance's identity.

    Parameters
    ----------
    scenario : Scenario
        The scenario flown.
    controllers : dict
        ``{label: controller}`` flown.
    outcomes : dict
        ``{label: RunOutcome}`` of each, from ``simulate_quietly(scenario, controller)``.
    """
    text = scenario.model_dump_json()
    for label, outcome in outcomes.items():
        _KEPT_RUNS[(id(controllers[label]), text)] = (controllers[label], outcome)


def forget_runs() -> None:
    """Drop every run kept by :func:`keep_runs`."""
    _KEPT_RUNS.clear()


def simulate_quietly(scenario, controller, *, log_every: int | None = 1, stream=None) -> RunOutcome:
    """:func:`nonlinear.simulator.simulate` with guard warnings silenced and divergence caught.

    Parameters
    ----------
    scenario : Scenario
    controller : Controller
    log_every : int or None
        Log every n-th step; None: no log, the metrics only (``result.stream``, for
        :func:`analysis.metrics.stream_metrics`).
    stream : nonlinear.stream.StreamSpec, optional
        What the stream measures (:func:`analysis.metrics.stream_spec`; default: that with the
        report's thresholds and window).

    Returns
    -------
    RunOutcome
        A kept one (:func:`keep_runs`) when this run was kept: the same result object, not to
        be mutated.
    """
    if _KEPT_RUNS and log_every == 1 and stream is None:
        kept = _KEPT_RUNS.get((id(controller), scenario.model_dump_json()))
        if kept is not None and kept[0] is controller:
            return kept[1]
    if not audit.active():
        return _simulate(scenario, controller, log_every, stream)
    start = time.process_time()
    outcome = _simulate(scenario, controller, log_every, stream)
    audit.record(
        "run",
        controller=getattr(controller, "name", type(controller).__name__),
        params=audit.digest(controller.options()),
        nominal=audit.digest(controller.nominal.model_dump_json()),
        scenario=audit.digest(scenario.model_dump_json()),
        log_every=log_every,
        stream=None if stream is None else audit.digest(stream.model_dump_json()),
        status=outcome.status,
        cpu_s=round(time.process_time() - start, 4),
    )
    return outcome


def _simulate(scenario, controller, log_every, stream) -> RunOutcome:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", GuardWarning)  # recorded in the result
            result = simulate(
                scenario, controller, log_every=log_every, stream=stream or stream_spec()
            )
    except DivergenceError as exc:
        return RunOutcome(None, "diverged", str(exc), float(exc.time_s))
    return RunOutcome(result, "ok")


def cached_controller(name: str, nominal: VehicleModel, params: dict):
    """A controller built once per process for each (name, nominal model, parameters).

    A study builds the same few controllers for every run; this returns the instance
    already built in this process when one matches, so each is built once.

    Parameters
    ----------
    name : str
        Registry name of the controller (``hmv.registry.REGISTRY``).
    nominal : VehicleModel
        The nominal model the controller is designed on; compared by its JSON dump.
    params : dict
        Keyword parameters of the controller (as for
        :func:`~hmv.registry.make_controller`); compared as the controller's ``Params`` holds
        them, defaults filled in (``{}`` and the defaults written out are the same controller),
        or, when they do not validate on their own, by their sorted JSON dump (non-JSON values
        by ``repr``).

    Returns
    -------
    Controller
        The shared instance (do not mutate it). The cache holds at most
        :data:`_CACHE_SIZE` entries; when it is full, the least recently used one is dropped
        (the instances every stage flies, whose runs :func:`keep_runs` keeps by identity,
        stay).
    """
    key = controller_key(name, nominal, params)
    ctrl = _CONTROLLER_CACHE.get(key)
    if ctrl is None:
        return _keep_controller(key, make_controller(name, nominal, **params))
    _CONTROLLER_CACHE.move_to_end(key)
    return ctrl


def adopt_controller(name: str, nominal: VehicleModel, params: dict, instance):
    """This process's :func:`cached_controller` for (name, nominal, parameters): the one it keeps
    already, else ``instance``, kept from now on.

    A study that builds its controllers before its jobs go to workers forked earlier (the
    report's shared pool) sends each job its instance, so that no worker designs it again.

    Parameters
    ----------
    name : str
        Registry name of the controller.
    nominal : VehicleModel
        The nominal model it was designed on.
    params : dict
        Its keyword parameters.
    instance : Controller
        ``cached_controller(name, nominal, params)`` of the process that sent it (a copy, after
        pickling).

    Returns
    -------
    Controller
        The instance this process flies for that key from now on.
    """
    key = controller_key(name, nominal, params)
    kept = _CONTROLLER_CACHE.get(key)
    if kept is None:
        return _keep_controller(key, instance)
    _CONTROLLER_CACHE.move_to_end(key)
    return kept


def controller_key(name: str, nominal: VehicleModel, params: dict) -> tuple:
    """What :func:`cached_controller` tells controllers by: two calls with equal keys get one
    instance (the same design and law).

    Parameters
    ----------
    name : str
        Registry name of the controller.
    nominal : VehicleModel
        The nominal model it is designed on.
    params : dict
        Its keyword parameters.

    Returns
    -------
    tuple
        Hashable.
    """
    given = json.dumps(params, sort_keys=True, default=repr)
    return (name, nominal.model_dump_json(), _params_key(name, given, params))


#: the parameters' key of each (name, parameters as given) seen in this process
#: (:func:`_params_key`; validating them takes milliseconds, a study asks thousands of times)
_PARAMS_KEYS: dict = {}


def _params_key(name: str, given: str, params: dict) -> tuple:
    """The parameters as the controller holds them: validated by its ``Params``, defaults filled
    in, so that ``{}`` and the defaults written out are one key (one instance, whose kept runs
    :func:`keep_runs` then serves to both); the given values (``given``, their JSON) when they
    do not validate on their own (the construction raises its own error, or prepares them
    first)."""
    key = _PARAMS_KEYS.get((name, given))
    if key is None:
        try:
            held = controller_class(name).Params.model_validate(params)
            key = ("validated", json.dumps(held.model_dump(mode="json"), sort_keys=True))
        except Exception:  # noqa: BLE001  (any value the plain model refuses: keyed as given)
            key = ("given", given)
        if len(_PARAMS_KEYS) >= 4 * _CACHE_SIZE:
            _PARAMS_KEYS.clear()
        _PARAMS_KEYS[name, given] = key
    return key


def _keep_controller(key: tuple, ctrl):
    """Keep ``ctrl`` under ``key``, the least recently used entries dropped to make room."""
    while len(_CONTROLLER_CACHE) >= _CACHE_SIZE:
        _CONTROLLER_CACHE.popitem(last=False)
    _CONTROLLER_CACHE[key] = ctrl
    return ctrl


#: steps of the run that compiles a controller's loop (:func:`compile_loops`)
_COMPILE_STEPS = 20


def _compile_loop(job, scenario) -> str:
    method, params = job
    short = scenario.replace(duration_s=_COMPILE_STEPS * scenario.dt_s)
    simulate_quietly(short, cached_controller(method, scenario.vehicle, params))
    return method


class LoopCompilation:
    """Each controller's simulation loop compiled into the disk cache, in worker processes, while
    this process goes on.

    Each distinct loop (:func:`nonlinear.simulator.loop_key`: controllers that fly the same
    compiled law share one) is compiled by one job, a :data:`_COMPILE_STEPS`-step run of the
    first controller that flies it, in a worker process, which compiles the loop (or loads it,
    when it is cached already) and saves it; this process then loads the loops from the cache
    instead of compiling them one after the other.

    With more than one worker, every job starts at once, on a pool of at most ``workers``
    processes forked now: the loops of ``built_by_workers`` (long designs, such as ``lpv_of``'s)
    first, then those of ``jobs`` in their order. Each worker builds the controller it flies; a
    design that this process makes too is made once, the other process reading it from the design
    cache (:mod:`lpv.cache` lets one process design a key while the others wait; with the cache
    off, each process designs its own). So the compiling runs while this process builds its own
    controllers, and no more processes compile than there are workers. :meth:`finish` then
    builds every controller of ``jobs`` here (:func:`cached_controller`), so that any process
    forked from this one later (the report's shared pool) inherits it instead of building it
    again, and waits for every job. Leaving the block without :meth:`finish` (an error here) stops
    the workers at once.

    Parameters
    ----------
    scenario : Scenario
        The scenario whose vehicle the controllers are designed on.
    jobs : list of tuple of (str, dict)
        ``(method, params)`` of each controller built here.
    workers : int, optional
        Processes (default 1: every job here, one after the other, in :meth:`finish`).
    built_by_workers : list of tuple of (str, dict), optional
        More ``(method, params)`` whose loops are compiled, each controller built only in the
        worker that compiles its loop. A loop that one of ``jobs`` flies is not compiled again for
        them.
    """

    def __init__(self, scenario, jobs: list, workers: int | None = None, *, built_by_workers=()):
        self._scenario = scenario
        self._jobs = list(jobs)
        self._workers = 1 if workers is None else worker_count(workers)
        loops: dict = {}  # loop key -> the first (method, params) that flies it
        for method, params in self._jobs:
            loops.setdefault(loop_key(controller_class(method)), (method, params))
        self._here = list(loops.values())
        early = {}
        for method, params in built_by_workers:
            key = loop_key(controller_class(method))
            if key not in loops:
                early.setdefault(key, (method, params))
        self._early = list(early.values())
        self._pool = None
        self._started = []
        every_loop = self._early + self._here
        if self._workers > 1 and every_loop:
            self._pool = forked_workers(min(self._workers, len(every_loop)))
            compile_one = partial(_compile_loop, scenario=scenario)
            self._started = [self._pool.apply_async(compile_one, (job,)) for job in every_loop]

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._stop()
        return False

    def _stop(self) -> None:
        """End the workers (a running job with them) and reap them, so that their CPU time is
        this process's children's."""
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None

    def finish(self) -> None:
        """Build the controllers of ``jobs`` here, and wait for every loop to be compiled (with
        one worker: compile them here, one after the other)."""
        for method, params in self._jobs:
            cached_controller(method, self._scenario.vehicle, params)
        if not self._started:  # one worker: nothing was started
            for job in self._here + self._early:
                _compile_loop(job, self._scenario)
        for started in self._started:
            started.get()
        self._stop()


def compile_loops(
    scenario, jobs: list, workers: int | None = None, *, built_by_workers: list = ()
) -> None:
    """Compile each controller's simulation loop into the disk cache, the loops in parallel.

    :class:`LoopCompilation` started and finished at once.

    Parameters
    ----------
    scenario : Scenario
        The scenario whose vehicle the controllers are designed on.
    jobs : list of tuple of (str, dict)
        ``(method, params)`` of each controller, built here.
    workers : int, optional
        Processes (default 1: here, one after the other).
    built_by_workers : list of tuple of (str, dict), optional
        More ``(method, params)`` whose loops are compiled, each controller built only in the
        worker that compiles its loop: a long design that this process need not wait for, which
        the design cache stores for the processes that fly it later. A loop that one of ``jobs``
        flies is not compiled again for them.
    """
    with LoopCompilation(scenario, jobs, workers, built_by_workers=built_by_workers) as compiling:
        compiling.finish()


def method_runs(
    scenario, methods, params: dict, progress=None, *, keep: bool = False
) -> tuple[dict, dict]:
    """``scenario`` flown by each method in turn (the report's paper runs): results and failures.

    Parameters
    ----------
    scenario : Scenario
        The scenario flown; each controller is designed on its vehicle.
    methods : sequence of str
        Registered controllers, run in this order.
    params : dict
        ``{method: parameters}``; a method without an entry runs with its defaults.
    progress : callable, optional
        Called with ``"paper run <method>"`` after each run.
    keep : bool
        Keep the runs for reuse by later identical runs (:func:`keep_runs`).

    Returns
    -------
    results : dict
        ``{method: SimResult}`` of the runs that completed (logged at every step).
    failures : dict
        ``{method: divergence message}`` of the runs that diverged.

    Raises
    ------
    ConfigError
        When a method's parameters are invalid (:func:`cached_controller`).
    """
    results, failures, controllers, outcomes = {}, {}, {}, {}
    for method in methods:
        controllers[method] = cached_controller(method, scenario.vehicle, params.get(method) or {})
        outcomes[method] = outcome = simulate_quietly(scenario, controllers[method])
        if outcome.ok:
            results[method] = outcome.result
        else:
            failures[method] = outcome.message
        if progress is not None:
            progress(f"paper run {method}")
    if keep:
        keep_runs(scenario, controllers, outcomes)
    return results, failures
