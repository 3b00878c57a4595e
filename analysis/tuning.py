"""Tuning families: each method with one aggressiveness knob, its range, and the rule for a match.

A fair comparison does not set a baseline's gains by hand. Each method is a *family* of members
indexed by one knob, from a member too gentle to do the job to one too aggressive. The knob is
declared on the controller's class (its ``tuning``, a
:class:`~nonlinear.controllers.base.TuningKnob`), and :func:`families` holds every registered
controller that declares one; the built-in ones:

=========  ==================  ==========================================================
method     knob                what it sets
=========  ==================  ==========================================================
ptadp      ``T_c`` [s]         the prescribed time (``k = 1.4 pi / T_c`` follows from it)
esoft      gain scale [-]      ``kappa_1 .. kappa_4`` times the scale (the observers kept)
lpv_ref9   ``W_e`` [N m/rad]   the attitude-error weight, at the printed gamma = 3.5,
                               lambda = 0.5, epsilon = 1e-4 and 4 regions
lqr        Q scale [-]         Bryson's maxima of e1, e2 and xi divided by sqrt(scale)
pdlf       ``W_e`` [N m/rad]   the attitude-error weight of the rate-bounded smooth design, at
                               its gamma = 3.5, lambda = 0.5 and rate bound 10 deg/s
=========  ==================  ==========================================================

Each range's ends are checked by the tests: the gentle end does not settle to 0.1 deg by the
end of the paper run, or is a stated limit of the knob; the aggressive end saturates a surface
more than 1 % of the time, or is a stated limit.

The matching rule, applied by the code (:func:`analysis.member_search.match_member`): the
reference is PT-ADP at its printed parameters.

* A member is *admissible* when it ran, saturated a surface at most :data:`SATURATION_MAX` of the
  time (the family's own "too aggressive" end) and holds no sustained limit cycle: no control
  surface has one over the last half of the run by
  :func:`analysis.limit_cycle.surface_limit_cycles` (a 1 Hz high-pass above the forced response,
  at least 5 cycles of one period, not decaying, amplitude at least 0.05 deg; the thresholds are
  :mod:`analysis.limit_cycle`'s).
* An admissible member *qualifies* when its worst-channel settling time t_s(0.1 deg) and its
  steady accuracy are no worse than the reference's.
* The matched member is the least-energy qualifying member; when none qualifies, the admissible
  member closest to qualifying by the normalised distance
  ``D = max(t_s / t_s,ref, accuracy / accuracy_ref)``, and of those within :data:`DISTANCE_TIE`
  of the smallest D the least-energy one (where D is flat along the family, as when a
  baseline's settling time is set by its initial saturation rather than by its gains, this
  keeps the match from drifting to the aggressive end). When no admissible member settles to
  0.1 deg within the run (D infinite), the most accurate admissible member; when no member is
  admissible, the closest member, labelled so.

The search (:class:`analysis.member_search.MemberSearch`) assumes neither a unimodal D nor an
energy that grows along the family. A coarse log-spaced grid over the whole range (the sweep)
comes first; then the grid's best local minima (:data:`analysis.member_search.REFINED_CENTRES`,
by the rule's own order: qualifying members by energy, then admissible ones by D, then
admissible ones that never settled by their accuracy) are refined together for
:data:`analysis.member_search.SHARED_LEVELS` levels of a pattern search in log knob (each level
simulates the two midpoints between a centre and its neighbours at the current spacing, moves
the centre to the best of the three and halves the spacing), then the better centre alone, until
the spacing is below the tolerance or the budget is spent. Every member chosen was simulated;
nothing is interpolated. Runs per family: the grid's points plus at most ``max_evaluations``
(default :data:`analysis.member_search.MAX_EVALUATIONS`); each level's members are simulated
together (:func:`analysis.comparison.comparison_study` runs every family's level in one parallel
map).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from analysis.limit_cycle import surface_limit_cycles
from analysis.metrics import method_metrics
from analysis.runs import cached_controller, simulate_quietly
from hmv.registry import REGISTRY, tunable_controllers
from lpv.controllers.pdlf import FAMILY_DESIGN_POINTS
from nonlinear.layout import CHANNELS
from safeio.errors import ConfigError, unknown_name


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
    points : int, optional
        Most points of its coarse grid (a family whose members are slow to build, e.g. an LMI
        design per member); None: the study's.
    max_evaluations : int, optional
        Most members its search simulates after the grid; None: the study's.
    """

    method: str
    knob: str
    unit: str
    low: float
    high: float
    aggressive_high: bool
    targets: tuple
    limits: str = ""
    points: int | None = None
    max_evaluations: int | None = None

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

    def grid_points(self, points: int) -> int:
        """Points of this family's coarse grid for a study asking ``points``."""
        return points if self.points is None else min(points, self.points)

    def budget(self, max_evaluations: int) -> int:
        """Most members this family's search simulates for a study allowing ``max_evaluations``."""
        if self.max_evaluations is None:
            return max_evaluations
        return min(max_evaluations, self.max_evaluations)

    def gentler(self, a: float, b: float) -> bool:
        """Is knob value ``a`` gentler than ``b``?"""
        return a < b if self.aggressive_high else a > b


