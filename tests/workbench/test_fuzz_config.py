"""Property-based fuzzing of configuration values (hypothesis).

Scenario fields (top level and nested vehicle, mismatch, reference, guards),
controller parameters and report settings are drawn around and beyond their
declared ranges, with NaN, infinities, extreme magnitudes, wrong types and
wrong lengths. Every draw must either be rejected with a ConfigError (through
the API) or a one-line status-2 error (through the command line), or be
accepted and then run: a short closed-loop run that ends with a result whose
every signal is finite, or with a DivergenceError. Any other exception, and
any NaN in a returned result, fails the property.

The strategies read the bounds from the pydantic models themselves, so a new
field is fuzzed without touching this file.
"""

from __future__ import annotations

import math
import typing
import warnings

import numpy as np
import pytest
import tomli_w
from annotated_types import Ge, Gt, Le, Lt
from hypothesis import HealthCheck, event, given, settings, strategies as st

from hmv.registry import REGISTRY, make_controller, parameter_table
from safeio.description import Description
from nonlinear.reference import Reference
from nonlinear.scenario import Guards, Scenario
from nonlinear.simulator import simulate
from nonlinear.vehicle import Mismatch, VehicleModel
from workbench import cli
from nonlinear.scenario import build_scenario
from safeio.errors import ConfigError, DivergenceError, GuardWarning
from workbench.report.build import load_settings
from workbench.report.settings import ReportSettings

FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                        HealthCheck.function_scoped_fixture])
MAX_STEPS = 40  # runs of accepted draws are cut to this many steps
SPECIAL = [math.nan, math.inf, -math.inf, 0.0, -0.0, -1.0, 1e-300, 5e-324, 1e308, -1e308, 1e30, -1e30]
JUNK = st.one_of(st.booleans(), st.text(max_size=4), st.just([]), st.just({"x": 1}), st.lists(st.integers(), max_size=2))


def bounds(field) -> tuple[float, float]:
    lo, hi = -1e3, 1e3
    for m in field.metadata:
        if isinstance(m, (Ge, Gt)):
            lo = float(m.ge if isinstance(m, Ge) else m.gt)
        if isinstance(m, (Le, Lt)):
            hi = float(m.le if isinstance(m, Le) else m.lt)
    return lo, hi


def number(lo: float, hi: float):
    """Mostly inside [lo, hi]; else on, around and far beyond it, or a special value."""
    span = max(hi - lo, 1.0)
    inside = st.floats(lo, hi)
    return st.one_of(inside, inside, inside, st.sampled_from([lo, hi]), st.floats(lo - span, hi + span),
                     st.sampled_from(SPECIAL), st.integers(int(lo) - 2, int(hi) + 2))


def strategy_for(field):
    """Values for one pydantic field: mostly of its type and range, sometimes anything."""
    annotation = field.annotation
    if annotation is bool:
        return st.one_of(st.booleans(), st.booleans(), JUNK, st.sampled_from([0, 1, 2.5]))
    if typing.get_origin(annotation) is tuple:
        default = field.get_default(call_default_factory=True)
        if str in typing.get_args(annotation):  # names: registered ones, typos, repeats
            names = [*REGISTRY, "pdd", "", "PD"]
            return st.one_of(st.lists(st.sampled_from(names), max_size=4), JUNK)
        scale = max([abs(v) for v in default] + [1.0])
        near = st.floats(-2 * scale, 2 * scale)
        exact = st.lists(near, min_size=len(default), max_size=len(default))
        return st.one_of(exact, exact, exact, st.lists(number(-3 * scale, 3 * scale), min_size=len(default),
                                                       max_size=len(default)),
                         st.lists(near, min_size=0, max_size=5), JUNK)
    if annotation in (float, int):
        return st.one_of(number(*bounds(field)), number(*bounds(field)), JUNK)
    if typing.get_origin(annotation) is typing.Literal:
        return st.one_of(st.sampled_from(typing.get_args(annotation)), JUNK)
    return st.one_of(st.text(max_size=6), JUNK)


@st.composite
def model_changes(draw, model, exclude=()):
    """A dict of 1-3 changed fields of ``model`` (nested models excluded), sometimes an unknown key."""
    names = [n for n, f in model.model_fields.items()
             if n not in exclude and not (isinstance(f.annotation, type) and issubclass(f.annotation, Description))]
    keys = draw(st.lists(st.sampled_from(names), min_size=1, max_size=3, unique=True))
    changes = {k: draw(strategy_for(model.model_fields[k])) for k in keys}
    if draw(st.integers(0, 9)) == 0:
        changes[keys[0] + "x"] = 1.0
    return changes


SECTIONS = {"vehicle": VehicleModel, "mismatch": Mismatch, "reference": Reference, "guards": Guards}


@st.composite
def scenario_changes(draw, exclude=()):
    """Changes for build_scenario: some top-level fields or one nested section."""
    where = draw(st.sampled_from(["scenario", *SECTIONS]))
    if where == "scenario":
        return draw(model_changes(Scenario, exclude=exclude))
    return {where: draw(model_changes(SECTIONS[where], exclude=("mismatch",)))}


