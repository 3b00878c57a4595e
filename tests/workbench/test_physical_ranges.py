"""Physics input that is nonsense is refused, from the Python API, the TOML files and the command line.

Each case was accepted with exit 0 before the fields had physical ranges (a zero surface capability
then divided by zero inside the compiled allocation). Each is now one ConfigError naming the field
and its range: the same rule on every path, because every path validates the same description.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hmv.registry import make_controller
from nonlinear.scenario import SCENARIOS, build_scenario
from safeio.description import field_table
from safeio.errors import ConfigError
from workbench.cli import main
from workbench.config import controller_params, read_toml, scenario_from_config

#: (scenario changes as the API takes them, their TOML table text, the field, the rule in the message)
SCENARIO_CASES = [
    # sensors
    ({"flight_computer": {"noise": {"attitude_bias_deg": (1e6, 0.0, 0.0)}}},
     "[scenario.flight_computer.noise]\nattitude_bias_deg = [1e6, 0.0, 0.0]",
     "scenario.flight_computer.noise.attitude_bias_deg", "every entry must be in [-10, 10]"),
    ({"flight_computer": {"noise": {"rate_bias_deg_s": (0.0, -50.0, 0.0)}}},
     "[scenario.flight_computer.noise]\nrate_bias_deg_s = [0.0, -50.0, 0.0]",
     "scenario.flight_computer.noise.rate_bias_deg_s", "every entry must be in [-10, 10]"),
    # loop perturbations
    ({"flight_computer": {"command_reference_Nm": (1e300, 0.0, 0.0)}},
     "[scenario.flight_computer]\ncommand_reference_Nm = [1e300, 0.0, 0.0]",
     "scenario.flight_computer.command_reference_Nm", "every entry must be in [-100000, 100000]"),
    ({"flight_computer": {"command_gain": (0.0, 1.0, 1.0)}},
     "[scenario.flight_computer]\ncommand_gain = [0.0, 1.0, 1.0]",
     "scenario.flight_computer.command_gain", "every entry must be in (0, 100]"),
    # surfaces
    ({"vehicle": {"surface_moment_max": (0.0, 250.0, 250.0)}},
     "[scenario.vehicle]\nsurface_moment_max = [0.0, 250.0, 250.0]",
     "scenario.vehicle.surface_moment_max", "every entry must be in [1, 100000]"),
    ({"vehicle": {"surface_moment_max": (-250.0, 250.0, 250.0)}},
     "[scenario.vehicle]\nsurface_moment_max = [-250.0, 250.0, 250.0]",
     "scenario.vehicle.surface_moment_max", "every entry must be in [1, 100000]"),
    ({"vehicle": {"surface_moment_max": (1e300, 250.0, 250.0)}},
     "[scenario.vehicle]\nsurface_moment_max = [1e300, 250.0, 250.0]",
     "scenario.vehicle.surface_moment_max", "every entry must be in [1, 100000]"),
    ({"vehicle": {"surface_rate_limit_deg_s": 1e-6}},
     "[scenario.vehicle]\nsurface_rate_limit_deg_s = 1e-6",
     "scenario.vehicle.surface_rate_limit_deg_s", "must be >= 1"),
    # times
    ({"reference": {"sweep_duration_s": 1e300}},
     "[scenario.reference]\nsweep_duration_s = 1e300",
     "scenario.reference.sweep_duration_s", "must be in [0.001, 3600]"),
    # across fields: both named
    ({"duration_s": 0.05, "flight_computer": {"sample_time_s": 0.1}},
     "[scenario]\nduration_s = 0.05\n[scenario.flight_computer]\nsample_time_s = 0.1",
     "scenario.flight_computer.sample_time_s", "must be <= scenario.duration_s = 0.05 s"),
    ({"duration_s": 0.5, "flight_computer": {"delay_s": 0.6}},
     "[scenario]\nduration_s = 0.5\n[scenario.flight_computer]\ndelay_s = 0.6",
     "scenario.flight_computer.delay_s", "must be < scenario.duration_s = 0.5 s"),
    ({"duration_s": 0.5, "flight_computer": {"command_delay_s": (0.0, 0.5, 0.0)}},
     "[scenario]\nduration_s = 0.5\n[scenario.flight_computer]\ncommand_delay_s = [0.0, 0.5, 0.0]",
     "scenario.flight_computer.command_delay_s", "must be < scenario.duration_s = 0.5 s"),
    ({"vehicle": {"effectiveness_slope": -0.5}, "reference": {"sweep_end_deg": 30.0}},
     "[scenario.vehicle]\neffectiveness_slope = -0.5\n[scenario.reference]\nsweep_end_deg = 30.0",
     "scenario.vehicle.effectiveness_slope", "must be >= 0.1 at every commanded sweep"),
]

K0 = [[0.0] * 9] * 3
#: (controller, parameters, their TOML table text, the field, the rule in the message)
CONTROLLER_CASES = [
    ("pd", {"k_p": 1e300}, "k_p = 1e300", "pd.k_p", "must be in [0, 10000]"),
    ("pd", {"k_d": 1e300}, "k_d = 1e300", "pd.k_d", "must be in [0, 1000]"),
    ("ptadp", {"T_c": 1e-300}, "T_c = 1e-300", "ptadp.T_c", "must be in [0.01, 1000]"),
    ("ptadp", {"l": 0.0}, "l = 0.0", "ptadp.l", "must be in [1, 100000]"),
    ("ptadp", {"W_c0": 1e300}, "W_c0 = 1e300", "ptadp.W_c0", "every entry must be in [-1000, 1000]"),
    ("ptadp", {"Q": 1e300}, "Q = 1e300", "ptadp.Q", "every entry must be in [-1e+06, 1e+06]"),
    ("esoft", {"beta_att1": 1e300}, "beta_att1 = 1e300", "esoft.beta_att1", "every entry must be in [0, 1e+06]"),
    ("esoft", {"kappa_1": 1e300}, "kappa_1 = 1e300", "esoft.kappa_1", "must be in [0, 10000]"),
    ("lti_gains", {"gains": [K0], "attitude_deg": (0.0, 89.9, 0.0)},
     f"gains = [{K0}]\nattitude_deg = [0.0, 89.9, 0.0]", "lti_gains.attitude_deg", "|pitch| < 85 deg"),
    ("lti_gains", {"gains": [[[1e300] * 9] * 3]}, f"gains = [{[[1e300] * 9] * 3}]", "lti_gains.gains.0",
     "every entry must be in [-1e+07, 1e+07]"),
    ("lti_gains", {"gains": [K0], "trim_u_Nm": [[1e300, 0.0, 0.0]]},
     f"gains = [{K0}]\ntrim_u_Nm = [[1e300, 0.0, 0.0]]", "lti_gains.trim_u_Nm",
     "every entry must be in [-100000, 100000]"),
    ("lti_gains", {"gains": [K0], "trim_sweep_deg": (-1e300,)},
     f"gains = [{K0}]\ntrim_sweep_deg = [-1e300]", "lti_gains.trim_sweep_deg", "every entry must be in [0, 60]"),
]


def _one_line(err: ConfigError, field: str, rule: str) -> None:
    assert err.field == field, str(err)
    assert rule in str(err) and "\n" not in str(err)


@pytest.mark.parametrize("changes, toml, field, rule", SCENARIO_CASES)
def test_python_api_refuses_nonsense_scenarios(changes, toml, field, rule):
    with pytest.raises(ConfigError) as err:
        build_scenario("paper", **changes)
    _one_line(err.value, field, rule)


@pytest.mark.parametrize("changes, toml, field, rule", SCENARIO_CASES)
def test_toml_refuses_nonsense_scenarios(tmp_path, changes, toml, field, rule):
    path = tmp_path / "run.toml"
    path.write_text(toml + "\n", encoding="utf-8")
    with pytest.raises(ConfigError) as err:
        scenario_from_config(read_toml(path))
    _one_line(err.value, field, rule)


@pytest.mark.parametrize("name, params, toml, field, rule", CONTROLLER_CASES)
def test_python_api_refuses_nonsense_controller_parameters(name, params, toml, field, rule):
    with pytest.raises(ConfigError) as err:
        make_controller(name, build_scenario("paper").vehicle, **params)
    _one_line(err.value, field, rule)


@pytest.mark.parametrize("name, params, toml, field, rule", CONTROLLER_CASES)
def test_toml_refuses_nonsense_controller_parameters(tmp_path, name, params, toml, field, rule):
    path = tmp_path / "run.toml"
    path.write_text(f"[controllers.{name}]\n{toml}\n", encoding="utf-8")
    data = read_toml(path)
    with pytest.raises(ConfigError) as err:
        make_controller(name, scenario_from_config(data).vehicle, **controller_params(data, name))
    _one_line(err.value, field, rule)


@pytest.mark.parametrize("case", [SCENARIO_CASES[0], SCENARIO_CASES[4], SCENARIO_CASES[9]])
def test_the_command_line_exits_2_with_one_line(tmp_path, capsys, case):
    _, toml, field, rule = case
    path = tmp_path / "run.toml"
    path.write_text(toml + "\n", encoding="utf-8")
    status = main(["simulate", "--config", str(path), "--controller", "pd"])
    err = capsys.readouterr().err.strip()
    assert status == 2 and len(err.splitlines()) == 1 and field in err and rule in err


def test_every_shipped_scenario_and_default_lies_in_its_ranges():
    """The named scenarios validate, and every bounded default lies inside its declared range."""
    for make in SCENARIOS.values():
        make()
    from nonlinear.scenario import FlightComputer, SensorNoise
    from nonlinear.vehicle import VehicleModel
    for model in (VehicleModel, FlightComputer, SensorNoise):
        for row in field_table(model):
            values = np.atleast_1d(np.asarray(row.default, dtype=float)) if isinstance(
                row.default, (int, float, tuple)) and not isinstance(row.default, bool) else ()
            for v in values:
                if row.lower is not None:
                    assert v > row.lower or (row.lower_inclusive and v == row.lower), row
                if row.upper is not None and math.isfinite(v):
                    assert v < row.upper or (row.upper_inclusive and v == row.upper), row


#: numeric fields with no upper bound on purpose: infinity means "none" there
UNBOUNDED_ABOVE = {"surface_rate_limit_deg_s", "bandwidth_hz"}


@pytest.mark.parametrize("model", ["VehicleModel", "Mismatch", "Reference", "Scenario", "Guards", "FlightComputer",
                                   "SensorNoise", "pd", "esoft", "ptadp", "lti_gains"])
def test_every_numeric_field_has_a_physical_range(model):
    """Every number a user can set is bounded below and above (its table states the range)."""
    from hmv.registry import controller_class
    from nonlinear.guards import Guards
    from nonlinear.reference import Reference
    from nonlinear.scenario import FlightComputer, Scenario, SensorNoise
    from nonlinear.vehicle import Mismatch, VehicleModel

    models = {m.__name__: m for m in (VehicleModel, Mismatch, Reference, Scenario, Guards, FlightComputer,
                                      SensorNoise)}
    cls = models[model] if model in models else controller_class(model).Params
    for row in field_table(cls):
        default = row.default
        numeric = isinstance(default, (int, float, tuple)) and not isinstance(default, bool) or default is None
        if not numeric or row.name in ("name", "gains") or cls.model_fields[row.name].default_factory:
            continue
        assert row.lower is not None, f"{model}.{row.name} has no lower bound"
        assert row.upper is not None or row.name in UNBOUNDED_ABOVE, f"{model}.{row.name} has no upper bound"
