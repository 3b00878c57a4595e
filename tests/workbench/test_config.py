"""Scenario configuration: named scenarios, TOML files, and one clear error per bad value."""

import math

import numpy as np
import pytest

from nonlinear import layout as L
from hmv.registry import make_controller
from nonlinear.scenario import SCENARIOS, Scenario
from nonlinear.vehicle import DEG
from nonlinear.scenario import build_scenario
from workbench.config import controller_params, read_toml, scenario_from_config
from safeio.errors import ConfigError


# --- named scenarios ---------------------------------------------------------------
def test_paper_scenario_is_model_md_section_6():
    s = build_scenario("paper")
    assert (s.duration_s, s.dt_s) == (20.0, 1e-3) and s.n_steps == 20000
    x0 = s.initial_state()
    np.testing.assert_allclose(x0[L.OM:L.OM + 3], np.array([0.0, 10.15, 0.0]) * DEG)
    np.testing.assert_array_equal(x0[L.W:L.W + 3], 0.0)
    assert x0[L.D1] == pytest.approx(10.0 * DEG)
    np.testing.assert_array_equal(x0[L.D1D:], 0.0)
    errors = np.array(s.initial_attitude_deg) - np.array(s.reference.attitude_deg)
    np.testing.assert_allclose(errors, [-5.0, 2.0, 4.0], atol=1e-12)
    assert (s.reference.sweep_start_deg, s.reference.sweep_end_deg, s.reference.sweep_duration_s) == (10, 20, 10)
    m = s.mismatch
    assert (m.Cm_alpha, m.effectiveness, m.inertia) == (1.2, 0.9, 1.05)


def test_other_named_scenarios_have_their_documented_purpose():
    large = build_scenario("large_error")
    e = np.array(large.initial_attitude_deg) - np.array(large.reference.attitude_deg)
    assert np.abs(e).max() == pytest.approx(30.0)
    sine = build_scenario("sinusoid")
    assert np.array_equal(sine.initial_attitude_deg, sine.reference.attitude_deg)  # zero initial error
    assert min(sine.reference.amplitude_deg) > 0 and min(sine.reference.frequency_rad_s) > 0
    rev = build_scenario("reverse_sweep")
    assert rev.initial_sweep_deg == rev.reference.sweep_start_deg > rev.reference.sweep_end_deg
    for name in SCENARIOS:
        assert build_scenario(name).name == name


def test_changes_merge_into_nested_models():
    s = build_scenario("paper", vehicle={"mach": 6.0}, reference={"sweep_end_deg": 30.0})
    assert s.vehicle.mach == 6.0 and s.vehicle.altitude_m == 35_000.0
    assert s.reference.sweep_end_deg == 30.0 and s.reference.attitude_deg == (5.0, 8.15, -4.0)
    assert s.plant.mismatch.Cm_alpha == 1.2  # the plant is the nominal vehicle with the mismatch


