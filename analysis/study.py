"""Robustness studies: seeded Monte Carlo and parameter sweeps of the closed loop.

A :class:`Study` is a base scenario, uncertain parameters with probability
laws (:mod:`analysis.distributions`), a grid of parameter values, a list of
controllers and the metrics to keep. :func:`run_study` runs it on a backend
(:mod:`analysis.backends`: serial, local processes or a Dask cluster) and
returns a table with one row per run and controller; :func:`replay` re-runs
any single run alone and gives the same rows.

Parameters (study parameter names)
----------------------------------
``mismatch.<field>``
    A factor of :class:`nonlinear.vehicle.Mismatch` (``inertia``,
    ``Cm_alpha``, ``effectiveness``, ``Cl_beta`` ... ``Cn_r``): the plant
    differs from the controllers' nominal model.
``plant.<field>[i]``
    A :class:`~nonlinear.vehicle.VehicleModel` field of the plant only
    (``plant.d_amplitude[1]``, ``plant.d_phase[0]``, ``plant.K_us``); the
    controllers keep the base scenario's vehicle as their nominal model.
``vehicle.<field>[i]``
    A vehicle field of both the nominal model and the plant.
``reference.<field>[i]``
    A command field of :class:`~nonlinear.reference.Reference` (sweep profile
    ``reference.sweep_end_deg``, ``reference.sweep_duration_s`` ...).
``guards.<field>``
    A numeric guard limit of :class:`~nonlinear.scenario.Guards`.
``initial_error_deg[i]``
    The initial attitude error ``Omega_i(0) - Omega_c,i(0)`` [deg]: sets the
    initial attitude from the run's command.
``<scenario field>[i]``
    Any other :class:`~nonlinear.scenario.Scenario` field
    (``initial_attitude_deg[0]``, ``initial_rates_deg_s[2]``,
    ``initial_sweep_deg``).
``<controller>.<param>``
    A keyword parameter of a registered controller (``ptadp.T_c``); only
    that controller's rows change.

``[i]`` (0, 1, 2 = roll/x, pitch/y, yaw/z) is required for tuple fields.

Runs and random streams
-----------------------
The runs are the grid points (Cartesian product of the grid values, in the
order given) times ``runs`` replicates: run ``i`` is grid point
``i // runs``, replicate ``r = i % runs``. Replicate ``r`` draws parameter
``name`` from ``default_rng(SeedSequence(seed, spawn_key=(r, crc32(name))))``,
a child of ``SeedSequence(seed).spawn(runs)[r]``: every run has its own
independent stream, recorded in its row (``seed``, ``spawn_key``), so any run
can be replayed alone; all controllers of a run, and all grid points of a
replicate, see the same plant (common random numbers), and adding a
parameter leaves the others' draws unchanged.

Table
-----
Columns: ``run``, ``grid_point``, ``replicate``, ``controller``, ``status``
(``"ok"`` or ``"diverged"``), ``message`` (the divergence, else empty),
``diverged_at_s`` (NaN when ok), ``seed``, ``spawn_key``, one ``param.<name>``
column per study parameter, the time each physical-limit guard of the
scenario (:class:`nonlinear.scenario.Guards`) was crossed, ``guard.alpha_s``,
``guard.rates_s``, ``guard.attitude_s`` [s] (0 when never; the runs' guard
warnings are recorded there instead of being printed), then the kept metrics of
:func:`analysis.metrics.method_metrics` flattened with dots
(``roll.settling_time_s.0.1``, ``pitch.peak_moment_Nm``,
``saturation_fraction``, ``ptadp.peak_M_RL_Nm``): a settling time never
reached is ``inf``, a metric a row does not have (diverged run, or a metric
of another controller) is NaN.

Sparse logging
--------------
Metrics are computed from the run's log; ``log_every = 1`` (default) logs
every step and gives exactly the single-run metrics of the report. A larger
``log_every`` is faster; :data:`SPARSE_LOGGING_TOLERANCE` states how far
each metric then moves (checked by the tests): settling times, accuracy and
integrals stay close, but peaks and chattering of a non-smooth moment are
under-estimated (a sample misses the peak; total variation only drops when
samples are skipped).
"""

