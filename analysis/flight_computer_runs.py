"""The paper scenario flown by the idealised and by a realistic flight computer, for every method.

The *ideal* setting is the scenario as given (by default the paper's: the controller at every
1 ms step with continuous state integration, exact measurements, no delay, surfaces without a rate
limit). The *realistic* setting is the same scenario through
:func:`nonlinear.scenario.with_realistic_flight_computer`: a 500 Hz computer with discrete state
update, 4 ms sensor-to-command delay, tactical-grade inertial-unit noise, bias and quantisation,
and surfaces rate-limited at :data:`nonlinear.scenario.REALISTIC_SURFACE_RATE_LIMIT_DEG_S`. Every
method is run in both settings and its metrics (:func:`analysis.metrics.method_metrics`, plus
the rate-limiter fractions of :func:`analysis.metrics.rate_saturation`) are returned side by side,
ready for the report's tables.
"""

from __future__ import annotations

import math
from functools import partial

from analysis.backends import parallel_map
from analysis.band_energy import CUT_RAD_S, band_energy
from analysis.limit_cycle import surface_limit_cycles
from analysis.metrics import CHANNELS, STEADY_WINDOW_S, method_metrics, rate_saturation
from analysis.runs import REPORT_METHODS, cached_controller, simulate_quietly
from nonlinear.scenario import (
    REALISTIC_SURFACE_RATE_LIMIT_DEG_S,
    build_scenario,
    realistic_flight_computer,
    with_realistic_flight_computer,
)

#: the two settings, in the order of the output
SETTINGS = ("ideal", "realistic")


def setting_scenarios(base="paper") -> dict:
    """The scenario of each setting.

    ``{"ideal": base, "realistic": base with the realistic computer}``.

    Parameters
    ----------
    base : str or Scenario, optional
        The base scenario.

    Returns
    -------
    dict of str to Scenario
        ``ideal`` and ``realistic``.
    """
    ideal = build_scenario(base)
    return {"ideal": ideal, "realistic": with_realistic_flight_computer(ideal)}


def describe_setting(scenario) -> dict:
    """The flight computer and the surface rate limit of a scenario, JSON-ready (an infinite rate
    limit is ``None``: no limit).

    Parameters
    ----------
    scenario : Scenario
        A scenario.

    Returns
    -------
    dict
        The flight computer's fields and ``surface_rate_limit_deg_s`` [deg/s].
    """
    limit = scenario.vehicle.surface_rate_limit_deg_s
    return {
        "flight_computer": scenario.flight_computer.model_dump(mode="json"),
        "surface_rate_limit_deg_s": limit if math.isfinite(limit) else None,
    }


def _run(job, scenarios: dict, params: dict) -> dict:
    name, setting = job
    scenario = scenarios[setting]
    outcome = simulate_quietly(
        scenario, cached_controller(name, scenario.vehicle, params.get(name, {}))
    )
    if not outcome.ok:
        return {
            "status": "diverged",
            "message": outcome.message,
            "diverged_at_s": outcome.diverged_at_s,
        }
    return {
        "status": "ok",
        "metrics": method_metrics(outcome.result),
        "rate_saturation": rate_saturation(outcome.result),
        "guards": outcome.result.meta["guards"],
        "limit_cycles": run_limit_cycles(outcome.result, scenario.plant),
        "chatter_energy_N2m2s": run_chatter_energy(outcome.result),
    }


def run_chatter_energy(result) -> float:
    """The chatter band's energy of a run: the produced moment's energy above
    :data:`analysis.band_energy.CUT_RAD_S` over the steady window (the last
    :data:`analysis.metrics.STEADY_WINDOW_S`), summed over the three channels [N^2 m^2 s].

    Parameters
    ----------
    result : nonlinear.result.SimResult
        The run (its produced moments ``Mg_x``, ``Mg_y``, ``Mg_z`` [N m]).

    Returns
    -------
    float
    """
    window = (result.t[-1] - STEADY_WINDOW_S, result.t[-1])
    return float(
        sum(
            band_energy(result.t, result[moment], CUT_RAD_S, window)["high"]
            for _, _, moment, _ in CHANNELS.values()
        )
    )


def run_limit_cycles(result, plant) -> dict:
    """The limit cycle of each surface over the last half of a run
    (:func:`analysis.limit_cycle.surface_limit_cycles`), JSON-ready.

    Parameters
    ----------
    result : nonlinear.result.SimResult
        The run.
    plant : VehicleModel
        The vehicle flown (its rate and deflection limits).

    Returns
    -------
    dict
        ``{"roll"|"pitch"|"yaw": LimitCycle.as_dict() or None}`` (amplitude [rad], ``rate_peak``
        [rad/s]).
    """
    cycles = surface_limit_cycles(
        result,
        rate_limit_rad_s=math.radians(plant.surface_rate_limit_deg_s),
        position_limit_rad=math.radians(plant.surface_limit_deg),
    )
    return {ch: None if c is None else c.as_dict() for ch, c in cycles.items()}


