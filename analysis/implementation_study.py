"""Making PT-ADP flyable: each implementation variant over its knob on the realistic computer.

A *member* is PT-ADP with one variant's settings and one value of its knob (:data:`VARIANTS`;
:ref:`implementation`). Every member is measured on one footing:

* the paper scenario flown by :func:`nonlinear.scenario.with_realistic_flight_computer`: the
  worst channel's t_s(0.1 deg) (claim C1), the worst steady accuracy (claim C2), the surfaces'
  limit cycles (:func:`analysis.flight_computer_runs.run_limit_cycles`), the produced moment's
  energy above :data:`analysis.band_energy.CUT_RAD_S` over the steady window (the chatter band),
  and the moment's peak and energy (:func:`analysis.metrics.method_metrics`);
* the peak moment-input |S_i| and the modulus margin 1 / max |S_i| per channel, measured by
  :func:`analysis.bandwidth.measure_bandwidth` on the realistic computer (:data:`BANDWIDTH`);
* the all-channel delay margin with the computer in the loop: the largest delay of the computer
  (every channel's) at which the loop still converges, bisected by
  :func:`analysis.simulated_margins.bisect` with the criterion
  :func:`analysis.convergence_criterion.converges` in every channel (:func:`delay_margin`), to be
  set against the computer's own 4 ms;
* per channel, with the same computer: the delay margin of that channel alone, the delay put in
  its moment command only, the computer's own delay taken out and the other channels undelayed
  (so the margin is that channel's whole delay, beside the all-channel one), and the upward and
  downward gain margins of its command path with the computer's 4 ms delay in
  (:func:`analysis.simulated_margins.channel_margin`, :func:`channel_margins`).
  The sensor noise is left out of these runs, so that convergence is judged on the loop's own
  oscillation; the sampling and the rate limit are in.

The baselines (:func:`baseline_methods`, the fair comparison's families) get the same measures,
and the disk margin of their linear loop at the margins' operating point (:func:`disk_margin`), so
that the comparison of section *Fair comparison* can be read with robustness beside it. A
baseline's paper run that the caller has already flown on the realistic computer
(:func:`analysis.flight_computer_runs.realistic_comparison`) is read from it
(:func:`flown_measures`), not flown again.

The goals (:data:`GOALS`) are the issue's five; :func:`judge` applies them, :func:`best_member`
picks the member by the rule it states, and :func:`binding_goals` says which goal binds when no
member meets all five. The Pareto front (:func:`analysis.pareto.pareto_front`) is taken over
(steady accuracy, t_s, total delay margin), every member of it simulated.
"""

from __future__ import annotations

import math
import time
from functools import partial

from analysis.backends import parallel_map
from analysis.band_energy import CUT_RAD_S
from analysis.bandwidth import BandwidthSpec, measure_bandwidth
from analysis.comparison import REFERENCE
from analysis.convergence_criterion import least_slack
from analysis.flight_computer_runs import run_chatter_energy, run_limit_cycles
from analysis.margins_table import _peak_sensitivity
from analysis.metrics import method_metrics
from analysis.pareto import pareto_front
from analysis.runs import adopt_controller, cached_controller, simulate_quietly
from analysis.simulated_margins import (
    KINDS,
    MarginSpec,
    bisect,
    channel_margin,
    converges,
    operating_command,
    operating_scenario,
    residual_rate,
)
from hmv.registry import tunable_controllers
from nonlinear.layout import CHANNELS as CHANNEL_NAMES
from nonlinear.scenario import (
    REALISTIC_SURFACE_RATE_LIMIT_DEG_S,
    build_scenario,
    realistic_flight_computer,
    with_realistic_flight_computer,
)
from safeio.errors import ConfigError

