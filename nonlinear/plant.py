"""Compiled vehicle equations (:ref:`model-equations`), pure functions of float64 arrays.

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
from nonlinear.actuators import surface_acceleration, surface_outputs


# --- kinematics -----------------------------------------------------------------
# Scalar cores return row-major 3x3 matrices as 9-tuples (kept off the heap by numba);
# the public array functions wrap them, so controllers, tests and the plant share one
# set of formulas.
@jit
def row_dot(A, i, x0, x1, x2):
    """Row i of the 3x3 A (row-major 9-tuple or array) times the vector (x0, x1, x2)."""
    return A[3 * i] * x0 + A[3 * i + 1] * x1 + A[3 * i + 2] * x2


@jit
def _as_matrix(entries):
    """A row-major 9-tuple as a 3x3 array."""
    M = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            M[i, j] = entries[3 * i + j]
    return M


@jit
def euler_rate_terms(roll, pitch):
    """R(Omega) of eq. 4 (dOmega/dt = R omega, 3-2-1 angles) as a row-major 9-tuple."""
    sg, cg = math.sin(roll), math.cos(roll)
    tp, cp = math.tan(pitch), math.cos(pitch)
    return (1.0, sg * tp, cg * tp, 0.0, cg, -sg, 0.0, sg / cp, cg / cp)


@jit
def euler_rate_dot_terms(roll, pitch, droll, dpitch):
    """dR/dt along (droll, dpitch) = first two entries of dOmega/dt, as a row-major 9-tuple."""
    sg, cg = math.sin(roll), math.cos(roll)
    sp, cp = math.sin(pitch), math.cos(pitch)
    tp, sec2 = sp / cp, 1.0 / (cp * cp)
    return (
        0.0,
        cg * droll * tp + sg * sec2 * dpitch,
        -sg * droll * tp + cg * sec2 * dpitch,
        0.0,
        -sg * droll,
        -cg * droll,
        0.0,
        (cg * droll * cp + sg * sp * dpitch) * sec2,
        (-sg * droll * cp + cg * sp * dpitch) * sec2,
    )


@jit
def dcm_terms(roll, pitch, yaw):
    """C_bn (inertial NED to body, 3-2-1 angles) as a row-major 9-tuple."""
    sg, cg = math.sin(roll), math.cos(roll)
    sp, cp = math.sin(pitch), math.cos(pitch)
    ss, cs = math.sin(yaw), math.cos(yaw)
    return (
        cp * cs,
        cp * ss,
        -sp,
        sg * sp * cs - cg * ss,
        sg * sp * ss + cg * cs,
        sg * cp,
        cg * sp * cs + sg * ss,
        cg * sp * ss - sg * cs,
        cg * cp,
    )


@jit
def R_matrix(Om):
    """Euler-rate matrix of eq. 4: dOmega/dt = R(Omega) omega (3-2-1 angles)."""
    return _as_matrix(euler_rate_terms(Om[0], Om[1]))


@jit
def R_dot(Om, dOm):
    """Time derivative of :func:`R_matrix` along dOmega/dt = ``dOm``."""
    return _as_matrix(euler_rate_dot_terms(Om[0], Om[1], dOm[0], dOm[1]))


@jit
def body_from_inertial(Om):
    """Direction-cosine matrix C_bn (inertial NED to body), 3-2-1 angles."""
    return _as_matrix(dcm_terms(Om[0], Om[1], Om[2]))


@jit
def cramer3(a00, a01, a02, a10, a11, a12, a20, a21, a22, b0, b1, b2):
    """Solve the 3x3 system A x = b by Cramer's rule on scalars; returns (x0, x1, x2)."""
    c00 = a11 * a22 - a12 * a21
    c01 = a12 * a20 - a10 * a22
    c02 = a10 * a21 - a11 * a20
    det = a00 * c00 + a01 * c01 + a02 * c02
    c10 = a02 * a21 - a01 * a22
    c11 = a00 * a22 - a02 * a20
    c12 = a01 * a20 - a00 * a21
    c20 = a01 * a12 - a02 * a11
    c21 = a02 * a10 - a00 * a12
    c22 = a00 * a11 - a01 * a10
    return (
        (c00 * b0 + c10 * b1 + c20 * b2) / det,
        (c01 * b0 + c11 * b1 + c21 * b2) / det,
        (c02 * b0 + c12 * b1 + c22 * b2) / det,
    )


