"""Speed of the simulator: the paper scenario with the PD controller, 20 s at 1 ms.

Three implementations of the same closed loop (the plant of the model's equations, `docs/model.rst`, computed-torque PD, allocation
by the nominal model's g^-1), measured side by side in one process:

1. ours: :func:`nonlinear.simulator.simulate`, warm (compiled loop loaded), logging every step;
2. python-control: ``input_output_response`` of the closed loop wrapped as an ``nlsys`` whose
   update function calls the same compiled ``measure``, PD ``output``, ``allocate`` and
   ``plant_rhs``, with its default solver (``solve_ivp`` RK45, default tolerances), output on
   the same 1 ms grid. It has no zero-order hold (the command is re-evaluated at every solver
   stage), so it is compared for accuracy with our ``hold=False`` run;
3. a fully compiled scalar loop written below from the model's equations (`docs/model.rst`) and the PD law: scalar arithmetic
   and preallocated arrays only, zero-order hold like ours, logging the plant state and the
   command. It is checked against our run (same equations, same steps) before it is timed.

Run ``python benchmarks/bench_simulator.py`` (``--help`` for the options). The first run compiles
(about 15 s per loop); the timings are of warm runs, best of ``--repeats``.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from nonlinear import layout as L
from nonlinear._jit import jit
from hmv.registry import make_controller
from nonlinear.plant import allocate, plant_rhs
from nonlinear.reference import measure
from nonlinear.simulator import simulate
from nonlinear.scenario import build_scenario


# --- 3. fully compiled scalar loop -------------------------------------------------------
@jit
def _poly(p, off, a):
    return p[off] + a * (p[off + 1] + a * (p[off + 2] + a * (p[off + 3] + a * (p[off + 4] + a * p[off + 5]))))


@jit
def _wings(d1, p):
    """Both wings' inertia diagonal and its sweep derivative, and 2 m1 S1x."""
    s, c = math.sin(d1), math.cos(d1)
    m1, irod, lw = p[L.P_M1], p[L.P_IROD], p[L.P_LW]
    s1x, s1y = p[L.P_XP] - lw * s, p[L.P_YP] + lw * c
    jx = 2.0 * (m1 * s1y * s1y + irod * c * c)
    jy = 2.0 * (m1 * s1x * s1x + irod * s * s)
    djx = 2.0 * (-2.0 * m1 * s1y * lw * s - 2.0 * irod * c * s)
    djy = 2.0 * (-2.0 * m1 * s1x * lw * c + 2.0 * irod * s * c)
    return jx, jy, jx + jy, djx, djy, djx + djy, 2.0 * m1 * s1x


@jit
def _grav(g, th, d1, p):
    """M_SG = (m r_c) x g_b."""
    mrx = p[L.P_S0X] * p[L.P_M0] + _wings(d1, p)[6]
    mrz = p[L.P_S0Z] * p[L.P_M0]
    gr, cth = p[L.P_GRAV], math.cos(th)
    gx, gy, gz = -gr * math.sin(th), gr * cth * math.sin(g), gr * cth * math.cos(g)
    on = p[L.P_ON_GRAV]
    return -mrz * gy * on, (mrz * gx - mrx * gz) * on, mrx * gy * on


@jit
def _aero(g, th, ps, wp, wq, wr, d1, p):
    """M_b = qbar S [b C_l, c C_m, b C_n] at the attitude-derived alpha, beta."""
    sg, cg, sp, cp, ss, cs = math.sin(g), math.cos(g), math.sin(th), math.cos(th), math.sin(ps), math.cos(ps)
    h0, h1, h2 = p[L.P_HEAD], p[L.P_HEAD + 1], p[L.P_HEAD + 2]
    u = cp * cs * h0 + cp * ss * h1 - sp * h2
    v = (sg * sp * cs - cg * ss) * h0 + (sg * sp * ss + cg * cs) * h1 + sg * cp * h2
    w = (cg * sp * cs + sg * ss) * h0 + (cg * sp * ss - sg * cs) * h1 + cg * cp * h2
    a = math.atan2(w, u) * (180.0 / math.pi)
    beta = math.asin(min(1.0, max(-1.0, v)))
    s = (d1 - p[L.P_SWEEP_REF]) / p[L.P_SWEEP_UNIT]
    b, c, v2 = p[L.P_BREF], p[L.P_CREF], 2.0 * p[L.P_VEL]
    ph, qh, rh = wp * b / v2, wq * c / v2, wr * b / v2
    cl = _poly(p, L.P_CLB, a) * beta + _poly(p, L.P_CLP, a) * ph + _poly(p, L.P_CLR, a) * rh
    cm = (1.0 + p[L.P_KM_SLOPE] * s) * _poly(p, L.P_CM0, a) + _poly(p, L.P_CMQ, a) * qh + p[L.P_DCM0_SLOPE] * s
    cn = _poly(p, L.P_CNB, a) * beta + _poly(p, L.P_CNP, a) * ph + _poly(p, L.P_CNR, a) * rh
    qs = p[L.P_QBAR] * p[L.P_SREF] * p[L.P_ON_AERO]
    return qs * b * cl, qs * c * cm, qs * b * cn


