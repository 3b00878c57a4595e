"""Claim C3 (analysis.claims.moment_claim): the energy located by window and band, the peak at
both bars.

Synthetic metrics whose answer is set by construction: PT-ADP's whole excess over the baseline
is in the steady band above the cut, and its peak is below the baseline's at one bar, above it at
the other.
"""

from __future__ import annotations

import pytest

from analysis.claims import moment_claim

CH = ("roll", "pitch", "yaw")


def _metrics(peak: float, energy: float) -> dict:
    return {"channels": {c: {"peak_moment_Nm": peak, "energy_N2m2s": energy} for c in CH}}


def _located(transient_low, transient_high, steady_low, steady_high) -> dict:
    part = {"transient": {"low": transient_low, "high": transient_high},
            "steady": {"low": steady_low, "high": steady_high}}
    return {"channels": {c: part for c in CH}}


def test_c3_names_the_part_holding_the_excess_and_judges_the_peak_at_both_bars():
    metrics = {"ptadp": _metrics(100.0, 1300.0), "esoft": _metrics(150.0, 1200.0),
               "esoft_matched": _metrics(120.0, 1000.0),
               "esoft_bar_t_s": _metrics(120.0, 1000.0),
               "esoft_bar_accuracy": _metrics(80.0, 700.0)}
    located = {"split_s": 3.0, "cut_rad_s": 20.0,
               "members": {"ptadp": _located(200.0, 0.0, 800.0, 300.0),
                           "esoft_matched": _located(210.0, 0.0, 790.0, 0.0)}}
    claim = moment_claim(metrics, located)
    assert not claim["holds"]                     # energy 1.3x the matched baseline's
    assert claim["decided_by"] == "esoft_matched: after 3 s above 20 rad/s"
    # excess 3 x 300 = 900 N^2 m^2 s in all; the steady high band holds 100 % of it, and the other
    # parts together are (200 + 800) / (210 + 790) = 1.0x
    assert ("uses more 900 in all, 100 % of it after 3 s above 20 rad/s; the other parts "
            "together 1x") in claim["energy_located"]
    assert claim["peak_holds"] == {"at equal t_s": True, "at equal accuracy": False}
    assert "at equal t_s (esoft_bar_t_s): roll 0.833x" in claim["peak_bars"]
    assert "at equal accuracy (esoft_bar_accuracy): roll 1.25x" in claim["peak_bars"]
    assert claim["mechanism"].startswith("energy decided by esoft_matched")


def test_without_located_energies_or_bars_c3_is_judged_as_before():
    metrics = {"ptadp": _metrics(100.0, 900.0), "esoft_matched": _metrics(120.0, 1000.0)}
    claim = moment_claim(metrics)
    assert claim["holds"] and "mechanism" not in claim and "peak_bars" not in claim
    assert claim["measured"].startswith("PT-ADP / smaller matched baseline (esoft_matched)")
    assert "roll peak 0.833x" in claim["measured"] and "roll energy 0.9x" in claim["measured"]


def test_a_saving_is_located_too():
    metrics = {"ptadp": _metrics(100.0, 600.0), "esoft_matched": _metrics(120.0, 1000.0)}
    located = {"split_s": 3.0, "cut_rad_s": 20.0,
               "members": {"ptadp": _located(100.0, 0.0, 100.0, 0.0),
                           "esoft_matched": _located(500.0, 0.0, 100.0, 0.0)}}
    claim = moment_claim(metrics, located)
    assert claim["decided_by"] == "esoft_matched: 0-3 s below 20 rad/s"
    assert "saves 1200 in all, 100 % of it 0-3 s below 20 rad/s" in claim["energy_located"]
