"""The scheduled linear controllers: ``lpv_ref9`` (ref [9], LMIs) and ``lqr`` (gain-scheduled LQR).

Both fly the same law, scheduled on the *measured* sweep ``sigma = y[Y_D1]``::

    e1 = Omega - Omega_c,   e2 = R(Omega) omega - dOmega_c,   xi' = e1 (controller state)
    u  = u_trim(sigma) + K(sigma) [e1; e2; xi]

with ``K(sigma)`` the regional gains blended in the overlap bands and
``u_trim`` the trim moment table (:mod:`lpv.controllers.schedule`, compiled, read inside
the compiled output). The parameters cross into compiled code as the design's
:class:`~lpv.controllers.schedule.ScheduleTable` (``pack()``). The surface command follows
from ``u`` by the nominal ``g^-1`` in the simulator, as for every controller. The gains are designed
once, at construction, on the controller's nominal model, and kept in the
persistent design cache (:mod:`lpv.cache`; ``cache=False`` for a fresh solve):
``self.cache_info`` says whether this construction was served from it.

The keyword parameters are declared in ``LpvRef9.Params`` and ``Lqr.Params``; both share the
region layout of :class:`LayoutParams`.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field, field_validator

from lpv.analysis.verify import verify_design, verify_schedule
from lpv.cache import cached_build
from lpv.controllers.schedule import (
    ScheduleTable,
    design_state_terms,
    scheduled_feedback_terms,
    scheduled_gain,
    scheduled_trim_terms,
)
from lpv.linearize import Weights
from lpv.synthesis.lmi import LmiSpec
from lpv.synthesis.lqr import LqrSpec, design_lqr
from lpv.synthesis.regional import AttitudeDeg, RegionalSpec, design_regional
from nonlinear import layout as L
from nonlinear._jit import jit
from nonlinear._offsets import LPV_S_SIGMA as S_SIGMA
from nonlinear._offsets import LPV_S_UFB as S_UFB
from nonlinear._offsets import LPV_S_UFF as S_UFF
from nonlinear.controllers.base import Controller, Parameters, TuningKnob, same_as
from nonlinear.packed_arrays import LPV_SIGNALS as SIGNALS
from nonlinear.packed_arrays import LPV_STATES as STATES
from nonlinear.reference import check_sweep_deg
from nonlinear.vehicle import DEG
from safeio.errors import ConfigError

__all__ = ["LayoutParams", "LpvRef9", "Lqr", "ScheduledGainLaw"]


@jit
def _command(y, xc, pc, sig):
    sigma = y[L.Y_D1]
    v = design_state_terms(y, xc)
    ff0, ff1, ff2 = scheduled_trim_terms(sigma, pc)
    fb0, fb1, fb2 = scheduled_feedback_terms(sigma, pc, v)
    sig[S_SIGMA] = sigma
    sig[S_UFF], sig[S_UFF + 1], sig[S_UFF + 2] = ff0, ff1, ff2
    sig[S_UFB], sig[S_UFB + 1], sig[S_UFB + 2] = fb0, fb1, fb2
    u = np.empty(3)
    u[0], u[1], u[2] = ff0 + fb0, ff1 + fb1, ff2 + fb2
    return u


@jit
def _output(t, y, xc, pc, pn, sig):
    return _command(y, xc, pc, sig)


@jit
def _integrand(y):
    """xi' = e1 = Omega - Omega_c [rad]."""
    dxi = np.empty(3)
    for i in range(3):
        dxi[i] = y[L.Y_OM + i] - y[L.Y_OMC + i]
    return dxi


@jit
def _derivative(t, y, xc, u, pc, pn):
    return _integrand(y)


@jit
def _output_and_derivative(t, y, xc, pc, pn, sig):
    return _command(y, xc, pc, sig), _integrand(y)


class LayoutParams(Parameters):
    """The region layout and construction switches that both scheduled controllers take."""

    n_regions: int = same_as(RegionalSpec, "n_regions")
    sweep_range_deg: tuple[float, float] = same_as(RegionalSpec, "sweep_range_deg")
    overlap_deg: float = same_as(RegionalSpec, "overlap_deg")
    attitude_deg: AttitudeDeg = same_as(RegionalSpec, "attitude_deg")
    points_per_region: int = same_as(RegionalSpec, "points_per_region")
    verify: bool = Field(
        True,
        exclude=True,
        description="verify the design on a fine grid at construction (self.verification)",
    )
    cache: bool = Field(
        True,
        exclude=True,
        description="read and write the persistent design cache; False designs afresh",
    )


