"""Study parameter names and values: what the per-process caches of a study keep must not change
what a name resolves to or which values are refused.

:func:`analysis.study.parameters.parse_target` keeps the names it resolved, and the description
models keep each field's numeric kind (:class:`safeio.description.Description`); a study
resolves the same few dozen names and validates the same fields at every run; and
:func:`analysis.study.definition.check_runs` keeps the runs it built for the rows of the same
study.
"""

from __future__ import annotations

import pytest

from analysis.study import DEFAULT_UNCERTAINTY, make_study, run_study, run_values
from analysis.study.definition import (
    built_run,
    built_runs_token,
    check_runs,
    forget_built_runs,
)
from analysis.study.parameters import parse_target, scenario_for
from analysis.study.runner import run_setup
from hmv.registry import REGISTRY
from nonlinear.scenario import build_scenario
from nonlinear.vehicle import VehicleModel
from safeio.errors import ConfigError


def test_a_resolved_name_follows_the_registry(monkeypatch):
    """A name resolved once resolves again to what the registry now makes of it."""
    first = parse_target("mismatch.inertia")
    assert (first.section, first.field, first.index, first.controller) == (
        "mismatch",
        "inertia",
        None,
        None,
    )
    assert parse_target("mismatch.inertia") is first  # kept
    monkeypatch.setitem(REGISTRY, "mismatch", REGISTRY["pd"])  # a controller named like a section
    shadowed = parse_target("mismatch.inertia")
    assert (shadowed.section, shadowed.field, shadowed.controller) == (
        "controller",
        "inertia",
        "mismatch",
    )
    monkeypatch.delitem(REGISTRY, "mismatch")
    assert parse_target("mismatch.inertia") == first


def test_a_name_that_does_not_resolve_is_refused_every_time():
    for _ in range(2):
        with pytest.raises(ConfigError) as info:
            parse_target("mismatch.inertai")
        assert info.value.field == "mismatch field"
        assert "did you mean 'inertia'?" in str(info.value)
        with pytest.raises(ConfigError, match=r"d_amplitude has 3 components"):
            parse_target("plant.d_amplitude[3]")
    with pytest.raises(ConfigError, match="is not a parameter name"):
        parse_target(["mismatch.inertia"])  # not a string: refused, not kept


@pytest.mark.parametrize(
    ("name", "goods", "value", "field", "rule"),
    [
        ("mismatch.inertia", (0.95, 1.1), True, "scenario.mismatch.inertia", "not a bool"),
        ("mismatch.inertia", (0.95, 1.1), "1.0", "scenario.mismatch.inertia", "not a str"),
        ("mismatch.inertia", (0.95, 1.1), 20.0, "scenario.mismatch.inertia", "in [0.1, 10]"),
        ("vehicle.mach", (6.0, 7.0), True, "vehicle.mach", "must be a number, not a bool"),
        ("plant.d_amplitude[0]", (5.0, 9.0), "5", "scenario.vehicle.d_amplitude", "every entry"),
    ],
)
def test_a_bad_value_is_refused_after_good_ones(name, goods, value, field, rule):
    """The numeric kind of a field, kept after its first validation, still refuses a non-number
    (and the range still applies) once the same field has validated good values."""
    base = build_scenario("paper")
    for good in goods:
        scenario, _ = scenario_for(base, {name: good})
        assert isinstance(scenario.vehicle, VehicleModel)
    with pytest.raises(ConfigError) as info:
        scenario_for(base, {name: value})
    assert info.value.field == field
    assert rule in str(info.value)


def test_the_kept_runs_are_the_runs_built_again():
    """What check_runs keeps is what building each run gives; a study with other content (another
    seed) finds none of it, and nothing is kept once run_study has finished or a run is
    refused."""
    study = make_study("paper", ["pd"], distributions=DEFAULT_UNCERTAINTY, runs=5, seed=7)
    other = make_study("paper", ["pd"], distributions=DEFAULT_UNCERTAINTY, runs=5, seed=8)
    try:
        check_runs(study, keep=True)
        token = built_runs_token(study)
        assert token == study.digest and built_runs_token(other) == other.digest
        for run in range(study.n_runs):
            values = run_values(study, run)
            scenario, nominal = scenario_for(study.base, values)
            kept = built_run(token, run)
            assert kept == (scenario, nominal, values)
            assert kept[0].model_dump_json() == scenario.model_dump_json()
            assert run_setup(study, run, token)[0] is kept[0]  # taken, not built again
            assert built_run(other.digest, run) is None
    finally:
        forget_built_runs()
    assert built_runs_token(study) is None and built_run(study.digest, 0) is None
    run_study(study, backend="serial", progress=False)
    assert built_runs_token(study) is None
    bad = make_study(
        "paper",
        ["pd"],
        distributions={
            "initial_error_deg[1]": "uniform:-5:5",
            "reference.attitude_deg[1]": "uniform:60:84",
        },
        runs=30,
        seed=1,
    )
    with pytest.raises(ConfigError, match=r"^run 10: its parameters"):
        check_runs(bad, keep=True)
    assert built_runs_token(bad) is None
