"""The report asks analysis/ for its runs and never simulates itself.

No module of ``workbench.report`` may import the simulator (``nonlinear.simulator``) or the
run functions of :mod:`analysis.runs` that fly a scenario (``simulate_quietly``); the paper runs
are :func:`analysis.runs.method_runs`. The import check is first shown to catch such an import
inside a function of a synthetic module.
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np

from tests.test_architecture import ROOT

#: what flies a scenario: (module, name or None for the whole module)
SIMULATING = {("nonlinear.simulator", None), ("nonlinear", "simulator"),
              ("analysis.runs", "simulate_quietly"), ("nonlinear.simulator", "simulate")}


def simulating_imports(source: str) -> list[str]:
    """The imports in ``source`` (anywhere, functions included) of what flies a scenario."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names if (a.name, None) in SIMULATING]
        elif isinstance(node, ast.ImportFrom) and node.module:
            if (node.module, None) in SIMULATING:
                found.append(node.module)
            found += [f"{node.module}.{a.name}" for a in node.names
                      if (node.module, a.name) in SIMULATING]
    return found


def test_the_check_catches_a_simulation_inside_a_function():
    source = ("def runs(s, c):\n    from analysis.runs import simulate_quietly\n"
              "    return simulate_quietly(s, c)\n")
    assert simulating_imports(source) == ["analysis.runs.simulate_quietly"]
    assert simulating_imports("import nonlinear.simulator\n") == ["nonlinear.simulator"]
    assert simulating_imports("from analysis.runs import method_runs\n") == []


def test_no_report_module_simulates():
    modules = sorted((ROOT / "workbench" / "report").rglob("*.py"))
    assert any(p.name == "paper.py" for p in modules)
    offenders = {str(p.relative_to(ROOT)): found for p in modules
                 if (found := simulating_imports(Path(p).read_text()))}
    assert offenders == {}


def test_the_paper_runs_are_the_analysis_runs_of_each_method():
    """method_runs gives each method's own run, the same signals as flying it directly."""
    from analysis.runs import cached_controller, method_runs, simulate_quietly
    from hmv import paper
    from workbench.report import paper as report_paper

    assert report_paper.paper_runs is method_runs
    scenario = paper()
    said = []
    results, failures = method_runs(scenario, ["pd", "esoft"], {"pd": {}}, said.append)
    assert failures == {} and list(results) == ["pd", "esoft"]
    assert said == ["paper run pd", "paper run esoft"]
    direct = simulate_quietly(scenario, cached_controller("esoft", scenario.vehicle, {})).result
    for signal in ("e_gamma", "u_x", "u_y"):
        np.testing.assert_array_equal(results["esoft"][signal], direct[signal])
