"""Tuning families and the matching rule.

The rule is first run on a toy family whose answer is known in closed form; then each real
family's knob range is checked against its end conditions on the paper scenario.
"""

from __future__ import annotations

import math

import pytest

from analysis.member_search import MAX_EVALUATIONS, MemberSearch, match_member
from analysis.tuning import (DISTANCE_TIE, PDLF_DESIGN_POINTS, SATURATION_MAX, Family,
                             admissible, distance, evaluate_member, pareto_mask, qualifies,
                             why_not_admissible)
from analysis.tuning import family as tuning_family
from nonlinear.scenario import paper

#: a toy family: t_s = 2 / k, accuracy = 0.1 / k, energy = k^2 (more aggressive with k)
TOY = Family("toy", "k", "-", 0.1, 100.0, True, (("k", 1.0, 1.0),))


def toy_row(k: float) -> dict:
    return {"method": "toy", "value": k, "status": "ok", "t_s_0.1_s": 2.0 / k, "steady_accuracy_deg": 0.1 / k,
            "energy_N2m2s": k * k, "peak_moment_Nm": k, "saturation_fraction": 0.0, "limit_cycle": None}


def many(row):
    """The search's evaluator from a one-member toy row."""
    return lambda values: [row(v) for v in values]


def test_the_rule_finds_the_least_energy_qualifying_member_of_a_toy_family():
    # reference t_s = 1 s and accuracy 0.04 deg: t_s <= 1 needs k >= 2, accuracy <= 0.04 needs k >= 2.5
    reference = {"t_s_0.1_s": 1.0, "steady_accuracy_deg": 0.04}
    sweep = [toy_row(k) for k in TOY.sweep_values(8)]
    match = match_member(TOY, sweep, reference, many(toy_row), rtol=1e-4, max_evaluations=40)
    assert match.rule == "least-energy qualifying"
    assert match.row["value"] == pytest.approx(2.5, rel=1e-3) and qualifies(match.row, reference)
    assert all(r["energy_N2m2s"] >= match.row["energy_N2m2s"] for r in sweep if qualifies(r, reference))
    assert match.evaluations <= 40


def test_without_a_qualifying_member_the_closest_one_is_found():
    # the toy family's accuracy never beats 1e-4 deg inside its range: the closest member is the
    # most aggressive end, where D = max(t_s/t_ref, a/a_ref) is smallest
    reference = {"t_s_0.1_s": 1.0, "steady_accuracy_deg": 1e-4}
    small = Family("toy", "k", "-", 0.1, 10.0, True, (("k", 1.0, 1.0),))
    sweep = [toy_row(k) for k in small.sweep_values(6)]
    match = match_member(small, sweep, reference, many(toy_row), rtol=1e-3)
    assert match.rule.startswith("closest") and match.row["value"] == pytest.approx(10.0, rel=1e-2)


def test_where_the_distance_is_flat_the_least_energy_closest_member_is_chosen():
    # t_s = 4 s whatever k (set by the scenario, not the gains) and accuracy 0.1/k: D = max(4, 2/k) is
    # flat at 4 from k = 0.5 on, so those members are equally close and the least-energy one, the
    # gentlest within the 1 % tie (D <= 4.04, k >= 2 / 4.04), wins (not the most aggressive end)
    reference = {"t_s_0.1_s": 1.0, "steady_accuracy_deg": 0.05}
    small = Family("toy", "k", "-", 0.1, 100.0, True, (("k", 1.0, 1.0),))

    def row(k):
        return {**toy_row(k), "t_s_0.1_s": 4.0}

    match = match_member(small, [row(k) for k in small.sweep_values(8)], reference, many(row), rtol=1e-3)
    assert match.rule.startswith("closest") and 2.0 / (4.0 * (1.0 + DISTANCE_TIE)) <= match.row["value"] <= 0.75


