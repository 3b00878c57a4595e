"""The output-feedback LPV attitude controller scheduled on the sweep (``lpv_of``).

The design is :func:`lpv.synthesis.vehicle_of.design_lpv_of`: a rate-bounded induced-L2 synthesis
on a generalised plant with the 25 Hz actuators, the measured attitude angles and rates with
sensor-noise weights, and the integral of the attitude error. Each grid point's controller
``v = [e1; e2; xi] -> du`` (its fast modes residualised) flies through
:class:`lpv.controllers.lti_adapter.LtiSystems`: all of them run in parallel, their outputs blended
by the measured sweep across ``overlap_deg`` bands at the midpoints between the grid sweeps, with
the trim feed-forward of the grid's trim table; ``xi`` is the adapter's integral of ``e1``.

Building it solves the design (about 15 s of processor time for three sweeps) and keeps it in the
design cache (:mod:`lpv.cache`, kind ``"lpv_of"``) when it is certified, with the fine check of its
flown loops (:func:`lpv.synthesis.vehicle_of.verify_flown`); an entry read back is re-checked on the
current model (:mod:`lpv.synthesis.vehicle_of_entry`) and its flown check recomputed. A design that
is not certified, or whose flown loop is unstable at a checked sweep, is refused with one line. Its
tuning knob (``tuning``) scales the moment scale ``u_max_Nm`` of the performance output: a larger
one makes the moment cheaper and the loop faster. It is linear at a frozen sweep (``linear = True``:
``lpv margins``, ``lpv loop``).

Units: sweeps in deg, moments in N m.
"""

from __future__ import annotations

import numpy as np

from lpv.cache import cached_build
from lpv.controllers.lti_adapter import LtiSystems, SystemsTable, midpoints
from lpv.synthesis.vehicle_of import LpvOfParams, design_lpv_of, verify_flown
from nonlinear.controllers.base import Controller, TuningKnob
from safeio.errors import ConfigError

__all__ = ["LpvOf"]

#: half-width of the blending band at each midpoint, as a fraction of the grid spacing
BLEND_FRACTION = 0.4
#: range of the tuning knob, the moment scale u_max relative to the printed 250 N m: at 0.25 the
#: paper run never settles to 0.1 deg, at 1.6 a surface is saturated 1.2 % of the time
KNOB_RANGE = (0.25, 1.6)
#: most grid points and searched members of its tuning family: each member solves its design
#: (about 15 s of processor time, then kept in the design cache); the grid alone, 0.25, 0.63 and
#: 1.6, with the printed member cost the Pareto study 58 s of processor time (measured at load 9),
#: and a full search would add two more designs
KNOB_POINTS, KNOB_EVALUATIONS = 3, 0
KNOB_LIMITS = (
    "each member solves its output-feedback design (about 15 s each, then cached): at most "
    f"{KNOB_POINTS} grid points and no searched member; beyond 1.6 (at 4) the design is not "
    "certified (the closed loop proves 0.27549 against its level 0.275025)"
)


