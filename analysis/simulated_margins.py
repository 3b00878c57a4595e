"""Stability margins of any controller, found by simulation of the nonlinear closed loop.

Per channel i, the loop is perturbed at the plant input (where :mod:`lpv.analysis.margins` breaks
it), the other two channels unperturbed: the vehicle receives ``u*_i + k_i (u_i(t - tau_i) - u*_i)``
instead of the moment command ``u_i(t)`` (:class:`nonlinear.scenario.FlightComputer` ``command_*``
fields); ``k_i`` scales the moment effectiveness of the command path about ``u*``, the command the
unperturbed loop holds at the operating point (the trim is not scaled). The delay margin is the
largest added delay ``tau_i``, the upward / downward gain margin the largest / smallest ``k_i`` (in
dB), at which the loop still converges. Each is found by bisection to the tolerance of
:class:`MarginSpec`: the middle of the final bracket (its error at most half the tolerance); a
margin beyond the searched range is ``None`` with a note. Operating point: frozen sweep
``sweep_deg`` (sweep state and command), attitude command ``attitude_deg``, the nominal model as the
plant (no mismatch, no disturbance), ideal flight computer; excitation: an initial attitude error of
``excitation_deg`` in channel i.

Convergence criterion (:func:`analysis.convergence_criterion.converges`): the run completes (no
divergence; the guards stop a body rate above ``rate_stop_deg_s``), no surface is saturated
(deflection or rate) in its second half, and the peak body rate of channel i over the last quarter
of the run (its residual) is at most its peak over the quarter before, or below ``floor`` times its
peak over the whole run, or at most :data:`~analysis.convergence_criterion.RESIDUAL_FACTOR` times
the unperturbed loop's residual (same run length). For a linear loop the comparison of the quarters
is the sign of the growth rate of the least damped mode once the others have decayed (near a margin
that mode dominates). An unstable loop grows into saturation and a limit cycle, which the saturation
test rejects. A switching controller never comes to rest: its rates keep a small limit cycle that
grows with an added delay; its margin is where that residual oscillation passes twice its
unperturbed size, grows, or saturates a surface. Each bisection also records the criterion's slack
of the runs at the ends of its final bracket, and flags a margin decided near the threshold
(:func:`analysis.convergence_criterion.near_threshold`): such a margin is resolved only to the
criterion's run-to-run sensitivity, not to the tolerance.

Linear reference of the controllers linear at a frozen sweep: :func:`linear_reference` (the
simulator's hold of the command adds the delay ``dt/2``), compared by :func:`compare`;
:func:`margins_table` runs every bisection of several methods.
"""

from __future__ import annotations

import math
import time
import warnings
from functools import partial
from typing import ClassVar

import numpy as np
from pydantic import Field, model_validator

from analysis.backends import parallel_map
from analysis.convergence_criterion import (
    RESIDUAL_FACTOR,
    converges,
    criterion_slack,
    near_threshold,
    residual_rate,
)
from analysis.runs import cached_controller, simulate_quietly
from nonlinear.layout import CHANNELS
from nonlinear.reference import SWEEP_LIMITS_DEG
from safeio.bisection import bisection_steps
from safeio.description import Spec, entries
from safeio.errors import ConfigError

#: margin kinds, in the order of the output
KINDS = ("delay", "gain_up", "gain_down")


