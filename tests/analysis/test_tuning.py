"""Tuning families and the matching rule.

The rule is first run on a toy family whose answer is known in closed form; then each real
family's knob range is checked against its end conditions on the paper scenario.
"""

from __future__ import annotations

import math

import pytest

from analysis.tuning import FAMILIES, Family, evaluate_member, match_member, pareto_mask, qualifies
from nonlinear.scenario import paper

#: a toy family: t_s = 2 / k, accuracy = 0.1 / k, energy = k^2 (more aggressive with k)
TOY = Family("toy", "k", "-", 0.1, 100.0, True, (("k", 1.0, 1.0),))


def toy_row(k: float) -> dict:
    return {"method": "toy", "value": k, "status": "ok", "t_s_0.1_s": 2.0 / k, "steady_accuracy_deg": 0.1 / k,
            "energy_N2m2s": k * k, "peak_moment_Nm": k, "saturation_fraction": 0.0}


def test_the_rule_finds_the_least_energy_qualifying_member_of_a_toy_family():
    # reference t_s = 1 s and accuracy 0.04 deg: t_s <= 1 needs k >= 2, accuracy <= 0.04 needs k >= 2.5
    reference = {"t_s_0.1_s": 1.0, "steady_accuracy_deg": 0.04}
    sweep = [toy_row(k) for k in TOY.sweep_values(8)]
    match = match_member(TOY, sweep, reference, toy_row, rtol=1e-4, max_evaluations=40)
    assert match.rule == "least-energy qualifying"
    assert match.row["value"] == pytest.approx(2.5, rel=1e-4) and qualifies(match.row, reference)
    assert all(r["energy_N2m2s"] >= match.row["energy_N2m2s"] for r in sweep if qualifies(r, reference))


def test_without_a_qualifying_member_the_closest_one_is_found():
    # the toy family's accuracy never beats 1e-4 deg inside its range: the closest member is the
    # most aggressive end, where D = max(t_s/t_ref, a/a_ref) is smallest
    reference = {"t_s_0.1_s": 1.0, "steady_accuracy_deg": 1e-4}
    small = Family("toy", "k", "-", 0.1, 10.0, True, (("k", 1.0, 1.0),))
    sweep = [toy_row(k) for k in small.sweep_values(6)]
    match = match_member(small, sweep, reference, toy_row, rtol=1e-3)
    assert match.rule.startswith("closest") and match.row["value"] == pytest.approx(10.0, rel=1e-2)


def test_where_the_distance_is_flat_the_least_energy_closest_member_is_chosen():
    # t_s = 4 s whatever k (set by the scenario, not the gains) and accuracy 0.1/k: D = max(4, 2/k) is
    # flat at 4 from k = 0.5 on, so those members are equally close and the least-energy one, the
    # gentlest with k >= 0.5, wins (not the most aggressive end)
    reference = {"t_s_0.1_s": 1.0, "steady_accuracy_deg": 0.05}
    small = Family("toy", "k", "-", 0.1, 100.0, True, (("k", 1.0, 1.0),))

    def row(k):
        return {**toy_row(k), "t_s_0.1_s": 4.0}

    match = match_member(small, [row(k) for k in small.sweep_values(8)], reference, row, rtol=1e-3)
    assert match.rule.startswith("closest") and 0.5 <= match.row["value"] <= 0.75


def test_the_pareto_mask_keeps_only_undominated_rows():
    rows = [toy_row(k) for k in (1.0, 2.0, 4.0)] + [{**toy_row(3.0), "energy_N2m2s": 100.0}]
    assert pareto_mask(rows) == [True, True, True, False]   # k = 3 costs more than k = 4 and does worse


def test_members_set_their_parameters():
    assert FAMILIES["esoft"].params(2.0) == {"kappa_1": 1.2, "kappa_2": 1.0, "kappa_3": 4.0, "kappa_4": 2.0}
    lqr = FAMILIES["lqr"].params(4.0)
    assert lqr == {"e1_max_deg": 2.5, "e2_max_deg_s": 5.0, "xi_max_deg_s": 2.5}   # Q x 4: maxima / 2
    assert FAMILIES["ptadp"].params(1.5) == {"T_c": 1.5}


@pytest.mark.parametrize("method", ["ptadp", "esoft", "lqr", "lpv_ref9"])
def test_each_knob_range_spans_too_gentle_to_too_aggressive(method):
    family = FAMILIES[method]
    gentle_value, aggressive_value = family.sweep_values(2)
    gentle = evaluate_member(family, float(gentle_value), paper())
    aggressive = evaluate_member(family, float(aggressive_value), paper())
    assert gentle["status"] == "ok" and math.isinf(gentle["t_s_0.1_s"])   # never settles to 0.1 deg
    assert aggressive["status"] == "ok" and aggressive["saturation_fraction"] > 0.01


def test_the_matched_lpv_ref9_member_settles_and_is_certified_at_the_printed_gamma_and_lambda():
    from analysis.comparison import printed_member
    from analysis.runs import cached_controller

    scenario = paper()
    family = FAMILIES["lpv_ref9"]
    reference = printed_member("ptadp", scenario)
    sweep = [evaluate_member(family, float(v), scenario) for v in family.sweep_values(3)]
    match = match_member(family, sweep, reference, lambda v: evaluate_member(family, v, scenario), rtol=0.05,
                         max_evaluations=4)
    assert math.isfinite(match.row["t_s_0.1_s"])                      # settles to 0.1 deg
    controller = cached_controller("lpv_ref9", scenario.vehicle, family.params(match.row["value"]))
    assert controller.design.certified
    assert controller.params.gamma == 3.5 and controller.params.decay == 0.5
    assert all(r.synthesis.gamma <= 3.5 and r.synthesis.decay >= 0.5 for r in controller.design.regions)
