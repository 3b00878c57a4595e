"""The report's margins table: the simulated margins of several methods, with the linear check.

The bisections of every method run in one pool (:func:`analysis.simulated_margins.margins_of`); the
controllers linear at a frozen sweep also get their simulated margins compared with the linear ones
(:func:`analysis.simulated_margins.compare`). :func:`robustness_summary` sets every method's
robustness beside its nominal run from runs the report already made: the peak measured input
sensitivity (modulus margin), the disk margin where the loop is linear, the simulated margins
against the flight computer's delay (per channel on the ideal computer, and with the realistic
computer in the loop both per channel and all channels at once, from the implementation study), and
the limit cycles of its runs.
"""

from __future__ import annotations

import numpy as np

from analysis.runs import REPORT_METHODS, cached_controller
from analysis.simulated_margins import (
    MarginSpec,
    compare,
    linear_reference,
    margins_of,
)
from nonlinear.layout import CHANNELS


def margins_table(
    controllers=None,
    nominal=None,
    spec: MarginSpec | None = None,
    params: dict | None = None,
    workers: int | None = None,
) -> dict:
    """The simulated margins of every method (the report's margins table).

    Parameters
    ----------
    controllers : sequence of str, optional
        Registered controllers (default: :data:`analysis.runs.REPORT_METHODS`).
    nominal : VehicleModel, optional
        Their nominal model (default :class:`~nonlinear.vehicle.VehicleModel`).
    spec : MarginSpec, optional
    params : dict, optional
        ``{controller: {parameter: value}}``.
    workers : int, optional
        Processes for the nine bisections of every controller together.

    Returns
    -------
    dict
        ``{controller: simulated_margins(...)}`` (``time_s`` the whole table's); the
        controllers linear at a frozen sweep also carry a ``"linear"`` entry,
        :func:`~analysis.simulated_margins.compare` against
        :func:`~analysis.simulated_margins.linear_reference`.
    """
    from hmv.registry import REGISTRY, controller_class
    from nonlinear.vehicle import VehicleModel

    names = (
        list(controllers)
        if controllers is not None
        else [m for m in REPORT_METHODS if m in REGISTRY]
    )
    nominal = nominal or VehicleModel()
    spec = spec or MarginSpec()
    params = params or {}
    out = margins_of(names, nominal, spec, params, workers)
    for n in names:
        if controller_class(n).linear:
            reference = linear_reference(
                cached_controller(n, nominal, params.get(n, {})), nominal, spec
            )
            out[n]["linear"] = compare(out[n], reference, spec)
    return out


def _peak_sensitivity(measurement: dict | None) -> dict:
    """Largest measured |S_i| per channel at the first amplitude of one bandwidth measurement,
    with how many of its windows were measurable and in a limit cycle."""
    if measurement is None or measurement.get("status") != "ok":
        return {ch: None for ch in CHANNELS}
    block = measurement["amplitudes"][0]
    out = {}
    for ch in CHANNELS:
        c = block["channels"][ch]
        points = [(g, w) for g, w in zip(c["S"]["gain"], c["frequencies_rad_s"]) if g is not None]
        cycles = [lc["frequency_hz"] for lc in c.get("limit_cycles", []) if lc is not None]
        peak, w = max(points) if points else (None, None)
        out[ch] = {
            "peak": peak,
            "frequency_rad_s": w,
            "modulus_margin": None if peak is None else 1.0 / peak,
            "points": len(points),
            "windows": len(c["S"]["gain"]),
            "limit_cycle_windows": len(cycles),
            "limit_cycle_hz": float(np.median(cycles)) if cycles else None,
        }
    return out


def _at_sweep(entry: dict | None, sweep_deg: float):
    """The bandwidth measurement and the linear margins of a study entry at ``sweep_deg`` (else its
    first measured sweep)."""
    if not entry:
        return None, None, None
    sweeps = entry["sweeps_deg"]
    k = min(range(len(sweeps)), key=lambda j: abs(sweeps[j] - sweep_deg))
    disk = None
    if entry.get("margins"):
        points = entry["margins"]["points"]
        disk = min(points, key=lambda p: abs(p["sigma_deg"] - sweeps[k]))
    return entry["points"][k], disk, sweeps[k]


def _realistic_margins(implementation: dict | None) -> dict:
    """``{controller: study entry}`` of the implementation study: its baselines, and PT-ADP's
    printed law."""
    if not implementation:
        return {}
    out = {e["controller"]: e for e in implementation.get("baselines", [])}
    printed = [m for m in implementation["members"] if m["variant"] == "printed"]
    if printed:
        out["ptadp"] = printed[0]
    return out


