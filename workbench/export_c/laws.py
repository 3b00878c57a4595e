"""The C text of each exported law, written once per law beside its compiled Python original.

A law is the body of two C functions over the exported arrays: ``output`` (the moment command
``u`` [N m] and the logged signals from the measurement ``y``, the controller states ``xc`` and
the time) and ``derivative`` (``dxc``). Both read the parameters ``pc`` and the nominal model
``pn`` from the generated parameter header, through the offsets of
:mod:`nonlinear.packed_arrays`. The C is a transcription of the compiled law, operation for
operation; :mod:`workbench.export_c.replay` checks it against the Python at every sample of a
logged run.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Law:
    """One exported law.

    Attributes
    ----------
    helpers : tuple of str
        The helpers of :mod:`workbench.export_c.c_helpers` it calls.
    output : str
        The body of ``output`` (C statements; ``y``, ``xc``, ``pc``, ``pn``, ``u``, ``sig`` and
        ``t`` in scope).
    derivative : str
        The body of ``derivative`` (``y``, ``xc``, ``u``, ``pc``, ``pn``, ``dxc``, ``t``).
    functions : str, optional
        The law's own ``static`` functions, written before ``output`` and ``derivative``.
    init : str, optional
        The body of ``init`` (``y0``, ``state``, ``pc``, ``pn`` in scope) for a law whose states
        start at the first measurement; empty: the states start at the exported ``xc(0)``.
    """

    helpers: tuple[str, ...]
    output: str
    derivative: str
    functions: str = ""
    init: str = ""


_PD_OUTPUT = """\
    const double roll = y[HMV_Y_OM], pitch = y[HMV_Y_OM + 1], d1 = y[HMV_Y_D1];
    const double w0 = y[HMV_Y_W], w1 = y[HMV_Y_W + 1], w2 = y[HMV_Y_W + 2];
    const double d1d = y[HMV_Y_D1D];
    const double kp = pc[@_C_K_P], kd = pc[@_C_K_D];
    const int fl = pc[@_C_FEEDBACK_LINEARISATION] != 0.0;
    const double on_grav = pn[HMV_P_ON_GRAV];
    double e1[3], J[9], dJ[3], msg[3], R[9], Rd[9], v[3];
    double dOm0, dOm1, dOm2, a0, a1, a2, u0, u1, u2;
    (void)t;
    (void)xc;
    e1[0] = roll - y[HMV_Y_OMC];
    e1[1] = pitch - y[HMV_Y_OMC + 1];
    e1[2] = y[HMV_Y_OM + 2] - y[HMV_Y_OMC + 2];
    inertia_terms(d1, pn, J, dJ);
    gravity_moment_terms(roll, pitch, d1, pn, msg);
    sig[@_S_E1] = e1[0];
    sig[@_S_E1 + 1] = e1[1];
    sig[@_S_E1 + 2] = e1[2];
    euler_rate_terms(roll, pitch, R);
    dOm0 = row_dot(R, 0, w0, w1, w2);
    dOm1 = row_dot(R, 1, w0, w1, w2);
    dOm2 = row_dot(R, 2, w0, w1, w2);
    a0 = -kp * e1[0] - kd * (dOm0 - y[HMV_Y_DOMC]);
    a1 = -kp * e1[1] - kd * (dOm1 - y[HMV_Y_DOMC + 1]);
    a2 = -kp * e1[2] - kd * (dOm2 - y[HMV_Y_DOMC + 2]);
    if (fl) {
        euler_rate_dot_terms(roll, pitch, dOm0, dOm1, Rd);
        a0 = a0 + y[HMV_Y_DDOMC] - row_dot(Rd, 0, w0, w1, w2);
        a1 = a1 + y[HMV_Y_DDOMC + 1] - row_dot(Rd, 1, w0, w1, w2);
        a2 = a2 + y[HMV_Y_DDOMC + 2] - row_dot(Rd, 2, w0, w1, w2);
    }
    cramer3(R, a0, a1, a2, v);
    u0 = row_dot(J, 0, v[0], v[1], v[2]);
    u1 = row_dot(J, 1, v[0], v[1], v[2]);
    u2 = row_dot(J, 2, v[0], v[1], v[2]);
    if (fl) {
        const double Jw0 = row_dot(J, 0, w0, w1, w2);
        const double Jw1 = row_dot(J, 1, w0, w1, w2);
        const double Jw2 = row_dot(J, 2, w0, w1, w2);
        /* Jdot omega with Jdot = diag(dJ) d1d, its zero entries kept (signed zeros) */
        const double z = 0.0 * d1d;
        const double jdw0 = dJ[0] * d1d * w0 + z * w1 + z * w2;
        const double jdw1 = z * w0 + dJ[1] * d1d * w1 + z * w2;
        const double jdw2 = z * w0 + z * w1 + dJ[2] * d1d * w2;
        u0 = u0 + (w1 * Jw2 - w2 * Jw1) + jdw0 - msg[0] * on_grav;
        u1 = u1 + (w2 * Jw0 - w0 * Jw2) + jdw1 - msg[1] * on_grav;
        u2 = u2 + (w0 * Jw1 - w1 * Jw0) + jdw2 - msg[2] * on_grav;
    }
    u[0] = u0;
    u[1] = u1;
    u[2] = u2;