from __future__ import annotations

import fnmatch
import hashlib
import itertools
import json
import math
import re
import sys
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from pydantic import ValidationError

from analysis.distributions import Distribution, parse_distribution, parse_grid
from hmv.registry import REGISTRY, make_controller
from analysis.runs import cached_controller, simulate_quietly
from nonlinear.layout import CHANNELS
from nonlinear.reference import Reference
from nonlinear.scenario import Guards, Scenario
from nonlinear.simulator import GUARD_NAMES
from nonlinear.scenario import build_scenario
from nonlinear.vehicle import Mismatch, VehicleModel
from safeio.description import validation_error
from safeio.errors import ConfigError, unknown_name

#: Columns every table starts with, and their dtypes.
FIXED_COLUMNS = {"run": "int64", "grid_point": "int64", "replicate": "int64", "controller": "str",
                 "status": "str", "message": "str", "diverged_at_s": "float64", "seed": "str",
                 "spawn_key": "str"}
#: Time outside each guard's limit [s], by guard name.
GUARD_COLUMNS = {name: f"guard.{name}_s" for name in GUARD_NAMES}
#: The default uncertainty of ``study montecarlo`` (no ``--dist``): the plant spread
#: around the nominal model (mismatch factors), disturbances from zero to twice
#: MODEL.md's amplitudes with random phases, initial errors up to 5 deg, and the
#: sweep manoeuvre's end and duration around the paper's 20 deg over 10 s.
DEFAULT_UNCERTAINTY = {
    "mismatch.inertia": "uniform:0.9:1.2",
    "mismatch.Cm_alpha": "uniform:0.8:1.4",
    "mismatch.effectiveness": "uniform:0.8:1.0",
    **{f"mismatch.{c}": "uniform:0.8:1.2" for c in ("Cl_beta", "Cl_p", "Cl_r", "Cm_q", "Cn_beta", "Cn_p", "Cn_r")},
    **{f"plant.d_amplitude[{i}]": f"uniform:0:{2 * a:g}" for i, a in enumerate((10.0, 20.0, 15.0))},
    **{f"plant.d_phase[{i}]": f"uniform:0:{2 * math.pi!r}" for i in range(3)},
    **{f"initial_error_deg[{i}]": "uniform:-5:5" for i in range(3)},
    "reference.sweep_end_deg": "uniform:15:25",
    "reference.sweep_duration_s": "uniform:5:15",
}
#: How far metrics with ``log_every = 10`` may be from ``log_every = 1`` (dt = 1 ms), by
#: metric family: settling times [s, absolute]; steady accuracy, the integrals (RMS,
#: effort, energy) and the PT-ADP peaks [relative]; peak moment and chattering
#: [relative, below the full log's value only]; saturation fraction [absolute].
#: Measured on 12 paper-scenario Monte Carlo runs of pd, esoft, ptadp, lpv_ref9 and lqr:
#: at most 0.042 s (ptadp's t_s(0.01 deg), its error hovering at the band; t_s(0.1 deg)
#: 3e-4 s), 0.006, 0.005, 0.031, 0.16 (ptadp's chattering) and 2e-4.
SPARSE_LOGGING_TOLERANCE = {"settling_time_s": 0.05, "steady_accuracy_deg": 0.01, "integrals": 0.01,
                            "ptadp": 0.05, "peak_moment_Nm": 0.05, "chattering_Nm_per_s": 0.2,
                            "saturation_fraction": 0.005}

_PATH = re.compile(r"^(?P<path>[A-Za-z_][A-Za-z0-9_.]*?)(?:\[(?P<index>\d+)\])?$")
#: Nested models of a scenario a parameter can address (``plant`` and ``vehicle``: module docstring).
_SCENARIO_SECTIONS = {"mismatch": Mismatch, "reference": Reference, "guards": Guards, "plant": VehicleModel,
                      "vehicle": VehicleModel}


