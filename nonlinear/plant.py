"""Compiled vehicle equations (MODEL.md), pure functions of float64 arrays.

Notation (paper): Omega = [gamma, phi, psi] roll, pitch, yaw [rad];
omega = [p, q, r] body rates [rad/s]; delta_1 sweep [rad]; delta_2 surfaces
[rad]; ``p`` the packed model parameters (:mod:`nonlinear.layout`).

Rotation with morphing (eq. 1-6 restored)::

    J(delta_1) d omega/dt = -omega x J omega - Jdot omega + M_b + g(delta_1, delta_2) + M_SG + d
"""

from __future__ import annotations

import math

import numpy as np

from nonlinear import layout as L
from nonlinear._jit import jit


# --- kinematics -----------------------------------------------------------------
@jit
def R_matrix(Om):
    """Euler-rate matrix of eq. 4: dOmega/dt = R(Omega) omega (3-2-1 angles)."""
    sg, cg = math.sin(Om[0]), math.cos(Om[0])
    tp, cp = math.tan(Om[1]), math.cos(Om[1])
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = 1.0, sg * tp, cg * tp
    R[1, 0], R[1, 1], R[1, 2] = 0.0, cg, -sg
    R[2, 0], R[2, 1], R[2, 2] = 0.0, sg / cp, cg / cp
    return R


@jit
def R_dot(Om, dOm):
    """Time derivative of :func:`R_matrix` along dOmega/dt = ``dOm``."""
    sg, cg = math.sin(Om[0]), math.cos(Om[0])
    sp, cp = math.sin(Om[1]), math.cos(Om[1])
    tp = sp / cp
    sec2 = 1.0 / (cp * cp)
    dg, dp = dOm[0], dOm[1]
    Rd = np.zeros((3, 3))
    Rd[0, 1] = cg * dg * tp + sg * sec2 * dp
    Rd[0, 2] = -sg * dg * tp + cg * sec2 * dp
    Rd[1, 1] = -sg * dg
    Rd[1, 2] = -cg * dg
    Rd[2, 1] = (cg * dg * cp + sg * sp * dp) * sec2
    Rd[2, 2] = (-sg * dg * cp + cg * sp * dp) * sec2
    return Rd


@jit
def body_from_inertial(Om):
    """Direction-cosine matrix C_bn (inertial NED to body), 3-2-1 angles."""
    sg, cg = math.sin(Om[0]), math.cos(Om[0])
    sp, cp = math.sin(Om[1]), math.cos(Om[1])
    ss, cs = math.sin(Om[2]), math.cos(Om[2])
    C = np.empty((3, 3))
    C[0, 0], C[0, 1], C[0, 2] = cp * cs, cp * ss, -sp
    C[1, 0], C[1, 1], C[1, 2] = sg * sp * cs - cg * ss, sg * sp * ss + cg * cs, sg * cp
    C[2, 0], C[2, 1], C[2, 2] = cg * sp * cs + sg * ss, cg * sp * ss - sg * cs, cg * cp
    return C


@jit
def solve3(A, b):
    """Solve the 3x3 system A x = b (Cramer's rule; A symmetric positive definite here)."""
    c00 = A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]
    c01 = A[1, 2] * A[2, 0] - A[1, 0] * A[2, 2]
    c02 = A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]
    det = A[0, 0] * c00 + A[0, 1] * c01 + A[0, 2] * c02
    c10 = A[0, 2] * A[2, 1] - A[0, 1] * A[2, 2]
    c11 = A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]
    c12 = A[0, 1] * A[2, 0] - A[0, 0] * A[2, 1]
    c20 = A[0, 1] * A[1, 2] - A[0, 2] * A[1, 1]
    c21 = A[0, 2] * A[1, 0] - A[0, 0] * A[1, 2]
    c22 = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    x = np.empty(3)
    x[0] = (c00 * b[0] + c10 * b[1] + c20 * b[2]) / det
    x[1] = (c01 * b[0] + c11 * b[1] + c21 * b[2]) / det
    x[2] = (c02 * b[0] + c12 * b[1] + c22 * b[2]) / det
    return x


@jit
def cross(a, b):
    """Vector product a x b."""
    c = np.empty(3)
    c[0] = a[1] * b[2] - a[2] * b[1]
    c[1] = a[2] * b[0] - a[0] * b[2]
    c[2] = a[0] * b[1] - a[1] * b[0]
    return c


# --- mass properties ------------------------------------------------------------
@jit
def _wing_terms(delta1, p):
    s, c = math.sin(delta1), math.cos(delta1)
    s1x = p[L.P_XP] - p[L.P_LW] * s
    s1y = p[L.P_YP] + p[L.P_LW] * c
    return s, c, s1x, s1y


