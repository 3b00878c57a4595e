"""Percentile estimates with bootstrap confidence intervals, for the Monte Carlo tables.

A percentile of a few hundred runs is itself uncertain; every one the report shows carries a
percentile-bootstrap interval: the sample is resampled with replacement ``resamples`` times, the
percentile computed on each resample, and the interval is the ``(1 - confidence)/2`` and
``(1 + confidence)/2`` quantiles of those. Values may be ``inf`` (a run that never settled): an
interval bound that reaches them is ``inf``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from safeio.errors import ConfigError


@dataclass(frozen=True)
class Interval:
    """A percentile and its bootstrap confidence interval (same unit as the sample).

    Attributes
    ----------
    estimate : float
        The percentile of the sample.
    low, high : float
        Ends of its bootstrap confidence interval.
    confidence : float
        Confidence level of the interval [-], e.g. 0.95.
    n : int
        Sample size.
    """

    estimate: float
    low: float
    high: float
    confidence: float
    n: int

    def as_dict(self) -> dict:
        return {
            "estimate": self.estimate,
            "low": self.low,
            "high": self.high,
            "confidence": self.confidence,
            "n": self.n,
        }


def percentile_interval(
    values, q: float, *, resamples: int = 2000, confidence: float = 0.95, seed: int = 0
) -> Interval:
    """The ``q``-quantile of ``values`` and its percentile-bootstrap interval.

    Parameters
    ----------
    values : array_like
        The sample (NaN entries, such as diverged runs, are left out; ``inf`` is kept).
    q : float
        Quantile in [0, 1] (0.5: median, 0.95: 95th percentile).
    resamples : int
        Bootstrap resamples, in [100, 100000].
    confidence : float
        Coverage of the interval, in (0, 1).
    seed : int
        Seed of the resampling (the interval is reproducible).

    Returns
    -------
    Interval
        NaN throughout for an empty sample.
    """
    if not 0.0 <= q <= 1.0:
        raise ConfigError("q", "must be a quantile in [0, 1]", q)
    if not 0.0 < confidence < 1.0:
        raise ConfigError("confidence", "must be in (0, 1)", confidence)
    if not isinstance(resamples, int) or not 100 <= resamples <= 100_000:
        raise ConfigError("resamples", "must be an integer in [100, 100000]", resamples)
    sample = np.asarray(values, dtype=float).ravel()
    sample = sample[~np.isnan(sample)]
    if sample.size == 0:
        return Interval(float("nan"), float("nan"), float("nan"), confidence, 0)
    estimate = float(np.quantile(sample, q, method="inverted_cdf"))
    rng = np.random.default_rng(seed)
    draws = sample[rng.integers(0, sample.size, size=(resamples, sample.size))]
    stats = np.quantile(draws, q, axis=1, method="inverted_cdf")
    tail = (1.0 - confidence) / 2.0
    low, high = np.quantile(stats, [tail, 1.0 - tail], method="inverted_cdf")
    return Interval(estimate, float(low), float(high), confidence, int(sample.size))


def fraction_interval(
    met, *, resamples: int = 2000, confidence: float = 0.95, seed: int = 0
) -> Interval:
    """The fraction of a sample that meets a criterion, and its percentile-bootstrap interval.

    Parameters
    ----------
    met : array_like of bool
        Per run, whether it meets the criterion.
    resamples : int
        Bootstrap resamples, in [100, 100000].
    confidence : float
        Coverage of the interval, in (0, 1).
    seed : int
        Seed of the resampling.

    Returns
    -------
    Interval
        The fraction [-] and its interval (both ends equal when every run or none meets it: the
        percentile bootstrap cannot widen a sample without variation); NaN for an empty sample.
    """
    if not 0.0 < confidence < 1.0:
        raise ConfigError("confidence", "must be in (0, 1)", confidence)
    if not isinstance(resamples, int) or not 100 <= resamples <= 100_000:
        raise ConfigError("resamples", "must be an integer in [100, 100000]", resamples)
    sample = np.asarray(met, dtype=bool).ravel().astype(float)
    if sample.size == 0:
        return Interval(float("nan"), float("nan"), float("nan"), confidence, 0)
    rng = np.random.default_rng(seed)
    means = sample[rng.integers(0, sample.size, size=(resamples, sample.size))].mean(axis=1)
    tail = (1.0 - confidence) / 2.0
    low, high = np.quantile(means, [tail, 1.0 - tail], method="inverted_cdf")
    return Interval(float(sample.mean()), float(low), float(high), confidence, int(sample.size))