class ScheduledGainLaw(Controller):
    """The linear capability of a controller that flies ``u = u_trim(sigma) + K(sigma) v`` from a
    :class:`lpv.controllers.schedule.ScheduleTable`: at a frozen sweep it is the static gain
    ``K(sigma)`` of the table it packs.

    A subclass sets ``self._sweep_range_deg`` (its design range [deg]) and
    ``self._attitude_deg`` (the operating attitude of its design [deg]) at construction.

    Parameters
    ----------
    nominal : nonlinear.vehicle.VehicleModel
        The controller's own model of the vehicle.
    **params
        Keyword parameters declared by ``Params`` (:func:`hmv.registry.parameter_table`).
    """

    linear = True
    _sweep_range_deg: tuple[float, float] = (0.0, 0.0)
    _attitude_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def frozen_controller(
        self, sweep_deg: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(A_k, B_k, C_k, D_k)`` at a frozen sweep: no states, ``D_k = K(sigma)`` (3 x 9).

        Parameters
        ----------
        sweep_deg : float
            Frozen sweep [deg].

        Returns
        -------
        A_k, B_k, C_k, D_k : numpy.ndarray
            Empty ``A_k``, ``B_k``, ``C_k``; the scheduled gain [N m per rad, rad/s, rad s].
        """
        K = scheduled_gain(check_sweep_deg(sweep_deg) * DEG, self.pack())
        return np.zeros((0, 0)), np.zeros((0, K.shape[1])), np.zeros((K.shape[0], 0)), K

    def scheduled_range_deg(self) -> tuple[float, float]:
        """The design range [deg]."""
        return tuple(float(v) for v in self._sweep_range_deg)

    def loop_attitude_deg(self) -> tuple[float, float, float]:
        """The operating attitude of the design [deg]."""
        return tuple(float(v) for v in self._attitude_deg)


class _Scheduled(ScheduledGainLaw):
    """Shared description of the scheduled state-feedback controllers."""

    state_names, state_units = STATES.names, STATES.units
    signal_names, signal_units = SIGNALS.names, SIGNALS.units
    output = staticmethod(_output)
    derivative = staticmethod(_derivative)
    output_and_derivative = staticmethod(_output_and_derivative)

    def pack(self) -> ScheduleTable:
        """The design's schedule, as the compiled law reads it."""
        return self._table

    def check_scenario(self, scenario) -> None:
        """Reject a scenario whose sweep leaves the design range (the gains would be extrapolated).

        Called by :func:`nonlinear.simulator.simulate` before the run.
        """
        lo, hi = self._sweep_range_deg
        checks = (
            ("scenario.initial_sweep_deg", scenario.initial_sweep_deg),
            ("scenario.reference.sweep_start_deg", scenario.reference.sweep_start_deg),
            ("scenario.reference.sweep_end_deg", scenario.reference.sweep_end_deg),
        )
        for field, value in checks:
            if not lo <= value <= hi:
                raise ConfigError(
                    field,
                    f"must lie in the {self.name} design range [{lo:g}, {hi:g}] deg "
                    f"(set {self.name}.sweep_range_deg to fly beyond it)",
                    value,
                )


def _layout(name: str, p: LayoutParams, **extra) -> RegionalSpec:
    """The regional specification of parameters ``p``; its errors named ``<name>.<field>``."""
    try:
        return RegionalSpec(
            sweep_range_deg=p.sweep_range_deg,
            n_regions=p.n_regions,
            overlap_deg=p.overlap_deg,
            points_per_region=p.points_per_region,
            attitude_deg=p.attitude_deg,
            **extra,
        )
    except ConfigError as err:
        raise ConfigError(
            err.field.replace("lpv.", f"{name}."), str(err).split(": ", 1)[1]
        ) from None


class LpvRef9(_Scheduled):
    """Ref [9]: regional LPV state feedback by LMIs, switched (with blending) by the measured sweep.

    The printed parameters are gamma, decay, epsilon, n_regions and the sweep range
    (:ref:`baselines-ref9`); the overlap bands and the weights are ours.

    Parameters
    ----------
    nominal : nonlinear.vehicle.VehicleModel
        The controller's own model of the vehicle (the design is made on it).
    **params
        Keyword parameters declared by ``Params`` (:func:`hmv.registry.parameter_table`).
    """

    name = "lpv_ref9"
    tuning = TuningKnob(
        "W_e",
        "N m/rad",
        1.0e3,
        1.0e5,
        True,
        (("W_e", 1.0, 1.0),),
        "W_e below 1e3 is a limit: at 500 the printed gamma, lambda and regions give "
        "no certified design (Clarabel optimal_inaccurate in region 1, twice)",
    )

    class Params(LayoutParams):
        gamma: float | None = same_as(LmiSpec, "gamma")
        decay: float = same_as(LmiSpec, "decay")
        epsilon: float = same_as(LmiSpec, "epsilon")
        pole_disk: float | None = same_as(LmiSpec, "pole_disk")
        strict: bool = same_as(RegionalSpec, "strict")
        gain_bound: float | None = same_as(LmiSpec, "gain_bound")
        W_e: tuple[float, float, float] = same_as(Weights, "W_e")  # entries > 0: checked by Weights
        W_u: tuple[float, float, float] = same_as(Weights, "W_u")

        @field_validator("W_e", "W_u", mode="before")
        @classmethod
        def _one_number_for_all_axes(cls, value):
            return (
                (value,) * 3
                if isinstance(value, (int, float)) and not isinstance(value, bool)
                else value
            )

    def __init__(self, nominal, **params):
        super().__init__(nominal, **params)
        p = self.params
        try:
            lmi = LmiSpec(
                decay=p.decay,
                gamma=p.gamma,
                epsilon=p.epsilon,
                pole_disk=p.pole_disk,
                gain_bound=p.gain_bound,
            )
            weights = Weights(W_e=p.W_e, W_u=p.W_u)
        except ConfigError as err:
            raise ConfigError(
                err.field.replace("lmi.", "lpv_ref9.").replace("weights.", "lpv_ref9."),
                str(err).split(": ", 1)[1],
            ) from None
        spec = _layout("lpv_ref9", p, lmi=lmi, weights=weights, strict=p.strict)
        self.spec = spec
        self._sweep_range_deg, self._attitude_deg = spec.sweep_range_deg, spec.attitude_deg

        def check(design):
            return verify_design(nominal, design) if design.certified else None

        built = cached_build(
            "regional",
            nominal,
            spec,
            design=lambda: design_regional(nominal, spec),
            verify=check if p.verify else None,
            recheck=check,
            keep=lambda d: d.certified,
            cache=p.cache,
        )
        self.design, self.verification, self.cache_info = (
            built.design,
            built.verification,
            built.info,
        )
        if not self.design.certified:
            reasons = "; ".join(r.synthesis.message for r in self.design.regions if not r.certified)
            raise ConfigError("lpv_ref9", f"the LMI design is not certified: {reasons}")
        self._table = self.design.schedule_table()


class Lqr(_Scheduled):
    """Gain-scheduled LQR (python-control ``lqr``) on the ref [9] linearisations and switching.

    The weights follow Bryson's rule from the maxima below; the region layout is that of
    ``lpv_ref9``.

    Parameters
    ----------
    nominal : nonlinear.vehicle.VehicleModel
        The controller's own model of the vehicle (the design is made on it).
    **params
        Keyword parameters declared by ``Params`` (:func:`hmv.registry.parameter_table`).
    """

    name = "lqr"
    tuning = TuningKnob(
        "Q scale",
        "-",
        0.01,
        1.0e4,
        True,
        (("e1_max_deg", 5.0, -0.5), ("e2_max_deg_s", 10.0, -0.5), ("xi_max_deg_s", 5.0, -0.5)),
    )

    class Params(LayoutParams):
        e1_max_deg: float = same_as(LqrSpec, "e1_max_deg")
        e2_max_deg_s: float = same_as(LqrSpec, "e2_max_deg_s")
        xi_max_deg_s: float = same_as(LqrSpec, "xi_max_deg_s")
        u_max: float = same_as(LqrSpec, "u_max")

    def __init__(self, nominal, **params):
        super().__init__(nominal, **params)
        p = self.params
        layout = _layout("lqr", p)
        spec = self.spec = LqrSpec(
            e1_max_deg=p.e1_max_deg,
            e2_max_deg_s=p.e2_max_deg_s,
            xi_max_deg_s=p.xi_max_deg_s,
            u_max=p.u_max,
            layout=layout,
        )
        self._sweep_range_deg, self._attitude_deg = layout.sweep_range_deg, layout.attitude_deg

        def check(design):
            return verify_schedule(
                nominal,
                design.schedule_table(),
                layout.sweep_range_deg,
                weights=layout.weights,
                attitude_deg=layout.attitude_deg,
            )

        built = cached_build(
            "lqr",
            nominal,
            spec,
            design=lambda: design_lqr(nominal, spec),
            verify=check if p.verify else None,
            recheck=check,
            cache=p.cache,
        )
        self.design, self.verification, self.cache_info = (
            built.design,
            built.verification,
            built.info,
        )
        self._table = self.design.schedule_table()