@jit
def _solve(a00, a01, a02, a10, a11, a12, a20, a21, a22, b0, b1, b2):
    """x = A^-1 b for a 3x3 A (Cramer)."""
    c00, c01, c02 = a11 * a22 - a12 * a21, a12 * a20 - a10 * a22, a10 * a21 - a11 * a20
    det = a00 * c00 + a01 * c01 + a02 * c02
    c10, c11, c12 = a02 * a21 - a01 * a22, a00 * a22 - a02 * a20, a01 * a20 - a00 * a21
    c20, c21, c22 = a01 * a12 - a02 * a11, a02 * a10 - a00 * a12, a00 * a11 - a01 * a10
    return ((c00 * b0 + c10 * b1 + c20 * b2) / det, (c01 * b0 + c11 * b1 + c21 * b2) / det,
            (c02 * b0 + c12 * b1 + c22 * b2) / det)


@jit
def _rhs(t, x, d2c, d1c, p, dx):
    """dx/dt of the plant (`docs/model.rst`), written into ``dx``."""
    g, th, ps, wp, wq, wr, d1, d1d = x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7]
    jx, jy, jz, djx, djy, djz, _ = _wings(d1, p)
    f = L.P_JF
    a00, a01, a02 = p[f] + jx, p[f + 1], p[f + 2]
    a10, a11, a12 = p[f + 3], p[f + 4] + jy, p[f + 5]
    a20, a21, a22 = p[f + 6], p[f + 7], p[f + 8] + jz
    hx, hy, hz = a00 * wp + a01 * wq + a02 * wr, a10 * wp + a11 * wq + a12 * wr, a20 * wp + a21 * wq + a22 * wr
    mbx, mby, mbz = _aero(g, th, ps, wp, wq, wr, d1, p)
    msx, msy, msz = _grav(g, th, d1, p)
    kg = 1.0 + p[L.P_GEFF_SLOPE] * (d1 - p[L.P_SWEEP_REF]) / p[L.P_SWEEP_UNIT]
    lim = p[L.P_D2MAX]
    m = np.empty(3)
    for i in range(3):
        defl = d2c[i] if p[L.P_ON_ACT] == 0.0 else min(max(x[8 + i], -lim), lim)
        dist = p[L.P_ON_DIST] * (p[L.P_DAMP + i] * math.sin(p[L.P_DFREQ + i] * t + p[L.P_DPHASE + i])
                                 + p[L.P_KUS] * d1d * p[L.P_DUS + i])
        m[i] = p[L.P_G0 + i] * kg * defl + dist
    rx = -(wq * hz - wr * hy) - djx * d1d * wp + mbx + msx + m[0]
    ry = -(wr * hx - wp * hz) - djy * d1d * wq + mby + msy + m[1]
    rz = -(wp * hy - wq * hx) - djz * d1d * wr + mbz + msz + m[2]
    dx[3], dx[4], dx[5] = _solve(a00, a01, a02, a10, a11, a12, a20, a21, a22, rx, ry, rz)
    sg, cg, tp, cp = math.sin(g), math.cos(g), math.tan(th), math.cos(th)
    dx[0] = wp + sg * tp * wq + cg * tp * wr
    dx[1] = cg * wq - sg * wr
    dx[2] = (sg * wq + cg * wr) / cp
    w1, z1 = p[L.P_W1], p[L.P_Z1]
    dx[6] = d1d
    dx[7] = w1 * w1 * (d1c - d1) - 2.0 * z1 * w1 * d1d
    w2, z2, rate = p[L.P_W2], p[L.P_Z2], p[L.P_D2RATE]
    for i in range(3):
        # position loop around a rate loop: the rate command w2 e / (2 z2) is clipped at +-rate
        ri = x[11 + i]
        e = min(max(d2c[i], -lim), lim) - x[8 + i]
        if w2 * e > 2.0 * z2 * rate:
            acc = 2.0 * z2 * w2 * (rate - ri)
        elif w2 * e < -2.0 * z2 * rate:
            acc = 2.0 * z2 * w2 * (-rate - ri)
        else:
            acc = w2 * w2 * e - 2.0 * z2 * w2 * ri
        dx[8 + i] = ri
        dx[11 + i] = acc


