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

from analysis.bandwidth import (LEVEL_3DB, BandwidthSpec, first_upward_crossing, gain_points, last_downward_crossing,
                                line_noise, linear_reference, measure_bandwidth, validation)
from analysis.runs import cached_controller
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


def test_lqr_measurement_matches_the_linear_loop(nominal):
    """On LQR (a linear loop) the measured |S_i|, |T_i| equal python-control's within 5 % at every
    measurable frequency, and omega_B within 5 %, per channel."""
    spec = BandwidthSpec(sigma_deg=15.0, amplitudes_Nm=(5.0,), points=10, frequency_max_rad_s=300.0,
                         min_window_s=1.0)
    measured = measure_bandwidth("lqr", nominal, spec, workers=2)
    result = validation(measured, linear_reference(nominal, cached_controller("lqr", nominal, {}), spec))
    for ch in CHANNELS:
        error = result["errors"][0]["channels"][ch]
        assert error["points"] >= 15    # most points measurable: the loop is linear, the noise tiny
        assert error["max_gain_error"] < 0.05, ch
        assert error["omega_B_error"] < 0.05, ch
        assert result["reference"][ch]["omega_B_rad_s"] is not None


def _omega_B(nominal, **changes):
    spec = BandwidthSpec(sigma_deg=15.0, **changes)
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
    spec = BandwidthSpec(sigma_deg=15.0, amplitudes_Nm=(5.0,), frequency_min_rad_s=20.0, frequency_max_rad_s=300.0,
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
