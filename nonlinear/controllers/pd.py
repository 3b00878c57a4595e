"""A computed-torque PD attitude controller (the workbench's test and example controller).

With the controller's nominal model, the moment command makes the error
dynamics ``d/dt e2 = -k_p e1 - k_d e2`` (e1 = Omega - Omega_c,
e2 = R omega - dOmega_c)::

    u = J R^-1 (ddOmega_c - k_p e1 - k_d e2 - Rdot omega) + omega x J omega + Jdot omega - M_SG

With ``feedback_linearisation=False`` only the PD part remains,
``u = -J R^-1 (k_p e1 + k_d e2)``: with zero gains, no moment at all.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from nonlinear import layout as L
from nonlinear._jit import jit
from nonlinear.controllers.base import Controller, Parameters
from nonlinear.packing import Packing, entries, entry
from nonlinear.plant import R_dot, R_matrix, cross, gravity_moment, inertia, inertia_derivative, matvec, solve3

#: packed parameters pc
PARAMS = Packing("C_", "NC", (entry("KP", "k_p"), entry("KD", "k_d"), entry("FL", "feedback_linearisation")))
#: logged signals sig
SIGNALS = Packing("S_", "NSIG", (entries("E1", "e1", L.STATE_NAMES[:3], "rad"),))
PARAMS.export(globals())
SIGNALS.export(globals())


@jit
def _output(t, y, xc, pc, pn, sig):
    Om, omega, d1 = y[L.Y_OM:L.Y_OM + 3], y[L.Y_W:L.Y_W + 3], y[L.Y_D1]
    R = R_matrix(Om)
    e1 = Om - y[L.Y_OMC:L.Y_OMC + 3]
    dOm = matvec(R, omega)
    e2 = dOm - y[L.Y_DOMC:L.Y_DOMC + 3]
    a = -pc[C_KP] * e1 - pc[C_KD] * e2
    J = inertia(d1, pn)
    fl = pc[C_FL]
    if fl != 0.0:
        a = a + y[L.Y_DDOMC:L.Y_DDOMC + 3] - matvec(R_dot(Om, dOm), omega)
    u = matvec(J, solve3(R, a))
    if fl != 0.0:
        Jdot = inertia_derivative(d1, pn) * y[L.Y_D1D]
        u = u + cross(omega, matvec(J, omega)) + matvec(Jdot, omega) - gravity_moment(Om, d1, pn) * pn[L.P_ON_GRAV]
    sig[S_E1:S_E1 + 3] = e1
    return u


@jit
def _derivative(t, y, xc, u, pc, pn):
    return np.zeros(0)


class PD(Controller):
    """Computed-torque PD (defaults: 2 rad/s, damping 1).

    Parameters
    ----------
    nominal : nonlinear.vehicle.VehicleModel
        The controller's own model of the vehicle.
    **params
        Keyword parameters declared by ``Params`` (:func:`hmv.registry.parameter_table`).
    """

    name = "pd"

    class Params(Parameters):
        k_p: float = Field(4.0, ge=0.0, description="proportional gain on e1 [1/s^2]")
        k_d: float = Field(4.0, ge=0.0, description="derivative gain on e2 [1/s]")
        feedback_linearisation: bool = Field(True, description="cancel the nominal dynamics; False leaves the PD part alone")

    signal_names, signal_units = SIGNALS.names, SIGNALS.units
    output = staticmethod(_output)
    derivative = staticmethod(_derivative)

    def pack(self) -> np.ndarray:
        return PARAMS.pack(KP=self.k_p, KD=self.k_d, FL=float(self.feedback_linearisation))