# --- parameters ------------------------------------------------------------------------
@dataclass(frozen=True)
class Target:
    """Where a study parameter goes.

    Attributes
    ----------
    section : str
        ``"mismatch"``, ``"plant"``, ``"vehicle"``, ``"reference"``,
        ``"scenario"``, ``"initial_error"`` or ``"controller"``.
    field : str
        Field (or controller parameter) name.
    index : int or None
        Component of a tuple field.
    controller : str or None
        Registry name, for a controller parameter.
    """

    section: str
    field: str
    index: int | None = None
    controller: str | None = None


def parse_target(name: str) -> Target:
    """Resolve a study parameter name (module docstring) to its :class:`Target`."""
    match = _PATH.match(name) if isinstance(name, str) else None
    if match is None:
        raise ConfigError(name, "is not a parameter name such as 'mismatch.inertia' or 'plant.d_amplitude[1]'")
    path, index = match["path"], match["index"]
    index = None if index is None else int(index)
    head, _, rest = path.partition(".")
    if head in REGISTRY:
        if not rest or "." in rest or index is not None:
            raise ConfigError(name, f"a controller parameter is '{head}.<param>'")
        return Target("controller", rest, None, head)
    if head == "initial_error_deg" and not rest:
        return _checked_index(name, Target("initial_error", head, index), 3)
    if head in _SCENARIO_SECTIONS:
        model = _SCENARIO_SECTIONS[head]
        if not rest or "." in rest:
            raise ConfigError(name, f"must be '{head}.<field>' with a field of {model.__name__}")
        if rest not in model.model_fields or rest == "mismatch":
            raise unknown_name(f"{head} field", rest, set(model.model_fields) - {"mismatch"})
        return _checked_index(name, Target(head, rest, index), _length(model, rest))
    if rest or head not in Scenario.model_fields or head in ("name", *_SCENARIO_SECTIONS):
        known = [*(f"{s}.<field>" for s in _SCENARIO_SECTIONS), "initial_error_deg[i]", "<controller>.<param>",
                 *(f for f in Scenario.model_fields if f not in ("name", *_SCENARIO_SECTIONS))]
        raise unknown_name("study parameter", name, known)
    return _checked_index(name, Target("scenario", head, index), _length(Scenario, head))


def _length(model, name: str) -> int | None:
    """Length of a fixed-length tuple field, None for a scalar one."""
    default = model.model_fields[name].get_default(call_default_factory=True)
    return len(default) if isinstance(default, tuple) else None


def _checked_index(name: str, target: Target, length: int | None) -> Target:
    if length is None and target.index is not None:
        raise ConfigError(name, f"{target.field} is a scalar: no [index]")
    if length is not None and (target.index is None or target.index >= length):
        raise ConfigError(name, f"{target.field} has {length} components: give one as [0]..[{length - 1}]")
    return target


def _assign(data: dict, key: str, index: int | None, value: float) -> None:
    if isinstance(data.get(key), bool):   # a switch drawn as 0/1 (bernoulli)
        value = bool(value != 0.0)
    if index is None:
        data[key] = value
    else:
        items = list(data[key])
        items[index] = value
        data[key] = items


# --- the study ---------------------------------------------------------------------------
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
        return {"name": self.name, "base": self.base.model_dump(mode="json"),
                "controllers": list(self.controllers),
                "distributions": {k: str(v) for k, v in self.distributions.items()},
                "grid": {k: list(v) for k, v in self.grid.items()}, "runs": self.runs, "seed": self.seed,
                "controller_params": self.controller_params, "metrics": list(self.metrics),
                "log_every": self.log_every, "steady_window_s": self.steady_window_s}

    @classmethod
    def from_dict(cls, data: dict) -> "Study":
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


