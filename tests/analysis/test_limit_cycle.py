"""The limit-cycle detector on signals whose answer is known.

Known-answer checks: a sinusoid in noise (its frequency), and an ideal relay around
``K/(s(s+1)(s+2))``, whose oscillation the describing function predicts at the phase crossover of
the plant (-180 deg at omega = sqrt(2) rad/s) with amplitude ``4 M |G(j omega)| / pi``. A decaying
and a settled run must give no detection.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal as sps

from analysis.limit_cycle import describe, detect_limit_cycle
from safeio.errors import ConfigError


def relay_loop(K=2.0, M=1.0, dt=1e-3, t_end=80.0):
    """An ideal relay u = -M sign(y) around G = K / (s (s+1) (s+2)), by exact zero-order-hold
    steps of the plant (the relay's output is constant over each step of ``dt``)."""
    A, B, C, D = sps.tf2ss([K], [1.0, 3.0, 2.0, 0.0])
    Ad, Bd, Cd, _, _ = sps.cont2discrete((A, B, C, D), dt, method="zoh")
    n = int(round(t_end / dt)) + 1
    x = np.array([0.0, 0.0, 0.1 / K])   # a small initial output starts the oscillation
    y = np.empty(n)
    for k in range(n):
        y[k] = (Cd @ x).item()
        u = -M if y[k] > 0.0 else M
        x = Ad @ x + Bd[:, 0] * u
    return np.arange(n) * dt, y


def test_relay_loop_frequency_matches_the_describing_function():
    """Known-answer check: the relay loop's oscillation frequency is the describing function's
    prediction (phase of G = -180 deg) within 5 %, its amplitude near 4 M |G| / pi."""
    K, M = 2.0, 1.0
    t, y = relay_loop(K, M)
    w180 = math.sqrt(2.0)                                # angle of 1/(jw (jw+1) (jw+2)) = -180 deg
    gain = K / (w180 * abs(1j * w180 + 1.0) * abs(1j * w180 + 2.0))
    cycle = detect_limit_cycle(t, y, amplitude_floor=1e-3)
    assert cycle is not None
    f_df = w180 / (2.0 * math.pi)
    assert cycle.frequency_hz == pytest.approx(f_df, rel=0.05)
    assert cycle.amplitude == pytest.approx(4.0 * M * gain / math.pi, rel=0.15)
    assert cycle.concentration > 0.95 and cycle.decay_ratio == pytest.approx(1.0, abs=0.02)


@settings(max_examples=25, deadline=None)
@given(f=st.floats(2.0, 40.0), amplitude=st.floats(0.1, 10.0), phase=st.floats(0.0, 2 * math.pi),
       seed=st.integers(0, 2**31 - 1))
def test_sinusoid_in_noise_frequency_within_one_percent(f, amplitude, phase, seed):
    """Known-answer check: a sinusoid with noise at 10 % of its amplitude, its frequency within 1 %."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 20.0, 1e-3)
    x = amplitude * np.sin(2 * math.pi * f * t + phase) + 0.1 * amplitude * rng.standard_normal(t.size)
    cycle = detect_limit_cycle(t, x, amplitude_floor=0.01)
    assert cycle is not None
    assert cycle.frequency_hz == pytest.approx(f, rel=0.01)
    assert cycle.amplitude == pytest.approx(amplitude, rel=0.25)
    assert cycle.window_s == pytest.approx((0.5 * t[-1], t[-1]))


def test_forced_response_is_removed_by_the_highpass():
    """A slow forced sinusoid (0.16 Hz) plus a 14 Hz oscillation: with the high-pass the 14 Hz
    one is found; without it only the slow one could be."""
    t = np.arange(0.0, 20.0, 1e-3)
    x = 5.0 * np.sin(2 * math.pi * 0.16 * t) + 0.5 * np.sin(2 * math.pi * 14.0 * t)
    cycle = detect_limit_cycle(t, x, highpass_hz=1.0)
    assert cycle is not None and cycle.frequency_hz == pytest.approx(14.0, rel=0.01)
    assert detect_limit_cycle(t, 5.0 * np.sin(2 * math.pi * 0.16 * t), highpass_hz=1.0,
                              amplitude_floor=0.05) is None


def test_decaying_oscillation_is_not_a_limit_cycle():
    t = np.arange(0.0, 20.0, 1e-3)
    x = np.exp(-0.5 * t) * np.sin(2 * math.pi * 3.0 * t)
    assert detect_limit_cycle(t, x) is None


def test_settled_run_is_not_a_limit_cycle():
    """A step response of a damped second-order loop that settles, then only sensor-like noise:
    no consistent period and no detection."""
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 20.0, 1e-3)
    _, y = sps.step(([25.0], [1.0, 7.0, 25.0]), T=t)
    y = y + 1e-4 * rng.standard_normal(t.size)
    assert detect_limit_cycle(t, y) is None
    assert detect_limit_cycle(t, y, amplitude_floor=1e-3) is None


def test_white_noise_is_not_a_limit_cycle():
    """Noise spreads its power over the band: its share near any peak is what white noise puts
    there, well under the excess required."""
    rng = np.random.default_rng(2)
    t = np.arange(0.0, 20.0, 1e-3)
    assert detect_limit_cycle(t, rng.standard_normal(t.size)) is None
    assert detect_limit_cycle(t, rng.standard_normal(t.size), highpass_hz=1.0) is None


def test_amplitude_floor_rejects_a_small_oscillation():
    t = np.arange(0.0, 20.0, 1e-3)
    x = 1e-3 * np.sin(2 * math.pi * 5.0 * t)
    assert detect_limit_cycle(t, x, amplitude_floor=1e-2) is None
    assert detect_limit_cycle(t, x, amplitude_floor=1e-4) is not None


def test_fraction_at_rate_limit_of_a_sinusoid():
    """Known answer: the rate of A sin(w t) is at least (1 - tol) of its peak A w for a fraction
    (2/pi) acos(1 - tol) of the time."""
    f, A, tol = 5.0, 2.0, 0.05
    w = 2 * math.pi * f
    t = np.arange(0.0, 20.0, 1e-4)
    x, rate = A * np.sin(w * t), A * w * np.cos(w * t)
    cycle = detect_limit_cycle(t, x, rate=rate, rate_limit=A * w, position_limit=A, limit_tolerance=tol)
    expected = 2.0 / math.pi * math.acos(1.0 - tol)
    assert cycle.fraction_at_rate_limit == pytest.approx(expected, rel=0.01)
    assert cycle.fraction_at_position_limit == pytest.approx(expected, rel=0.01)
    flags = np.abs(rate) > 0.5 * A * w
    cycle = detect_limit_cycle(t, x, rate=rate, at_rate_limit=flags)
    assert cycle.fraction_at_rate_limit == pytest.approx(2.0 / 3.0, rel=0.01)
    assert cycle.rate_peak == pytest.approx(A * w, rel=1e-6)
    assert describe(cycle, "rad", 1.0).startswith("limit cycle at 5.0 Hz, amplitude 2 rad")
    assert describe(None) == "none"


T = np.linspace(0.0, 1.0, 101)


@pytest.mark.parametrize("kwargs, field", [
    ({"t": T[::-1]}, "t"),
    ({"signal": np.full(101, np.nan)}, "signal"),
    ({"signal": np.zeros(50)}, "signal"),
    ({"window": (0.5, 2.0)}, "window"),
    ({"window": "late"}, "window"),
    ({"amplitude_floor": -1.0}, "amplitude_floor"),
    ({"min_cycles": 1}, "min_cycles"),
    ({"concentration_min": 0.0}, "concentration_min"),
    ({"band": -0.1}, "band"),
    ({"limit_tolerance": 1.0}, "limit_tolerance"),
    ({"highpass_hz": 80.0}, "highpass_hz"),
    ({"rate": np.zeros(101), "rate_limit": 0.0}, "rate_limit"),
    ({"rate": np.zeros(7)}, "rate"),
])
def test_bad_input_names_the_field(kwargs, field):
    args = {"t": T, "signal": np.sin(20 * T)} | kwargs
    with pytest.raises(ConfigError) as err:
        detect_limit_cycle(args.pop("t"), args.pop("signal"), **args)
    assert err.value.field == field