"""

_NO_DERIVATIVE = """\
    (void)t;
    (void)y;
    (void)xc;
    (void)u;
    (void)pc;
    (void)pn;
    (void)dxc;
"""

#: PD, computed torque (nonlinear.controllers.pd); ``@`` stands for the controller's C prefix
PD = Law(
    (
        "row_dot",
        "euler_rate_terms",
        "euler_rate_dot_terms",
        "cramer3",
        "inertia_terms",
        "gravity_moment_terms",
    ),
    _PD_OUTPUT,
    _NO_DERIVATIVE,
)

_SCHEDULED_FUNCTIONS = """\
/* the design state x = [e1; e2; xi] of the scheduled feedback (lpv.controllers.scheduled) */
static void design_state(const double *y, const double *xi, double x[9])
{
    const double w0 = y[HMV_Y_W], w1 = y[HMV_Y_W + 1], w2 = y[HMV_Y_W + 2];
    double R[9];
    int i;
    euler_rate_terms(y[HMV_Y_OM], y[HMV_Y_OM + 1], R);
    for (i = 0; i < 3; i++) {
        x[i] = y[HMV_Y_OM + i] - y[HMV_Y_OMC + i];
        x[3 + i] = row_dot(R, i, w0, w1, w2) - y[HMV_Y_DOMC + i];
        x[6 + i] = xi[i];
    }
}

/* u_trim(sigma) and K(sigma) x from the schedule table (lpv.controllers.schedule) */
static void scheduled_terms(double sigma, const double x[9], const double *pc, double u_ff[3],
                            double u_fb[3])
{
    const double *gains = pc + @_C_GAINS;
    const double *trim_sigma = pc + @_C_TRIM_SWEEP_RAD;
    const double *trim_u = pc + @_C_TRIM_U_NM;
    double K[27];
    int i, j, k, region = 0, blended = 0;
    /* K(sigma): inside an overlap band the blend of its two regions, else the region's gain */
    for (k = 0; k < @_N_REGIONS - 1 && !blended; k++) {
        const double b = pc[@_C_BOUNDARIES_RAD + k];
        if (fabs(sigma - b) < pc[@_C_OVERLAP_RAD]) {
            const double w = blend_weight(sigma, b, pc[@_C_OVERLAP_RAD]);
            for (j = 0; j < 27; j++) {
                K[j] = w * gains[27 * k + j] + (1.0 - w) * gains[27 * (k + 1) + j];
            }
            blended = 1;
        } else if (sigma >= b) {
            region = k + 1;
        }
    }
    if (!blended) {
        for (j = 0; j < 27; j++) {
            K[j] = gains[27 * region + j];
        }
    }
    for (i = 0; i < 3; i++) {
        u_ff[i] = interp(sigma, trim_sigma, trim_u + i, @_N_TRIM, 3);
        u_fb[i] = 0.0;
        for (j = 0; j < 9; j++) {
            u_fb[i] += K[9 * i + j] * x[j];
        }
    }
}
"""

_SCHEDULED_COMMAND = """\
    for (i = 0; i < 3; i++) {
        u[i] = u_ff[i] + u_fb[i];
        sig[@_S_UFF + i] = u_ff[i];
        sig[@_S_UFB + i] = u_fb[i];
    }
    sig[@_S_SIGMA] = sigma;
"""

_SCHEDULED_OUTPUT = (
    """\
    const double sigma = y[HMV_Y_D1];
    double x[9], u_ff[3], u_fb[3];
    int i;
    (void)t;
    (void)pn;
    design_state(y, xc, x);
    scheduled_terms(sigma, x, pc, u_ff, u_fb);
