"""Moment-input sensitivities S_i and T_i of any controller, measured on the nonlinear model.

Definitions, per channel i, with the loop broken at the rigid body's moment input (after the
actuators): ``d_i`` a moment injected there (the model's own disturbance term: it bypasses the
actuators) and ``M_i`` the moment the surfaces produce (``g delta_2``, the logged ``Mg_*``
signal), all loops closed:

* moment-input sensitivity ``S_i = (d_i + M_i) / d_i``; its first upward crossing of -3 dB
  (``|S_i| = 10^(-3/20)``) is the bandwidth ``omega_B``;
* moment-input complementary sensitivity ``T_i = -M_i / d_i``; its last downward crossing of -3 dB
  is ``omega_BT``.

Excitation: stepped sines. The plant's disturbance term carries one sinusoid per axis, so each run
excites the three axes at once, at interleaved frequencies (channel i at ``w_k q^(i/3)``, ``q`` the
ratio of the log-spaced grid), and every output is fitted on all three lines together: for a linear
loop the response of channel i at its own frequency is then exactly its diagonal element. A run
lasts the settling time ``settle_s`` plus a window of whole periods of its lowest line, at least
``periods`` of them and at least ``min_window_s`` long (the noise at a line falls as the window
grows); only that window is fitted (sine, cosine of each line, and a constant, by least squares).

Quality per point: the residual of the fit is projected on the neighbouring frequency bins of the
line (``w +- j 2 pi / window``, j = 1..3, bins within half a bin of another line left out); its rms
amplitude ``a_n`` is the noise at the line. For a gain ``|X|`` (X = S or T) the signal-to-noise
ratio is ``|X| |d| / a_n`` and the 95 % interval ``|X| +- 1.96 (a_n / sqrt 2) / |d|`` (each
component of the fitted complex amplitude has the standard deviation ``a_n / sqrt 2``). A point
whose ratio is below :data:`SNR_MIN` is *not measurable*: its gain is reported as ``None``, never
as a number, and the crossings are found between measurable points only, and only between
neighbouring grid points (a crossing whose bracket spans a point that is not measurable is not
reported as a number either), on the fit of the measured points around the bracket: the
polynomial in log frequency through the gains in dB of the bracket and its measurable neighbours
(:mod:`analysis.line_fit`).

Limit cycle: the residual of each channel's fit (the produced moment less its fitted lines and
constant: what the excitation does not explain) is examined by
:func:`analysis.limit_cycle.detect_limit_cycle` (high-pass at
:data:`analysis.limit_cycle.FORCED_BAND_HZ`, amplitude floor :data:`LIMIT_CYCLE_FLOOR` times the
injected amplitude). A point whose loop is in a limit cycle carries its frequency and amplitude;
where a bandwidth is not measurable and the loop is in a limit cycle, that is what a report says.

Validation: on a linear loop (LQR) the measurement reproduces the linear S_i and T_i of
:func:`lpv.analysis.margins.moment_input_sensitivities` (tests/analysis/test_bandwidth.py).
"""

from __future__ import annotations

import math
from functools import partial
from typing import Annotated, ClassVar

import numpy as np
from pydantic import Field, field_validator, model_validator

from analysis.backends import parallel_map
from analysis.limit_cycle import FORCED_BAND_HZ, detect_limit_cycle
from analysis.line_fit import (
    SNR_MIN,
    channel_summary,
    complex_amplitudes,
    first_upward_crossing,
    last_downward_crossing,
    least_squares,
    line_noise,
    regressors,
)
from analysis.runs import cached_controller, simulate_quietly
from nonlinear.layout import CHANNELS
from nonlinear.reference import SWEEP_LIMITS_DEG
from nonlinear.scenario import FlightComputer
from safeio.description import Spec, entries
from safeio.errors import ConfigError

#: what the measurement's ``S`` and ``T`` are (written into every measurement)
SENSITIVITY = (
    "moment-input sensitivity: loop broken at the rigid body's moment input, after the actuators "
    "(not the command-input S_command of lpv.analysis.loops, broken at the moment command)"
)
#: smallest limit-cycle amplitude in a fit's residual, relative to the injected amplitude [-]
LIMIT_CYCLE_FLOOR = 0.2
_AXES = "xyz"


#: an amplitude of the injected moment [N m]: small signal
_Amplitude = Annotated[float, Field(gt=0.0, le=100.0)]


