"""The rate-bounded design as a controller (``pdlf``).

Its law is ``u = u_trim(sigma) + K(sigma) [e1; e2; xi]``.

The law and its compiled code are those of the scheduled controllers
(:class:`lpv.controllers.scheduled.LpvRef9`: the same states, signals and
``output``/``derivative``); only the schedule differs (its
:class:`~lpv.controllers.schedule.ScheduleTable`), the smooth
``K(sigma) = Y(sigma) X(sigma)^-1`` of :func:`lpv.synthesis.pdlf_design.design_pdlf` sampled on a
fine table (:meth:`lpv.synthesis.pdlf_design.PdlfDesign.schedule_table`). The design is solved at
the first construction (2-5 s of processor time on the default 9 sweeps) and kept, when certified,
in the persistent design cache (:mod:`lpv.cache`, kind ``"pdlf"``; ``cache=False`` for a fresh
solve): a later construction, in any process, reads it back and re-checks its certificate on
design plants linearised afresh from its nominal model (:mod:`lpv.synthesis.pdlf_entry`), solving
no LMI (about 0.05 s of processor time); ``self.cache_info`` says which it was. It is registered
as ``pdlf`` (:mod:`hmv.registry`).
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, field_validator

from lpv.cache import cached_build
from lpv.controllers.schedule import ScheduleTable
from lpv.controllers.scheduled import LpvRef9, ScheduledGainLaw
from lpv.linearize import Weights
from lpv.synthesis.pdlf_design import INPUT_SCALE, STATE_SCALE, PdlfSpec, design_pdlf
from lpv.synthesis.pdlf_synthesis import PdlfOptions
from nonlinear.controllers.base import Parameters, TuningKnob
from safeio.errors import ConfigError

__all__ = ["FAMILY_DESIGN_POINTS", "Pdlf"]

#: design sweeps of the tuning family's members (the printed design has 9; at W_e = 2000 the
#: steady accuracies of the two differ by under 1 %: 0.793 / 1.011 / 0.872 deg against
#: 0.791 / 1.016 / 0.873)
FAMILY_DESIGN_POINTS = 5

#: one axis of the attitude-error weight W_e [N m/rad]: > 0, at most 1e7 (a 1e-5 rad error then
#: weighs 100 N m, already beyond the 250 N m scaling of the moment)
_WeightEntry = Annotated[float, Field(gt=0.0, le=1.0e7)]


class Pdlf(ScheduledGainLaw):
    """One smooth rate-bounded LPV state-feedback gain over the whole sweep range.

    Parameters
    ----------
    nominal : nonlinear.vehicle.VehicleModel
        The controller's own model of the vehicle (the design is made on it).
    **params
        Keyword parameters declared by ``Params`` (:func:`hmv.registry.parameter_table`).

    Attributes
    ----------
    spec : lpv.synthesis.pdlf_design.PdlfSpec
        The design specification built from the parameters.
    design : lpv.synthesis.pdlf_design.PdlfDesign
        The certified design (fresh, or read back from the design cache and re-checked).
    cache_info : lpv.cache.CacheInfo
        Whether the design was read from the design cache, and its key.
    """

    name = "pdlf"
    tuning = TuningKnob(
        "W_e",
        "N m/rad",
        1.0e3,
        1.0e5,
        True,
        (("W_e", 1.0, 1.0),),
        "each member solves its rate-bounded LMI design (seconds each, then cached): "
        "at most 4 grid points and 2 searched members, each designed on "
        f"{FAMILY_DESIGN_POINTS} sweeps",
        points=4,
        max_evaluations=2,
    )

    class Params(Parameters):
        rate_bound_deg_s: float = Field(
            10.0, ge=0.0, description="bound nu on |sigma_dot| the design covers [deg/s]"
        )
        basis: str = Field(
            "1,s,s2",
            description="basis of X(sigma) and Y(sigma): monomials of the normalised sweep",
        )
        n_points: int = Field(9, ge=2, le=60, description="equally spaced design sweeps")
        sweep_range_deg: tuple[float, float] = Field(
            (5.0, 25.0), description="designed sweep range [deg]"
        )
        gamma: float | None = Field(3.5, gt=0.0, description="H-infinity level (None: minimised)")
        decay: float = Field(0.5, ge=0.0, description="decay rate lambda [1/s]")
        pole_disk: float | None = Field(
            None, gt=0.0, description="frozen closed-loop poles in |s| < r [rad/s]"
        )
        gain_bound: float | None = Field(None, gt=0.0, description="bound on the scaled gain norm")
        samples: int = Field(41, ge=2, le=400, description="gains sampled for the flown schedule")
        W_e: tuple[_WeightEntry, _WeightEntry, _WeightEntry] = Field(
            (2000.0,) * 3,
            description="attitude-error weight per axis (one number: all three) [N m/rad]",
        )
        cache: bool = Field(
            True,
            exclude=True,
            description="read and write the persistent design cache; False designs afresh",
        )

        @field_validator("W_e", mode="before")
        @classmethod
        def _one_number_for_all_axes(cls, value):
            number = isinstance(value, (int, float)) and not isinstance(value, bool)
            return (value,) * 3 if number else value

    state_names, state_units = LpvRef9.state_names, LpvRef9.state_units
    signal_names, signal_units = LpvRef9.signal_names, LpvRef9.signal_units
    output = staticmethod(LpvRef9.output)
    derivative = staticmethod(LpvRef9.derivative)
    output_and_derivative = staticmethod(LpvRef9.output_and_derivative)

    def __init__(self, nominal, **params):
        super().__init__(nominal, **params)
        p = self.params
        options = PdlfOptions(
            decay=p.decay,
            gamma=p.gamma,
            epsilon=1e-4,
            pole_disk=p.pole_disk,
            gain_bound=p.gain_bound,
            state_scale=STATE_SCALE,
            input_scale=INPUT_SCALE,
        )
        weights = Weights(W_e=p.W_e)  # the entries are checked by Params
        self.spec = PdlfSpec(
            sweep_range_deg=tuple(p.sweep_range_deg),
            n_points=p.n_points,
            rate_bound_deg_s=p.rate_bound_deg_s,
            basis=p.basis,
            options=options,
            weights=weights,
        )
        built = cached_build(
            "pdlf",
            nominal,
            self.spec,
            design=lambda: design_pdlf(nominal, self.spec),
            keep=lambda d: d.certified,
            cache=p.cache,
        )
        self.design, self.cache_info = built.design, built.info
        if not self.design.certified:
            raise ConfigError(
                "pdlf", f"the rate-bounded design is not certified: {self.design.result.message}"
            )
        self._table = self.design.schedule_table(p.samples)
        self._sweep_range_deg, self._attitude_deg = (
            self.spec.sweep_range_deg,
            self.spec.attitude_deg,
        )

    def pack(self) -> ScheduleTable:
        """The sampled schedule, as the compiled law reads it."""
        return self._table

    def options(self) -> dict:
        """The layout the analysis tools read (sweep range, attitude)."""
        return {
            "sweep_range_deg": list(self.spec.sweep_range_deg),
            "attitude_deg": list(self.spec.attitude_deg),
            **self.spec.as_dict(),
        }

    def check_scenario(self, scenario) -> None:
        """Reject a scenario whose sweep leaves the design range.

        There the gain would be extrapolated.
        """
        lo, hi = self.spec.sweep_range_deg
        for field, value in (
            ("scenario.initial_sweep_deg", scenario.initial_sweep_deg),
            ("scenario.reference.sweep_start_deg", scenario.reference.sweep_start_deg),
            ("scenario.reference.sweep_end_deg", scenario.reference.sweep_end_deg),
        ):
            if not lo <= value <= hi:
                raise ConfigError(
                    field, f"must lie in the pdlf design range [{lo:g}, {hi:g}] deg", value
                )
