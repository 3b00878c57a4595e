"""Tests of the Monte Carlo claim fractions and their bootstrap interval (known answers)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings, strategies as st

from analysis.bootstrap import fraction_interval
from analysis.claim_settings import montecarlo_verdict
from analysis.claims import claims
from analysis.montecarlo_tables import montecarlo_claim_fractions
from safeio.errors import ConfigError

CHANNELS = ("roll", "pitch", "yaw")


def test_the_fraction_interval_matches_the_binomial_normal_approximation():
    # 100 of 400 runs: p = 0.25, the 95 % interval half-width 1.96 sqrt(p (1 - p) / n) = 0.0424
    met = np.zeros(400, dtype=bool)
    met[:100] = True
    interval = fraction_interval(met, resamples=20000, seed=1)
    assert interval.estimate == 0.25 and interval.n == 400
    half = 1.96 * math.sqrt(0.25 * 0.75 / 400)
    assert interval.low == pytest.approx(0.25 - half, abs=0.006)
    assert interval.high == pytest.approx(0.25 + half, abs=0.006)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.booleans(), min_size=1, max_size=60), st.integers(0, 1000))
def test_the_fraction_lies_inside_its_interval_inside_0_1(met, seed):
    interval = fraction_interval(met, resamples=200, seed=seed)
    assert interval.estimate == pytest.approx(sum(met) / len(met))
    assert 0.0 <= interval.low <= interval.estimate <= interval.high <= 1.0


@pytest.mark.parametrize("kwargs", [{"resamples": 10}, {"confidence": 1.0}, {"resamples": 200.5}])
def test_bad_interval_settings_are_config_errors(kwargs):
    with pytest.raises(ConfigError):
        fraction_interval([True, False], **kwargs)


def _table(rows):
    """A study table: per run (controller, status, t_s [s], accuracy [deg]) on every channel."""
    records = []
    for controller, status, ts, acc in rows:
        record = {"controller": controller, "status": status}
        for c in CHANNELS:
            record[f"{c}.settling_time_s.0.1"] = ts
            record[f"{c}.steady_accuracy_deg"] = acc
        records.append(record)
    return pd.DataFrame(records)


def test_c1_and_c2_fractions_count_unsettled_and_diverged_runs_as_not_meeting():
    table = _table([("ptadp", "ok", 1.0, 0.005), ("ptadp", "ok", 2.0, 0.02),
                    ("ptadp", "ok", math.inf, 0.008),
                    ("ptadp", "diverged", math.nan, math.nan), ("lqr", "ok", 0.5, 0.001)])
    out = montecarlo_claim_fractions(table, T_c=1.5, bound_deg=0.01, resamples=200)
    assert (out["C1"]["runs"], out["C1"]["met"], out["C1"]["diverged"]) == (4, 1, 1)
    assert out["C2"]["met"] == 2 and out["C2"]["fraction"]["estimate"] == 0.5
    assert montecarlo_claim_fractions(table, 1.5, method="esoft") is None


def test_the_claims_carry_the_montecarlo_fraction_beside_the_nominal_verdict():
    channel = {"steady_accuracy_deg": 0.005, "settling_time_s": {"0.1": 1.0}, "peak_moment_Nm": 1.0,
               "energy_N2m2s": 1.0}
    metrics = {"ptadp": {"channels": {c: dict(channel) for c in CHANNELS}}}
    table = _table([("ptadp", "ok", 1.0, 0.005)] * 3 + [("ptadp", "ok", 4.0, 0.005)])
    fractions = montecarlo_claim_fractions(table, 1.5, resamples=200)
    judged = claims(metrics, 1.5, montecarlo=fractions, montecarlo_setting="MC, 4 runs")
    rows = {c["id"]: c for c in judged}
    # 3 of 4 settle by T_c
    assert rows["C1"]["holds"] and rows["C1"]["montecarlo"]["holds"] is False
    assert rows["C1"]["montecarlo"]["measured"].startswith(
        "3 of 4 runs meet it: fraction 0.75 (95 % bootstrap")
    assert rows["C2"]["montecarlo"]["holds"] and rows["C2"]["montecarlo"]["setting"] == "MC, 4 runs"
    assert "montecarlo" not in rows["C3"]
    assert montecarlo_verdict(fractions["C1"], "s")["fraction"] == fractions["C1"]["fraction"]
