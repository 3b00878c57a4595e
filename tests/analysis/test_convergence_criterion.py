"""The convergence criterion's slack (analysis.convergence_criterion) on synthetic signals with known
answers: a decaying and a growing sinusoid whose quarter-to-quarter ratio is known, the floor and
residual thresholds, a saturated run and a failed one; and its sign is the criterion's decision."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis.convergence_criterion import (NEAR_THRESHOLD, RESIDUAL_FACTOR, ROUNDING_LEVEL, converges,
                                            criterion_slack, least_slack, near_threshold)
from nonlinear.result import SimResult

#: 8 s at 1 ms: quarters of 2 s
T = np.arange(8000) * 1e-3
#: 5 Hz: a whole number of periods per quarter, so each quarter's peak is the envelope near its start
WAVE = np.cos(2 * math.pi * 5.0 * T)


def _run(rate, saturated=None, q=None, r=None):
    zero = np.zeros_like(rate)
    flags = zero if saturated is None else saturated
    signals = {"p": rate, "q": zero if q is None else q, "r": zero if r is None else r, "sat_a": flags,
               "sat_e": zero, "sat_r": zero}
    return SimResult(T, signals, {k: "1" for k in signals}, {})


@pytest.mark.parametrize("sigma", [-0.3, -0.02, 0.02, 0.1])
def test_the_slack_of_an_exponential_sinusoid_is_its_quarter_ratio_minus_one(sigma):
    """exp(sigma t) cos(w t): the peak over the third quarter (t in [4, 6) s) is at t = 4 s when it
    decays and near t = 6 s when it grows, the last quarter's likewise at 6 s or 8 s, so the slack
    is exp(-2 sigma) - 1 (the floor and residual thresholds lower here: floor 1e-6, no residual)."""
    rate = np.exp(sigma * T) * WAVE
    slack = criterion_slack(_run(rate), 0, 1e-6)
    expected = math.exp(-2.0 * sigma) - 1.0
    assert slack == pytest.approx(expected, rel=1e-3, abs=1e-4)
    assert (slack >= 0) == converges(_run(rate), 0, 1e-6) == (sigma < 0)


def test_the_slack_is_taken_from_the_largest_threshold():
    """A growing residual still converges below the floor or the residual bound, and its slack is
    then that threshold's ratio to the last quarter's peak, minus 1."""
    rate = np.concatenate([np.ones(2000), 1e-3 * np.ones(4000), 2e-3 * np.ones(2000)])  # peak 1
    # quarters' peaks: 1e-3 (third), 2e-3 (last); floor 0.01 of the run's peak 1: threshold 1e-2
    assert criterion_slack(_run(rate), 0, 0.01) == pytest.approx(1e-2 / 2e-3 - 1.0)
    # the floor lower (1e-4): the previous quarter's peak binds, and the run does not converge
    assert criterion_slack(_run(rate), 0, 1e-4) == pytest.approx(1e-3 / 2e-3 - 1.0)
    assert not converges(_run(rate), 0, 1e-4)
    # within RESIDUAL_FACTOR of an unperturbed residual of 1.5e-3: that threshold binds
    residual = 1.5e-3
    assert criterion_slack(_run(rate), 0, 1e-4, residual) == pytest.approx(RESIDUAL_FACTOR * residual / 2e-3 - 1.0)
    assert converges(_run(rate), 0, 1e-4, residual)


def test_a_saturated_or_failed_run_has_no_slack_and_a_run_at_rest_any():
    saturated = (T > 5.0).astype(float)
    decaying = np.exp(-0.3 * T) * WAVE
    assert criterion_slack(_run(decaying, saturated), 0, 0.01) is None      # decided by saturation
    assert not converges(_run(decaying, saturated), 0, 0.01)
    early = (T < 3.0).astype(float)                                        # saturated in the first half only
    assert criterion_slack(_run(decaying, early), 0, 0.01) == criterion_slack(_run(decaying), 0, 0.01)
    assert criterion_slack(None, 0, 0.01) is None                          # a failed run
    rest = np.where(T < 4.0, WAVE, 0.0)
    assert criterion_slack(_run(rest), 0, 0.01) == math.inf and converges(_run(rest), 0, 0.01)


def test_the_sign_of_the_slack_is_the_decision_at_the_threshold_itself():
    """The last quarter's peak equal to the previous quarter's: converged, slack exactly 0; one
    float spacing above: not converged, slack negative."""
    rate = np.concatenate([np.ones(4000), 0.3 * np.ones(2000), 0.3 * np.ones(2000)])
    assert converges(_run(rate), 0, 1e-6) and criterion_slack(_run(rate), 0, 1e-6) == 0.0
    rate[-1] = np.nextafter(0.3, 1.0)
    assert not converges(_run(rate), 0, 1e-6) and criterion_slack(_run(rate), 0, 1e-6) < 0.0


def test_near_threshold_is_any_known_slack_within_the_fraction():
    assert near_threshold([0.5, -0.5 * NEAR_THRESHOLD])
    assert near_threshold([0.0, None])
    assert not near_threshold([2.0 * NEAR_THRESHOLD, -NEAR_THRESHOLD])   # the fraction itself is not within
    assert not near_threshold([None, None]) and not near_threshold([])
    assert not near_threshold([math.inf, -0.5])


def test_a_run_judged_in_every_channel_is_decided_by_its_least_slack_and_says_when_that_is_rounding():
    """Pitch excited and decaying (slack exp(0.6) - 1); roll growing (slack exp(-0.2) - 1 < 0): the
    least slack is roll's, and it is a rounding-level decision when roll's peak is below
    ROUNDING_LEVEL of pitch's, not when it is above; a run failing in pitch too is decided in
    pitch, whatever roll does; with roll converged, a rounding-level roll of least slack still
    decides."""
    pitch = np.exp(-0.3 * T) * WAVE
    growing = np.exp(0.1 * T) * WAVE / math.exp(0.8)        # peak 1 at the end
    residuals = (0.0, 0.0, 0.0)
    for scale, rounding in ((0.1 * ROUNDING_LEVEL, True), (10.0 * ROUNDING_LEVEL, False)):
        slack, decided = least_slack(_run(scale * growing, q=pitch), 1e-6, residuals)
        assert slack == pytest.approx(math.exp(-0.2) - 1.0, rel=1e-3) and decided is rounding
    failing = np.exp(0.05 * T) * WAVE                       # pitch growing: slack exp(-0.1) - 1
    slack, decided = least_slack(_run(1e-20 * growing, q=failing), 1e-6, residuals)
    assert slack == pytest.approx(math.exp(-0.2) - 1.0, rel=1e-3) and decided is False
    slow = np.exp(-0.01 * T) * WAVE                         # roll converging barely: slack exp(0.02) - 1
    slack, decided = least_slack(_run(1e-20 * slow, q=pitch), 1e-6, residuals)
    assert slack == pytest.approx(math.exp(0.02) - 1.0, rel=1e-3) and decided is True
    assert least_slack(_run(pitch, saturated=(T > 5.0).astype(float)), 1e-6, residuals) == (None, False)
    assert least_slack(None, 1e-6, residuals) == (None, False)
