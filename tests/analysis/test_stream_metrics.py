"""The metrics the simulator streams equal those of the full log, on every controller.

``analysis.metrics.method_metrics`` of the full log (``log_every = 1``) is the reference: it is
checked against analytic answers in test_metrics.py. The stream must give the same settling
times, steady accuracy, peaks and ADP weight norms bit for bit, and the summed metrics
(integrals, chattering, saturation fractions) within ``SUM_RELATIVE_BOUND`` relative; this also
holds on runs that cross a guard, stop at one, or diverge (their log up to the stop).
"""

import math
import tracemalloc
import warnings

import numpy as np
import pytest

from analysis.metrics import method_metrics, stream_metrics, stream_spec
from analysis.runs import simulate_quietly
from hmv.registry import make_controller
from nonlinear import layout as L
from nonlinear.scenario import build_scenario
from nonlinear.simulator import simulate
from nonlinear.stream import RAD_TO_DEG, SUM_RELATIVE_BOUND
from safeio.errors import ConfigError, DivergenceError, GuardWarning

#: metrics summed over the steps (their order of summation differs from NumPy's pairwise sum)
SUMMED = ("rms_moment_Nm", "effort_Nms", "energy_N2m2s", "chattering_Nm_per_s", "saturation_fraction")
SHORT = build_scenario("paper", duration_s=2.0)
WINDOW_S = 1.0


def flat(metrics, prefix=""):
    out = {}
    for key, value in metrics.items():
        if isinstance(value, dict):
            out.update(flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def assert_stream_equals_log(result, window_s=WINDOW_S):
    logged = flat(method_metrics(result, steady_window_s=window_s))
    streamed = flat(stream_metrics(result))
    assert streamed.keys() == logged.keys()
    for key, value in logged.items():
        if key.endswith(SUMMED):
            assert streamed[key] == pytest.approx(value, rel=SUM_RELATIVE_BOUND, abs=0.0), key
        else:
            assert streamed[key] == value, key    # bit for bit (None: never settled)
    return logged


def run(scenario, name, **options):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GuardWarning)
        return simulate(scenario, make_controller(name, scenario.vehicle, **options),
                        stream=stream_spec(steady_window_s=WINDOW_S))


def test_the_stream_converts_to_degrees_as_numpy_does():
    values = np.random.default_rng(1).normal(size=1000)
    np.testing.assert_array_equal(np.degrees(values), values * RAD_TO_DEG)


@pytest.mark.parametrize("name", ["pd", "esoft", "ptadp", "lpv_ref9", "lqr"])
def test_stream_equals_full_log_on_every_controller(name):
    result = run(SHORT, name)
    metrics = assert_stream_equals_log(result)
    assert any(math.isfinite(v) and v > 0 for k, v in metrics.items() if k.endswith("energy_N2m2s") and v)
    if name == "ptadp":   # the ADP weight norms and the ADP peaks are streamed too
        assert {"ptadp.W_a_norm_max", "ptadp.W_c_norm_final", "ptadp.peak_U_RL_Nm"} <= metrics.keys()


def test_stream_equals_log_through_the_lti_adapter():
    from tests.lpv.lti_examples import lqr_gains
    adapter = lqr_gains(make_controller("lqr", SHORT.vehicle))    # lqr's schedule as static gains
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GuardWarning)
        assert_stream_equals_log(simulate(SHORT, adapter, stream=stream_spec(steady_window_s=WINDOW_S)))


def test_the_stream_does_not_depend_on_the_log():
    controller = make_controller("pd", SHORT.vehicle)
    runs = [simulate(SHORT, controller, log_every=n, stream=stream_spec(steady_window_s=WINDOW_S))
            for n in (1, 7, None)]
    assert runs[0].stream == runs[1].stream == runs[2].stream
    assert len(runs[1].t) == SHORT.n_steps // 7 + 1 and len(runs[2].t) == 0 and runs[2].names == []


