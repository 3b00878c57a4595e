"""The report's sections on synthetic study results: what each prints for a value that did not
settle, one that is absent and one that is unbounded, text written for the page, the trim table,
the Monte Carlo captions and the note at the ref [9] baseline's first figure."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pandas as pd
import pytest

from analysis.flight_computer_runs import flight_computer_reason
from analysis.simulated_margins import MarginSpec, criterion
from analysis.study.figures import DISTRIBUTION_FILES
from nonlinear.scenario import realistic_flight_computer
from workbench.report.comparison_sections import printed_baseline_note
from workbench.report.document import ABSENT_NOTE, to_markdown
from workbench.report.paper import options_section
from workbench.report.robustness_sections import montecarlo_section
from workbench.report.study_sections import prescribed_time_section, trim_section_rows

CHANNELS = ("roll", "pitch", "yaw")


def _markdown(section) -> str:
    return to_markdown("T", [section])


def test_a_run_that_did_not_complete_is_absent_and_one_that_did_not_settle_is_never(tmp_path):
    # the study stores inf for both; the status tells them apart
    rows = [{"T_c_s": 1.0, "t_s_0.1_scenario_s": 0.8, "t_s_0.01_scenario_s": math.inf,
             "t_s_0.1_theorem_s": math.inf, "t_s_0.01_theorem_s": math.inf,
             "status_scenario": "ok", "status_theorem": "diverged"},
            {"T_c_s": 2.0, "t_s_0.1_scenario_s": 1.6, "t_s_0.01_scenario_s": 1.9,
             "t_s_0.1_theorem_s": 1.1, "t_s_0.01_theorem_s": 1.4,
             "status_scenario": "ok", "status_theorem": "ok"}]
    md = _markdown(prescribed_time_section(rows, tmp_path))
    assert "| 1 | 0.8 | never | - | - | ok/diverged |" in md
    assert "| 2 | 1.6 | 1.9 | 1.1 | 1.4 | ok/ok |" in md
    assert ABSENT_NOTE in md


def test_an_option_that_is_off_is_absent_not_never():
    md = _markdown(options_section({"lpv_ref9": {"pole_disk": None, "gamma": 3.5}}, None))
    assert "| lpv_ref9 | pole_disk | - |" in md and "| lpv_ref9 | gamma | 3.5 |" in md
    assert "never" not in md and "'-': not set" in md


def _mc_table():
    rows = []
    for run in range(4):
        rows.append({"controller": "ptadp", **{f"{ch}.settling_time_s.0.1": 1.0 + 0.1 * run for ch in CHANNELS},
                     **{f"{ch}.steady_accuracy_deg": 0.01 + 0.001 * run for ch in CHANNELS},
                     **{f"{ch}.peak_moment_Nm": 190.0 + run for ch in CHANNELS}})
        rows.append({"controller": "lpv_ref9", **{f"{ch}.settling_time_s.0.1": math.inf for ch in CHANNELS},
                     **{f"{ch}.steady_accuracy_deg": 1.2 + 0.1 * run for ch in CHANNELS},
                     **{f"{ch}.peak_moment_Nm": 80.0 + run for ch in CHANNELS}})
    return pd.DataFrame(rows)


def _interval(estimate, low, high):
    return {"n": 4, "estimate": estimate, "low": low, "high": high}


def test_the_monte_carlo_section_captions_its_figures_and_prints_never_for_unsettled_runs(tmp_path):
    percentiles = [
        {"controller": "lpv_ref9", "metric": "settling_time_s.0.1", "runs": 4, "diverged": 0,
         "not_finite": 4, "median": _interval(math.inf, math.inf, math.inf),
         "p95": _interval(math.inf, math.inf, math.inf)},
        {"controller": "ptadp", "metric": "settling_time_s.0.1", "runs": 4, "diverged": 0,
         "not_finite": 0, "median": _interval(1.15, 1.0, 1.3), "p95": _interval(1.3, 1.2, math.inf)}]
    mc = {"table": _mc_table(), "distributions": {"mismatch.inertia": "uniform:-0.1:0.1"},
          "percentiles": percentiles}
    settings = SimpleNamespace(montecarlo_runs=4, seed=1, bootstrap_resamples=100)
    section = montecarlo_section(mc, settings, tmp_path)
    figures = [b for b in section.blocks if hasattr(b, "file")]
    assert [f.file for f in figures] == list(DISTRIBUTION_FILES.values())
    for f in figures:
        # a caption says what is drawn, not the file's name
        assert f.caption.lower() != f.file[:-4].replace("_", " ")
        assert "Monte Carlo run" in f.caption and "per method" in f.caption
    md = _markdown(section)
    assert "| never [never, never] | never [never, never] |" in md
    assert "| 1.15 [1, 1.3] | 1.3 [1.2, never] |" in md


def test_a_trim_beyond_the_surface_limits_prints_its_moment_shortfall():
    check = {"attitude_deg": [20.0, 28.15, -16.0], "sweeps_deg": [10.0, 15.0, 20.0],
             "deflection_deg": [3.2, -999.6, -15800.0], "limit_deg": 20.0,
             "airframe_moment_Nm": [10.0, 5000.0, 80000.0], "shortfall_Nm": [0.0, 4900.0, 79900.0],
             "feasible": False}
    row = trim_section_rows([check])[0]
    assert row[2] == ("3.2, beyond the surface limits (short by 4900 N m), beyond the surface "
                      "limits (short by 7.99e+04 N m)")
    assert "999" not in row[2] and row[5] == "**no**"


def test_the_flight_computer_is_described_for_the_page_from_its_values():
    fc = realistic_flight_computer()
    text = flight_computer_reason(fc)
    assert "Returns" not in text and "---" not in text and "validated" not in text
    assert "500 Hz" in text and "4 ms" in text and "100 Hz" in text
    assert "6 ms" in flight_computer_reason(fc.model_copy(update={"delay_s": 6e-3}))   # read, not written out


def test_the_margins_criterion_states_its_floor_and_guard():
    text = criterion(MarginSpec(floor=0.02, rate_stop_deg_s=150.0))
    assert "`" not in text and "floor" not in text
    assert "below 2 % of its peak" in text and "150 deg/s" in text
    assert "below 1 % of its peak" in criterion(MarginSpec())


def _metrics(t_s, accuracy):
    return {"channels": {ch: {"settling_time_s": {"0.1": t, "0.01": None}, "steady_accuracy_deg": a}
                         for ch, t, a in zip(CHANNELS, t_s, accuracy)}}


_COMPARISON = {"families": {"lpv_ref9": {"knob": "W_e", "unit": "N m/rad"}},
               "matched": {"lpv_ref9": {"status": "ok", "value": 27953.0}}}


def test_the_ref9_baseline_that_never_settles_is_explained_and_pointed_to_its_matched_member():
    metrics = {"lpv_ref9": _metrics([None, 19.9, None], [0.81, 1.24, 1.02]),
               "lpv_ref9_matched": _metrics([2.4, 18.5, 10.0], [0.061, 0.118, 0.083])}
    mc = [{"controller": "lpv_ref9", "metric": "settling_time_s.0.1", "runs": 200, "not_finite": 200}]
    note = printed_baseline_note(metrics, _COMPARISON, mc)
    assert "roll and yaw never settle to 0.1 deg" in note
    assert "largest |e| over the last 5 s: roll 0.81, pitch 1.2, yaw 1 deg" in note
    assert "200 of its 200 runs" in note
    assert "W_e" in note and "does not print" in note                        # the cause
    assert "W_e = 2.795e+04 N m/rad only" in note and "*Fair comparison*" in note
    assert "settles to 0.1 deg in 18.5 s (worst channel)" in note


@pytest.mark.parametrize("metrics", [
    {"lpv_ref9": _metrics([1.0, 2.0, 3.0], [0.01, 0.02, 0.03])},           # settles: no note
    {"lqr": _metrics([None, None, None], [1.0, 1.0, 1.0])},                 # not flown
])
def test_no_note_where_the_baseline_settles_or_was_not_flown(metrics):
    assert printed_baseline_note(metrics, _COMPARISON) is None


def test_without_the_comparison_the_note_says_the_matched_member_is_missing():
    note = printed_baseline_note({"lpv_ref9": _metrics([None, None, None], [1.0, 1.0, 1.0])}, None)
    assert "roll and pitch and yaw never settle" in note and "did not run" in note


def _margins_report(near):
    """One method's simulated margins as analysis.margins_table gives them, with pitch's delay
    margin marked ``near`` the criterion's threshold."""
    channels = {ch: {"delay_margin_s": 0.2055, "gain_margin_db": 12.5, "gain_reduction_margin_db": None}
                for ch in CHANNELS}
    flags = {ch: {"delay_margin_s": ch == "pitch" and near, "gain_margin_db": False,
                  "gain_reduction_margin_db": False} for ch in CHANNELS}
    return {"lqr": {"criterion": criterion(MarginSpec()), "spec": MarginSpec().as_dict(),
                    "channels": channels, "near_threshold": flags}}


