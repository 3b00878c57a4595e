"""Which factor causes a measured shortfall? A one-factor-at-a-time ablation.

:func:`ablation` evaluates a response (one number, e.g. the steady error of claim C2) at a
baseline setting and with each factor moved, alone, through its levels. The effect of a factor is
the range of the response over its levels (max - min, in the response's unit), also given
relative to the baseline response; the factor with the largest effect is named as the cause. A
level whose run diverged has an infinite response (and so an infinite effect), with the reason.

:func:`c2_ablation` is the ablation of claim C2 (PT-ADP's accuracy after convergence): the RK4
step, the boundary layer of the switching term, the adaptation gain c of the switching gains, the
disturbance amplitude and the ADP scaling, each at three or more levels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial

from analysis.backends import parallel_map
from safeio.errors import ConfigError


@dataclass(frozen=True)
class Factor:
    """One ablated factor.

    Attributes
    ----------
    name : str
    levels : tuple
        At least 3 levels, the baseline among them.
    baseline : object
        The level of the baseline setting.
    unit : str
        Unit of the levels (for the report).
    """

    name: str
    levels: tuple
    baseline: object
    unit: str = ""

    def __post_init__(self):
        if len(self.levels) < 3:
            raise ConfigError(f"ablation.{self.name}", "needs at least 3 levels", self.levels)
        if self.baseline not in self.levels:
            raise ConfigError(f"ablation.{self.name}", f"baseline must be one of the levels {list(self.levels)}",
                              self.baseline)


def _evaluate(setting, response):
    value = response(setting)
    if value is None or not math.isfinite(value):
        return math.inf
    return float(value)


def ablation(response, factors, workers: int | None = None) -> dict:
    """One-factor-at-a-time ablation of ``response`` over ``factors``.

    Parameters
    ----------
    response : callable
        ``response(setting) -> float`` with ``setting`` a dict ``{factor name: level}``; None or a
        non-finite value counts as infinite (a diverged run). Must be picklable for ``workers`` > 1.
    factors : sequence of Factor
    workers : int, optional
        Processes (:func:`analysis.backends.parallel_map`).

    Returns
    -------
    dict
        ``baseline`` (setting), ``baseline_response``, ``factors``: per factor ``{"name", "unit",
        "levels", "responses", "effect", "relative_effect"}`` (largest effect first) and ``cause``,
        the name of the factor with the largest effect.
    """
    factors = list(factors)
    names = [f.name for f in factors]
    if not factors or len(set(names)) != len(names):
        raise ConfigError("ablation", "needs at least one factor, each named once", names)
    base = {f.name: f.baseline for f in factors}
    jobs = [base] + [{**base, f.name: level} for f in factors for level in f.levels if level != f.baseline]
    values = parallel_map(partial(_evaluate, response=response), jobs, workers)
    base_value, rest = values[0], iter(values[1:])
    rows = []
    for f in factors:
        responses = [base_value if level == f.baseline else next(rest) for level in f.levels]
        effect = max(responses) - min(responses)
        rows.append({"name": f.name, "unit": f.unit, "levels": list(f.levels), "responses": responses,
                     "effect": effect,
                     "relative_effect": effect / abs(base_value) if base_value not in (0.0, math.inf) else math.inf})
    rows.sort(key=lambda r: r["effect"], reverse=True)
    return {"baseline": base, "baseline_response": base_value, "factors": rows, "cause": rows[0]["name"]}


# --- claim C2 ------------------------------------------------------------------------------------
#: levels of the C2 ablation; the first of each is the paper run's
C2_LEVELS = {
    "dt": (1e-3, 5e-4, 2.5e-4),
    "boundary_layer": (0.0, 1e-3, 5e-3, 2e-2),
    "adaptation_gain": (1.0, 0.1, 10.0, 100.0),
    "disturbance": (1.0, 0.5, 0.0),
    "adp_scaling": ("none", "degrees", "normalized"),
}
C2_UNITS = {"dt": "s", "boundary_layer": "rad/s (0: sign)", "adaptation_gain": "x c", "disturbance": "x d",
            "adp_scaling": ""}


def c2_factors() -> list[Factor]:
    """The factors of the C2 ablation (:data:`C2_LEVELS`), baseline the paper run.

    Returns
    -------
    list of Factor
        Adaptation gain, boundary layer, ADP scaling and disturbance level.
    """
    return [Factor(name, levels, levels[0], C2_UNITS[name]) for name, levels in C2_LEVELS.items()]


def c2_setting(setting: dict, scenario, params: dict):
    """The scenario and PT-ADP parameters of one C2 ablation setting.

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
    scenario : Scenario
        The scenario with the setting's disturbance level.
    params : dict
        PT-ADP's parameters for the setting.
    """
    params = dict(params)
    vehicle = scenario.vehicle
    scale = float(setting["disturbance"])
    sc = scenario.replace(dt_s=float(setting["dt"]),
                          vehicle={"d_amplitude": tuple(scale * a for a in vehicle.d_amplitude),
                                   "K_us": scale * vehicle.K_us})
    width = float(setting["boundary_layer"])
    if width > 0.0:
        params.update(switching="boundary_layer", boundary_width=width)
    params["c"] = tuple(float(setting["adaptation_gain"]) * c for c in params["c"])
    params["adp_scaling"] = setting["adp_scaling"]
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
    from analysis.metrics import method_metrics
    from analysis.runs import cached_controller, simulate_quietly
    from nonlinear.layout import CHANNELS

    sc, p = c2_setting(setting, scenario, params)
    outcome = simulate_quietly(sc, cached_controller("ptadp", sc.vehicle, p))
    if not outcome.ok:
        return None
    channels = method_metrics(outcome.result)["channels"]
    return max(channels[c]["steady_accuracy_deg"] for c in CHANNELS)


def c2_ablation(scenario, params: dict, workers: int | None = None) -> dict:
    """The C2 ablation on ``scenario`` with PT-ADP ``params`` (which must hold its ``c``).

    The disturbance level scales the scenario's external disturbance amplitudes and its morphing
    moment gain together (fields of the vehicle model that no controller reads); the plant keeps
    the scenario's mismatch.

    Parameters
    ----------
    scenario : Scenario
        The scenario the ablation runs on (the paper scenario in the report).
    params : dict
        PT-ADP's parameters, ``c`` included.
    workers : int, optional
        Worker processes (default: all cores).

    Returns
    -------
    dict
        The ablation (:func:`ablation`): the baseline, each factor's levels and responses, and the effects [deg].
    """
    if "c" not in params:
        raise ConfigError("params.c", "the C2 ablation scales PT-ADP's adaptation gains c: give them", params)
    return ablation(partial(c2_response, scenario=scenario, params=params), c2_factors(), workers)