@jit
def solve3(A, b):
    """Solve the 3x3 system A x = b (Cramer's rule; A symmetric positive definite here)."""
    x = np.empty(3)
    x[0], x[1], x[2] = cramer3(
        A[0, 0],
        A[0, 1],
        A[0, 2],
        A[1, 0],
        A[1, 1],
        A[1, 2],
        A[2, 0],
        A[2, 1],
        A[2, 2],
        b[0],
        b[1],
        b[2],
    )
    return x


@jit
def matvec(A, x):
    """3x3 matrix times 3-vector (explicit: numba's ``@`` calls BLAS, slow at this size)."""
    y = np.empty(3)
    for i in range(3):
        y[i] = A[i, 0] * x[0] + A[i, 1] * x[1] + A[i, 2] * x[2]
    return y


@jit
def small_matvec(A, x):
    """The product ``A x`` of a small dense matrix and a vector, summed in index order.

    For the controllers' products of up to a few dozen rows and columns, where a BLAS call
    costs more than its arithmetic (:func:`matvec` is the 3 x 3 case, the same sums); the fixed
    order also gives the same bits on every processor.

    Parameters
    ----------
    A : ndarray, shape (m, n)
    x : ndarray, shape (n,)

    Returns
    -------
    ndarray, shape (m,)
    """
    m, n = A.shape
    y = np.empty(m)
    for i in range(m):
        s = 0.0
        for j in range(n):
            s += A[i, j] * x[j]
        y[i] = s
    return y


@jit
def cross(a, b):
    """Vector product a x b."""
    c = np.empty(3)
    c[0] = a[1] * b[2] - a[2] * b[1]
    c[1] = a[2] * b[0] - a[0] * b[2]
    c[2] = a[0] * b[1] - a[1] * b[0]
    return c


# --- mass properties ------------------------------------------------------------
# The scalar cores (leading underscore) return tuples, which numba keeps off the
# heap; the public functions wrap them in arrays for controllers and tests.
@jit
def _wing_terms(delta1, p):
    s, c = math.sin(delta1), math.cos(delta1)
    s1x = p[L.P_XP] - p[L.P_LW] * s
    s1y = p[L.P_YP] + p[L.P_LW] * c
    return s, c, s1x, s1y


@jit
def wing_inertia_terms(delta1, p):
    """Both wings' inertia diagonal 2 (J1x, J1y, J1x + J1y) and its sweep derivative, as a
    tuple of six scalars [kg m^2, kg m^2/rad] (the scalar core of :func:`inertia`)."""
    s, c, s1x, s1y = _wing_terms(delta1, p)
    m1, irod, lw = p[L.P_M1], p[L.P_IROD], p[L.P_LW]
    j1x = m1 * s1y * s1y + irod * c * c
    j1y = m1 * s1x * s1x + irod * s * s
    dj1x = 2.0 * m1 * s1y * (-lw * s) - 2.0 * irod * c * s
    dj1y = 2.0 * m1 * s1x * (-lw * c) + 2.0 * irod * s * c
    return 2.0 * j1x, 2.0 * j1y, 2.0 * (j1x + j1y), 2.0 * dj1x, 2.0 * dj1y, 2.0 * (dj1x + dj1y)


