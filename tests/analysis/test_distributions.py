"""The truncated normal law of analysis.distributions, against its analytic moments.

Known answer: a standard normal truncated to ``[alpha, beta]``, with ``Z = Phi(beta) - Phi(alpha)``
and ``phi`` the density, has mean ``(phi(alpha) - phi(beta)) / Z`` and variance
``1 + (alpha phi(alpha) - beta phi(beta)) / Z - mean^2``. Before the log-space tail, an interval
ten standard deviations above the mean drew its upper bound every time (variance 0).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.special import log_ndtr, ndtr, ndtri

from analysis.distributions import TAIL_Z, Normal, log_mass, parse_distribution
from safeio.errors import ConfigError


def analytic_moments(alpha: float, beta: float) -> tuple[float, float]:
    """Mean and variance of the standard normal truncated to ``[alpha, beta]``, each ratio formed in
    log space (exact far in the tail; an infinite end contributes 0)."""
    log_z = log_mass(0.0, 1.0, alpha, beta)

    def ratio(x):   # phi(x) / Z and x phi(x) / Z
        if math.isinf(x):
            return 0.0, 0.0
        r = math.exp(-0.5 * x * x - 0.5 * math.log(2 * math.pi) - log_z)
        return r, x * r

    (ra, xa), (rb, xb) = ratio(alpha), ratio(beta)
    mean = ra - rb
    return mean, 1.0 + xa - xb - mean * mean


def test_the_analytic_moments_on_a_case_with_a_closed_form():
    """Half-normal [0, inf): mean sqrt(2 / pi), variance 1 - 2 / pi."""
    mean, var = analytic_moments(0.0, math.inf)
    assert mean == pytest.approx(math.sqrt(2 / math.pi), rel=1e-12)
    assert var == pytest.approx(1 - 2 / math.pi, rel=1e-12)


@given(st.floats(-60.0, 60.0), st.floats(0.05, 4.0), st.floats(-3.0, 3.0), st.floats(0.01, 100.0))
@settings(max_examples=40, deadline=None)
def test_sample_moments_match_the_truncated_normal(alpha, width, mean, std):
    """Any interval, near the mean or 60 standard deviations out: the sample mean lies within 5
    standard errors of the analytic mean, and the sample variance within 15 % of the analytic one
    (its standard error is below 4 % at 4000 draws for every such interval)."""
    beta = alpha + width
    law = Normal(mean, std, mean + alpha * std, mean + beta * std)
    rng = np.random.default_rng(12345)
    x = np.array([law.sample(rng) for _ in range(4000)])
    assert np.all((x >= law.lo) & (x <= law.hi))
    z = (x - mean) / std
    expected_mean, expected_var = analytic_moments(alpha, beta)
    assert abs(z.mean() - expected_mean) <= 5.0 * math.sqrt(expected_var / z.size) + 1e-9 * abs(expected_mean)
    assert z.var() == pytest.approx(expected_var, rel=0.15)


def test_far_tail_draws_are_spread_not_stuck_at_a_bound():
    rng = np.random.default_rng(0)
    for spec, (lo, hi) in (("normal:0:1:10:11", (10, 11)), ("normal:0:1:-50:-40", (-50, -40))):
        law = parse_distribution("x", spec)
        draws = np.array([law.sample(rng) for _ in range(2000)])
        assert len(np.unique(draws)) == draws.size and lo < draws.min() and draws.max() < hi


def test_draws_near_the_mean_are_the_plain_inverse_cdf_as_before():
    """Where the interval reaches within TAIL_Z standard deviations of the mean, each draw is the
    inverse CDF of one uniform number, bit for bit as the sampler drew it before the tail method."""
    for mean, std, lo, hi in ((0.0, 2.0, -4.0, 4.0), (1.0, 0.1, 0.5, 1.2), (0.0, 1.0, TAIL_Z, 9.0),
                              (0.0, 1.0, -30.0, -TAIL_Z)):
        law = Normal(mean, std, lo, hi)
        a, b = ndtr((lo - mean) / std), ndtr((hi - mean) / std)
        for seed in range(20):
            u = np.random.default_rng(seed).random()
            before = float(min(max(mean + std * ndtri(a + (b - a) * u), lo), hi))
            assert law.sample(np.random.default_rng(seed)) == before


@pytest.mark.parametrize("spec", [
    "normal:0:1:1:1",              # a point: no probability
    "normal:0:1e-300:1:2",         # 1e300 standard deviations out
    "normal:0:1:1e300:1e301",
    "normal:0:1:-1e300:-1e299",
    "normal:0:1:0:1e-20",          # narrower than the resolution of Phi at the mean
])
def test_an_interval_of_zero_probability_is_refused(spec):
    with pytest.raises(ConfigError) as err:
        parse_distribution("mismatch.inertia", spec)
    assert err.value.field == "mismatch.inertia" and "probability > 0" in err.value.message
    assert "\n" not in str(err.value)


def test_log_mass_on_known_values():
    assert log_mass(0.0, 1.0, 0.0, math.inf) == pytest.approx(math.log(0.5), rel=1e-15)
    assert log_mass(0.0, 1.0, 40.0, math.inf) == pytest.approx(float(log_ndtr(-40.0)), rel=1e-14)
    assert log_mass(0.0, 1.0, 1.0, 1.0) == -math.inf