#: variant: (its settings, its knob's parameter, the knob's five values); the printed law is the
#: reference, one member
VARIANTS = {
    "printed": ({}, None, (None,)),
    "boundary_layer_sampled": (
        {"switching": "boundary_layer_sampled"},
        "layer_factor",
        (1.0, 3.0, 10.0, 30.0, 100.0),
    ),
    "implicit": ({"switching": "implicit"}, "lambda0", (0.05, 0.1, 0.2, 0.5, 1.0)),
    "super_twisting": ({"switching": "super_twisting"}, "st_gain", (0.01, 0.03, 0.1, 0.3, 1.0)),
    "delay_compensation": ({}, "delay_compensation_s", (0.002, 0.004, 0.006, 0.009, 0.013)),
    "moment_lowpass": ({}, "moment_lowpass_hz", (5.0, 10.0, 20.0, 40.0, 80.0)),
}
#: the knob values of the reduced study (the report's): the first, middle and last
REDUCED = (0, 2, 4)
#: the bandwidth measurement of every member: one amplitude, 5 lines from 20 to 300 rad/s (the
#: printed law's peak |S_i| is near 140-165 rad/s), on the realistic computer
BANDWIDTH = BandwidthSpec(
    amplitudes_Nm=(5.0,), frequency_min_rad_s=20.0, frequency_max_rad_s=300.0, points=5
).realistic()
#: the margin runs: the simulated margins' operating point, delays up to 480 ms (the baselines'
#: margins reach hundreds of ms; 16 x 30 ms, so that below 30 ms the bisection's brackets are
#: those of a 30 ms range), gains to +-40 dB bisected to 0.5 dB; the downward gain's runs 20 s
#: long (LQR's, ESO-FT's and ref [9]'s nine downward margins are the same with 40 s runs)
MARGINS = MarginSpec(
    delay_max_s=16 * 0.03, delay_tolerance_s=5e-4, gain_tolerance_db=0.5, slow_duration_s=20.0
)
#: the goals: (key, text); the thresholds are in :func:`judge`
GOALS = (
    ("no_limit_cycle", "no limit cycle"),
    ("delay_margin", "delay margin >= 2 x the computer's delay"),
    ("modulus_margin", "modulus margin >= 0.5 in every channel (peak |S_i| <= 2)"),
    ("settling", "t_s(0.1 deg) <= T_c"),
    ("accuracy", "steady error <= 2 x the ideal computer's"),
)
#: the Pareto front's objectives: steady accuracy [deg], t_s [s] (minimised), total delay margin [s]
FRONT_OBJECTIVES = (
    ("steady_accuracy_deg", "min"),
    ("settling_time_s", "min"),
    ("delay_margin_total_s", "max"),
)


def members(reduced: bool = False) -> list[dict]:
    """Every member of the study: ``{"variant", "knob", "value", "params"}``.

    Parameters
    ----------
    reduced : bool
        Three knob values per variant (:data:`REDUCED`) instead of five.

    Returns
    -------
    list of dict
    """
    out = []
    for variant, (settings, knob, values) in VARIANTS.items():
        picked = values if knob is None or not reduced else tuple(values[i] for i in REDUCED)
        for value in picked:
            params = dict(settings)
            if knob is not None:
                params[knob] = value
            out.append({"variant": variant, "knob": knob, "value": value, "params": params})
    return out


def _computer_without_noise() -> dict:
    computer = realistic_flight_computer().model_dump()
    computer.pop("noise")
    return computer


def _plant():
    from nonlinear.vehicle import VehicleModel

    return VehicleModel().replace(surface_rate_limit_deg_s=REALISTIC_SURFACE_RATE_LIMIT_DEG_S)


def delay_margin(params: dict, spec: MarginSpec = MARGINS, controller: str = "ptadp") -> dict:
    """A controller's delay margin on the realistic computer: the largest sensor-to-command delay of
    the computer (its sampling and the surfaces' rate limit kept, no noise) at which the loop
    converges.

    The delay acts on every channel, as the computer's own does; the run starts from an error of
    ``spec.excitation_deg`` in pitch at the operating point of :mod:`analysis.simulated_margins`,
    and converges when :func:`analysis.convergence_criterion.converges` holds in every channel, each
    compared with its residual at zero delay. Bisected between 0 and ``spec.delay_max_s``.

    Parameters
    ----------
    params : dict
        The controller's parameters.
    spec : MarginSpec
        Operating point, run length, search range and tolerance.
    controller : str
        The registered controller (PT-ADP in the study; another to check the method).

    Returns
    -------
    dict
        :func:`analysis.simulated_margins.bisect`'s ``margin`` (the computer's delay at the
        boundary [s], None with a ``note`` when the loop fails even without delay or converges
        over the whole range), ``bracket``, ``runs``, ``slack`` (of each bracket end, the least
        of its three channels', :func:`analysis.convergence_criterion.least_slack`),
        ``rounding_level`` (per end: whether that channel moves at rounding level only) and
        ``near_threshold`` (an end's slack within the fraction, or decided at rounding level).
    """
    return _all_channel_delay(params, spec, controller)[0]


