"""Margins by simulation (analysis.simulated_margins): the bisection and the convergence criterion on
known answers, then LQR's simulated margins against its linear ones."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis.convergence_criterion import NEAR_THRESHOLD, criterion_slack, near_threshold
from analysis.simulated_margins import (MarginSpec, bisect, channel_margin, compare, converges, linear_reference,
                                        operating_command)
from hmv.registry import make_controller
from nonlinear.result import SimResult
from nonlinear.vehicle import VehicleModel
from safeio.errors import ConfigError


def test_bisection_finds_a_known_boundary_within_half_its_tolerance():
    out = bisect(lambda x: x < 0.3, 0.0, 1.0, 1e-3)
    assert abs(out["margin"] - 0.3) <= 0.5e-3
    assert out["bracket"][0] < 0.3 <= out["bracket"][1] and out["bracket"][1] - out["bracket"][0] <= 1e-3
    down = bisect(lambda g: g > -17.3, 0.0, -40.0, 0.1)        # a downward search
    assert abs(down["margin"] + 17.3) <= 0.05
    assert bisect(lambda x: True, 0.0, 1.0, 1e-3)["margin"] is None      # beyond the range: no number
    assert bisect(lambda x: False, 0.0, 1.0, 1e-3)["note"] == "the unperturbed loop does not converge"


def _toy(boundary, slack_of):
    """A bisection of the toy loop converging below ``boundary`` on [0, 1] to 1e-3, with its
    slack ``slack_of(x)`` and the values the slack was asked for."""
    asked = []

    def slack(x):
        asked.append(x)
        return slack_of(x)

    return bisect(lambda x: x < boundary, 0.0, 1.0, 1e-3, slack=slack), asked


def test_a_bisection_flags_a_margin_whose_bracket_end_sits_within_the_fraction():
    """The slack of the toy criterion is 0.5 or 2 NEAR_THRESHOLD in magnitude on either side of
    the boundary: within the fraction the margin is flagged, beyond it not; the slacks are those
    of the final bracket's ends, asked for those two values only, and the margin, bracket and
    number of runs are those of the bisection without a slack."""
    plain = bisect(lambda x: x < 0.3, 0.0, 1.0, 1e-3)
    assert plain["slack"] is None and plain["near_threshold"] is None
    for size, near in ((0.5 * NEAR_THRESHOLD, True), (2.0 * NEAR_THRESHOLD, False)):
        out, asked = _toy(0.3, lambda x, size=size: size if x < 0.3 else -size)
        assert out["near_threshold"] is near
        assert out["slack"] == [size, -size] and asked == out["bracket"]
        assert {k: out[k] for k in plain} == {**plain, "slack": out["slack"], "near_threshold": near}
    # one end only within the fraction (a criterion sharp on the stable side): flagged
    out, _ = _toy(0.3, lambda x: 1.0 if x < 0.3 else -0.1 * NEAR_THRESHOLD)
    assert out["near_threshold"] is True
    # a slack linear in the distance to the boundary: flagged exactly when an end is within
    for slope in (1.0, 10.0, 1e3):
        out, _ = _toy(0.3, lambda x, slope=slope: slope * (0.3 - x))
        ends = [slope * (0.3 - e) for e in out["bracket"]]
        assert out["slack"] == ends and out["near_threshold"] == any(abs(e) < NEAR_THRESHOLD for e in ends)
    # no margin: the slack of the end there is (beyond the range: the far end's)
    beyond, asked = _toy(2.0, lambda x: 0.5 * NEAR_THRESHOLD)
    assert beyond["margin"] is None and beyond["slack"] == [0.5 * NEAR_THRESHOLD, None] and asked == [1.0]
    assert beyond["near_threshold"] is True
    unconverged, asked = _toy(-1.0, lambda x: -1.0)
    assert unconverged["slack"] is None and unconverged["near_threshold"] is False and asked == []


def test_a_margin_and_its_bracket_are_those_of_the_criterion_without_the_slack():
    """channel_margin's bisection on real runs: the same margin, bracket and runs as a bisection of
    the criterion alone (converges on the same perturbed runs), and its slacks those of the
    bracket ends' runs, the stable one converged (>= 0) and the unstable one not."""
    from analysis.convergence_criterion import residual_rate
    from analysis.simulated_margins import perturbed_run

    nominal = VehicleModel()
    spec = MarginSpec(delay_tolerance_s=0.02, duration_s=3.0)
    controller = make_controller("pd", nominal)
    u_star = operating_command(controller, nominal, spec)
    found = channel_margin(("delay", 1), "pd", {}, nominal, spec, u_star)

    def run(delay_s):
        return perturbed_run(controller, nominal, spec, 1, u_star, delay_s=delay_s, duration_s=3.0)

    residual = residual_rate(run(0.0).result, 1)

    def plain(delay_s):
        outcome = run(delay_s)
        return outcome.ok and converges(outcome.result, 1, spec.floor, residual)

    alone = bisect(plain, 0.0, spec.delay_max_s, spec.delay_tolerance_s)
    assert found["margin"] is not None
    assert [found[k] for k in ("margin", "bracket", "runs", "note")] == \
        [alone[k] for k in ("margin", "bracket", "runs", "note")]
    stable, unstable = found["slack"]
    assert stable >= 0.0 and (unstable is None or unstable < 0.0)
    outcome = run(found["bracket"][0])
    assert stable == criterion_slack(outcome.result, 1, spec.floor, residual)
    assert found["near_threshold"] == near_threshold(found["slack"])


