"""Tuning families: each method with one aggressiveness knob, its range, and the rule for a match.

A fair comparison does not set a baseline's gains by hand. Each method is a *family* of members
indexed by one knob, from a member too gentle to do the job to one too aggressive:

=========  ==================  ==========================================================
method     knob                what it sets
=========  ==================  ==========================================================
ptadp      ``T_c`` [s]         the prescribed time (``k = 1.4 pi / T_c`` follows from it)
esoft      gain scale [-]      ``kappa_1 .. kappa_4`` times the scale (the observers kept)
lpv_ref9   ``W_e`` [N m/rad]   the attitude-error weight, at the printed gamma = 3.5,
                               lambda = 0.5, epsilon = 1e-4 and 4 regions
lqr        Q scale [-]         Bryson's maxima of e1, e2 and xi divided by sqrt(scale)
=========  ==================  ==========================================================

Each range's ends are checked by the tests: the gentle end does not settle to 0.1 deg by the
end of the paper run, or is a stated limit of the knob; the aggressive end saturates a surface
more than 1 % of the time, or is a stated limit.

The matching rule (:func:`match_member`), applied by the code: the reference is PT-ADP at its
printed parameters. A member *qualifies* when it ran and its worst-channel settling time
t_s(0.1 deg) and its steady accuracy are no worse than the reference's. The matched member is the least-energy
qualifying member. Energy grows with aggressiveness along a family, so that member is the
gentlest qualifying one: it is found by bisection on the knob between the gentlest qualifying
and the most aggressive non-qualifying sweep point (in log space, to a relative tolerance), and
then simulated; nothing is interpolated. When no member qualifies, the matched member is the
one closest to qualifying by the normalised distance
``D = max(t_s / t_s,ref, accuracy / accuracy_ref)``: the minimum of D is refined by
golden-section search between the neighbours of the best sweep point, and of the members
simulated whose D is within 1 % of that minimum, the least-energy one is chosen (where D is flat
along the family, as when a baseline's settling time is set by the sweep rather than by its
gains, this keeps the match from drifting to the most aggressive end).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from analysis.metrics import method_metrics
from analysis.runs import cached_controller, simulate_quietly
from nonlinear.layout import CHANNELS
from safeio.errors import ConfigError


@dataclass(frozen=True)
class Family:
    """One method and its aggressiveness knob.

    Attributes
    ----------
    method : str
        Registry name.
    knob : str
        Name of the knob as the report shows it.
    unit : str
    low, high : float
        The knob's range (both > 0; swept logarithmically).
    aggressive_high : bool
        True when a larger knob is more aggressive.
    targets : tuple of (str, float, float)
        ``(parameter, base, power)``: each member sets ``parameter = base * knob ** power``.
    limits : str
        Which end is a stated limit of the knob rather than a failed member, and why.
    """

    method: str
    knob: str
    unit: str
    low: float
    high: float
    aggressive_high: bool
    targets: tuple
    limits: str = ""

    def params(self, value: float) -> dict:
        """The controller parameters of the member at knob ``value``."""
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ConfigError(f"{self.method}.{self.knob}", "must be a finite number > 0", value)
        return {name: base * float(value) ** power for name, base, power in self.targets}

    def sweep_values(self, points: int) -> np.ndarray:
        """``points`` knob values, log-spaced over the range, gentle to aggressive."""
        if not isinstance(points, int) or not 2 <= points <= 200:
            raise ConfigError("points", "must be an integer in [2, 200]", points)
        values = np.geomspace(self.low, self.high, points)
        return values if self.aggressive_high else values[::-1]

    def gentler(self, a: float, b: float) -> bool:
        """Is knob value ``a`` gentler than ``b``?"""
        return a < b if self.aggressive_high else a > b


_ESO_GAINS = {"kappa_1": 0.6, "kappa_2": 0.5, "kappa_3": 2.0, "kappa_4": 1.0}
_BRYSON = {"e1_max_deg": 5.0, "e2_max_deg_s": 10.0, "xi_max_deg_s": 5.0}

#: the families of the report, by method
FAMILIES = {
    "ptadp": Family("ptadp", "T_c", "s", 0.4, 10.0, False, (("T_c", 1.0, 1.0),)),
    "esoft": Family("esoft", "gain scale", "-", 0.1, 4.0, True,
                    tuple((name, base, 1.0) for name, base in _ESO_GAINS.items())),
    "lpv_ref9": Family("lpv_ref9", "W_e", "N m/rad", 1.0e3, 1.0e5, True, (("W_e", 1.0, 1.0),),
                       "W_e below 1e3 is a limit: at 500 the printed gamma, lambda and regions give no "
                       "certified design (Clarabel optimal_inaccurate in region 1, twice)"),
    "lqr": Family("lqr", "Q scale", "-", 0.01, 1.0e4, True,
                  tuple((name, base, -0.5) for name, base in _BRYSON.items())),
}


def summarise(metrics: dict | None, status: str, message: str = "") -> dict:
    """The worst-channel figures of one run that the comparison uses.

    Keys: ``status``, ``message``, ``t_s_0.1_s`` (inf: never settled; NaN: diverged),
    ``steady_accuracy_deg`` and ``peak_moment_Nm`` (worst channel), ``energy_N2m2s`` (summed
    over the channels), ``saturation_fraction``.

    Parameters
    ----------
    metrics : dict or None
        The run's :func:`~analysis.metrics.method_metrics` (None: it failed).
    status : str
        ``"ok"``, ``"diverged"`` or ``"rejected"``.
    message : str, optional
        Why it failed.

    Returns
    -------
    dict
        The row.
    """
    if metrics is None:
        return {"status": status, "message": message, "t_s_0.1_s": math.nan, "steady_accuracy_deg": math.nan,
                "peak_moment_Nm": math.nan, "energy_N2m2s": math.nan, "saturation_fraction": math.nan}
    channels = metrics["channels"]
    times = [channels[c]["settling_time_s"]["0.1"] for c in CHANNELS]
    return {"status": status, "message": message,
            "t_s_0.1_s": math.inf if any(t is None for t in times) else float(max(times)),
            "steady_accuracy_deg": max(channels[c]["steady_accuracy_deg"] for c in CHANNELS),
            "peak_moment_Nm": max(channels[c]["peak_moment_Nm"] for c in CHANNELS),
            "energy_N2m2s": sum(channels[c]["energy_N2m2s"] for c in CHANNELS),
            "saturation_fraction": float(metrics["saturation_fraction"])}


def evaluate_member(family: Family, value: float, scenario, base_params: dict | None = None) -> dict:
    """Simulate the member at knob ``value`` on ``scenario``: its :func:`summarise` row, with the knob.

    A member whose parameters the controller rejects (an LMI design that does not certify) is a
    row with status ``"rejected"`` and the reason.

    Parameters
    ----------
    family : Family
        The tuning family (controller and knob).
    value : float
        The knob's value.
    scenario : Scenario
        The scenario run.
    base_params : dict, optional
        Fixed parameters under the knob.

    Returns
    -------
    dict
        The :func:`summarise` row with ``value`` and the parameters.
    """
    params = {**(base_params or {}), **family.params(value)}
    row = {"method": family.method, "knob": family.knob, "value": float(value)}
    try:
        controller = cached_controller(family.method, scenario.vehicle, params)
    except ConfigError as exc:
        return {**row, **summarise(None, "rejected", str(exc))}
    outcome = simulate_quietly(scenario, controller)
    metrics = method_metrics(outcome.result) if outcome.ok else None
    return {**row, **summarise(metrics, outcome.status, outcome.message)}


#: members within this relative distance of the closest count as equally close (module docstring)
DISTANCE_TIE = 0.01


def qualifies(row: dict, reference: dict) -> bool:
    """Ran, and no worse than the reference in worst t_s(0.1 deg) and in steady accuracy.

    Parameters
    ----------
    row : dict
        A member's row.
    reference : dict
        The reference row.

    Returns
    -------
    bool
        Whether the row qualifies.
    """
    return (row["status"] == "ok" and row["t_s_0.1_s"] <= reference["t_s_0.1_s"]
            and row["steady_accuracy_deg"] <= reference["steady_accuracy_deg"])


def distance(row: dict, reference: dict) -> float:
    """``max(t_s / t_s,ref, accuracy / accuracy_ref)`` (inf for a run that failed): <= 1
    exactly when the row qualifies.

    Parameters
    ----------
    row : dict
        A member's row.
    reference : dict
        The reference row.

    Returns
    -------
    float
        The distance D [-].
    """
    if row["status"] != "ok":
        return math.inf
    return max(row["t_s_0.1_s"] / reference["t_s_0.1_s"], row["steady_accuracy_deg"] / reference["steady_accuracy_deg"])


@dataclass(frozen=True)
class Match:
    """The matched member of a family and how it was found.

    Attributes
    ----------
    row : dict
        Its own simulated figures (:func:`evaluate_member`).
    rule : str
        ``"least-energy qualifying"`` or ``"closest (no member qualifies)"``.
    evaluations : int
        Members simulated by the search (the sweep not counted).
    """

    row: dict
    rule: str
    evaluations: int


def match_member(family: Family, sweep: list[dict], reference: dict, evaluate, *, rtol: float = 0.01,
                 max_evaluations: int = 12) -> Match:
    """The matched member of ``family`` (module docstring), from its sweep rows and ``evaluate``.

    Parameters
    ----------
    family : Family
    sweep : list of dict
        Rows of :func:`evaluate_member` over the knob (any order).
    reference : dict
        The reference row (PT-ADP at its printed parameters).
    evaluate : callable
        ``evaluate(value) -> row``: simulates one member.
    rtol : float
        Relative knob tolerance of the search (log space).
    max_evaluations : int
        Most members the search simulates.

    Returns
    -------
    Match
        The chosen member, its row, how it was chosen and the rows evaluated.
    """
    rows = sorted(sweep, key=lambda r: r["value"], reverse=not family.aggressive_high)   # gentle first
    count = 0
    good = [r for r in rows if qualifies(r, reference)]
    if good:
        first = good[0]
        i = rows.index(first)
        if i == 0:
            return Match(first, "least-energy qualifying (the gentlest member swept)", 0)
        lo, hi, best = rows[i - 1]["value"], first["value"], first
        while abs(math.log(hi / lo)) > rtol and count < max_evaluations:
            mid = math.sqrt(lo * hi)
            row = evaluate(mid)
            count += 1
            if qualifies(row, reference):
                hi, best = mid, row
            else:
                lo = mid
        return Match(best, "least-energy qualifying", count)
    scores = [distance(r, reference) for r in rows]
    i = int(np.argmin(scores))
    if not math.isfinite(scores[i]):
        return Match(rows[i], "no member ran", 0)
    a = rows[max(i - 1, 0)]["value"]
    b = rows[min(i + 1, len(rows) - 1)]["value"]
    seen = list(zip(rows, scores))
    golden = (math.sqrt(5.0) - 1.0) / 2.0
    la, lb = math.log(a), math.log(b)
    while abs(lb - la) > rtol and count < max_evaluations:
        lc = lb - golden * (lb - la)
        ld = la + golden * (lb - la)
        rc, rd = evaluate(math.exp(lc)), evaluate(math.exp(ld))
        count += 2
        sc, sd = distance(rc, reference), distance(rd, reference)
        seen += [(rc, sc), (rd, sd)]
        if sc < sd:
            lb = ld
        else:
            la = lc
    closest = min(score for _, score in seen)
    ties = [row for row, score in seen if score <= (1.0 + DISTANCE_TIE) * closest]
    best = min(ties, key=lambda row: row["energy_N2m2s"])
    return Match(best, "closest (no member qualifies)", count)


def pareto_mask(rows: list[dict], keys=("t_s_0.1_s", "steady_accuracy_deg", "energy_N2m2s")) -> list[bool]:
    """Which rows are not dominated (no other row at least as good in every key and better in one).

    Parameters
    ----------
    rows : list of dict
        Rows of :func:`summarise`.
    keys : sequence of str, optional
        Figures to minimise.

    Returns
    -------
    list of bool
        True for each row on the Pareto front.
    """
    values = [[r[k] for k in keys] for r in rows]
    mask = []
    for i, vi in enumerate(values):
        ok = rows[i]["status"] == "ok" and all(math.isfinite(v) for v in vi)
        dominated = ok and any(rows[j]["status"] == "ok" and all(a <= b for a, b in zip(vj, vi)) and vj != vi
                               for j, vj in enumerate(values) if j != i)
        mask.append(ok and not dominated)
    return mask