class BandwidthSpec(Spec):
    """What one bandwidth measurement runs.

    Each field's bounds are declared once, in its ``Field``; a bad value raises
    :class:`~safeio.errors.ConfigError` on ``bandwidth.<field>`` stating its range. Across fields:
    the lowest line is below the highest; the highest is at most ``1 / (2 dt)`` (at least 2 pi
    samples a period) and at most ``pi / (2 T_s)``, half the flight computer's Nyquist frequency,
    whose sample time ``T_s`` must be a whole multiple of ``dt_s``. The flight computer's noise
    seed is used as given in every run; rate-limited samples count as saturated.
    """

    prefix: ClassVar[str] = "bandwidth"

    sweep_deg: float = Field(
        15.0, ge=SWEEP_LIMITS_DEG[0], le=SWEEP_LIMITS_DEG[1], description="frozen sweep [deg]"
    )
    amplitudes_Nm: tuple[_Amplitude, ...] = Field(
        (5.0, 20.0), description="amplitudes of the injected moment [N m]"
    )
    frequency_min_rad_s: float = Field(
        5.0,
        gt=0.0,
        le=1e4,
        description="lowest roll line of the grid "
        "(pitch and yaw lines a third and two thirds of a step higher) "
        "[rad/s]",
    )
    frequency_max_rad_s: float = Field(
        500.0, gt=0.0, le=1e4, description="highest roll line of the grid [rad/s]"
    )
    points: int = Field(
        12, ge=3, le=60, description="grid points per channel (runs per amplitude) [-]"
    )
    settle_s: float = Field(
        3.0, ge=0.0, le=60.0, description="transient discarded at the start of each run [s]"
    )
    periods: int = Field(
        10, ge=10, le=1000, description="fewest whole periods of a run's lowest line fitted [-]"
    )
    min_window_s: float = Field(
        4.0,
        ge=0.0,
        le=600.0,
        description="shortest fitted window (whole periods are added until it is reached) [s]",
    )
    dt_s: float = Field(1e-3, gt=0.0, le=0.01, description="RK4 step [s]")
    attitude_deg: entries(3, ge=-180.0, le=180.0) = Field(
        (0.0, 10.15, 0.0), description="operating attitude and constant command [deg]"
    )
    snr_min: float = Field(
        SNR_MIN,
        gt=0.0,
        le=1e6,
        description="signal-to-noise ratio below which a point is not measurable [-]",
    )
    flight_computer: FlightComputer = Field(
        default_factory=FlightComputer,
        description="the computer "
        "that runs the controller in every run (default the "
        "idealised one) [-]",
    )
    surface_rate_limit_deg_s: float = Field(
        math.inf,
        ge=1.0,
        allow_inf_nan=True,
        description="surface rate limit of the plant (inf: none) [deg/s]",
    )

    @field_validator("amplitudes_Nm", mode="before")
    @classmethod
    def _one_amplitude(cls, value):
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return (value,)
        if isinstance(value, (list, tuple)) and not value:
            raise ValueError("must hold at least one amplitude in (0, 100] [N m]")
        return value

    @model_validator(mode="after")
    def _grid_within_the_sampling(self):
        lo, hi = self.frequency_min_rad_s, self.frequency_max_rad_s
        if not lo < hi:
            raise ValueError(
                f"frequency_min_rad_s: must be below frequency_max_rad_s = {hi:g} rad/s"
            )
        if hi * 2.0 * self.dt_s > 1.0:
            raise ValueError(
                f"frequency_max_rad_s: must be at most 1 / (2 dt) = {0.5 / self.dt_s:g} "
                "rad/s (at least 2 pi samples per period)"
            )
        try:
            steps = self.flight_computer.sample_steps(self.dt_s)
        except ConfigError as err:
            raise ValueError(f"flight_computer.sample_time_s: {err.message}") from None
        if hi * 2.0 * steps * self.dt_s > math.pi:
            raise ValueError(
                f"frequency_max_rad_s: must be at most pi / (2 T_s) = "
                f"{math.pi / (2 * steps * self.dt_s):g} rad/s (half the flight "
                "computer's Nyquist frequency)"
            )
        return self

    def grid(self) -> np.ndarray:
        """Excitation frequencies [rad/s], shape (3, points): row i is channel i's grid."""
        base = np.geomspace(self.frequency_min_rad_s, self.frequency_max_rad_s, self.points)
        step = (self.frequency_max_rad_s / self.frequency_min_rad_s) ** (1.0 / (self.points - 1))
        return np.vstack([base * step ** (i / 3.0) for i in range(3)])

    def window_s(self, lowest_rad_s: float) -> float:
        """Fitted window of a run whose lowest line is ``lowest_rad_s`` [s]: whole periods, at least
        ``periods`` of them and at least ``min_window_s``."""
        period = 2.0 * math.pi / lowest_rad_s
        return max(self.periods, math.ceil(self.min_window_s / period - 1e-9)) * period

    def realistic(self) -> BandwidthSpec:
        """This measurement flown by the realistic flight computer, with rate-limited surfaces.

        Returns
        -------
        BandwidthSpec
            A copy with :func:`nonlinear.scenario.realistic_flight_computer` and
            :data:`nonlinear.scenario.REALISTIC_SURFACE_RATE_LIMIT_DEG_S`.
        """
        from nonlinear.scenario import REALISTIC_SURFACE_RATE_LIMIT_DEG_S, realistic_flight_computer

        return self.replace(
            flight_computer=realistic_flight_computer(),
            surface_rate_limit_deg_s=REALISTIC_SURFACE_RATE_LIMIT_DEG_S,
        )

    def as_dict(self) -> dict:
        """Plain JSON values of every field (an unlimited surface rate as None)."""
        return {
            "sweep_deg": self.sweep_deg,
            "amplitudes_Nm": list(self.amplitudes_Nm),
            "frequency_min_rad_s": self.frequency_min_rad_s,
            "frequency_max_rad_s": self.frequency_max_rad_s,
            "points": self.points,
            "settle_s": self.settle_s,
            "periods": self.periods,
            "min_window_s": self.min_window_s,
            "dt_s": self.dt_s,
            "attitude_deg": list(self.attitude_deg),
            "snr_min": self.snr_min,
            "flight_computer": self.flight_computer.model_dump(mode="json"),
            "surface_rate_limit_deg_s": (
                self.surface_rate_limit_deg_s
                if math.isfinite(self.surface_rate_limit_deg_s)
                else None
            ),
        }


