"""Tests of analysis.ablation: on toy systems whose cause is known, the ablation names it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis.ablation import C2_LEVELS, Factor, ablation, c2_factors, c2_setting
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


@pytest.mark.parametrize("levels, cause", [
    ({"k": (1.0, 1.1, 1.2), "A": (1.0, 0.2, 5.0), "dt": (1e-2, 5e-3, 2.5e-3)}, "A"),
    ({"k": (1.0, 4.0, 16.0), "A": (1.0, 1.1, 1.2), "dt": (1e-2, 5e-3, 2.5e-3)}, "k"),
])
def test_the_toy_cause_is_named(levels, cause):
    factors = [Factor(name, values, values[0]) for name, values in levels.items()]
    result = ablation(toy_steady_error, factors)
    assert result["cause"] == cause
    effects = {f["name"]: f["effect"] for f in result["factors"]}
    assert effects[cause] == max(effects.values())
    # the effect is the range of the response over the levels, and the exact answer is reproduced
    for f in result["factors"]:
        assert f["effect"] == pytest.approx(max(f["responses"]) - min(f["responses"]))
    assert result["baseline_response"] == pytest.approx(1.0 / math.sqrt(2.0), rel=0.02)


def test_a_diverged_level_is_an_infinite_effect():
    result = ablation(lambda s: None if s["a"] == 3 else float(s["b"]),
                      [Factor("a", (1, 2, 3), 1), Factor("b", (1.0, 2.0, 3.0), 1.0)])
    assert result["cause"] == "a" and math.isinf(result["factors"][0]["effect"])


def test_factors_need_three_levels_including_the_baseline():
    with pytest.raises(ConfigError):
        Factor("x", (1.0, 2.0), 1.0)
    with pytest.raises(ConfigError):
        Factor("x", (1.0, 2.0, 3.0), 4.0)


def test_c2_settings_map_to_the_scenario_and_the_controller():
    assert all(len(levels) >= 3 for levels in C2_LEVELS.values())
    scenario = paper()
    base = {f.name: f.baseline for f in c2_factors()}
    sc, params = c2_setting(base, scenario, {"c": (0.05, 0.1, 0.1)})
    assert sc == scenario.replace(dt_s=1e-3) and params == {"c": (0.05, 0.1, 0.1), "adp_scaling": "none"}
    moved = {**base, "dt": 2.5e-4, "boundary_layer": 5e-3, "adaptation_gain": 10.0, "disturbance": 0.5,
             "adp_scaling": "normalized"}
    sc, params = c2_setting(moved, scenario, {"c": (0.05, 0.1, 0.1)})
    assert sc.dt_s == 2.5e-4
    assert np.allclose(sc.vehicle.d_amplitude, 0.5 * np.asarray(scenario.vehicle.d_amplitude))
    assert sc.vehicle.K_us == 0.5 * scenario.vehicle.K_us
    assert params == {"c": (0.5, 1.0, 1.0), "switching": "boundary_layer", "boundary_width": 5e-3,
                      "adp_scaling": "normalized"}
