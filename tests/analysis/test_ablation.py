"""Tests of analysis.ablation: on toys whose cause is known, the ablation by removal names it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis.ablation import C2_FACTORS, NO_SINGLE_FACTOR, Factor, ablation, c2_factors, c2_setting
from nonlinear.scenario import paper
from safeio.errors import ConfigError


def toy_steady_error(setting: dict) -> float:
    """Steady amplitude of x' = -k x + A sin(t) by explicit Euler with step dt (exact: A / sqrt(k^2 + 1))."""
    k, A, dt = setting["k"], setting["A"], setting["dt"]
    n = int(round(30.0 / dt))
    x, peak = 0.0, 0.0
    for i in range(n):
        t = i * dt
        x += dt * (-k * x + A * math.sin(t))
        if t > 20.0:
            peak = max(peak, abs(x))
    return peak


def test_the_true_cause_is_named_where_the_range_over_levels_would_name_another():
    # x' = -k x + A sin t: the disturbance A causes the error (A = 0 removes it exactly). Reducing
    # the gain k only worsens it; raising k moves the response most (the range statistic would name
    # k), but a level that moves a factor away from removal makes no cause.
    factors = [Factor("A", 1.0, (0.5, 0.0)), Factor("k", 1.0, (0.5, 0.1), (10.0, 100.0)),
               Factor("dt", 1e-2, (5e-3,))]
    result = ablation(toy_steady_error, factors, bound=0.05)
    rows = {f["name"]: f for f in result["factors"]}
    # the exact answer
    assert result["baseline_response"] == pytest.approx(1.0 / math.sqrt(2.0), rel=0.02)
    ranges = {n: max(f["responses"]) - min(f["responses"]) for n, f in rows.items()}
    # what the old statistic named
    assert max(ranges, key=ranges.get) == "k"
    assert result["cause"] == "A" and result["joint_cause"] is None
    assert rows["A"]["removal_level"] == 0.0
    assert rows["A"]["removal_response"] == pytest.approx(0.0, abs=1e-12)
    assert rows["A"]["meets_bound"] and not rows["k"]["meets_bound"]
    # reducing k worsens: no cause
    assert rows["k"]["effect"] > 0.0
    assert rows["k"]["worsening_levels"] == [0.5, 0.1]
    # largest improvement first
    assert result["factors"][0]["name"] == "A"
    assert rows["A"]["effect"] == pytest.approx(-result["baseline_response"])


def _two_sources(setting: dict) -> float:
    """The error of two disturbances of which the larger is felt: it needs both removed."""
    return max(0.01 * setting["d1"], 0.01 * setting["d2"]) + 0.001 * setting["noise"]


def test_a_shortfall_that_needs_two_factors_removed_is_no_single_factor_with_their_interaction():
    factors = [Factor("d1", 1.0, (0.0,)), Factor("d2", 1.0, (0.0,)),
               Factor("noise", 1.0, (0.5,), (2.0,))]
    result = ablation(_two_sources, factors, bound=0.005)
    assert result["cause"] == NO_SINGLE_FACTOR
    assert sorted(result["joint_cause"]) == ["d1", "d2"]
    pair = next(i for i in result["interactions"] if sorted(i["factors"]) == ["d1", "d2"])
    # r(both) - r(d1) - r(d2) + r(0) = 0.001 - 0.011 - 0.011 + 0.011 = -0.01: neither alone helps
    assert pair["responses"]["both"] == pytest.approx(0.001)
    assert pair["interaction"] == pytest.approx(-0.01)
    assert pair["meets_bound"]
    rows = {f["name"]: f for f in result["factors"]}
    assert rows["d1"]["effect"] == pytest.approx(0.0)
    assert rows["noise"]["effect"] == pytest.approx(-0.0005)


def test_without_a_joint_removal_that_meets_the_bound_there_is_no_cause_at_all():
    factors = [Factor("d1", 1.0, (0.0,)), Factor("d2", 1.0, (0.0,)), Factor("noise", 1.0, (0.5,))]
    result = ablation(_two_sources, factors, bound=1e-4)
    assert result["cause"] == NO_SINGLE_FACTOR and result["joint_cause"] is None


def test_an_additive_pair_has_no_interaction():
    result = ablation(lambda s: s["a"] + 2.0 * s["b"],
                      [Factor("a", 1.0, (0.0,)), Factor("b", 1.0, (0.0,))])
    # no bound: the largest improvement
    assert result["cause"] == "b"
    assert result["interactions"][0]["interaction"] == pytest.approx(0.0)


def test_a_diverged_level_is_an_infinite_response_and_no_cause():
    result = ablation(lambda s: None if s["a"] == 3 else float(s["b"]),
                      [Factor("a", 1, (3,)), Factor("b", 2.0, (1.0,))], bound=1.5)
    rows = {f["name"]: f for f in result["factors"]}
    assert math.isinf(rows["a"]["effect"]) and result["cause"] == "b"


@pytest.mark.parametrize("kwargs", [
    {"name": "x", "baseline": 1.0, "reduced": ()},                 # nothing removes it
    {"name": "x", "baseline": 1.0, "reduced": (1.0,)},             # the baseline repeated
    {"name": "x", "baseline": 1.0, "reduced": (0.0,), "other": (0.0,)},
])
def test_bad_factors_are_config_errors(kwargs):
    with pytest.raises(ConfigError):
        Factor(**kwargs)


def test_c2_factors_include_the_disturbance_and_the_morphing_moment_each_removable():
    factors = {f.name: f for f in c2_factors()}
    assert set(factors) == set(C2_FACTORS)
    for name in ("external_disturbance", "morphing_moment"):
        assert factors[name].baseline == 1.0 and 0.0 in factors[name].reduced
    gain = factors["adaptation_gain"]
    assert 0.0 in gain.reduced and gain.other == (10.0, 100.0)


def test_c2_settings_map_to_the_scenario_and_the_controller():
    scenario = paper()
    base = {f.name: f.baseline for f in c2_factors()}
    sc, params = c2_setting(base, scenario, {"c": (0.05, 0.1, 0.1)})
    assert sc == scenario.replace(dt_s=1e-3) and params == {"c": (0.05, 0.1, 0.1), "adp_scaling": "none"}
    moved = {**base, "dt": 2.5e-4, "exact_sign": 5e-3, "adaptation_gain": 10.0,
             "external_disturbance": 0.0, "morphing_moment": 0.5, "adp": "normalized"}
    sc, params = c2_setting(moved, scenario, {"c": (0.05, 0.1, 0.1)})
    assert sc.dt_s == 2.5e-4
    assert np.allclose(sc.vehicle.d_amplitude, 0.0)
    assert sc.vehicle.K_us == 0.5 * scenario.vehicle.K_us
    assert sc.plant.K_us == 0.5 * scenario.vehicle.K_us and np.allclose(sc.plant.d_amplitude, 0.0)
    assert params == {"c": (0.5, 1.0, 1.0), "switching": "boundary_layer", "boundary_width": 5e-3,
                      "adp_scaling": "normalized"}
    _, params = c2_setting({**base, "adp": "off", "morphing_moment": 0.0}, scenario,
                           {"c": (0.05, 0.1, 0.1)})
    assert params["adp"] is False