def make_study(base="paper", controllers=("pd",), *, distributions=None, grid=None, runs: int = 1,
               seed: int | None = None, controller_params=None, metrics=("*",), log_every: int = 1,
               steady_window_s: float | None = None, name: str | None = None) -> Study:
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
    controllers = tuple(controllers)
    if not controllers:
        raise ConfigError("controllers", "must name at least one controller")
    for c in controllers:
        if c not in REGISTRY:
            raise unknown_name("controllers", c, REGISTRY)
    if len(set(controllers)) != len(controllers):
        raise ConfigError("controllers", "must not repeat a controller", list(controllers))
    if not isinstance(runs, (int, np.integer)) or isinstance(runs, bool) or runs < 1:
        raise ConfigError("runs", "must be an integer >= 1", runs)
    if seed is None:
        seed = int(np.random.SeedSequence().entropy)
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
        raise ConfigError("seed", "must be an integer >= 0", seed)
    if not isinstance(log_every, (int, np.integer)) or isinstance(log_every, bool) or log_every < 1:
        raise ConfigError("log_every", "must be an integer >= 1", log_every)
    window = min(5.0, base.duration_s) if steady_window_s is None else float(steady_window_s)
    if not (0.0 < window <= base.duration_s):
        raise ConfigError("steady_window_s", f"must be in (0, duration_s = {base.duration_s:g} s]", window)
    if isinstance(metrics, str):
        metrics = (metrics,)
    metrics = tuple(metrics)
    if not metrics or not all(isinstance(m, str) and m for m in metrics):
        raise ConfigError("metrics", "must be a non-empty list of metric name patterns", list(metrics))
    params = {}
    for key, value in (controller_params or {}).items():
        if key not in REGISTRY:
            raise unknown_name("controller_params", key, REGISTRY)
        if not isinstance(value, dict):
            raise ConfigError(f"controller_params.{key}", "must be a dict of parameters", value)
        params[key] = dict(value)
    laws = {k: v if isinstance(v, Distribution) else parse_distribution(k, v)
            for k, v in (distributions or {}).items()}
    values = {k: parse_grid(k, v) for k, v in (grid or {}).items()}
    both = set(laws) & set(values)
    if both:
        name0 = sorted(both)[0]
        raise ConfigError(name0, "is both swept (grid) and drawn (distribution); choose one")
    study = Study(base=base, controllers=controllers, distributions=laws, grid=values, runs=int(runs),
                  seed=int(seed), controller_params=params, metrics=metrics, log_every=int(log_every),
                  steady_window_s=window, name=name or base.name)
    _check_parameters(study)
    return study


def _check_parameters(study: Study) -> None:
    """Each parameter alone, at the ends of its law's support (or at each grid value),
    must give a valid scenario or controller."""
    for name in study.parameters:
        target = parse_target(name)
        if target.section == "controller" and target.controller not in study.controllers:
            raise ConfigError(name, f"controller {target.controller!r} is not in the study's controllers "
                                    f"{list(study.controllers)}")
        if name in study.grid:
            values = study.grid[name]
        else:
            law = study.distributions[name]
            lo, hi = law.support
            if not (math.isfinite(lo) and math.isfinite(hi)):
                bounds = _declared_bounds(target)
                if bounds:
                    raise ConfigError(name, f"{law} is unbounded but the parameter must be {bounds}: "
                                            f"truncate it (normal:MEAN:STD:LO:HI)")
                values = [v for v in (lo, hi) if math.isfinite(v)]
            else:
                values = [lo, hi]
        for value in values:
            try:
                if target.section == "controller":
                    kwargs = {**study.controller_params.get(target.controller, {}), target.field: value}
                    make_controller(target.controller, study.base.vehicle, **kwargs)
                else:
                    _scenario(study, {name: value})
            except ConfigError as exc:
                what = "grid value" if name in study.grid else f"{study.distributions[name]} reaches"
                raise ConfigError(name, f"{what} {value!r} is outside the valid range: {exc}") from None


def _declared_bounds(target: Target) -> str:
    """The range a field declares (pydantic ``gt``/``ge``/``lt``/``le``), as text; '' if none."""
    if target.section not in _SCENARIO_SECTIONS and target.section != "scenario":
        return ""
    model = _SCENARIO_SECTIONS.get(target.section, Scenario)
    parts = []
    for item in model.model_fields[target.field].metadata:
        for attr, op in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
            if getattr(item, attr, None) is not None:
                parts.append(f"{op} {getattr(item, attr)}")
    return " and ".join(parts)


