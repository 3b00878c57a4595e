"""Ref [13] baseline: extended state observers with finite-time cascade control.

A *reconstruction* (:ref:`baselines-ref13`): the paper under study prints
only the parameter list of ref [13] (its Table 1); the structure is Han's
ADRC family read from the parameter names. Building blocks in
:mod:`nonlinear.eso`. Per channel (roll, pitch, yaw), with the nominal model
only (``J = J(delta_1)`` of :func:`nonlinear.plant.inertia`):

Attitude command filter (TD, gain ``r_Omega``) on ``Omega_c``: states
``a1 ~ Omega_c``, ``a2 ~ dOmega_c/dt``.

Attitude loop (outer), ``e_O = Omega - Omega_c``; ESO on ``Omega`` with input
``R omega`` (states ``zO1 ~ Omega``, ``zO2`` the attitude-loop disturbance)::

    omega_c = R^-1 ( a2 - kappa_1 sig(e_O, eta) - kappa_2 e_O - zO2 )

Rate-command differentiator (TD, gain ``r_z``) on ``omega_c``: states
``b1 ~ omega_c``, ``b2 ~ d omega_c/dt``.

Rate loop (inner), ``e_w = omega - omega_c``; ESO on ``omega`` with input
``J^-1 (u - omega x J omega)`` (states ``zw1 ~ omega``, ``zw2`` the rate-loop
disturbance, which lumps ``J^-1 (M_SG - Jdot omega + d)`` and model error)::

    u = J ( b2 - kappa_3 sig(e_w, eta) - kappa_4 e_w - zw2 ) + omega x J omega

``u`` is the commanded total aerodynamic moment (the simulator allocates it to
the surfaces). Both TDs share ``kappa_z1``, ``kappa_z2`` and ``tau``.

Parameters: :class:`ESOFT.Params`, one line each with the paper's symbol and unit; the
defaults are the printed values of ref [13], Table 1.

Initial controller state (:meth:`ESOFT.initial_state_at`): observers start at the
first measurement (``zO1 = Omega(0)``, ``zw1 = omega(0)``, disturbance
estimates 0), the TDs at the first command and its derivative (``a1 =
Omega_c(0)``, ``a2 = dOmega_c(0)/dt``, ``b1 = omega_c(0)``, ``b2 = 0``).
Started at zero instead, the observers' peaking alone saturated the surfaces
on the paper scenario (peak moments 225 N m against 114 N m).

Reading choices (ours, beyond :ref:`baselines-ref13`): the feed-forward ``dOmega_c/dt`` is
the attitude-command TD's ``a2``, not the exact derivative the measurement
carries (a ref [13] flight computer has no such signal); ``e_O`` uses the raw
command. In this vehicle model ``dOmega/dt = R omega`` holds exactly, so the
attitude ESO's disturbance estimate ``zO2`` stays at 0 (to rounding): only
the rate ESO does work.

Measured (paper scenario, 1 ms RK4, printed parameters): it converges without
saturation, t_s(0.1 deg) = 1.74 / 1.24 / 1.57 s (roll / pitch / yaw), steady
accuracy 0.038 / 0.025 / 0.009 deg, peak moment 65 / 54 / 114 N m, so the
printed values are used unchanged (the nearest-working-value rule of
:ref:`baselines-rule` is not needed). The residual error is the external sinusoidal
disturbance that the rate ESO follows with a lag (linear-core disturbance
bandwidth about beta_2 / beta_1 ~ 3 rad/s): with it removed the error
settles below 0.01 deg within 2.0-4.6 s.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from nonlinear import layout as L
from nonlinear._jit import jit
from nonlinear._offsets import ESOFT_NXC as NXC
from nonlinear._offsets import ESOFT_S_DHAT as S_DHAT
from nonlinear._offsets import ESOFT_S_EW as S_EW
from nonlinear._offsets import ESOFT_S_OMC as S_OMC
from nonlinear._offsets import ESOFT_X_A1 as X_A1
from nonlinear._offsets import ESOFT_X_A2 as X_A2
from nonlinear._offsets import ESOFT_X_B1 as X_B1
from nonlinear._offsets import ESOFT_X_B2 as X_B2
from nonlinear._offsets import ESOFT_X_ZO1 as X_ZO1
from nonlinear._offsets import ESOFT_X_ZO2 as X_ZO2
from nonlinear._offsets import ESOFT_X_ZW1 as X_ZW1
from nonlinear._offsets import ESOFT_X_ZW2 as X_ZW2
from nonlinear.compiled_params import params_record, record_from
from nonlinear.controllers.base import Controller, Parameters, TuningKnob, vector
from nonlinear.eso import eso_rhs, sig, td_rhs
from nonlinear.packed_arrays import ESOFT_SIGNALS as SIGNALS
from nonlinear.packed_arrays import ESOFT_STATES as STATES
from nonlinear.plant import cramer3, euler_rate_terms, inertia_terms, row_dot


@jit
def _rate_command(y, xc, params, R):
    """Virtual rate command omega_c of the attitude loop [rad/s] as a 3-tuple, given R(Omega) as a
    row-major 9-tuple (:func:`nonlinear.plant.euler_rate_terms`)."""
    eta, k1, k2 = params.eta, params.kappa_1, params.kappa_2
    e0 = y[L.Y_OM] - y[L.Y_OMC]
    e1 = y[L.Y_OM + 1] - y[L.Y_OMC + 1]
    e2 = y[L.Y_OM + 2] - y[L.Y_OMC + 2]
    a0 = xc[X_A2] - k1 * sig(e0, eta) - k2 * e0 - xc[X_ZO2]
    a1 = xc[X_A2 + 1] - k1 * sig(e1, eta) - k2 * e1 - xc[X_ZO2 + 1]
    a2 = xc[X_A2 + 2] - k1 * sig(e2, eta) - k2 * e2 - xc[X_ZO2 + 2]
    return cramer3(R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8], a0, a1, a2)


@jit
def _gyroscopic(J, w0, w1, w2):
    """omega x J omega [N m] as a 3-tuple, J a row-major 9-tuple (``cross(omega, matvec(J,
    omega))``'s products, in its order)."""
    Jw0, Jw1, Jw2 = row_dot(J, 0, w0, w1, w2), row_dot(J, 1, w0, w1, w2), row_dot(J, 2, w0, w1, w2)
    return w1 * Jw2 - w2 * Jw1, w2 * Jw0 - w0 * Jw2, w0 * Jw1 - w1 * Jw0


# The law reads its arrays into scalars and tuples and builds one array at the end (the command,
# the state rates): ``nonlinear.controllers.base`` on the cost of small arrays per RK4 stage.
@jit
def _shared_terms(y, xc, params, pn):
    """What the command and the state rates both need: R(Omega) and J as row-major 9-tuples, the
    rate command omega_c and the gyroscopic term omega x J omega (3-tuples)."""
    R = euler_rate_terms(y[L.Y_OM], y[L.Y_OM + 1])
    omega_c = _rate_command(y, xc, params, R)
    J = inertia_terms(y[L.Y_D1], pn)[0]
    return R, omega_c, J, _gyroscopic(J, y[L.Y_W], y[L.Y_W + 1], y[L.Y_W + 2])


@jit
def _command(y, xc, params, sg, omega_c, J, g):
    """The commanded moment u [N m] (the signals written into ``sg``)."""
    w0, w1, w2 = y[L.Y_W], y[L.Y_W + 1], y[L.Y_W + 2]
    eta, k3, k4 = params.eta, params.kappa_3, params.kappa_4
    e0, e1, e2 = w0 - omega_c[0], w1 - omega_c[1], w2 - omega_c[2]
    a0 = xc[X_B2] - k3 * sig(e0, eta) - k4 * e0 - xc[X_ZW2]
    a1 = xc[X_B2 + 1] - k3 * sig(e1, eta) - k4 * e1 - xc[X_ZW2 + 1]
    a2 = xc[X_B2 + 2] - k3 * sig(e2, eta) - k4 * e2 - xc[X_ZW2 + 2]
    z0, z1, z2 = xc[X_ZW2], xc[X_ZW2 + 1], xc[X_ZW2 + 2]
    sg[S_OMC], sg[S_OMC + 1], sg[S_OMC + 2] = omega_c
    sg[S_EW], sg[S_EW + 1], sg[S_EW + 2] = e0, e1, e2
    sg[S_DHAT] = row_dot(J, 0, z0, z1, z2)
    sg[S_DHAT + 1] = row_dot(J, 1, z0, z1, z2)
    sg[S_DHAT + 2] = row_dot(J, 2, z0, z1, z2)
    u = np.empty(3)
    u[0] = row_dot(J, 0, a0, a1, a2) + g[0]
    u[1] = row_dot(J, 1, a0, a1, a2) + g[1]
    u[2] = row_dot(J, 2, a0, a1, a2) + g[2]
    return u


@jit
def _rates(y, xc, u, params, R, omega_c, J, g):
    """The controller states' rates for the command ``u`` [N m]."""
    w0, w1, w2 = y[L.Y_W], y[L.Y_W + 1], y[L.Y_W + 2]
    # rate-ESO input J^-1 (u - omega x J omega)
    b = cramer3(
        J[0], J[1], J[2], J[3], J[4], J[5], J[6], J[7], J[8], u[0] - g[0], u[1] - g[1], u[2] - g[2]
    )
    r_z, kz1, kz2, tau = params.r_z, params.kappa_z1, params.kappa_z2, params.tau
    dxc = np.empty(NXC)
    for i in range(3):
        dxc[X_A1 + i], dxc[X_A2 + i] = td_rhs(
            xc[X_A1 + i], xc[X_A2 + i], y[L.Y_OMC + i], params.r_Omega, kz1, kz2, tau
        )
        Rw = row_dot(R, i, w0, w1, w2)
        dxc[X_ZO1 + i], dxc[X_ZO2 + i] = eso_rhs(
            xc[X_ZO1 + i],
            xc[X_ZO2 + i],
            y[L.Y_OM + i],
            Rw,
            params.beta_att1[i],
            params.beta_att2[i],
            params.theta_att,
            params.delta_att,
        )
        dxc[X_B1 + i], dxc[X_B2 + i] = td_rhs(
            xc[X_B1 + i], xc[X_B2 + i], omega_c[i], r_z, kz1, kz2, tau
        )
        dxc[X_ZW1 + i], dxc[X_ZW2 + i] = eso_rhs(
            xc[X_ZW1 + i],
            xc[X_ZW2 + i],
            y[L.Y_W + i],
            b[i],
            params.beta_rate1[i],
            params.beta_rate2[i],
            params.theta_rate,
            params.delta_rate,
        )
    return dxc


@jit
def _output(t, y, xc, params, pn, sg):
    _, omega_c, J, g = _shared_terms(y, xc, params, pn)
    return _command(y, xc, params, sg, omega_c, J, g)


@jit
def _derivative(t, y, xc, u, params, pn):
    R, omega_c, J, g = _shared_terms(y, xc, params, pn)
    return _rates(y, xc, u, params, R, omega_c, J, g)


@jit
def _output_and_derivative(t, y, xc, params, pn, sg):
    R, omega_c, J, g = _shared_terms(y, xc, params, pn)
    u = _command(y, xc, params, sg, omega_c, J, g)
    return u, _rates(y, xc, u, params, R, omega_c, J, g)


class ESOFT(Controller):
    """ESO + finite-time cascade attitude controller (ref [13], reconstructed).

    See the module docstring for the law and the initialisation. Only the nominal
    model's inertia ``J(delta_1)`` is used. A vector parameter takes one number per
    channel (roll, pitch, yaw) or one number for all three.

    Parameters
    ----------
    nominal : nonlinear.vehicle.VehicleModel
        The controller's own model of the vehicle.
    **params
        Keyword parameters declared by ``Params`` (:func:`hmv.registry.parameter_table`).
    """

    name = "esoft"
    #: the gain scale multiplies kappa_1 .. kappa_4 (from their defaults); the observers are kept
    tuning = TuningKnob(
        "gain scale",
        "-",
        0.1,
        4.0,
        True,
        (
            ("kappa_1", 0.6, 1.0),
            ("kappa_2", 0.5, 1.0),
            ("kappa_3", 2.0, 1.0),
            ("kappa_4", 1.0, 1.0),
        ),
    )

    class Params(Parameters):
        r_z: float = Field(
            2.0,
            gt=0.0,
            le=1e4,
            description="rate-command TD gain r_z (1e4: beyond the RK4 step's reach) [1/s]",
        )
        kappa_z1: float = Field(10.0, gt=0.0, le=1e4, description="TD coefficient kappa_z1 [-]")
        kappa_z2: float = Field(10.0, gt=0.0, le=1e4, description="TD coefficient kappa_z2 [-]")
        tau: float = Field(0.5, gt=0.0, le=1.0, description="TD exponent tau [-]")
        kappa_1: float = Field(
            0.6,
            ge=0.0,
            le=1e4,
            description="attitude-loop finite-time gain kappa_1Omega [rad^(1-eta)/s]",
        )
        kappa_2: float = Field(
            0.5, ge=0.0, le=1e4, description="attitude-loop linear gain kappa_2Omega [1/s]"
        )
        kappa_3: float = Field(
            2.0,
            ge=0.0,
            le=1e4,
            description="rate-loop finite-time gain kappa_3Omega [(rad/s)^(1-eta)/s]",
        )
        kappa_4: float = Field(
            1.0, ge=0.0, le=1e4, description="rate-loop linear gain kappa_4Omega [1/s]"
        )
        eta: float = Field(0.7, gt=0.0, le=1.0, description="finite-time exponent eta [-]")
        r_Omega: float = Field(
            2.0, gt=0.0, le=1e4, description="attitude-command TD gain r_Omega [1/s]"
        )
        beta_att1: vector(3, ge=0.0, le=1e6) = Field(
            (100.0, 150.0, 150.0), description="attitude ESO gains beta_Omega1 [rad^(1-theta)/s]"
        )
        beta_att2: vector(3, ge=0.0, le=1e6) = Field(
            (300.0, 450.0, 350.0), description="attitude ESO gains beta_Omega2 [rad^(1-theta)/s^2]"
        )
        delta_att: float = Field(
            0.001,
            gt=0.0,
            le=1.0,
            description=(
                "attitude ESO fal core half-width delta_Omega (1 rad: 57 deg, wider than any "
                "attitude error) [rad]"
            ),
        )
        theta_att: float = Field(
            0.8, gt=0.0, le=1.0, description="attitude ESO fal exponent theta_Omega [-]"
        )
        beta_rate1: vector(3, ge=0.0, le=1e6) = Field(
            (120.0, 100.0, 90.0), description="rate ESO gains beta_omega1 [(rad/s)^(1-theta)/s]"
        )
        beta_rate2: vector(3, ge=0.0, le=1e6) = Field(
            (450.0, 350.0, 350.0), description="rate ESO gains beta_omega2 [(rad/s)^(1-theta)/s^2]"
        )
        delta_rate: float = Field(
            0.001,
            gt=0.0,
            le=10.0,
            description=(
                "rate ESO fal core half-width delta_omega (10 rad/s: beyond the rate guard) [rad/s]"
            ),
        )
        theta_rate: float = Field(
            0.8, gt=0.0, le=1.0, description="rate ESO fal exponent theta_omega [-]"
        )

    state_names, state_units = STATES.names, STATES.units
    signal_names, signal_units = SIGNALS.names, SIGNALS.units
    output = staticmethod(_output)
    derivative = staticmethod(_derivative)
    output_and_derivative = staticmethod(_output_and_derivative)

    def pack(self) -> EsoftParams:
        return record_from(EsoftParams, self.params)

    def initial_state_at(self, y0) -> np.ndarray:
        """Observers at the first measurement, TDs at the first command (module docstring).

        Parameters
        ----------
        y0 : float64[NY]
            Measurement at t = 0 (:mod:`nonlinear.layout`).
        """
        y0 = np.asarray(y0, dtype=float)
        xc = np.zeros(NXC)
        xc[X_A1 : X_A1 + 3] = y0[L.Y_OMC : L.Y_OMC + 3]
        xc[X_A2 : X_A2 + 3] = y0[L.Y_DOMC : L.Y_DOMC + 3]
        xc[X_ZO1 : X_ZO1 + 3] = y0[L.Y_OM : L.Y_OM + 3]
        xc[X_ZW1 : X_ZW1 + 3] = y0[L.Y_W : L.Y_W + 3]
        R = euler_rate_terms(y0[L.Y_OM], y0[L.Y_OM + 1])
        xc[X_B1 : X_B1 + 3] = _rate_command(y0, xc, self.pack(), R)
        return xc


#: ESO-FT's parameters in compiled code: the fields of ``ESOFT.Params`` (``params.kappa_1``)
EsoftParams = params_record(
    "EsoftParams", ESOFT.Params, __name__, title="ESO-FT's parameters in compiled code."
)