@jit
def _sweep_cmd(t, r):
    s = (t - r[L.R_SW_T0]) / r[L.R_SW_DUR]
    s = min(1.0, max(0.0, s))
    return r[L.R_SW_START] + (r[L.R_SW_END] - r[L.R_SW_START]) * (s - math.sin(2.0 * math.pi * s) / (2.0 * math.pi))


@jit
def _pd_allocated(t, x, r, kp, kd, pn, u, d2c):
    """Computed-torque PD moment ``u`` and its surface command ``d2c`` (nominal model ``pn``)."""
    g, th, ps, wp, wq, wr, d1, d1d = x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7]
    sg, cg, sp, cp = math.sin(g), math.cos(g), math.sin(th), math.cos(th)
    tp, sec2 = sp / cp, 1.0 / (cp * cp)
    dg = wp + sg * tp * wq + cg * tp * wr
    dth = cg * wq - sg * wr
    dps = (sg * wq + cg * wr) / cp
    # d/dt(R) omega, R the Euler-rate matrix
    rdw0 = (cg * dg * tp + sg * sec2 * dth) * wq + (-sg * dg * tp + cg * sec2 * dth) * wr
    rdw1 = -sg * dg * wq - cg * dg * wr
    rdw2 = ((cg * dg * cp + sg * sp * dth) * wq + (-sg * dg * cp + cg * sp * dth) * wr) * sec2
    a = np.empty(3)
    dom = (dg, dth, dps)
    rdw = (rdw0, rdw1, rdw2)
    for i in range(3):
        arg = r[L.R_FREQ + i] * t + r[L.R_PHASE + i]
        amp, wf = r[L.R_AMP + i], r[L.R_FREQ + i]
        e1 = x[i] - (r[L.R_C0 + i] + amp * math.sin(arg))
        e2 = dom[i] - amp * wf * math.cos(arg)
        a[i] = -kp * e1 - kd * e2 - amp * wf * wf * math.sin(arg) - rdw[i]
    # R^-1 a (body rates from Euler rates)
    v0 = a[0] - sp * a[2]
    v1 = cg * a[1] + sg * cp * a[2]
    v2 = -sg * a[1] + cg * cp * a[2]
    jx, jy, jz, djx, djy, djz, _ = _wings(d1, pn)
    f = L.P_JF
    a00, a01, a02 = pn[f] + jx, pn[f + 1], pn[f + 2]
    a10, a11, a12 = pn[f + 3], pn[f + 4] + jy, pn[f + 5]
    a20, a21, a22 = pn[f + 6], pn[f + 7], pn[f + 8] + jz
    hx, hy, hz = a00 * wp + a01 * wq + a02 * wr, a10 * wp + a11 * wq + a12 * wr, a20 * wp + a21 * wq + a22 * wr
    msx, msy, msz = _grav(g, th, d1, pn)
    u[0] = a00 * v0 + a01 * v1 + a02 * v2 + (wq * hz - wr * hy) + djx * d1d * wp - msx
    u[1] = a10 * v0 + a11 * v1 + a12 * v2 + (wr * hx - wp * hz) + djy * d1d * wq - msy
    u[2] = a20 * v0 + a21 * v1 + a22 * v2 + (wp * hy - wq * hx) + djz * d1d * wr - msz
    mbx, mby, mbz = _aero(g, th, ps, wp, wq, wr, d1, pn)
    kg = 1.0 + pn[L.P_GEFF_SLOPE] * (_sweep_cmd(t, r) - pn[L.P_SWEEP_REF]) / pn[L.P_SWEEP_UNIT]
    d2c[0] = (u[0] - mbx) / (pn[L.P_G0] * kg)
    d2c[1] = (u[1] - mby) / (pn[L.P_G0 + 1] * kg)
    d2c[2] = (u[2] - mbz) / (pn[L.P_G0 + 2] * kg)