class LpvOf(Controller):
    """Output-feedback LPV attitude controller on the sweep, flown by :class:`LtiSystems`.

    Parameters
    ----------
    nominal : nonlinear.vehicle.VehicleModel
        The controller's own model of the vehicle (the design is made on it).
    **params
        Keyword parameters declared by ``Params`` (:func:`hmv.registry.parameter_table`).

    Attributes
    ----------
    design : lpv.synthesis.vehicle_of.VehicleOfDesign
        The synthesis and the flown controllers.
    check : lpv.synthesis.vehicle_of.FlownCheck
        The flown loops on the fine sweep grid.
    cache_info : lpv.cache.CacheInfo
        Whether the design was read from the design cache (re-checked), and its key.
    """

    name = "lpv_of"
    tuning = TuningKnob(
        "u_max scale",
        "-",
        KNOB_RANGE[0],
        KNOB_RANGE[1],
        True,
        (("u_max_Nm", 250.0, 1.0),),
        KNOB_LIMITS,
        points=KNOB_POINTS,
        max_evaluations=KNOB_EVALUATIONS,
    )
    Params = LpvOfParams
    linear = True
    signal_names, signal_units = LtiSystems.signal_names, LtiSystems.signal_units
    output = staticmethod(LtiSystems.output)
    derivative = staticmethod(LtiSystems.derivative)
    sample_time_s = LtiSystems.sample_time_s

    def __init__(self, nominal, **params):
        super().__init__(nominal, **params)
        p = self.params
        flown = {}

        def flown_of(design):
            if id(design) not in flown:
                flown[id(design)] = (design, _flown(nominal, design, p))
            return flown[id(design)][1]

        def check(design):
            if not design.certified:
                return None
            return verify_flown(nominal, design, flown_of(design).frozen_controller)

        built = cached_build(
            "lpv_of",
            nominal,
            p,
            design=lambda: design_lpv_of(nominal, p),
            verify=check,
            recheck=check,
            keep=lambda d: d.certified,
            cache=p.cache,
        )
        self.design, self.check, self.cache_info = built.design, built.verification, built.info
        result = self.design.result
        if not result.certified:
            raise ConfigError(
                "lpv_of", f"the output-feedback design is not certified: {result.message}"
            )
        self.flown = flown_of(self.design)
        if not self.check.stable:
            bad = self.check.sweeps_deg[self.check.max_real_pole >= 0]
            raise ConfigError(
                "lpv_of",
                f"the flown (reduced) controller's frozen loop is unstable "
                f"at {bad.size} sweeps from {bad[0]:g} deg; raise max_pole_rad_s",
            )
        self.state_names, self.state_units = self.flown.state_names, self.flown.state_units

    def pack(self) -> SystemsTable:
        """The parameters of the flown :class:`LtiSystems` (schedule, then the systems)."""
        return self.flown.pack()

    def initial_state_at(self, y0: np.ndarray) -> np.ndarray:
        """Each grid point's controller at its equilibrium for the first input (LtiSystems)."""
        return self.flown.initial_state_at(y0)

    def frozen_controller(self, sweep_deg: float):
        """The linear controller flown at a frozen sweep, ``v = [e1; e2; xi] -> du`` [N m].

        Parameters
        ----------
        sweep_deg : float
            Frozen sweep [deg].

        Returns
        -------
        tuple of ndarray
            ``(A_k, B_k, C_k, D_k)`` (:meth:`LtiSystems.frozen_controller`).
        """
        return self.flown.frozen_controller(sweep_deg)

    def scheduled_range_deg(self) -> tuple[float, float]:
        """The designed sweep range [deg]."""
        return tuple(float(v) for v in self.params.sweep_range_deg)

    def loop_attitude_deg(self) -> tuple[float, float, float]:
        """The operating attitude of the design [deg]."""
        return tuple(float(v) for v in self.params.attitude_deg)

    def check_scenario(self, scenario) -> None:
        """Reject a scenario whose sweep leaves the design range.

        Parameters
        ----------
        scenario : nonlinear.scenario.Scenario
            The scenario about to be flown.
        """
        lo, hi = self.params.sweep_range_deg
        for field, value in (
            ("scenario.initial_sweep_deg", scenario.initial_sweep_deg),
            ("scenario.reference.sweep_start_deg", scenario.reference.sweep_start_deg),
            ("scenario.reference.sweep_end_deg", scenario.reference.sweep_end_deg),
        ):
            if not lo <= value <= hi:
                raise ConfigError(
                    field, f"must lie in the lpv_of design range [{lo:g}, {hi:g}] deg", value
                )


def _flown(nominal, design, p) -> LtiSystems:
    """The grid points' flown systems in parallel, blended across the midpoints.

    As the module docstring describes.
    """
    grid = [float(g) for g in design.grid_deg]
    spacing = (grid[-1] - grid[0]) / (len(grid) - 1)
    return LtiSystems(
        nominal,
        systems=list(design.systems),
        sign=1,
        boundaries_deg=midpoints(grid),
        overlap_deg=BLEND_FRACTION * spacing,
        trim_sweep_deg=grid,
        trim_u_Nm=[tuple(u) for u in design.trim_u_Nm],
        attitude_deg=p.attitude_deg,
    )