"""
    + _SCHEDULED_COMMAND
)

_SCHEDULED_DERIVATIVE = """\
    int i;
    (void)t;
    (void)xc;
    (void)u;
    (void)pc;
    (void)pn;
    for (i = 0; i < 3; i++) {
        dxc[@_X_XI + i] = y[HMV_Y_OM + i] - y[HMV_Y_OMC + i];
    }
"""

#: the helpers of the scheduled laws
_SCHEDULED_HELPERS = ("row_dot", "euler_rate_terms", "blend_weight", "interp")

#: lpv_ref9, lqr, pdlf and lti_gains: the scheduled state feedback (lpv.controllers.scheduled,
#: lpv.controllers.lti_adapter.LtiGains, on the table of lpv.controllers.schedule)
SCHEDULED = Law(_SCHEDULED_HELPERS, _SCHEDULED_OUTPUT, _SCHEDULED_DERIVATIVE, _SCHEDULED_FUNCTIONS)

_SYSTEMS_FUNCTIONS = """\
/* the weight of each region's system at the sweep sigma (lpv.controllers.lti_adapter) */
static void point_weights(double sigma, const double *pc, double w[@_N_REGIONS])
{
    int j = 0, k;
    for (k = 0; k < @_N_REGIONS; k++) {
        w[k] = 0.0;
    }
    for (k = 0; k < @_N_REGIONS - 1; k++) {
        const double b = pc[@_C_BOUNDARIES_RAD + k];
        if (fabs(sigma - b) < pc[@_C_OVERLAP_RAD]) {
            const double lower = blend_weight(sigma, b, pc[@_C_OVERLAP_RAD]);
            w[k] = lower;
            w[k + 1] = 1.0 - lower;
            return;
        }
        if (sigma >= b) {
            j = k + 1;
        }
    }
    w[j] = 1.0;
}

/* sum_l M[n i + l] x[l]: row i of the row-major M (n columns) times x */
static double row_times(const double *M, int i, int n, const double *x)
{
    double acc = 0.0;
    int l;
    for (l = 0; l < n; l++) {
        acc += M[n * i + l] * x[l];
    }
    return acc;
}
"""

_SYSTEMS_OUTPUT = (
    """\
    const double sigma = y[HMV_Y_D1];
    const int m = @_N_SYSTEMS;
    double x[9], u_ff[3], u_fb[3], w[@_N_REGIONS];
    int i, j, k = @_C_MATRICES, s = 3;
    (void)t;
    (void)pn;
    design_state(y, xc, x);
    scheduled_terms(sigma, x, pc, u_ff, u_fb);
    point_weights(sigma, pc, w);
    for (j = 0; j < m; j++) {   /* du += w_j C_j x_j for the systems whose weight is not zero */
        const int n = (int)pc[@_C_ORDERS + j];
        const double *C = pc + k + n * n + 9 * n;
        if (w[j] != 0.0) {
            for (i = 0; i < 3; i++) {
                u_fb[i] = u_fb[i] + w[j] * row_times(C, i, n, xc + s);
            }
        }
        k += n * n + 9 * n + 3 * n;
        s += n;
    }
"""
    + _SCHEDULED_COMMAND
)

_SYSTEMS_DERIVATIVE = """\
    const int m = @_N_SYSTEMS;
    double x[9];
    int i, j, k = @_C_MATRICES, s = 3;
    (void)t;
    (void)u;
    (void)pn;
    for (i = 0; i < 3; i++) {
        dxc[@_X_XI + i] = y[HMV_Y_OM + i] - y[HMV_Y_OMC + i];
    }
    design_state(y, xc, x);
    for (j = 0; j < m; j++) {   /* x_j' = A_j x_j + B_j v */
        const int n = (int)pc[@_C_ORDERS + j];
        const double *A = pc + k, *B = pc + k + n * n;
        for (i = 0; i < n; i++) {
            dxc[s + i] = row_times(A, i, n, xc + s) + row_times(B, i, 9, x);
        }
        k += n * n + 9 * n + 3 * n;
        s += n;
    }