def realistic_comparison(
    controllers=None, base="paper", params: dict | None = None, workers: int | None = None
) -> dict:
    """Metrics of every method in the ideal and in the realistic setting.

    Parameters
    ----------
    controllers : sequence of str, optional
        Registered controllers (default: :data:`analysis.runs.REPORT_METHODS`).
    base : str or Scenario
        The scenario (default the paper's).
    params : dict, optional
        ``{controller: {parameter: value}}``.
    workers : int, optional
        Processes (:func:`analysis.backends.parallel_map`).

    Returns
    -------
    dict
        JSON-ready: ``settings`` (per setting the flight computer and the rate limit),
        ``realistic_reasons`` (why those values: :func:`flight_computer_reason` of
        :func:`nonlinear.scenario.realistic_flight_computer` and the rate limit's reasoning), and
        ``methods``: ``{controller: {"ideal"|"realistic": {"status": "ok", "metrics",
        "rate_saturation", "guards", "limit_cycles"} (:func:`run_limit_cycles`),
        "chatter_energy_N2m2s"} (:func:`run_chatter_energy`) or
        {"status": "diverged", "message", "diverged_at_s"}}}``.
    """
    from hmv.registry import REGISTRY

    names = (
        list(controllers)
        if controllers is not None
        else [m for m in REPORT_METHODS if m in REGISTRY]
    )
    params = params or {}
    scenarios = setting_scenarios(base)
    for name in names:  # built (and their errors raised) here, shared by forked workers
        cached_controller(name, scenarios["ideal"].vehicle, params.get(name, {}))
    jobs = [(name, setting) for name in names for setting in SETTINGS]
    runs = parallel_map(partial(_run, scenarios=scenarios, params=params), jobs, workers)
    methods = {name: {} for name in names}
    for (name, setting), run in zip(jobs, runs):
        methods[name][setting] = run
    return {
        "scenario": scenarios["ideal"].name,
        "settings": {s: describe_setting(scenarios[s]) for s in SETTINGS},
        "realistic_reasons": {
            "flight_computer": flight_computer_reason(realistic_flight_computer()),
            "surface_rate_limit": RATE_LIMIT_REASON,
        },
        "methods": methods,
    }


def flight_computer_reason(fc) -> str:
    """Why the realistic flight computer has its values, as the report states them.

    Parameters
    ----------
    fc : FlightComputer
        The computer described (:func:`nonlinear.scenario.realistic_flight_computer`), which has
        sensor noise and a sample time.

    Returns
    -------
    str
        One paragraph for the page: the control rate [Hz], the delay [ms] and the inertial-unit
        errors [deg, deg/s], each with its reason, read from ``fc``.
    """
    n = fc.noise
    T_s = fc.sample_time_s

    def triple(values):
        return "(" + ", ".join(f"{v:g}" for v in values) + ")"

    update = "discrete (forward-Euler)" if fc.update == "discrete" else fc.update
    return (
        f"A {1.0 / T_s:g} Hz control rate (T_s = {T_s * 1e3:g} ms, "
        f"{1.0 / (25.0 * T_s):g} samples per period of the 25 Hz actuator bandwidth) with a "
        f"{update} state update; a {fc.delay_s * 1e3:g} ms sensor-to-command delay (one "
        "sample of computation plus sensor filtering and data bus); the errors of a "
        f"tactical-grade inertial unit: attitude noise {n.attitude_std_deg:g} deg, bias "
        f"{triple(n.attitude_bias_deg)} deg (alignment) and quantum "
        f"{n.attitude_quantum_deg:g} deg; gyro noise {n.rate_std_deg_s:g} deg/s per sample, "
        f"band-limited at {n.bandwidth_hz:g} Hz (the gyro's anti-alias filter), bias "
        f"{triple(n.rate_bias_deg_s)} deg/s (about 10 deg/h) and quantum "
        f"{n.rate_quantum_deg_s:g} deg/s; noise seed {n.seed}."
    )


RATE_LIMIT_REASON = (
    f"{REALISTIC_SURFACE_RATE_LIMIT_DEG_S:g} deg/s: electromechanical fin actuators with a "
    "20-30 Hz small-signal bandwidth and a +-20 deg range reach no-load rates of about "
    "300-600 deg/s; at this rate the 25 Hz, 0.7-damped actuator follows steps of up to "
    "2 z2 R / w2 = 3.6 deg linearly. The paper's scenario has no rate limit (its idealisation)."
)