def test_a_margin_decided_near_the_threshold_is_marked_with_its_footnote():
    """The margins table marks the one margin flagged near the threshold, and its caption states
    the fraction and what the mark means; with no margin flagged, no mark and no footnote."""
    from analysis.convergence_criterion import NEAR_THRESHOLD
    from workbench.report.comparison_sections import margins_section
    from workbench.report.document import Table
    from workbench.report.threshold_marks import MARK

    section = margins_section(_margins_report(True))
    table = next(b for b in section.blocks if isinstance(b, Table))
    rows = {row[1]: row for row in table.rows}
    assert rows["pitch"][2] == "205.5" + MARK and rows["roll"][2] == pytest.approx(205.5)
    assert rows["pitch"][4] == 12.5 and rows["pitch"][6] == "beyond range"
    assert f"within {100 * NEAR_THRESHOLD:g} % of it" in table.caption
    assert "resolved only to the run-to-run sensitivity of the criterion, not to the bisection tolerance" \
        in table.caption
    assert f"| lqr | pitch | 205.5{MARK} |" in _markdown(section)
    plain = next(b for b in margins_section(_margins_report(False)).blocks if isinstance(b, Table))
    assert MARK not in _markdown(margins_section(_margins_report(False)))
    assert "run-to-run" not in plain.caption