# --- bad values ---------------------------------------------------------------------
@pytest.mark.parametrize("fields, field, rule", [
    ({"dt_s": 0.0}, "scenario.dt_s", "must be in (0, 0.01]"),
    ({"dt_s": 0.05}, "scenario.dt_s", "must be in (0, 0.01]"),
    ({"dt_s": math.nan}, "scenario.dt_s", "finite"),
    ({"dt_s": "fast"}, "scenario.dt_s", "number"),
    ({"duration_s": -1.0}, "scenario.duration_s", "must be in (0, 3600]"),
    ({"duration_s": math.inf}, "scenario.duration_s", "finite"),
    ({"initial_sweep_deg": 70.0}, "scenario.initial_sweep_deg", "must be in [0, 60]"),
    ({"vehicle": {"mach": 2.0}}, "scenario.vehicle.mach", "must be in [4, 24]"),
    ({"vehicle": {"J_xz": 100.0}}, "scenario.vehicle.J_xz", "must be in [-50, 50]"),
    ({"mismatch": {"inertia": 0.0}}, "scenario.mismatch.inertia", "must be in [0.1, 10]"),
    ({"reference": {"attitude_deg": (0.0, math.nan, 0.0)}}, "scenario.reference.attitude_deg.1", "finite"),
    ({"initial_rates_deg_s": (0.0, 1.0)}, "scenario.initial_rates_deg_s.2", "required"),
])
def test_bad_value_names_the_field_and_the_allowed_range(fields, field, rule):
    with pytest.raises(ConfigError) as info:
        build_scenario("paper", **fields)
    assert info.value.field == field
    assert rule in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("fields, field, rule", [
    ({"initial_attitude_deg": (0.0, 89.0, 0.0)}, "scenario.initial_attitude_deg", "pitch_limit_deg = 85.0 deg"),
    ({"initial_attitude_deg": (0.0, -85.0, 0.0)}, "scenario.initial_attitude_deg", "pitch_limit_deg = 85.0 deg"),
    ({"reference": {"attitude_deg": (0.0, 80.0, 0.0), "amplitude_deg": (0.0, 6.0, 0.0)}}, "scenario.reference",
     "commanded |pitch| must stay < vehicle.pitch_limit_deg"),
    ({"duration_s": 1e-3, "dt_s": 2e-3}, "scenario.dt_s", "<= duration_s"),
    ({"vehicle": {"J0": (10.0, 200.0, 200.0)}}, "scenario.vehicle.J0", "fuselage inertia would not be positive definite"),
    ({"vehicle": {"J0": (10.0, 50.0, 200.0)}}, "scenario.vehicle.J0", "triangle inequality"),
    ({"vehicle": {"pitch_limit_deg": 90.0}}, "scenario.vehicle.pitch_limit_deg", "must be in (0, 90)"),
    ({"dt_s": True}, "scenario.dt_s", "must be a number"),
    ({"duration_s": "20"}, "scenario.duration_s", "must be a number"),
    ({"guards": {"alpha": "loud"}}, "scenario.guards.alpha", "'off', 'warn' or 'stop'"),
])
def test_rules_across_fields_and_types_land_on_the_field(fields, field, rule):
    with pytest.raises(ConfigError) as info:
        build_scenario("paper", **fields)
    assert info.value.field == field
    assert rule in str(info.value)


@pytest.mark.parametrize("fields, field, suggestion", [
    ({"dt": 1e-3}, "scenario.dt", "dt_s"),
    ({"vehicle": {"machh": 8.0}}, "scenario.vehicle.machh", "mach"),
    ({"reference": {"sweep_ends_deg": 8.0}}, "scenario.reference.sweep_ends_deg", "sweep_end_deg"),
])
def test_unknown_keys_are_rejected_with_a_close_match(fields, field, suggestion):
    with pytest.raises(ConfigError) as info:
        build_scenario("paper", **fields)
    assert info.value.field == field
    assert f"did you mean '{suggestion}'" in str(info.value)


def test_unknown_scenario_name():
    with pytest.raises(ConfigError, match="did you mean 'paper'"):
        build_scenario("papr")


def test_pitch_limit_follows_the_vehicle_guard():
    # 84 deg is allowed under the default 85 deg guard, not under an 80 deg one
    build_scenario("paper", initial_attitude_deg=(0.0, 84.0, 0.0))
    with pytest.raises(ConfigError, match="pitch_limit_deg = 80.0"):
        build_scenario("paper", initial_attitude_deg=(0.0, 84.0, 0.0), vehicle={"pitch_limit_deg": 80.0})


