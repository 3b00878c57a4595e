"""A fully compiled scalar PT-ADP loop: the floor the simulator's PT-ADP run is measured against.

It is written here as the PD scalar loop of ``bench_simulator.py`` is: the model's plant
(``_rhs`` of that file), the paper's PT-ADP law (``docs/controller.rst``: error system, surface,
reaching law, actor-critic, gain projection) and the allocation by the nominal model's g^-1,
in scalar arithmetic on preallocated arrays, with the command held over each RK4 step and the
controller's 33 states integrated with the plant, logging only ``x`` and ``u``. It computes
what the law needs and nothing else: the command at the sample only, the state rates at every
stage, no logged signals, no streamed metrics, no guards. The transcendental core of the law
(the surface term h and h', the reaching gain, the actor-critic's weight laws) is the same
scalar code as the controller's (:func:`nonlinear.sliding.h_and_prime`,
:func:`nonlinear.sliding.reaching_gain`, :func:`nonlinear.adp.paper_weight_rate_tuples`); the
rest (kinematics, B = R J^-1, F, B^-1) is written out here.

Only the paper scenario's setting is covered: ideal sensors sampled every step, the ``sign``
switching term, no implementation variant. :func:`check_against_simulator` compares it with
:func:`nonlinear.simulator.simulate` before it is timed.
"""

from __future__ import annotations

import math

import numpy as np

from benchmarks.bench_simulator import _aero, _rhs, _sweep_cmd, _wings
from nonlinear import layout as L
from nonlinear._jit import jit
from nonlinear.adp import paper_weight_rate_tuples
from nonlinear.compiled_params import flat_values, record_packing
from nonlinear.controllers.ptadp import PTADP
from nonlinear.reference import measure
from nonlinear.sliding import h_and_prime, norm, reaching_gain
from nonlinear.vehicle import VehicleModel

#: offsets into PT-ADP's parameters laid out flat (nonlinear.compiled_params.record_packing)
_AT = record_packing(PTADP(VehicleModel()).pack()).offsets
C_K, C_Q_ALPHA, C_EPS, C_M, C_C, C_SS, C_SM, C_Q, C_R = (
    _AT[k] for k in ("K", "Q_ALPHA", "EPS", "M", "C", "S_S", "S_M", "Q", "R"))
C_L, C_A1, C_A2, C_PA, C_PC, C_TAU, C_WA, C_WC, C_XI = (
    _AT[k] for k in ("L", "A1", "A2", "P_A", "P_C", "TAU", "W_A", "W_C", "XI"))

#: the controller's states: lambda (3), W_a (15), W_c (15)
N_STATES = 33


@jit
def _inv3(a00, a01, a02, a10, a11, a12, a20, a21, a22):
    """A^-1 (row-major, 9 floats) of a 3x3 matrix by cofactors."""
    c00, c01, c02 = a11 * a22 - a12 * a21, a12 * a20 - a10 * a22, a10 * a21 - a11 * a20
    inv = 1.0 / (a00 * c00 + a01 * c01 + a02 * c02)
    return (c00 * inv, (a02 * a21 - a01 * a22) * inv, (a01 * a12 - a02 * a11) * inv,
            c01 * inv, (a00 * a22 - a02 * a20) * inv, (a02 * a10 - a00 * a12) * inv,
            c02 * inv, (a01 * a20 - a00 * a21) * inv, (a00 * a11 - a01 * a10) * inv)


@jit
def _channel(i, t, x_i, dom_i, known_i, r, k, q, eps):
    """(S_i, Lambda_i) of channel i: the surface (eq. 26-30) and Lambda_i = chi_i + F_i, with
    ``known_i`` = F_i + ddOmega_c,i."""
    arg = r[L.R_FREQ + i] * t + r[L.R_PHASE + i]
    amp, wf = r[L.R_AMP + i], r[L.R_FREQ + i]
    sn = math.sin(arg)
    e1 = x_i - (r[L.R_C0 + i] + amp * sn)
    e2 = dom_i - amp * wf * math.cos(arg)
    hv, hp = h_and_prime(e1, k, q, eps)
    chi = 0.0 if e2 == 0.0 else (0.5 + hp) * e2
    return e2 + 0.5 * e1 + hv, chi + known_i + amp * wf * wf * sn


