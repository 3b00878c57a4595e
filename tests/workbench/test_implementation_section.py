"""The report's section "Making PT-ADP flyable" renders the study's verdict, table and figure."""

import pytest

from analysis.implementation_study import (
    FRONT_OBJECTIVES,
    GOALS,
    MARGINS,
    baseline_methods,
    best_member,
    binding_goals,
    judge,
    member_label,
    members,
)
from analysis.pareto import pareto_front
from workbench.report.document import Table, to_markdown
from workbench.report.implementation_sections import FIGURE, implementation_section

CHANNELS = ("roll", "pitch", "yaw")
#: the baselines: every family of the fair comparison (PT-ADP's variants are the members)
BASELINES = baseline_methods()


def _channels(delays, gain_up=6.0, gain_down=None):
    """Per-channel margins as the study gives them: ``delays`` [s] per channel (None: the
    unperturbed loop does not converge), the gains [dB] (None: beyond the range)."""
    beyond = "converges over the whole searched range (beyond -40)"
    return {
        ch: {"delay_margin_s": d, "gain_margin_db": gain_up, "gain_reduction_margin_db": gain_down,
             "notes": {"delay": None if d is not None else "the unperturbed loop does not converge",
                       "gain_up": None, "gain_down": beyond if gain_down is None else None}}
        for ch, d in zip(CHANNELS, delays)
    }


def _study(settled_index: int):
    """The reduced grid with measures in which only member ``settled_index`` meets every goal but
    the accuracy, and every member has a limit cycle except that one."""
    found = members(reduced=True)
    for i, m in enumerate(found):
        good = i == settled_index
        m["run"] = {
            "status": "ok",
            "settling_time_s": 1.0 if good else 6.0,
            "steady_accuracy_deg": 0.03 + 0.001 * i,
            "limit_cycles": {ch: None if good else {"frequency_hz": 14.0} for ch in CHANNELS},
            "chatter_energy_N2m2s": 10.0,
            "moment_peak_Nm": 100.0,
            "moment_energy_N2m2s": 1e4,
        }
        m["sensitivity"] = {
            ch: {"modulus_margin": 0.7 if good else 0.3, "limit_cycle_windows": 0}
            for ch in CHANNELS
        }
        m["delay_margin_total_s"] = 0.009 if good else None
        m["delay_note"] = None if good else "the unperturbed loop does not converge"
        m["channels"] = _channels((0.0061, 0.009, 0.012) if good else (None, None, 0.002))
        m["goals"] = judge(m, computer_delay_s=0.004, T_c=1.5, accuracy_bound_deg=0.027)
    rows = []
    for name in BASELINES:
        row = {"controller": name, "params": {}, "baseline": True, "run": dict(found[0]["run"]),
               "sensitivity": found[0]["sensitivity"], "delay_margin_total_s": 0.0659,
               "delay_note": None, "channels": _channels((0.0663, 0.1263, 0.1245), 15.5, -23.3),
               "disk_margin": {"disk_margin": 1.35, "note": None} if name != "esoft" else None}
        row["goals"] = judge(row, computer_delay_s=0.004, T_c=1.5, accuracy_bound_deg=0.027)
        rows.append(row)
    points = [
        (m["run"]["steady_accuracy_deg"], m["run"]["settling_time_s"], m["delay_margin_total_s"])
        for m in found
    ]
    return {
        "goals": [{"key": k, "text": t} for k, t in GOALS],
        "computer": {"delay_s": 0.004, "sample_time_s": 0.002},
        "T_c_s": 1.5,
        "accuracy_bound_deg": 0.027,
        "cut_rad_s": 20.0,
        "margins": MARGINS.as_dict(),
        "members": found,
        "baselines": rows,
        "front": pareto_front(points, [s for _, s in FRONT_OBJECTIVES]),
        "best": best_member(found),
        "binding": binding_goals(found),
    }