@jit
def inertia_terms(delta1, p):
    """J(delta_1) = J_f + J_w(delta_1) as a row-major 9-tuple, and the diagonal of
    dJ/d delta_1 as a 3-tuple [kg m^2, kg m^2/rad]."""
    jx, jy, jz, djx, djy, djz = wing_inertia_terms(delta1, p)
    f = L.P_JF
    J = (
        p[f] + jx,
        p[f + 1],
        p[f + 2],
        p[f + 3],
        p[f + 4] + jy,
        p[f + 5],
        p[f + 6],
        p[f + 7],
        p[f + 8] + jz,
    )
    return J, (djx, djy, djz)


@jit
def inertia(delta1, p):
    """Total inertia J(delta_1) = J_f + J_w(delta_1) about O [kg m^2]."""
    return _as_matrix(inertia_terms(delta1, p)[0])


@jit
def inertia_derivative(delta1, p):
    """Analytic dJ/d delta_1 [kg m^2/rad]; Jdot = dJ/d delta_1 * d delta_1/dt."""
    _, _, _, dx, dy, dz = wing_inertia_terms(delta1, p)
    dJ = np.zeros((3, 3))
    dJ[0, 0], dJ[1, 1], dJ[2, 2] = dx, dy, dz
    return dJ


@jit
def gravity_moment_terms(g_roll, g_pitch, delta1, p):
    """M_SG components as a tuple [N m] (the scalar core of :func:`gravity_moment`)."""
    _, _, s1x, _ = _wing_terms(delta1, p)
    mrx = p[L.P_S0X] * p[L.P_M0] + 2.0 * s1x * p[L.P_M1]
    mrz = p[L.P_S0Z] * p[L.P_M0]
    g = p[L.P_GRAV]
    cp = math.cos(g_pitch)
    gx, gy, gz = -g * math.sin(g_pitch), g * cp * math.sin(g_roll), g * cp * math.cos(g_roll)
    return -mrz * gy, mrz * gx - mrx * gz, mrx * gy


@jit
def gravity_moment(Om, delta1, p):
    """Centre-of-mass-shift moment M_SG = (m r_c) x g_b (eq. 6) [N m]."""
    return np.array(gravity_moment_terms(Om[0], Om[1], delta1, p))


# --- aerodynamics -----------------------------------------------------------------
@jit
def _aero_angles(roll, pitch, yaw, p):
    C = dcm_terms(roll, pitch, yaw)
    h0, h1, h2 = p[L.P_HEAD], p[L.P_HEAD + 1], p[L.P_HEAD + 2]
    u, v, w = row_dot(C, 0, h0, h1, h2), row_dot(C, 1, h0, h1, h2), row_dot(C, 2, h0, h1, h2)
    return math.atan2(w, u), math.asin(min(1.0, max(-1.0, v)))


@jit
def aero_angles(Om, p):
    """Angle of attack and sideslip [rad] from attitude, constant inertial velocity
    (body velocity C_bn(Omega) V_n, :func:`body_from_inertial`)."""
    return _aero_angles(Om[0], Om[1], Om[2], p)


@jit
def _poly5(p, off, x):
    return p[off] + x * (
        p[off + 1] + x * (p[off + 2] + x * (p[off + 3] + x * (p[off + 4] + x * p[off + 5])))
    )


@jit
def sweep_variable(delta1, p):
    """s = (delta_1 - sweep0) / sweep_unit, the sweep-dependence variable [-]."""
    return (delta1 - p[L.P_SWEEP_REF]) / p[L.P_SWEEP_UNIT]