def excitation_run(controller, nominal, spec: BandwidthSpec, amplitude: float, index: int) -> dict:
    """One run of the stepped-sine measurement: the three axes at grid index ``index``.

    Parameters
    ----------
    controller : str
        Registered controller name.
    nominal : VehicleModel
        The nominal model (plant and controller's).
    spec : BandwidthSpec
        The measurement's settings.
    amplitude : float
        Amplitude of the injected moment [N m].
    index : int
        Index of the frequency in the grid.

    Returns
    -------
    dict
        ``status`` ("ok" or "diverged", with ``message``); when ok, per channel the line
        ``frequency_rad_s``, ``G`` = M/d (complex), ``noise_rel`` = a_n / |d|, whether a surface
        ``saturated`` in the window and the ``limit_cycle`` of the fit's residual (``None`` or
        ``{"frequency_hz", "amplitude_Nm"}``).
    """
    from nonlinear.reference import Reference
    from nonlinear.scenario import Scenario
    from nonlinear.vehicle import Mismatch

    freqs = spec.grid()[:, index]
    window = spec.window_s(float(freqs.min()))
    duration = spec.settle_s + window
    plant = nominal.replace(
        disturbance=True,
        d_amplitude=(amplitude,) * 3,
        d_freq=tuple(float(w) for w in freqs),
        d_phase=(0.0, 0.0, 0.0),
        K_us=0.0,
        surface_rate_limit_deg_s=spec.surface_rate_limit_deg_s,
    )
    reference = Reference(
        attitude_deg=spec.attitude_deg, sweep_start_deg=spec.sweep_deg, sweep_end_deg=spec.sweep_deg
    )
    scenario = Scenario(
        name="bandwidth",
        duration_s=duration,
        dt_s=spec.dt_s,
        vehicle=plant,
        mismatch=Mismatch(),
        reference=reference,
        initial_attitude_deg=spec.attitude_deg,
        initial_sweep_deg=spec.sweep_deg,
        flight_computer=spec.flight_computer,
    )
    outcome = simulate_quietly(scenario, controller)
    if not outcome.ok:
        return {"status": "diverged", "message": outcome.message}
    result = outcome.result
    keep = result.t >= duration - window - 0.5 * spec.dt_s
    t = result.t[keep]
    X = regressors(t, freqs)
    signals = np.column_stack(
        [result[f"{name}_{axis}"][keep] for name in ("Mg", "d") for axis in _AXES]
    )
    coef = least_squares(X, signals)
    channels = []
    for i, axis in enumerate(_AXES):
        moment, coef_m = signals[:, i], coef[:, i]
        M, d = complex_amplitudes(coef_m, 3)[i], complex_amplitudes(coef[:, 3 + i], 3)[i]
        residual = moment - X @ coef_m
        noise = line_noise(t, residual, float(freqs[i]), freqs, window)
        cycle = detect_limit_cycle(
            t, residual, highpass_hz=FORCED_BAND_HZ, amplitude_floor=LIMIT_CYCLE_FLOOR * amplitude
        )
        channels.append(
            {
                "frequency_rad_s": float(freqs[i]),
                "G": complex(M / d),
                "noise_rel": noise / abs(d),
                "saturated": bool(
                    np.any(result[f"sat_{'aer'[i]}"][keep] > 0)
                ),  # rate limit included
                "limit_cycle": None
                if cycle is None
                else {"frequency_hz": cycle.frequency_hz, "amplitude_Nm": cycle.amplitude},
            }
        )
    return {"status": "ok", "channels": channels}