"""

_SYSTEMS_INIT = """\
    const double zero[3] = {0.0, 0.0, 0.0};
    const int m = @_N_SYSTEMS;
    double v0[9];
    int i, j, k = 0, s = 3;
    (void)pn;
    for (i = 0; i < 3; i++) {
        state->xc[@_X_XI + i] = 0.0;
    }
    design_state(y0, zero, v0);
    for (j = 0; j < m; j++) {   /* x_j(0) = -(A_j^-1 B_j) v(0), the table dc */
        const int n = (int)pc[@_C_ORDERS + j];
        for (i = 0; i < n; i++) {
            state->xc[s + i] = -row_times(dc + k, i, 9, v0);
        }
        k += 9 * n;
        s += n;
    }
"""

#: lti_systems: one continuous-time system per region, outputs blended by sweep
#: (lpv.controllers.lti_adapter.LtiSystems); its init reads the table ``dc`` of A_j^-1 B_j
SYSTEMS = Law(
    _SCHEDULED_HELPERS,
    _SYSTEMS_OUTPUT,
    _SYSTEMS_DERIVATIVE,
    _SCHEDULED_FUNCTIONS + "\n" + _SYSTEMS_FUNCTIONS,
    _SYSTEMS_INIT,
)

_PTADP_EVALUATE = """\
/* the switching term of channel i of the switching option (ptadp._switching_term): lambda
   sign(S) or sat(S / width) (law 0), lambda sat(S / (layer lambda)) (1), the implicit
   clip(S / h, -lambda, lambda) (2), super-twisting alpha |S|^(1/2) sign(S) + z (3) */
static double switching_term(double S_i, double lam_i, double z_i, const double *pc)
{
    const double law = pc[@_C_SWITCHING_LAW];
    if (law == 0.0) {
        return lam_i * switch_term(S_i, pc[@_C_WIDTH]);
    }
    if (law == 1.0) {
        return lam_i * switch_term(S_i, pc[@_C_LAYER] * lam_i);
    }
    if (law == 2.0) {
        return py_min(lam_i, py_max(-lam_i, S_i / pc[@_C_COMPUTER_SAMPLE_TIME_S]));
    }
    return pc[@_C_ST_ALPHA] * copysign(sqrt(fabs(S_i)), S_i) + z_i;
}

/* the sliding-mode part at one measurement (ptadp._surface with its switching term): S, chi,
   Lambda, U_s, B = R J^-1, B^-1 = J R^-1 and Upsilon */
static void ptadp_surface(const double *y, const double *lam, const double z[3], const double *pc,
                          const double *pn, double S[3], double chi[3], double Lam[3],
                          double U_s[3], double B[9], double Binv[9], double *ups)
{
    const double roll = y[HMV_Y_OM], pitch = y[HMV_Y_OM + 1], yaw = y[HMV_Y_OM + 2];
    const double w0 = y[HMV_Y_W], w1 = y[HMV_Y_W + 1], w2 = y[HMV_Y_W + 2];
    const double d1 = y[HMV_Y_D1], d1d = y[HMV_Y_D1D];
    const double k = pc[@_C_K], q = pc[@_C_Q_ALPHA], eps = pc[@_C_EPS], m = pc[@_C_M];
    const double on_grav = pn[HMV_P_ON_GRAV];
    double J[9], dJ[3], Msg[3], R[9], Rd[9], Jinv[9], Rinv[9];
    double dOm[3], Rdw[3], Jw[3], rhs[3], G;
    int i;
    inertia_terms(d1, pn, J, dJ);
    gravity_moment_terms(roll, pitch, d1, pn, Msg);
    euler_rate_terms(roll, pitch, R);
    for (i = 0; i < 3; i++) {
        dOm[i] = row_dot(R, i, w0, w1, w2);
    }
    euler_rate_dot_terms(roll, pitch, dOm[0], dOm[1], Rd);
    for (i = 0; i < 3; i++) {
        Rdw[i] = row_dot(Rd, i, w0, w1, w2);
        Jw[i] = row_dot(J, i, w0, w1, w2);
    }
    inverse3(J, Jinv);
    product3(R, Jinv, B);
    rhs[0] = -(w1 * Jw[2] - w2 * Jw[1]) + on_grav * Msg[0] - d1d * (dJ[0] * w0);
    rhs[1] = -(w2 * Jw[0] - w0 * Jw[2]) + on_grav * Msg[1] - d1d * (dJ[1] * w1);
    rhs[2] = -(w0 * Jw[1] - w1 * Jw[0]) + on_grav * Msg[2] - d1d * (dJ[2] * w2);
    for (i = 0; i < 3; i++) {
        const double e1 = (i == 0 ? roll : i == 1 ? pitch : yaw) - y[HMV_Y_OMC + i];
        const double e2 = dOm[i] - y[HMV_Y_DOMC + i];
        const double F = (Rdw[i] + B[3 * i] * rhs[0] + B[3 * i + 1] * rhs[1]
                          + B[3 * i + 2] * rhs[2] - y[HMV_Y_DDOMC + i]);
        double hv, hp;
        h_and_prime(e1, k, q, eps, &hv, &hp);
        chi[i] = e2 == 0.0 ? 0.0 : (0.5 + hp) * e2;
        S[i] = e2 + 0.5 * e1 + hv;
        Lam[i] = chi[i] + F;
    }
    reaching_gain(norm3(S), k, m, &G, ups);
    for (i = 0; i < 3; i++) {
        U_s[i] = -G * S[i] - Lam[i] - switching_term(S[i], lam[i], z[i], pc);
    }
    inverse3(R, Rinv);
    product3(J, Rinv, Binv);
}

