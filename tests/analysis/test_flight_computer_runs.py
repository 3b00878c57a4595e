"""The paper scenario with the idealised and with the realistic flight computer (analysis.flight_computer_runs)."""

from __future__ import annotations

import json

from analysis.flight_computer_runs import realistic_comparison, setting_scenarios
from analysis.metrics import method_metrics
from hmv.registry import make_controller
from nonlinear.simulator import simulate


def test_both_settings_for_a_method_with_the_ideal_one_unchanged():
    base = setting_scenarios("paper")["ideal"].replace(duration_s=6.0)
    out = realistic_comparison(("pd",), base=base, workers=1)
    json.dumps(out)                                                   # JSON-ready
    ideal, realistic = out["settings"]["ideal"], out["settings"]["realistic"]
    assert ideal["surface_rate_limit_deg_s"] is None and realistic["surface_rate_limit_deg_s"] == 400.0
    assert ideal["flight_computer"]["sample_time_s"] == 0.0 and realistic["flight_computer"]["update"] == "discrete"
    runs = out["methods"]["pd"]
    assert runs["ideal"]["status"] == runs["realistic"]["status"] == "ok"
    # the ideal setting is the plain run of the scenario
    assert runs["ideal"]["metrics"] == method_metrics(simulate(base, make_controller("pd", base.vehicle)))
    assert runs["realistic"]["metrics"] != runs["ideal"]["metrics"]
    assert "500 Hz" in out["realistic_reasons"]["flight_computer"]
