"""Which methods the report's fair comparison and margins table compare: chosen by capability.

A controller whose class declares a tuning knob (``tuning``) has a tuning family and is matched
in the Pareto study; the margins table covers the study methods and every matched family. The
output-feedback ``lpv_of`` takes part by that rule, as ``pdlf`` does; a default study method the
settings leave out is left out of both.
"""

from __future__ import annotations

import pytest

from analysis.tuning import families
from hmv.registry import REGISTRY, tunable_controllers
from workbench.report.settings import ReportSettings


def test_every_tunable_controller_but_the_reference_is_matched():
    matched = ReportSettings().matched_methods()
    # the registered controllers whose class declares a knob, in registry order, less PT-ADP
    assert matched == ["esoft", "lpv_ref9", "lqr", "pdlf", "lpv_of"]
    assert set(tunable_controllers()) == {"ptadp", *matched}
    assert all(REGISTRY[m].tuning is not None for m in matched)
    assert all(REGISTRY[m].tuning is None for m in REGISTRY if m not in tunable_controllers())


def test_lpv_of_has_a_family_with_its_knob_on_its_parameters():
    fam = families()["lpv_of"]
    assert fam.aggressive_high and 0 < fam.low < 1 < fam.high    # the printed member inside
    fields = REGISTRY["lpv_of"].Params.model_fields
    for name, base, _ in fam.targets:
        assert fields[name].default == base          # knob 1 is the printed member
        low, high = fam.params(fam.low)[name], fam.params(fam.high)[name]
        # both ends are values its parameter accepts
        REGISTRY["lpv_of"].Params(**{name: low})
        REGISTRY["lpv_of"].Params(**{name: high})


def test_the_margins_table_covers_the_study_methods_and_every_matched_family():
    settings = ReportSettings()
    compared = settings.margin_methods()
    assert "pd" not in compared and "lpv_of" in compared and "pdlf" in compared
    assert set(compared) == {m for m in settings.study_methods if m != "pd"} | set(
        settings.matched_methods()
    )


@pytest.mark.parametrize("left_out", ["esoft", "lpv_ref9", "lqr"])
def test_a_study_method_left_out_is_neither_matched_nor_in_the_margins(left_out):
    settings = ReportSettings(
        study_methods=tuple(m for m in ReportSettings().study_methods if m != left_out)
    )
    assert left_out not in settings.matched_methods() and left_out not in settings.margin_methods()
    assert "lpv_of" in settings.matched_methods()


def test_no_baseline_studied_means_no_comparison():
    settings = ReportSettings(methods=("ptadp",), study_methods=("ptadp", "pd"))
    assert settings.matched_methods() == [] and settings.margin_methods() == ["ptadp"]