@jit(inline="always")
def _t3(a, o):
    return a[o], a[o + 1], a[o + 2]


@jit(inline="always")
def _t9(a, o):
    return a[o], a[o + 1], a[o + 2], a[o + 3], a[o + 4], a[o + 5], a[o + 6], a[o + 7], a[o + 8]


@jit(inline="always")
def _t15(a, o):
    """a[o:o + 15] as a tuple."""
    return (a[o], a[o + 1], a[o + 2], a[o + 3], a[o + 4], a[o + 5], a[o + 6], a[o + 7], a[o + 8],
            a[o + 9], a[o + 10], a[o + 11], a[o + 12], a[o + 13], a[o + 14])


@jit
def _sign(s):
    return 0.0 if s == 0.0 else math.copysign(1.0, s)


@jit
def _projected(ups, S_i, rho_i, xi):
    """U_RL,i = -v_i a, v_i = max{0, -rho_i a / (a^2 + xi)}, a = Upsilon S_i / 2."""
    a = 0.5 * ups * S_i
    return -max(0.0, -rho_i * a / (a * a + xi)) * a


@jit(inline="always")
def _law(t, x, xc, r, pn, pc, with_command, u, dxc):
    """PT-ADP at plant state ``x`` and controller states ``xc`` (ideal sensors): the state rates
    into ``dxc`` and, if ``with_command``, the moment command into ``u`` [N m]."""
    g, th, wp, wq, wr, d1, d1d = x[0], x[1], x[3], x[4], x[5], x[6], x[7]
    sg, cg, sp, cp = math.sin(g), math.cos(g), math.sin(th), math.cos(th)
    tp, sec2 = sp / cp, 1.0 / (cp * cp)
    # R(Omega) of eq. 4, dOmega/dt = R omega and d/dt(R) omega
    r01, r02, r21, r22 = sg * tp, cg * tp, sg / cp, cg / cp
    dom = (wp + r01 * wq + r02 * wr, cg * wq - sg * wr, r21 * wq + r22 * wr)
    dg, dth = dom[0], dom[1]
    rdw = ((cg * dg * tp + sg * sec2 * dth) * wq + (-sg * dg * tp + cg * sec2 * dth) * wr,
           -sg * dg * wq - cg * dg * wr,
           ((cg * dg * cp + sg * sp * dth) * wq + (-sg * dg * cp + cg * sp * dth) * wr) * sec2)
    # the nominal J(delta_1), B = R J^-1 and
    # F = Rdot omega + B (-omega x J omega - Jdot omega + M_SG) - ddOmega_c
    jx, jy, jz, djx, djy, djz, m1s1x = _wings(d1, pn)
    f = L.P_JF
    a00, a01, a02 = pn[f] + jx, pn[f + 1], pn[f + 2]
    a10, a11, a12 = pn[f + 3], pn[f + 4] + jy, pn[f + 5]
    a20, a21, a22 = pn[f + 6], pn[f + 7], pn[f + 8] + jz
    i00, i01, i02, i10, i11, i12, i20, i21, i22 = _inv3(a00, a01, a02, a10, a11, a12, a20, a21, a22)
    b = (i00 + r01 * i10 + r02 * i20, i01 + r01 * i11 + r02 * i21, i02 + r01 * i12 + r02 * i22,
         cg * i10 - sg * i20, cg * i11 - sg * i21, cg * i12 - sg * i22,
         r21 * i10 + r22 * i20, r21 * i11 + r22 * i21, r21 * i12 + r22 * i22)
    hx = a00 * wp + a01 * wq + a02 * wr
    hy = a10 * wp + a11 * wq + a12 * wr
    hz = a20 * wp + a21 * wq + a22 * wr
    # M_SG = (m r_c) x g_b, as _grav of bench_simulator.py, from the wings' terms above
    mrx, mrz = pn[L.P_S0X] * pn[L.P_M0] + m1s1x, pn[L.P_S0Z] * pn[L.P_M0]
    gr, on = pn[L.P_GRAV], pn[L.P_ON_GRAV]
    gx, gy, gz = -gr * sp, gr * cp * sg, gr * cp * cg
    msx, msy, msz = -mrz * gy * on, (mrz * gx - mrx * gz) * on, mrx * gy * on
    q0 = -(wq * hz - wr * hy) + msx - d1d * djx * wp
    q1 = -(wr * hx - wp * hz) + msy - d1d * djy * wq
    q2 = -(wp * hy - wq * hx) + msz - d1d * djz * wr
    k, q, eps = pc[C_K], pc[C_Q_ALPHA], pc[C_EPS]
    S0, L0 = _channel(0, t, x[0], dom[0], rdw[0] + b[0] * q0 + b[1] * q1 + b[2] * q2, r, k, q, eps)
    S1, L1 = _channel(1, t, x[1], dom[1], rdw[1] + b[3] * q0 + b[4] * q1 + b[5] * q2, r, k, q, eps)
    S2, L2 = _channel(2, t, x[2], dom[2], rdw[2] + b[6] * q0 + b[7] * q1 + b[8] * q2, r, k, q, eps)
    G, ups = reaching_gain(norm((S0, S1, S2)), k, pc[C_M])
    # U_s = -G S - Lambda - diag(lambda) sign(S) (eq. 31), d lambda_i / dt = c_i |S_i|
    U0 = -G * S0 - L0 - xc[0] * _sign(S0)
    U1 = -G * S1 - L1 - xc[1] * _sign(S1)
    U2 = -G * S2 - L2 - xc[2] * _sign(S2)
    dxc[0] = pc[C_C] * abs(S0)
    dxc[1] = pc[C_C + 1] * abs(S1)
    dxc[2] = pc[C_C + 2] * abs(S2)
    sS, sM = pc[C_SS], pc[C_SM]
    sSM = sS * sM
    M, _, dW_a, dW_c = paper_weight_rate_tuples(
        (sS * S0, sS * S1, sS * S2),
        (sSM * b[0], sSM * b[1], sSM * b[2], sSM * b[3], sSM * b[4], sSM * b[5], sSM * b[6],
         sSM * b[7], sSM * b[8]),
        (sS * (U0 + L0), sS * (U1 + L1), sS * (U2 + L2)),
        _t9(pc, C_Q), (pc[C_R], pc[C_R + 4], pc[C_R + 8]), pc[C_L] / sM,
        _t15(xc, 3), _t15(xc, 18), _t15(pc, C_A1), _t15(pc, C_A2),
        pc[C_PA], pc[C_PC], pc[C_TAU], pc[C_WA], pc[C_WC])
    for j in range(15):
        dxc[3 + j] = dW_a[j]
        dxc[18 + j] = dW_c[j]
    if not with_command:
        return
    xi, M0, M1, M2 = pc[C_XI], sM * M[0], sM * M[1], sM * M[2]
    # U_s + U_RL, U_RL = -Upsilon diag(v) S / 2 with rho = B M_RL (eq. 46)
    U0 += _projected(ups, S0, b[0] * M0 + b[1] * M1 + b[2] * M2, xi)
    U1 += _projected(ups, S1, b[3] * M0 + b[4] * M1 + b[5] * M2, xi)
    U2 += _projected(ups, S2, b[6] * M0 + b[7] * M1 + b[8] * M2, xi)
    # u = B^-1 (U_s + U_RL) = J R^-1 (U_s + U_RL)
    v0 = U0 - sp * U2
    v1 = cg * U1 + sg * cp * U2
    v2 = -sg * U1 + cg * cp * U2
    u[0] = a00 * v0 + a01 * v1 + a02 * v2
    u[1] = a10 * v0 + a11 * v1 + a12 * v2
    u[2] = a20 * v0 + a21 * v1 + a22 * v2


