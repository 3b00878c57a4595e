"""The fair comparison: every method at its printed parameters, along its family, and matched.

:func:`comparison_study` runs, on one scenario,

* the reference: PT-ADP at its printed parameters;
* each family of :mod:`analysis.tuning` swept over ``points`` knob values (the Pareto data:
  worst t_s(0.1 deg) and steady accuracy against moment energy and peak);
* each baseline's matched member by the rule of :mod:`analysis.tuning` (admissible members only:
  no more than 1 % of the time saturated, no surface limit cycle; a coarse grid, then a
  pattern search around its best local minima);
* each baseline at its printed parameters, beside its matched member;
* for the baselines asked (``bar_methods``, claim C3's), the least-energy admissible member at
  each bar alone: at equal t_s and at equal accuracy.

Every number comes from a simulation of that member. The grid points run in parallel
(:func:`analysis.backends.parallel_map`), and so does each level of the searches: one parallel
map simulates the next members of every family's search together. Runs: the reference, each
family's grid, each baseline's printed member and each search's members (bounded by its budget:
:data:`analysis.member_search.MAX_EVALUATIONS` for a match, :data:`BAR_EVALUATIONS` for a single
bar); the study returns the count as ``runs``, in which a member that two searches ask for
counts twice, though it is flown once (:class:`_Members`). For the report (8-point grids, three
baselines, pdlf at 4 points, two single-bar searches for each of C3's two baselines) that is at
most 1 + 36 + 4 + 3 x 14 + 2 + 4 x 6 = 109 runs.
"""

from __future__ import annotations

import copy
from functools import partial

from analysis.backends import parallel_map
from analysis.member_search import MAX_EVALUATIONS, MemberSearch
from analysis.tuning import (
    BARS,
    families,
    family,
    pareto_mask,
    run_row,
    single_bar,
)
from safeio.errors import ConfigError

