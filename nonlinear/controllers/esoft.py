"""Ref [13] baseline: extended state observers with finite-time cascade control.

A *reconstruction* (BASELINES.md, "Ref [13]"): the paper under study prints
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

Parameters (printed values of ref [13], Table 1, are the defaults):

============== ================ ==============================================
keyword        paper            meaning
============== ================ ==============================================
r_z            r_z = 2          rate-command TD gain [1/s]
kappa_z1, _z2  kappa_z1,2 = 10  TD coefficients
tau            tau = 0.5        TD exponent, (0, 1]
kappa_1        kappa_1Omega     attitude-loop finite-time gain, 0.6
kappa_2        kappa_2Omega     attitude-loop linear gain [1/s], 0.5
kappa_3        kappa_3Omega     rate-loop finite-time gain, 2
kappa_4        kappa_4Omega     rate-loop linear gain [1/s], 1
eta            eta = 0.7        finite-time exponent, (0, 1]
r_Omega        r_Omega = 2      attitude-command TD gain [1/s]
beta_att1      beta_Omega1      attitude ESO gains [100, 150, 150]
beta_att2      beta_Omega2      [300, 450, 350]
delta_att      delta_Omega      attitude ESO fal core [rad], 0.001
theta_att      theta_Omega      attitude ESO fal exponent, 0.8
beta_rate1     beta_omega1      rate ESO gains [120, 100, 90]
beta_rate2     beta_omega2      [450, 350, 350]
delta_rate     delta_omega      rate ESO fal core [rad/s], 0.001
theta_rate     theta_omega      rate ESO fal exponent, 0.8
============== ================ ==============================================

Initial controller state (:meth:`ESOFT.initial_state_at`): observers start at the
first measurement (``zO1 = Omega(0)``, ``zw1 = omega(0)``, disturbance
estimates 0), the TDs at the first command and its derivative (``a1 =
Omega_c(0)``, ``a2 = dOmega_c(0)/dt``, ``b1 = omega_c(0)``, ``b2 = 0``).
Started at zero instead, the observers' peaking alone saturated the surfaces
on the paper scenario (peak moments 225 N m against 114 N m).

Reading choices (ours, beyond BASELINES.md): the feed-forward ``dOmega_c/dt`` is
the attitude-command TD's ``a2``, not the exact derivative the measurement
carries (a ref [13] flight computer has no such signal); ``e_O`` uses the raw
command. In this vehicle model ``dOmega/dt = R omega`` holds exactly, so the
attitude ESO's disturbance estimate ``zO2`` stays at 0 (to rounding): only
the rate ESO does work.

Measured (paper scenario, 1 ms RK4, printed parameters): it converges without
saturation, t_s(0.1 deg) = 1.74 / 1.24 / 1.57 s (roll / pitch / yaw), steady
accuracy 0.038 / 0.025 / 0.009 deg, peak moment 65 / 54 / 114 N m, so the
printed values are used unchanged (the nearest-working-value rule of
BASELINES.md is not needed). The residual error is the external sinusoidal
disturbance that the rate ESO follows with a lag (linear-core disturbance
bandwidth about beta_2 / beta_1 ~ 3 rad/s): with it removed the error
settles below 0.01 deg within 2.0-4.6 s.
"""

from __future__ import annotations

import numpy as np

from nonlinear import layout as L
from nonlinear._jit import jit
from nonlinear.controllers.base import Controller
from safeio.checks import check_positive, check_vector
from nonlinear.eso import eso_rhs, sig, td_rhs
from nonlinear.plant import R_matrix, cross, inertia, solve3
from safeio.errors import ConfigError

# --- packed parameters pc ----------------------------------------------------------
C_RZ, C_KZ1, C_KZ2, C_TAU, C_K1, C_K2, C_K3, C_K4, C_ETA, C_ROM = range(10)
C_BA1, C_BA2, C_DA, C_TA = 10, 13, 16, 17
C_BR1, C_BR2, C_DR, C_TR = 18, 21, 24, 25
NC = 26

# --- controller states xc ----------------------------------------------------------
X_A1, X_A2, X_ZO1, X_ZO2, X_B1, X_B2, X_ZW1, X_ZW2 = 0, 3, 6, 9, 12, 15, 18, 21
NXC = 24


@jit
def _rate_command(y, xc, pc, R):
    """Virtual rate command omega_c of the attitude loop [rad/s], given R(Omega)."""
    a = np.empty(3)
    eta = pc[C_ETA]
    for i in range(3):
        e = y[L.Y_OM + i] - y[L.Y_OMC + i]
        a[i] = xc[X_A2 + i] - pc[C_K1] * sig(e, eta) - pc[C_K2] * e - xc[X_ZO2 + i]
    return solve3(R, a)