@jit
def _airframe_moment(roll, pitch, yaw, wp, wq, wr, delta1, p):
    # every entry of p is read before the first division (which can raise): numba then keeps no
    # reference count for p. The products and sums are those of eq. 7, in the same order.
    alpha, beta = _aero_angles(roll, pitch, yaw, p)
    a = alpha * (180.0 / math.pi)
    cl_b, cl_p, cl_r = _poly5(p, L.P_CLB, a), _poly5(p, L.P_CLP, a), _poly5(p, L.P_CLR, a)
    cm_0, cm_q = _poly5(p, L.P_CM0, a), _poly5(p, L.P_CMQ, a)
    cn_b, cn_p, cn_r = _poly5(p, L.P_CNB, a), _poly5(p, L.P_CNP, a), _poly5(p, L.P_CNR, a)
    sweep_ref, sweep_unit, vel, b, c = (
        p[L.P_SWEEP_REF],
        p[L.P_SWEEP_UNIT],
        p[L.P_VEL],
        p[L.P_BREF],
        p[L.P_CREF],
    )
    km_slope, dcm0_slope = p[L.P_KM_SLOPE], p[L.P_DCM0_SLOPE]
    qs = p[L.P_QBAR] * p[L.P_SREF] * p[L.P_ON_AERO]
    s = (delta1 - sweep_ref) / sweep_unit  # sweep_variable
    v2 = 2.0 * vel
    ph, qh, rh = wp * b / v2, wq * c / v2, wr * b / v2
    cl = cl_b * beta + cl_p * ph + cl_r * rh
    km = 1.0 + km_slope * s
    cm = km * cm_0 + cm_q * qh + dcm0_slope * s
    cn = cn_b * beta + cn_p * ph + cn_r * rh
    return qs * b * cl, qs * c * cm, qs * b * cn


@jit
def airframe_moment(Om, omega, delta1, p):
    """Airframe aerodynamic moment M_b = qbar S [b C_l, c C_m, b C_n] (eq. 7) [N m]."""
    return np.array(_airframe_moment(Om[0], Om[1], Om[2], omega[0], omega[1], omega[2], delta1, p))


@jit
def _gain_factor(delta1, p):
    return 1.0 + p[L.P_GEFF_SLOPE] * sweep_variable(delta1, p)


@jit
def surface_gain(delta1, p):
    """Diagonal of g: surface moment per deflection [N m/rad] at sweep ``delta1``."""
    return p[L.P_G0 : L.P_G0 + 3] * _gain_factor(delta1, p)


@jit
def allocate(y, u, p):
    """Surface command delta_2c = g^-1_{delta_1c}(u - M_b) (eq. 14), unclipped [rad].

    ``u`` is the commanded total aerodynamic moment [N m]; M_b is this model's
    airframe moment at the measured state; g is inverted at the commanded sweep.
    """
    # y and u are read before the first call that can raise (a division by zero) and the result
    # is allocated after the last read of p: numba then prunes the reference-count pairs of y and
    # u (p's remains: _airframe_moment reads it and can raise). This runs once per step.
    u0, u1, u2 = u[0], u[1], u[2]
    roll, pitch, yaw, wp, wq, wr = (
        y[L.Y_OM],
        y[L.Y_OM + 1],
        y[L.Y_OM + 2],
        y[L.Y_W],
        y[L.Y_W + 1],
        y[L.Y_W + 2],
    )
    delta1, delta1c = y[L.Y_D1], y[L.Y_D1C]
    g0, g1, g2 = p[L.P_G0], p[L.P_G0 + 1], p[L.P_G0 + 2]
    mb = _airframe_moment(roll, pitch, yaw, wp, wq, wr, delta1, p)
    k = _gain_factor(delta1c, p)
    d2c = np.empty(3)
    d2c[0] = (u0 - mb[0]) / (g0 * k)
    d2c[1] = (u1 - mb[1]) / (g1 * k)
    d2c[2] = (u2 - mb[2]) / (g2 * k)
    return d2c


@jit
def _disturbance(t, delta1d, p, i):
    return p[L.P_ON_DIST] * (
        p[L.P_DAMP + i] * math.sin(p[L.P_DFREQ + i] * t + p[L.P_DPHASE + i])
        + p[L.P_KUS] * delta1d * p[L.P_DUS + i]
    )


@jit
def disturbance(t, x, p):
    """d = d_ext(t) + K_us d delta_1/dt [direction] (reconstruction) [N m]."""
    d = np.empty(3)
    for i in range(3):
        d[i] = _disturbance(t, x[L.D1D], p, i)
    return d