#: the design sweeps of the pdlf family's members
#: (:data:`lpv.controllers.pdlf.FAMILY_DESIGN_POINTS`)
PDLF_DESIGN_POINTS = FAMILY_DESIGN_POINTS


def families() -> dict[str, Family]:
    """The tuning family of every registered controller that declares a knob (its ``tuning``).

    Returns
    -------
    dict of str to Family
        Registry name -> its family, in registry order.
    """
    return {name: Family(name, **vars(REGISTRY[name].tuning)) for name in tunable_controllers()}


def family(method: str) -> Family:
    """The tuning family of controller ``method``.

    Parameters
    ----------
    method : str
        Registry name.

    Returns
    -------
    Family
        Its family.

    Raises
    ------
    ConfigError
        When ``method`` is not registered or declares no knob (naming those that do).
    """
    found = families()
    if method not in found:
        raise (
            unknown_name("method", method, found)
            if method not in REGISTRY
            else ConfigError(
                "method",
                f"has no tuning family (its class declares no tuning knob); families: "
                f"{', '.join(found)}",
                method,
            )
        )
    return found[method]


def summarise(
    metrics: dict | None, status: str, message: str = "", limit_cycles: dict | None = None
) -> dict:
    """The worst-channel figures of one run that the comparison uses.

    Keys: ``status``, ``message``, ``t_s_0.1_s`` (inf: never settled; NaN: diverged),
    ``steady_accuracy_deg`` and ``peak_moment_Nm`` (worst channel), ``energy_N2m2s`` (summed
    over the channels), ``saturation_fraction`` and ``limit_cycle`` (None, or per surface with
    one its frequency [Hz] and deflection amplitude [deg], as text).

    Parameters
    ----------
    metrics : dict or None
        The run's :func:`~analysis.metrics.method_metrics` (None: it failed).
    status : str
        ``"ok"``, ``"diverged"`` or ``"rejected"``.
    message : str, optional
        Why it failed.
    limit_cycles : dict, optional
        :func:`analysis.limit_cycle.surface_limit_cycles` of the run (amplitudes in rad).

    Returns
    -------
    dict
        The row.
    """
    if metrics is None:
        unknown = (
            "t_s_0.1_s",
            "steady_accuracy_deg",
            "peak_moment_Nm",
            "energy_N2m2s",
            "saturation_fraction",
        )
        return {
            "status": status,
            "message": message,
            **{key: math.nan for key in unknown},
            "limit_cycle": None,
        }
    channels = metrics["channels"]
    times = [channels[c]["settling_time_s"]["0.1"] for c in CHANNELS]
    cycles = [
        f"{c} {lc.frequency_hz:.3g} Hz {math.degrees(lc.amplitude):.3g} deg"
        for c, lc in (limit_cycles or {}).items()
        if lc is not None
    ]
    return {
        "status": status,
        "message": message,
        "t_s_0.1_s": math.inf if any(t is None for t in times) else float(max(times)),
        "steady_accuracy_deg": max(channels[c]["steady_accuracy_deg"] for c in CHANNELS),
        "peak_moment_Nm": max(channels[c]["peak_moment_Nm"] for c in CHANNELS),
        "energy_N2m2s": sum(channels[c]["energy_N2m2s"] for c in CHANNELS),
        "saturation_fraction": float(metrics["saturation_fraction"]),
        "limit_cycle": "; ".join(cycles) if cycles else None,
    }


