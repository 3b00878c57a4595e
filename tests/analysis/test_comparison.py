"""analysis.comparison: the Pareto sweep and the matched-member searches, serial and in parallel."""

from __future__ import annotations

import json

from analysis.comparison import comparison_study
from analysis.member_search import MAX_EVALUATIONS
from analysis.tuning import FAMILIES
from nonlinear.scenario import build_scenario


def test_parallel_study_equals_the_serial_one():
    """Every member is a deterministic simulation, so the sweep and the searches give the same rows
    (every figure, the matched knob values and the search's evaluation counts) in 1 and 2 workers."""
    scenario = build_scenario("paper").replace(duration_s=5.0)   # short: the equality is the point
    serial = comparison_study(scenario, ("esoft", "lqr"), points=2, workers=1, rtol=0.5)
    parallel = comparison_study(scenario, ("esoft", "lqr"), points=2, workers=2, rtol=0.5)
    assert json.dumps(parallel, sort_keys=True) == json.dumps(serial, sort_keys=True)
    assert set(parallel["matched"]) == {"esoft", "lqr"}
    for method, row in parallel["matched"].items():   # a member of its family, found by one of the rules
        family = FAMILIES[method]
        assert family.low <= row["value"] <= family.high, (method, row["value"])
        assert row["rule"].startswith(("least-energy qualifying", "closest", "most accurate", "no admissible",
                                       "no member ran")), row["rule"]
        assert 0 <= row["evaluations"] <= parallel["families"][method]["max_evaluations"] == MAX_EVALUATIONS
        assert row["value"] in [r["value"] for r in parallel["searched"][method]]   # a member simulated
    grids = sum(len(rows) for rows in parallel["sweeps"].values())
    searches = sum(row["evaluations"] for row in parallel["matched"].values())
    assert parallel["runs"] == 1 + grids + len(parallel["printed"]) + searches    # every simulation counted
