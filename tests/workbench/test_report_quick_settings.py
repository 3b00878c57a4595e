"""The implementation study's margins in the report: the study's own with the full settings,
coarser and shorter with ``--quick``, never finer or longer than the study's own."""

from __future__ import annotations

import pytest

from analysis.implementation_study import MARGINS
from workbench.report.settings import ReportSettings

#: the fields the report's margin settings may coarsen; every other field is the study's
COARSENED = {"delay_tolerance_s": max, "gain_tolerance_db": max, "duration_s": min,
             "slow_duration_s": min}


def test_the_full_settings_give_the_study_its_own_margins():
    # the full report's implementation study is the one it ran before the settings reached it
    assert ReportSettings().implementation_margin_spec() == MARGINS


def test_quick_coarsens_the_tolerances_and_shortens_the_runs_only():
    quick = ReportSettings().quick().implementation_margin_spec()
    for field in type(MARGINS).model_fields:
        value, own = getattr(quick, field), getattr(MARGINS, field)
        if field in ("delay_tolerance_s", "gain_tolerance_db"):
            assert value > own, field
        elif field in ("duration_s", "slow_duration_s"):
            assert value < own, field
        else:
            assert value == own, field   # the same operating point and search ranges


@pytest.mark.parametrize("setting, value", [
    ("margin_delay_tolerance_s", 1e-5),    # finer than the study's 0.5 ms
    ("margin_gain_tolerance_db", 0.01),    # finer than its 0.5 dB
    ("margin_run_s", 100.0),               # longer than its 8 s
    ("margin_slow_run_s", 500.0),          # longer than its 20 s
    ("margin_delay_tolerance_s", 0.02),    # coarser: taken
    ("margin_gain_tolerance_db", 3.0),
    ("margin_run_s", 2.0),                 # shorter: taken
    ("margin_slow_run_s", 5.0),
])
def test_a_margin_setting_never_makes_the_study_finer_or_longer(setting, value):
    spec = ReportSettings(**{setting: value}).implementation_margin_spec()
    field = {"margin_delay_tolerance_s": "delay_tolerance_s",
             "margin_gain_tolerance_db": "gain_tolerance_db",
             "margin_run_s": "duration_s", "margin_slow_run_s": "slow_duration_s"}[setting]
    assert getattr(spec, field) == COARSENED[field](getattr(MARGINS, field), value)
    others = {f for f in type(MARGINS).model_fields if f != field}
    assert all(getattr(spec, f) == getattr(MARGINS, f) for f in others)
