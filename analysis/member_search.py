"""The matched-member search of a tuning family: a coarse grid, then a pattern search in log knob.

The rule it applies (admissible, qualifying, the distance D and its tie) is
:mod:`analysis.tuning`'s; this module finds the member the rule chooses without assuming a
unimodal D or an energy that grows along the family (:class:`MemberSearch`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial

import numpy as np

from analysis.tuning import DISTANCE_TIE, Family, admissible, distance, qualifies
from safeio.errors import ConfigError

#: local minima of the coarse grid refined together, and the levels they share (module docstring)
REFINED_CENTRES = 2
SHARED_LEVELS = 2
#: default most members a search simulates after the coarse grid
MAX_EVALUATIONS = 14


def _rank(row: dict, reference: dict) -> tuple:
    """The rule's order: qualifying members by energy, then admissible ones by D (then energy),
    then admissible ones that never settled by their accuracy ratio, then the rest."""
    if qualifies(row, reference):
        return (0, row["energy_N2m2s"], 0.0)
    if admissible(row) and math.isfinite(distance(row, reference)):
        return (1, distance(row, reference), row["energy_N2m2s"])
    if admissible(row):
        accuracy = reference["steady_accuracy_deg"]
        ratio = row["steady_accuracy_deg"] / accuracy if math.isfinite(accuracy) else 0.0
        return (2, ratio, row["energy_N2m2s"])
    return (3, 0.0, 0.0)


@dataclass(frozen=True)
class Match:
    """The matched member of a family and how it was found.

    Attributes
    ----------
    row : dict
        Its own simulated figures (:func:`evaluate_member`).
    rule : str
        ``"least-energy qualifying"``, ``"closest (no member qualifies)"``, ``"most accurate
        (no admissible member settles)"``, ``"no admissible member (closest shown)"`` or
        ``"no member ran"``.
    evaluations : int
        Members simulated by the search (the coarse grid not counted).
    rows : list of dict
        Every member simulated (grid and search), gentle to aggressive, each with ``distance``
        (D [-]), ``admissible`` (bool) and ``searched`` (False: a grid point).
    resolution : float
        The knob's resolution where the search ended (log knob): the step between the chosen
        member and the members simulated on either side of it, twice the spacing of the level
        the search would have run next (the grid's step when nothing was searched). Below
        ``2 rtol`` when the search refined to its tolerance; above it when the budget ran out
        first.
    """

    row: dict
    rule: str
    evaluations: int
    rows: list
    resolution: float = math.nan


class MemberSearch:
    """The matched-member search of one family, one level at a time (module docstring).

    Use ``while (values := search.next_values()): search.add(evaluate(values))``, then
    :meth:`result`; :func:`match_member` does exactly that.

    Parameters
    ----------
    family : Family
        The family searched.
    sweep : list of dict
        Its coarse grid's rows (:func:`evaluate_member`), at least 2, any order.
    reference : dict
        The reference row (PT-ADP at its printed parameters).
    rtol : float
        Relative knob tolerance (log space): the search stops when the spacing is below it.
    max_evaluations : int
        Most members simulated after the grid (>= 0).
    """

    def __init__(
        self,
        family: Family,
        sweep: list[dict],
        reference: dict,
        *,
        rtol: float = 0.01,
        max_evaluations: int = MAX_EVALUATIONS,
    ):
        if len(sweep) < 2:
            raise ConfigError("sweep", "must hold at least 2 members", len(sweep))
        if not (isinstance(rtol, (int, float)) and math.isfinite(rtol) and rtol > 0):
            raise ConfigError("rtol", "must be a finite number > 0", rtol)
        if (
            isinstance(max_evaluations, bool)
            or not isinstance(max_evaluations, int)
            or max_evaluations < 0
        ):
            raise ConfigError("max_evaluations", "must be an integer >= 0", max_evaluations)
        self.family, self.reference = family, reference
        self.rtol, self.budget = float(rtol), max_evaluations
        self.seen = {float(r["value"]): {**r, "searched": False} for r in sweep}
        grid = sorted(self.seen)
        logs = np.log(grid)
        self.spacing = float(np.max(np.diff(logs))) / 2.0  # the first level's half-step
        self.low, self.high = min(grid), max(grid)
        self.evaluations = 0
        self.levels = 0
        ranks = [_rank(self.seen[v], reference) for v in grid]
        last = len(grid) - 1
        minima = [
            i
            for i in range(len(grid))
            if ranks[i][0] < 3
            and (i == 0 or ranks[i] <= ranks[i - 1])
            and (i == last or ranks[i] <= ranks[i + 1])
        ]
        minima.sort(key=lambda i: ranks[i])
        self.centres = [grid[i] for i in minima[:REFINED_CENTRES]]
        self._pending: list[float] = []

    def next_values(self) -> list[float]:
        """The knob values of the next level to simulate (empty: the search is over).

        A level whose every new value is outside the range or already simulated (a search that
        starts from another search's members) costs nothing: the centres move among the members
        seen and the spacing halves, until a level asks for a new member or the spacing is below
        the tolerance.
        """
        while True:
            if self.levels >= SHARED_LEVELS:
                self.centres = self.centres[:1]
            if not self.centres or self.spacing < self.rtol:
                return []
            values = []
            for c in self.centres:
                for step in (-self.spacing, self.spacing):
                    v = float(math.exp(math.log(c) + step))
                    if self.low <= v <= self.high and v not in self.seen and v not in values:
                        values.append(v)
            if values:
                break
            self._next_level()
        if self.evaluations + len(values) > self.budget:
            return []
        self._pending = values
        return list(values)

    def add(self, rows: list[dict]) -> None:
        """Record the rows of the values :meth:`next_values` gave, move the centres, halve the
        spacing."""
        if len(rows) != len(self._pending):
            raise ConfigError(
                "rows", f"must be the {len(self._pending)} members asked for", len(rows)
            )
        for v, row in zip(self._pending, rows):
            self.seen[v] = {**row, "searched": True}
        self.evaluations += len(rows)
        self._pending = []
        self._next_level()

    def _next_level(self) -> None:
        """Move each centre to the best member seen within the spacing, then halve it."""
        moved = []
        for c in self.centres:
            near = [v for v in self.seen if abs(math.log(v / c)) <= self.spacing * (1 + 1e-9)]
            best = min(near, key=lambda v: (_rank(self.seen[v], self.reference), v != c))
            if best not in moved:
                moved.append(best)
        self.centres = sorted(moved, key=lambda v: _rank(self.seen[v], self.reference))
        self.spacing /= 2.0
        self.levels += 1

    def result(self) -> Match:
        """The matched member among every member simulated (module docstring)."""
        order = sorted(self.seen, reverse=not self.family.aggressive_high)  # gentle first
        rows = [
            {
                **self.seen[v],
                "distance": distance(self.seen[v], self.reference),
                "admissible": admissible(self.seen[v]),
            }
            for v in order
        ]
        good = [r for r in rows if qualifies(r, self.reference)]
        step = 2.0 * self.spacing  # the last level's step
        found = partial(Match, evaluations=self.evaluations, rows=rows, resolution=step)
        if good:
            return found(min(good, key=lambda r: r["energy_N2m2s"]), "least-energy qualifying")
        near = [r for r in rows if r["admissible"] and math.isfinite(r["distance"])]
        if near:
            closest = min(r["distance"] for r in near)
            ties = [r for r in near if r["distance"] <= (1.0 + DISTANCE_TIE) * closest]
            chosen = min(ties, key=lambda r: r["energy_N2m2s"])
            return found(chosen, "closest (no member qualifies)")
        unsettled = [r for r in rows if r["admissible"]]
        if unsettled:
            chosen = min(unsettled, key=lambda r: (r["steady_accuracy_deg"], r["energy_N2m2s"]))
            return found(chosen, "most accurate (no admissible member settles)")
        ran = [r for r in rows if math.isfinite(r["distance"])]
        if ran:
            chosen = min(ran, key=lambda r: r["distance"])
            return found(chosen, "no admissible member (closest shown)")
        return found(rows[0], "no member ran")


def match_member(
    family: Family,
    sweep: list[dict],
    reference: dict,
    evaluate,
    *,
    rtol: float = 0.01,
    max_evaluations: int = MAX_EVALUATIONS,
) -> Match:
    """The matched member of ``family`` (module docstring), from its grid rows and ``evaluate``.

    Parameters
    ----------
    family : Family
        The family searched.
    sweep : list of dict
        Rows of :func:`evaluate_member` over the coarse grid (any order).
    reference : dict
        The reference row (PT-ADP at its printed parameters).
    evaluate : callable
        ``evaluate(values) -> rows``: simulates the members at a list of knob values.
    rtol : float
        Relative knob tolerance of the search (log space).
    max_evaluations : int
        Most members the search simulates after the grid.

    Returns
    -------
    Match
        The chosen member, its row, how it was chosen and every member simulated.
    """
    search = MemberSearch(family, sweep, reference, rtol=rtol, max_evaluations=max_evaluations)
    while values := search.next_values():
        search.add(list(evaluate(values)))
    return search.result()