def test_unsettled_channel_and_a_saturated_run_match_the_log():
    # 30 deg commands: alpha leaves the fits (guard warns), surfaces saturate, and in 1.5 s the
    # 0.01 deg band is not reached (None) on some channel
    large = build_scenario("large_error", duration_s=1.5)
    result = run(large, "pd")
    assert "alpha" in result.meta["guards"]
    metrics = assert_stream_equals_log(result)
    assert metrics["saturation_fraction"] > 0.0
    assert any(v is None for k, v in metrics.items() if "settling_time_s" in k)


def test_a_run_stopped_by_a_guard_streams_the_metrics_of_its_log_up_to_the_stop():
    large = build_scenario("large_error", duration_s=1.5, guards={"alpha": "stop"})
    with pytest.raises(DivergenceError) as info:
        simulate(large, make_controller("pd", large.vehicle), stream=stream_spec(steady_window_s=0.1))
    partial = info.value.partial_result
    assert partial.t[-1] == pytest.approx(info.value.time_s, abs=1e-12) and partial.t[-1] < 1.0
    assert_stream_equals_log(partial, window_s=0.1)


def test_a_diverged_run_streams_the_metrics_of_its_log_up_to_the_divergence():
    # no control, no aerodynamics, 150 deg/s pitch rate: phi reaches the 85 deg gimbal guard at 0.499 s
    scenario = build_scenario("paper", vehicle={"aerodynamics": False, "gravity_moment": False, "disturbance": False},
                              initial_rates_deg_s=(0.0, 150.0, 0.0), reference={"sweep_end_deg": 10.0},
                              guards={"alpha": "off"})
    controller = make_controller("pd", scenario.vehicle, k_p=0.0, k_d=0.0, feedback_linearisation=False)
    with pytest.raises(DivergenceError) as info:
        simulate(scenario, controller, stream=stream_spec(steady_window_s=0.1))
    assert "gimbal" in str(info.value)
    partial = info.value.partial_result
    assert 0.49 < partial.t[-1] < 0.5
    assert_stream_equals_log(partial, window_s=0.1)


@pytest.mark.parametrize("field, spec", [("thresholds_deg", {"thresholds_deg": (0.1, 0.0)}),
                                         ("thresholds_deg", {"thresholds_deg": (math.nan,)}),
                                         ("window_s", {"window_s": -1.0}), ("window_s", {"window_s": math.inf})])
def test_a_bad_stream_specification_is_a_config_error(field, spec):
    from nonlinear.stream import StreamSpec
    with pytest.raises(ConfigError, match=field):
        StreamSpec(**spec)
    with pytest.raises(ConfigError, match="stream"):
        simulate(SHORT, make_controller("pd", SHORT.vehicle), stream={"window_s": 1.0})


def test_a_window_longer_than_the_run_is_refused_like_the_log():
    result = simulate(SHORT, make_controller("pd", SHORT.vehicle), stream=stream_spec(steady_window_s=3.0))
    with pytest.raises(ConfigError, match="window"):
        method_metrics(result, steady_window_s=3.0)
    with pytest.raises(ConfigError, match="window"):
        stream_metrics(result)


def test_memory_of_a_1000_s_metrics_only_run_does_not_grow_with_its_length():
    # the measure is trusted on a known case first: the full 2 s log (2001 rows of the
    # simulator's six log arrays) must show in the tracemalloc peak
    controller = make_controller("pd", SHORT.vehicle)
    row = L.NX + len(controller.state_names) + 3 + controller.n_signals + L.NAUX + L.NY
    simulate_quietly(SHORT, controller, log_every=None)            # compiled before measuring

    def peak_bytes(scenario, log_every):
        tracemalloc.start()
        outcome = simulate_quietly(scenario, controller, log_every=log_every)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert outcome.ok
        return peak

    assert peak_bytes(SHORT, 1) > 8 * (SHORT.n_steps + 1) * row
    short = peak_bytes(SHORT, None)
    long = peak_bytes(build_scenario("paper", duration_s=1000.0), None)
    # a full log of the 1000 s run would be 1e6 samples x 106 signals x 8 B = 850 MB
    assert long < 2e6 and long < short + 0.5e6