/* the measurement with its attitude and body rates predicted horizon [s] ahead by the nominal
   model driven by the moment u [N m] (ptadp._predicted) */
static void predicted(const double *y, const double u[3], double horizon, const double *pn,
                      double out[HMV_NY])
{
    const double roll = y[HMV_Y_OM], pitch = y[HMV_Y_OM + 1], yaw = y[HMV_Y_OM + 2];
    const double w0 = y[HMV_Y_W], w1 = y[HMV_Y_W + 1], w2 = y[HMV_Y_W + 2];
    const double d1 = y[HMV_Y_D1], d1d = y[HMV_Y_D1D];
    const double on_grav = pn[HMV_P_ON_GRAV];
    double J[9], dJ[3], Msg[3], Ji[9], R[9], Jw[3], rhs[3], p[3], a[3];
    int i;
    inertia_terms(d1, pn, J, dJ);
    gravity_moment_terms(roll, pitch, d1, pn, Msg);
    for (i = 0; i < 3; i++) {
        Jw[i] = row_dot(J, i, w0, w1, w2);
    }
    rhs[0] = -(w1 * Jw[2] - w2 * Jw[1]) + on_grav * Msg[0] - d1d * (dJ[0] * w0) + u[0];
    rhs[1] = -(w2 * Jw[0] - w0 * Jw[2]) + on_grav * Msg[1] - d1d * (dJ[1] * w1) + u[1];
    rhs[2] = -(w0 * Jw[1] - w1 * Jw[0]) + on_grav * Msg[2] - d1d * (dJ[2] * w2) + u[2];
    inverse3(J, Ji);
    p[0] = w0 + horizon * row_dot(Ji, 0, rhs[0], rhs[1], rhs[2]);
    p[1] = w1 + horizon * row_dot(Ji, 1, rhs[0], rhs[1], rhs[2]);
    p[2] = w2 + horizon * row_dot(Ji, 2, rhs[0], rhs[1], rhs[2]);
    euler_rate_terms(roll, pitch, R);
    a[0] = 0.5 * (w0 + p[0]);
    a[1] = 0.5 * (w1 + p[1]);
    a[2] = 0.5 * (w2 + p[2]);
    for (i = 0; i < HMV_NY; i++) {
        out[i] = y[i];
    }
    out[HMV_Y_OM] = roll + horizon * row_dot(R, 0, a[0], a[1], a[2]);
    out[HMV_Y_OM + 1] = pitch + horizon * row_dot(R, 1, a[0], a[1], a[2]);
    out[HMV_Y_OM + 2] = yaw + horizon * row_dot(R, 2, a[0], a[1], a[2]);
    for (i = 0; i < 3; i++) {
        out[HMV_Y_W + i] = p[i];
    }
}

/* the whole evaluation at one measurement (nonlinear.controllers.ptadp._evaluate, and
   _evaluate_variant for the settings of the switching, delay-compensation and low-pass options;
   z and M_f are states only in the variants that declare them, @_NXC > 33) */
