"""Studies of the paper's claims that need closed-loop runs.

Each study is a function of a base scenario (:class:`nonlinear.scenario.Scenario`) and its grid; it
runs the simulator and returns plain rows (JSON-ready dicts) plus, where a figure needs them, the
results. A run that diverges is a row with ``status = "diverged"`` and the simulator's message,
never an exception: a failing configuration is a finding. Arguments: ``method``/``methods``:
registry names of controllers; ``params``: a controller's keyword parameters (PT-ADP's in its
studies) or ``{method: parameters}`` where a study runs several (None: the printed ones);
``workers``: processes of :func:`analysis.backends.parallel_map` (None: all cores).
"""

from __future__ import annotations

import copy
import math
from functools import partial

import numpy as np

from analysis.backends import parallel_map
from analysis.metrics import method_metrics
from analysis.runs import adopt_controller, cached_controller, controller_key, simulate_quietly
from nonlinear.layout import CHANNELS


def controller(method: str, nominal, params: dict | None = None):
    """The controller ``method`` designed on ``nominal`` with ``params``, built once per process.

    A run does not change a controller, and ``lpv_ref9`` solves its LMIs at construction:
    :func:`analysis.runs.cached_controller`.

    Parameters
    ----------
    method : str
    nominal : VehicleModel
    params : dict, optional

    Returns
    -------
    Controller
        The shared instance (not to be mutated).
    """
    return cached_controller(method, nominal, params or {})


def _run(scenario, method: str, params: dict | None = None, *, log_every: int = 1):
    """One run: ``(result or None, metrics or None, status, message)``."""
    outcome = simulate_quietly(
        scenario, controller(method, scenario.vehicle, params), log_every=log_every
    )
    if not outcome.ok:
        return None, None, outcome.status, outcome.message
    return outcome.result, method_metrics(outcome.result), "ok", ""


def _worst_settling(metrics: dict | None, threshold: str = "0.1") -> float:
    """Worst channel settling time [s]; inf when a channel never settles or the run diverged."""
    if metrics is None:
        return math.inf
    times = [metrics["channels"][c]["settling_time_s"][threshold] for c in CHANNELS]
    return math.inf if any(t is None for t in times) else float(max(times))


def _theorem_setting(scenario):
    """Theorem 3's setting: exact model (no mismatch), no disturbance, ideal actuators.

    The airframe moment is switched off too: with an exact model the controller cancels it exactly,
    and off it cannot be extrapolated far outside the fits' 0-12 deg of alpha, where large initial
    errors take the vehicle (the extrapolated fits reach 1e4 N m there, and a 1 % allocation lag
    during the sweep - g^-1 is taken at the commanded sweep - then dominates the run).
    """
    return scenario.replace(
        mismatch={"inertia": 1.0, "Cm_alpha": 1.0, "effectiveness": 1.0},
        vehicle={"disturbance": False, "actuators": False, "aerodynamics": False},
    )


def _prescribed_time_point(T_c: float, scenario, params: dict | None = None) -> dict:
    """PT-ADP at one prescribed time, on the scenario and in the theorem's setting.

    The sliding gain is k = 1.4 pi / T_c.
    """
    p = {**(params or {}), "T_c": float(T_c)}
    p.pop("k", None)
    row = {"T_c_s": float(T_c)}
    for label, sc in (("scenario", scenario), ("theorem", _theorem_setting(scenario))):
        _, metrics, status, _ = _run(sc, "ptadp", p, log_every=5)
        row[f"t_s_0.1_{label}_s"] = _worst_settling(metrics)
        row[f"t_s_0.01_{label}_s"] = _worst_settling(metrics, "0.01")
        row[f"status_{label}"] = status
    return row


def prescribed_time_study(
    scenario, T_c_values, params: dict | None = None, workers: int | None = None
) -> list[dict]:
    """PT-ADP actual convergence time against the prescribed time T_c, one row per T_c.

    Parameters
    ----------
    scenario : Scenario
    T_c_values : iterable of float
        Prescribed times [s].
    params : dict, optional
    workers : int, optional

    Returns
    -------
    list of dict
        Per T_c, in order: ``T_c_s`` and, on the scenario and in ``_theorem_setting``,
        ``t_s_0.1_<case>_s``, ``t_s_0.01_<case>_s`` (worst channel [s], inf: not settled),
        ``status_<case>``.
    """
    return parallel_map(
        partial(_prescribed_time_point, scenario=scenario, params=params), T_c_values, workers
    )