@jit
def _allocated(t, x, r, pn, u, d2c):
    """The surface command of ``u`` by the nominal model's g^-1 at the commanded sweep (eq. 14)."""
    mbx, mby, mbz = _aero(x[0], x[1], x[2], x[3], x[4], x[5], x[6], pn)
    kg = 1.0 + pn[L.P_GEFF_SLOPE] * (_sweep_cmd(t, r) - pn[L.P_SWEEP_REF]) / pn[L.P_SWEEP_UNIT]
    d2c[0] = (u[0] - mbx) / (pn[L.P_G0] * kg)
    d2c[1] = (u[1] - mby) / (pn[L.P_G0 + 1] * kg)
    d2c[2] = (u[2] - mbz) / (pn[L.P_G0 + 2] * kg)


@jit
def ptadp_scalar_loop(x0, xc0, p, pn, pc, r, dt, n_steps, log_x, log_u):
    """RK4 of plant and controller states with the command held over each step; returns the
    number of steps done."""
    nx, nc = x0.size, xc0.size
    x, xs, dx = x0.copy(), np.empty(nx), np.empty(nx)
    k1, k2, k3 = np.empty(nx), np.empty(nx), np.empty(nx)
    xc, xcs = xc0.copy(), np.empty(nc)
    c1, c2, c3, c4 = np.empty(nc), np.empty(nc), np.empty(nc), np.empty(nc)
    u, d2c = np.empty(3), np.empty(3)
    h2 = 0.5 * dt
    for k in range(n_steps + 1):
        t = k * dt
        _law(t, x, xc, r, pn, pc, True, u, c1)
        _allocated(t, x, r, pn, u, d2c)
        log_x[k] = x
        log_u[k] = u
        if k == n_steps:
            return k
        _rhs(t, x, d2c, _sweep_cmd(t, r), p, k1)
        for i in range(nx):
            xs[i] = x[i] + h2 * k1[i]
        for i in range(nc):
            xcs[i] = xc[i] + h2 * c1[i]
        _rhs(t + h2, xs, d2c, _sweep_cmd(t + h2, r), p, k2)
        _law(t + h2, xs, xcs, r, pn, pc, False, u, c2)
        for i in range(nx):
            xs[i] = x[i] + h2 * k2[i]
        for i in range(nc):
            xcs[i] = xc[i] + h2 * c2[i]
        _rhs(t + h2, xs, d2c, _sweep_cmd(t + h2, r), p, k3)
        _law(t + h2, xs, xcs, r, pn, pc, False, u, c3)
        for i in range(nx):
            xs[i] = x[i] + dt * k3[i]
        for i in range(nc):
            xcs[i] = xc[i] + dt * c3[i]
        _rhs(t + dt, xs, d2c, _sweep_cmd(t + dt, r), p, dx)
        _law(t + dt, xs, xcs, r, pn, pc, False, u, c4)
        for i in range(nx):
            x[i] += (dt / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + dx[i])
            if not math.isfinite(x[i]):
                return k
        for i in range(nc):
            xc[i] += (dt / 6.0) * (c1[i] + 2.0 * c2[i] + 2.0 * c3[i] + c4[i])
        if abs(x[1]) > p[L.P_PHI_MAX]:
            return k
    return n_steps