def two_minima_row(k: float) -> dict:
    """A toy family whose D has a wide local minimum (D = 2 at log10 k = -0.5), a flat stretch
    (D = 3 for log10 k in [0, 1]) and a narrow global minimum (D = 1.2 at log10 k = 1.35) that
    falls between the points of an 8-point grid over [0.1, 100]: there the grid's best point is
    the local minimum's (D = 2.14 at log10 k = -0.571) and the global one is found only by
    refining the second-best local minimum of the grid. Energy k^2."""
    x = math.log10(k)
    d = min(3.0, 2.0 + 2.0 * abs(x + 0.5), 1.2 + 6.0 * abs(x - 1.35))
    return {"method": "toy", "value": k, "status": "ok", "t_s_0.1_s": d, "steady_accuracy_deg": 0.01,
            "energy_N2m2s": k * k, "peak_moment_Nm": k, "saturation_fraction": 0.0, "limit_cycle": None}


def test_a_second_minimum_past_a_flat_stretch_is_found():
    reference = {"t_s_0.1_s": 1.0, "steady_accuracy_deg": 0.01}      # D = t_s here
    sweep = [two_minima_row(k) for k in TOY.sweep_values(8)]
    grid_best = min(sweep, key=lambda r: distance(r, reference))
    assert math.log10(grid_best["value"]) == pytest.approx(-0.571, abs=1e-3)      # the trap is set
    match = match_member(TOY, sweep, reference, many(two_minima_row), rtol=1e-3, max_evaluations=MAX_EVALUATIONS)
    assert match.rule.startswith("closest")
    assert math.log10(match.row["value"]) == pytest.approx(1.35, abs=0.02)
    assert distance(match.row, reference) < 1.35                      # the global minimum, D = 1.2
    assert match.evaluations <= MAX_EVALUATIONS


def test_a_search_started_from_another_searchs_members_refines_to_its_tolerance():
    # the single-bar searches start from every member the matched search simulated, so a level may
    # find all its values simulated already. Here the least-energy qualifying member seen is
    # c = 2.5 e^0.2 and both neighbours of the first two levels (c e^(+-h), c e^(+-h/2), h the
    # grid's half-step, 0.49) are among the members given. The answer is k = 2.5 (accuracy
    # 0.04 deg): the search must go on past those free levels to it, not stop at c. Three levels
    # of two members each reach a spacing of h/16 = 0.031, the last one above the tolerance.
    reference = {"t_s_0.1_s": math.inf, "steady_accuracy_deg": 0.04}
    c = 2.5 * math.exp(0.2)
    start = [*TOY.sweep_values(8), c]
    h = MemberSearch(TOY, [toy_row(k) for k in start], reference).spacing
    seen = [*start, *(math.exp(math.log(c) + s * f * h) for s in (-1, 1) for f in (1.0, 0.5))]
    assert MemberSearch(TOY, [toy_row(k) for k in seen], reference).spacing == h  # the trap is set
    asked = []

    def evaluate(values):
        asked.extend(values)
        return [toy_row(v) for v in values]

    match = match_member(TOY, [toy_row(k) for k in seen], reference, evaluate, rtol=0.02,
                         max_evaluations=6)
    assert asked, "the search ended without refining"
    assert not set(asked) & set(seen)  # no member simulated twice
    assert match.rule == "least-energy qualifying" and qualifies(match.row, reference)
    # the last level's step is h/16: the chosen member is within it of the bar's crossing, on its
    # qualifying side, and that step is the resolution it states
    assert len(asked) == 6 and match.resolution == pytest.approx(h / 16.0)
    assert 2.5 <= match.row["value"] <= 2.5 * math.exp(match.resolution)
    unlimited = match_member(TOY, [toy_row(k) for k in seen], reference, many(toy_row),
                             rtol=0.02, max_evaluations=40)
    assert unlimited.resolution < 2 * 0.02
    assert 2.5 <= unlimited.row["value"] <= 2.5 * math.exp(unlimited.resolution)


@pytest.mark.parametrize("flaw, field, value", [("saturated", "saturation_fraction", SATURATION_MAX * 2.0),
                                                ("limit cycle", "limit_cycle", "roll 23.4 Hz 15.5 deg")])
