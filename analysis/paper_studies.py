"""Studies of the paper's claims that need closed-loop runs (REPORT.md).

Each study is a function of a base scenario and its grid; it runs the
simulator and returns plain rows (JSON-ready dicts) plus, where a figure needs
them, the results. A run that diverges is a row with ``status = "diverged"``
and the simulator's message, never an exception: a failing configuration is a
finding.
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np

from analysis.metrics import method_metrics
from analysis.backends import parallel_map
from analysis.runs import cached_controller, simulate_quietly
from nonlinear.layout import CHANNELS

#: scheduled linear controllers: margins from their linearised loop
LINEAR = ("lpv_ref9", "lqr")


def controller(method: str, nominal, params: dict | None = None):
    """The controller ``method`` on ``nominal`` with ``params``, built once per process
    (:func:`analysis.study.cached_controller`: ``lpv_ref9`` solves its LMIs at construction;
    a simulation does not change a controller, so one instance serves every run)."""
    return cached_controller(method, nominal, params or {})


def run(scenario, method: str, params: dict | None = None, *, log_every: int = 1):
    """One run: ``(result or None, metrics or None, status, message)``."""
    outcome = simulate_quietly(scenario, controller(method, scenario.vehicle, params), log_every=log_every)
    if not outcome.ok:
        return None, None, outcome.status, outcome.message
    return outcome.result, method_metrics(outcome.result), "ok", ""


def worst_settling(metrics: dict | None, threshold: str = "0.1") -> float:
    """Worst channel settling time [s]; inf when a channel never settles or the run diverged."""
    if metrics is None:
        return math.inf
    times = [metrics["channels"][c]["settling_time_s"][threshold] for c in CHANNELS]
    return math.inf if any(t is None for t in times) else float(max(times))


def theorem_setting(scenario):
    """Theorem 3's setting: exact model (no mismatch), no disturbance, ideal actuators.

    The airframe moment is switched off too: with an exact model the controller
    cancels it exactly, and off it cannot be extrapolated far outside the
    fits' 0-12 deg of alpha, where large initial errors take the vehicle (the
    extrapolated fits reach 1e4 N m there, and a 1 % allocation lag during the
    sweep - g^-1 is taken at the commanded sweep - then dominates the run).
    """
    return scenario.replace(mismatch={"inertia": 1.0, "Cm_alpha": 1.0, "effectiveness": 1.0},
                            vehicle={"disturbance": False, "actuators": False, "aerodynamics": False})


def with_initial_error(scenario, error_deg: float, direction=(-1.0, 1.0, 1.0)):
    """The scenario with the command moved so that e1(0) = error_deg * direction [deg]."""
    att = np.asarray(scenario.initial_attitude_deg)
    command = att - error_deg * np.asarray(direction, dtype=float)
    return scenario.replace(reference={"attitude_deg": tuple(command.tolist())})


def prescribed_time_point(T_c: float, scenario, params: dict | None = None) -> dict:
    """PT-ADP at one prescribed time (k = 1.4 pi / T_c), on the scenario and in the theorem's setting."""
    p = {**(params or {}), "T_c": float(T_c)}
    p.pop("k", None)
    row = {"T_c_s": float(T_c)}
    for label, sc in (("scenario", scenario), ("theorem", theorem_setting(scenario))):
        _, metrics, status, _ = run(sc, "ptadp", p, log_every=5)
        row[f"t_s_0.1_{label}_s"] = worst_settling(metrics)
        row[f"t_s_0.01_{label}_s"] = worst_settling(metrics, "0.01")
        row[f"status_{label}"] = status
    return row


def prescribed_time_study(scenario, T_c_values, params: dict | None = None, workers: int | None = None) -> list[dict]:
    """PT-ADP actual convergence time against the prescribed time T_c, one row per T_c."""
    return parallel_map(partial(prescribed_time_point, scenario=scenario, params=params), T_c_values, workers)


