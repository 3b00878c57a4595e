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

from nonlinear import layout as L
from nonlinear._jit import jit
from nonlinear.controllers.base import Controller
from safeio.checks import check_bool, check_positive
from nonlinear.plant import R_dot, R_matrix, cross, gravity_moment, inertia, inertia_derivative, matvec, solve3


@jit
def _output(t, y, xc, pc, pn, sig):
    Om, omega, d1 = y[L.Y_OM:L.Y_OM + 3], y[L.Y_W:L.Y_W + 3], y[L.Y_D1]
    R = R_matrix(Om)
    e1 = Om - y[L.Y_OMC:L.Y_OMC + 3]
    dOm = matvec(R, omega)
    e2 = dOm - y[L.Y_DOMC:L.Y_DOMC + 3]
    a = -pc[0] * e1 - pc[1] * e2
    J = inertia(d1, pn)
    fl = pc[2]
    if fl != 0.0:
        a = a + y[L.Y_DDOMC:L.Y_DDOMC + 3] - matvec(R_dot(Om, dOm), omega)
    u = matvec(J, solve3(R, a))
    if fl != 0.0:
        Jdot = inertia_derivative(d1, pn) * y[L.Y_D1D]
        u = u + cross(omega, matvec(J, omega)) + matvec(Jdot, omega) - gravity_moment(Om, d1, pn) * pn[L.P_ON_GRAV]
    sig[0:3] = e1
    return u


@jit
def _derivative(t, y, xc, u, pc, pn):
    return np.zeros(0)


class PD(Controller):
    """Computed-torque PD: ``k_p`` [1/s^2], ``k_d`` [1/s] (defaults: 2 rad/s, damping 1)."""

    name = "pd"
    signal_names = ("e1_gamma", "e1_phi", "e1_psi")
    signal_units = ("rad", "rad", "rad")
    output = staticmethod(_output)
    derivative = staticmethod(_derivative)

    def __init__(self, nominal, *, k_p: float = 4.0, k_d: float = 4.0,
                 feedback_linearisation: bool = True):
        super().__init__(nominal)
        self.k_p = check_positive("pd.k_p", k_p, allow_zero=True)
        self.k_d = check_positive("pd.k_d", k_d, allow_zero=True)
        self.feedback_linearisation = check_bool("pd.feedback_linearisation", feedback_linearisation)

    def pack(self) -> np.ndarray:
        return np.array([self.k_p, self.k_d, float(self.feedback_linearisation)])

    def options(self) -> dict:
        return {"k_p": self.k_p, "k_d": self.k_d, "feedback_linearisation": self.feedback_linearisation}
