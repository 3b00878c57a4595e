"""C transcriptions of the compiled helpers of the plant and of the schedules.

The plant's are those of :mod:`nonlinear.plant`, the schedules' those of
:mod:`lpv.controllers.schedule`. Each is the same products and sums, in the same order, as its
Python original (C and Python share the precedence and left-to-right grouping of ``+ - * /`` and
unary minus), so that with the floating-point contraction off (``-ffp-contract=off``, the default of
``-std=c99``) they give the same bits. A law names the helpers it calls; only those are written (an
unused ``static`` function would be a warning).
"""

from __future__ import annotations

#: helper name -> (the helpers it calls, its C definition)
HELPERS = {
    "row_dot": (
        (),
        """\
/* row i of the row-major 3x3 A times (x0, x1, x2) (nonlinear.plant.row_dot) */
static double row_dot(const double A[9], int i, double x0, double x1, double x2)
{
    return A[3 * i] * x0 + A[3 * i + 1] * x1 + A[3 * i + 2] * x2;
}
""",
    ),
    "euler_rate_terms": (
        (),
        """\
/* R(Omega): dOmega/dt = R omega, 3-2-1 angles (nonlinear.plant.euler_rate_terms) */
static void euler_rate_terms(double roll, double pitch, double R[9])
{
    const double sg = sin(roll), cg = cos(roll);
    const double tp = tan(pitch), cp = cos(pitch);
    R[0] = 1.0; R[1] = sg * tp; R[2] = cg * tp;
    R[3] = 0.0; R[4] = cg; R[5] = -sg;
    R[6] = 0.0; R[7] = sg / cp; R[8] = cg / cp;
}
""",
    ),
    "euler_rate_dot_terms": (
        (),
        """\
/* dR/dt along (droll, dpitch) (nonlinear.plant.euler_rate_dot_terms) */
static void euler_rate_dot_terms(double roll, double pitch, double droll, double dpitch,
                                 double Rd[9])
{
    const double sg = sin(roll), cg = cos(roll);
    const double sp = sin(pitch), cp = cos(pitch);
    const double tp = sp / cp, sec2 = 1.0 / (cp * cp);
    Rd[0] = 0.0;
    Rd[1] = cg * droll * tp + sg * sec2 * dpitch;
    Rd[2] = -sg * droll * tp + cg * sec2 * dpitch;
    Rd[3] = 0.0; Rd[4] = -sg * droll; Rd[5] = -cg * droll;
    Rd[6] = 0.0;
    Rd[7] = (cg * droll * cp + sg * sp * dpitch) * sec2;
    Rd[8] = (-sg * droll * cp + cg * sp * dpitch) * sec2;
}
""",
    ),
    "cramer3": (
        (),
        """\
/* x = A^-1 b by Cramer's rule (nonlinear.plant.cramer3) */
static void cramer3(const double a[9], double b0, double b1, double b2, double x[3])
{
    const double c00 = a[4] * a[8] - a[5] * a[7];
    const double c01 = a[5] * a[6] - a[3] * a[8];
    const double c02 = a[3] * a[7] - a[4] * a[6];
    const double det = a[0] * c00 + a[1] * c01 + a[2] * c02;
    const double c10 = a[2] * a[7] - a[1] * a[8];
    const double c11 = a[0] * a[8] - a[2] * a[6];
    const double c12 = a[1] * a[6] - a[0] * a[7];
    const double c20 = a[1] * a[5] - a[2] * a[4];
    const double c21 = a[2] * a[3] - a[0] * a[5];
    const double c22 = a[0] * a[4] - a[1] * a[3];
    x[0] = (c00 * b0 + c10 * b1 + c20 * b2) / det;
    x[1] = (c01 * b0 + c11 * b1 + c21 * b2) / det;
    x[2] = (c02 * b0 + c12 * b1 + c22 * b2) / det;
}
""",
    ),
    "inertia_terms": (
        (),
        """\
/* J(delta_1) row-major and the diagonal of dJ/d delta_1 (nonlinear.plant.inertia_terms) */
static void inertia_terms(double delta1, const double p[HMV_NP], double J[9], double dJ[3])
{
    const double s = sin(delta1), c = cos(delta1);
    const double s1x = p[HMV_P_XP] - p[HMV_P_LW] * s;
    const double s1y = p[HMV_P_YP] + p[HMV_P_LW] * c;
    const double m1 = p[HMV_P_M1], irod = p[HMV_P_IROD], lw = p[HMV_P_LW];
    const double j1x = m1 * s1y * s1y + irod * c * c;
    const double j1y = m1 * s1x * s1x + irod * s * s;
    const double dj1x = 2.0 * m1 * s1y * (-lw * s) - 2.0 * irod * c * s;
    const double dj1y = 2.0 * m1 * s1x * (-lw * c) + 2.0 * irod * s * c;
    const int f = HMV_P_JF;
    J[0] = p[f] + 2.0 * j1x; J[1] = p[f + 1]; J[2] = p[f + 2];
    J[3] = p[f + 3]; J[4] = p[f + 4] + 2.0 * j1y; J[5] = p[f + 5];
    J[6] = p[f + 6]; J[7] = p[f + 7]; J[8] = p[f + 8] + 2.0 * (j1x + j1y);
    dJ[0] = 2.0 * dj1x; dJ[1] = 2.0 * dj1y; dJ[2] = 2.0 * (dj1x + dj1y);
}
""",
    ),
    "gravity_moment_terms": (
        (),
        """\
/* M_SG, the centre-of-mass-shift moment [N m] (nonlinear.plant.gravity_moment_terms) */
static void gravity_moment_terms(double roll, double pitch, double delta1,
                                 const double p[HMV_NP], double msg[3])
{
    const double s1x = p[HMV_P_XP] - p[HMV_P_LW] * sin(delta1);
    const double mrx = p[HMV_P_S0X] * p[HMV_P_M0] + 2.0 * s1x * p[HMV_P_M1];
    const double mrz = p[HMV_P_S0Z] * p[HMV_P_M0];
    const double g = p[HMV_P_GRAV];
    const double cp = cos(pitch);
    const double gx = -g * sin(pitch), gy = g * cp * sin(roll), gz = g * cp * cos(roll);
    msg[0] = -mrz * gy;
    msg[1] = mrz * gx - mrx * gz;
    msg[2] = mrx * gy;
}
""",
    ),
    "blend_weight": (
        (),
        """\
/* weight of the lower region's gain in the band around a boundary (lpv.controllers.schedule) */
static double blend_weight(double sigma, double boundary, double overlap)
{
    double w;
    if (overlap <= 0.0) {
        return sigma < boundary ? 1.0 : 0.0;
    }
    w = (boundary + overlap - sigma) / (2.0 * overlap);
    w = w > 0.0 ? w : 0.0;
    return w < 1.0 ? w : 1.0;
}
""",
    ),
    "interp": (
        (),
        """\
/* f(x) linear in the table (xp, fp) of n increasing points, held beyond its ends: NumPy's and
   numba's np.interp rule, its non-finite fall-backs included */
static double interp(double x, const double *xp, const double *fp, int n, int stride)
{
    int j = 0;
    double slope, value;
    if (n == 1 || isnan(x)) {
        return n == 1 ? fp[0] : x;
    }
    if (x > xp[n - 1]) {
        return fp[(n - 1) * stride];
    }
    if (x < xp[0]) {
        return fp[0];
    }
    while (j + 1 < n && x >= xp[j + 1]) {
        j++;
    }
    if (j == n - 1 || xp[j] == x) {
        return fp[j * stride];
    }
    slope = (fp[(j + 1) * stride] - fp[j * stride]) / (xp[j + 1] - xp[j]);
    value = slope * (x - xp[j]) + fp[j * stride];
    if (isnan(value)) {
        value = slope * (x - xp[j + 1]) + fp[(j + 1) * stride];
        if (isnan(value) && fp[j * stride] == fp[(j + 1) * stride]) {
            value = fp[j * stride];
        }
    }
    return value;
}
""",
    ),
    "py_max": (
        (),
        """\
/* Python's max(a, b) and min(a, b): the first unless the second is larger (smaller) */
static double py_max(double a, double b)
{
    return b > a ? b : a;
}

static double py_min(double a, double b)
{
    return b < a ? b : a;
}
""",
    ),
    "inverse3": (
        (),
        """\
/* A^-1 by cofactors (nonlinear.controllers.ptadp._inverse3) */
static void inverse3(const double A[9], double out[9])
{
    const double c00 = A[4] * A[8] - A[5] * A[7];
    const double c01 = A[5] * A[6] - A[3] * A[8];
    const double c02 = A[3] * A[7] - A[4] * A[6];
    const double inv_det = 1.0 / (A[0] * c00 + A[1] * c01 + A[2] * c02);
    out[0] = c00 * inv_det;
    out[1] = (A[2] * A[7] - A[1] * A[8]) * inv_det;
    out[2] = (A[1] * A[5] - A[2] * A[4]) * inv_det;
    out[3] = c01 * inv_det;
    out[4] = (A[0] * A[8] - A[2] * A[6]) * inv_det;
    out[5] = (A[2] * A[3] - A[0] * A[5]) * inv_det;
    out[6] = c02 * inv_det;
    out[7] = (A[1] * A[6] - A[0] * A[7]) * inv_det;
    out[8] = (A[0] * A[4] - A[1] * A[3]) * inv_det;
}
""",
    ),
    "product3": (
        ("row_dot",),
        """\
/* A B of 3x3 matrices (nonlinear.controllers.ptadp._product) */
static void product3(const double A[9], const double B[9], double out[9])
{
    int i;
    for (i = 0; i < 3; i++) {
        out[3 * i] = row_dot(A, i, B[0], B[3], B[6]);
        out[3 * i + 1] = row_dot(A, i, B[1], B[4], B[7]);
        out[3 * i + 2] = row_dot(A, i, B[2], B[5], B[8]);
    }
}
""",
    ),
    "sliding": (
        ("py_max",),
        """\
/* math.pi */
#define M_PI_VALUE 3.141592653589793

/* arctan(z) / z for z >= 0 (nonlinear.sliding._arctan_ratio) */
static double arctan_ratio(double z)
{
    if (z < 1e-8) {
        return 1.0 - z * z / 3.0;
    }
    return atan(z) / z;
}

/* (tanh(x) / x, sech^2(x)) for x >= 0 (nonlinear.sliding._tanh_parts) */
static void tanh_parts(double x, double *T, double *sech2)
{
    const double em = expm1(-2.0 * x);
    *sech2 = 4.0 * (1.0 + em) / ((2.0 + em) * (2.0 + em));
    *T = x < 1e-8 ? 1.0 - x * x / 3.0 : -em / ((2.0 + em) * x);
}

/* (h(e), h'(e)) of the surface term (nonlinear.sliding.h_and_prime) */
static void h_and_prime(double e, double k, double q, double eps, double *hv, double *hp)
{
    double z, g, r, a, a2, a2e, x, T, sech2, den, k2e2;
    if (e == 0.0) {
        const double p = 4.0 * q - 2.0;
        *hv = 0.0;
        if (p > 0.0) {
            *hp = 0.0;
        } else if (p == 0.0) {
            *hp = pow(k / M_PI_VALUE, 2.0 * q) * (4.0 * q - 1.0) / eps;
        } else {
            *hp = INFINITY;
        }
        return;
    }
    z = 0.5 * k * e * e;
    g = arctan_ratio(z);
    r = fabs(e);
    if (r > 1e-100) {
        a = pow(k / M_PI_VALUE * g * r * r, q);
        a2 = (a / r) * (a / r);
        a2e = a2 * r;
    } else {
        const double lcg = log(k / M_PI_VALUE * g);
        const double lr = log(r);
        a = exp(q * (lcg + 2.0 * lr));
        a2 = exp(2.0 * q * lcg + (4.0 * q - 2.0) * lr);
        a2e = exp(2.0 * q * lcg + (4.0 * q - 1.0) * lr);
    }
    x = a / eps;
    tanh_parts(x, &T, &sech2);
    den = g * (1.0 + z * z);
    k2e2 = k * k * e * e;
    *hv = T * copysign(a2e, e) / eps + a * e * (0.5 + 0.25 * k2e2);
    *hp = (a2 / eps * (2.0 * q * (T + sech2) / den - T)
           + a * (2.0 * q * (0.5 + 0.25 * k2e2) / den + 0.5 + 0.75 * k2e2));
}

/* the Euclidean norm of a 3-vector without under- or overflow (nonlinear.sliding.norm) */
static double norm3(const double S[3])
{
    double big = 0.0, acc = 0.0;
    int i;
    for (i = 0; i < 3; i++) {
        big = py_max(big, fabs(S[i]));
    }
    if (big == 0.0 || !isfinite(big)) {
        return big;
    }
    for (i = 0; i < 3; i++) {
        acc += (S[i] / big) * (S[i] / big);
    }
    return big * sqrt(acc);
}

/* (G, Upsilon) at ||S|| = n (nonlinear.sliding.reaching_gain, with _alpha_parts) */
static void reaching_gain(double n, double k, double m, double *G, double *ups)
{
    double z, g, cg, alpha, alpha_over_n;
    if (n == 0.0) {
        *G = 0.0;
        *ups = 0.0;
        return;
    }
    z = 0.5 * k * n * n;
    g = arctan_ratio(z);
    cg = pow(k / M_PI_VALUE * g, m);
    alpha = cg * pow(fabs(n), 2.0 * m);
    alpha_over_n = copysign(cg * pow(fabs(n), 2.0 * m - 1.0), n);
    *G = alpha_over_n / n + alpha * (0.5 + 0.25 * k * k * n * n);
    *ups = alpha;
}

/* sign(s), or sat(s / width) for width > 0 (nonlinear.sliding.switch) */
static double switch_term(double s, double width)
{
    if (width > 0.0) {
        return py_min(1.0, py_max(-1.0, s / width));
    }
    return s == 0.0 ? 0.0 : copysign(1.0, s);
}
""",
    ),
    "adp": (
        (),
        """\
/* x artanh(x) + ln(1 - x^2) / 2 (nonlinear.adp._half_entropy) */
static double half_entropy(double x)
{
    const double a = fabs(x);
    if (a < 0.1) {
        const double x2 = x * x;
        double acc = 0.0, p = x2;
        int n;
        for (n = 1; n < 10; n++) {
            acc += p / (2.0 * n * (2.0 * n - 1.0));
            p *= x2;
        }
        return acc;
    }
    if (a >= 1.0) {
        return a == 1.0 ? log(2.0) : NAN;
    }
    return 0.5 * ((1.0 + a) * log1p(a) + (1.0 - a) * log1p(-a));
}

/* one channel's input cost 2 l^2 r_i f(M_i / l) (nonlinear.adp._input_cost_term) */
static double input_cost_term(double M_i, double l, double r_i)
{
    return 2.0 * l * l * r_i * half_entropy(M_i / l);
}

/* d/dS_i of the channel's 5 basis functions (nonlinear.adp._paper_slopes) */
static void paper_slopes(double s, double g[5])
{
    const double t = tanh(s);
    const double sech2 = 1.0 - t * t;
    g[0] = 1.0;
    g[1] = 2.0 * s;
    g[2] = 3.0 * s * s;
    g[3] = sech2;
    g[4] = t + s * sech2;
}

/* sum_q g[q] W[start + q], a zero weight skipped (nonlinear.adp._block_dot) */
static double block_dot(const double g[5], const double *W, int start)
{
    double acc = 0.0;
    int q;
    for (q = 0; q < 5; q++) {
        const double w = W[start + q];
        if (w != 0.0) {
            acc += g[q] * w;
        }
    }
    return acc;
}

/* the actor-critic: M, delta_HJB and the weight rates (nonlinear.adp.paper_weight_rate_tuples) */
static void paper_weight_rates(const double x[3], const double B[9], const double drift[3],
                               const double Q[9], const double r[3], double l,
                               const double W_a[15], const double W_c[15], const double A1[15],
                               const double A2[15], double p_a, double p_c, double tau,
                               double w_a, double w_c, double M[3], double *delta_out,
                               double dW_a[15], double dW_c[15])
{
    double g[3][5], gW[3], y[3], xdot[3], psi[3], BPsi[3];
    double tt = 0.0, tW = 0.0, xQx = 0.0, cost, delta, norm2, tbW;
    int i, k, q;
    for (i = 0; i < 3; i++) {
        paper_slopes(x[i], g[i]);
    }
    for (i = 0; i < 3; i++) {
        gW[i] = block_dot(g[i], W_a, 5 * i);
    }
    for (i = 0; i < 3; i++) {
        y[i] = (B[i] * gW[0] + B[3 + i] * gW[1] + B[6 + i] * gW[2]) / (2.0 * l * r[i]);
        M[i] = -l * tanh(y[i]);
    }
    for (i = 0; i < 3; i++) {
        xdot[i] = drift[i] + B[3 * i] * M[0] + B[3 * i + 1] * M[1] + B[3 * i + 2] * M[2];
    }
    for (i = 0; i < 3; i++) {
        for (q = 0; q < 5; q++) {
            const double theta = g[i][q] * xdot[i];
            tt += theta * theta;
            tW += theta * W_c[5 * i + q];
        }
    }
    for (i = 0; i < 3; i++) {
        for (k = 0; k < 3; k++) {
            xQx += x[i] * Q[3 * i + k] * x[k];
        }
    }
    cost = (input_cost_term(M[0], l, r[0]) + input_cost_term(M[1], l, r[1])
            + input_cost_term(M[2], l, r[2]));
    delta = xQx + cost + tW;
    norm2 = (tt + 1.0) * (tt + 1.0);
    tbW = tW / norm2;
    for (i = 0; i < 3; i++) {
        psi[i] = -M[i] / l - tanh(y[i] / tau);
    }
    for (i = 0; i < 3; i++) {
        BPsi[i] = B[3 * i] * psi[0] + B[3 * i + 1] * psi[1] + B[3 * i + 2] * psi[2];
    }
    for (i = 0; i < 3; i++) {
        for (q = 0; q < 5; q++) {
            const int j = 5 * i + q;
            const double syn = W_c[j] - W_a[j];
            const double H_grad = -l * (g[i][q] * BPsi[i]) * tbW;
            dW_a[j] = -A1[j] * ((p_a / p_c) * H_grad - p_a * syn + (p_a * w_a / p_c) * W_a[j]);
            dW_c[j] = -A2[j] * (g[i][q] * xdot[i] / norm2 * delta + p_c * syn + w_c * W_c[j]);
        }
    }
    *delta_out = delta;
}
""",
    ),
}


def helper_source(names) -> str:
    """The C definitions of the helpers ``names`` and of those they call, in a fixed order.

    Parameters
    ----------
    names : iterable of str
        Keys of :data:`HELPERS`.

    Returns
    -------
    str
        The definitions, each once.
    """
    wanted, stack = set(), list(names)
    while stack:
        name = stack.pop()
        if name not in wanted:
            wanted.add(name)
            stack.extend(HELPERS[name][0])
    return "\n".join(text for name, (_, text) in HELPERS.items() if name in wanted)