def run_row(method: str, scenario, params: dict) -> dict:
    """One simulated member as a :func:`summarise` row (with its surfaces' limit cycles).

    Parameters
    ----------
    method : str
        Registry name.
    scenario : Scenario
        The scenario run.
    params : dict
        The controller's parameters.

    Returns
    -------
    dict
        The :func:`summarise` row; status ``"rejected"`` with the reason when the controller
        rejects its parameters (an LMI design that does not certify).
    """
    try:
        controller = cached_controller(method, scenario.vehicle, params)
    except ConfigError as exc:
        return summarise(None, "rejected", str(exc))
    outcome = simulate_quietly(scenario, controller)
    if not outcome.ok:
        return summarise(None, outcome.status, outcome.message)
    return summarise(
        method_metrics(outcome.result),
        outcome.status,
        outcome.message,
        surface_limit_cycles(outcome.result),
    )


def evaluate_member(
    family: Family, value: float, scenario, base_params: dict | None = None
) -> dict:
    """Simulate the member at knob ``value`` on ``scenario``: its :func:`summarise` row, with the
    knob.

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
        The :func:`run_row` with ``method``, ``knob`` and ``value``.
    """
    params = {**(base_params or {}), **family.params(value)}
    row = {"method": family.method, "knob": family.knob, "value": float(value)}
    return {**row, **run_row(family.method, scenario, params)}


#: most of the time any surface may be saturated in an admissible member [-] (the families'
#: "too aggressive" end)
SATURATION_MAX = 0.01
#: members within this relative distance of the closest count as equally close (module docstring)
DISTANCE_TIE = 0.01


def admissible(row: dict) -> bool:
    """Ran, saturated at most :data:`SATURATION_MAX` of the time, and no surface limit cycle.

    Parameters
    ----------
    row : dict
        A member's row (:func:`summarise`).

    Returns
    -------
    bool
        Whether the member is inside its family's "not too aggressive" end.
    """
    return (
        row["status"] == "ok"
        and row["saturation_fraction"] <= SATURATION_MAX
        and not row.get("limit_cycle")
    )


def why_not_admissible(row: dict) -> str:
    """Why a member is not admissible (empty when it is).

    Parameters
    ----------
    row : dict
        A member's row.

    Returns
    -------
    str
        ``"<status>"``, ``"saturated x %"`` and/or ``"limit cycle: ..."``, joined by ``"; "``.
    """
    if row["status"] != "ok":
        return row["status"]
    reasons = []
    if row["saturation_fraction"] > SATURATION_MAX:
        reasons.append(f"saturated {100.0 * row['saturation_fraction']:.3g} % of the time")
    if row.get("limit_cycle"):
        reasons.append(f"limit cycle: {row['limit_cycle']}")
    return "; ".join(reasons)


def qualifies(row: dict, reference: dict) -> bool:
    """Admissible, and no worse than the reference in worst t_s(0.1 deg) and in steady accuracy.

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
    return (
        admissible(row)
        and row["t_s_0.1_s"] <= reference["t_s_0.1_s"]
        and row["steady_accuracy_deg"] <= reference["steady_accuracy_deg"]
    )


def distance(row: dict, reference: dict) -> float:
    """``max(t_s / t_s,ref, accuracy / accuracy_ref)`` (inf for a run that failed): <= 1
    exactly when the row is no worse than the reference (admissible or not). A bar the
    reference sets to infinity is left out (:func:`single_bar`).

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
    return max(row[key] / reference[key] for key in BARS.values() if math.isfinite(reference[key]))


#: the two bars of the match: settling time and steady accuracy, by the row key each compares
BARS = {"t_s": "t_s_0.1_s", "accuracy": "steady_accuracy_deg"}


def single_bar(reference: dict, bar: str) -> dict:
    """The reference with only one bar kept (the other set to infinity, so any member meets it).

    Parameters
    ----------
    reference : dict
        The reference row.
    bar : {"t_s", "accuracy"}
        The bar kept (:data:`BARS`).

    Returns
    -------
    dict
        A copy of ``reference`` whose other bar is ``inf``: the least-energy member "at equal
        t_s" or "at equal accuracy" alone.

    Raises
    ------
    ConfigError
        When ``bar`` is not one of :data:`BARS`.
    """
    if bar not in BARS:
        raise ConfigError("bar", f"must be one of {sorted(BARS)}", bar)
    return {**reference, **{key: math.inf for name, key in BARS.items() if name != bar}}


def pareto_mask(
    rows: list[dict], keys=("t_s_0.1_s", "steady_accuracy_deg", "energy_N2m2s")
) -> list[bool]:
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
        dominated = ok and any(
            rows[j]["status"] == "ok" and all(a <= b for a, b in zip(vj, vi)) and vj != vi
            for j, vj in enumerate(values)
            if j != i
        )
        mask.append(ok and not dominated)
    return mask