@jit
def scalar_loop(x0, p, pn, r, kp, kd, dt, n_steps, log_x, log_u):
    """RK4 with the command held over each step; returns the number of steps done."""
    nx = x0.size
    x, xs, dx = x0.copy(), np.empty(nx), np.empty(nx)
    k1, k2, k3 = np.empty(nx), np.empty(nx), np.empty(nx)
    u, d2c = np.empty(3), np.empty(3)
    h2 = 0.5 * dt
    for k in range(n_steps + 1):
        t = k * dt
        _pd_allocated(t, x, r, kp, kd, pn, u, d2c)
        log_x[k] = x
        log_u[k] = u
        if k == n_steps:
            return k
        _rhs(t, x, d2c, _sweep_cmd(t, r), p, k1)
        for i in range(nx):
            xs[i] = x[i] + h2 * k1[i]
        _rhs(t + h2, xs, d2c, _sweep_cmd(t + h2, r), p, k2)
        for i in range(nx):
            xs[i] = x[i] + h2 * k2[i]
        _rhs(t + h2, xs, d2c, _sweep_cmd(t + h2, r), p, k3)
        for i in range(nx):
            xs[i] = x[i] + dt * k3[i]
        _rhs(t + dt, xs, d2c, _sweep_cmd(t + dt, r), p, dx)
        for i in range(nx):
            x[i] += (dt / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + dx[i])
            if not math.isfinite(x[i]):
                return k
        if abs(x[1]) > p[L.P_PHI_MAX]:
            return k
    return n_steps


# --- 2. python-control -----------------------------------------------------------------
def closed_loop_nlsys(scenario, controller):
    """The closed loop as a python-control ``nlsys`` (no inputs; outputs = the plant state)."""
    import control

    p, pn, pc, r = scenario.plant.pack(), controller.nominal.pack(), controller.pack(), scenario.reference.pack()
    output, derivative = controller.output, controller.derivative
    sig, y = np.zeros(controller.n_signals), np.empty(L.NY)
    calls = [0]

    def update(t, z, u, params):
        calls[0] += 1
        x, xc = z[:L.NX], z[L.NX:]
        measure(t, x, r, y)
        moment = output(t, y, xc, pc, pn, sig)
        dx = plant_rhs(t, x, allocate(y, moment, pn), y[L.Y_D1C], p)
        return np.concatenate((dx, derivative(t, y, xc, moment, pc, pn)))

    x0 = scenario.initial_state()
    y0 = np.empty(L.NY)
    measure(0.0, x0, r, y0)
    z0 = np.concatenate((x0, controller.initial_state_at(y0)))
    update(0.0, z0, None, None)  # compile outside the timing
    system = control.nlsys(update, None, inputs=0, states=z0.size, outputs=z0.size, name="closed_loop")
    return system, calls, z0