def loop_arguments(scenario, controller):
    """The arguments of :func:`ptadp_scalar_loop` for ``scenario`` flown by ``controller`` (a
    printed-law PT-ADP on the default flight computer), with its log arrays."""
    computer = scenario.flight_computer
    settings = controller.params.model_dump()   # a tree from before the variants has none of them
    variant = (settings.get("switching", "sign") != "sign"
               or settings.get("delay_compensation_s", 0.0) != 0.0
               or settings.get("moment_lowpass_hz") is not None)
    if computer != type(computer)() or variant:
        raise ValueError("the scalar PT-ADP loop covers the printed law on the ideal computer only")
    n = scenario.n_steps
    x0, r = scenario.initial_state(), scenario.reference.pack()
    y0 = np.empty(L.NY)
    measure(0.0, x0, r, y0)
    xc0 = np.asarray(controller.initial_state_at(y0), dtype=float)
    pc = flat_values(controller.pack())
    return (x0, xc0, scenario.plant.pack(), controller.nominal.pack(), pc, r, float(scenario.dt_s),
            n, np.empty((n + 1, L.NX)), np.empty((n + 1, 3)))


def check_against_simulator(scenario, controller, args) -> tuple[int, float, float]:
    """Run the scalar loop and our logged run: (steps done, max |x - x_ours| (rad, rad/s, ...),
    max |u - u_ours| [N m])."""
    from nonlinear.simulator import simulate

    done = ptadp_scalar_loop(*args)
    run = simulate(scenario, controller)
    ours_x = np.column_stack([run[name] for name in L.STATE_NAMES])
    log_x, log_u = args[-2], args[-1]
    return (done, float(np.abs(log_x - ours_x).max()),
            float(np.abs(log_u - run.vector("u_x", "u_y", "u_z")).max()))