def initial_error_point(error_deg: float, scenario, methods, params: dict | None = None) -> dict:
    """Worst-channel settling time of each method at one initial error magnitude [deg];
    the PT-ADP also in the theorem's setting (columns ``ptadp_theorem_*``)."""
    params = params or {}
    sc = with_initial_error(scenario, float(error_deg))
    row = {"initial_error_deg": float(error_deg)}
    for method in methods:
        result, metrics, status, _ = run(sc, method, params.get(method), log_every=5)
        row[f"{method}_t_s_0.1_s"] = worst_settling(metrics)
        row[f"{method}_status"] = status
        if metrics is not None:
            row[f"{method}_saturation_fraction"] = metrics["saturation_fraction"]
            row[f"{method}_alpha_valid_fraction"] = float(np.mean(result["alpha_valid"]))
    if "ptadp" in methods:
        _, metrics, status, _ = run(theorem_setting(sc), "ptadp", params.get("ptadp"), log_every=5)
        row["ptadp_theorem_t_s_0.1_s"] = worst_settling(metrics)
        row["ptadp_theorem_status"] = status
    return row


def initial_error_study(scenario, errors_deg, methods, params: dict | None = None,
                        workers: int | None = None) -> list[dict]:
    """Settling time against the initial error magnitude, one row per magnitude (``params``:
    keyword parameters by method)."""
    return parallel_map(partial(initial_error_point, scenario=scenario, methods=list(methods), params=params),
                        errors_deg, workers)


def _summary(metrics: dict | None, status: str, message: str) -> dict:
    if metrics is None:
        return {"status": status, "message": message}
    ch = metrics["channels"]
    out = {"status": status,
           "t_s_0.1_s": worst_settling(metrics), "t_s_0.01_s": worst_settling(metrics, "0.01"),
           "steady_accuracy_deg": max(ch[c]["steady_accuracy_deg"] for c in CHANNELS),
           "peak_moment_Nm": max(ch[c]["peak_moment_Nm"] for c in CHANNELS),
           "energy_N2m2s": sum(ch[c]["energy_N2m2s"] for c in CHANNELS),
           "saturation_fraction": metrics["saturation_fraction"]}
    out.update(metrics.get("ptadp", {}))
    return out


def exponent_study(scenario, params: dict | None = None) -> dict:
    """PT-ADP with the printed and with the corrected sliding-surface exponent.

    Returns ``{"printed": summary, "corrected": summary, "results": {...}}``;
    a diverged run has no result.
    """
    out, results = {}, {}
    for exponent in ("printed", "corrected"):
        result, metrics, status, message = run(scenario, "ptadp", {**(params or {}), "exponent": exponent})
        out[exponent] = _summary(metrics, status, message)
        if result is not None:
            results[exponent] = result
    out["results"] = results
    return out


def adp_study(scenario, params: dict | None = None, scalings=("none", "degrees", "normalized")) -> dict:
    """The ADP contribution: PT-ADP without the ADP term, and with it under each scaling."""
    out, results = {}, {}
    variants = {"adp_off": {"adp": False}}
    variants.update({f"adp_{s}": {"adp": True, "adp_scaling": s} for s in scalings})
    for label, extra in variants.items():
        result, metrics, status, message = run(scenario, "ptadp", {**(params or {}), **extra})
        out[label] = _summary(metrics, status, message)
        if result is not None:
            results[label] = result
    out["results"] = results
    return out


#: input frequencies of the simulated bandwidth measurement [rad/s]: up to 2.5 times the 157 rad/s
#: actuator bandwidth, so that a loop faster than the actuator is still bracketed
BANDWIDTH_FREQUENCIES = tuple(np.logspace(0.0, math.log10(400.0), 8).tolist())


def _simulated_bandwidth_point(job, nominal, params, frequencies):
    from lpv.margins import simulated_bandwidth

    method, sweep = job
    c = controller(method, nominal, params.get(method))
    return simulated_bandwidth(c, nominal, mode="loop", sigma_deg=float(sweep), frequencies_rad_s=frequencies,
                               settle_s=2.0, periods=2, dt_s=1e-3).as_dict()