def _all_channel_delay(params: dict, spec: MarginSpec, controller: str):
    """:func:`delay_margin` and its undelayed run (pitch excited, the computer's delay 0)."""
    plant = _plant()
    loop = cached_controller(controller, plant, params)
    computer = _computer_without_noise()

    def run(delay_s):
        fc = {**computer, "delay_s": delay_s}
        return simulate_quietly(
            operating_scenario(plant, spec, channel=1, flight_computer=fc), loop
        )

    undelayed = run(0.0)
    residuals = [residual_rate(undelayed.result, i) if undelayed.ok else 0.0 for i in range(3)]

    ends = {}  # delay [s] -> (least slack, decided at rounding level)

    def test(delay_s):
        outcome = undelayed if delay_s == 0.0 else run(delay_s)
        ends[delay_s] = least_slack(outcome.result if outcome.ok else None, spec.floor, residuals)
        return outcome.ok and all(
            converges(outcome.result, i, spec.floor, residuals[i]) for i in range(3)
        )

    found = bisect(test, 0.0, spec.delay_max_s, spec.delay_tolerance_s, slack=lambda d: ends[d][0])
    bracket = found["bracket"] or []
    found["rounding_level"] = [None if d is None else ends[d][1] for d in bracket] or None
    found["near_threshold"] = found["near_threshold"] or any(found["rounding_level"] or [])
    return found, undelayed


def delay_margins(params: dict, spec: MarginSpec = MARGINS, controller: str = "ptadp") -> dict:
    """The all-channel delay margin (:func:`delay_margin`) and pitch's per-channel one
    (:func:`channel_margins`), which share their undelayed run (the same scenario).

    Parameters
    ----------
    params : dict
        The controller's parameters.
    spec : MarginSpec
    controller : str
        The registered controller.

    Returns
    -------
    dict
        ``{"all": delay_margin(...), "pitch": channel_margin(...)}``.
    """
    found, undelayed = _all_channel_delay(params, spec, controller)
    pitch = channel_margin(
        ("delay", 1),
        controller,
        params,
        _plant(),
        spec,
        (0.0, 0.0, 0.0),
        flight_computer=_per_channel_computers()["delay"],
        unperturbed=undelayed,
    )
    return {"all": found, "pitch": pitch}


def _measures(metrics: dict, limit_cycles: dict, chatter: float) -> dict:
    channels = metrics["channels"]
    settling = [m["settling_time_s"]["0.1"] for m in channels.values()]
    return {
        "status": "ok",
        "settling_time_s": None if None in settling else max(settling),
        "steady_accuracy_deg": max(m["steady_accuracy_deg"] for m in channels.values()),
        "limit_cycles": limit_cycles,
        "chatter_energy_N2m2s": chatter,
        "moment_peak_Nm": max(m["peak_moment_Nm"] for m in channels.values()),
        "moment_energy_N2m2s": sum(m["energy_N2m2s"] for m in channels.values()),
    }


def _realistic_paper(base="paper"):
    return with_realistic_flight_computer(build_scenario(base))


def paper_run_measures(params: dict, controller: str = "ptadp", base="paper") -> dict:
    """The realistic-computer paper run's measures of one member or baseline (module docstring).

    Parameters
    ----------
    params : dict
        The controller's parameters.
    controller : str
        The registered controller (``ptadp`` for the members).
    base : str or Scenario
        The scenario flown with the realistic computer (default the paper's).

    Returns
    -------
    dict
        ``status`` ("ok" or "diverged" with ``message``), ``settling_time_s`` (worst channel, None:
        not settled), ``steady_accuracy_deg`` (worst), ``limit_cycles`` (per surface),
        ``chatter_energy_N2m2s`` (produced moment above the cut, steady window, summed over the
        channels), ``moment_peak_Nm`` (largest) and ``moment_energy_N2m2s`` (summed).
    """
    scenario = _realistic_paper(base)
    outcome = simulate_quietly(scenario, cached_controller(controller, scenario.vehicle, params))
    if not outcome.ok:
        return {"status": "diverged", "message": outcome.message}
    result = outcome.result
    return _measures(
        method_metrics(result), run_limit_cycles(result, scenario.plant), run_chatter_energy(result)
    )


