"""Tests of analysis.bandwidth: the measured input sensitivity and bandwidths.

Known answers first: the crossings of a first-order high-pass (|S| crosses -3 dB exactly at its
corner), the noise estimate on white noise of known variance, and the linear S_i, T_i of LQR
(python-control on the same linearised loop), which the measurement on the nonlinear model must
reproduce. Then PT-ADP, whose answer is not known: the result must not depend on the settling
time or the number of periods, and a point below the signal-to-noise threshold is never a number.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis.bandwidth import (BandwidthSpec, grid_from_linear, linear_reference,
                                measure_bandwidth, validation)
from analysis.line_fit import LEVEL_3DB, first_upward_crossing, gain_points, last_downward_crossing, line_noise
from analysis.runs import cached_controller
from nonlinear.scenario import FlightComputer
from nonlinear.vehicle import VehicleModel
from safeio.errors import ConfigError

CHANNELS = ("roll", "pitch", "yaw")


@pytest.fixture(scope="module")
def nominal():
    return VehicleModel()


def test_crossings_of_a_first_order_loop_are_its_corner():
    """S = s/(s + a), T = a/(s + a): |S| rises through -3 dB, |T| falls through it, both at w = a."""
    a = 12.0
    w = np.geomspace(0.5, 500.0, 60)
    S, T = np.abs(1j * w / (1j * w + a)), np.abs(a / (1j * w + a))
    ok = [True] * w.size
    # -3 dB is the factor L = 10^(-3/20), a hair above 1/sqrt(2): |S| = L at a L / sqrt(1 - L^2)
    rise = a * LEVEL_3DB / math.sqrt(1.0 - LEVEL_3DB**2)
    assert first_upward_crossing(w, S, ok)[0] == pytest.approx(rise, rel=2e-3)
    assert last_downward_crossing(w, T, ok)[0] == pytest.approx(a * a / rise, rel=2e-3)
    # a crossing is never interpolated across a point that is not measurable
    k = int(np.searchsorted(w, a))
    gap = [j not in (k - 1, k) for j in range(w.size)]
    value, note = first_upward_crossing(w, S, gap)
    assert value is None and "not measurable" in note
    # not bracketed: a bound, not a number
    assert first_upward_crossing(w[w > a], S[w > a], ok[:int(np.sum(w > a))])[0] is None
    assert last_downward_crossing(w[w < a], T[w < a], ok[:int(np.sum(w < a))])[1].startswith("above -3 dB")


def test_line_noise_of_white_noise_is_its_bin_amplitude():
    """White noise of variance s^2 over N samples: a fitted sine/cosine pair has E[A^2] = 4 s^2 / N."""
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 4.0, 1e-3)
    sigma, line = 3.0, 40.0
    estimates = [line_noise(t, sigma * rng.standard_normal(t.size), line, [line], 4.0) ** 2 for _ in range(40)]
    assert np.mean(estimates) == pytest.approx(4 * sigma**2 / t.size, rel=0.15)


def test_points_below_the_threshold_are_not_numbers():
    G = np.array([-0.99 + 0.0j, -0.5 + 0.2j, 0.3 - 0.1j])
    noise = np.array([0.05, 0.0001, 0.2])
    for which in ("S", "T"):
        p = gain_points(G, noise, which, snr_min=10.0)
        for k, snr in enumerate(p["snr"]):
            if snr < 10.0:
                assert p["gain"][k] is None and p["interval"][k] is None and p["phase_deg"][k] is None
                assert not p["measurable"][k]
            else:
                lo, hi = p["interval"][k]
                assert lo < p["gain"][k] < hi
    assert gain_points(G, noise, "S", 10.0)["gain"][0] is None   # |S| = 0.01 against a noise of 0.05


@pytest.mark.parametrize("bad", [{"amplitudes_Nm": (0.0,)}, {"periods": 5}, {"frequency_max_rad_s": 800.0},
                                 {"frequency_min_rad_s": 10.0, "frequency_max_rad_s": 5.0}, {"points": 2}])
def test_spec_rejects_bad_input(bad):
    with pytest.raises(ConfigError):
        BandwidthSpec(**bad)


@pytest.mark.parametrize("bad", [{"surface_rate_limit_deg_s": 0.0}, {"surface_rate_limit_deg_s": float("nan")},
                                 {"flight_computer": {"sample_time_s": 1.5e-3}},
                                 {"flight_computer": {"sample_time_s": 5e-3}},   # 500 rad/s > pi / (2 T_s)
                                 {"flight_computer": {"delay_s": -1e-3}}, {"flight_computer": 3}])
def test_spec_rejects_a_bad_flight_computer(bad):
    with pytest.raises((ConfigError, ValueError)) as info:
        BandwidthSpec(**bad)
    assert any(name in str(info.value) for name in ("surface_rate_limit", "sample_time", "delay", "flight_computer",
                                                    "frequency_max"))


def test_a_computer_at_every_step_is_the_ideal_one(nominal):
    """T_s = dt, no delay, exact sensors, continuous update: the same measurement to the bit."""
    spec = BandwidthSpec(sweep_deg=15.0, amplitudes_Nm=(5.0,), points=3, frequency_min_rad_s=20.0,
                         frequency_max_rad_s=200.0, min_window_s=0.5)
    ideal = measure_bandwidth("ptadp", nominal, spec, workers=1)
    stepped = measure_bandwidth("ptadp", nominal, BandwidthSpec(**{**vars(spec), "flight_computer": FlightComputer(
        sample_time_s=spec.dt_s)}), workers=1)
    assert ideal["amplitudes"] == stepped["amplitudes"]


def test_delayed_linear_reference_tends_to_the_undelayed_one(nominal):
    """The exact delayed loop (numpy, per frequency) at a 1e-12 s delay equals python-control's
    undelayed frequency response: the two evaluation paths agree."""
    from lpv.analysis.margins import input_sensitivities

    table = cached_controller("lqr", nominal, {}).pack()
    w = np.geomspace(5.0, 500.0, 7)
    S0, T0 = input_sensitivities(nominal, table, 15.0, w)
    S1, T1 = input_sensitivities(nominal, table, 15.0, w, delay_s=1e-12)
    assert np.max(np.abs(S1 - S0)) < 1e-8 and np.max(np.abs(T1 - T0)) < 1e-8
    S4, _ = input_sensitivities(nominal, table, 15.0, w, delay_s=4e-3)
    assert np.max(np.abs(S4 - S0)) > 0.05     # and a 4 ms delay is visible


def test_lqr_measurement_with_a_delay_matches_the_delayed_linear_loop(nominal):
    """Known answer with a realistic computer's delay: on LQR with a 4 ms sensor-to-command delay
    the measured |S_i|, |T_i| equal the exact delayed linear loop within 5 %, and omega_B within 5 %;
    the delay moves the gains by more than that, so the check can tell a delayed loop from an
    undelayed one."""
    spec = BandwidthSpec(sweep_deg=15.0, amplitudes_Nm=(5.0,), points=8, frequency_min_rad_s=4.0,
                         frequency_max_rad_s=300.0, min_window_s=1.0, flight_computer=FlightComputer(delay_s=4e-3))
    measured = measure_bandwidth("lqr", nominal, spec, workers=2)
    lqr = cached_controller("lqr", nominal, {})
    result = validation(measured, linear_reference(nominal, lqr, spec))
    undelayed = validation(measured, linear_reference(nominal, lqr, BandwidthSpec(**{**vars(spec),
                                                                                    "flight_computer": FlightComputer()})))
    for ch in CHANNELS:
        error = result["errors"][0]["channels"][ch]
        assert error["points"] >= 12, ch
        assert error["max_gain_error"] < 0.05, ch
        assert error["omega_B_error"] < 0.05, ch
    assert max(undelayed["errors"][0]["channels"][ch]["max_gain_error"] for ch in CHANNELS) > 0.1


def test_crossing_on_the_fit_of_a_coarse_grid(nominal):
    """Known answer for the interpolation alone: LQR's exact linear |S_i| and |T_i| sampled on the
    report's coarse grid (10 points over 5-300 rad/s, a factor 1.58 apart) give omega_B and
    omega_BT within 0.5 % of the crossings on a 4000-point grid (measured at most 0.37 %, pitch S;
    a straight line between the two bracketing points was 2.9 % off), and a first-order loop on
    12 points over 3 decades (a factor 1.87 apart) gives its crossing within 0.2 % (0.11 %)."""
    spec = BandwidthSpec(sweep_deg=15.0, amplitudes_Nm=(5.0,), points=10, frequency_max_rad_s=300.0)
    ref = linear_reference(nominal, cached_controller("lqr", nominal, {}), spec)
    grid = spec.grid()
    for i, ch in enumerate(CHANNELS):
        ok = [True] * spec.points
        w_B = first_upward_crossing(grid[i], np.array(ref[ch]["S_gain"]), ok)[0]
        w_BT = last_downward_crossing(grid[i], np.array(ref[ch]["T_gain"]), ok)[0]
        assert w_B == pytest.approx(ref[ch]["omega_B_rad_s"], rel=5e-3), ch
        assert w_BT == pytest.approx(ref[ch]["omega_BT_rad_s"], rel=5e-3), ch
    a, w = 12.0, np.geomspace(0.5, 500.0, 12)
    rise = a * LEVEL_3DB / math.sqrt(1.0 - LEVEL_3DB**2)
    assert first_upward_crossing(w, np.abs(1j * w / (1j * w + a)), [True] * 12)[0] == pytest.approx(rise, rel=2e-3)


def test_lqr_measurement_matches_the_linear_loop(nominal):
    """On LQR (a linear loop) the measured |S_i|, |T_i| equal python-control's within 5 % at every
    measurable frequency (measured at most 1.1 %), omega_B within 1 % (measured at most 0.60 %,
    roll) and omega_BT within 1.5 % (at most 1.26 %, roll), per channel: the crossings are found
    on the fit of the measured points, whose own gain errors (about 1 %) are then what is left."""
    spec = BandwidthSpec(sweep_deg=15.0, amplitudes_Nm=(5.0,), points=10, frequency_max_rad_s=300.0,
                         min_window_s=1.0)
    measured = measure_bandwidth("lqr", nominal, spec, workers=2)
    result = validation(measured, linear_reference(nominal, cached_controller("lqr", nominal, {}), spec))
    for ch in CHANNELS:
        error = result["errors"][0]["channels"][ch]
        assert error["points"] >= 15    # most points measurable: the loop is linear, the noise tiny
        assert error["max_gain_error"] < 0.05, ch
        assert error["omega_B_error"] < 0.01, ch
        assert error["omega_BT_error"] < 0.015, ch
        assert result["reference"][ch]["omega_B_rad_s"] is not None


def _omega_B(nominal, **changes):
    spec = BandwidthSpec(sweep_deg=15.0, **changes)
    out = measure_bandwidth("ptadp", nominal, spec, workers=2)
    return {(b["amplitude_Nm"], ch): b["channels"][ch]["omega_B_rad_s"] for b in out["amplitudes"] for ch in CHANNELS}


def _assert_within_5_percent(base: dict, other: dict) -> None:
    for key, value in base.items():
        assert value is not None and other[key] is not None, key
        assert abs(other[key] - value) / value < 0.05, key


@pytest.mark.slow
def test_ptadp_bandwidth_does_not_depend_on_the_settling_time(nominal):
    """PT-ADP at 15 deg sweep, both amplitudes: settling 3 s against 4 s moves omega_B by less than 5 %."""
    _assert_within_5_percent(_omega_B(nominal, settle_s=3.0), _omega_B(nominal, settle_s=4.0))


def test_ptadp_bandwidth_does_not_depend_on_the_periods(nominal):
    """PT-ADP at 15 deg sweep, 20 N m: 10 against 15 periods move omega_B by less than 5 % (the
    minimum window off, so that the periods alone set every window)."""
    _assert_within_5_percent(_omega_B(nominal, amplitudes_Nm=(20.0,), periods=10, min_window_s=0.0),
                             _omega_B(nominal, amplitudes_Nm=(20.0,), periods=15, min_window_s=0.0))


def test_ptadp_points_below_the_threshold_are_flagged(nominal):
    """PT-ADP's switching makes some points unmeasurable at 5 N m: those are flagged, never numbers;
    the others carry a finite gain inside its interval."""
    spec = BandwidthSpec(sweep_deg=15.0, amplitudes_Nm=(5.0,), frequency_min_rad_s=20.0, frequency_max_rad_s=300.0,
                         points=5, min_window_s=1.0)
    out = measure_bandwidth("ptadp", nominal, spec, workers=2)
    flagged = 0
    for c in out["amplitudes"][0]["channels"].values():
        for key in ("S", "T"):
            for snr, gain, interval in zip(c[key]["snr"], c[key]["gain"], c[key]["interval"]):
                if snr < spec.snr_min:
                    flagged += 1
                    assert gain is None and interval is None
                else:
                    assert math.isfinite(gain) and interval[0] <= gain <= interval[1]
    assert flagged > 0


def test_study_bandwidth_command(capsys):
    """``study bandwidth`` prints the measurement and, for LQR, its errors against the linear loop;
    bad input exits 2 with one line."""
    import json

    from workbench.cli import main

    argv = ["study", "bandwidth", "--controller", "lqr", "--amplitude-nm", "5", "--points", "4",
            "--frequency-range", "5", "40", "--min-window-s", "0"]
    assert main(argv + ["--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert [b["amplitude_Nm"] for b in report["amplitudes"]] == [5.0]
    for ch in CHANNELS:
        assert report["linear"]["errors"][0]["channels"][ch]["max_gain_error"] < 0.05
    assert main(argv + ["--periods", "5"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.strip().splitlines()) == 1 and "periods" in err
    assert main(argv + ["--json", "--flight-computer", "realistic"]) == 0
    realistic = json.loads(capsys.readouterr().out)
    assert realistic["spec"]["flight_computer"]["sample_time_s"] == 2e-3 and "linear" not in realistic
    assert realistic["spec"]["surface_rate_limit_deg_s"] > 0


def _reference(omega_B):
    return {ch: {"omega_B_rad_s": w} for ch, w in zip(CHANNELS, omega_B)}


@pytest.mark.parametrize("omega_B, points", [
    ((3.06, 2.42, 2.09), 12),     # lpv_ref9's linear estimates: below the default 5 rad/s
    ((14.1, 7.05, 7.02), 12),     # lqr's
    ((3.08, 2.47, 2.09), 5),      # lpv_ref9's on the quick report's coarse grid
])
def test_a_grid_reaches_down_to_the_linear_estimate_by_its_own_steps(omega_B, points):
    spec = BandwidthSpec(points=points, frequency_min_rad_s=5.0, frequency_max_rad_s=500.0)
    wider = grid_from_linear(spec, _reference(omega_B))
    old, new = spec.grid(), wider.grid()
    step = (500.0 / 5.0) ** (1 / (points - 1))
    # every channel's lowest line (pitch and yaw a third and two thirds of a step above roll's)
    # reaches 0.7 of its own estimate, and one step less would leave one of them above it
    reach = [0.7 * w / new[i, 0] for i, w in enumerate(omega_B)]
    assert min(reach) >= 1.0 and min(reach) < step
    assert new[:, -spec.points:] == pytest.approx(old, rel=1e-12)   # old lines kept, same step
    assert wider.frequency_max_rad_s == spec.frequency_max_rad_s


@pytest.mark.parametrize("omega_B", [(20.0, 30.0, 40.0), (None, None, None)])
def test_a_grid_already_below_the_estimate_or_without_one_is_kept(omega_B):
    spec = BandwidthSpec(points=12, frequency_min_rad_s=5.0, frequency_max_rad_s=500.0)
    assert grid_from_linear(spec, _reference(omega_B)) is spec


def test_the_extended_grid_brackets_the_linear_crossing_of_lpv_ref9(nominal):
    """lpv_ref9's linear |S| crosses -3 dB near 2-3 rad/s: on the default grid (from 5 rad/s) it is
    already above at the lowest line; on the extended one the lowest line of each channel is
    below -3 dB, so the crossing lies inside the grid."""
    c = cached_controller("lpv_ref9", nominal, {})
    spec = BandwidthSpec(points=12)
    before = linear_reference(nominal, c, spec)
    after = linear_reference(nominal, c, grid_from_linear(spec, before))
    for ch in CHANNELS:
        assert before[ch]["S_gain"][0] > LEVEL_3DB
        assert after[ch]["S_gain"][0] < LEVEL_3DB