def moved_command(scenario, error_deg: float, direction=(-1.0, 1.0, 1.0)):
    """The scenario with the *command* moved so that e1(0) = error_deg * direction [deg].

    Large errors command attitudes that cannot be trimmed (:func:`analysis.trim.require_trimmable`
    rejects them); the C4 study offsets the initial attitude instead (``_with_initial_offset``).

    Parameters
    ----------
    scenario : Scenario
    error_deg : float
        Size of the initial error [deg].
    direction : sequence of 3 float
        Its sign per channel (roll, pitch, yaw).

    Returns
    -------
    Scenario
    """
    att = np.asarray(scenario.initial_attitude_deg)
    command = att - error_deg * np.asarray(direction, dtype=float)
    return scenario.replace(reference={"attitude_deg": tuple(command.tolist())})


#: margin kept between the initial angle of attack and the edges of the aerodynamic fits [deg]
ALPHA_MARGIN_DEG = 1.0


def _pitch_offset_cap(scenario, roll_yaw_deg: float, limit_deg: float) -> float:
    """Largest downward pitch offset [deg] (0.25 deg steps, at most ``limit_deg``) that puts the
    initial angle of attack inside the aerodynamic fits with :data:`ALPHA_MARGIN_DEG` to spare, with
    roll and yaw offset by ``roll_yaw_deg`` (0 when none does: the row is then extrapolated)."""
    from nonlinear.aero import ALPHA_VALID_DEG
    from nonlinear.plant import aero_angles
    from nonlinear.vehicle import DEG

    p = scenario.plant.pack()
    command = np.asarray(scenario.reference.attitude_deg, dtype=float)
    best = 0.0
    for pitch in np.arange(0.0, limit_deg + 1e-9, 0.25):
        att = command + np.array([roll_yaw_deg, -pitch, roll_yaw_deg])
        alpha = aero_angles(att * DEG, p)[0] / DEG
        if ALPHA_VALID_DEG[0] + ALPHA_MARGIN_DEG <= alpha <= ALPHA_VALID_DEG[1] - ALPHA_MARGIN_DEG:
            best = float(pitch)
    return best


def _with_initial_offset(scenario, offset_deg: float):
    """The scenario, command kept, with the initial attitude offset by ``offset_deg`` in roll and
    yaw and downwards in pitch only as far as ``_pitch_offset_cap`` allows."""
    pitch = _pitch_offset_cap(scenario, float(offset_deg), float(offset_deg))
    offset = np.array([offset_deg, -pitch, offset_deg], dtype=float)
    start = np.asarray(scenario.reference.attitude_deg, dtype=float) + offset
    return scenario.replace(initial_attitude_deg=tuple(start.tolist())), offset


def _frozen_sweep(scenario):
    """The scenario without the sweep manoeuvre: the sweep held at its initial value."""
    return scenario.replace(
        reference={
            "sweep_start_deg": scenario.initial_sweep_deg,
            "sweep_end_deg": scenario.initial_sweep_deg,
        }
    )


#: PT-ADP's logged adaptive gains read at T_c by the C4 study: the switching gains lambda_i
#: (``xc.lambda_*``, per channel [rad/s^2]) and the norms of the actor and critic weights
ADAPTIVE_GAINS = {
    "lambda": ("xc.lambda_gamma", "xc.lambda_phi", "xc.lambda_psi"),
    "W_a_norm": ("sig.W_a_norm",),
    "W_c_norm": ("sig.W_c_norm",),
}


def adaptive_gains_at(result, t_s: float) -> dict:
    """PT-ADP's adaptive gains (:data:`ADAPTIVE_GAINS`) at time ``t_s``, linearly interpolated.

    Parameters
    ----------
    result : SimResult
        A PT-ADP run (its logged controller states and signals).
    t_s : float
        The time [s], inside the run.

    Returns
    -------
    dict
        ``lambda``: the three switching gains [rad/s^2] (roll, pitch, yaw), ``W_a_norm`` and
        ``W_c_norm``: the weights' norms [-].
    """
    t = np.asarray(result.t, dtype=float)
    values = {
        key: [float(np.interp(t_s, t, np.asarray(result[n], dtype=float))) for n in names]
        for key, names in ADAPTIVE_GAINS.items()
    }
    return {
        "lambda": values["lambda"],
        "W_a_norm": values["W_a_norm"][0],
        "W_c_norm": values["W_c_norm"][0],
    }