def test_the_robustness_table_marks_the_realistic_all_channel_delay_near_the_threshold():
    """A hand-made summary: the all-channel delay margin with the realistic computer flagged, the
    per-channel ones not: its three rows carry the mark in that column only, and the footnote."""
    from workbench.report.document import Table
    from workbench.report.robustness_sections import robustness_section
    from workbench.report.threshold_marks import MARK

    channel = {"peak_S": None, "peak_S_realistic": None, "delay_margin_s": 0.127,
               "delay_margin_over_computer_delay": 31.75, "delay_margin_realistic_s": 0.126,
               "delay_margin_realistic_note": None, "gain_margin_db": 26.1, "gain_reduction_margin_db": -23.5,
               "simulated": True, "limit_cycle_ideal": None, "limit_cycle_realistic": None,
               "near_threshold": {"delay_margin_s": False, "gain_margin_db": False,
                                  "gain_reduction_margin_db": False, "delay_margin_realistic_s": False}}
    summary = {"computer_delay_s": 0.004, "methods": {"lqr": {
        "sweep_deg": 15.0, "channels": {ch: dict(channel) for ch in CHANNELS}, "realistic_simulated": True,
        "delay_margin_realistic_all_s": 0.2055, "delay_margin_realistic_all_note": None,
        "delay_margin_realistic_all_near_threshold": True, "disk_margin": None, "disk_margin_note": None}}}
    table = next(b for b in robustness_section(summary).blocks if isinstance(b, Table))
    assert [row[9] for row in table.rows] == ["206" + MARK] * 3
    assert [row[8] for row in table.rows] == ["126"] * 3 and table.rows[0][6] == pytest.approx(127.0)
    assert "decided near the convergence criterion's threshold" in table.caption