@jit
def _deflection(x, delta2c, p, i):
    if p[L.P_ON_ACT] == 0.0:
        return delta2c[i]
    lim = p[L.P_D2MAX]
    return min(max(x[L.D2 + i], -lim), lim)


@jit
def surface_deflection(x, delta2c, p):
    """Deflections that act on the airframe [rad]: the actuator states (clipped at the
    limit), or with ideal actuators (``ON_ACT`` = 0) the command itself."""
    out = np.empty(3)
    for i in range(3):
        out[i] = _deflection(x, delta2c, p, i)
    return out


@jit
def moments(t, x, delta2c, p):
    """The moments on the body [N m]: airframe M_b, surfaces g, M_SG, disturbance d."""
    Om, omega, delta1 = x[L.OM : L.OM + 3], x[L.W : L.W + 3], x[L.D1]
    Mb = airframe_moment(Om, omega, delta1, p)
    Mg = surface_gain(delta1, p) * surface_deflection(x, delta2c, p)
    Msg = gravity_moment(Om, delta1, p) * p[L.P_ON_GRAV]
    return Mb, Mg, Msg, disturbance(t, x, p)


@jit
def _rhs_axis(t, delta1d, delta2, delta2c, p, i, k, head, msg_i):
    """Axis i of J domega/dt: ``head`` (-omega x J omega - Jdot omega + M_b) + g + M_SG + d [N m]
    (``delta2``: the surface's deflection [rad], ``delta2c``: its command [rad])."""
    if p[L.P_ON_ACT] == 0.0:
        deflection = delta2c
    else:
        lim = p[L.P_D2MAX]
        deflection = min(max(delta2, -lim), lim)
    return head + p[L.P_G0 + i] * k * deflection + msg_i + _disturbance(t, delta1d, p, i)


@jit(inline="always")  # inlined into the simulator's loop, which holds p anyway
def plant_rhs_terms(t, x, delta2c, delta1c, p):
    """Right-hand side dx/dt of the whole plant as a tuple of ``NX`` floats (:func:`plant_rhs`
    without its array: the simulator writes it into its own buffer).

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

    Returns
    -------
    tuple of float
        dx/dt in the layout of ``x``.

    Notes
    -----
    Written on the scalar cores (no temporary arrays): it runs four times per step. ``x`` and
    ``delta2c`` are read into scalars before the first call that can raise (a division), so
    numba keeps no reference count for them.
    """
    roll, pitch, yaw = x[L.OM], x[L.OM + 1], x[L.OM + 2]
    wp, wq, wr = x[L.W], x[L.W + 1], x[L.W + 2]
    delta1, delta1d = x[L.D1], x[L.D1D]
    d2 = (x[L.D2], x[L.D2 + 1], x[L.D2 + 2])
    d2d = (x[L.D2D], x[L.D2D + 1], x[L.D2D + 2])
    c = (delta2c[0], delta2c[1], delta2c[2])
    mb = _airframe_moment(roll, pitch, yaw, wp, wq, wr, delta1, p)
    on_grav = p[L.P_ON_GRAV]
    msg = gravity_moment_terms(roll, pitch, delta1, p)
    k = _gain_factor(delta1, p)
    J, dJ = inertia_terms(delta1, p)
    Jw = (row_dot(J, 0, wp, wq, wr), row_dot(J, 1, wp, wq, wr), row_dot(J, 2, wp, wq, wr))
    gyro = (wq * Jw[2] - wr * Jw[1], wr * Jw[0] - wp * Jw[2], wp * Jw[1] - wq * Jw[0])
    jdot_w = (dJ[0] * delta1d * wp, dJ[1] * delta1d * wq, dJ[2] * delta1d * wr)
    r0 = _rhs_axis(t, delta1d, d2[0], c[0], p, 0, k, -gyro[0] - jdot_w[0] + mb[0], on_grav * msg[0])
    r1 = _rhs_axis(t, delta1d, d2[1], c[1], p, 1, k, -gyro[1] - jdot_w[1] + mb[1], on_grav * msg[1])
    r2 = _rhs_axis(t, delta1d, d2[2], c[2], p, 2, k, -gyro[2] - jdot_w[2] + mb[2], on_grav * msg[2])
    wdot = cramer3(J[0], J[1], J[2], J[3], J[4], J[5], J[6], J[7], J[8], r0, r1, r2)
    R = euler_rate_terms(roll, pitch)
    w1, z1 = p[L.P_W1], p[L.P_Z1]
    return (
        row_dot(R, 0, wp, wq, wr),
        row_dot(R, 1, wp, wq, wr),
        row_dot(R, 2, wp, wq, wr),
        wdot[0],
        wdot[1],
        wdot[2],
        delta1d,
        w1 * w1 * (delta1c - delta1) - 2.0 * z1 * w1 * delta1d,
        d2d[0],
        d2d[1],
        d2d[2],
        surface_acceleration(d2[0], d2d[0], c[0], p),
        surface_acceleration(d2[1], d2d[1], c[1], p),
        surface_acceleration(d2[2], d2d[2], c[2], p),
    )


