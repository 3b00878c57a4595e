"""The study: its definition, validated when it is made, and where it is saved.

:func:`make_study` builds a :class:`Study` and runs every check that needs no simulation (each
parameter alone at the ends of its law's support or at each grid value); :func:`check_runs`
builds every run's scenario before any run starts; :func:`run_values` gives a run's parameter
values from its own random stream (:mod:`analysis.study`, "Runs and random streams").
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import itertools
import json
import math
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from analysis.distributions import Distribution, parse_distribution, parse_grid
from analysis.study.parameters import declared_bounds, parse_target, scenario_for
from hmv.registry import REGISTRY, make_controller
from nonlinear.scenario import Scenario, build_scenario
from safeio.description import validation_error
from safeio.errors import ConfigError, unknown_name
from safeio.files import read_regular_text


@dataclass(frozen=True, eq=False)
class Study:
    """A robustness study (build it with :func:`make_study`, which validates it).

    Attributes
    ----------
    base : Scenario
        The scenario every run starts from; its vehicle is the nominal model.
    controllers : tuple of str
        Registry names, one table row per run and controller.
    distributions : dict of str to Distribution
        Uncertain parameters, drawn per replicate.
    grid : dict of str to tuple of float
        Swept parameters; the runs cover their Cartesian product.
    runs : int
        Replicates per grid point (Monte Carlo runs when there is no grid).
    seed : int
        Root of every random stream (``SeedSequence(seed)``).
    controller_params : dict of str to dict
        Fixed keyword parameters per controller.
    metrics : tuple of str
        Shell-style patterns of the flattened metric names to keep (``"*"``: all).
    log_every : int
        Logging decimation of each run (module docstring, "Sparse logging").
    steady_window_s : float
        Window of the steady accuracy [s].
    name : str
        Label of the study.
    """

    base: Scenario
    controllers: tuple[str, ...]
    distributions: dict = field(default_factory=dict)
    grid: dict = field(default_factory=dict)
    runs: int = 1
    seed: int = 0
    controller_params: dict = field(default_factory=dict)
    metrics: tuple[str, ...] = ("*",)
    log_every: int = 1
    steady_window_s: float = 5.0
    name: str = "study"

    # --- derived -----------------------------------------------------------------
    @property
    def parameters(self) -> tuple[str, ...]:
        """Study parameter names: the grid's, then the distributions'."""
        return (*self.grid, *self.distributions)

    @property
    def grid_points(self) -> list[dict]:
        """Every grid point as ``{name: value}`` (one empty point without a grid)."""
        return [dict(zip(self.grid, values)) for values in itertools.product(*self.grid.values())]

    @property
    def n_runs(self) -> int:
        """Total number of runs (grid points times replicates)."""
        return math.prod(len(v) for v in self.grid.values()) * self.runs

    def to_dict(self) -> dict:
        """JSON-ready description (``study.json`` of an output folder)."""
        return {
            "name": self.name,
            "base": self.base.model_dump(mode="json"),
            "controllers": list(self.controllers),
            "distributions": {k: str(v) for k, v in self.distributions.items()},
            "grid": {k: list(v) for k, v in self.grid.items()},
            "runs": self.runs,
            "seed": self.seed,
            "controller_params": self.controller_params,
            "metrics": list(self.metrics),
            "log_every": self.log_every,
            "steady_window_s": self.steady_window_s,
        }

    @classmethod
    def from_dict(cls, data: dict) -> Study:
        """The study of :meth:`to_dict` (validated again).

        Raises
        ------
        ConfigError
            A bad field, named ``study.base.<field>`` for the base scenario.
        """
        data = dict(data)
        try:
            base = Scenario.model_validate(data.pop("base"))
        except ValidationError as exc:
            raise validation_error(exc, "study.base", Scenario) from None
        return make_study(base, **data)

    @property
    def digest(self) -> str:
        """Hash of :meth:`to_dict`: two studies with the same digest give the same table."""
        text = json.dumps(self.to_dict(), sort_keys=True, default=repr)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


#: most runs of one study (grid points x replicates): about 15 hours of PT-ADP runs on 2 cores, and
#: the same number of scenarios built by the pre-check before the first run
MAX_RUNS = 1_000_000
#: the packages whose code determines a row (the command line and the report do not)
_ROW_PACKAGES = ("safeio", "nonlinear", "lpv", "hmv", "analysis")


@functools.cache
def code_identity() -> dict:
    """The code a study's rows come from: the package version and a digest of its sources.

    Returns
    -------
    dict
        ``{"version": "0.1.0", "sources": "<16 hex digits>"}``; the digest covers every
        ``.py`` file of the packages a run executes, so that a changed default (a controller
        gain, a model constant) makes a saved folder's rows another code's.
    """
    root = Path(__file__).resolve().parent.parent
    digest = hashlib.sha256()
    for package in _ROW_PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            digest.update(str(path.relative_to(root)).encode())
            digest.update(path.read_bytes())
    try:
        version = importlib.metadata.version("hmv-workbench")
    except importlib.metadata.PackageNotFoundError:  # run from a source tree that is not installed
        version = "not installed"
    return {"version": version, "sources": digest.hexdigest()[:16]}


def make_study(
    base="paper",
    controllers=("pd",),
    *,
    distributions=None,
    grid=None,
    runs: int = 1,
    seed: int | None = None,
    controller_params=None,
    metrics=("*",),
    log_every: int = 1,
    steady_window_s: float | None = None,
    name: str | None = None,
) -> Study:
    """Build and validate a study; every check that needs no run happens here.

    Parameters
    ----------
    base : str or Scenario
        A named scenario (:data:`nonlinear.scenario.SCENARIOS`) or a Scenario.
    controllers : sequence of str
        Registry names.
    distributions : dict of str to (str or float or Distribution), optional
        Uncertain parameters (module docstring) and their laws.
    grid : dict of str to (str or sequence of float), optional
        Swept parameters and their values (``"LO:HI:N"`` or a list).
    runs : int
        Replicates per grid point, >= 1.
    seed : int, optional
        Root seed, >= 0; a fresh one (recorded) when omitted.
    controller_params : dict of str to dict, optional
        Fixed parameters per controller (``{"ptadp": {"T_c": 1.5}}``).
    metrics : sequence of str
        Patterns of flattened metric names to keep.
    log_every : int
        Logging decimation, >= 1.
    steady_window_s : float, optional
        Steady-accuracy window [s], at most the scenario's duration; default
        ``min(5 s, duration)``.
    name : str, optional
        Label; default the base scenario's name.

    Returns
    -------
    Study
        The validated study, not yet run.

    Raises
    ------
    ConfigError
        Naming the offending parameter: an unknown name, a bad law or grid, a
        law whose support leaves the parameter's valid range (negative
        inertia, ...), a parameter both swept and drawn, unknown controllers
        or controller parameters.
    """
    base = build_scenario(base) if isinstance(base, str) else base
    if not isinstance(base, Scenario):
        raise ConfigError("base", "must be a scenario name or a Scenario", type(base).__name__)
    if isinstance(controllers, str):
        controllers = tuple(c.strip() for c in controllers.split(",") if c.strip())
    if not isinstance(controllers, (list, tuple)) or not all(
        isinstance(c, str) for c in controllers
    ):
        raise ConfigError(
            "controllers",
            "must be a list of controller names (or one comma-separated string)",
            controllers,
        )
    controllers = tuple(controllers)
    if not controllers:
        raise ConfigError("controllers", "must name at least one controller")
    for c in controllers:
        if c not in REGISTRY:
            raise unknown_name("controllers", c, REGISTRY)
    if len(set(controllers)) != len(controllers):
        raise ConfigError("controllers", "must not repeat a controller", list(controllers))
    if (
        not isinstance(runs, (int, np.integer))
        or isinstance(runs, bool)
        or not 1 <= runs <= MAX_RUNS
    ):
        raise ConfigError("runs", f"must be an integer in [1, {MAX_RUNS}]", runs)
    if seed is None:
        seed = int(np.random.SeedSequence().entropy)
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
        raise ConfigError("seed", "must be an integer >= 0", seed)
    steps = round(base.duration_s / base.dt_s)
    if (
        not isinstance(log_every, (int, np.integer))
        or isinstance(log_every, bool)
        or not 1 <= log_every <= steps
    ):
        raise ConfigError(
            "log_every", f"must be an integer in [1, {steps}] (the run's steps)", log_every
        )
    window = min(5.0, base.duration_s) if steady_window_s is None else float(steady_window_s)
    if not (0.0 < window <= base.duration_s):
        raise ConfigError(
            "steady_window_s", f"must be in (0, duration_s = {base.duration_s:g} s]", window
        )
    if isinstance(metrics, str):
        metrics = (metrics,)
    if not isinstance(metrics, (list, tuple)):
        raise ConfigError("metrics", "must be a list of metric name patterns", metrics)
    metrics = tuple(metrics)
    if not metrics or not all(isinstance(m, str) and m for m in metrics):
        raise ConfigError(
            "metrics", "must be a non-empty list of metric name patterns", list(metrics)
        )
    for option, value in (
        ("distributions", distributions),
        ("grid", grid),
        ("controller_params", controller_params),
    ):
        if value is not None and not isinstance(value, dict):
            raise ConfigError(option, "must be a table (dict) keyed by parameter name", value)
    params = {}
    for key, value in (controller_params or {}).items():
        if key not in REGISTRY:
            raise unknown_name("controller_params", key, REGISTRY)
        if not isinstance(value, dict):
            raise ConfigError(f"controller_params.{key}", "must be a dict of parameters", value)
        params[key] = dict(value)
    laws = {
        k: v if isinstance(v, Distribution) else parse_distribution(k, v)
        for k, v in (distributions or {}).items()
    }
    values = {k: parse_grid(k, v) for k, v in (grid or {}).items()}
    total = math.prod(len(v) for v in values.values()) * int(runs)
    if total > MAX_RUNS:
        sizes = " x ".join([*(str(len(v)) for v in values.values()), str(runs)])
        raise ConfigError(
            "runs", f"the study would have {sizes} = {total} runs; at most {MAX_RUNS}"
        )
    both = set(laws) & set(values)
    if both:
        name0 = min(both)
        raise ConfigError(name0, "is both swept (grid) and drawn (distribution); choose one")
    study = Study(
        base=base,
        controllers=controllers,
        distributions=laws,
        grid=values,
        runs=int(runs),
        seed=int(seed),
        controller_params=params,
        metrics=metrics,
        log_every=int(log_every),
        steady_window_s=window,
        name=name or base.name,
    )
    _check_parameters(study)
    return study


def _check_parameters(study: Study) -> None:
    """Each parameter alone, at the ends of its law's support (or at each grid value),
    must give a valid scenario or controller."""
    for name in study.parameters:
        target = parse_target(name)
        if target.section == "controller" and target.controller not in study.controllers:
            raise ConfigError(
                name,
                f"controller {target.controller!r} is not in the study's controllers "
                f"{list(study.controllers)}",
            )
        if name in study.grid:
            values = study.grid[name]
        else:
            law = study.distributions[name]
            lo, hi = law.support
            if not (math.isfinite(lo) and math.isfinite(hi)):
                bounds = declared_bounds(target)
                if bounds:
                    raise ConfigError(
                        name,
                        f"{law} is unbounded but the parameter must be {bounds}: "
                        f"truncate it (normal:MEAN:STD:LO:HI)",
                    )
                values = [v for v in (lo, hi) if math.isfinite(v)]
            else:
                values = [lo, hi]
        for value in values:
            try:
                if target.section == "controller":
                    kwargs = {
                        **study.controller_params.get(target.controller, {}),
                        target.field: value,
                    }
                    make_controller(target.controller, study.base.vehicle, **kwargs)
                else:
                    scenario_for(study.base, {name: value})
            except ConfigError as exc:
                what = (
                    "grid value" if name in study.grid else f"{study.distributions[name]} reaches"
                )
                raise ConfigError(
                    name, f"{what} {value!r} is outside the valid range: {exc}"
                ) from None


def run_values(study: Study, run: int) -> dict:
    """The parameter values of run ``run``: its grid point's and its replicate's draws.

    Parameters
    ----------
    study : Study
        The study.
    run : int
        Run index, from 0.

    Returns
    -------
    dict
        Parameter values by name.
    """
    if not 0 <= run < study.n_runs:
        raise ConfigError("run", f"must be in [0, {study.n_runs - 1}]", run)
    values = dict(study.grid_points[run // study.runs])
    replicate = run % study.runs
    for name, law in study.distributions.items():
        stream = np.random.SeedSequence(
            study.seed, spawn_key=(replicate, zlib.crc32(name.encode()))
        )
        values[name] = law.sample(np.random.default_rng(stream))
    return values


#: the runs :func:`check_runs` built and kept in this process: (study digest, run) ->
#: (scenario, nominal model, values) (:func:`built_run`)
_BUILT: dict = {}
#: most runs kept, about 13 kB each (every run of a 1000-run study)
MAX_BUILT_RUNS = 2048


def check_runs(study: Study, *, keep: bool = False) -> None:
    """Build every run's scenario (jointly drawn parameters included) before any run starts.

    Parameters
    ----------
    study : Study
        The study.
    keep : bool
        Keep the first :data:`MAX_BUILT_RUNS` runs' scenarios, nominal models and values in this
        process (:func:`built_run`), in place of those kept before, so that the rows computed
        here, or in processes forked from here afterwards, take them instead of drawing,
        building and validating them again.
    """
    forget_built_runs()
    token = study.digest if keep else None
    for run in range(study.n_runs):
        values = run_values(study, run)
        try:
            scenario, nominal = scenario_for(study.base, values)
        except ConfigError as exc:
            forget_built_runs()
            shown = ", ".join(f"{k} = {v:.6g}" for k, v in values.items())
            raise ConfigError(
                f"run {run}", f"its parameters ({shown}) give an invalid scenario: {exc}"
            ) from None
        if token is not None and run < MAX_BUILT_RUNS:
            _BUILT[token, run] = (scenario, nominal, values)


def built_runs_token(study: Study) -> str | None:
    """The key of ``study``'s runs kept by ``check_runs(study, keep=True)``; None when this
    process keeps none (then :func:`built_run` finds nothing).

    Parameters
    ----------
    study : Study
        The study (its :attr:`Study.digest`: a copy sent to a worker finds the same runs).

    Returns
    -------
    str or None
        The key for :func:`built_run`.
    """
    return study.digest if _BUILT else None


def built_run(token: str | None, run: int):
    """Run ``run``'s scenario, nominal model and values (a copy of the dict) as
    :func:`check_runs` built them, or None when they are not kept.

    Parameters
    ----------
    token : str or None
        :func:`built_runs_token` of the study.
    run : int
        Run index, from 0.

    Returns
    -------
    tuple of (Scenario, VehicleModel, dict) or None
        What ``scenario_for(study.base, run_values(study, run))`` gives, and the values.
    """
    built = _BUILT.get((token, run)) if token is not None else None
    if built is None:
        return None
    scenario, nominal, values = built
    return scenario, nominal, dict(values)


def forget_built_runs() -> None:
    """Drop the runs kept by :func:`check_runs`."""
    _BUILT.clear()


#: the largest study.json read [bytes]
MAX_STUDY_FILE_BYTES = 16 * 2**20


def load_study(out) -> Study:
    """The study saved in an output folder (``study.json``).

    Parameters
    ----------
    out : path-like
        The study's output folder.

    Returns
    -------
    Study
        The study, validated.
    """
    path = Path(out) / "study.json"
    if not path.exists() and not path.is_symlink():
        raise ConfigError("out", "holds no study.json", str(out))
    text = read_regular_text(path, MAX_STUDY_FILE_BYTES, "out")  # a pipe or a device: one line
    try:
        return Study.from_dict(json.loads(text)["study"])
    except (json.JSONDecodeError, KeyError, TypeError, RecursionError):
        raise ConfigError(
            "out", "study.json is not a study written by run_study", str(path)
        ) from None