class MarginSpec(Spec):
    """What a simulated margin study runs (angles in deg, times in s, gains in dB).

    Each field's bounds are declared once, in its ``Field``; a bad value raises
    :class:`~safeio.errors.ConfigError` on ``margins.<field>`` stating its range. Across fields:
    each bisection tolerance is below its search range and needs a bounded number of steps
    (:func:`safeio.bisection.bisection_steps`).
    """

    prefix: ClassVar[str] = "margins"

    sweep_deg: float = Field(
        15.0,
        ge=SWEEP_LIMITS_DEG[0],
        le=SWEEP_LIMITS_DEG[1],
        description="frozen sweep of the operating point [deg]",
    )
    attitude_deg: entries(3, ge=-180.0, le=180.0) = Field(
        (0.0, 10.15, 0.0),
        description="attitude command (roll, pitch, yaw) of the operating point [deg]",
    )
    excitation_deg: float = Field(
        0.1, gt=0.0, le=10.0, description="initial attitude error of the perturbed channel [deg]"
    )
    dt_s: float = Field(1e-3, gt=0.0, le=0.1, description="integration step [s]")
    duration_s: float = Field(
        8.0, gt=0.0, le=3600.0, description="runs of the delay and upward gain margins [s]"
    )
    slow_duration_s: float = Field(
        40.0, gt=0.0, le=3600.0, description="runs of the downward gain margin (slow loops) [s]"
    )
    settle_s: float = Field(
        5.0, gt=0.0, le=3600.0, description="run that finds the operating-point command u* [s]"
    )
    delay_max_s: float = Field(
        0.5, gt=0.0, le=10.0, description="delay search range [0, delay_max_s] [s]"
    )
    delay_tolerance_s: float = Field(
        5e-4, gt=0.0, description="bisection tolerance of the delay [s]"
    )
    gain_max_db: float = Field(
        40.0, gt=0.0, le=200.0, description="gain search range +-gain_max_db [dB]"
    )
    gain_tolerance_db: float = Field(
        0.1, gt=0.0, description="bisection tolerance of the gain [dB]"
    )
    floor: float = Field(
        0.01,
        gt=0.0,
        lt=1.0,
        description="a residual below floor times the run's peak body rate counts as converged [-]",
    )
    rate_stop_deg_s: float = Field(
        200.0, gt=0.0, le=1e4, description="body rate at which the rate guard stops a run [deg/s]"
    )

    @model_validator(mode="after")
    def _tolerances_below_their_ranges(self):
        if self.delay_tolerance_s >= self.delay_max_s:
            raise ValueError(
                f"delay_tolerance_s: must be below delay_max_s = {self.delay_max_s:g} s"
            )
        if self.gain_tolerance_db >= self.gain_max_db:
            raise ValueError(
                f"gain_tolerance_db: must be below gain_max_db = {self.gain_max_db:g} dB"
            )
        try:
            bisection_steps("delay_tolerance_s", 0.0, self.delay_max_s, self.delay_tolerance_s)
            bisection_steps("gain_tolerance_db", 0.0, self.gain_max_db, self.gain_tolerance_db)
        except ConfigError as err:
            raise ValueError(f"{err.field}: {err.message}") from None
        return self


def operating_scenario(
    nominal,
    spec: MarginSpec,
    *,
    channel: int | None = None,
    duration_s: float | None = None,
    flight_computer: dict | None = None,
):
    """The margin runs' scenario: frozen sweep, nominal plant, no disturbance, rate guard "stop".

    Parameters
    ----------
    nominal : VehicleModel
        The plant of the runs (its disturbance switched off; no mismatch).
    spec : MarginSpec
    channel : int, optional
        Channel (0 roll, 1 pitch, 2 yaw) given the initial error ``spec.excitation_deg``; None:
        none.
    duration_s : float, optional
        Run length [s] (default ``spec.duration_s``).
    flight_computer : dict, optional
        Fields of the scenario's :class:`~nonlinear.scenario.FlightComputer` (default: ideal).

    Returns
    -------
    Scenario

    Raises
    ------
    ConfigError
        When the scenario is invalid (a sweep or attitude out of range), under ``margins.scenario``.
    """
    from nonlinear.scenario import Scenario
    from nonlinear.vehicle import Mismatch

    attitude = list(spec.attitude_deg)
    if channel is not None:
        attitude[channel] += spec.excitation_deg
    data = {
        "name": "margins",
        "duration_s": duration_s or spec.duration_s,
        "dt_s": spec.dt_s,
        "vehicle": nominal.replace(disturbance=False).model_dump(),
        "mismatch": Mismatch().model_dump(),
        "reference": {
            "attitude_deg": spec.attitude_deg,
            "sweep_start_deg": spec.sweep_deg,
            "sweep_end_deg": spec.sweep_deg,
        },
        "initial_attitude_deg": tuple(attitude),
        "initial_sweep_deg": spec.sweep_deg,
        "guards": {"alpha": "off", "rates": "stop", "rates_limit_deg_s": spec.rate_stop_deg_s},
        "flight_computer": flight_computer or {},
    }
    return Scenario.validate_under(
        "margins.scenario", data
    )  # a bad sweep or attitude is a ConfigError