#: the method every baseline is matched against
REFERENCE = "ptadp"
#: most members each single-bar search simulates (it starts from every member the matched
#: search simulated, so it only refines)
BAR_EVALUATIONS = 6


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
        The row: :func:`~analysis.tuning.run_row`'s figures with ``method``, ``knob`` "printed"
        and ``value`` NaN.
    """
    row = {"method": method, "knob": "printed", "value": float("nan")}
    return {**row, **run_row(method, scenario, params or {})}


def _flown(job, scenario):
    method, params = job
    return run_row(method, scenario, params)


class _Members:
    """The members one study simulates: each controller flown once, however often asked.

    Two searches of a family (the single-bar searches of one baseline) may ask for the same
    member, in one level or in two; a member is the controller its parameters make
    (:func:`analysis.runs.controller_key`), and its row is :func:`evaluate_member`'s, the run
    made for the first that asked.
    """

    def __init__(self, scenario, workers):
        self._scenario, self._workers = scenario, workers
        self._rows: dict = {}

    def rows(self, jobs: list) -> list[dict]:
        """:func:`evaluate_member`'s row of each ``(method, value, base)``, in order; the members
        not flown yet flown in one parallel map."""
        from analysis.runs import controller_key

        keyed, todo = [], {}
        for method, value, base in jobs:
            params = {**base, **family(method).params(value)}
            key = controller_key(method, self._scenario.vehicle, params)
            keyed.append((method, value, key))
            if key not in self._rows:
                todo.setdefault(key, (method, params))
        flown = partial(_flown, scenario=self._scenario)
        self._rows.update(zip(todo, parallel_map(flown, list(todo.values()), self._workers)))
        return [
            {"method": m, "knob": family(m).knob, "value": float(v), **copy.deepcopy(self._rows[k])}
            for m, v, k in keyed
        ]


def _printed(job, scenario):
    method, base = job
    return printed_member(method, scenario, base)


def comparison_study(
    scenario,
    methods=("esoft", "lpv_ref9", "lqr"),
    *,
    points: int = 8,
    workers: int | None = None,
    rtol: float = 0.02,
    base_params: dict | None = None,
    max_evaluations: int = MAX_EVALUATIONS,
    bar_methods=(),
) -> dict:
    """Sweep, match and compare (module docstring).

    Parameters
    ----------
    scenario : Scenario
        Usually the paper scenario.
    methods : sequence of str
        The baselines (each must have a family in :func:`analysis.tuning.families`).
    points : int
        Knob values of each family's coarse grid, >= 8 for the report (a family with its own
        ``Family.points`` uses the smaller of the two).
    workers : int, optional
        Processes for the grid and for each level of the searches (default 1).
    rtol : float
        Relative knob tolerance of the matching search.
    base_params : dict, optional
        ``{method: parameters}`` fixed under each family's knob, and of its printed member
        (e.g. the pdlf design grid).
    max_evaluations : int
        Most members each search simulates after the grid (a family with its own
        ``Family.max_evaluations`` uses the smaller of the two).
    bar_methods : sequence of str
        Baselines (among ``methods``) whose least-energy member at each bar alone is also found:
        at equal t_s and at equal accuracy (:func:`analysis.tuning.single_bar`; each search
        starts from every member the matched search simulated and simulates at most
        :data:`BAR_EVALUATIONS` more).

    Returns
    -------
    dict
        ``reference`` (row), ``printed`` ({method: row}), ``sweeps`` ({method: grid rows, each
        with ``pareto``: undominated within its family}), ``matched`` ({method: row with
        ``rule``, ``evaluations``, ``resolution`` (log knob) and ``params``}), ``searched``
        ({method: every member simulated, gentle to aggressive, with ``distance``,
        ``admissible`` and ``searched``}),
        ``bars`` ({method: {"t_s": row, "accuracy": row}} for ``bar_methods``, rows as
        ``matched``'s), ``families`` ({method: knob, unit, range, limits, grid points, budget})
        and ``runs`` (members simulated in all).
    """
    known = families()
    unknown = [m for m in (REFERENCE, *methods, *bar_methods) if m not in known]
    if not set(bar_methods) <= set(methods):
        raise ConfigError(
            "bar_methods", f"must be among the methods {list(methods)}", list(bar_methods)
        )
    if unknown:
        raise ConfigError("methods", f"have no tuning family: {unknown}; families: {sorted(known)}")
    base = {m: dict((base_params or {}).get(m, {})) for m in (REFERENCE, *methods)}
    reference = printed_member(REFERENCE, scenario, base[REFERENCE])
    if reference["status"] != "ok":
        raise ConfigError(REFERENCE, f"the reference run failed: {reference['message']}")
    everyone = (REFERENCE, *methods)
    grid = {m: known[m].grid_points(points) for m in everyone}
    budget = {m: known[m].budget(max_evaluations) for m in methods}
    jobs = [(m, float(v), base[m]) for m in everyone for v in known[m].sweep_values(grid[m])]
    jobs_printed = [(m, base[m]) for m in methods]
    members = _Members(scenario, workers)
    rows = members.rows(jobs)
    printed = dict(
        zip(methods, parallel_map(partial(_printed, scenario=scenario), jobs_printed, workers))
    )
    sweeps = {m: [r for r in rows if r["method"] == m] for m in everyone}
    for family_rows in sweeps.values():
        for row, front in zip(family_rows, pareto_mask(family_rows)):
            row["pareto"] = front
    searches = {
        m: MemberSearch(known[m], sweeps[m], reference, rtol=rtol, max_evaluations=budget[m])
        for m in methods
    }
    _run_levels(searches, base, members)
    matched, searched = {}, {}
    for m, search in searches.items():
        match = search.result()
        matched[m] = _chosen(match, m, base[m])
        searched[m] = match.rows
    bar_searches = {
        (m, bar): MemberSearch(
            known[m],
            searched[m],
            single_bar(reference, bar),
            rtol=rtol,
            max_evaluations=min(budget[m], BAR_EVALUATIONS),
        )
        for m in bar_methods
        for bar in BARS
    }
    _run_levels(bar_searches, {key: base[key[0]] for key in bar_searches}, members)
    bars = {
        m: {bar: _chosen(bar_searches[m, bar].result(), m, base[m]) for bar in BARS}
        for m in bar_methods
    }
    knobs = {
        m: {
            "knob": known[m].knob,
            "unit": known[m].unit,
            "range": [known[m].low, known[m].high],
            "limits": known[m].limits,
            "grid_points": grid[m],
            "max_evaluations": budget.get(m, 0),
        }
        for m in everyone
    }
    every = (*searches.values(), *bar_searches.values())
    runs = 1 + len(jobs) + len(jobs_printed) + sum(s.evaluations for s in every)
    return {
        "reference": reference,
        "printed": printed,
        "sweeps": sweeps,
        "matched": matched,
        "searched": searched,
        "bars": bars,
        "families": knobs,
        "runs": runs,
    }


def _chosen(match, method: str, base: dict) -> dict:
    """A search's chosen row with its rule, its search's evaluations, the knob resolution it
    reached (log knob) and its full parameters."""
    params = {**base, **family(method).params(match.row["value"])}
    return {
        **match.row,
        "rule": match.rule,
        "evaluations": match.evaluations,
        "resolution": match.resolution,
        "params": params,
    }


def _run_levels(searches: dict, base: dict, members: _Members) -> None:
    """Run the searches to their end, one level of every search per parallel map."""
    while True:
        asked = {key: search.next_values() for key, search in searches.items()}
        level = [(key, v) for key, values in asked.items() for v in values]
        if not level:
            return
        jobs = [(searches[key].family.method, v, base[key]) for key, v in level]
        found = members.rows(jobs)
        for key, values in asked.items():
            if values:
                searches[key].add([row for row, (k, _) in zip(found, level) if k == key])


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
        out[key] = (
            reference[key] / row[key] if row["status"] == "ok" and row[key] > 0 else float("nan")
        )
    return out