def _alpha_range(result) -> tuple[float, float]:
    alpha = np.degrees(result["alpha"])
    return float(alpha.min()), float(alpha.max())


def _initial_offset_point(offset_deg: float, scenario, methods, params: dict | None = None) -> dict:
    """One row of the C4 study at one initial attitude offset [deg].

    Columns: the offset applied and the initial error; per method t_s(0.1 deg) with the sweep;
    PT-ADP also without the sweep (``ptadp_frozen_*``) and in the theorem's setting
    (``ptadp_theorem_*``); PT-ADP's adaptive gains at T_c with and without the sweep
    (``ptadp_gains_at_T_c``, ``ptadp_frozen_gains_at_T_c``: :func:`adaptive_gains_at`); the angle of
    attack range PT-ADP visited (both runs on the plant) and ``extrapolated`` when it left the
    aerodynamic fits.
    """
    from nonlinear.aero import ALPHA_VALID_DEG

    params = params or {}
    sc, offset = _with_initial_offset(scenario, float(offset_deg))
    T_c = (
        float(controller("ptadp", sc.vehicle, params.get("ptadp")).T_c)
        if "ptadp" in methods
        else None
    )
    row = {"offset_deg": float(offset_deg), "initial_error_deg": offset.tolist()}
    lows, highs = [], []
    for method in methods:
        result, metrics, status, _ = _run(sc, method, params.get(method), log_every=5)
        row[f"{method}_t_s_0.1_s"] = _worst_settling(metrics)
        row[f"{method}_status"] = status
        if metrics is not None:
            row[f"{method}_saturation_fraction"] = metrics["saturation_fraction"]
            if method == "ptadp":
                lo, hi = _alpha_range(result)
                lows.append(lo)
                highs.append(hi)
                row["ptadp_gains_at_T_c"] = adaptive_gains_at(result, T_c)
    if "ptadp" in methods:
        result, metrics, status, _ = _run(
            _frozen_sweep(sc), "ptadp", params.get("ptadp"), log_every=5
        )
        row["ptadp_frozen_t_s_0.1_s"] = _worst_settling(metrics)
        row["ptadp_frozen_status"] = status
        if result is not None:
            lo, hi = _alpha_range(result)
            lows.append(lo)
            highs.append(hi)
            row["ptadp_frozen_gains_at_T_c"] = adaptive_gains_at(result, T_c)
        _, metrics, status, _ = _run(
            _theorem_setting(sc), "ptadp", params.get("ptadp"), log_every=5
        )
        row["ptadp_theorem_t_s_0.1_s"] = _worst_settling(metrics)
        row["ptadp_theorem_status"] = status
    row["alpha_min_deg"] = min(lows) if lows else None
    row["alpha_max_deg"] = max(highs) if highs else None
    row["extrapolated"] = bool(lows) and (
        min(lows) < ALPHA_VALID_DEG[0] or max(highs) > ALPHA_VALID_DEG[1]
    )
    return row


def initial_offset_study(
    scenario, offsets_deg, methods, params: dict | None = None, workers: int | None = None
) -> dict:
    """Claim C4: settling time against the initial attitude offset, the command kept.

    Parameters
    ----------
    scenario : Scenario
    offsets_deg : iterable of float
        Initial attitude offsets [deg] (``_with_initial_offset``).
    methods : sequence of str
    params : dict, optional
    workers : int, optional

    Returns
    -------
    dict
        ``trim``: the trim of the command (:func:`analysis.trim.require_trimmable`; an untrimmable
        command is a ConfigError before any run), ``rows``: one per offset
        (``_initial_offset_point``).
    """
    from analysis.trim import require_trimmable

    trim = require_trimmable(scenario)
    rows = parallel_map(
        partial(_initial_offset_point, scenario=scenario, methods=list(methods), params=params),
        offsets_deg,
        workers,
    )
    return {"trim": trim.as_dict(), "rows": rows}