@jit
def plant_rhs(t, x, delta2c, delta1c, p):
    """Right-hand side dx/dt of the whole plant (:ref:`model-equations`).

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

    Returns
    -------
    float64[NX]
        dx/dt (:func:`plant_rhs_terms` in an array).
    """
    dx = np.empty(L.NX)
    store_state(dx, plant_rhs_terms(t, x, delta2c, delta1c, p))
    return dx


@jit
def store_state(out, values):
    """Write a state-layout tuple of ``NX`` floats into ``out`` (float64[NX]) (unrolled: a tuple
    indexed in a loop is copied to the stack first)."""
    (
        out[0],
        out[1],
        out[2],
        out[3],
        out[4],
        out[5],
        out[6],
        out[7],
        out[8],
        out[9],
        out[10],
        out[11],
        out[12],
        out[13],
    ) = values


@jit
def plant_aux(t, x, delta2c, p, aux):
    """Fill the logged plant outputs ``aux`` (layout.AUX_NAMES): alpha, beta, moments,
    surface commands, saturation and validity flags. A surface is saturated (``sat_*``) when
    its command is at or beyond the deflection limit or its rate limiter is active
    (``rate_sat_*``, :func:`nonlinear.actuators.surface_outputs`)."""
    roll, pitch, yaw, delta1 = x[L.OM], x[L.OM + 1], x[L.OM + 2], x[L.D1]
    alpha, beta = _aero_angles(roll, pitch, yaw, p)
    mb = _airframe_moment(roll, pitch, yaw, x[L.W], x[L.W + 1], x[L.W + 2], delta1, p)
    msg = gravity_moment_terms(roll, pitch, delta1, p)
    k = _gain_factor(delta1, p)
    lim, on_act, on_grav = p[L.P_D2MAX], p[L.P_ON_ACT], p[L.P_ON_GRAV]
    aux[L.A_ALPHA], aux[L.A_BETA] = alpha, beta
    for i in range(3):
        mg, rate_limited, saturated = surface_outputs(
            x[L.D2 + i],
            delta2c[i],
            p[L.P_G0 + i],
            k,
            lim,
            on_act,
            p[L.P_W2],
            p[L.P_Z2],
            p[L.P_D2RATE],
        )
        d = _disturbance(t, x[L.D1D], p, i)
        aux[L.A_MB + i] = mb[i]
        aux[L.A_MG + i] = mg
        aux[L.A_MSG + i] = on_grav * msg[i]
        aux[L.A_D + i] = d
        aux[L.A_M + i] = mb[i] + mg + on_grav * msg[i] + d
        aux[L.A_D2C + i] = delta2c[i]
        aux[L.A_RSAT + i] = rate_limited
        aux[L.A_SAT + i] = saturated
    aux[L.A_VALID] = 1.0 if p[L.P_ALPHA_MIN] <= alpha <= p[L.P_ALPHA_MAX] else 0.0
