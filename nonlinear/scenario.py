"""A scenario: nominal vehicle, plant mismatch, commands, initial state, integration settings.

Scenarios are validated configuration (:mod:`workbench.config` reads them from
TOML); the named ones of MODEL.md are in :data:`SCENARIOS`. Other studies
(sinusoidal tracking, large initial errors, reverse sweep, Monte Carlo) are
configurations of the same simulator, not new code paths.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import BaseModel, Field, model_validator

from nonlinear import aero, layout as L
from safeio.description import Description
from nonlinear.reference import Reference
from nonlinear.vehicle import DEG, Mismatch, VehicleModel
from safeio.errors import ConfigError, unknown_name

#: what a guard does when its limit is crossed
GuardAction = Literal["off", "warn", "stop"]
GUARD_ACTIONS = {"off": 0.0, "warn": 1.0, "stop": 2.0}
#: indices of the packed guard array read by the simulator
G_ALPHA, G_RATES, G_RATES_MAX, G_ATTITUDE, G_ATTITUDE_MAX = 0, 1, 2, 3, 4
NG = 5


class Guards(Description):
    """Physical-limit guards, checked on the plant state at every step.

    Each guard's action is ``"off"``, ``"warn"`` (the run goes on; the
    simulator issues a :class:`~safeio.errors.GuardWarning` and records the
    first crossing and the worst value in ``result.meta["guards"]``) or
    ``"stop"`` (a :class:`~safeio.errors.DivergenceError` at the first
    crossing). The gimbal-lock stop at ``vehicle.pitch_limit_deg`` is separate
    and always on.
    """

    alpha: GuardAction = Field("warn", description="angle of attack outside the validity range of the "
                               f"aerodynamic fits, {aero.ALPHA_VALID_DEG} deg")
    rates: GuardAction = Field("off", description="a body rate |p|, |q| or |r| above rates_limit_deg_s")
    rates_limit_deg_s: float = Field(200.0, gt=0.0, le=1e4, description="body-rate limit [deg/s]")
    attitude: GuardAction = Field("off", description="an attitude angle |gamma|, |phi| or |psi| above attitude_limit_deg")
    attitude_limit_deg: float = Field(90.0, gt=0.0, le=180.0, description="attitude limit [deg]")

    def pack(self) -> np.ndarray:
        """Flat guard parameters (``G_*``): action codes 0 off, 1 warn, 2 stop; limits in rad, rad/s."""
        g = np.zeros(NG)
        g[G_ALPHA], g[G_RATES], g[G_ATTITUDE] = (GUARD_ACTIONS[a] for a in (self.alpha, self.rates, self.attitude))
        g[G_RATES_MAX], g[G_ATTITUDE_MAX] = self.rates_limit_deg_s * DEG, self.attitude_limit_deg * DEG
        return g


class Scenario(Description):
    """One simulated flight.

    The controllers are told ``vehicle`` (their nominal model); the plant is
    ``vehicle`` with ``mismatch`` applied.
    """

    name: str = Field("custom", description="label used in results and reports")
    duration_s: float = Field(20.0, gt=0.0, le=3600.0, description="simulated time [s]")
    dt_s: float = Field(1e-3, gt=0.0, le=0.01, description="RK4 step [s] (actuator pole 157 rad/s needs dt << 10 ms)")
    vehicle: VehicleModel = Field(default_factory=VehicleModel, description="nominal vehicle model")
    mismatch: Mismatch = Field(default_factory=Mismatch.paper, description="plant-versus-nominal factors")
    reference: Reference = Field(default_factory=Reference)
    initial_attitude_deg: tuple[float, float, float] = Field((0.0, 10.15, 0.0), description="Omega(0) [deg]")
    initial_rates_deg_s: tuple[float, float, float] = Field((0.0, 0.0, 0.0), description="omega(0) [deg/s]")
    initial_sweep_deg: float = Field(10.0, ge=0.0, le=60.0, description="delta_1(0) [deg]")
    guards: Guards = Field(default_factory=Guards, description="physical-limit guards (warn or stop)")

    @model_validator(mode="after")
    def _check(self):
        limit = self.vehicle.pitch_limit_deg
        if abs(self.initial_attitude_deg[1]) >= limit:
            raise ValueError(f"initial_attitude_deg: |pitch| must be < vehicle.pitch_limit_deg = {limit} deg "
                             f"(got {self.initial_attitude_deg[1]})")
        if abs(self.reference.attitude_deg[1]) + abs(self.reference.amplitude_deg[1]) >= limit:
            raise ValueError(f"reference: commanded |pitch| must stay < vehicle.pitch_limit_deg = {limit} deg")
        if self.dt_s > self.duration_s:
            raise ValueError(f"dt_s: must be <= duration_s = {self.duration_s} s (got {self.dt_s})")
        try:
            self.plant
        except ConfigError as exc:
            raise ValueError(f"mismatch: gives an invalid plant (the vehicle with this mismatch): {exc}") from None
        return self

    @property
    def plant(self) -> VehicleModel:
        """The true vehicle: the nominal model with the mismatch applied."""
        return self.vehicle.with_mismatch(self.mismatch)

    @property
    def n_steps(self) -> int:
        return int(round(self.duration_s / self.dt_s))

    def initial_state(self) -> np.ndarray:
        """Plant state x(0): attitude, rates, sweep at rest, surfaces at rest."""
        x = np.zeros(L.NX)
        x[L.OM:L.OM + 3] = np.asarray(self.initial_attitude_deg) * DEG
        x[L.W:L.W + 3] = np.asarray(self.initial_rates_deg_s) * DEG
        x[L.D1] = self.initial_sweep_deg * DEG
        return x

    def replace(self, **fields) -> "Scenario":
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


def paper() -> Scenario:
    """MODEL.md's paper scenario: 20 s, command (5, 8.15, -4) deg, sweep 10 -> 20 deg over 0-10 s."""
    return Scenario(name="paper")