def test_a_member_past_the_aggressive_end_is_rejected(flaw, field, value):
    # the toy family qualifies from k = 2.5 on, but every member above k = 2 saturates (or is in a
    # limit cycle): no member qualifies, and the closest admissible one is the k = 2 boundary,
    # never a flawed member however close it comes
    reference = {"t_s_0.1_s": 1.0, "steady_accuracy_deg": 0.04}

    def row(k):
        return {**toy_row(k), field: value} if k > 2.0 else {**toy_row(k), "limit_cycle": None}

    match = match_member(TOY, [row(k) for k in TOY.sweep_values(8)], reference, many(row), rtol=1e-3)
    assert admissible(match.row) and match.rule.startswith("closest")
    assert match.row["value"] == pytest.approx(2.0, rel=0.02) and match.row["value"] <= 2.0
    flawed = [r for r in match.rows if r["value"] > 2.0]
    assert flawed and not any(r["admissible"] for r in flawed)
    assert flaw in why_not_admissible(flawed[-1])


def test_the_lqr_limit_cycle_is_found_and_rejected_on_the_paper_scenario():
    """Q x193, the member the unguarded rule chose, is a 23 Hz roll limit cycle that saturates 12 %
    of the time; Q x100 is neither (the issue's re-measured figures)."""
    family = tuning_family("lqr")
    cycling = evaluate_member(family, 193.0, paper())
    calm = evaluate_member(family, 100.0, paper())
    assert cycling["limit_cycle"] and cycling["limit_cycle"].startswith("roll")
    assert cycling["saturation_fraction"] > 0.1 and not admissible(cycling)
    assert calm["limit_cycle"] is None and calm["saturation_fraction"] <= SATURATION_MAX and admissible(calm)


def test_the_pareto_mask_keeps_only_undominated_rows():
    rows = [toy_row(k) for k in (1.0, 2.0, 4.0)] + [{**toy_row(3.0), "energy_N2m2s": 100.0}]
    assert pareto_mask(rows) == [True, True, True, False]   # k = 3 costs more than k = 4 and does worse


def test_members_set_their_parameters():
    assert tuning_family("esoft").params(2.0) == {"kappa_1": 1.2, "kappa_2": 1.0, "kappa_3": 4.0, "kappa_4": 2.0}
    lqr = tuning_family("lqr").params(4.0)
    assert lqr == {"e1_max_deg": 2.5, "e2_max_deg_s": 5.0, "xi_max_deg_s": 2.5}   # Q x 4: maxima / 2
    assert tuning_family("ptadp").params(1.5) == {"T_c": 1.5}


@pytest.mark.parametrize("method", ["ptadp", "esoft", "lqr", "lpv_ref9", "pdlf", "lpv_of"])
def test_each_knob_range_spans_too_gentle_to_too_aggressive(method):
    family = tuning_family(method)
    gentle_value, aggressive_value = family.sweep_values(2)
    base = {"n_points": PDLF_DESIGN_POINTS} if method == "pdlf" else {}   # the family's design grid
    gentle = evaluate_member(family, float(gentle_value), paper(), base)
    aggressive = evaluate_member(family, float(aggressive_value), paper(), base)
    assert gentle["status"] == "ok" and math.isinf(gentle["t_s_0.1_s"])   # never settles to 0.1 deg
    assert aggressive["status"] == "ok" and aggressive["saturation_fraction"] > 0.01


def test_the_matched_lpv_ref9_member_is_admissible_and_certified_at_the_printed_gamma_and_lambda():
    from analysis.comparison import printed_member
    from analysis.runs import cached_controller

    scenario = paper()
    family = tuning_family("lpv_ref9")
    reference = printed_member("ptadp", scenario)
    sweep = [evaluate_member(family, float(v), scenario) for v in family.sweep_values(3)]
    match = match_member(family, sweep, reference, lambda values: [evaluate_member(family, v, scenario)
                                                                   for v in values], rtol=0.05, max_evaluations=4)
    assert admissible(match.row)            # W_e 1e5 (3.5 % saturated), the unguarded choice, is not
    assert match.row["saturation_fraction"] <= SATURATION_MAX and match.row["value"] < family.high
    controller = cached_controller("lpv_ref9", scenario.vehicle, family.params(match.row["value"]))
    assert controller.design.certified
    assert controller.params.gamma == 3.5 and controller.params.decay == 0.5
    assert all(r.synthesis.gamma <= 3.5 and r.synthesis.decay >= 0.5 for r in controller.design.regions)
