"""Which factor causes a measured shortfall? An ablation by removal.

A cause is what removing or reducing a factor fixes. :func:`ablation` evaluates a response (one
number, smaller is better, e.g. the steady error of claim C2) at a baseline setting and with each
factor moved, alone, through its levels. Each factor states which of its levels *remove* it or
reduce it toward zero (``reduced``) and which move it the other way (``other``). The effect of a
factor is the change of the response at its best reduced level (its removal), against the
baseline; levels that move it the other way are measured and shown, but make no cause, however
much they change the response. Interactions come from a 2x2 design of the factors whose removal
helps most (or does not hurt: two factors that mask each other each change nothing alone): both
removed together against each alone, ``r(AB) - r(A) - r(B) + r(0)``.

With a bound (the claim's threshold), the stated cause is the single factor whose removal meets
it (the one that improves most, when several do); when none does, it is "no single factor", and
a pair of the 2x2 design that meets the bound when removed together is stated as a joint cause.
Without a bound the cause is the factor whose removal improves the response most. A level whose
run diverged has an infinite response, with the reason.

:func:`c2_ablation` is the ablation of claim C2 (PT-ADP's accuracy after convergence): the external
sinusoidal disturbance, the morphing moment, the RK4 step, the exact sign of the switching term,
the adaptation gain c of the switching gains and the ADP term.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import partial
from itertools import combinations

from analysis.backends import parallel_map
from safeio.errors import ConfigError

#: the stated cause when no single factor meets the bound when removed
NO_SINGLE_FACTOR = "no single factor"


@dataclass(frozen=True)
class Factor:
    """One ablated factor.

    Attributes
    ----------
    name : str
    baseline : object
        The level of the baseline setting.
    reduced : tuple
        At least one level that removes the factor or reduces it toward zero; the best of them
        (smallest response) is the factor's removal.
    other : tuple
        Levels that move the factor the other way (or to an alternative): measured and shown,
        never a cause.
    unit : str
        Unit of the levels (for the report).
    """

    name: str
    baseline: object
    reduced: tuple
    other: tuple = ()
    unit: str = ""

    def __post_init__(self):
        if not self.reduced:
            raise ConfigError(
                f"ablation.{self.name}.reduced",
                "needs at least one level that removes or reduces the factor",
                self.reduced,
            )
        levels = self.levels
        if len(set(map(repr, levels))) != len(levels):
            raise ConfigError(
                f"ablation.{self.name}", "levels (baseline, reduced, other) must differ", levels
            )

    @property
    def levels(self) -> tuple:
        """Every level: the baseline, the reduced levels, the others."""
        return (self.baseline, *self.reduced, *self.other)

    def kind(self, level) -> str:
        """``"baseline"``, ``"reduced"`` or ``"other"``: the role of ``level`` in this factor."""
        if level == self.baseline:
            return "baseline"
        return "reduced" if level in self.reduced else "other"


def _finite(value) -> float:
    """A response as the ablation counts it: infinite for a diverged run (None or not finite)."""
    if value is None or not math.isfinite(value):
        return math.inf
    return float(value)


def _evaluate(setting, response):
    return _finite(response(setting))


def _change(value: float, base: float) -> float:
    """value - base; inf when either diverged."""
    return math.inf if math.isinf(value) or math.isinf(base) else value - base


def _factor_row(f: Factor, responses: list, base_value: float, bound) -> dict:
    kinds = [f.kind(level) for level in f.levels]
    reduced = [(r, lv) for lv, r, k in zip(f.levels, responses, kinds) if k == "reduced"]
    removal_response, removal_level = min(reduced, key=lambda pair: pair[0])
    worsening = [
        lv for lv, r, k in zip(f.levels, responses, kinds) if k != "baseline" and r > base_value
    ]
    return {
        "name": f.name,
        "unit": f.unit,
        "levels": list(f.levels),
        "kinds": kinds,
        "responses": responses,
        "removal_level": removal_level,
        "removal_response": removal_response,
        "effect": _change(removal_response, base_value),
        "relative_effect": (
            _change(removal_response, base_value) / abs(base_value)
            if base_value not in (0.0, math.inf)
            else math.inf
        ),
        "worsening_levels": worsening,
        "meets_bound": None if bound is None else bool(removal_response <= bound),
    }


def _interaction_rows(pairs, values, rows_by_name, base_value, bound) -> list[dict]:
    out = []
    for (a, b), both in zip(pairs, values):
        ra, rb = rows_by_name[a]["removal_response"], rows_by_name[b]["removal_response"]
        finite = all(math.isfinite(v) for v in (both, ra, rb, base_value))
        levels = [rows_by_name[a]["removal_level"], rows_by_name[b]["removal_level"]]
        out.append(
            {
                "factors": [a, b],
                "levels": levels,
                "responses": {"baseline": base_value, a: ra, b: rb, "both": both},
                "interaction": both - ra - rb + base_value if finite else math.inf,
                "meets_bound": None if bound is None else bool(both <= bound),
            }
        )
    return out


def _cause(rows: list, interactions: list, bound) -> tuple[str, list | None]:
    """The stated cause and, when no single factor is one, the joint cause (a pair) or None."""
    helping = [r for r in rows if r["effect"] < 0.0]
    if bound is None:
        return (helping[0]["name"], None) if helping else (NO_SINGLE_FACTOR, None)
    meeting = [r for r in rows if r["meets_bound"]]
    if meeting:
        return min(meeting, key=lambda r: r["removal_response"])["name"], None
    joint = [i for i in interactions if i["meets_bound"]]
    if joint:
        return NO_SINGLE_FACTOR, min(joint, key=lambda i: i["responses"]["both"])["factors"]
    return NO_SINGLE_FACTOR, None


def setting_key(setting: dict) -> str:
    """The key of a setting in :func:`ablation`'s ``known`` (its sorted JSON).

    Parameters
    ----------
    setting : dict
        ``{factor name: level}``.

    Returns
    -------
    str
    """
    return json.dumps(setting, sort_keys=True, default=repr)


def _responses(jobs: list, response, known: dict, workers) -> list:
    """:func:`_evaluate` of each setting: those in ``known`` from it, the others in parallel."""
    todo = [j for j in jobs if setting_key(j) not in known]
    found = iter(parallel_map(partial(_evaluate, response=response), todo, workers))
    return [
        _finite(known[setting_key(j)]) if setting_key(j) in known else next(found) for j in jobs
    ]


def ablation(
    response,
    factors,
    bound: float | None = None,
    workers: int | None = None,
    top: int = 3,
    known: dict | None = None,
) -> dict:
    """Ablation by removal of ``response`` over ``factors``, with 2x2 interactions of the top ones.

    Parameters
    ----------
    response : callable
        ``response(setting) -> float`` with ``setting`` a dict ``{factor name: level}``, smaller
        is better; None or a non-finite value counts as infinite (a diverged run). Must be
        picklable for ``workers`` > 1.
    factors : sequence of Factor
    bound : float, optional
        The threshold the response must meet (same unit as the response); the cause is then a
        factor whose removal meets it, or :data:`NO_SINGLE_FACTOR`.
    workers : int, optional
        Processes (:func:`analysis.backends.parallel_map`).
    top : int
        Factors of the 2x2 designs: every pair of the ``top`` factors whose removal improves the
        response most, among those whose removal does not worsen it (two factors that mask each
        other each change nothing alone).
    known : dict, optional
        ``{setting_key(setting): response}`` of settings already measured elsewhere (the same
        run), taken instead of evaluating ``response`` again.

    Returns
    -------
    dict
        ``baseline`` (setting), ``baseline_response``, ``bound``, ``factors``: per factor
        ``{"name", "unit", "levels", "kinds", "responses", "removal_level", "removal_response",
        "effect" (removal_response - baseline_response), "relative_effect", "worsening_levels",
        "meets_bound"}`` (the largest improvement first), ``interactions``: per pair
        ``{"factors", "levels", "responses" (baseline, each removed, both), "interaction",
        "meets_bound"}``, ``cause`` (a factor's name or :data:`NO_SINGLE_FACTOR`) and
        ``joint_cause`` (the pair whose joint removal meets the bound when no single factor does,
        else None).
    """
    factors = list(factors)
    names = [f.name for f in factors]
    if not factors or len(set(names)) != len(names):
        raise ConfigError("ablation", "needs at least one factor, each named once", names)
    if bound is not None and not math.isfinite(bound):
        raise ConfigError("ablation.bound", "must be a finite number", bound)
    if not isinstance(top, int) or top < 2:
        raise ConfigError("ablation.top", "must be an integer >= 2", top)
    base = {f.name: f.baseline for f in factors}
    jobs = [base] + [{**base, f.name: level} for f in factors for level in f.levels[1:]]
    known = known or {}
    values = _responses(jobs, response, known, workers)
    base_value, rest = values[0], iter(values[1:])
    rows = []
    for f in factors:
        responses = [base_value] + [next(rest) for _ in f.levels[1:]]
        rows.append(_factor_row(f, responses, base_value, bound))
    rows.sort(key=lambda r: r["effect"])
    by_name = {r["name"]: r for r in rows}
    leaders = [r["name"] for r in rows if r["effect"] <= 0.0][:top]
    pairs = list(combinations(leaders, 2))
    joint = [
        {**base, a: by_name[a]["removal_level"], b: by_name[b]["removal_level"]} for a, b in pairs
    ]
    both = _responses(joint, response, known, workers) if pairs else []
    interactions = _interaction_rows(pairs, both, by_name, base_value, bound)
    cause, joint = _cause(rows, interactions, bound)
    return {
        "baseline": base,
        "baseline_response": base_value,
        "bound": bound,
        "factors": rows,
        "interactions": interactions,
        "cause": cause,
        "joint_cause": joint,
    }


# --- claim C2 ------------------------------------------------------------------------------------
#: the C2 ablation's factors: ``{name: (baseline, reduced levels, other levels, unit)}``; the
#: baseline is the paper run's
C2_FACTORS = {
    "external_disturbance": (1.0, (0.5, 0.0), (), "x the sinusoidal disturbance amplitudes"),
    "morphing_moment": (1.0, (0.5, 0.0), (), "x K_us"),
    "dt": (1e-3, (5e-4, 2.5e-4), (), "s"),
    "exact_sign": (0.0, (1e-3, 5e-3, 2e-2), (), "boundary-layer width [rad/s] (0: the exact sign)"),
    "adaptation_gain": (1.0, (0.1, 0.0), (10.0, 100.0), "x c"),
    "adp": ("none", ("off",), ("degrees", "normalized"), "ADP term: its scaling, or off"),
}


def c2_factors() -> list[Factor]:
    """The factors of the C2 ablation (:data:`C2_FACTORS`), baseline the paper run.

    Returns
    -------
    list of Factor
        External disturbance, morphing moment, RK4 step, exact sign, adaptation gain, ADP term.
    """
    return [
        Factor(name, base, reduced, other, unit)
        for name, (base, reduced, other, unit) in C2_FACTORS.items()
    ]


def c2_setting(setting: dict, scenario, params: dict):
    """The scenario and PT-ADP parameters of one C2 ablation setting.

    Parameters
    ----------
    setting : dict
        One level of every factor of :data:`C2_FACTORS`, by factor name.
    scenario : Scenario
        The scenario the ablation runs on (the paper scenario in the report).
    params : dict
        PT-ADP's parameters, ``c`` included.

    Returns
    -------
    scenario : Scenario
        The scenario with the setting's step, external disturbance amplitudes (``d_amplitude``)
        and morphing moment gain (``K_us``), fields of the vehicle model that no controller reads.
    params : dict
        PT-ADP's parameters for the setting.
    """
    params = dict(params)
    vehicle = scenario.vehicle
    external, morphing = float(setting["external_disturbance"]), float(setting["morphing_moment"])
    sc = scenario.replace(
        dt_s=float(setting["dt"]),
        vehicle={
            "d_amplitude": tuple(external * a for a in vehicle.d_amplitude),
            "K_us": morphing * vehicle.K_us,
        },
    )
    width = float(setting["exact_sign"])
    if width > 0.0:
        params.update(switching="boundary_layer", boundary_width=width)
    params["c"] = tuple(float(setting["adaptation_gain"]) * c for c in params["c"])
    if setting["adp"] == "off":
        params["adp"] = False
    else:
        params["adp_scaling"] = setting["adp"]
    return sc, params


def c2_response(setting: dict, scenario, params: dict) -> float | None:
    """Claim C2's measure, max steady |e1| over the channels [deg], of one setting (None: diverged).

    Parameters
    ----------
    setting : dict
        One level of every factor, by factor name.
    scenario : Scenario
        The scenario the ablation runs on (the paper scenario in the report).
    params : dict
        PT-ADP's parameters, ``c`` included.

    Returns
    -------
    float or None
        The largest steady |e1| over the channels [deg]; None when the run diverged.
    """
    from analysis.runs import cached_controller, simulate_quietly

    sc, p = c2_setting(setting, scenario, params)
    outcome = simulate_quietly(sc, cached_controller("ptadp", sc.vehicle, p))
    return _c2_measure(outcome.result if outcome.ok else None)


def _c2_measure(result) -> float | None:
    """Claim C2's measure of a completed run (None: the run diverged)."""
    from analysis.metrics import method_metrics
    from nonlinear.layout import CHANNELS

    if result is None:
        return None
    channels = method_metrics(result)["channels"]
    return max(channels[c]["steady_accuracy_deg"] for c in CHANNELS)


def _c2_known(scenario, params: dict, flown) -> dict:
    """:func:`ablation`'s ``known`` of the C2 settings that are one of the ``flown`` runs: the
    baseline and each level of one factor, where its scenario is ``scenario`` itself and its
    PT-ADP the controller of a flown run (the same parameters as the controller holds them)."""
    from analysis.runs import controller_key

    text = scenario.model_dump_json()
    runs = {controller_key("ptadp", scenario.vehicle, p): result for p, result in flown}
    base = {f.name: f.baseline for f in c2_factors()}
    settings = [base] + [{**base, f.name: v} for f in c2_factors() for v in f.levels[1:]]
    known = {}
    for setting in settings:
        sc, p = c2_setting(setting, scenario, params)
        key = controller_key("ptadp", sc.vehicle, p)
        if sc.model_dump_json() == text and key in runs:
            known[setting_key(setting)] = _c2_measure(runs[key])
    return known


def c2_ablation(
    scenario,
    params: dict,
    bound_deg: float = 0.01,
    workers: int | None = None,
    flown=(),
) -> dict:
    """The C2 ablation on ``scenario`` with PT-ADP ``params`` (which must hold its ``c``).

    Parameters
    ----------
    scenario : Scenario
        The scenario the ablation runs on (the paper scenario in the report).
    params : dict
        PT-ADP's parameters, ``c`` included.
    bound_deg : float
        Claim C2's bound on the max steady |e1| [deg].
    workers : int, optional
        Worker processes (default: all cores).
    flown : sequence of (dict, SimResult or None)
        PT-ADP runs already made on ``scenario`` with a log at every step (the report's ADP
        study): ``(parameters, result)``, None for a run that diverged. A setting that is one of
        them is measured on it instead of being flown again.

    Returns
    -------
    dict
        The ablation (:func:`ablation`): the baseline, each factor's levels and responses [deg],
        the effects of removal [deg], the interactions and the cause.
    """
    if "c" not in params:
        raise ConfigError(
            "params.c", "the C2 ablation scales PT-ADP's adaptation gains c: give them", params
        )
    response = partial(c2_response, scenario=scenario, params=params)
    known = _c2_known(scenario, params, flown)
    return ablation(response, c2_factors(), bound_deg, workers, known=known)
