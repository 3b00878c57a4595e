"""A test-only linear controller in one file: the LQR gain of one sweep, held at every sweep.

``frozen_lqr`` takes the ``lqr`` schedule's gain at ``design_sweep_deg``, scales it by
``gain_scale`` and flies it unscheduled, with the ``lqr`` trim table: the law and the compiled
code of :mod:`lpv.controllers.scheduled` on a one-region table. At its design sweep and with
``gain_scale = 1`` its frozen loop is exactly ``lqr``'s, a known answer for every linear tool.
Registering it is one line, ``hmv.register(FrozenLqr)``.
"""

from __future__ import annotations

from pydantic import Field

from lpv.controllers.schedule import ScheduleTable, schedule_table, scheduled_gain
from lpv.controllers.scheduled import LpvRef9, Lqr, ScheduledGainLaw
from nonlinear.controllers.base import Parameters, TuningKnob
from nonlinear.vehicle import DEG


class FrozenLqr(ScheduledGainLaw):
    """The ``lqr`` gain of one sweep, times ``gain_scale``, at every sweep.

    Parameters
    ----------
    nominal : nonlinear.vehicle.VehicleModel
        The controller's own model of the vehicle (the ``lqr`` design is made on it).
    **params
        ``design_sweep_deg`` [deg] and ``gain_scale`` [-].
    """

    name = "frozen_lqr"
    tuning = TuningKnob("gain scale", "-", 0.5, 2.0, True, (("gain_scale", 1.0, 1.0),))

    class Params(Parameters):
        design_sweep_deg: float = Field(15.0, ge=5.0, le=25.0,
                                        description="the sweep whose lqr gain is held [deg]")
        gain_scale: float = Field(1.0, gt=0.0, le=10.0, description="factor on the gain [-]")

    state_names, state_units = LpvRef9.state_names, LpvRef9.state_units
    signal_names, signal_units = LpvRef9.signal_names, LpvRef9.signal_units
    output = staticmethod(LpvRef9.output)
    derivative = staticmethod(LpvRef9.derivative)

    def __init__(self, nominal, **params):
        super().__init__(nominal, **params)
        lqr = Lqr(nominal)
        gain = scheduled_gain(self.params.design_sweep_deg * DEG, lqr.pack()) * self.params.gain_scale
        self._table = schedule_table([], 0.0, [gain], lqr.design.trim_sigma_deg * DEG,
                                     lqr.design.trim_u)
        self._sweep_range_deg = lqr.scheduled_range_deg()
        self._attitude_deg = lqr.loop_attitude_deg()

    def pack(self) -> ScheduleTable:
        return self._table