def _run(rate, saturated=None):
    t = np.arange(rate.size) * 1e-3
    zero = np.zeros_like(rate)
    flags = zero if saturated is None else saturated
    signals = {"p": rate, "q": zero, "r": zero, "sat_a": flags, "sat_e": zero, "sat_r": zero}
    return SimResult(t, signals, {k: "1" for k in signals}, {})


def test_convergence_criterion_on_known_signals():
    t = np.arange(8000) * 1e-3
    wave = np.sin(2 * math.pi * 3.0 * t)
    assert converges(_run(np.exp(-0.3 * t) * wave), 0, 0.01)          # decaying: converges
    assert not converges(_run(np.exp(0.05 * t) * wave), 0, 0.01)      # slowly growing: does not
    limit_cycle = np.minimum(np.exp(1.0 * t), 50.0) * wave
    saturated = (t > 4.0).astype(float)
    assert not converges(_run(limit_cycle, saturated), 0, 0.01)        # grown into saturation
    chatter = np.exp(-2.0 * t) * wave + 1e-4 * np.sign(np.sin(2 * math.pi * 500 * t)) * (1 + 0.5 * (t > 7.0))
    assert converges(_run(chatter), 0, 0.01)                           # a small switching limit cycle


def test_margin_spec_rejects_bad_values():
    with pytest.raises(ConfigError, match="margins.delay_tolerance_s"):
        MarginSpec(delay_tolerance_s=-1e-3)
    with pytest.raises(ConfigError, match="margins.floor"):
        MarginSpec(floor=2.0)


@pytest.fixture(scope="module")
def lqr_case():
    nominal = VehicleModel()
    spec = MarginSpec(sweep_deg=15.0)
    controller = make_controller("lqr", nominal)
    return nominal, spec, controller, operating_command(controller, nominal, spec), \
        linear_reference(controller, nominal, spec)


