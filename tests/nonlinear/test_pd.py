"""The PD controller's scalar compiled output is the computed-torque law written with the plant's
array helpers, to the last bit (signed zeros included), and its derivative is empty."""

from __future__ import annotations

import numpy as np
import pytest

from nonlinear import layout as L
from nonlinear.controllers.pd import PD, S_E1
from nonlinear.plant import R_dot, R_matrix, cross, gravity_moment, inertia, inertia_derivative, matvec, solve3
from nonlinear.vehicle import VehicleModel


def array_form(y, pc, pn):
    """u = J R^-1 (ddOmega_c - k_p e1 - k_d e2 - Rdot omega) + omega x J omega + Jdot omega - M_SG,
    from the array helpers of nonlinear.plant, in the order the law is written."""
    kp, kd, fl = pc
    Om, omega, d1 = y[L.Y_OM:L.Y_OM + 3], y[L.Y_W:L.Y_W + 3], y[L.Y_D1]
    R = R_matrix(Om)
    e1 = Om - y[L.Y_OMC:L.Y_OMC + 3]
    dOm = matvec(R, omega)
    a = -kp * e1 - kd * (dOm - y[L.Y_DOMC:L.Y_DOMC + 3])
    J = inertia(d1, pn)
    if fl:
        a = a + y[L.Y_DDOMC:L.Y_DDOMC + 3] - matvec(R_dot(Om, dOm), omega)
    u = matvec(J, solve3(R, a))
    if fl:
        Jdot = inertia_derivative(d1, pn) * y[L.Y_D1D]
        u = u + cross(omega, matvec(J, omega)) + matvec(Jdot, omega) - gravity_moment(Om, d1, pn) * pn[L.P_ON_GRAV]
    return u, e1


def measurements(rng, n):
    ys = rng.normal(0.0, 0.2, size=(n, L.NY))
    ys[:, L.Y_D1] = rng.uniform(0.0, 0.8, size=n)
    ys[::5, L.Y_D1D] = 0.0                      # no sweep rate: Jdot omega is made of signed zeros
    ys[1::5, L.Y_W:L.Y_W + 3] = 0.0             # at rest
    ys[2::5, L.Y_OM:L.Y_OM + 3] = ys[2::5, L.Y_OMC:L.Y_OMC + 3]   # on the command
    ys[3::5, :] = 0.0
    ys[3::5, L.Y_D1] = 0.35
    return ys


@pytest.mark.parametrize("feedback_linearisation", [True, False])
@pytest.mark.parametrize("gravity", [True, False])
def test_output_is_the_array_form_bit_for_bit(feedback_linearisation, gravity):
    nominal = VehicleModel(gravity_moment=gravity, J_xz=5.0)
    controller = PD(nominal, k_p=3.0, k_d=2.5, feedback_linearisation=feedback_linearisation)
    pc, pn = controller.pack(), nominal.pack()
    sig = np.full(controller.n_signals, np.nan)
    rng = np.random.default_rng(3)
    for y in measurements(rng, 400):
        u = PD.output(0.0, y, np.zeros(0), pc, pn, sig)
        expected, e1 = array_form(y, (3.0, 2.5, feedback_linearisation), pn)
        assert u.tobytes() == expected.tobytes(), (y, u, expected)
        assert sig[S_E1:S_E1 + 3].tobytes() == e1.tobytes()


def test_zero_gains_without_linearisation_give_no_moment():
    nominal = VehicleModel()
    controller = PD(nominal, k_p=0.0, k_d=0.0, feedback_linearisation=False)
    sig = np.zeros(controller.n_signals)
    for y in measurements(np.random.default_rng(4), 50):
        assert np.all(PD.output(0.0, y, np.zeros(0), controller.pack(), nominal.pack(), sig) == 0.0)


def test_shared_evaluation_is_output_and_derivative():
    nominal = VehicleModel(J_xz=5.0)
    controller = PD(nominal)
    pc, pn = controller.pack(), nominal.pack()
    for y in measurements(np.random.default_rng(6), 100):
        sig_a, sig_b = np.zeros(controller.n_signals), np.zeros(controller.n_signals)
        u = PD.output(0.0, y, np.zeros(0), pc, pn, sig_a)
        u_both, dxc = PD.output_and_derivative(0.0, y, np.zeros(0), pc, pn, sig_b)
        assert u_both.tobytes() == u.tobytes() and sig_b.tobytes() == sig_a.tobytes()
        assert dxc.shape == (0,)


def test_derivative_is_empty():
    nominal = VehicleModel()
    controller = PD(nominal)
    y = measurements(np.random.default_rng(5), 1)[0]
    dxc = PD.derivative(0.0, y, controller.initial_state(), np.ones(3), controller.pack(), nominal.pack())
    assert dxc.shape == (0,) and dxc.dtype == np.float64