def short(scenario: Scenario) -> Scenario:
    steps = min(scenario.n_steps, MAX_STEPS)
    return scenario.replace(duration_s=steps * scenario.dt_s)


def assert_runs_cleanly(scenario, controller):
    """A finite result or a DivergenceError; never another exception, never a NaN."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GuardWarning)
        try:
            result = simulate(scenario, controller)
        except DivergenceError as exc:
            event("diverged")
            assert math.isfinite(exc.time_s) and exc.signal and "\n" not in str(exc)
            assert all(math.isfinite(v) for v in exc.last_state.values())
            return
    event("ran")
    for name in result.names:
        assert np.all(np.isfinite(result[name])), f"{name} is not finite in a returned result"


@pytest.fixture(scope="module")
def pd_controller():
    return make_controller("pd", VehicleModel())


@FUZZ
@given(changes=scenario_changes())
def test_scenario_values_are_rejected_clearly_or_run(changes, pd_controller):
    try:
        scenario = build_scenario("paper", **changes)
    except ConfigError as exc:
        event("rejected")
        assert "\n" not in str(exc) and exc.field.startswith("scenario")
        return
    assert isinstance(scenario, Scenario)
    run = short(scenario)
    nominal = run.vehicle
    controller = pd_controller if nominal == pd_controller.nominal else make_controller("pd", nominal)
    assert_runs_cleanly(run, controller)


def parameter_strategy(default):
    """Values for a controller parameter with this default."""
    if isinstance(default, bool):
        return st.one_of(st.booleans(), JUNK)
    if isinstance(default, str):
        return st.one_of(st.just(default), st.text(max_size=8), JUNK)
    if isinstance(default, (tuple, list)):
        scale = max([abs(v) for v in default] + [1.0])
        item = number(-3 * scale, 3 * scale)
        return st.one_of(st.lists(item, min_size=len(default), max_size=len(default)), item,
                         st.lists(item, max_size=5), JUNK)
    scale = abs(default) if isinstance(default, (int, float)) and default else 1.0
    return st.one_of(number(-3 * scale, 3 * scale), st.lists(number(-scale, scale), max_size=4), JUNK)


@st.composite
def controller_changes(draw, name: str):
    """1-3 keyword parameters of controller ``name`` drawn around their defaults."""
    defaults = {k: row.default for k, row in parameter_table(name).items()}
    keys = draw(st.lists(st.sampled_from(sorted(defaults)), min_size=1, max_size=3, unique=True))
    return {k: draw(parameter_strategy(defaults[k])) for k in keys}


@pytest.fixture(scope="module")
def run_scenario():
    return build_scenario("paper", duration_s=MAX_STEPS * 1e-3)


@pytest.mark.parametrize("name", ["pd", "esoft", "ptadp"])
def test_controller_parameters_are_rejected_clearly_or_run(name, run_scenario):
    @FUZZ
    @given(params=controller_changes(name))
    def check(params):
        try:
            controller = make_controller(name, run_scenario.vehicle, **params)
        except ConfigError as exc:
            event("rejected")
            assert "\n" not in str(exc) and exc.field.startswith(name), str(exc)
            return
        assert_runs_cleanly(run_scenario, controller)

    check()


@FUZZ
@given(changes=model_changes(ReportSettings))
def test_report_settings_are_rejected_clearly_or_accepted(changes):
    try:
        settings_ = load_settings({"report": changes}, quick=False)
    except ConfigError as exc:
        event("rejected")
        assert "\n" not in str(exc) and exc.field.startswith("report")
        return
    event("accepted")
    assert isinstance(settings_, ReportSettings)
    # what was accepted is what the report runs: finite numbers, known methods
    for key, value in changes.items():
        got = getattr(settings_, key)
        assert got == (tuple(value) if isinstance(value, list) else value)


def toml_safe(value):
    """TOML cannot hold None or mixed-type arrays in every writer: leave such draws out."""
    try:
        tomli_w.dumps({"v": value})
    except (TypeError, ValueError):
        return False
    return True


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(changes=scenario_changes(exclude=("duration_s", "dt_s")))
def test_config_files_exit_0_or_2_with_one_line(changes, tmp_path_factory, capsys):
    table = {"duration_s": 0.05, **changes}
    if not toml_safe(table):
        return
    path = tmp_path_factory.mktemp("fuzz") / "run.toml"
    path.write_text(tomli_w.dumps({"scenario": table}), encoding="utf-8")
    rc = cli.main(["simulate", "--config", str(path)])
    out, err = capsys.readouterr()
    event(f"status {rc}")
    assert "Traceback" not in err
    lines = err.splitlines()
    assert all(line.startswith("warning: ") for line in lines[:-1])
    if rc == 0:
        assert not lines or lines[-1].startswith("warning: ")
        assert " / pd: " in out
    else:
        assert rc == 2 and out == ""
        assert len(lines) >= 1 and lines[-1].startswith("error: ")
        assert lines[-1].startswith(("error: scenario", "error: simulation stopped", "error: config")), lines[-1]