def _job(item, name, params, nominal, spec):
    amplitude, index = item
    return excitation_run(cached_controller(name, nominal, params), nominal, spec, amplitude, index)


def measure_bandwidth(
    name: str, nominal, spec: BandwidthSpec, params: dict | None = None, workers: int | None = None
) -> dict:
    """Moment-input S_i, T_i, omega_B and omega_BT of controller ``name`` at one frozen sweep, per
    amplitude.

    Parameters
    ----------
    name : str
        Registered controller.
    nominal : VehicleModel
        The controller's nominal model; the plant is this model without mismatch.
    spec : BandwidthSpec
    params : dict, optional
        Controller parameters.
    workers : int, optional
        Processes (:func:`analysis.backends.parallel_map`).

    Returns
    -------
    dict
        JSON-ready: ``controller``, ``spec``, ``actuator_bandwidth_rad_s``, ``sensitivity`` (what
        ``S`` and ``T`` are, :data:`SENSITIVITY`), ``status`` ("ok" or
        "diverged" with ``message``) and ``amplitudes``: per amplitude ``{"amplitude_Nm",
        "channels": {channel: channel_summary}}``, each channel also with ``limit_cycles`` (per
        point, :func:`excitation_run`'s ``limit_cycle``).
    """
    params = params or {}
    job = partial(_job, name=name, params=params, nominal=nominal, spec=spec)
    jobs = [(a, k) for a in spec.amplitudes_Nm for k in range(spec.points)]
    # the shortest run first, here: the controller and its compiled loop are then loaded once, in
    # this process, and inherited by the forked workers
    last = job(jobs[-1])
    runs = parallel_map(job, jobs[:-1], workers) + [last]
    out = {
        "controller": name,
        "spec": spec.as_dict(),
        "actuator_bandwidth_rad_s": 2 * math.pi * nominal.actuator_freq_hz,
        "sensitivity": SENSITIVITY,
        "status": "ok",
        "amplitudes": [],
    }
    failed = [r for r in runs if r["status"] != "ok"]
    if failed:
        out.update(status="diverged", message=failed[0]["message"])
        return out
    grid = spec.grid()
    for a_index, amplitude in enumerate(spec.amplitudes_Nm):
        block = runs[a_index * spec.points : (a_index + 1) * spec.points]
        channels = {}
        for i, ch in enumerate(CHANNELS):
            G = np.array([r["channels"][i]["G"] for r in block])
            noise = np.array([r["channels"][i]["noise_rel"] for r in block])
            saturated = [r["channels"][i]["saturated"] for r in block]
            channels[ch] = channel_summary(grid[i], G, noise, saturated, spec.snr_min)
            channels[ch]["limit_cycles"] = [r["channels"][i]["limit_cycle"] for r in block]
        out["amplitudes"].append({"amplitude_Nm": amplitude, "channels": channels})
    return out