def flown_measures(run: dict) -> dict:
    """:func:`paper_run_measures`'s measures from a run already flown on the realistic computer.

    Parameters
    ----------
    run : dict
        One ``methods.<controller>.realistic`` entry of
        :func:`analysis.flight_computer_runs.realistic_comparison` (the same scenario and
        parameters).

    Returns
    -------
    dict
        As :func:`paper_run_measures`.
    """
    if run["status"] != "ok":
        return {"status": "diverged", "message": run["message"]}
    return _measures(run["metrics"], run["limit_cycles"], run["chatter_energy_N2m2s"])


def _per_channel_computers() -> dict:
    """The computer of each per-channel margin: the delay's without the computer's own delay
    (the other channels undelayed), the gains' with it."""
    computer = _computer_without_noise()
    return {"delay": {**computer, "delay_s": 0.0}, "gain": computer}


def channel_margins(
    controller: str,
    params: dict,
    spec: MarginSpec = MARGINS,
    u_star=None,
    kinds=KINDS,
    channels=(0, 1, 2),
) -> dict:
    """Per-channel margins of a controller with the realistic computer in the loop (no noise).

    The delay margin of channel i is the largest delay of its moment command alone at which the
    loop converges, with the computer's own delay set to 0, so that the other channels are
    undelayed: :func:`analysis.simulated_margins.channel_margin` (the perturbation at the plant
    input of channel i, the criterion on channel i) on the sampled computer. The gain margins
    scale channel i's command path about u* with the computer's own delay in.

    Parameters
    ----------
    controller, params : str, dict
        The registered controller and its parameters.
    spec : MarginSpec
        Operating point, run lengths, ranges and tolerances.
    u_star : sequence of 3 float, optional
        The operating command [N m] with the computer of the gain margins
        (:func:`operating_command`; found here when None and a gain margin is asked).
    kinds : sequence of str
        Of :data:`analysis.simulated_margins.KINDS`.
    channels : sequence of int
        Channel indices (0 roll, 1 pitch, 2 yaw).

    Returns
    -------
    dict
        ``{channel name: {kind: channel_margin(...)}}``.
    """
    plant = _plant()
    computers = _per_channel_computers()
    if u_star is None and any(k != "delay" for k in kinds):
        u_star = gain_operating_command(controller, params, spec)
    out = {CHANNEL_NAMES[i]: {} for i in channels}
    for i in channels:
        for kind in kinds:
            delay = kind == "delay"
            out[CHANNEL_NAMES[i]][kind] = channel_margin(
                (kind, i),
                controller,
                params,
                plant,
                spec,
                (0.0, 0.0, 0.0) if delay else u_star,
                flight_computer=computers["delay" if delay else "gain"],
            )
    return out


def gain_operating_command(controller: str, params: dict, spec: MarginSpec = MARGINS) -> tuple:
    """u* of the per-channel gain margins: :func:`analysis.simulated_margins.operating_command`
    with the realistic computer (its delay in, no noise).

    Parameters
    ----------
    controller, params : str, dict
        The registered controller and its parameters.
    spec : MarginSpec

    Returns
    -------
    tuple of 3 float or None
        [N m]; None when the unperturbed loop diverges at the operating point.
    """
    plant = _plant()
    try:
        return operating_command(
            cached_controller(controller, plant, params),
            plant,
            spec,
            flight_computer=_per_channel_computers()["gain"],
        )
    except ConfigError:
        return None


def disk_margin(controller: str, params: dict, spec: MarginSpec = MARGINS) -> dict | None:
    """The balanced disk margin of a linear controller's loop broken at the three plant inputs at
    the margins' operating point (:func:`lpv.analysis.loops.loops`; the continuous loop, without
    the computer).

    Parameters
    ----------
    controller, params : str, dict
        The registered controller and its parameters.
    spec : MarginSpec
        Its ``sweep_deg`` and ``attitude_deg``.

    Returns
    -------
    dict or None
        ``{"disk_margin", "note"}`` (alpha [-]; the note when it was not computed); None for a
        controller that is not linear at a frozen sweep.
    """
    from hmv.registry import controller_class

    if not controller_class(controller).linear:
        return None
    from lpv.analysis.loops import loops

    frozen = loops(
        cached_controller(controller, _plant(), params),
        spec.sweep_deg,
        attitude_deg=spec.attitude_deg,
    )
    return {"disk_margin": frozen.disk_margin, "note": frozen.disk_margin_note}