@jit
def inertia(delta1, p):
    """Total inertia J(delta_1) = J_f + J_w(delta_1) about O [kg m^2]."""
    s, c, s1x, s1y = _wing_terms(delta1, p)
    m1, irod = p[L.P_M1], p[L.P_IROD]
    j1x = m1 * s1y * s1y + irod * c * c
    j1y = m1 * s1x * s1x + irod * s * s
    J = p[L.P_JF:L.P_JF + 9].copy().reshape((3, 3))
    J[0, 0] += 2.0 * j1x
    J[1, 1] += 2.0 * j1y
    J[2, 2] += 2.0 * (j1x + j1y)
    return J


@jit
def inertia_derivative(delta1, p):
    """Analytic dJ/d delta_1 [kg m^2/rad]; Jdot = dJ/d delta_1 * d delta_1/dt."""
    s, c, s1x, s1y = _wing_terms(delta1, p)
    m1, irod, lw = p[L.P_M1], p[L.P_IROD], p[L.P_LW]
    dj1x = 2.0 * m1 * s1y * (-lw * s) - 2.0 * irod * c * s
    dj1y = 2.0 * m1 * s1x * (-lw * c) + 2.0 * irod * s * c
    dJ = np.zeros((3, 3))
    dJ[0, 0] = 2.0 * dj1x
    dJ[1, 1] = 2.0 * dj1y
    dJ[2, 2] = 2.0 * (dj1x + dj1y)
    return dJ


@jit
def gravity_moment(Om, delta1, p):
    """Centre-of-mass-shift moment M_SG = (m r_c) x g_b (eq. 6) [N m]."""
    _, _, s1x, _ = _wing_terms(delta1, p)
    mrx = p[L.P_S0X] * p[L.P_M0] + 2.0 * s1x * p[L.P_M1]
    mrz = p[L.P_S0Z] * p[L.P_M0]
    g = p[L.P_GRAV]
    cp = math.cos(Om[1])
    gx, gy, gz = -g * math.sin(Om[1]), g * cp * math.sin(Om[0]), g * cp * math.cos(Om[0])
    M = np.empty(3)
    M[0] = -mrz * gy
    M[1] = mrz * gx - mrx * gz
    M[2] = mrx * gy
    return M


# --- aerodynamics -----------------------------------------------------------------
@jit
def aero_angles(Om, p):
    """Angle of attack and sideslip [rad] from attitude, constant inertial velocity."""
    vb = body_from_inertial(Om) @ p[L.P_HEAD:L.P_HEAD + 3]
    return math.atan2(vb[2], vb[0]), math.asin(min(1.0, max(-1.0, vb[1])))


@jit
def _poly5(c, x):
    return c[0] + x * (c[1] + x * (c[2] + x * (c[3] + x * (c[4] + x * c[5]))))


@jit
def sweep_variable(delta1, p):
    """s = (delta_1 - sweep0) / sweep_unit, the sweep-dependence variable [-]."""
    return (delta1 - p[L.P_SWEEP_REF]) / p[L.P_SWEEP_UNIT]


@jit
def airframe_moment(Om, omega, delta1, p):
    """Airframe aerodynamic moment M_b = qbar S [b C_l, c C_m, b C_n] (eq. 7) [N m]."""
    alpha, beta = aero_angles(Om, p)
    a = alpha * (180.0 / math.pi)
    s = sweep_variable(delta1, p)
    v2 = 2.0 * p[L.P_VEL]
    b, c = p[L.P_BREF], p[L.P_CREF]
    ph, qh, rh = omega[0] * b / v2, omega[1] * c / v2, omega[2] * b / v2
    cl = (_poly5(p[L.P_CLB:L.P_CLB + 6], a) * beta + _poly5(p[L.P_CLP:L.P_CLP + 6], a) * ph
          + _poly5(p[L.P_CLR:L.P_CLR + 6], a) * rh)
    km = 1.0 + p[L.P_KM_SLOPE] * s
    cm = km * _poly5(p[L.P_CM0:L.P_CM0 + 6], a) + _poly5(p[L.P_CMQ:L.P_CMQ + 6], a) * qh + p[L.P_DCM0_SLOPE] * s
    cn = (_poly5(p[L.P_CNB:L.P_CNB + 6], a) * beta + _poly5(p[L.P_CNP:L.P_CNP + 6], a) * ph
          + _poly5(p[L.P_CNR:L.P_CNR + 6], a) * rh)
    qs = p[L.P_QBAR] * p[L.P_SREF] * p[L.P_ON_AERO]
    M = np.empty(3)
    M[0], M[1], M[2] = qs * b * cl, qs * c * cm, qs * b * cn
    return M


@jit
def surface_gain(delta1, p):
    """Diagonal of g: surface moment per deflection [N m/rad] at sweep ``delta1``."""
    return p[L.P_G0:L.P_G0 + 3] * (1.0 + p[L.P_GEFF_SLOPE] * sweep_variable(delta1, p))


@jit
def allocate(y, u, p):
    """Surface command delta_2c = g^-1_{delta_1c}(u - M_b) (eq. 14), unclipped [rad].

    ``u`` is the commanded total aerodynamic moment [N m]; M_b is this model's
    airframe moment at the measured state; g is inverted at the commanded sweep.
    """
    Mb = airframe_moment(y[L.Y_OM:L.Y_OM + 3], y[L.Y_W:L.Y_W + 3], y[L.Y_D1], p)
    return (u - Mb) / surface_gain(y[L.Y_D1C], p)