static void ptadp_evaluate(const double *y, const double *xc, const double *pc, const double *pn,
                           double u[3], double sig[@_NSIG], double dxc[@_NXC])
{
    const double xi = pc[@_C_XI], sS = pc[@_C_S_S], sM = pc[@_C_S_M];
    const double pred = pc[@_C_DELAY_COMPENSATION_S], lp = pc[@_C_LOWPASS_RATE];
    const double *lam = xc + @_X_LAM, *W_a = xc + @_X_WA, *W_c = xc + @_X_WC;
    const double zero[3] = {0.0, 0.0, 0.0};
    const double *z = zero, *M_f = zero;
    const double *at = y;
    double S[3], chi[3], Lam[3], U_s[3], B[9], Binv[9], ups, M_rl[3] = {0.0, 0.0, 0.0};
    double y_pred[HMV_NY], v[3], U_rl[3], dW_a[15], dW_c[15], delta = 0.0, na = 0.0, nc = 0.0;
    int i, j;
#if @_NXC > 33
    z = xc + @_X_Z;
    M_f = xc + @_X_MF;
#endif
    if (pred > 0.0) {   /* delay compensation: the law evaluated at the predicted measurement */
        double applied[3];
        for (i = 0; i < 3; i++) {
            applied[i] = M_f[i];
        }
        if (lp == 0.0) {   /* the sliding-mode part's command at the measurement as read */
            ptadp_surface(y, lam, z, pc, pn, S, chi, Lam, U_s, B, Binv, &ups);
            for (i = 0; i < 3; i++) {
                applied[i] = row_dot(Binv, i, U_s[0], U_s[1], U_s[2]);
            }
        }
        predicted(y, applied, pred, pn, y_pred);
        at = y_pred;
    }
    ptadp_surface(at, lam, z, pc, pn, S, chi, Lam, U_s, B, Binv, &ups);
    for (j = 0; j < 15; j++) {
        dW_a[j] = 0.0;
        dW_c[j] = 0.0;
    }
    if (pc[@_C_ADP] != 0.0) {
        const double sSM = sS * sM;
        const double r[3] = {pc[@_C_R], pc[@_C_R + 4], pc[@_C_R + 8]}; /* the diagonal of R */
        double x[3], Bt[9], drift[3], Mt[3];
        for (j = 0; j < 9; j++) {
            Bt[j] = sSM * B[j];
        }
        for (i = 0; i < 3; i++) {
            x[i] = sS * S[i];
            drift[i] = sS * (U_s[i] + Lam[i]);
        }
        paper_weight_rates(x, Bt, drift, pc + @_C_Q, r, pc[@_C_L] / sM, W_a, W_c, pc + @_C_A1,
                           pc + @_C_A2, pc[@_C_P_A], pc[@_C_P_C], pc[@_C_TAU], pc[@_C_W_A],
                           pc[@_C_W_C], Mt, &delta, dW_a, dW_c);
        for (i = 0; i < 3; i++) {
            M_rl[i] = sM * Mt[i];
        }
    }
    for (i = 0; i < 3; i++) {   /* the gain projection of eq. 46, rho = B M_RL */
        const double rho = row_dot(B, i, M_rl[0], M_rl[1], M_rl[2]);
        const double a = 0.5 * ups * S[i];
        v[i] = py_max(0.0, -rho * a / (a * a + xi));
        U_rl[i] = -v[i] * a;
    }
    for (i = 0; i < 3; i++) {
        u[i] = row_dot(Binv, i, U_s[0] + U_rl[0], U_s[1] + U_rl[1], U_s[2] + U_rl[2]);
    }
    for (j = 0; j < 15; j++) {
        na += W_a[j] * W_a[j];
        nc += W_c[j] * W_c[j];
    }
    for (i = 0; i < 3; i++) {
        sig[@_S_S + i] = S[i];
        sig[@_S_CHI + i] = chi[i];
        sig[@_S_V + i] = v[i];
        sig[@_S_MRL + i] = M_rl[i];
        sig[@_S_URL + i] = row_dot(Binv, i, U_rl[0], U_rl[1], U_rl[2]);
        sig[@_S_US + i] = row_dot(Binv, i, U_s[0], U_s[1], U_s[2]);
        dxc[@_X_LAM + i] = pc[@_C_C + i] * fabs(S[i]);
    }
    sig[@_S_UPS] = ups;
    sig[@_S_HJB] = delta;
    sig[@_S_NWA] = sqrt(na);
    sig[@_S_NWC] = sqrt(nc);
    for (j = 0; j < 15; j++) {
        dxc[@_X_WA + j] = dW_a[j];
        dxc[@_X_WC + j] = dW_c[j];
    }
#if @_NXC > 33
    for (i = 0; i < 3; i++) {   /* dz/dt = beta sign(S) (super-twisting; beta = 0 otherwise) */
        dxc[@_X_Z + i] = pc[@_C_ST_BETA] * switch_term(S[i], 0.0);
        dxc[@_X_MF + i] = 0.0;
    }
#endif
    if (lp > 0.0) {   /* the low-passed moment is the command; dM_f/dt = a (u - M_f) */
        for (i = 0; i < 3; i++) {
#if @_NXC > 33
            dxc[@_X_MF + i] = lp * (u[i] - M_f[i]);
#endif
            u[i] = M_f[i];
        }
    }
}
"""

_PTADP_OUTPUT = """\
    double dxc[@_NXC];
    (void)t;
    ptadp_evaluate(y, xc, pc, pn, u, sig, dxc);