@pytest.mark.parametrize("kind, channel, key", [("delay", 1, "delay_margin_s"), ("gain_up", 0, "gain_margin_db")])
def test_lqr_simulated_margin_matches_the_linear_margin(lqr_case, kind, channel, key):
    """Within half the bisection tolerance plus the linearisation allowance, against the linear loop
    with the simulator's hold of the command over a step (delay dt/2)."""
    nominal, spec, _, u_star, reference = lqr_case
    found = channel_margin((kind, channel), "lqr", {}, nominal, spec, u_star)
    name = found["channel"]
    simulated = {"channels": {name: {key: found["margin"]}}}
    row = compare(simulated, reference, spec)[name][key]
    assert row["within"], row
    if kind == "delay":   # the hold accounts for dt/2 of the difference to the plain linear margin
        assert reference[name]["linear"][key] - reference[name]["with_hold"][key] == pytest.approx(0.5 * spec.dt_s,
                                                                                                   rel=1e-6)


def test_pd_delay_margin_matches_its_analytic_loop():
    """Known answer: the computed-torque PD on the nominal plant leaves, at the plant input, the loop
    L(s) = (k_d s + k_p) / s^2 times the 25 Hz actuator and the step's hold (delay dt/2). Its
    crossover w_c solves w^4 = k_d^2 w^2 + k_p^2, its phase margin is atan(k_d w_c / k_p), and the
    delay margin is (that phase margin - the actuator's phase lag at w_c) / w_c - dt/2."""
    nominal, spec = VehicleModel(), MarginSpec(sweep_deg=15.0)
    k_p, k_d = 4.0, 4.0
    controller = make_controller("pd", nominal, k_p=k_p, k_d=k_d)
    w_c = math.sqrt(0.5 * (k_d**2 + math.sqrt(k_d**4 + 4 * k_p**2)))
    w_n, zeta = 2 * math.pi * nominal.actuator_freq_hz, nominal.actuator_damping
    actuator_lag = math.atan2(2 * zeta * w_c / w_n, 1 - (w_c / w_n) ** 2)
    expected = (math.atan(k_d * w_c / k_p) - actuator_lag) / w_c - 0.5 * spec.dt_s
    u_star = operating_command(controller, nominal, spec)
    found = channel_margin(("delay", 1), "pd", {"k_p": k_p, "k_d": k_d}, nominal, spec, u_star)
    assert abs(found["margin"] - expected) <= 0.5 * spec.delay_tolerance_s + 0.01 * expected


def test_the_table_in_one_pool_equals_one_study_per_method():
    """margins_table runs every method's bisections as one list of jobs: each is the same
    deterministic computation, so every method's margins and bisection details equal those of
    its own study; the scheduled linear controllers carry the linear comparison."""
    from analysis.margins_table import margins_table
    from analysis.simulated_margins import simulated_margins

    nominal = VehicleModel()
    spec = MarginSpec(delay_tolerance_s=0.02, gain_tolerance_db=6.0, duration_s=3.0, slow_duration_s=6.0)
    table = margins_table(["pd", "lqr"], nominal, spec, workers=2)
    for name in ("pd", "lqr"):
        alone = simulated_margins(name, nominal, spec, workers=1)
        assert {k: v for k, v in table[name].items() if k not in ("time_s", "linear")} == \
            {k: v for k, v in alone.items() if k != "time_s"}
    assert "linear" in table["lqr"] and "linear" not in table["pd"]


def _measurement(gains, cycles):
    """A bandwidth measurement of one amplitude whose three channels have these |S| points."""
    freqs = [10.0 * 2 ** k for k in range(len(gains))]
    channel = {"frequencies_rad_s": freqs, "S": {"gain": gains}, "limit_cycles": cycles}
    return {"status": "ok", "amplitudes": [{"amplitude_Nm": 5.0, "channels": {ch: channel for ch in
                                                                              ("roll", "pitch", "yaw")}}]}