def operating_command(
    controller, nominal, spec: MarginSpec, *, flight_computer: dict | None = None
) -> tuple[float, float, float]:
    """u*: the mean moment command (x, y, z) [N m] over the last second of an unperturbed run at the
    operating point (zero initial error, ``spec.settle_s`` long).

    Parameters
    ----------
    controller : Controller
    nominal : VehicleModel
        The plant.
    spec : MarginSpec
    flight_computer : dict, optional
        Fields of the runs' :class:`~nonlinear.scenario.FlightComputer` (default: ideal).

    Returns
    -------
    tuple of 3 float

    Raises
    ------
    ConfigError
        When the unperturbed loop diverges at the operating point.
    """
    outcome = simulate_quietly(
        operating_scenario(
            nominal, spec, duration_s=spec.settle_s, flight_computer=flight_computer
        ),
        controller,
    )
    if not outcome.ok:
        raise ConfigError(
            "margins", f"the unperturbed loop diverges at the operating point: {outcome.message}"
        )
    result = outcome.result
    keep = result.t >= result.t[-1] - 1.0
    return tuple(float(np.mean(result[f"u_{axis}"][keep])) for axis in "xyz")


def perturbed_run(
    controller,
    nominal,
    spec: MarginSpec,
    channel: int,
    u_star,
    *,
    gain_db: float = 0.0,
    delay_s: float = 0.0,
    duration_s: float | None = None,
    flight_computer: dict | None = None,
):
    """The run of the loop perturbed in ``channel`` by ``gain_db`` and ``delay_s``.

    Parameters
    ----------
    controller : Controller
    nominal : VehicleModel
        The plant.
    spec : MarginSpec
    channel : int
        Perturbed channel (0 roll, 1 pitch, 2 yaw); it also gets the initial error.
    u_star : sequence of 3 float
        Operating-point command u* [N m] (:func:`operating_command`), about which the gain acts.
    gain_db, delay_s : float
        Gain ``k`` [dB] and added delay [s] of the channel's command path (0: unperturbed).
    duration_s : float, optional
        Run length [s] (default ``spec.duration_s``).
    flight_computer : dict, optional
        Fields of the runs' :class:`~nonlinear.scenario.FlightComputer` other than the
        perturbation (default: ideal); the perturbation is added to them.

    Returns
    -------
    analysis.runs.RunOutcome
    """
    gain, delay = [1.0, 1.0, 1.0], [0.0, 0.0, 0.0]
    gain[channel], delay[channel] = 10.0 ** (gain_db / 20.0), delay_s
    fc = {
        **(flight_computer or {}),
        "command_gain": tuple(gain),
        "command_delay_s": tuple(delay),
        "command_reference_Nm": tuple(u_star),
    }
    return simulate_quietly(
        operating_scenario(
            nominal, spec, channel=channel, duration_s=duration_s, flight_computer=fc
        ),
        controller,
    )