def _summary(metrics: dict | None, status: str, message: str) -> dict:
    if metrics is None:
        return {"status": status, "message": message}
    ch = metrics["channels"]
    out = {
        "status": status,
        "t_s_0.1_s": _worst_settling(metrics),
        "t_s_0.01_s": _worst_settling(metrics, "0.01"),
        "steady_accuracy_deg": max(ch[c]["steady_accuracy_deg"] for c in CHANNELS),
        "peak_moment_Nm": max(ch[c]["peak_moment_Nm"] for c in CHANNELS),
        "energy_N2m2s": sum(ch[c]["energy_N2m2s"] for c in CHANNELS),
        "saturation_fraction": metrics["saturation_fraction"],
    }
    out.update(metrics.get("ptadp", {}))
    return out


def _variant_run(variant, scenario, params: dict | None):
    """PT-ADP with ``params`` updated by ``variant``: :func:`_run`'s result, metrics, status and
    message."""
    return _run(scenario, "ptadp", {**(params or {}), **variant})


def _variants(scenario, params: dict | None, variants: dict, workers: int | None) -> dict:
    """Each labelled PT-ADP variant flown (in parallel), summarised; ``results`` the completed."""
    found = parallel_map(
        partial(_variant_run, scenario=scenario, params=params), list(variants.values()), workers
    )
    out, results = {}, {}
    for label, (result, metrics, status, message) in zip(variants, found):
        out[label] = _summary(metrics, status, message)
        if result is not None:
            results[label] = result
    out["results"] = results
    return out


def exponent_study(scenario, params: dict | None = None, workers: int | None = None) -> dict:
    """PT-ADP with the printed and with the corrected sliding-surface exponent.

    Parameters
    ----------
    scenario : Scenario
    params : dict, optional
    workers : int, optional

    Returns
    -------
    dict
        ``printed``, ``corrected``: ``status`` and the worst channel's ``t_s_0.1_s``,
        ``t_s_0.01_s``, ``steady_accuracy_deg``, ``peak_moment_Nm``, summed ``energy_N2m2s``,
        ``saturation_fraction`` and PT-ADP's peaks and norms (a diverged run: ``message``);
        ``results``: the SimResults that completed.
    """
    return _variants(
        scenario, params, {e: {"exponent": e} for e in ("printed", "corrected")}, workers
    )


def adp_study(
    scenario,
    params: dict | None = None,
    scalings=("none", "degrees", "normalized"),
    workers: int | None = None,
) -> dict:
    """The ADP contribution: PT-ADP without the ADP term, and with it under each scaling.

    Parameters
    ----------
    scenario : Scenario
    params : dict, optional
    scalings : sequence of str
        Values of PT-ADP's ``adp_scaling``.
    workers : int, optional

    Returns
    -------
    dict
        ``adp_off`` and ``adp_<scaling>``, each summarised as in :func:`exponent_study`;
        ``results``.
    """
    return _variants(scenario, params, adp_variants(scalings), workers)


def adp_variants(scalings=("none", "degrees", "normalized")) -> dict:
    """The PT-ADP variants of :func:`adp_study`: ``{label: parameters that change}``.

    Parameters
    ----------
    scalings : sequence of str
        Values of PT-ADP's ``adp_scaling``.

    Returns
    -------
    dict
        ``adp_off`` (no ADP term) and ``adp_<scaling>`` (the term under that scaling).
    """
    variants = {"adp_off": {"adp": False}}
    variants.update({f"adp_{s}": {"adp": True, "adp_scaling": s} for s in scalings})
    return variants


def adp_runs(study: dict, params: dict | None = None) -> list:
    """The completed runs of an :func:`adp_study` with its default scalings, as
    ``(PT-ADP parameters, result)``.

    Parameters
    ----------
    study : dict
        :func:`adp_study`'s result.
    params : dict, optional
        The PT-ADP parameters it was given.

    Returns
    -------
    list of tuple
        ``(parameters, SimResult)`` of each variant that completed.
    """
    variants = adp_variants()
    return [
        ({**(params or {}), **variants[label]}, result)
        for label, result in study["results"].items()
        if label in variants
    ]


