"""analysis.band_energy: energy split by band and window.

Known answers: cosines on the transform's own frequency grid put exactly A^2 T / 2 each in their
band (the orthonormal cosine transform keeps the sum of squares); sinusoids of whole periods off
that grid land in their band within 1 %; the two bands always add up to the window's energy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from analysis.band_energy import band_energy, located_energy
from safeio.errors import ConfigError

DT = 1e-3


def test_two_cosines_on_the_grid_put_their_exact_energy_in_their_bands():
    n = 20000                                   # 20 s at 1 ms
    t = np.arange(n) * DT
    k_low, k_high = 40, 400                     # omega_k = pi k / (n dt): 6.28 and 62.8 rad/s
    shifted = t + DT / 2.0
    w_low, w_high = math.pi * k_low / (n * DT), math.pi * k_high / (n * DT)
    x = 3.0 * np.cos(w_low * shifted) + 0.5 * np.cos(w_high * shifted)
    e = band_energy(t, x, 20.0)
    T = n * DT
    assert e["low"] == pytest.approx(9.0 * T / 2.0, rel=1e-9)
    assert e["high"] == pytest.approx(0.25 * T / 2.0, rel=1e-9)
    assert e["low"] + e["high"] == pytest.approx(e["total"], rel=1e-12)


def test_sinusoids_of_whole_periods_off_the_grid_land_in_their_bands():
    T = 2.0 * math.pi * 10.0                    # 30 periods of 3 rad/s, 600 of 60 rad/s
    t = np.arange(int(round(T / DT))) * DT
    x = np.sin(3.0 * t) + 0.5 * np.sin(60.0 * t)
    e = band_energy(t, x, 20.0)
    assert e["low"] == pytest.approx(T / 2.0, rel=0.01)
    assert e["high"] == pytest.approx(0.25 * T / 2.0, rel=0.01)


def test_a_trend_does_not_leak_into_the_high_band():
    # a ramp's ends differ: a periodic transform would see a jump and spread it over every frequency
    t = np.arange(10000) * DT
    ramp = 100.0 + 50.0 * t
    e = band_energy(t, ramp, 20.0)
    assert e["high"] < 1e-4 * e["total"]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1e3, 1e3), min_size=2, max_size=300), st.floats(0.1, 5000.0))
def test_the_bands_add_up_to_the_energy(values, cut):
    x = np.asarray(values)
    t = np.arange(x.size) * DT
    e = band_energy(t, x, cut)
    assert e["low"] >= -1e-9 * max(e["total"], 1.0) and e["high"] >= 0.0
    assert e["low"] + e["high"] == pytest.approx(float(np.sum(x * x) * DT), rel=1e-9, abs=1e-12)


def test_a_window_takes_only_its_samples():
    t = np.arange(4001) * DT                    # 0 .. 4 s
    x = np.where(t < 2.0, 1.0, 2.0)
    first, second = band_energy(t, x, 20.0, (0.0, 2.0)), band_energy(t, x, 20.0, (2.0, 4.0))
    assert first["samples"] == 2000 and second["samples"] == 2001          # the last sample kept
    assert first["total"] == pytest.approx(2000 * DT)
    assert second["total"] == pytest.approx(4.0 * 2001 * DT)


T4 = np.arange(5) * DT


@pytest.mark.parametrize("t, x, cut, window, field", [
    (T4, np.ones(4), 20.0, None, "x"),                          # lengths differ
    (T4, np.array([1.0, np.nan, 0, 0, 0]), 20.0, None, "x"),    # not finite
    (np.array([0.0, 1e-3, 3e-3, 4e-3, 5e-3]), np.ones(5), 20.0, None, "t"),   # not uniform
    (T4, np.ones(5), 0.0, None, "cut_rad_s"),
    (T4, np.ones(5), -1.0, None, "cut_rad_s"),
    (T4, np.ones(5), math.nan, None, "cut_rad_s"),
    (T4, np.ones(5), True, None, "cut_rad_s"),
    (T4, np.ones(5), 20.0, (3e-3, 1e-3), "window"),             # inverted
    (T4, np.ones(5), 20.0, (1.0, 2.0), "window"),               # no sample inside
])
def test_bad_input_names_its_field(t, x, cut, window, field):
    with pytest.raises(ConfigError) as err:
        band_energy(t, x, cut, window)
    assert err.value.field == field


class _Run:
    """A logged run's produced moments: three sinusoids and a constant."""

    def __init__(self):
        self.t = np.arange(6001) * DT
        self._signals = {"Mg_x": 10.0 * np.sin(2.0 * self.t), "Mg_y": 4.0 + 0.0 * self.t,
                         "Mg_z": 3.0 * np.sin(80.0 * self.t)}

    def __getitem__(self, name):
        return self._signals[name]


def test_located_energy_splits_each_channel_into_four_parts_that_add_up():
    run = _Run()
    located = located_energy(run, split_s=2.0)
    for channel, name in (("roll", "Mg_x"), ("pitch", "Mg_y"), ("yaw", "Mg_z")):
        parts = located["channels"][channel]
        total = sum(parts[w][b] for w in ("transient", "steady") for b in ("low", "high"))
        assert total == pytest.approx(float(np.sum(run[name] ** 2) * DT), rel=1e-12)
    assert located["channels"]["pitch"]["steady"]["high"] < 1e-9     # a constant: no high band
    yaw = located["channels"]["yaw"]
    assert yaw["steady"]["high"] > 0.99 * (yaw["steady"]["low"] + yaw["steady"]["high"])  # 80 rad/s
    with pytest.raises(ConfigError, match="split_s"):
        located_energy(run, split_s=7.0)