def robustness_summary(
    methods,
    *,
    bandwidth: dict,
    bandwidth_realistic: dict | None,
    margins: dict,
    flight: dict,
    ideal_limit_cycles: dict,
    computer_delay_s: float,
    sweep_deg: float,
    implementation: dict | None = None,
) -> dict:
    """Every method's robustness beside its nominal run, per channel, from runs already made.

    Parameters
    ----------
    methods : sequence of str
        The methods, in the order shown.
    bandwidth : dict
        :func:`analysis.paper_studies.bandwidth_study` (ideal computer): the peak of the measured
        input sensitivity S_i (moment input, :mod:`analysis.bandwidth`) and the disk margin of
        the linear controllers.
    bandwidth_realistic : dict or None
        The same study with the realistic flight computer (PT-ADP).
    margins : dict
        :func:`margins_table`'s result (simulated delay and gain margins).
    flight : dict
        :func:`analysis.flight_computer_runs.realistic_comparison`'s result (its runs' limit
        cycles).
    ideal_limit_cycles : dict
        ``{method: run_limit_cycles(...)}`` of the report's nominal (paper) runs.
    computer_delay_s : float
        The realistic flight computer's sensor-to-command delay [s].
    sweep_deg : float
        The sweep at which the peak |S_i| and the disk margin are read [deg] (the nearest measured).
    implementation : dict, optional
        :func:`analysis.implementation_study.implementation_study`'s result: the delay margins with
        the realistic computer in the loop of its baselines and of PT-ADP's printed law.

    Returns
    -------
    dict
        JSON-ready ``{"computer_delay_s", "methods": {method: {"sweep_deg", "disk_margin",
        "disk_margin_note", "delay_margin_realistic_all_s", "delay_margin_realistic_all_note",
        "delay_margin_realistic_all_near_threshold", "realistic_simulated", "channels":
        {channel: {"peak_S", "peak_S_realistic", "delay_margin_s",
        "delay_margin_over_computer_delay", "delay_margin_realistic_s",
        "delay_margin_realistic_note", "gain_margin_db", "gain_reduction_margin_db",
        "simulated", "near_threshold", "limit_cycle_ideal", "limit_cycle_realistic"}}}}}``
        (``simulated``: whether the simulated margins were computed; ``near_threshold``:
        ``{key: bool}`` for ``delay_margin_s``, ``gain_margin_db``, ``gain_reduction_margin_db``
        and ``delay_margin_realistic_s``, and ``delay_margin_realistic_all_near_threshold``:
        whether that margin was decided near the criterion's threshold
        (:func:`analysis.convergence_criterion.near_threshold`, False where not measured);
        ``delay_margin_realistic_s`` [s]: the channel's own command delayed, the others
        not, and ``delay_margin_realistic_all_s`` [s]: the computer's delay in every channel, both
        with the realistic computer, None where not found (the bisection's note says why) or,
        with ``realistic_simulated`` False, not measured); ``peak_S`` entries are
        ``{"peak", "frequency_rad_s", "modulus_margin", "points", "windows", "limit_cycle_windows",
        "limit_cycle_hz"}`` (the measured grid's largest |S_i|, a lower bound of the true peak; the
        measurable points of its windows; the windows whose residual is in a limit cycle, and
        their median frequency [Hz]) or None where the method was
        not measured; a limit cycle is a :class:`analysis.limit_cycle.LimitCycle` dict, ``None``
        (none detected) or the string ``"not flown"``.
    """
    out = {}
    realistic_margins = _realistic_margins(implementation)
    for m in methods:
        point, disk, sweep = _at_sweep(bandwidth.get(m), sweep_deg)
        studied = realistic_margins.get(m)
        real_point, _, _ = _at_sweep((bandwidth_realistic or {}).get(m), sweep_deg)
        peaks, peaks_real = _peak_sensitivity(point), _peak_sensitivity(real_point)
        sim = (margins.get(m) or {}).get("channels", {})
        sim_near = (margins.get(m) or {}).get("near_threshold", {})
        flown = flight.get("methods", {}).get(m, {})
        real = flown.get("realistic")
        ideal = ideal_limit_cycles.get(m)
        channels = {}
        for ch in CHANNELS:
            delay = (sim.get(ch) or {}).get("delay_margin_s")
            channels[ch] = {
                "peak_S": peaks[ch],
                "peak_S_realistic": peaks_real[ch],
                "delay_margin_s": delay,
                "delay_margin_over_computer_delay": None
                if delay is None
                else delay / computer_delay_s,
                "delay_margin_realistic_s": None
                if studied is None
                else studied["channels"][ch]["delay_margin_s"],
                "delay_margin_realistic_note": None
                if studied is None
                else studied["channels"][ch]["notes"]["delay"],
                "gain_margin_db": (sim.get(ch) or {}).get("gain_margin_db"),
                "gain_reduction_margin_db": (sim.get(ch) or {}).get("gain_reduction_margin_db"),
                "simulated": ch in sim,
                "near_threshold": {
                    **{
                        key: bool((sim_near.get(ch) or {}).get(key))
                        for key in ("delay_margin_s", "gain_margin_db", "gain_reduction_margin_db")
                    },
                    "delay_margin_realistic_s": studied is not None
                    and bool(studied["channels"][ch].get("near_threshold", {}).get("delay")),
                },
                "limit_cycle_ideal": ideal[ch] if ideal is not None else "not flown",
                "limit_cycle_realistic": real["limit_cycles"][ch]
                if real and real.get("status") == "ok"
                else "not flown",
            }
        out[m] = {
            "sweep_deg": sweep,
            "channels": channels,
            "realistic_simulated": studied is not None,
            "delay_margin_realistic_all_s": None
            if studied is None
            else studied["delay_margin_total_s"],
            "delay_margin_realistic_all_note": None if studied is None else studied["delay_note"],
            "delay_margin_realistic_all_near_threshold": studied is not None
            and bool(studied.get("delay_near_threshold")),
            "disk_margin": None if disk is None else disk["disk_margin"],
            "disk_margin_note": None if disk is None else disk["disk_margin_note"],
        }
    return {"computer_delay_s": computer_delay_s, "methods": out}