def bandwidth_study(nominal, sweeps_deg, methods, params: dict | None = None, workers: int | None = None,
                    frequencies=BANDWIDTH_FREQUENCIES) -> dict:
    """Bandwidth and margins across the sweep, per method (REPORT.md).

    Linear controllers (``lpv_ref9``, ``lqr``): margins and loop bandwidth of
    the linearised loop (:func:`lpv.margins.linear_margins`, actuators in the
    loop). Nonlinear ones: the small-signal loop bandwidth (moment disturbance
    at the plant input to the moment command) measured from simulated
    sinusoids at each frozen sweep (:func:`lpv.margins.simulated_bandwidth`).
    """
    from lpv.margins import linear_margins

    params = params or {}
    out = {}
    nonlinear = [m for m in methods if m not in LINEAR]
    jobs = [(m, s) for m in nonlinear for s in sweeps_deg]
    points = parallel_map(partial(_simulated_bandwidth_point, nominal=nominal, params=params,
                                  frequencies=tuple(frequencies)), jobs, workers)
    for method in methods:
        if method in LINEAR:
            c = controller(method, nominal, params.get(method))
            study = linear_margins(nominal, c.pack(), list(sweeps_deg), attitude_deg=c.options()["attitude_deg"],
                                   controller=method)
            out[method] = {"kind": "linear", **study.as_dict()}
        else:
            out[method] = {"kind": "simulated", "points": [p for (m, _), p in zip(jobs, points) if m == method]}
    return out


def bandwidth_ratios(entry: dict) -> dict:
    """Loop bandwidth / actuator bandwidth per channel over the sweep grid: ``{channel: [ratio]}``."""
    if entry["kind"] == "linear":
        return {ch: [p["channels"][i]["loop_bandwidth_ratio"] for p in entry["points"]]
                for i, ch in enumerate(CHANNELS)}
    return {ch: [p["bandwidth_ratio"][ch] for p in entry["points"]] for ch in CHANNELS}


def _actuator_bandwidth(entry: dict) -> float:
    return entry["actuator_bandwidth_rad_s"] if entry["kind"] == "linear" else entry["points"][0]["actuator_bandwidth_rad_s"]


def highest_measurable_ratio(entry: dict) -> float:
    """The largest bandwidth ratio the entry's method could have found (its top frequency / actuator's)."""
    if entry["kind"] == "linear":
        return math.inf
    return entry["points"][0]["frequencies_rad_s"][-1] / _actuator_bandwidth(entry)


def bandwidth_claim(entry: dict, sweeps_deg, ratio_max: float, variation_max: float) -> dict:
    """Claim C5 from the PT-ADP bandwidth entry: variation < ``variation_max``, ratio < ``ratio_max``."""
    ratios = bandwidth_ratios(entry)
    parts, holds = [], True
    for ch, values in ratios.items():
        if any(v is None for v in values):
            top = highest_measurable_ratio(entry)
            n = sum(v is None for v in values)
            parts.append(f"{ch}: the loop gain has not fallen 3 dB at {entry['points'][0]['frequencies_rad_s'][-1]:.4g} "
                         f"rad/s at {n} of {len(values)} sweeps (ratio > {top:.3g})")
            holds = False
            continue
        lo, hi = min(values), max(values)
        variation = (hi - lo) / (0.5 * (hi + lo))
        holds &= variation < variation_max and hi < ratio_max
        parts.append(f"{ch} {lo:.4g}-{hi:.4g} (variation {100 * variation:.1f} %)")
    text = (f"The ratio of the proposed controller's small-signal closed-loop bandwidth to the actuator bandwidth "
            f"stays at its design value through the sweep ({min(sweeps_deg):g}-{max(sweeps_deg):g} deg): it varies by "
            f"less than {100 * variation_max:g} % and stays below {ratio_max:g}.")
    return {"text": text, "measured": "loop-bandwidth ratio " + "; ".join(parts), "holds": holds}