"""

_PTADP_DERIVATIVE = """\
    double u_unused[3], sig[@_NSIG];
    (void)t;
    (void)u;
    ptadp_evaluate(y, xc, pc, pn, u_unused, sig, dxc);
"""

#: PT-ADP, the paper's controller (nonlinear.controllers.ptadp)
PTADP = Law(
    (
        "row_dot",
        "euler_rate_terms",
        "euler_rate_dot_terms",
        "inertia_terms",
        "gravity_moment_terms",
        "inverse3",
        "product3",
        "sliding",
        "adp",
    ),
    _PTADP_OUTPUT,
    _PTADP_DERIVATIVE,
    _PTADP_EVALUATE,
)

_ESOFT_FUNCTIONS = """\
/* |x|^eta sign(x) (nonlinear.eso.sig) */
static double sig_power(double x, double eta)
{
    return copysign(pow(fabs(x), eta), x);
}

/* Han's fal (nonlinear.eso.fal) */
static double fal(double x, double theta, double delta)
{
    if (fabs(x) <= delta) {
        return x / pow(delta, 1.0 - theta);
    }
    return copysign(pow(fabs(x), theta), x);
}

/* the tracking differentiator (nonlinear.eso.td_rhs) */
static void td_rhs(double y1, double y2, double v, double r, double kappa1, double kappa2,
                   double tau, double *d1, double *d2)
{
    *d1 = y2;
    *d2 = -r * r * (kappa1 * sig_power(y1 - v, tau)
                    + kappa2 * sig_power(y2 / r, 2.0 * tau / (1.0 + tau)));
}

/* the extended state observer (nonlinear.eso.eso_rhs) */
static void eso_rhs(double z1, double z2, double x, double b, double beta1, double beta2,
                    double theta, double delta, double *d1, double *d2)
{
    const double f = fal(z1 - x, theta, delta);
    *d1 = z2 + b - beta1 * f;
    *d2 = -beta2 * f;
}

/* the attitude loop's rate command omega_c (nonlinear.controllers.esoft._rate_command) */
static void rate_command(const double *y, const double *xc, const double *pc, const double R[9],
                         double omega_c[3])
{
    const double eta = pc[@_C_ETA], k1 = pc[@_C_KAPPA_1], k2 = pc[@_C_KAPPA_2];
    double a[3];
    int i;
    for (i = 0; i < 3; i++) {
        const double e = y[HMV_Y_OM + i] - y[HMV_Y_OMC + i];
        a[i] = xc[@_X_A2 + i] - k1 * sig_power(e, eta) - k2 * e - xc[@_X_ZO2 + i];
    }
    cramer3(R, a[0], a[1], a[2], omega_c);
}

/* omega x J omega */
static void gyroscopic(const double J[9], const double w[3], double out[3])
{
    const double Jw0 = row_dot(J, 0, w[0], w[1], w[2]);
    const double Jw1 = row_dot(J, 1, w[0], w[1], w[2]);
    const double Jw2 = row_dot(J, 2, w[0], w[1], w[2]);
    out[0] = w[1] * Jw2 - w[2] * Jw1;
    out[1] = w[2] * Jw0 - w[0] * Jw2;
    out[2] = w[0] * Jw1 - w[1] * Jw0;
}
"""

_ESOFT_OUTPUT = """\
    const double *omega = y + HMV_Y_W;
    const double eta = pc[@_C_ETA], k3 = pc[@_C_KAPPA_3], k4 = pc[@_C_KAPPA_4];
    double R[9], J[9], dJ[3], omega_c[3], a[3], gyro[3];
    int i;
    (void)t;
    euler_rate_terms(y[HMV_Y_OM], y[HMV_Y_OM + 1], R);
    rate_command(y, xc, pc, R, omega_c);
    inertia_terms(y[HMV_Y_D1], pn, J, dJ);
    for (i = 0; i < 3; i++) {
        const double e = omega[i] - omega_c[i];
        a[i] = xc[@_X_B2 + i] - k3 * sig_power(e, eta) - k4 * e - xc[@_X_ZW2 + i];
        sig[@_S_OMC + i] = omega_c[i];
        sig[@_S_EW + i] = e;
    }
    gyroscopic(J, omega, gyro);
    for (i = 0; i < 3; i++) {
        sig[@_S_DHAT + i] = row_dot(J, i, xc[@_X_ZW2], xc[@_X_ZW2 + 1], xc[@_X_ZW2 + 2]);
        u[i] = row_dot(J, i, a[0], a[1], a[2]) + gyro[i];
    }