@jit
def _output(t, y, xc, pc, pn, sg):
    omega = y[L.Y_W:L.Y_W + 3]
    omega_c = _rate_command(y, xc, pc, R_matrix(y[L.Y_OM:L.Y_OM + 3]))
    J = inertia(y[L.Y_D1], pn)
    eta = pc[C_ETA]
    a = np.empty(3)
    for i in range(3):
        e = omega[i] - omega_c[i]
        a[i] = xc[X_B2 + i] - pc[C_K3] * sig(e, eta) - pc[C_K4] * e - xc[X_ZW2 + i]
        sg[i] = omega_c[i]
        sg[3 + i] = e
    sg[6:9] = J @ xc[X_ZW2:X_ZW2 + 3]
    return J @ a + cross(omega, J @ omega)


@jit
def _derivative(t, y, xc, u, pc, pn):
    omega = y[L.Y_W:L.Y_W + 3]
    R = R_matrix(y[L.Y_OM:L.Y_OM + 3])
    omega_c = _rate_command(y, xc, pc, R)
    J = inertia(y[L.Y_D1], pn)
    b = solve3(J, u - cross(omega, J @ omega))  # rate-ESO input J^-1 (u - omega x J omega)
    r_z, kz1, kz2, tau = pc[C_RZ], pc[C_KZ1], pc[C_KZ2], pc[C_TAU]
    dxc = np.empty(NXC)
    for i in range(3):
        dxc[X_A1 + i], dxc[X_A2 + i] = td_rhs(xc[X_A1 + i], xc[X_A2 + i], y[L.Y_OMC + i],
                                              pc[C_ROM], kz1, kz2, tau)
        Rw = R[i, 0] * omega[0] + R[i, 1] * omega[1] + R[i, 2] * omega[2]
        dxc[X_ZO1 + i], dxc[X_ZO2 + i] = eso_rhs(xc[X_ZO1 + i], xc[X_ZO2 + i], y[L.Y_OM + i], Rw,
                                                 pc[C_BA1 + i], pc[C_BA2 + i], pc[C_TA], pc[C_DA])
        dxc[X_B1 + i], dxc[X_B2 + i] = td_rhs(xc[X_B1 + i], xc[X_B2 + i], omega_c[i],
                                              r_z, kz1, kz2, tau)
        dxc[X_ZW1 + i], dxc[X_ZW2 + i] = eso_rhs(xc[X_ZW1 + i], xc[X_ZW2 + i], omega[i], b[i],
                                                 pc[C_BR1 + i], pc[C_BR2 + i], pc[C_TR], pc[C_DR])
    return dxc


def _exponent(field: str, value) -> float:
    v = check_positive(field, value)
    if v > 1.0:
        raise ConfigError(field, "must be in (0, 1]", value)
    return v


_AXES = ("gamma", "phi", "psi")
_RATES = ("p", "q", "r")


