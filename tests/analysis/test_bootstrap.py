"""The bootstrap intervals: checked on samples whose true percentile is known.

Coverage: for 200 samples of 200 standard normal draws, the 95 % interval of the median and of
the 90th percentile must hold the true value (0 and 1.2816) about 95 % of the time; the
binomial spread of a 95 % coverage over 200 trials is 1.5 %, so [88 %, 99 %] is a 4-sigma band.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import norm

from analysis.bootstrap import percentile_interval
from safeio.errors import ConfigError


@pytest.mark.parametrize("q", [0.5, 0.9])
def test_the_interval_covers_the_true_percentile_at_its_confidence(q):
    rng = np.random.default_rng(11)
    truth = norm.ppf(q)
    hits = 0
    for trial in range(200):
        interval = percentile_interval(rng.standard_normal(200), q, resamples=300, seed=trial)
        assert interval.low <= interval.estimate <= interval.high
        hits += interval.low <= truth <= interval.high
    assert 0.88 <= hits / 200 <= 0.99


def test_the_interval_narrows_as_the_sample_grows():
    rng = np.random.default_rng(3)
    widths = []
    for n in (50, 800):
        interval = percentile_interval(rng.standard_normal(n), 0.5, resamples=1000)
        widths.append(interval.high - interval.low)
    assert widths[1] < 0.4 * widths[0]   # about 1/sqrt(16) = 0.25 of it


def test_unsettled_runs_are_infinite_and_diverged_ones_left_out():
    sample = [1.0] * 90 + [math.inf] * 10 + [math.nan] * 5
    interval = percentile_interval(sample, 0.95, resamples=1000)
    assert interval.n == 100 and interval.estimate == math.inf and interval.high == math.inf
    assert percentile_interval(sample, 0.5, resamples=1000).estimate == 1.0
    assert math.isnan(percentile_interval([math.nan], 0.5).estimate)


@pytest.mark.parametrize("kwargs, field", [({"q": 1.5}, "q"), ({"q": 0.5, "confidence": 1.0}, "confidence"),
                                           ({"q": 0.5, "resamples": 10}, "resamples")])
def test_bad_settings_name_their_field(kwargs, field):
    with pytest.raises(ConfigError) as info:
        percentile_interval([1.0, 2.0], **kwargs)
    assert info.value.field == field