def _job(job, spec: MarginSpec = MARGINS):
    kind, controller, params, extra, built = job
    adopt_controller(controller, _plant(), params, built)  # designed once, where it was built
    if kind == "run":
        return paper_run_measures(params, controller, extra)
    if kind == "bandwidth":
        measured = measure_bandwidth(controller, _plant(), BANDWIDTH, params, workers=1)
        return _peak_sensitivity(measured)
    if kind == "delay":
        return delay_margins(params, spec, controller=controller)
    if kind == "u_star":
        return gain_operating_command(controller, params, spec)
    margin, channel, u_star = extra
    if margin != "delay" and u_star is None:
        return {
            "kind": margin,
            "channel": CHANNEL_NAMES[channel],
            "margin": None,
            "bracket": None,
            "runs": 0,
            "note": "the unperturbed loop diverges at the operating point",
            "slack": None,
            "near_threshold": None,
        }
    return channel_margins(
        controller, params, spec, u_star=u_star, kinds=(margin,), channels=(channel,)
    )[CHANNEL_NAMES[channel]][margin]


def ideal_accuracy_deg(base="paper") -> float:
    """The printed law's worst steady accuracy on the ideal computer (the accuracy goal's base).

    Parameters
    ----------
    base : str or Scenario
        The scenario (default the paper's).

    Returns
    -------
    float
        The largest steady accuracy of the three channels of the run [deg].
    """
    scenario = build_scenario(base)
    outcome = simulate_quietly(scenario, cached_controller("ptadp", scenario.vehicle, {}))
    if not outcome.ok:
        raise ConfigError(
            "implementation", f"the printed law diverges on the ideal computer: {outcome.message}"
        )
    return max(
        m["steady_accuracy_deg"] for m in method_metrics(outcome.result)["channels"].values()
    )


def judge(member: dict, *, computer_delay_s: float, T_c: float, accuracy_bound_deg: float) -> dict:
    """Each goal of :data:`GOALS` met (True) or not, from a member's measures.

    Parameters
    ----------
    member : dict
        A member with its measures (:func:`implementation_study`'s ``members`` entry).
    computer_delay_s, T_c, accuracy_bound_deg : float
        The computer's delay [s], the prescribed time [s] and the accuracy bound [deg].

    Returns
    -------
    dict
        ``{goal key: bool}``; a measure that is missing fails its goal, and so does a channel's
        modulus margin measured with a window in a limit cycle (the loop is not small-signal there).
    """
    run = member["run"]
    ok = run["status"] == "ok"
    moduli = [
        m["modulus_margin"] if m and not m["limit_cycle_windows"] else None
        for m in member["sensitivity"].values()
    ]
    total = member["delay_margin_total_s"]
    return {
        "no_limit_cycle": ok and all(c is None for c in run["limit_cycles"].values()),
        "delay_margin": total is not None and total >= 2.0 * computer_delay_s,
        "modulus_margin": all(m is not None and m >= 0.5 for m in moduli),
        "settling": ok and run["settling_time_s"] is not None and run["settling_time_s"] <= T_c,
        "accuracy": ok and run["steady_accuracy_deg"] <= accuracy_bound_deg,
    }


def best_member(study_members: list[dict]) -> int:
    """The index of the best member: the most goals met, then the least steady error (the paper's
    accuracy, the cost the variants trade), then the largest total delay margin.

    Parameters
    ----------
    study_members : list of dict
        Members with ``goals`` (:func:`judge`) and their measures.

    Returns
    -------
    int
    """

    def key(i):
        m = study_members[i]
        accuracy = m["run"].get("steady_accuracy_deg", math.inf)
        return (-sum(m["goals"].values()), accuracy, -(m["delay_margin_total_s"] or 0.0))

    return min(range(len(study_members)), key=key)


def binding_goals(study_members: list[dict]) -> list[str]:
    """The goals that bind when no member meets all five: each goal whose removal would let some
    member meet the other four; when no single goal does, the goals the best member fails.

    Parameters
    ----------
    study_members : list of dict
        Members with ``goals``.

    Returns
    -------
    list of str
        Goal keys (empty when a member meets every goal).
    """
    if any(all(m["goals"].values()) for m in study_members):
        return []
    keys = [k for k, _ in GOALS]
    single = [
        g
        for g in keys
        if any(all(v for k, v in m["goals"].items() if k != g) for m in study_members)
    ]
    if single:
        return single
    best = study_members[best_member(study_members)]
    return [k for k in keys if not best["goals"][k]]