def test_robustness_summary_reads_the_runs_it_is_given():
    """Known answers from given studies: the peak |S| is the largest measurable point (2.5 at
    40 rad/s; modulus margin 0.4), a measurement whose windows hold limit cycles reports their
    median frequency, the delay margin is compared with the computer's delay, and a method that
    was not flown says so."""
    from analysis.margins_table import robustness_summary

    cycle = {"frequency_hz": 14.0, "amplitude_Nm": 3.0}
    bandwidth = {"ptadp": {"sweeps_deg": [10.0, 15.0], "margins": None,
                           "points": [None, _measurement([0.5, None, 2.5, 1.1], [None] * 4)]},
                 "lqr": {"sweeps_deg": [15.0], "points": [_measurement([0.3, 1.2, 1.0], [None] * 3)],
                         "margins": {"points": [{"sigma_deg": 15.0, "disk_margin": 0.9,
                                                 "disk_margin_note": None}]}}}
    realistic = {"ptadp": {"sweeps_deg": [15.0], "margins": None,
                           "points": [_measurement([None, None, 0.9], [cycle, dict(cycle, frequency_hz=15.0),
                                                                        cycle])]}}
    margins = {"ptadp": {"channels": {ch: {"delay_margin_s": 3e-3, "gain_margin_db": 10.0,
                                           "gain_reduction_margin_db": None} for ch in ("roll", "pitch", "yaw")}}}
    flight = {"methods": {"ptadp": {"realistic": {"status": "ok", "limit_cycles": {
        "roll": None, "pitch": {"frequency_hz": 14.2}, "yaw": None}}}}}
    def entry(delays, total, note=None):
        return {"delay_margin_total_s": total, "delay_note": note,
                "channels": {ch: {"delay_margin_s": d, "notes": {"delay": None if d else note}}
                             for ch, d in zip(("roll", "pitch", "yaw"), delays)}}

    unconverged = "the unperturbed loop does not converge"
    implementation = {"members": [{"variant": "printed", **entry((None, None, 2e-3), None, unconverged)},
                                  {"variant": "implicit", **entry((1.0, 1.0, 1.0), 1.0)}],
                      "baselines": [{"controller": "lqr", **entry((0.066, 0.126, 0.124), 0.0659)}]}
    out = robustness_summary(["ptadp", "lqr", "pd"], bandwidth=bandwidth, bandwidth_realistic=realistic,
                             margins=margins, flight=flight, ideal_limit_cycles={"ptadp": {
                                 "roll": None, "pitch": None, "yaw": None}},
                             computer_delay_s=4e-3, sweep_deg=15.0, implementation=implementation)
    pt = out["methods"]["ptadp"]["channels"]["pitch"]
    assert pt["peak_S"]["peak"] == 2.5 and pt["peak_S"]["frequency_rad_s"] == 40.0
    assert pt["peak_S"]["modulus_margin"] == pytest.approx(0.4) and pt["peak_S"]["points"] == 3
    assert pt["peak_S_realistic"]["limit_cycle_hz"] == 14.0 and pt["peak_S_realistic"]["limit_cycle_windows"] == 3
    assert pt["delay_margin_over_computer_delay"] == pytest.approx(0.75)
    assert pt["limit_cycle_realistic"] == {"frequency_hz": 14.2} and pt["limit_cycle_ideal"] is None
    assert out["methods"]["lqr"]["disk_margin"] == 0.9 and out["methods"]["ptadp"]["disk_margin"] is None
    lqr = out["methods"]["lqr"]["channels"]["roll"]
    assert lqr["simulated"] is False and lqr["limit_cycle_realistic"] == "not flown"
    assert out["methods"]["pd"]["channels"]["yaw"]["peak_S"] is None
    # with the realistic computer: PT-ADP is the printed member, a baseline its own row
    assert out["methods"]["lqr"]["delay_margin_realistic_all_s"] == 0.0659 and lqr["delay_margin_realistic_s"] == 0.066
    printed = out["methods"]["ptadp"]
    assert printed["delay_margin_realistic_all_s"] is None and printed["delay_margin_realistic_all_note"] == unconverged
    assert [printed["channels"][ch]["delay_margin_realistic_s"] for ch in ("roll", "pitch", "yaw")] == [None, None, 2e-3]
    assert out["methods"]["pd"]["realistic_simulated"] is False and out["methods"]["lqr"]["realistic_simulated"]