def linear_reference(nominal, controller, spec: BandwidthSpec) -> dict:
    """The linear S_i and T_i of a controller linear at a frozen sweep on the measurement's grid.

    Parameters
    ----------
    nominal : VehicleModel
        The nominal model, linearised.
    controller : Controller
        A built controller whose class is linear (:func:`hmv.registry.linear_controllers`).
    spec : BandwidthSpec
        The measurement's settings (its sweep, its grid and its flight computer's delay).

    Returns
    -------
    dict
        Per channel ``{"S_gain", "T_gain", "omega_B_rad_s", "omega_BT_rad_s"}`` from
        :func:`lpv.analysis.margins.moment_input_sensitivities` (python-control), the crossings on a
        fine grid. The flight computer's delay is in the linear loop exactly; its sampling and its
        sensor errors are not, so the reference is exact only for a computer that runs every step
        with exact sensors.
    """
    from lpv.analysis.margins import moment_input_sensitivities

    grid = spec.grid()
    delay = spec.flight_computer.delay_s
    S, T = moment_input_sensitivities(
        nominal, controller, spec.sweep_deg, grid, attitude_deg=spec.attitude_deg, delay_s=delay
    )
    fine = np.geomspace(0.1 * spec.frequency_min_rad_s, 10.0 * spec.frequency_max_rad_s, 4000)
    Sf, Tf = moment_input_sensitivities(
        nominal, controller, spec.sweep_deg, fine, attitude_deg=spec.attitude_deg, delay_s=delay
    )
    everywhere = [True] * fine.size
    out = {}
    for i, ch in enumerate(CHANNELS):
        out[ch] = {
            "S_gain": np.abs(S[i]).tolist(),
            "T_gain": np.abs(T[i]).tolist(),
            "omega_B_rad_s": first_upward_crossing(fine, np.abs(Sf[i]), everywhere)[0],
            "omega_BT_rad_s": last_downward_crossing(fine, np.abs(Tf[i]), everywhere)[0],
        }
    return out


#: a scheduled linear controller's grid reaches down to this fraction of its smallest linear
#: omega_B: there |S| is about 3 dB below the crossing on a loop whose |S| rises at 20 dB/decade,
#: so the crossing is bracketed by measurable lines
LINEAR_START_FACTOR = 0.7


def grid_from_linear(spec: BandwidthSpec, reference: dict) -> BandwidthSpec:
    """``spec`` with its grid started from a controller's linear estimate of omega_B.

    When a channel's linear omega_B times :data:`LINEAR_START_FACTOR` lies below that channel's
    lowest line, the grid is extended down by whole steps of the same spacing until every
    channel's lowest line is at most that, so the first upward crossing of -3 dB is bracketed
    instead of reported as "below the lowest line"; the highest line stays.

    Parameters
    ----------
    spec : BandwidthSpec
        The measurement's settings.
    reference : dict
        :func:`linear_reference` of the controller on ``spec``: per channel ``omega_B_rad_s``
        [rad/s] (None where S has no crossing).

    Returns
    -------
    BandwidthSpec
        ``spec`` itself when no channel has a linear omega_B below the grid, else a copy with
        the lower ``frequency_min_rad_s`` [rad/s] and the points added (at most 60 in all).
    """
    step = math.log(spec.frequency_max_rad_s / spec.frequency_min_rad_s) / (spec.points - 1)
    # channel i's lines sit i/3 of a step above the roll line: each channel's lowest line must
    # reach its own estimate
    starts = [
        LINEAR_START_FACTOR * reference[ch]["omega_B_rad_s"] * math.exp(-step * i / 3.0)
        for i, ch in enumerate(CHANNELS)
        if reference.get(ch, {}).get("omega_B_rad_s")
    ]
    if not starts or min(starts) >= spec.frequency_min_rad_s:
        return spec
    start = min(starts)
    steps = math.ceil(math.log(spec.frequency_min_rad_s / start) / step - 1e-9)
    added = min(steps, 60 - spec.points)
    if added <= 0:
        return spec
    return spec.replace(
        frequency_min_rad_s=spec.frequency_min_rad_s * math.exp(-added * step),
        points=spec.points + added,
    )


def validation(measured: dict, reference: dict) -> dict:
    """Measured against linear: per amplitude and channel the largest relative gain error over the
    measurable points of S and T, and the relative error of omega_B and omega_BT (None where either
    is missing).

    Parameters
    ----------
    measured : dict
        The report of :func:`measure_bandwidth`.
    reference : dict
        The result of :func:`linear_reference`.

    Returns
    -------
    dict
        ``reference`` and ``errors``: per amplitude and channel the errors [-].
    """

    def rel(a, b):
        return None if a is None or b is None else abs(a - b) / abs(b)

    out = []
    for block in measured["amplitudes"]:
        channels = {}
        for ch, m in block["channels"].items():
            ref = reference[ch]
            errors = [
                abs(g - r) / r
                for key in ("S", "T")
                for g, r in zip(m[key]["gain"], ref[f"{key}_gain"])
                if g is not None
            ]
            channels[ch] = {
                "max_gain_error": max(errors) if errors else None,
                "points": len(errors),
                "omega_B_error": rel(m["omega_B_rad_s"], ref["omega_B_rad_s"]),
                "omega_BT_error": rel(m["omega_BT_rad_s"], ref["omega_BT_rad_s"]),
            }
        out.append({"amplitude_Nm": block["amplitude_Nm"], "channels": channels})
    return {"reference": reference, "errors": out}