# --- one run -------------------------------------------------------------------------------
def run_values(study: Study, run: int) -> dict:
    """The parameter values of run ``run``: its grid point's and its replicate's draws."""
    if not 0 <= run < study.n_runs:
        raise ConfigError("run", f"must be in [0, {study.n_runs - 1}]", run)
    values = dict(study.grid_points[run // study.runs])
    replicate = run % study.runs
    for name, law in study.distributions.items():
        stream = np.random.SeedSequence(study.seed, spawn_key=(replicate, zlib.crc32(name.encode())))
        values[name] = law.sample(np.random.default_rng(stream))
    return values


def _scenario(study: Study, values: dict) -> tuple[Scenario, VehicleModel]:
    """The run's scenario (its vehicle is the plant's) and the controllers' nominal model."""
    data = study.base.model_dump()
    by_section = {}
    for name, value in values.items():
        t = parse_target(name)
        by_section.setdefault(t.section, []).append((t, value))
    for section in ("mismatch", "reference", "guards"):
        for t, value in by_section.get(section, []):
            _assign(data[section], t.field, t.index, value)
    for t, value in by_section.get("scenario", []):
        _assign(data, t.field, t.index, value)
    nominal = data["vehicle"]
    for t, value in by_section.get("vehicle", []):
        _assign(nominal, t.field, t.index, value)
    plant = dict(nominal)
    for t, value in by_section.get("plant", []):
        _assign(plant, t.field, t.index, value)
    data["vehicle"] = plant
    if "vehicle" in by_section:
        try:
            nominal_model = VehicleModel.model_validate(nominal)
        except ValidationError as exc:
            raise validation_error(exc, "vehicle", VehicleModel) from None
    else:
        nominal_model = study.base.vehicle
    try:
        if "initial_error" in by_section:
            reference = Reference.model_validate(data["reference"])
            for t, error in by_section["initial_error"]:
                i = t.index
                command0 = reference.attitude_deg[i] + reference.amplitude_deg[i] * math.sin(reference.phase_rad[i])
                _assign(data, "initial_attitude_deg", i, command0 + error)
        return Scenario.model_validate(data), nominal_model
    except ValidationError as exc:
        raise validation_error(exc, "scenario", Scenario) from None


def _controller_kwargs(study: Study, values: dict) -> dict:
    kwargs = {c: dict(study.controller_params.get(c, {})) for c in study.controllers}
    for name, value in values.items():
        t = parse_target(name)
        if t.section == "controller":
            kwargs[t.controller][t.field] = value
    return kwargs


def run_setup(study: Study, run: int):
    """Everything run ``run`` simulates.

    Returns
    -------
    scenario : Scenario
        The run's scenario; its ``plant`` is the true vehicle.
    nominal : VehicleModel
        The controllers' nominal model.
    controller_kwargs : dict of str to dict
        Keyword parameters of each controller.
    values : dict of str to float
        The run's parameter values.
    """
    values = run_values(study, run)
    scenario, nominal = _scenario(study, values)
    return scenario, nominal, _controller_kwargs(study, values), values


def flatten_metrics(metrics: dict) -> dict:
    """:func:`~analysis.metrics.method_metrics` flattened with dots, ``None`` as ``inf``.

    ``{"channels": {"roll": {"settling_time_s": {"0.1": 1.2}}}}`` becomes
    ``{"roll.settling_time_s.0.1": 1.2}`` (the ``channels`` level is dropped).
    """
    flat = {}

    def walk(prefix, node):
        for key, value in node.items():
            name = f"{prefix}{key}" if prefix or key != "channels" else ""
            if isinstance(value, dict):
                walk(f"{name}." if name else "", value)
            else:
                flat[name] = math.inf if value is None else float(value)
    walk("", metrics)
    return flat


def _keep(study: Study, name: str) -> bool:
    return any(fnmatch.fnmatchcase(name, pattern) for pattern in study.metrics)


def _controller(setup, name: str):
    _, nominal, kwargs, _ = setup
    return cached_controller(name, nominal, kwargs[name])


def simulate_run(study: Study, run: int, controller: str, *, log_every: int | None = None):
    """The :class:`~nonlinear.result.SimResult` of one run and controller (to inspect it).

    Raises :class:`~safeio.errors.DivergenceError` when the run diverges.
    """
    from nonlinear.simulator import simulate
    if controller not in study.controllers:
        raise unknown_name("controller", controller, study.controllers)
    setup = run_setup(study, run)
    return simulate(setup[0], _controller(setup, controller), log_every=study.log_every if log_every is None else log_every)


def run_rows(study: Study, runs) -> list[dict]:
    """Table rows of some runs (every controller of each); the unit of work of a backend."""
    from analysis.metrics import method_metrics
    rows = []
    for run in runs:
        setup = run_setup(study, run)
        replicate = run % study.runs
        head = {"run": int(run), "grid_point": int(run // study.runs), "replicate": int(replicate),
                "seed": str(study.seed), "spawn_key": str(replicate),
                **{f"param.{k}": float(v) for k, v in setup[3].items()}}
        for name in study.controllers:
            row = {**head, "controller": name, "status": "ok", "message": "", "diverged_at_s": math.nan}
            outcome = simulate_quietly(setup[0], _controller(setup, name), log_every=study.log_every)
            if not outcome.ok:
                row.update(status=outcome.status, message=outcome.message, diverged_at_s=outcome.diverged_at_s)
            else:
                result = outcome.result
                crossed = result.meta.get("guards", {})
                row.update({column: float(crossed[guard]["duration_s"]) if guard in crossed else 0.0
                            for guard, column in GUARD_COLUMNS.items()})
                flat = flatten_metrics(method_metrics(result, steady_window_s=study.steady_window_s))
                row.update({k: v for k, v in flat.items() if _keep(study, k)})
            rows.append(row)
    return rows


def assemble(study: Study, rows, metric_names=()) -> pd.DataFrame:
    """The table of some rows (lists of dicts or DataFrames): sorted by run and
    controller order, fixed columns first, then the parameters, then
    ``metric_names`` (:func:`warm_up`; so that the columns do not depend on which
    runs diverged) and any other metric, dtypes fixed (module docstring)."""
    frames = [r if isinstance(r, pd.DataFrame) else pd.DataFrame(r) for r in rows]
    frames = [f for f in frames if len(f)]
    columns = [*FIXED_COLUMNS, *(f"param.{p}" for p in study.parameters), *GUARD_COLUMNS.values(),
               *metric_names]
    if not frames:
        return pd.DataFrame({c: pd.Series(dtype=FIXED_COLUMNS.get(c, "float64")) for c in columns})
    table = pd.concat(frames, ignore_index=True)
    table = table.drop_duplicates(subset=["run", "controller"], keep="first")
    order = {c: i for i, c in enumerate(study.controllers)}
    table = table.assign(_order=table["controller"].map(order)).sort_values(["run", "_order"])
    table = table.drop(columns="_order").reset_index(drop=True)
    others = [c for c in table.columns if c not in columns]
    table = table.reindex(columns=[*columns, *others])
    return table.astype({c: FIXED_COLUMNS.get(c, "float64") for c in table.columns})


def replay(study: Study, run: int) -> pd.DataFrame:
    """Re-run run ``run`` alone, in this process: its rows of the study's table."""
    if not isinstance(run, (int, np.integer)) or not 0 <= run < study.n_runs:
        raise ConfigError("run", f"must be an integer in [0, {study.n_runs - 1}]", run)
    return assemble(study, [run_rows(study, [int(run)])], warm_up(study))


# --- running a study -----------------------------------------------------------------------
def warm_up(study: Study) -> list[str]:
    """Compile (or load from the disk cache) each controller's simulation loop in this
    process, on a 20-step run; returns the kept flattened metric names, in
    controller order.

    Done in the parent before fanning out, so that workers load the cache
    instead of each compiling; checks that each controller builds with its
    parameters and that every metric pattern matches a metric.
    """
    from analysis.metrics import method_metrics
    short = study.base.replace(duration_s=20 * study.base.dt_s)
    kwargs = _controller_kwargs(study, run_values(study, 0))
    names = []
    for name in study.controllers:
        ctrl = cached_controller(name, study.base.vehicle, kwargs[name])
        outcome = simulate_quietly(short, ctrl)
        if not outcome.ok:
            continue
        for key in flatten_metrics(method_metrics(outcome.result, steady_window_s=short.duration_s)):
            if key not in names:
                names.append(key)
    for pattern in study.metrics:
        if names and not any(fnmatch.fnmatchcase(n, pattern) for n in names):
            raise ConfigError("metrics", f"pattern {pattern!r} matches no metric; metrics are {names}")
    return [n for n in names if _keep(study, n)]


def check_runs(study: Study) -> None:
    """Build every run's scenario (jointly drawn parameters included) before any run starts."""
    for run in range(study.n_runs):
        values = run_values(study, run)
        try:
            _scenario(study, values)
        except ConfigError as exc:
            shown = ", ".join(f"{k} = {v:.6g}" for k, v in values.items())
            raise ConfigError(f"run {run}", f"its parameters ({shown}) give an invalid scenario: {exc}") from None


def _chunks(runs: list[int], size: int) -> list[list[int]]:
    return [runs[k:k + size] for k in range(0, len(runs), size)]


def run_study(study: Study, backend="processes", workers: int | None = None, out=None, progress=None, *,
              scheduler: str | None = None, chunk_size: int | None = None, force: bool = False,
              on_chunk=None) -> pd.DataFrame:
    """Run a study and return its table (module docstring).

    Parameters
    ----------
    study : Study
    backend : {"serial", "processes", "dask"} or analysis.backends.Backend
        Where runs execute: this process, a local process pool (default), or
        Dask (``scheduler`` address, else a local Dask cluster).
    workers : int, optional
        Worker processes (default: all cores); ignored by ``"serial"`` and by
        an existing Dask scheduler.
    out : path-like, optional
        Output folder. Each finished chunk of runs is written at once as
        ``parts/part-NNNNNN.parquet``; at the end the parts are merged into
        ``results.parquet`` and ``results.csv``. Running the same study into
        the same folder resumes it: finished runs are read back, not re-run.
    progress : bool, optional
        tqdm progress bar; default: only when stderr is a terminal.
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://HOST:PORT``), for ``backend="dask"``.
    chunk_size : int, optional
        Runs per task (and per part file); default keeps about eight tasks per
        worker, at most 16 runs each.
    force : bool
        Replace results in ``out`` from an earlier (possibly different) study;
        they stay in place until this study has finished (an interrupted
        forced run leaves them intact).
    on_chunk : callable, optional
        ``on_chunk(done_runs, total_runs, chunk_runs)`` after each chunk is
        saved (runs finished in total, in the study, in this chunk).

    Returns
    -------
    pandas.DataFrame
        One row per run and controller, sorted by run then controller.

    Raises
    ------
    ConfigError
        A bad backend, ``workers``, ``scheduler`` or ``chunk_size``, ``out``
        holding another study without ``force`` (all checked before the
        warm-up), or invalid runs (checked before any run).
    """
    from analysis import backends
    from analysis.study_store import StudyStore
    # the cheap checks first, so that a bad argument is rejected before the warm-up compiles
    engine = backends.make_backend(backend, workers=workers, scheduler=scheduler)   # starts nothing yet
    if chunk_size is not None and (not isinstance(chunk_size, (int, np.integer)) or isinstance(chunk_size, bool)
                                   or chunk_size < 1):
        raise ConfigError("chunk_size", "must be an integer >= 1", chunk_size)
    if out is not None:
        StudyStore.check(out, study, force=force)
    check_runs(study)
    metric_names = warm_up(study)
    if out is None:
        return assemble(study, _execute(study, engine, [], chunk_size, progress, on_chunk), metric_names)
    store = StudyStore(out, study, force=force)
    try:
        saved = store.read()
        parts = [saved, *_execute(study, engine, set(saved["run"].tolist()), chunk_size, progress, on_chunk,
                                  store.write_part)]
        table = assemble(study, parts, metric_names)
        store.finish(table)
    except BaseException:
        store.abandon()
        raise
    return table


def _execute(study: Study, engine, done, chunk_size, progress, on_chunk, save=None) -> list[pd.DataFrame]:
    """Run the runs not in ``done`` on ``engine``; each finished chunk's rows as a frame,
    passed to ``save`` as it arrives (and, after an interruption, those that finished
    meanwhile)."""
    todo = [r for r in range(study.n_runs) if r not in done]
    if not todo:
        return []
    if chunk_size is None:
        chunk_size = max(1, min(16, math.ceil(len(todo) / (8 * engine.workers))))
    bar = _progress_bar(study, len(todo), progress)
    finished = len(done)
    frames = []

    def keep(rows):
        frame = pd.DataFrame(rows)
        if save is not None:
            save(frame)
        frames.append(frame)
        n = len(rows) // len(study.controllers)
        bar.update(n)
        return n

    try:
        with engine:
            try:
                for rows in engine.map_unordered(run_rows, study, _chunks(todo, int(chunk_size))):
                    n = keep(rows)
                    finished += n
                    if on_chunk is not None:
                        on_chunk(finished, study.n_runs, n)
            except BaseException:
                # interrupted: keep the chunks that finished meanwhile, then stop
                for rows in engine.salvage():
                    keep(rows)
                raise
    finally:
        bar.close()
    return frames


def _progress_bar(study: Study, total: int, progress):
    from tqdm import tqdm
    if progress is None:
        progress = sys.stderr.isatty()
    return tqdm(total=total, unit="run", desc=study.name, disable=not progress, file=sys.stderr)


def load_study(out) -> Study:
    """The study saved in an output folder (``study.json``)."""
    path = Path(out) / "study.json"
    if not path.is_file():
        raise ConfigError("out", "holds no study.json", str(out))
    try:
        return Study.from_dict(json.loads(path.read_text())["study"])
    except (json.JSONDecodeError, KeyError, TypeError):
        raise ConfigError("out", "study.json is not a study written by run_study", str(path)) from None


# --- summaries of a table -------------------------------------------------------------



def worst_channel(table: pd.DataFrame, metric: str) -> pd.Series:
    """Per row, the largest of a per-channel metric over roll, pitch and yaw.

    ``metric`` is the name without the channel (``"settling_time_s.0.1"``,
    ``"peak_moment_Nm"``); NaN for a diverged row, ``inf`` when a channel
    never settled.
    """
    columns = [f"{c}.{metric}" for c in CHANNELS]
    missing = [c for c in columns if c not in table.columns]
    if missing:
        raise ConfigError("metric", f"the table has no columns {missing} (kept metrics: study.metrics)", metric)
    out = np.max(table[columns].to_numpy(dtype=float), axis=1)   # NaN in any channel propagates
    return pd.Series(out, index=table.index, name=f"worst.{metric}")


#: Worst-channel metrics of :func:`summary` (name without channel, label).
SUMMARY_METRICS = {"settling_time_s.0.1": "t_s(0.1 deg) [s]", "steady_accuracy_deg": "steady accuracy [deg]",
                   "peak_moment_Nm": "peak moment [N m]"}


def summary(table: pd.DataFrame, controllers=None) -> pd.DataFrame:
    """Per controller: runs, diverged runs, runs never settled (0.1 deg), and the median
    and 95th percentile of the worst-channel metrics of :data:`SUMMARY_METRICS`
    (over the runs that did not diverge; an unsettled run counts as ``inf``)."""
    controllers = list(dict.fromkeys(table["controller"])) if controllers is None else list(controllers)
    rows = []
    for name in controllers:
        part = table[table["controller"] == name]
        ok = part[part["status"] == "ok"]
        row = {"controller": name, "runs": len(part), "diverged": int((part["status"] == "diverged").sum())}
        for metric in SUMMARY_METRICS:
            if f"roll.{metric}" not in table.columns:
                continue
            values = worst_channel(ok, metric).to_numpy()
            if metric.startswith("settling_time_s"):
                row["never_settled"] = int(np.sum(np.isinf(values)))
            for label, q in (("median", 0.5), ("p95", 0.95)):
                row[f"{label}.{metric}"] = float(np.quantile(values, q, method="inverted_cdf")) if values.size else math.nan
        rows.append(row)
    return pd.DataFrame(rows)