@jit
def disturbance(t, x, p):
    """d = d_ext(t) + K_us d delta_1/dt [direction] (reconstruction) [N m]."""
    d = np.empty(3)
    for i in range(3):
        d[i] = (p[L.P_DAMP + i] * math.sin(p[L.P_DFREQ + i] * t + p[L.P_DPHASE + i])
                + p[L.P_KUS] * x[L.D1D] * p[L.P_DUS + i])
    return d * p[L.P_ON_DIST]


@jit
def surface_deflection(x, delta2c, p):
    """Deflections that act on the airframe [rad]: the actuator states (clipped at the
    limit), or with ideal actuators (``ON_ACT`` = 0) the command itself."""
    if p[L.P_ON_ACT] == 0.0:
        return delta2c.copy()
    lim = p[L.P_D2MAX]
    return np.minimum(np.maximum(x[L.D2:L.D2 + 3], -lim), lim)


@jit
def moments(t, x, delta2c, p):
    """The moments on the body [N m]: airframe M_b, surfaces g, M_SG, disturbance d."""
    Om, omega, delta1 = x[L.OM:L.OM + 3], x[L.W:L.W + 3], x[L.D1]
    Mb = airframe_moment(Om, omega, delta1, p)
    Mg = surface_gain(delta1, p) * surface_deflection(x, delta2c, p)
    Msg = gravity_moment(Om, delta1, p) * p[L.P_ON_GRAV]
    return Mb, Mg, Msg, disturbance(t, x, p)


@jit
def plant_rhs(t, x, delta2c, delta1c, p):
    """Right-hand side dx/dt of the whole plant (MODEL.md).

    Parameters
    ----------
    t : float
        Time [s].
    x : float64[NX]
        Plant state (layout in :mod:`nonlinear.layout`).
    delta2c : float64[3]
        Surface commands from :func:`allocate` [rad]; clipped here at the limit.
    delta1c : float
        Sweep command [rad].
    p : float64[NP]
        Packed model parameters.
    """
    Om, omega, delta1, delta1d = x[L.OM:L.OM + 3], x[L.W:L.W + 3], x[L.D1], x[L.D1D]
    Mb, Mg, Msg, d = moments(t, x, delta2c, p)
    J = inertia(delta1, p)
    Jdot = inertia_derivative(delta1, p) * delta1d
    rhs = -cross(omega, J @ omega) - Jdot @ omega + Mb + Mg + Msg + d
    dx = np.empty(L.NX)
    dx[L.OM:L.OM + 3] = R_matrix(Om) @ omega
    dx[L.W:L.W + 3] = solve3(J, rhs)
    w1, z1 = p[L.P_W1], p[L.P_Z1]
    dx[L.D1] = delta1d
    dx[L.D1D] = w1 * w1 * (delta1c - delta1) - 2.0 * z1 * w1 * delta1d
    w2, z2, lim, rate = p[L.P_W2], p[L.P_Z2], p[L.P_D2MAX], p[L.P_D2RATE]
    for i in range(3):
        rate_i = x[L.D2D + i]
        cmd = min(max(delta2c[i], -lim), lim)
        acc = w2 * w2 * (cmd - x[L.D2 + i]) - 2.0 * z2 * w2 * rate_i
        if (rate_i >= rate and acc > 0.0) or (rate_i <= -rate and acc < 0.0):
            acc = 0.0
        dx[L.D2 + i] = rate_i
        dx[L.D2D + i] = acc
    return dx


@jit
def plant_aux(t, x, delta2c, p):
    """Logged plant outputs (layout.AUX_NAMES): alpha, beta, moments, commands, flags."""
    aux = np.empty(L.NAUX)
    alpha, beta = aero_angles(x[L.OM:L.OM + 3], p)
    Mb, Mg, Msg, d = moments(t, x, delta2c, p)
    aux[L.A_ALPHA], aux[L.A_BETA] = alpha, beta
    aux[L.A_MB:L.A_MB + 3] = Mb
    aux[L.A_MG:L.A_MG + 3] = Mg
    aux[L.A_MSG:L.A_MSG + 3] = Msg
    aux[L.A_D:L.A_D + 3] = d
    aux[L.A_M:L.A_M + 3] = Mb + Mg + Msg + d
    aux[L.A_D2C:L.A_D2C + 3] = delta2c
    lim = p[L.P_D2MAX]
    for i in range(3):
        aux[L.A_SAT + i] = 1.0 if (p[L.P_ON_ACT] != 0.0 and abs(delta2c[i]) >= lim) else 0.0
    aux[L.A_VALID] = 1.0 if p[L.P_ALPHA_MIN] <= alpha <= p[L.P_ALPHA_MAX] else 0.0
    return aux