# --- TOML files ----------------------------------------------------------------------
def write(tmp_path, text, name="run.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_toml_file_builds_the_scenario_and_controller_parameters(tmp_path):
    path = write(tmp_path, """
[scenario]
base = "sinusoid"
duration_s = 2.5
initial_rates_deg_s = [1.0, 0.0, -1.0]
[scenario.reference]
amplitude_deg = [1.0, 1.0, 1.0]
[scenario.vehicle]
altitude_m = 30000.0
[controllers.pd]
k_p = 9.0
k_d = 6.0
""")
    data = read_toml(path)
    s = scenario_from_config(data)
    assert isinstance(s, Scenario)
    assert s.name == "sinusoid" and s.duration_s == 2.5
    assert s.initial_rates_deg_s == (1.0, 0.0, -1.0)
    assert s.reference.amplitude_deg == (1.0, 1.0, 1.0)
    assert s.reference.frequency_rad_s == build_scenario("sinusoid").reference.frequency_rad_s
    assert s.vehicle.altitude_m == 30_000.0
    c = make_controller("pd", s.vehicle, **controller_params(data, "pd"))
    assert (c.k_p, c.k_d) == (9.0, 6.0)
    assert controller_params(data, "esoft") == {}


def test_toml_without_base_uses_the_default_scenario(tmp_path):
    data = read_toml(write(tmp_path, "[scenario]\nduration_s = 3.0\n"))
    assert scenario_from_config(data, default="large_error").name == "large_error"
    assert scenario_from_config({}).name == "paper"


@pytest.mark.parametrize("text, field, rule", [
    ("[scenario]\ndt_s = 0.0\n", "scenario.dt_s", "must be in (0, 0.01]"),
    ("[scenario]\ndt_s = nan\n", "scenario.dt_s", "finite"),
    ("[scenario.vehicle]\nmach = 40.0\n", "scenario.vehicle.mach", "must be in [4, 24]"),
    ("[scenario]\nbase = 3\n", "scenario.base", "scenario name"),
    ("[scenario]\nbase = \"papr\"\n", "scenario", "did you mean 'paper'"),
    ("[scenario]\ndurations = 2.0\n", "scenario.durations", "did you mean 'duration_s'"),
    ("[scenarios]\nx = 1\n", "config table", "did you mean 'scenario'"),
    ("scenario = 3\n", "scenario", "must be a TOML table"),
    ("[scenario\n", "config", "not valid TOML"),
    ("   \n", "config", "empty"),
])
def test_bad_toml_content_is_one_config_error(tmp_path, text, field, rule):
    with pytest.raises(ConfigError) as info:
        scenario_from_config(read_toml(write(tmp_path, text)))
    assert info.value.field == field
    assert rule in str(info.value)


def test_missing_config_file(tmp_path):
    with pytest.raises(ConfigError, match="file not found") as info:
        read_toml(tmp_path / "nope.toml")
    assert info.value.field == "config"


@pytest.mark.parametrize("text, name, field, rule", [
    ("[controllers.pdd]\nk_p = 1.0\n", "pd", "controllers", "did you mean 'pd'"),
    ("[controllers]\npd = 3\n", "pd", "controllers.pd", "table of parameters"),
    # every table's values are checked against its declaration, not only the requested controller's
    ("[controllers.esoft]\ntau = 1.5\n", "pd", "esoft.tau", "must be in (0, 1]"),
    ("[controllers.pd]\nk_p = \"9\"\n", "pd", "pd.k_p", "must be a number, not a str"),
    ("[controllers.pd]\nk_p = true\n", "pd", "pd.k_p", "must be a number, not a bool"),
    ("[controllers.lpv_ref9]\nstrict = \"false\"\n", "pd", "lpv_ref9.strict", "true or false"),
    ("[controllers.lpv_ref9]\nn_regions = 2.5\n", "pd", "lpv_ref9.n_regions", "integer"),
    ("[controllers.ptadp]\nQ = [1.0, 2.0]\n", "pd", "ptadp.Q", "3x3"),
])
def test_bad_controller_tables(tmp_path, text, name, field, rule):
    with pytest.raises(ConfigError) as info:
        controller_params(read_toml(write(tmp_path, text)), name)
    assert info.value.field == field and rule in str(info.value)


@pytest.mark.parametrize("params, field, rule", [
    ({"k_q": 1.0}, "pd.k_q", "did you mean 'k_p'"),
    ({"k_p": -1.0}, "pd.k_p", "must be in [0, 10000]"),
    ({"k_d": math.nan}, "pd.k_d", "finite"),
    ({"k_d": "stiff"}, "pd.k_d", "must be a number, not a str"),
    ({"k_d": None}, "pd.k_d", "must be a valid number"),
    ({"feedback_linearisation": "false"}, "pd.feedback_linearisation", "true or false"),
    ({"feedback_linearisation": 0}, "pd.feedback_linearisation", "true or false"),
])
def test_bad_controller_parameters(params, field, rule):
    with pytest.raises(ConfigError) as info:
        make_controller("pd", build_scenario("paper").vehicle, **params)
    assert info.value.field == field and rule in str(info.value)


def test_unknown_controller_name():
    with pytest.raises(ConfigError, match="did you mean 'pd'"):
        make_controller("pdd", build_scenario("paper").vehicle)