def baseline_methods() -> tuple[str, ...]:
    """The baselines: every family of section *Fair comparison* (a registered class with a tuning
    knob, :func:`hmv.registry.tunable_controllers`) but PT-ADP, whose variants are the members.

    Returns
    -------
    tuple of str
        Registry names, in registry order.
    """
    return tuple(m for m in tunable_controllers() if m != REFERENCE)


def baselines(params: dict | None = None) -> list[dict]:
    """One entry ``{"controller", "params", "baseline": True}`` per :func:`baseline_methods`.

    Parameters
    ----------
    params : dict, optional
        ``{controller: {parameter: value}}`` (a controller missing: its defaults).

    Returns
    -------
    list of dict
    """
    params = params or {}
    return [
        {"controller": name, "params": dict(params.get(name, {})), "baseline": True}
        for name in baseline_methods()
    ]


#: the per-channel margins' keys in a study entry, by margin kind
CHANNEL_KEYS = {
    "delay": "delay_margin_s",
    "gain_up": "gain_margin_db",
    "gain_down": "gain_reduction_margin_db",
}


def _measure(entries: list[dict], flown: dict, workers, spec: MarginSpec = MARGINS) -> None:
    """Every measure of every entry (in place): two maps, u* first (the gain margins need it),
    the margins bisected by ``spec``.

    Each job carries its controller as built here on the study's plant, so that a worker forked
    before it was built flies that one instead of designing it again."""
    built = [cached_controller(e["controller"], _plant(), e["params"]) for e in entries]
    job = partial(_job, spec=spec)
    u_stars = parallel_map(
        job,
        [("u_star", e["controller"], e["params"], None, c) for e, c in zip(entries, built)],
        workers,
    )
    jobs, where = [], []
    for k, e in enumerate(entries):
        own = [("bandwidth", None), ("delay", None)]
        if k not in flown:
            own.insert(0, ("run", e["base"]))
        own += [
            ("channel", (kind, i, u_stars[k]))
            for i in range(3)
            for kind in KINDS
            if (kind, i) != ("delay", 1)
        ]  # pitch's delay margin: with the all-channel one
        for kind, extra in own:
            jobs.append((kind, e["controller"], e["params"], extra, built[k]))
            where.append((k, kind, extra))
    found = parallel_map(job, jobs, workers)
    for e in entries:
        e["channels"] = {
            ch: {"notes": {}, "near_threshold": {}, "slack": {}} for ch in CHANNEL_NAMES
        }
    for (k, kind, extra), value in zip(where, found):
        e = entries[k]
        if kind == "run":
            e["run"] = value
        elif kind == "bandwidth":
            e["sensitivity"] = value
        elif kind == "delay":
            e["delay_margin_total_s"] = value["all"]["margin"]
            e["delay_note"] = value["all"]["note"]
            e["delay_near_threshold"] = value["all"]["near_threshold"]
            e["delay_slack"] = value["all"]["slack"]
            e["delay_rounding_level"] = value["all"]["rounding_level"]
            _put(e, value["pitch"])
        else:
            _put(e, value)
    for k, run in flown.items():
        entries[k]["run"] = run


def _put(entry: dict, margin: dict) -> None:
    channel = entry["channels"][margin["channel"]]
    channel[CHANNEL_KEYS[margin["kind"]]] = margin["margin"]
    channel["notes"][margin["kind"]] = margin["note"]
    channel["near_threshold"][margin["kind"]] = margin["near_threshold"]
    channel["slack"][margin["kind"]] = margin["slack"]


