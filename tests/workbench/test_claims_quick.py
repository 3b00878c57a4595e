"""The quick report never prints a verdict its shortened grids cannot judge (withheld by rule)."""

from __future__ import annotations

from analysis.claim_settings import CLAIM_BASIS, withhold
from analysis.claims import claims
from workbench.report.document import to_markdown
from workbench.report.paper import (STUDY_SETTINGS, UNCLAIMED_SETTINGS, claims_section,
                                    shortened_studies)
from workbench.report.settings import ReportSettings

CHANNELS = ("roll", "pitch", "yaw")


def test_every_setting_quick_changes_is_assigned_to_a_study():
    full = ReportSettings()
    quick = full.quick()
    changed = {f for f in ReportSettings.model_fields if getattr(quick, f) != getattr(full, f)}
    assigned = {f for fields in STUDY_SETTINGS.values() for f in fields} | set(UNCLAIMED_SETTINGS)
    # a setting --quick shortens is either read by a claim's study or listed as unclaimed
    assert changed <= assigned, changed - assigned
    studies = {b for basis in CLAIM_BASIS.values() for b in basis} | {"montecarlo"}
    assert set(STUDY_SETTINGS) <= studies


def test_quick_shortens_the_studies_of_c3_c4_c5_and_the_montecarlo_only():
    full = ReportSettings()
    shortened = shortened_studies(full.quick(), full)
    assert shortened == {"initial_offsets", "bandwidth", "montecarlo", "matched_members"}
    assert shortened_studies(full, full) == set()
    few = ReportSettings(montecarlo_runs=3)
    # 3 runs asked for: quick keeps them
    assert "montecarlo" not in shortened_studies(few.quick(), few)


def _moments(peak, energy):
    return {c: {"peak_moment_Nm": peak, "energy_N2m2s": energy, "steady_accuracy_deg": 0.005,
                "settling_time_s": {"0.1": 1.0}} for c in CHANNELS}


def test_a_verdict_that_rests_on_a_shortened_study_is_not_judged_never_the_opposite():
    # on the quick grid PT-ADP's moments are below the matched members' (C3 "holds"); the full grid
    # may say the opposite, so the quick report withholds it and keeps C1 and C2 (paper runs)
    metrics = {"ptadp": {"channels": _moments(100.0, 1000.0)},
               "esoft": {"channels": _moments(50.0, 500.0)},
               "esoft_matched": {"channels": _moments(200.0, 2000.0)}}
    fraction = {"estimate": 1.0, "low": 1.0, "high": 1.0, "confidence": 0.95, "n": 4}
    mc = {cid: {"runs": 4, "met": 4, "diverged": 0, "fraction": fraction} for cid in ("C1", "C2")}
    rows = claims(metrics, 1.5, montecarlo=mc)
    assert {c["id"]: c["holds"] for c in rows} == {"C1": True, "C2": True, "C3": True}
    withhold(rows, {"matched_members", "montecarlo"}, "quick")
    assert {c["id"]: c["holds"] for c in rows} == {"C1": True, "C2": True, "C3": None}
    c3 = next(c for c in rows if c["id"] == "C3")
    # the printed baselines' runs are not shortened: that verdict stays
    assert c3["not_judged"] == "quick" and c3["printed_holds"] is False
    assert all(c["montecarlo"]["holds"] is None for c in rows if "montecarlo" in c)
    page = to_markdown("t", [claims_section(rows)])
    c3_line = next(line for line in page.splitlines() if line.startswith("| C3 | Its moments"))
    assert c3_line.endswith("| not judged (quick) |")
    mc_lines = [line for line in page.splitlines()
                if "Monte Carlo" in line and line.startswith("| C")]
    assert mc_lines and all(line.endswith("| not judged (quick) |") for line in mc_lines)