def bandwidth_study(
    nominal,
    sweeps_deg,
    methods,
    params: dict | None = None,
    workers: int | None = None,
    spec=None,
    judged=("ptadp",),
) -> dict:
    """omega_B and omega_BT across the sweep per method, and the margins of the linear ones.

    Every method is measured on the nonlinear model (:func:`analysis.bandwidth.measure_bandwidth`
    with ``spec``): the methods of ``judged`` (those whose claim rests on it) at every sweep and
    amplitude, the others at the middle sweep and the first amplitude, which keeps the report's cost
    down. The linear controllers (``lpv_ref9``, ``lqr``) are measured on a grid started from their
    linear omega_B (:func:`analysis.bandwidth.grid_from_linear`) and also get their linear S_i, T_i
    at the sweeps measured (the measurement's reference) and their margins at every sweep
    (:func:`lpv.analysis.margins.linear_margins`, actuators in the loop).

    Parameters
    ----------
    nominal : VehicleModel
        Design model and plant of the measurements.
    sweeps_deg : sequence of float
    methods, judged : sequence of str
        The methods measured; those measured at every sweep and amplitude.
    params : dict, optional
    workers : int, optional
        Processes of each measurement.
    spec : analysis.bandwidth.BandwidthSpec, optional
        Excitation and grid (default ``BandwidthSpec()``); its ``sweep_deg`` is replaced by each
        sweep.

    Returns
    -------
    dict
        Per method ``{"sweeps_deg": [...], "points": [measurement per sweep],
        "linear": [reference per sweep] or None, "margins": MarginStudy dict or None}``.
    """
    from analysis.bandwidth import (
        BandwidthSpec,
        grid_from_linear,
        linear_reference,
        measure_bandwidth,
    )
    from lpv.analysis.loops import frozen_margins

    params = params or {}
    spec = spec or BandwidthSpec()
    out = {}
    for method in methods:
        c = controller(method, nominal, params.get(method))
        sweeps = (
            list(sweeps_deg) if method in judged else [sorted(sweeps_deg)[len(sweeps_deg) // 2]]
        )
        amplitudes = spec.amplitudes_Nm if method in judged else spec.amplitudes_Nm[:1]
        specs = [spec.replace(sweep_deg=float(s), amplitudes_Nm=amplitudes) for s in sweeps]
        if type(c).linear:  # each grid started from the controller's linear omega_B
            specs = [grid_from_linear(sp, linear_reference(nominal, c, sp)) for sp in specs]
        entry = {
            "sweeps_deg": [float(s) for s in sweeps],
            "linear": None,
            "margins": None,
            "points": [
                measure_bandwidth(method, nominal, sp, params.get(method), workers) for sp in specs
            ],
        }
        if type(c).linear:
            entry["linear"] = [linear_reference(nominal, c, sp) for sp in specs]
            entry["margins"] = frozen_margins(c, list(sweeps_deg)).as_dict()
        out[method] = entry
    return out


def matched_params(matched: dict) -> dict:
    """``{method: parameters}`` of each matched member.

    The members of :func:`analysis.comparison.comparison_study`.

    Parameters
    ----------
    matched : dict
        The study's ``matched``: ``{method: row}``, each with ``status`` and the knob ``value``.

    Returns
    -------
    dict
        The parameters of each member whose status is ``"ok"``.
    """
    from analysis.tuning import family

    return {
        m: family(m).params(row["value"]) for m, row in matched.items() if row["status"] == "ok"
    }


def _metrics_point(job, scenario):
    from analysis.metrics import stream_metrics

    method, params = job
    outcome = simulate_quietly(
        scenario, controller(method, scenario.vehicle, params), log_every=None
    )
    return {
        "status": outcome.status,
        "message": outcome.message,
        "metrics": stream_metrics(outcome.result) if outcome.ok else None,
    }


def metrics_runs(scenario, jobs: dict, workers: int | None = None) -> dict:
    """Metrics-only runs (no log) on ``scenario``.

    Parameters
    ----------
    scenario : Scenario
    jobs : dict
        ``{label: (method, params)}``.
    workers : int, optional

    Returns
    -------
    dict
        ``{label: {"status", "message", "metrics"}}``, metrics
        :func:`analysis.metrics.stream_metrics` or None.
    """
    # labels of the same controller (a matched member that is also a single-bar member) share
    # one run
    keys = {label: controller_key(m, scenario.vehicle, p or {}) for label, (m, p) in jobs.items()}
    distinct = {}
    for label, key in keys.items():
        distinct.setdefault(key, jobs[label])
    point = partial(_metrics_point, scenario=scenario)
    by_key = dict(zip(distinct, parallel_map(point, list(distinct.values()), workers)))
    return {label: copy.deepcopy(by_key[key]) for label, key in keys.items()}


#: the sweep-rate study's manoeuvres start here, after every method's initial transient [s]
SWEEP_RATE_T0_S = 2.0
#: and the run continues this long after the sweep command ends [s]
SWEEP_RATE_TAIL_S = 5.0


def _sweep_rate_scenario(scenario, duration_s: float):
    """The 10 -> 20 deg sweep commanded over ``duration_s`` from :data:`SWEEP_RATE_T0_S`."""
    return scenario.replace(
        duration_s=max(scenario.duration_s, SWEEP_RATE_T0_S + duration_s + SWEEP_RATE_TAIL_S),
        reference={
            "sweep_start_deg": 10.0,
            "sweep_end_deg": 20.0,
            "sweep_t0_s": SWEEP_RATE_T0_S,
            "sweep_duration_s": float(duration_s),
        },
    )


def _sweep_rate_point(job, scenario):
    from analysis.metrics import CHANNELS as SIGNALS

    label, method, params, duration, built = job
    adopt_controller(method, scenario.vehicle, params or {}, built)  # designed where it was built
    case = _sweep_rate_scenario(scenario, duration)
    result, _, status, message = _run(case, method, params)
    row = {
        "label": label,
        "controller": method,
        "duration_s": float(duration),
        "status": status,
        "message": message,
    }
    if result is None:
        return row
    t = np.asarray(result.t)
    after = t >= SWEEP_RATE_T0_S
    errors = [
        float(np.degrees(np.max(np.abs(result[e][after])))) for e, _, _, _ in SIGNALS.values()
    ]
    moments = [np.asarray(result[m])[after] for _, _, m, _ in SIGNALS.values()]
    rate = np.degrees(np.max(np.abs(np.asarray(result["delta1_dot"]))))
    row.update(
        peak_error_deg=max(errors),
        peak_moment_Nm=float(max(np.max(np.abs(m)) for m in moments)),
        energy_N2m2s=float(sum(np.trapezoid(m * m, t[after]) for m in moments)),
        measured_peak_rate_deg_s=float(rate),
    )
    return row


def sweep_rate_runs(scenario, members: dict, durations, workers: int | None = None) -> list[dict]:
    """The sweep-rate study's measured side: each member flown through each manoeuvre.

    Parameters
    ----------
    scenario : Scenario
        The base (paper) scenario; the sweep is replaced by ``_sweep_rate_scenario``.
    members : dict
        ``{label: (method, params)}``.
    durations : sequence of float
        Sweep-command durations [s].
    workers : int, optional

    Returns
    -------
    list of dict
        Per (member, duration): ``peak_error_deg`` (worst channel max |e1| from the sweep's start to
        the end of the run), ``peak_moment_Nm`` and ``energy_N2m2s`` (summed) over the same window,
        the measured peak sweep rate, or a diverged row.
    """
    jobs = [
        (label, method, params, float(d), controller(method, scenario.vehicle, params))
        for label, (method, params) in members.items()
        for d in durations
    ]  # each job carries its controller, so that no worker forked before designs it again
    return parallel_map(partial(_sweep_rate_point, scenario=scenario), jobs, workers)


def certified_members(members: dict) -> dict:
    """The members of a sweep-rate study that also get a certificate: those whose controller flies
    a static gain schedule (:func:`hmv.registry.scheduled_gain_controllers`).

    Parameters
    ----------
    members : dict
        ``{label: (method, params)}``, ``method`` a registry name.

    Returns
    -------
    dict
        The same entries, for those controllers only, in the same order.
    """
    from hmv.registry import scheduled_gain_controllers

    scheduled = scheduled_gain_controllers()
    return {label: member for label, member in members.items() if member[0] in scheduled}
