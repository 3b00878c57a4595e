"""The example configuration files shipped in workbench/scenarios run as documented."""

from pathlib import Path

from analysis.metrics import method_metrics
from hmv.registry import make_controller
from nonlinear.simulator import simulate
from nonlinear.scenario import build_scenario
from workbench.config import controller_params, read_toml, scenario_from_config

FOLDER = Path(__file__).parents[2] / "workbench" / "scenarios"
CHANNELS = ("roll", "pitch", "yaw")


def _run(name: str, **changes):
    data = read_toml(FOLDER / name)
    scenario = scenario_from_config(data).replace(**changes)
    controller = make_controller("ptadp", scenario.vehicle, **controller_params(data, "ptadp"))
    return controller, method_metrics(simulate(scenario, controller))


def test_theorem3_file_settles_within_two_prescribed_times():
    controller, metrics = _run("theorem3.toml", duration_s=6.0)
    assert not controller.nominal.disturbance and not controller.nominal.actuators
    worst = max(metrics["channels"][c]["settling_time_s"]["0.1"] for c in CHANNELS)
    assert worst < 2 * controller.T_c


def test_adp_scaled_file_makes_the_adp_matter_and_chatter_less():
    controller, metrics = _run("adp_scaled.toml")
    scenario = build_scenario("paper")
    paper = method_metrics(simulate(scenario, make_controller("ptadp", scenario.vehicle)))   # sign(S), SI units
    assert controller.options()["adp_scaling"] == "normalized"
    assert 10.0 < metrics["ptadp"]["peak_M_RL_Nm"] <= controller.l   # in SI units it is ~3e-3 N m
    for c in CHANNELS:
        ch = metrics["channels"][c]
        assert ch["settling_time_s"]["0.1"] is not None and ch["steady_accuracy_deg"] < 0.05
        assert ch["chattering_Nm_per_s"] < 0.5 * paper["channels"][c]["chattering_Nm_per_s"]