def bisect(converged, stable: float, unstable: float, tolerance: float, *, slack=None) -> dict:
    """Bisection of the boundary between ``stable`` (converges) and ``unstable``.

    Parameters
    ----------
    converged : callable
        ``converged(value) -> bool``: whether the loop perturbed by ``value`` converges.
    stable, unstable : float
        Ends of the searched range: the unperturbed value and the far end (unit of the perturbation,
        s or dB).
    tolerance : float
        Largest width of the final bracket, same unit; at least
        :func:`safeio.bisection.least_tolerance` of the range, so that at most
        :func:`safeio.bisection.bisection_steps` halvings reach it.
    slack : callable, optional
        ``slack(value) -> float or None``: the criterion's slack of the run at ``value``
        (:func:`analysis.convergence_criterion.criterion_slack`). Called after the search, on
        the ends of the final bracket only (values ``converged`` was called with, so a caller
        may look up the slacks of its runs); it takes no part in the decisions.

    Returns
    -------
    dict
        ``margin`` (middle of the final bracket, or None), ``bracket`` [stable side, unstable side],
        ``runs`` and ``note`` (why there is no margin, else None); ``slack``, the slacks of the
        bracket's ends (None where the bracket has no end, or without ``slack``), and
        ``near_threshold`` (:func:`analysis.convergence_criterion.near_threshold` of them; None
        without ``slack``).

    Raises
    ------
    ConfigError
        On ``tolerance`` when it is below a few float spacings of the range (checked before any
        run).
    """
    steps = bisection_steps("tolerance", stable, unstable, tolerance)

    def found(margin, bracket, runs, note):
        ends = (
            None
            if slack is None or bracket is None
            else [None if end is None else slack(end) for end in bracket]
        )
        return {
            "margin": margin,
            "bracket": bracket,
            "runs": runs,
            "note": note,
            "slack": ends,
            "near_threshold": None if slack is None else near_threshold(ends or []),
        }

    if not converged(stable):
        return found(None, None, 1, "the unperturbed loop does not converge")
    if converged(unstable):
        return found(
            None,
            [unstable, None],
            2,
            f"converges over the whole searched range (beyond {unstable:g})",
        )
    runs = 2
    for _ in range(steps):
        if abs(unstable - stable) <= tolerance:
            break
        middle = 0.5 * (stable + unstable)
        if converged(middle):
            stable = middle
        else:
            unstable = middle
        runs += 1
    return found(0.5 * (stable + unstable), [stable, unstable], runs, None)


def channel_margin(
    job,
    name: str,
    params: dict,
    nominal,
    spec: MarginSpec,
    u_star,
    *,
    flight_computer: dict | None = None,
    unperturbed=None,
) -> dict:
    """One margin of controller ``name`` by bisection.

    Parameters
    ----------
    job : tuple of (str, int)
        ``(kind, channel index)``, kind one of :data:`KINDS`.
    name, params : str, dict
        Registered controller and its parameters.
    nominal : VehicleModel
        Its nominal model, also the plant.
    spec : MarginSpec
    u_star : sequence of 3 float
        Operating-point command [N m] (:func:`operating_command`, with the same computer).
    flight_computer : dict, optional
        Fields of the runs' :class:`~nonlinear.scenario.FlightComputer` (default: ideal).
    unperturbed : analysis.runs.RunOutcome, optional
        The unperturbed run, when the caller has already made it (the same scenario: the
        operating point excited in ``channel``, the same computer and run length); else it is
        run here.

    Returns
    -------
    dict
        ``kind``, ``channel`` (name), ``unit`` (``"s"`` or ``"dB"``), ``residual_rate_deg_s`` (of
        the unperturbed run [deg/s]) and :func:`bisect`'s ``margin``, ``bracket``, ``runs``,
        ``note``, ``slack`` and ``near_threshold`` (the slacks of
        :func:`analysis.convergence_criterion.criterion_slack` on channel ``channel``).
    """
    kind, channel = job
    controller = cached_controller(name, nominal, params)
    duration = run_length(kind, spec)
    run = partial(
        perturbed_run,
        controller,
        nominal,
        spec,
        channel,
        u_star,
        duration_s=duration,
        flight_computer=flight_computer,
    )
    unperturbed = run() if unperturbed is None else unperturbed
    residual = residual_rate(unperturbed.result, channel) if unperturbed.ok else 0.0
    key = "delay_s" if kind == "delay" else "gain_db"

    slacks = {}

    def test(value):
        outcome = unperturbed if value == 0.0 else run(**{key: value})
        slacks[value] = criterion_slack(
            outcome.result if outcome.ok else None, channel, spec.floor, residual
        )
        return outcome.ok and converges(outcome.result, channel, spec.floor, residual)

    if kind == "delay":
        out = bisect(test, 0.0, spec.delay_max_s, spec.delay_tolerance_s, slack=slacks.get)
    else:
        out = bisect(
            test,
            0.0,
            spec.gain_max_db if kind == "gain_up" else -spec.gain_max_db,
            spec.gain_tolerance_db,
            slack=slacks.get,
        )
    return {
        "kind": kind,
        "channel": CHANNELS[channel],
        "unit": "s" if kind == "delay" else "dB",
        "residual_rate_deg_s": math.degrees(residual),
        **out,
    }