def best_of(repeats, fn):
    """Smallest wall time of ``repeats`` calls and the last return value."""
    best, value = math.inf, None
    for _ in range(repeats):
        start = time.perf_counter()
        value = fn()
        best = min(best, time.perf_counter() - start)
    return best, value


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5, help="timed repetitions (best is reported)")
    parser.add_argument("--pc-horizon", type=float, default=20.0,
                        help="python-control horizon [s]; below 20 s its time is scaled to 20 s")
    parser.add_argument("--controller", default="pd",
                        help="registered controller (the scalar-loop comparison exists for pd only)")
    parser.add_argument("--pc-fixed-horizon", type=float, default=2.0,
                        help="horizon [s] of the extra python-control run with max_step = dt, scaled to 20 s")
    args = parser.parse_args(argv)
    import control

    scenario = build_scenario("paper")
    controller = make_controller(args.controller, scenario.vehicle)
    dt, n = scenario.dt_s, scenario.n_steps
    print(f"paper scenario, {args.controller}, {scenario.duration_s:g} s at dt = {dt * 1e3:g} ms ({n} steps); "
          f"numpy {np.__version__}, control {control.__version__}")

    # 1. ours
    simulate(scenario, controller)  # load / compile
    loop_times = []

    def ours():
        result = simulate(scenario, controller)
        loop_times.append(result.meta["wall_time_s"])
        return result
    t_ours, res = best_of(args.repeats, ours)
    loop_only = min(loop_times)
    print(f"ours (simulate, warm, logs {len(res.names)} signals every step): {t_ours * 1e3:8.1f} ms "
          f"(compiled loop alone {loop_only * 1e3:.1f} ms, {loop_only / n * 1e6:.2f} us/step)")

    # 3. scalar loop (PD only), checked against ours
    t_scalar = None
    if args.controller == "pd":
        x0, p, pn, r = scenario.initial_state(), scenario.plant.pack(), scenario.vehicle.pack(), scenario.reference.pack()
        log_x, log_u = np.empty((n + 1, L.NX)), np.empty((n + 1, 3))
        kp, kd = controller.k_p, controller.k_d
        scalar_loop(x0, p, pn, r, kp, kd, dt, n, log_x, log_u)
        t_scalar, done = best_of(args.repeats, lambda: scalar_loop(x0, p, pn, r, kp, kd, dt, n, log_x, log_u))
        ours_x = np.column_stack([res[name] for name in L.STATE_NAMES])
        diff_x = np.abs(log_x - ours_x).max()
        diff_u = np.abs(log_u - res.vector("u_x", "u_y", "u_z")).max()
        print(f"fully compiled scalar loop (logs x and u):          {t_scalar * 1e3:8.1f} ms "
              f"({t_scalar / n * 1e6:.2f} us/step); {done} steps, max |x - x_ours| = {diff_x:.1e}, "
              f"max |u - u_ours| = {diff_u:.1e} N m")

    # 2. python-control
    system, calls, x0 = closed_loop_nlsys(scenario, controller)
    horizon = min(args.pc_horizon, scenario.duration_s)
    timepts = np.arange(int(round(horizon / dt)) + 1) * dt
    calls[0] = 0
    t_pc, resp = best_of(min(args.repeats, 3), lambda: control.input_output_response(system, timepts, 0.0, x0))
    calls[0] //= min(args.repeats, 3)
    scale = scenario.duration_s / horizon
    continuous = simulate(scenario.replace(duration_s=horizon), controller, hold=False)
    diff_pc = np.abs(resp.states[:3].T - continuous.vector("gamma", "phi", "psi")).max()
    print(f"python-control input_output_response (RK45):         {t_pc * scale * 1e3:8.1f} ms"
          + (f" (measured over {horizon:g} s x {scale:g})" if scale != 1.0 else "")
          + f"; {calls[0]} right-hand-side calls, max |Omega - Omega_ours(hold=False)| = {diff_pc:.1e} rad")

    # the same, with the solver's step bounded by our step (not its default; for the record)
    fixed_h = min(args.pc_fixed_horizon, scenario.duration_s)
    fixed_pts = timepts[timepts <= fixed_h + 0.5 * dt]
    calls[0] = 0
    start = time.perf_counter()
    control.input_output_response(system, fixed_pts, 0.0, x0, solve_ivp_kwargs={"max_step": dt})
    t_fixed = (time.perf_counter() - start) * scenario.duration_s / fixed_pts[-1]
    print(f"python-control, RK45 with max_step = dt:             {t_fixed * 1e3:8.1f} ms "
          f"(measured over {fixed_pts[-1]:g} s, scaled; {calls[0]} calls)")

    print(f"ratio python-control / ours:  {t_pc * scale / t_ours:6.1f}x  (target >= 50x; "
          f"{t_fixed / t_ours:.0f}x at max_step = dt)")
    if t_scalar is not None:
        print(f"ratio ours / scalar loop:     {t_ours / t_scalar:6.1f}x  (target <= 4x)"
              f"  [compiled loop alone: {loop_only / t_scalar:.1f}x]")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