class ESOFT(Controller):
    """ESO + finite-time cascade attitude controller (ref [13], reconstructed).

    See the module docstring for the law, the parameter table (keyword,
    paper symbol, default = printed value) and the initialisation.

    Parameters
    ----------
    nominal : nonlinear.vehicle.VehicleModel
        The controller's model (only its inertia ``J(delta_1)`` is used).
    r_z, kappa_z1, kappa_z2, r_Omega : float
        Tracking-differentiator gains, ``> 0``.
    tau, eta, theta_att, theta_rate : float
        Exponents, in ``(0, 1]``.
    kappa_1, kappa_2, kappa_3, kappa_4 : float
        Loop gains, ``>= 0``.
    beta_att1, beta_att2, beta_rate1, beta_rate2 : float or sequence of 3 floats
        ESO gains per channel, ``>= 0``.
    delta_att, delta_rate : float
        fal linear-core half-widths [rad], [rad/s], ``> 0``.
    """

    name = "esoft"
    state_names = tuple(f"{blk}.{ax}" for blk, axes in (
        ("td_att.Omega_c", _AXES), ("td_att.dOmega_c", _AXES),
        ("eso_att.Omega", _AXES), ("eso_att.f", _AXES),
        ("td_rate.omega_c", _RATES), ("td_rate.domega_c", _RATES),
        ("eso_rate.omega", _RATES), ("eso_rate.f", _RATES)) for ax in axes)
    state_units = (("rad",) * 3 + ("rad/s",) * 3 + ("rad",) * 3 + ("rad/s",) * 3
                   + ("rad/s",) * 3 + ("rad/s^2",) * 3 + ("rad/s",) * 3 + ("rad/s^2",) * 3)
    signal_names = (tuple(f"omega_c.{a}" for a in _RATES) + tuple(f"e_omega.{a}" for a in _RATES)
                    + tuple(f"d_hat.{a}" for a in "xyz"))
    signal_units = ("rad/s",) * 6 + ("N m",) * 3
    output = staticmethod(_output)
    derivative = staticmethod(_derivative)

    def __init__(self, nominal, *, r_z: float = 2.0, kappa_z1: float = 10.0, kappa_z2: float = 10.0,
                 tau: float = 0.5, kappa_1: float = 0.6, kappa_2: float = 0.5, kappa_3: float = 2.0,
                 kappa_4: float = 1.0, eta: float = 0.7, r_Omega: float = 2.0,
                 beta_att1=(100.0, 150.0, 150.0), beta_att2=(300.0, 450.0, 350.0),
                 delta_att: float = 0.001, theta_att: float = 0.8,
                 beta_rate1=(120.0, 100.0, 90.0), beta_rate2=(450.0, 350.0, 350.0),
                 delta_rate: float = 0.001, theta_rate: float = 0.8):
        super().__init__(nominal)
        p = "esoft."
        self.r_z = check_positive(p + "r_z", r_z)
        self.kappa_z1 = check_positive(p + "kappa_z1", kappa_z1)
        self.kappa_z2 = check_positive(p + "kappa_z2", kappa_z2)
        self.tau = _exponent(p + "tau", tau)
        self.kappa_1 = check_positive(p + "kappa_1", kappa_1, allow_zero=True)
        self.kappa_2 = check_positive(p + "kappa_2", kappa_2, allow_zero=True)
        self.kappa_3 = check_positive(p + "kappa_3", kappa_3, allow_zero=True)
        self.kappa_4 = check_positive(p + "kappa_4", kappa_4, allow_zero=True)
        self.eta = _exponent(p + "eta", eta)
        self.r_Omega = check_positive(p + "r_Omega", r_Omega)
        self.beta_att1 = check_vector(p + "beta_att1", beta_att1, 3, positive=True)
        self.beta_att2 = check_vector(p + "beta_att2", beta_att2, 3, positive=True)
        self.delta_att = check_positive(p + "delta_att", delta_att)
        self.theta_att = _exponent(p + "theta_att", theta_att)
        self.beta_rate1 = check_vector(p + "beta_rate1", beta_rate1, 3, positive=True)
        self.beta_rate2 = check_vector(p + "beta_rate2", beta_rate2, 3, positive=True)
        self.delta_rate = check_positive(p + "delta_rate", delta_rate)
        self.theta_rate = _exponent(p + "theta_rate", theta_rate)

    def pack(self) -> np.ndarray:
        pc = np.empty(NC)
        pc[:C_BA1] = (self.r_z, self.kappa_z1, self.kappa_z2, self.tau, self.kappa_1, self.kappa_2,
                      self.kappa_3, self.kappa_4, self.eta, self.r_Omega)
        pc[C_BA1:C_BA1 + 3], pc[C_BA2:C_BA2 + 3] = self.beta_att1, self.beta_att2
        pc[C_DA], pc[C_TA] = self.delta_att, self.theta_att
        pc[C_BR1:C_BR1 + 3], pc[C_BR2:C_BR2 + 3] = self.beta_rate1, self.beta_rate2
        pc[C_DR], pc[C_TR] = self.delta_rate, self.theta_rate
        return pc

    def initial_state_at(self, y0) -> np.ndarray:
        """Observers at the first measurement, TDs at the first command (module docstring).

        Parameters
        ----------
        y0 : float64[NY]
            Measurement at t = 0 (:mod:`nonlinear.layout`).
        """
        y0 = np.asarray(y0, dtype=float)
        xc = np.zeros(NXC)
        xc[X_A1:X_A1 + 3] = y0[L.Y_OMC:L.Y_OMC + 3]
        xc[X_A2:X_A2 + 3] = y0[L.Y_DOMC:L.Y_DOMC + 3]
        xc[X_ZO1:X_ZO1 + 3] = y0[L.Y_OM:L.Y_OM + 3]
        xc[X_ZW1:X_ZW1 + 3] = y0[L.Y_W:L.Y_W + 3]
        xc[X_B1:X_B1 + 3] = _rate_command(y0, xc, self.pack(), R_matrix(y0[L.Y_OM:L.Y_OM + 3]))
        return xc

    def options(self) -> dict:
        out = {}
        for key in ("r_z", "kappa_z1", "kappa_z2", "tau", "kappa_1", "kappa_2", "kappa_3", "kappa_4",
                    "eta", "r_Omega", "beta_att1", "beta_att2", "delta_att", "theta_att",
                    "beta_rate1", "beta_rate2", "delta_rate", "theta_rate"):
            v = getattr(self, key)
            out[key] = v.tolist() if isinstance(v, np.ndarray) else v
        return out