def run_length(kind: str, spec: MarginSpec) -> float:
    """The length of the runs of a bisection of ``kind`` [s]: ``spec.slow_duration_s`` for the
    downward gain, else ``spec.duration_s``.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    spec : MarginSpec

    Returns
    -------
    float
    """
    return spec.slow_duration_s if kind == "gain_down" else spec.duration_s


def simulated_margins(
    name: str,
    nominal,
    spec: MarginSpec | None = None,
    params: dict | None = None,
    workers: int | None = None,
) -> dict:
    """Delay and gain margins of controller ``name`` per channel, by simulation.

    Parameters
    ----------
    name, params : str, dict
        Registered controller and its parameters (optional).
    nominal : VehicleModel
        The controller's nominal model; the plant of the runs is this model.
    spec : MarginSpec, optional
    workers : int, optional
        Processes for the nine bisections (:func:`analysis.backends.parallel_map`).

    Returns
    -------
    dict
        JSON-ready: ``controller``, ``spec``, ``criterion`` (text), ``operating_command_Nm`` (u*),
        ``channels``:
        ``{channel: {"delay_margin_s", "gain_margin_db", "gain_reduction_margin_db"}}`` (each a
        number or None), ``near_threshold`` (the same keys, each margin's bisection's
        ``near_threshold``), ``details`` (bracket, runs, note, slack and near_threshold of every
        bisection), ``time_s``.
    """
    return margins_of([name], nominal, spec or MarginSpec(), {name: params or {}}, workers)[name]


def _margin_job(job, nominal, spec: MarginSpec, params: dict, u_stars: dict) -> list:
    """The bisections of ``kinds`` (of one run length) of one controller in one channel, which
    share their unperturbed run (the same scenario): one run, flown once."""
    name, kinds, channel = job
    own = params.get(name, {})
    unperturbed = perturbed_run(
        cached_controller(name, nominal, own),
        nominal,
        spec,
        channel,
        u_stars[name],
        duration_s=run_length(kinds[0], spec),
    )
    return [
        channel_margin(
            (kind, channel), name, own, nominal, spec, u_stars[name], unperturbed=unperturbed
        )
        for kind in kinds
    ]


def _same_runs(spec: MarginSpec) -> list:
    """:data:`KINDS` grouped by :func:`run_length`, in their order (each group's bisections
    share their unperturbed run)."""
    groups: dict = {}
    for kind in KINDS:
        groups.setdefault(run_length(kind, spec), []).append(kind)
    return [tuple(kinds) for kinds in groups.values()]


