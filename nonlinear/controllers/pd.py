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
from nonlinear._offsets import PD_S_E1 as S_E1
from nonlinear.compiled_params import params_record, record_from
from nonlinear.controllers.base import Controller, Parameters
from nonlinear.packed_arrays import PD_SIGNALS as SIGNALS
from nonlinear.plant import (
    cramer3,
    euler_rate_dot_terms,
    euler_rate_terms,
    gravity_moment_terms,
    inertia_terms,
    row_dot,
)


@jit(inline="always")  # inlined: its sines and cosines are shared with M_SG's of the same angles
def _moment(roll, pitch, w0, w1, w2, d1d, e1, dOm_c, ddOm_c, kp, kd, fl, J, dJ, msg, on_grav):
    """The computed-torque moment (3 floats) [N m] from scalars and tuples: the same products and
    sums, in the same order, as the law written with the array helpers of nonlinear.plant
    (``R_matrix``, ``matvec``, ``solve3``, ``cross``, ``gravity_moment``; tested bit for bit)."""
    R = euler_rate_terms(roll, pitch)
    dOm0, dOm1, dOm2 = (
        row_dot(R, 0, w0, w1, w2),
        row_dot(R, 1, w0, w1, w2),
        row_dot(R, 2, w0, w1, w2),
    )
    a0 = -kp * e1[0] - kd * (dOm0 - dOm_c[0])
    a1 = -kp * e1[1] - kd * (dOm1 - dOm_c[1])
    a2 = -kp * e1[2] - kd * (dOm2 - dOm_c[2])
    if fl:
        Rd = euler_rate_dot_terms(roll, pitch, dOm0, dOm1)
        a0 = a0 + ddOm_c[0] - row_dot(Rd, 0, w0, w1, w2)
        a1 = a1 + ddOm_c[1] - row_dot(Rd, 1, w0, w1, w2)
        a2 = a2 + ddOm_c[2] - row_dot(Rd, 2, w0, w1, w2)
    v0, v1, v2 = cramer3(R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8], a0, a1, a2)
    u0, u1, u2 = row_dot(J, 0, v0, v1, v2), row_dot(J, 1, v0, v1, v2), row_dot(J, 2, v0, v1, v2)
    if fl:
        Jw0, Jw1, Jw2 = (
            row_dot(J, 0, w0, w1, w2),
            row_dot(J, 1, w0, w1, w2),
            row_dot(J, 2, w0, w1, w2),
        )
        # Jdot omega with Jdot = diag(dJ) d1d: its zero entries times omega are kept (0 * d1d * w is
        # a signed zero; the sums then match the matrix product's to the sign of a zero)
        z = 0.0 * d1d
        jdw0 = dJ[0] * d1d * w0 + z * w1 + z * w2
        jdw1 = z * w0 + dJ[1] * d1d * w1 + z * w2
        jdw2 = z * w0 + z * w1 + dJ[2] * d1d * w2
        u0 = u0 + (w1 * Jw2 - w2 * Jw1) + jdw0 - msg[0] * on_grav
        u1 = u1 + (w2 * Jw0 - w0 * Jw2) + jdw1 - msg[1] * on_grav
        u2 = u2 + (w0 * Jw1 - w1 * Jw0) + jdw2 - msg[2] * on_grav
    return u0, u1, u2


@jit(inline="always")
def _command(y, params, pn, sig):
    # Every array is read, and sig written, before the first branch and the first call that can
    # raise (the law is in _moment, on scalars): numba then prunes the reference-count pair of
    # each array argument.
    roll, pitch, d1 = y[L.Y_OM], y[L.Y_OM + 1], y[L.Y_D1]
    e1 = (roll - y[L.Y_OMC], pitch - y[L.Y_OMC + 1], y[L.Y_OM + 2] - y[L.Y_OMC + 2])
    J, dJ = inertia_terms(d1, pn)
    msg = gravity_moment_terms(roll, pitch, d1, pn)
    sig[S_E1], sig[S_E1 + 1], sig[S_E1 + 2] = e1
    u0, u1, u2 = _moment(
        roll,
        pitch,
        y[L.Y_W],
        y[L.Y_W + 1],
        y[L.Y_W + 2],
        y[L.Y_D1D],
        e1,
        (y[L.Y_DOMC], y[L.Y_DOMC + 1], y[L.Y_DOMC + 2]),
        (y[L.Y_DDOMC], y[L.Y_DDOMC + 1], y[L.Y_DDOMC + 2]),
        params.k_p,
        params.k_d,
        params.feedback_linearisation,
        J,
        dJ,
        msg,
        pn[L.P_ON_GRAV],
    )
    u = np.empty(3)
    u[0], u[1], u[2] = u0, u1, u2
    return u


@jit
def _output(t, y, xc, params, pn, sig):
    return _command(y, params, pn, sig)


#: the derivative of a controller without states (a constant: no allocation, no reference count)
_NO_STATES = np.zeros(0)


@jit
def _derivative(t, y, xc, u, params, pn):
    return _NO_STATES  # this runs four times per step


@jit
def _output_and_derivative(t, y, xc, params, pn, sig):
    return _command(y, params, pn, sig), _NO_STATES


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
        k_p: float = Field(
            4.0,
            ge=0.0,
            le=1e4,
            description=(
                "proportional gain on e1 (1e4: a 100 rad/s loop, near the 157 rad/s actuator) "
                "[1/s^2]"
            ),
        )
        k_d: float = Field(
            4.0,
            ge=0.0,
            le=1e3,
            description="derivative gain on e2 (1e3: a pole beyond the actuator's 157 rad/s) [1/s]",
        )
        feedback_linearisation: bool = Field(
            True, description="cancel the nominal dynamics; False leaves the PD part alone"
        )

    signal_names, signal_units = SIGNALS.names, SIGNALS.units
    output = staticmethod(_output)
    derivative = staticmethod(_derivative)
    output_and_derivative = staticmethod(_output_and_derivative)

    def pack(self) -> PdParams:
        return record_from(PdParams, self.params)


#: PD's parameters in compiled code: the fields of ``PD.Params`` (``params.k_p``)
PdParams = params_record("PdParams", PD.Params, __name__, title="PD's parameters in compiled code.")