def large_error() -> Scenario:
    """Large initial errors: command (30, 20.15, -30) deg from (0, 10.15, 0) deg, paper sweep."""
    return Scenario(name="large_error", reference=Reference(attitude_deg=(30.0, 20.15, -30.0)))


def sinusoid() -> Scenario:
    """Sinusoidal tracking about the initial attitude (zero initial error), paper sweep.

    The pitch amplitude keeps alpha inside the fits' 0-12 deg validity."""
    return Scenario(name="sinusoid", reference=Reference(
        attitude_deg=(0.0, 10.15, 0.0), amplitude_deg=(3.0, 1.5, 3.0),
        frequency_rad_s=(0.8, 1.0, 0.6)))


def reverse_sweep() -> Scenario:
    """The paper's commands with the sweep manoeuvre reversed (20 -> 10 deg)."""
    return Scenario(name="reverse_sweep", initial_sweep_deg=20.0,
                    reference=Reference(sweep_start_deg=20.0, sweep_end_deg=10.0))


SCENARIOS = {"paper": paper, "large_error": large_error, "sinusoid": sinusoid,
             "reverse_sweep": reverse_sweep}


def build_scenario(base: str | Scenario = "paper", **fields) -> Scenario:
    """A named scenario (or a Scenario) with validated changes.

    Parameters
    ----------
    base : str or Scenario
        One of :data:`nonlinear.scenario.SCENARIOS` or a Scenario.
    **fields
        Scenario fields; nested models as dicts (``reference={"attitude_deg": ...}``).
    """
    if isinstance(base, str):
        if base not in SCENARIOS:
            raise unknown_name("scenario", base, SCENARIOS)
        base = SCENARIOS[base]()
    elif not isinstance(base, Scenario):
        raise ConfigError("scenario", f"must be a scenario name ({', '.join(SCENARIOS)}) or a Scenario", base)
    return base.replace(**fields)
