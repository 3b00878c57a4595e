"""Tests of lpv.analysis.hinf: Hamiltonian H-infinity norm and the Riccati state-feedback level.

Known answers: the resonant peak of a second-order system, slycot's ab13dd on
random stable systems, a dense frequency sweep (the norm is the supremum of
sigma_max over frequency), and the scalar state-feedback problem, whose optimum
is derived by hand: for x' = a x + b u + w, z = [x; u], a < 0, the closed loop
with u = k x has ||T|| = sqrt(1 + k^2) / |a + b k|, minimised at k = b/a, where
it equals 1 / sqrt(a^2 + b^2).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from lpv.analysis.hinf import hinf_norm, hinf_norm_slycot, riccati_gain, state_feedback_level
from safeio.errors import ConfigError


def _random_stable(seed):
    rng = np.random.default_rng(seed)
    n, m, p = rng.integers(1, 8), rng.integers(1, 4), rng.integers(1, 4)
    A = rng.normal(size=(n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + rng.uniform(0.05, 1.0)) * np.eye(n)
    D = rng.normal(size=(p, m)) * rng.integers(0, 2)
    return A, rng.normal(size=(n, m)), rng.normal(size=(p, n)), D


def _sweep_peak(A, B, C, D, w):
    n = A.shape[0]
    return max(np.linalg.svd(C @ np.linalg.solve(1j * x * np.eye(n) - A, B) + D, compute_uv=False)[0] for x in w)


@pytest.mark.parametrize("zeta", [0.05, 0.2, 0.5])
def test_second_order_resonant_peak(zeta):
    wn = 3.0
    A = np.array([[0.0, 1.0], [-wn**2, -2 * zeta * wn]])
    h = hinf_norm(A, [[0.0], [wn**2]], [[1.0, 0.0]])
    exact = 1.0 / (2 * zeta * math.sqrt(1 - zeta**2))
    assert h.lower <= exact * (1 + 1e-9) and h.value >= exact * (1 - 1e-9)
    assert h.value == pytest.approx(exact, rel=1e-7)
    assert h.peak_frequency == pytest.approx(wn * math.sqrt(1 - 2 * zeta**2), rel=1e-3)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000))
def test_matches_slycot_and_frequency_sweep(seed):
    A, B, C, D = _random_stable(seed)
    h = hinf_norm(A, B, C, D)
    assert h.value == pytest.approx(hinf_norm_slycot(A, B, C, D), rel=1e-6)
    # the peak may sit at infinite frequency (sigma_max(D)): 1e9 rad/s stands for it
    w = np.concatenate([[0.0], np.logspace(-3, 3, 400), [min(h.peak_frequency, 1e9)]])
    peak = _sweep_peak(A, B, C, D, w)
    assert peak <= h.value * (1 + 1e-9)
    assert peak >= h.lower * (1 - 1e-7)


def test_unstable_is_infinite():
    assert hinf_norm([[0.5]], [[1.0]], [[1.0]]).value == math.inf


@settings(max_examples=20, deadline=None)
@given(st.floats(-5.0, -0.1), st.floats(0.1, 5.0))
def test_scalar_state_feedback_level_is_analytic(a, b):
    level = state_feedback_level([[a]], [[b]], [[1.0]], [[1.0], [0.0]], [[0.0], [1.0]], rtol=1e-8)
    assert level == pytest.approx(1.0 / math.hypot(a, b), rel=1e-6)


def test_riccati_gain_achieves_its_level():
    A = np.array([[0.0, 1.0], [2.0, -0.5]])
    B, Bw = np.array([[0.0], [1.0]]), np.array([[0.0], [1.0]])
    C, D = np.array([[1.0, 0.0], [0.0, 0.0]]), np.array([[0.0], [1.0]])
    level = state_feedback_level(A, B, Bw, C, D)
    assert riccati_gain(A, B, Bw, C, D, 0.99 * level) is None
    P, K = riccati_gain(A, B, Bw, C, D, 1.2 * level)
    assert np.min(np.linalg.eigvalsh(P)) >= -1e-12
    assert hinf_norm(A + B @ K, Bw, C + D @ K).value < 1.2 * level


def test_riccati_form_is_checked():
    with pytest.raises(ConfigError, match="D"):
        state_feedback_level([[-1.0]], [[1.0]], [[1.0]], [[1.0]], [[1.0]])  # D^T C != 0
