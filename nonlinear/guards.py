"""The physical-limit guards of a scenario: their settings, packed array, log and messages.

:class:`Guards` is the ``guards`` table of a :class:`~nonlinear.scenario.Scenario`; the simulator
checks the packed limits (``G_*``) on the plant state at every step and logs each guard's first
and worst crossing (``GL_*``), which :func:`guard_report` and :func:`guard_message` state.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from nonlinear import aero
from nonlinear._offsets import (
    G_ALPHA,
    G_ATTITUDE,
    G_ATTITUDE_MAX,
    G_RATES,
    G_RATES_MAX,
    GL_FIRST_STEP,
    GL_FIRST_VALUE,
    GL_STEPS,
    GL_WORST_VALUE,
    NG,
)
from nonlinear.vehicle import DEG
from safeio.description import Description

#: what a guard does when its limit is crossed
GuardAction = Literal["off", "warn", "stop"]
GUARD_ACTIONS = {"off": 0.0, "warn": 1.0, "stop": 2.0}


class Guards(Description):
    """Physical-limit guards, checked on the plant state at every step.

    Each guard's action is ``"off"``, ``"warn"`` (the run goes on; the
    simulator issues a :class:`~safeio.errors.GuardWarning` and records the
    first crossing and the worst value in ``result.meta["guards"]``) or
    ``"stop"`` (a :class:`~safeio.errors.DivergenceError` at the first
    crossing). The gimbal-lock stop at ``vehicle.pitch_limit_deg`` is separate
    and always on.
    """

    alpha: GuardAction = Field(
        "warn",
        description="angle of attack outside the validity range of the "
        f"aerodynamic fits, {aero.ALPHA_VALID_DEG} deg",
    )
    rates: GuardAction = Field(
        "off", description="a body rate |p|, |q| or |r| above rates_limit_deg_s"
    )
    rates_limit_deg_s: float = Field(200.0, gt=0.0, le=1e4, description="body-rate limit [deg/s]")
    attitude: GuardAction = Field(
        "off", description="an attitude angle |gamma|, |phi| or |psi| above attitude_limit_deg"
    )
    attitude_limit_deg: float = Field(90.0, gt=0.0, le=180.0, description="attitude limit [deg]")

    def pack(self) -> np.ndarray:
        """Flat guard parameters (``G_*``).

        Action codes 0 off, 1 warn, 2 stop; limits in rad, rad/s.
        """
        g = np.zeros(NG)
        g[G_ALPHA], g[G_RATES], g[G_ATTITUDE] = (
            GUARD_ACTIONS[a] for a in (self.alpha, self.rates, self.attitude)
        )
        g[G_RATES_MAX], g[G_ATTITUDE_MAX] = (
            self.rates_limit_deg_s * DEG,
            self.attitude_limit_deg * DEG,
        )
        return g


#: the guards, in the order of the rows of the guard log
GUARD_NAMES = ("alpha", "rates", "attitude")


#: unit and scale (from the compiled log's rad or rad/s) of each guard's values
GUARD_UNITS = {
    "alpha": ("deg", 1.0 / DEG),
    "rates": ("deg/s", 1.0 / DEG),
    "attitude": ("deg", 1.0 / DEG),
}


def guard_report(scenario, guard_log) -> dict:
    """The guard crossings of a run, for every guard that was crossed.

    Parameters
    ----------
    scenario : Scenario
        The scenario that was run (its step and guard limits).
    guard_log : numpy.ndarray
        The simulator's guard log, one row per guard of :data:`GUARD_NAMES`.

    Returns
    -------
    dict
        ``{guard: {first_time_s, first_value, worst_value, unit, duration_s, limit}}`` [s, deg,
        deg/s].
    """
    out = {}
    for row, name in enumerate(GUARD_NAMES):
        steps = guard_log[row, GL_STEPS]
        if steps == 0.0:
            continue
        unit, scale = GUARD_UNITS[name]
        out[name] = {
            "first_time_s": float(guard_log[row, GL_FIRST_STEP] * scenario.dt_s),
            "first_value": float(guard_log[row, GL_FIRST_VALUE] * scale),
            "worst_value": float(guard_log[row, GL_WORST_VALUE] * scale),
            "unit": unit,
            "duration_s": float(steps * scenario.dt_s),
            "limit": guard_limit(scenario, name),
        }
    return out


def guard_limit(scenario, name: str) -> str:
    """What crossing guard ``name`` means, as the end of a sentence.

    Parameters
    ----------
    scenario : Scenario
        The scenario whose limits apply.
    name : {"alpha", "rates", "attitude"}
        The guard.

    Returns
    -------
    str
        For example ``"exceeded scenario.guards.rates_limit_deg_s = 500 deg/s"``.
    """
    guards = scenario.guards
    if name == "alpha":
        lo, hi = aero.ALPHA_VALID_DEG
        return f"left the aerodynamic fits' validity range [{lo:g}, {hi:g}] deg"
    if name == "rates":
        return f"exceeded scenario.guards.rates_limit_deg_s = {guards.rates_limit_deg_s:g} deg/s"
    return f"exceeded scenario.guards.attitude_limit_deg = {guards.attitude_limit_deg:g} deg"


_GUARD_SUBJECTS = {"alpha": "alpha", "rates": "a body rate", "attitude": "an attitude angle"}


def guard_message(scenario, name: str, info: dict) -> str:
    """The one-line warning of a guard crossed in a run.

    Parameters
    ----------
    scenario, name
        As for :func:`guard_limit`.
    info : dict
        The guard's entry of :func:`guard_report`.

    Returns
    -------
    str
        When, by how much and for how long the limit was crossed, and how to silence or stop it.
    """
    u = info["unit"]
    return (
        f"{_GUARD_SUBJECTS[name]} {guard_limit(scenario, name)} at t = "
        f"{info['first_time_s']:.4f} s ({info['first_value']:.6g} {u}; worst "
        f"{info['worst_value']:.6g} {u}; outside for {info['duration_s']:.4g} s in all); "
        f"scenario.guards.{name} = 'warn' ('off' silences it, 'stop' stops the run)"
    )