"""

_ESOFT_DERIVATIVE = """\
    const double *omega = y + HMV_Y_W;
    const double r_z = pc[@_C_R_Z], kz1 = pc[@_C_KAPPA_Z1], kz2 = pc[@_C_KAPPA_Z2];
    const double tau = pc[@_C_TAU], r_om = pc[@_C_R_OMEGA];
    const double th_att = pc[@_C_THETA_ATT], de_att = pc[@_C_DELTA_ATT];
    const double th_rate = pc[@_C_THETA_RATE], de_rate = pc[@_C_DELTA_RATE];
    double R[9], J[9], dJ[3], omega_c[3], gyro[3], b[3];
    int i;
    (void)t;
    euler_rate_terms(y[HMV_Y_OM], y[HMV_Y_OM + 1], R);
    rate_command(y, xc, pc, R, omega_c);
    inertia_terms(y[HMV_Y_D1], pn, J, dJ);
    gyroscopic(J, omega, gyro);
    cramer3(J, u[0] - gyro[0], u[1] - gyro[1], u[2] - gyro[2], b);
    for (i = 0; i < 3; i++) {
        const double Rw = R[3 * i] * omega[0] + R[3 * i + 1] * omega[1] + R[3 * i + 2] * omega[2];
        td_rhs(xc[@_X_A1 + i], xc[@_X_A2 + i], y[HMV_Y_OMC + i], r_om, kz1, kz2, tau,
               &dxc[@_X_A1 + i], &dxc[@_X_A2 + i]);
        eso_rhs(xc[@_X_ZO1 + i], xc[@_X_ZO2 + i], y[HMV_Y_OM + i], Rw, pc[@_C_BETA_ATT1 + i],
                pc[@_C_BETA_ATT2 + i], th_att, de_att, &dxc[@_X_ZO1 + i], &dxc[@_X_ZO2 + i]);
        td_rhs(xc[@_X_B1 + i], xc[@_X_B2 + i], omega_c[i], r_z, kz1, kz2, tau,
               &dxc[@_X_B1 + i], &dxc[@_X_B2 + i]);
        eso_rhs(xc[@_X_ZW1 + i], xc[@_X_ZW2 + i], omega[i], b[i], pc[@_C_BETA_RATE1 + i],
                pc[@_C_BETA_RATE2 + i], th_rate, de_rate, &dxc[@_X_ZW1 + i], &dxc[@_X_ZW2 + i]);
    }
"""

_ESOFT_INIT = """\
    double R[9];
    int i;
    (void)pn;
    for (i = 0; i < @_NXC; i++) {
        state->xc[i] = 0.0;
    }
    for (i = 0; i < 3; i++) {
        state->xc[@_X_A1 + i] = y0[HMV_Y_OMC + i];
        state->xc[@_X_A2 + i] = y0[HMV_Y_DOMC + i];
        state->xc[@_X_ZO1 + i] = y0[HMV_Y_OM + i];
        state->xc[@_X_ZW1 + i] = y0[HMV_Y_W + i];
    }
    euler_rate_terms(y0[HMV_Y_OM], y0[HMV_Y_OM + 1], R);
    rate_command(y0, state->xc, pc, R, state->xc + @_X_B1);
"""

#: ESO-FT, ref [13]'s observers with finite-time cascade control (nonlinear.controllers.esoft)
ESOFT = Law(
    ("row_dot", "euler_rate_terms", "cramer3", "inertia_terms"),
    _ESOFT_OUTPUT,
    _ESOFT_DERIVATIVE,
    _ESOFT_FUNCTIONS,
    _ESOFT_INIT,
)