def implementation_study(
    reduced: bool = False,
    workers: int | None = None,
    *,
    base="paper",
    params: dict | None = None,
    flown: dict | None = None,
    spec: MarginSpec = MARGINS,
) -> dict:
    """Every member and baseline measured, judged against the goals, with the front and the best
    member.

    Parameters
    ----------
    reduced : bool
        Three knob values per variant instead of five.
    workers : int, optional
        Processes (:func:`analysis.backends.parallel_map`); each run, bandwidth measurement and
        bisection of every member is one job.
    base : str or Scenario
        The scenario flown with the realistic computer (default the paper's).
    params : dict, optional
        ``{controller: {parameter: value}}`` of the baselines.
    flown : dict, optional
        :func:`analysis.flight_computer_runs.realistic_comparison` of the same ``base`` and
        ``params``: the realistic runs of the baselines (and of the printed law, when ``params``
        gives PT-ADP none) it holds are read from it (:func:`flown_measures`), not flown again.
    spec : MarginSpec
        Operating point, run lengths, ranges and tolerances of the margins (default
        :data:`MARGINS`, the study's).

    Returns
    -------
    dict
        JSON-ready: ``goals`` (key, text), ``computer`` (the realistic computer's delay and sample
        time), ``T_c_s``, ``accuracy_bound_deg``, ``members`` (each with ``run``, ``sensitivity``
        per channel, ``delay_margin_total_s`` (:func:`delay_margin`, None: not found) with its
        ``delay_note``, ``delay_near_threshold``, ``delay_slack`` and ``delay_rounding_level``
        (:func:`delay_margin`'s ``near_threshold``, ``slack`` and ``rounding_level``),
        ``channels`` (per channel ``delay_margin_s`` [s], ``gain_margin_db`` and
        ``gain_reduction_margin_db`` [dB], each None where not found, with the bisections'
        ``notes``, ``near_threshold`` and ``slack`` by kind; :func:`channel_margins`),
        ``goals``), ``baselines`` (the same, with ``controller`` and ``disk_margin``,
        :func:`disk_margin`), ``reused_runs`` (the
        controllers whose run was read from ``flown``), ``front`` (member indices),
        ``best`` (index), ``binding`` (goal keys) and ``time_s``.
    """
    start = time.perf_counter()
    params = params or {}
    computer = realistic_flight_computer()
    T_c = float(cached_controller("ptadp", _plant(), {}).T_c)
    bound = 2.0 * ideal_accuracy_deg(base)
    found = members(reduced)
    for m in found:
        m["controller"] = "ptadp"
    rows = baselines(params)
    entries = found + rows
    for e in entries:  # every controller's parameters checked (a ConfigError) before any run
        e["base"] = base
        cached_controller(e["controller"], _plant(), e["params"])
    reused = {}
    for k, e in enumerate(entries):
        run = ((flown or {}).get("methods", {}).get(e["controller"]) or {}).get("realistic")
        if run is not None and e["params"] == params.get(e["controller"], {}):
            reused[k] = flown_measures(run)
    _measure(entries, reused, workers, spec)
    for e in entries:
        del e["base"]
        e["goals"] = judge(e, computer_delay_s=computer.delay_s, T_c=T_c, accuracy_bound_deg=bound)
    for row in rows:
        row["disk_margin"] = disk_margin(row["controller"], row["params"], spec)
    points = [
        tuple(m["run"].get(k) if k != "delay_margin_total_s" else m[k] for k, _ in FRONT_OBJECTIVES)
        for m in found
    ]
    front = pareto_front(points, [s for _, s in FRONT_OBJECTIVES])
    return {
        "goals": [{"key": k, "text": t} for k, t in GOALS],
        "computer": {"delay_s": computer.delay_s, "sample_time_s": computer.sample_time_s},
        "T_c_s": T_c,
        "accuracy_bound_deg": bound,
        "cut_rad_s": CUT_RAD_S,
        "bandwidth": BANDWIDTH.as_dict(),
        "margins": spec.as_dict(),
        "members": found,
        "baselines": rows,
        "reused_runs": [entries[k].get("controller") for k in sorted(reused)],
        "front": front,
        "best": best_member(found),
        "binding": binding_goals(found),
        "time_s": time.perf_counter() - start,
    }


def member_label(member: dict) -> str:
    """A member's label for tables and figures.

    Parameters
    ----------
    member : dict
        One member of :func:`implementation_study`'s result (its ``variant``, ``knob`` and
        ``value``), or one of its baselines.

    Returns
    -------
    str
        ``variant``, or ``variant knob=value`` where the member has a knob; a baseline's
        ``controller``.
    """
    if member.get("baseline"):
        return member["controller"]
    if member["knob"] is None:
        return member["variant"]
    return f"{member['variant']} {member['knob']}={member['value']:g}"
