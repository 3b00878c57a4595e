"""A scenario: nominal vehicle, plant mismatch, commands, initial state, integration settings.

Scenarios are validated configuration (:mod:`workbench.config` reads them from
TOML); the named ones (:ref:`model-scenario`) are in :data:`SCENARIOS`. Other studies
(sinusoidal tracking, large initial errors, reverse sweep, Monte Carlo) are
configurations of the same simulator, not new code paths.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, Field, model_validator

from nonlinear import layout as L
from nonlinear._offsets import (
    FC_ATT_QUANTUM,
    FC_CMD_DELAY_STEPS,
    FC_CMD_REFERENCE,
    FC_DELAY_STEPS,
    FC_DISCRETE,
    FC_GAIN,
    FC_PERTURBED,
    FC_RATE_QUANTUM,
    FC_SAMPLE_STEPS,
    FC_SENSED,
    NFC,
)
from nonlinear.guards import Guards
from nonlinear.reference import Reference
from nonlinear.vehicle import DEG, Mismatch, VehicleModel
from safeio.description import Description, entries
from safeio.errors import ConfigError, unknown_name

#: a delay within this many simulation steps of a whole number of steps is that whole number
WHOLE_STEP_TOLERANCE = 1e-9


class SensorNoise(Description):
    """Seeded noise, bias and quantisation of the attitude and body-rate measurements.

    At every sample ``j`` of the flight computer (period ``T_s``), each of the six channels
    (roll, pitch, yaw angle; roll, pitch, yaw rate) reads ``q(x(t_j - delay) + n_j + b)``:
    ``b`` the channel's constant bias, ``q`` rounding to a multiple of the quantum (none when 0),
    ``n_j`` zero-mean Gaussian noise of standard deviation ``sigma`` per sample:

    * white (``bandwidth_hz = inf``): independent samples; one-sided power spectral density
      ``2 sigma^2 T_s`` up to the Nyquist frequency, i.e. a density of ``sigma sqrt(2 T_s)`` per
      sqrt(Hz);
    * band-limited (finite ``bandwidth_hz`` = f_c): first-order Gauss-Markov noise,
      ``n_(j+1) = a n_j + sigma sqrt(1 - a^2) w_j`` with ``a = exp(-2 pi f_c T_s)`` and ``w_j``
      standard normal, started in its stationary law (standard deviation ``sigma`` at every
      sample, correlation time ``1 / (2 pi f_c)``).

    Each channel draws from its own stream of ``numpy.random.SeedSequence(seed)``, so the
    channels are independent, and a run is reproduced exactly by its seed.
    """

    seed: int = Field(0, ge=0, le=10**18, description="seed of the noise streams [-]")
    attitude_std_deg: float = Field(
        0.0,
        ge=0.0,
        le=10.0,
        description="noise standard deviation of each attitude angle per sample [deg]",
    )
    rate_std_deg_s: float = Field(
        0.0,
        ge=0.0,
        le=100.0,
        description="noise standard deviation of each body rate per sample [deg/s]",
    )
    bandwidth_hz: float = Field(
        math.inf,
        ge=1e-3,
        allow_inf_nan=True,
        description="noise bandwidth f_c (inf: white; "
        "below 1 mHz the noise is a drifting bias, give it as one) [Hz]",
    )
    attitude_bias_deg: entries(3, ge=-10.0, le=10.0) = Field(
        (0.0, 0.0, 0.0),
        description="attitude measurement bias "
        "(an aligned inertial unit's is below 0.1 deg; 10 deg is a "
        "gross misalignment) [deg]",
    )
    rate_bias_deg_s: entries(3, ge=-10.0, le=10.0) = Field(
        (0.0, 0.0, 0.0),
        description="body-rate measurement bias "
        "(a tactical gyro's is about 0.003 deg/s, a consumer MEMS "
        "gyro's below 1 deg/s) [deg/s]",
    )
    attitude_quantum_deg: float = Field(
        0.0, ge=0.0, le=1.0, description="attitude quantisation step (0: none) [deg]"
    )
    rate_quantum_deg_s: float = Field(
        0.0, ge=0.0, le=10.0, description="body-rate quantisation step (0: none) [deg/s]"
    )

    @property
    def ideal(self) -> bool:
        """No noise, no bias, no quantisation."""
        return (
            self.attitude_std_deg == 0.0
            and self.rate_std_deg_s == 0.0
            and not any(self.attitude_bias_deg)
            and not any(self.rate_bias_deg_s)
            and self.attitude_quantum_deg == 0.0
            and self.rate_quantum_deg_s == 0.0
        )

    def samples(self, n_samples: int, sample_time_s: float) -> np.ndarray:
        """Noise plus bias of ``n_samples`` samples, shape (n_samples, 6): columns the three
        attitude angles [rad], then the three body rates [rad/s]."""
        from scipy.signal import lfilter

        streams = np.random.SeedSequence(self.seed).spawn(6)
        sigmas = (self.attitude_std_deg * DEG,) * 3 + (self.rate_std_deg_s * DEG,) * 3
        biases = (
            np.concatenate([np.asarray(self.attitude_bias_deg), np.asarray(self.rate_bias_deg_s)])
            * DEG
        )
        out = np.empty((n_samples, 6))
        a = math.exp(-2.0 * math.pi * self.bandwidth_hz * sample_time_s)  # 0 for white noise
        for i, (stream, sigma) in enumerate(zip(streams, sigmas)):
            w = np.random.default_rng(stream).standard_normal(n_samples)
            if a > 0.0 and n_samples > 1:
                w[1:] *= math.sqrt(1.0 - a * a)
                w = lfilter(
                    [1.0], [1.0, -a], w
                )  # n_0 = w_0 (stationary), n_j = a n_(j-1) + sqrt(1 - a^2) w_j
            out[:, i] = sigma * w + biases[i]
        return out


class FlightComputer(Description):
    """The computer that runs the controller: sampling, state update, delay, sensors.

    * ``sample_time_s`` ``T_s`` (a whole multiple of the simulation step; 0: every step): at
      each sample ``t_j`` the controller reads the sensors once, computes the moment command
      once, and the command (and its surface allocation) is held until the next sample
      (zero-order hold).
    * ``update``: how the controller's own states advance. ``"continuous"``: integrated with
      the plant by the same RK4 step, reading the measurement at every RK stage (an ideal
      analogue controller; with a sensor model, the sample's sensor error is held over the
      sample and added to the stages' measurements). ``"discrete"``: once per sample by the
      forward-Euler rule ``xc_(j+1) = xc_j + T_s f(t_j, y_j, xc_j, u_j)``, with ``f`` the
      controller's derivative, ``y_j`` the sample's measurement and ``u_j`` its command;
      ``xc`` is constant between samples.
    * ``delay_s``: sensor-to-command latency: the computer reads the plant's measured states
      as they were ``delay_s`` earlier (linear interpolation between simulation steps when the
      delay is not a whole number of steps; the state at t = 0 before the start). The guidance
      commands are generated on board and not delayed.
    * ``noise``: :class:`SensorNoise` on the attitude and rate channels.
    * ``command_gain``, ``command_delay_s``, ``command_reference_Nm``: loop perturbations at the
      plant input, per axis, for margin studies: the vehicle receives
      ``u*_i + k_i (u_i(t - tau_i) - u*_i)`` instead of the moment command ``u_i(t)``
      (interpolated like ``delay_s``), allocated with the sample's measurement; ``u*`` is the
      command at the operating point, so that ``k_i`` scales the loop about it, not the trim.

    The defaults (every step, continuous, no delay, ideal sensors, no perturbation) are the
    workbench's idealised flight computer. At ``T_s`` = dt the discrete update differs from the
    continuous one by forward Euler's first-order error: on the paper runs at dt = 1 ms the
    attitude errors move by at most 0.0024 deg (PT-ADP; 0.0019 ESO-FT, 0.0016 ref [9],
    0.0014 LQR, 0 for the stateless PD), and the difference halves with the step.
    """

    sample_time_s: float = Field(
        0.0,
        ge=0.0,
        le=0.1,
        description="controller sample time T_s (0: every simulation step; "
        "10 Hz is the slowest attitude loop of this vehicle class; at most the run's duration) [s]",
    )
    update: Literal["continuous", "discrete"] = Field(
        "continuous", description="controller-state update"
    )
    delay_s: float = Field(
        0.0,
        ge=0.0,
        le=1.0,
        description="sensor-to-command delay (1 s is 40 periods of the actuator "
        "bandwidth; shorter than the run) [s]",
    )
    noise: SensorNoise = Field(
        default_factory=SensorNoise, description="sensor noise, bias and quantisation"
    )
    command_gain: entries(3, gt=0.0, le=100.0) = Field(
        (1.0, 1.0, 1.0),
        description="factor k_i on each axis's moment "
        "command (100: +40 dB, past any gain margin searched) [-]",
    )
    command_delay_s: entries(3, ge=0.0, le=1.0) = Field(
        (0.0, 0.0, 0.0),
        description="added delay tau_i of each axis's "
        "moment command (as delay_s; shorter than the run) [s]",
    )
    command_reference_Nm: entries(3, ge=-1e5, le=1e5) = Field(
        (0.0, 0.0, 0.0),
        description="moment command u*_i about "
        "which command_gain scales (within the largest surface "
        "capability, vehicle.surface_moment_max <= 1e5) [N m]",
    )

    @property
    def perturbed(self) -> bool:
        """A command gain or an added command delay is set."""
        return any(k != 1.0 for k in self.command_gain) or any(self.command_delay_s)

    def sample_steps(self, dt_s: float) -> int:
        """Simulation steps per sample (ConfigError when T_s is not a whole multiple of dt_s)."""
        if self.sample_time_s == 0.0:
            return 1
        steps = round(self.sample_time_s / dt_s)
        if steps < 1 or abs(self.sample_time_s / dt_s - steps) > WHOLE_STEP_TOLERANCE * max(
            steps, 1
        ):
            raise ConfigError(
                "scenario.flight_computer.sample_time_s",
                f"must be a whole multiple of dt_s = {dt_s:g} s (or 0: every step)",
                self.sample_time_s,
            )
        return steps

    def pack(self, dt_s: float) -> np.ndarray:
        """Flat flight-computer parameters (``FC_*``) for simulation step ``dt_s``.

        Delays are in steps.
        """
        fc = np.zeros(NFC)
        fc[FC_SAMPLE_STEPS] = self.sample_steps(dt_s)
        fc[FC_DISCRETE] = 1.0 if self.update == "discrete" else 0.0
        fc[FC_DELAY_STEPS] = _steps(self.delay_s, dt_s)
        fc[FC_SENSED] = 0.0 if (self.noise.ideal and self.delay_s == 0.0) else 1.0
        fc[FC_ATT_QUANTUM] = self.noise.attitude_quantum_deg * DEG
        fc[FC_RATE_QUANTUM] = self.noise.rate_quantum_deg_s * DEG
        fc[FC_PERTURBED] = 1.0 if self.perturbed else 0.0
        fc[FC_GAIN : FC_GAIN + 3] = self.command_gain
        fc[FC_CMD_DELAY_STEPS : FC_CMD_DELAY_STEPS + 3] = [
            _steps(d, dt_s) for d in self.command_delay_s
        ]
        fc[FC_CMD_REFERENCE : FC_CMD_REFERENCE + 3] = self.command_reference_Nm
        return fc


def _steps(delay_s: float, dt_s: float) -> float:
    """A delay in simulation steps.

    Snapped to a whole number within :data:`WHOLE_STEP_TOLERANCE`.
    """
    steps = delay_s / dt_s
    whole = round(steps)
    return float(whole) if abs(steps - whole) <= WHOLE_STEP_TOLERANCE * max(whole, 1) else steps


#: least nominal surface effectiveness factor at a commanded sweep: the allocation divides by it,
#: and below a tenth of its capability a surface no longer controls the vehicle
MIN_EFFECTIVENESS_FACTOR = 0.1


class Scenario(Description):
    """One simulated flight.

    The controllers are told ``vehicle`` (their nominal model); the plant is
    ``vehicle`` with ``mismatch`` applied.
    """

    name: str = Field("custom", description="label used in results and reports")
    duration_s: float = Field(20.0, gt=0.0, le=3600.0, description="simulated time [s]")
    dt_s: float = Field(
        1e-3,
        gt=0.0,
        le=0.01,
        description="RK4 step (actuator pole 157 rad/s needs dt << 10 ms) [s]",
    )
    vehicle: VehicleModel = Field(default_factory=VehicleModel, description="nominal vehicle model")
    mismatch: Mismatch = Field(
        default_factory=Mismatch.paper, description="plant-versus-nominal factors"
    )
    reference: Reference = Field(
        default_factory=Reference, description="commanded attitude and sweep"
    )
    initial_attitude_deg: entries(3, ge=-180.0, le=180.0) = Field(
        (0.0, 10.15, 0.0), description="Omega(0) [deg]"
    )
    initial_rates_deg_s: entries(3, ge=-1e4, le=1e4) = Field(
        (0.0, 0.0, 0.0), description="omega(0) [deg/s]"
    )
    initial_sweep_deg: float = Field(10.0, ge=0.0, le=60.0, description="delta_1(0) [deg]")
    guards: Guards = Field(
        default_factory=Guards, description="physical-limit guards (warn or stop)"
    )
    flight_computer: FlightComputer = Field(
        default_factory=FlightComputer,
        description="sampling, state update, "
        "delay and sensors of the computer that runs the controller",
    )

    @model_validator(mode="after")
    def _check(self):
        limit = self.vehicle.pitch_limit_deg
        if abs(self.initial_attitude_deg[1]) >= limit:
            raise ValueError(
                f"initial_attitude_deg: |pitch| must be < vehicle.pitch_limit_deg = {limit} deg "
                f"(got {self.initial_attitude_deg[1]})"
            )
        if abs(self.reference.attitude_deg[1]) + abs(self.reference.amplitude_deg[1]) >= limit:
            raise ValueError(
                f"reference: commanded |pitch| must stay < vehicle.pitch_limit_deg = {limit} deg"
            )
        if self.dt_s > self.duration_s:
            raise ValueError(f"dt_s: must be <= duration_s = {self.duration_s} s (got {self.dt_s})")
        fc = self.flight_computer
        if fc.sample_time_s > self.duration_s:
            raise ValueError(
                "flight_computer.sample_time_s: must be <= scenario.duration_s = "
                f"{self.duration_s:g} s (got {fc.sample_time_s:g})"
            )
        for name, delay in (("delay_s", fc.delay_s), ("command_delay_s", max(fc.command_delay_s))):
            if delay >= self.duration_s:
                raise ValueError(
                    f"flight_computer.{name}: must be < scenario.duration_s = "
                    f"{self.duration_s:g} s (got {delay:g})"
                )
        self._check_effectiveness()
        try:
            self.flight_computer.sample_steps(self.dt_s)
        except ConfigError as exc:
            raise ValueError(
                f"flight_computer: sample_time_s {exc.message} (got {exc.value!r})"
            ) from None
        try:
            _ = self.plant  # building the plant validates the mismatch
        except ConfigError as exc:
            raise ValueError(
                f"mismatch: gives an invalid plant (the vehicle with this mismatch): {exc}"
            ) from None
        return self

    def _check_effectiveness(self) -> None:
        """The nominal surface effectiveness ``1 + effectiveness_slope s`` must stay at least
        :data:`MIN_EFFECTIVENESS_FACTOR` at every commanded sweep: the allocation divides by it."""
        v, ref = self.vehicle, self.reference
        for sweep in (ref.sweep_start_deg, ref.sweep_end_deg):  # linear in the sweep: its ends
            factor = 1.0 + v.effectiveness_slope * (sweep - v.sweep0_deg) / v.sweep_unit_deg
            if factor < MIN_EFFECTIVENESS_FACTOR:
                raise ValueError(
                    "vehicle.effectiveness_slope: the effectiveness factor 1 + slope s must be >= "
                    f"{MIN_EFFECTIVENESS_FACTOR:g} at every commanded sweep "
                    f"(reference.sweep_start_deg to sweep_end_deg; {factor:.4g} at {sweep:g} deg; "
                    f"got {v.effectiveness_slope:g})"
                )

    @property
    def plant(self) -> VehicleModel:
        """The true vehicle: the nominal model with the mismatch applied."""
        return self.vehicle.with_mismatch(self.mismatch)

    @property
    def n_steps(self) -> int:
        return round(self.duration_s / self.dt_s)

    def initial_state(self) -> np.ndarray:
        """Plant state x(0): attitude, rates, sweep at rest, surfaces at rest."""
        x = np.zeros(L.NX)
        x[L.OM : L.OM + 3] = np.asarray(self.initial_attitude_deg) * DEG
        x[L.W : L.W + 3] = np.asarray(self.initial_rates_deg_s) * DEG
        x[L.D1] = self.initial_sweep_deg * DEG
        return x

    def replace(self, **fields) -> Scenario:
        """A validated copy with some (possibly nested, as dicts) fields changed.

        A bad value is a :class:`~safeio.errors.ConfigError` on ``scenario.<field>``.
        """
        data = self.model_dump()
        for key, value in fields.items():
            if isinstance(value, BaseModel):
                value = value.model_dump()
            if isinstance(value, dict) and isinstance(data.get(key), dict):
                value = {**data[key], **value}
            data[key] = value
        return self._validated(data, "scenario")


#: surface rate limit of the realistic actuator [deg/s]: electromechanical fin actuators of this
#: class (20-30 Hz small-signal bandwidth, +-20 deg) reach no-load rates of about 300-600 deg/s;
#: at 400 deg/s the 25 Hz, 0.7-damped actuator follows steps of up to 2 z2 R / w2 = 3.6 deg linearly
REALISTIC_SURFACE_RATE_LIMIT_DEG_S = 400.0


def realistic_flight_computer() -> FlightComputer:
    """A flight computer of this vehicle class, beside the paper's idealised one.

    * 500 Hz control rate (``T_s`` = 2 ms: 20 samples per period of the 25 Hz actuator
      bandwidth), discrete forward-Euler state update;
    * 4 ms sensor-to-command delay (one sample of computation plus 2 ms of sensor filtering and
      data bus);
    * inertial-unit errors of a tactical-grade unit: attitude noise 0.01 deg and bias
      (0.02, -0.02, 0.03) deg (alignment), quantum 0.001 deg; gyro noise 0.05 deg/s per sample
      (a density of 0.05 sqrt(2 T_s) = 3.2e-3 deg/s per sqrt(Hz)), band-limited at 100 Hz (the
      gyro's anti-alias filter), bias (0.003, -0.002, 0.002) deg/s (about 10 deg/h), quantum
      0.005 deg/s; seed 0.

    Returns
    -------
    FlightComputer
        The flight computer, validated.
    """
    return FlightComputer(
        sample_time_s=2e-3,
        update="discrete",
        delay_s=4e-3,
        noise=SensorNoise(
            seed=0,
            attitude_std_deg=0.01,
            rate_std_deg_s=0.05,
            bandwidth_hz=100.0,
            attitude_bias_deg=(0.02, -0.02, 0.03),
            rate_bias_deg_s=(0.003, -0.002, 0.002),
            attitude_quantum_deg=0.001,
            rate_quantum_deg_s=0.005,
        ),
    )


def with_realistic_flight_computer(scenario: Scenario) -> Scenario:
    """``scenario`` flown by :func:`realistic_flight_computer` with rate-limited surfaces
    (:data:`REALISTIC_SURFACE_RATE_LIMIT_DEG_S`).

    Parameters
    ----------
    scenario : Scenario
        Any scenario.

    Returns
    -------
    Scenario
        A copy named ``<name>_realistic``.
    """
    return scenario.replace(
        name=f"{scenario.name}_realistic",
        flight_computer=realistic_flight_computer(),
        vehicle={"surface_rate_limit_deg_s": REALISTIC_SURFACE_RATE_LIMIT_DEG_S},
    )


def paper() -> Scenario:
    """The paper scenario (:ref:`model-scenario`).

    20 s, command (5, 8.15, -4) deg, sweep 10 -> 20 deg over 0-10 s.

    Returns
    -------
    Scenario
        The scenario, validated.
    """
    return Scenario(name="paper")


def large_error() -> Scenario:
    """Large initial errors: command (30, 20.15, -30) deg from (0, 10.15, 0) deg, paper sweep.

    Returns
    -------
    Scenario
        The scenario, validated.
    """
    return Scenario(name="large_error", reference=Reference(attitude_deg=(30.0, 20.15, -30.0)))


def sinusoid() -> Scenario:
    """Sinusoidal tracking about the initial attitude (zero initial error), paper sweep.

    The pitch amplitude keeps alpha inside the fits' 0-12 deg validity.

    Returns
    -------
    Scenario
        The scenario, validated.
    """
    return Scenario(
        name="sinusoid",
        reference=Reference(
            attitude_deg=(0.0, 10.15, 0.0),
            amplitude_deg=(3.0, 1.5, 3.0),
            frequency_rad_s=(0.8, 1.0, 0.6),
        ),
    )


def reverse_sweep() -> Scenario:
    """The paper's commands with the sweep manoeuvre reversed (20 -> 10 deg).

    Returns
    -------
    Scenario
        The scenario, validated.
    """
    return Scenario(
        name="reverse_sweep",
        initial_sweep_deg=20.0,
        reference=Reference(sweep_start_deg=20.0, sweep_end_deg=10.0),
    )


def paper_realistic() -> Scenario:
    """The paper scenario flown by a realistic flight computer with rate-limited surfaces
    (:func:`with_realistic_flight_computer`).

    Returns
    -------
    Scenario
        The scenario, validated.
    """
    return with_realistic_flight_computer(paper())


SCENARIOS = {
    "paper": paper,
    "large_error": large_error,
    "sinusoid": sinusoid,
    "reverse_sweep": reverse_sweep,
    "paper_realistic": paper_realistic,
}


def build_scenario(base: str | Scenario = "paper", **fields) -> Scenario:
    """A named scenario (or a Scenario) with validated changes.

    Parameters
    ----------
    base : str or Scenario
        One of :data:`nonlinear.scenario.SCENARIOS` or a Scenario.
    **fields
        Scenario fields; nested models as dicts (``reference={"attitude_deg": ...}``).

    Returns
    -------
    Scenario
        A new scenario; ``base`` is not changed.
    """
    if isinstance(base, str):
        if base not in SCENARIOS:
            raise unknown_name("scenario", base, SCENARIOS)
        base = SCENARIOS[base]()
    elif not isinstance(base, Scenario):
        raise ConfigError(
            "scenario", f"must be a scenario name ({', '.join(SCENARIOS)}) or a Scenario", base
        )
    return base.replace(**fields)