def margins_of(names, nominal, spec: MarginSpec, params: dict, workers: int | None = None) -> dict:
    """:func:`simulated_margins` of several controllers, their bisections in one pool of workers.

    The bisections of every controller in every channel are jobs of
    :func:`analysis.backends.parallel_map`, so the workers stay busy to the end (one controller's
    slow downward-gain runs overlap the next one's): one job for those whose runs have the same
    length (:func:`run_length`), which share their unperturbed run. Each job is the same
    deterministic computation whatever the pool.

    Parameters
    ----------
    names : sequence of str
        Registered controllers.
    nominal : VehicleModel
        Their nominal model, also the plant of the runs.
    spec : MarginSpec
        The study's settings.
    params : dict
        ``{controller: {parameter: value}}`` (a controller missing: its defaults).
    workers : int, optional
        Processes for all the bisections together.

    Returns
    -------
    dict
        ``{controller: simulated_margins(...)}``, each ``time_s`` that of the whole call [s].
    """
    start = time.perf_counter()
    # built (and their errors raised) before forking
    u_stars = {
        n: operating_command(cached_controller(n, nominal, params.get(n, {})), nominal, spec)
        for n in names
    }
    jobs = [(n, kind, i) for n in names for i in range(3) for kind in KINDS]
    grouped = [(n, kinds, i) for n in names for i in range(3) for kinds in _same_runs(spec)]
    found = parallel_map(
        partial(_margin_job, nominal=nominal, spec=spec, params=params, u_stars=u_stars),
        grouped,
        workers,
    )
    by_job = {
        (n, kind, i): d for (n, kinds, i), ds in zip(grouped, found) for kind, d in zip(kinds, ds)
    }
    details = [by_job[job] for job in jobs]
    keys = {
        "delay": "delay_margin_s",
        "gain_up": "gain_margin_db",
        "gain_down": "gain_reduction_margin_db",
    }
    out = {}
    for n in names:
        mine = [d for job, d in zip(jobs, details) if job[0] == n]
        channels = {ch: {} for ch in CHANNELS}
        near = {ch: {} for ch in CHANNELS}
        for d in mine:
            channels[d["channel"]][keys[d["kind"]]] = d["margin"]
            near[d["channel"]][keys[d["kind"]]] = d["near_threshold"]
        out[n] = {
            "controller": n,
            "spec": spec.as_dict(),
            "criterion": criterion(spec),
            "operating_command_Nm": list(u_stars[n]),
            "channels": channels,
            "near_threshold": near,
            "details": mine,
            "time_s": time.perf_counter() - start,
        }
    return out


def criterion(spec: MarginSpec) -> str:
    """The convergence criterion of :func:`converges`, for the page, with ``spec``'s values.

    Parameters
    ----------
    spec : MarginSpec
        Its ``rate_stop_deg_s`` [deg/s] and ``floor`` are stated.

    Returns
    -------
    str
        One sentence, ending with a full stop.
    """
    return (
        "converged: the run completes (no divergence, every body rate below the rate "
        f"guard's {spec.rate_stop_deg_s:g} deg/s), no surface saturates in its second half, "
        "and the peak body rate of the perturbed channel over the last quarter of the run is "
        "at most its peak over the quarter before, or below "
        f"{100 * spec.floor:g} % of its peak over the whole run, or at most "
        f"{RESIDUAL_FACTOR:g} times that of the unperturbed loop (its own residual "
        "oscillation)."
    )