@pytest.mark.parametrize("settled_index", [3, 7])
def test_the_section_names_the_best_member_and_the_binding_goal(tmp_path, settled_index):
    study = _study(settled_index)
    assert study["best"] == settled_index and study["binding"] == ["accuracy"]
    section = implementation_section(study, tmp_path)
    text = to_markdown("report", [section])
    assert f"**Best: {member_label(study['members'][settled_index])}**" in text
    assert "Binding (a member would meet the other four without it): steady error" in text
    table, margins = [b for b in section.blocks if isinstance(b, Table)]
    assert len(table.rows) == len(study["members"]) + len(BASELINES) == 16 + 5
    assert "every family of section *Fair comparison* (esoft, lpv_ref9, lqr, pdlf, lpv_of)" in text
    assert table.rows[settled_index][-1] == "4/5 front"
    assert (tmp_path / FIGURE).stat().st_size > 0
    # the all-channel delay margin beside the per-channel ones, roll / pitch / yaw [ms]
    assert table.rows[settled_index][4:6] == ["9", "6.1 / 9 / 12"]
    assert table.rows[settled_index - 1][4:6] == ["none", "none / none / 2"]
    # every member and baseline in the margins table; the baselines' disk margin where linear
    labels = [member_label(m) for m in study["members"]] + list(BASELINES)
    assert [r[0] for r in margins.rows] == labels
    lqr = margins.rows[16 + BASELINES.index("lqr")]
    assert lqr[2:] == ["1.35", "65.9", "66.3 / 126 / 124", "15.5 / 15.5 / 15.5",
                       "-23.3 / -23.3 / -23.3"]
    assert margins.rows[16 + BASELINES.index("esoft")][2] == "-"
    assert margins.rows[0][6] == "beyond range / beyond range / beyond range"


def test_the_command_lines_summary_has_a_line_per_baseline_with_both_delay_margins(capsys):
    from workbench.cli.implementation import print_summary

    study = _study(3)
    study["time_s"] = 1.0
    print_summary(study)
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 1 + 16 + len(BASELINES) + 1
    lqr = next(line for line in lines if line.startswith("  lqr (baseline):"))
    assert "delay margin 65.90 ms; per channel 66.30 / 126.30 / 124.50 ms" in lqr
    assert "per channel none / none / 2.00 ms" in lines[1]


def test_the_command_lines_summary_marks_a_margin_decided_near_the_threshold(capsys):
    from workbench.cli.implementation import print_summary
    from workbench.report.threshold_marks import MARK

    study = _study(3)
    study["time_s"] = 1.0
    lqr = study["baselines"][BASELINES.index("lqr")]
    lqr["delay_near_threshold"] = True
    lqr["channels"]["yaw"]["near_threshold"] = {"delay": True}
    print_summary(study)
    lines = capsys.readouterr().out.splitlines()
    line = next(line for line in lines if line.startswith("  lqr (baseline):"))
    assert f"delay margin 65.90 ms{MARK}; per channel 66.30 / 126.30 / 124.50{MARK} ms" in line
    assert sum(MARK in line for line in lines) == 1  # no other member is marked
    assert len(lines) == 1 + 16 + len(BASELINES) + 2
    assert "run-to-run sensitivity of the criterion" in lines[-2]


def test_margins_decided_near_the_threshold_are_marked_in_both_tables(tmp_path):
    """lqr's all-channel delay margin and its pitch gain-up margin flagged near the criterion's
    threshold: marked where they are printed, the footnote in those tables' captions; the
    unflagged study has neither."""
    from workbench.report.threshold_marks import MARK

    study = _study(3)
    plain_tables = [b for b in implementation_section(study, tmp_path).blocks if isinstance(b, Table)]
    assert not any(MARK in str(c) for t in plain_tables for row in t.rows for c in row)
    assert not any("run-to-run" in t.caption for t in plain_tables)
    lqr = study["baselines"][BASELINES.index("lqr")]
    lqr["delay_near_threshold"] = True
    for ch in CHANNELS:
        lqr["channels"][ch]["near_threshold"] = {"delay": False, "gain_up": ch == "pitch", "gain_down": False}
    table, margins = [b for b in implementation_section(study, tmp_path).blocks if isinstance(b, Table)]
    row = margins.rows[16 + BASELINES.index("lqr")]
    assert row[3:6] == ["65.9" + MARK, "66.3 / 126 / 124", f"15.5 / 15.5{MARK} / 15.5"]
    assert table.rows[16 + BASELINES.index("lqr")][4] == "65.9" + MARK
    assert "run-to-run sensitivity of the criterion" in table.caption
    assert "run-to-run sensitivity of the criterion" in margins.caption
