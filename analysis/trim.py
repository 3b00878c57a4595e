"""Can the vehicle hold a commanded attitude? Trim feasibility within the surface limits.

A constant attitude command is held at rest (omega = 0) only if the surfaces can cancel the
airframe moment M_b and the wing-gravity moment M_SG there::

    g_i(sigma) delta_i + M_b,i(Omega, sigma) + M_SG,i(Omega, sigma) = 0,   |delta_i| <= delta_max

on the plant the scenario flies (its mismatch included), at every sweep the command is held
through. :func:`trim_check` gives the deflection each axis needs, against the limit, with the
moments behind it; :func:`require_trimmable` turns an infeasible command into a
:class:`~safeio.errors.ConfigError` that names the surface limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nonlinear import layout as L
from nonlinear.aero import ALPHA_VALID_DEG
from nonlinear.plant import aero_angles, airframe_moment, gravity_moment, surface_gain
from nonlinear.vehicle import DEG
from safeio.errors import ConfigError

_SURFACES = ("aileron", "elevator", "rudder")


@dataclass(frozen=True)
class TrimCheck:
    """The trim of one attitude, worst over the sweeps checked.

    Attributes
    ----------
    attitude_deg : tuple of 3 float
        The attitude [deg].
    sweeps_deg : tuple of float
        Sweeps checked [deg].
    deflection_deg : tuple of 3 float
        Trim deflection per surface (aileron, elevator, rudder) at the sweep where it is largest
        [deg].
    limit_deg : float
        Deflection limit [deg].
    airframe_moment_Nm : tuple of 3 float
        |M_b + M_SG| the surfaces must cancel, at the same sweeps [N m].
    authority_Nm : tuple of 3 float
        Surface moment at the limit, smallest over the sweeps [N m].
    alpha_deg : float
        Angle of attack at the attitude [deg].
    shortfall_Nm : tuple of 3 float
        Per surface, the moment to cancel beyond what the surface gives at its limit, largest
        over the sweeps [N m]: 0 for a surface that trims within its limit.
    """

    attitude_deg: tuple[float, float, float]
    sweeps_deg: tuple[float, ...]
    deflection_deg: tuple[float, float, float]
    limit_deg: float
    airframe_moment_Nm: tuple[float, float, float]
    authority_Nm: tuple[float, float, float]
    alpha_deg: float
    shortfall_Nm: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def feasible(self) -> bool:
        """Every trim deflection within the limit."""
        return all(abs(d) <= self.limit_deg for d in self.deflection_deg)

    @property
    def alpha_in_fits(self) -> bool:
        """The attitude's angle of attack inside the aerodynamic fits' validity range."""
        return ALPHA_VALID_DEG[0] <= self.alpha_deg <= ALPHA_VALID_DEG[1]

    def message(self) -> str:
        """One sentence: feasible, or which surface would need how much against the limit."""
        att = ", ".join(f"{a:g}" for a in self.attitude_deg)
        if self.feasible:
            worst = int(np.argmax(np.abs(self.deflection_deg)))
            return (
                f"trimmable: ({att}) deg needs at most {self.deflection_deg[worst]:.3g} deg of "
                f"{_SURFACES[worst]} within the +-{self.limit_deg:g} deg surface limit"
            )
        parts = [
            f"{self.deflection_deg[i]:.4g} deg of {_SURFACES[i]} (moment "
            f"{self.airframe_moment_Nm[i]:.4g} N m against {self.authority_Nm[i]:.4g} N m of "
            "surface authority)"
            for i in range(3)
            if abs(self.deflection_deg[i]) > self.limit_deg
        ]
        return (
            f"not trimmable: holding ({att}) deg needs "
            + "; ".join(parts)
            + f", beyond the +-{self.limit_deg:g} deg surface limit"
        )

    def as_dict(self) -> dict:
        return {
            "attitude_deg": list(self.attitude_deg),
            "sweeps_deg": list(self.sweeps_deg),
            "deflection_deg": list(self.deflection_deg),
            "limit_deg": self.limit_deg,
            "airframe_moment_Nm": list(self.airframe_moment_Nm),
            "authority_Nm": list(self.authority_Nm),
            "alpha_deg": self.alpha_deg,
            "alpha_in_fits": self.alpha_in_fits,
            "shortfall_Nm": list(self.shortfall_Nm),
            "feasible": self.feasible,
            "message": self.message(),
        }


def trim_check(plant, attitude_deg, sweeps_deg) -> TrimCheck:
    """Trim deflections of ``attitude_deg`` on ``plant`` (a VehicleModel) at each sweep.

    Parameters
    ----------
    plant : VehicleModel
        The vehicle flown (mismatch applied).
    attitude_deg : sequence of 3 float
        Held attitude (roll, pitch, yaw) [deg].
    sweeps_deg : sequence of float
        Sweeps the attitude is held through [deg].

    Returns
    -------
    TrimCheck
        The trim deflections [deg] at each sweep and whether they fit the surface limit.
    """
    att = np.asarray(attitude_deg, dtype=float).reshape(-1)
    sweeps = np.atleast_1d(np.asarray(sweeps_deg, dtype=float))
    if att.shape != (3,) or not np.all(np.isfinite(att)):
        raise ConfigError("attitude_deg", "must be 3 finite angles [deg]", attitude_deg)
    if sweeps.size == 0 or not np.all(np.isfinite(sweeps)):
        raise ConfigError("sweeps_deg", "needs at least one finite sweep [deg]", sweeps_deg)
    p = plant.pack()
    Om = att * DEG
    deflection, moment, authority = np.zeros(3), np.zeros(3), np.full(3, np.inf)
    shortfall = np.zeros(3)
    limit = float(p[L.P_D2MAX])
    for sweep in sweeps * DEG:
        to_cancel = airframe_moment(Om, np.zeros(3), sweep, p) + p[L.P_ON_GRAV] * gravity_moment(
            Om, sweep, p
        )
        gain = surface_gain(sweep, p)
        needed = -to_cancel / gain
        larger = np.abs(needed) > np.abs(deflection)
        deflection[larger], moment[larger] = needed[larger], np.abs(to_cancel[larger])
        authority = np.minimum(authority, np.abs(gain) * limit)
        shortfall = np.maximum(shortfall, np.abs(to_cancel) - np.abs(gain) * limit)
    alpha = float(aero_angles(Om, p)[0]) / DEG
    return TrimCheck(
        tuple(float(a) for a in att),
        tuple(float(s) for s in sweeps),
        tuple(float(d / DEG) for d in deflection),
        limit / DEG,
        tuple(float(m) for m in moment),
        tuple(float(a) for a in authority),
        alpha,
        tuple(float(m) for m in shortfall),
    )


def command_sweeps(scenario) -> tuple[float, ...]:
    """The sweeps a scenario holds its command through [deg].

    The start, middle and end of the manoeuvre.

    Parameters
    ----------
    scenario : Scenario
        A scenario.

    Returns
    -------
    tuple of float
        Start, middle and end sweeps [deg].
    """
    ref = scenario.reference
    return tuple(float(s) for s in np.linspace(ref.sweep_start_deg, ref.sweep_end_deg, 3))


def scenario_trim(scenario) -> TrimCheck:
    """:func:`trim_check` of a scenario's constant command on its plant through its sweep.

    Parameters
    ----------
    scenario : Scenario
        A scenario.

    Returns
    -------
    TrimCheck
        The trim deflections and whether they fit.
    """
    return trim_check(scenario.plant, scenario.reference.attitude_deg, command_sweeps(scenario))


def require_trimmable(scenario) -> TrimCheck:
    """The scenario's :func:`scenario_trim`, or a ConfigError naming the surface limit.

    Parameters
    ----------
    scenario : Scenario
        A scenario.

    Returns
    -------
    TrimCheck
        The trim deflections, all within the limit.

    Raises
    ------
    ConfigError
        On ``reference.attitude_deg`` when the command cannot be trimmed within the surface limit.
    """
    check = scenario_trim(scenario)
    if not check.feasible:
        raise ConfigError(
            "reference.attitude_deg", check.message(), scenario.reference.attitude_deg
        )
    return check
