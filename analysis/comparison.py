"""The fair comparison: every method at its printed parameters, along its family, and matched.

:func:`comparison_study` runs, on one scenario,

* the reference: PT-ADP at its printed parameters;
* each family of :mod:`analysis.tuning` swept over ``points`` knob values (the Pareto data:
  worst t_s(0.1 deg) and steady accuracy against moment energy and peak);
* each baseline's matched member by the rule of :func:`analysis.tuning.match_member`;
* each baseline at its printed parameters, beside its matched member.

Every number comes from a simulation of that member; the sweep points run in parallel
(:func:`analysis.backends.parallel_map`), and so do the baselines' searches, each of which runs its
members one after another.
"""

from __future__ import annotations

from functools import partial

from analysis.backends import parallel_map
from analysis.runs import cached_controller, simulate_quietly
from analysis.metrics import method_metrics
from analysis.tuning import FAMILIES, evaluate_member, match_member, pareto_mask, summarise
from safeio.errors import ConfigError

#: the method every baseline is matched against
REFERENCE = "ptadp"


def printed_member(method: str, scenario, params: dict | None = None) -> dict:
    """The method at its printed (default) parameters, as a row like :func:`evaluate_member`'s.

    Parameters
    ----------
    method : str
        Registered controller name.
    scenario : Scenario
        The scenario run.
    params : dict, optional
        Parameters that replace the printed ones.

    Returns
    -------
    dict
        The row: :func:`~analysis.tuning.summarise`'s figures and the parameters.
    """
    row = {"method": method, "knob": "printed", "value": float("nan")}
    try:
        controller = cached_controller(method, scenario.vehicle, params or {})
    except ConfigError as exc:
        return {**row, **summarise(None, "rejected", str(exc))}
    outcome = simulate_quietly(scenario, controller)
    metrics = method_metrics(outcome.result) if outcome.ok else None
    return {**row, **summarise(metrics, outcome.status, outcome.message)}


def _sweep_point(job, scenario):
    method, value = job
    return evaluate_member(FAMILIES[method], value, scenario)


def _match_and_print(method, scenario, sweeps, reference, rtol):
    """One baseline's matched member (its search one member after another) and its printed row."""
    family = FAMILIES[method]
    match = match_member(family, sweeps[method], reference,
                         lambda value: evaluate_member(family, value, scenario), rtol=rtol)
    return ({**match.row, "rule": match.rule, "evaluations": match.evaluations},
            printed_member(method, scenario))


def comparison_study(scenario, methods=("esoft", "lpv_ref9", "lqr"), *, points: int = 8,
                     workers: int | None = None, rtol: float = 0.02) -> dict:
    """Sweep, match and compare (module docstring).

    Parameters
    ----------
    scenario : Scenario
        Usually the paper scenario.
    methods : sequence of str
        The baselines (each must have a family in :data:`analysis.tuning.FAMILIES`).
    points : int
        Knob values per family sweep, >= 8 for the report.
    workers : int, optional
        Processes for the sweep and the searches (default 1).
    rtol : float
        Relative knob tolerance of the matching search.

    Returns
    -------
    dict
        ``reference`` (row), ``printed`` ({method: row}), ``sweeps`` ({method: rows, each with
        ``pareto``: undominated within its family}), ``matched`` ({method: row with ``rule`` and
        ``evaluations``}), ``families`` ({method: knob, unit, range, limits}).
    """
    unknown = [m for m in (REFERENCE, *methods) if m not in FAMILIES]
    if unknown:
        raise ConfigError("methods", f"have no tuning family: {unknown}; families: {sorted(FAMILIES)}")
    reference = printed_member(REFERENCE, scenario)
    if reference["status"] != "ok":
        raise ConfigError(REFERENCE, f"the reference run failed: {reference['message']}")
    everyone = (REFERENCE, *methods)
    jobs = [(m, float(v)) for m in everyone for v in FAMILIES[m].sweep_values(points)]
    rows = parallel_map(partial(_sweep_point, scenario=scenario), jobs, workers)
    sweeps = {m: [r for r in rows if r["method"] == m] for m in everyone}
    for family_rows in sweeps.values():
        for row, front in zip(family_rows, pareto_mask(family_rows)):
            row["pareto"] = front
    searches = parallel_map(partial(_match_and_print, scenario=scenario, sweeps=sweeps, reference=reference,
                                    rtol=rtol), list(methods), workers)
    matched = {m: found for m, (found, _) in zip(methods, searches)}
    printed = {m: row for m, (_, row) in zip(methods, searches)}
    families = {m: {"knob": FAMILIES[m].knob, "unit": FAMILIES[m].unit, "range": [FAMILIES[m].low, FAMILIES[m].high],
                    "limits": FAMILIES[m].limits} for m in everyone}
    return {"reference": reference, "printed": printed, "sweeps": sweeps, "matched": matched, "families": families}


def ratios(row: dict, reference: dict) -> dict:
    """The reference's peak moment and energy over a baseline row's (below 1: PT-ADP uses less).

    Parameters
    ----------
    row : dict
        A baseline's row.
    reference : dict
        PT-ADP's row.

    Returns
    -------
    dict
        ``peak_moment`` and ``energy``: reference over baseline [-].
    """
    out = {}
    for key in ("peak_moment_Nm", "energy_N2m2s"):
        out[key] = reference[key] / row[key] if row["status"] == "ok" and row[key] > 0 else float("nan")
    return out