def linear_reference(controller, nominal, spec: MarginSpec) -> dict:
    """Linear margins of a controller linear at a frozen sweep at ``spec.sweep_deg``, per channel.

    Parameters
    ----------
    controller : Controller
        A built controller whose class is linear (:func:`hmv.registry.linear_controllers`).
    nominal : VehicleModel
        The model the loops are linearised on: the controller's nominal model.
    spec : MarginSpec
        Operating point (``sweep_deg``, ``attitude_deg``) and the step ``dt_s`` of the hold.

    Returns
    -------
    dict
        ``{channel: {"linear": {...}, "with_hold": {...}}}``, each with ``delay_margin_s``,
        ``gain_margin_db``, ``gain_reduction_margin_db``: ``linear`` from
        :func:`lpv.analysis.loops.loops` (the margins of
        :func:`lpv.analysis.margins.linear_margins`); ``with_hold`` the same loops with the
        zero-order hold's delay ``dt/2`` (Pade, order 5; the hold's gain ``sinc(w dt/2)``, within
        0.1 % of 1 below the 157 rad/s actuator bandwidth at dt = 1 ms, is left out), the reference
        of the simulated margins.
    """
    import control

    from lpv.analysis.loops import loops
    from nonlinear.vehicle import DEG

    if controller.nominal != nominal:
        raise ConfigError(
            "nominal", "must be the controller's nominal model (its loops are linearised on it)"
        )
    frozen = loops(controller, spec.sweep_deg, attitude_deg=spec.attitude_deg)
    hold = control.tf(*control.pade(0.5 * spec.dt_s, 5))
    out = {}
    for i, (linear, channel_loop) in enumerate(zip(frozen.margins, frozen.channel_loops)):
        loop = channel_loop * hold
        with (
            warnings.catch_warnings()
        ):  # python-control's polynomial evaluation overflows far above the crossings
            warnings.simplefilter("ignore")
            gm, pm, _, _wpc, wgc, _ = (
                np.atleast_1d(np.asarray(v, dtype=float))
                for v in control.stability_margins(loop, returnall=True)
            )
        up = [g for g in gm if np.isfinite(g) and g > 1.0]
        down = [g for g in gm if np.isfinite(g) and 0.0 < g < 1.0]
        delays = [
            p * DEG / w
            for p, w in zip(pm, wgc)
            if np.isfinite(p) and np.isfinite(w) and w > 0 and p > 0
        ]
        out[CHANNELS[i]] = {
            "linear": {
                "delay_margin_s": linear.delay_margin_s,
                "gain_margin_db": linear.gain_margin_db,
                "gain_reduction_margin_db": linear.gain_reduction_margin_db,
            },
            "with_hold": {
                "delay_margin_s": min(delays) if delays else None,
                "gain_margin_db": 20 * math.log10(min(up)) if up else None,
                "gain_reduction_margin_db": 20 * math.log10(max(down)) if down else None,
            },
        }
    return out


#: allowance for the linearisation error, relative to the linear margin: the 0.1 deg excitation
#: keeps the loop within a small neighbourhood of the trim, where the nonlinear terms are second
#: order (on LQR at 15 deg, doubling the excitation to 0.2 deg leaves all nine brackets unchanged)
LINEARISATION_ALLOWANCE = 0.01
_TOLERANCE_KEYS = {
    "delay_margin_s": "delay_tolerance_s",
    "gain_margin_db": "gain_tolerance_db",
    "gain_reduction_margin_db": "gain_tolerance_db",
}


def compare(simulated: dict, reference: dict, spec: MarginSpec) -> dict:
    """Simulated margins against the linear ones with the hold (:func:`linear_reference`).

    The allowed difference is half the bisection tolerance (the error of the middle of the final
    bracket) plus :data:`LINEARISATION_ALLOWANCE` times the linear margin.

    Parameters
    ----------
    simulated : dict
        :func:`simulated_margins`'s result (its ``channels``).
    reference : dict
        :func:`linear_reference`'s result for the same controller.
    spec : MarginSpec
        The study's spec (the bisection tolerances).

    Returns
    -------
    dict
        ``{channel: {margin: {"simulated", "linear", "with_hold", "difference", "tolerance",
        "within"}}}``; a margin missing on either side has ``within`` None.
    """
    out = {}
    for channel, margins in simulated["channels"].items():
        out[channel] = {}
        for key, value in margins.items():
            ref = reference[channel]["with_hold"][key]
            row = {
                "simulated": value,
                "linear": reference[channel]["linear"][key],
                "with_hold": ref,
                "difference": None,
                "tolerance": None,
                "within": None,
            }
            if value is not None and ref is not None:
                tolerance = 0.5 * getattr(
                    spec, _TOLERANCE_KEYS[key]
                ) + LINEARISATION_ALLOWANCE * abs(ref)
                row.update(
                    difference=value - ref,
                    tolerance=tolerance,
                    within=bool(abs(value - ref) <= tolerance),
                )
            out[channel][key] = row
    return out
