"""Actor-critic adaptive dynamic programming for a control-affine system (paper eq. 34-45).

The paper's equations and their corrections: :ref:`controller-adp`.

The component serves any system dx/dt = f(x) + B M with an input bounded by |M_i| < l and the
cost integral of x^T Q x + L(M), with any basis: the caller evaluates the basis sigma(x) [N]
and its gradient grad_sigma = d sigma / d x [N x n] and passes the model's drift f(x) [n].
The vehicle controller uses it with x = S and the paper's 15-function basis
(:func:`paper_basis`, :func:`paper_basis_gradient`), drift U_s + Lambda, through the allocation-free
specialisation :func:`paper_weight_rates`.

Notation (the paper's): critic J_hat = W_c^T sigma, actor
M = -l tanh(R^-1 B^T grad_sigma^T W_a / (2 l)), R diagonal (``r`` holds its diagonal: the
non-quadratic cost L(M) of eq. 35 is a path-independent integral only for diagonal R).
Update laws, with A1, A2 diagonal (``A1``, ``A2`` hold the diagonals)::

    theta     = grad_sigma (B M + f),      theta_bar = theta / (theta^T theta + 1)^2
    delta_HJB = x^T Q x + L(M) + theta^T W_c
    Psi       = tanh(y) - tanh(y / tau),   y = R^-1 B^T grad_sigma^T W_a / (2 l)
    H_grad    = -l grad_sigma B Psi (theta_bar^T W_c),      L_syn = W_c - W_a
    dW_a/dt   = -A1 ( (p_a/p_c) H_grad - p_a L_syn + (p_a w_a / p_c) W_a )
    dW_c/dt   = -A2 ( theta_bar delta_HJB + p_c L_syn + w_c W_c )
"""

from __future__ import annotations

import math

import numpy as np

from nonlinear._jit import jit

#: Number of basis functions of :func:`paper_basis` (5 per channel, 3 channels).
N_PAPER_BASIS = 15


@jit
def paper_basis(S):
    """The paper's basis sigma(S) (eq. 47) [15].

    [S_i, S_i^2, S_i^3, tanh S_i, S_i tanh S_i], i = 1..3.
    """
    sigma = np.empty(15)
    for i in range(3):
        s = S[i]
        t = math.tanh(s)
        sigma[5 * i : 5 * i + 5] = (s, s * s, s * s * s, t, s * t)
    return sigma


@jit
def _paper_slopes(s):
    """The 5 non-zero entries of channel i's column of d sigma / d S at S_i = s (eq. 47):
    d/dS_i [S_i, S_i^2, S_i^3, tanh S_i, S_i tanh S_i]."""
    t = math.tanh(s)
    sech2 = 1.0 - t * t
    return 1.0, 2.0 * s, 3.0 * s * s, sech2, t + s * sech2


@jit
def paper_basis_gradient(S):
    """d sigma / d S of :func:`paper_basis` [15 x 3], block-diagonal by channel."""
    grad = np.zeros((15, 3))
    for i in range(3):
        g = _paper_slopes(S[i])
        for q in range(5):
            grad[5 * i + q, i] = g[q]
    return grad


@jit
def _half_entropy(x):
    """f(x) = x artanh(x) + ln(1 - x^2) / 2 = [(1+x) ln(1+x) + (1-x) ln(1-x)] / 2, |x| <= 1.

    Series x^2/2 + x^4/12 + ... below |x| = 0.1 (no cancellation), f(+-1) = ln 2.
    """
    a = abs(x)
    if a < 0.1:
        x2 = x * x
        acc = 0.0
        p = x2
        for n in range(1, 10):
            acc += p / (2.0 * n * (2.0 * n - 1.0))
            p *= x2
        return acc
    if a >= 1.0:
        return math.log(2.0) if a == 1.0 else math.nan
    return 0.5 * ((1.0 + a) * math.log1p(a) + (1.0 - a) * math.log1p(-a))


@jit
def input_cost(M, l, r):
    """Non-quadratic input cost L(M) of eq. 35 in closed form [cost units].

    L(M) = sum_i 2 l r_i [ M_i artanh(M_i / l) + (l/2) ln(1 - M_i^2 / l^2) ]
         = sum_i 2 l^2 r_i f(M_i / l),
    which is r_i M_i^2 for |M_i| << l and 2 l^2 r_i ln 2 at |M_i| = l.

    Parameters
    ----------
    M : float64[n_u]
        Input, |M_i| <= l.
    l : float
        Input bound (> 0).
    r : float64[n_u]
        Diagonal of R (> 0).
    """
    acc = 0.0
    for i in range(M.shape[0]):
        acc += _input_cost_term(M[i], l, r[i])
    return acc


@jit
def _input_cost_term(M_i, l, r_i):
    """One channel's term 2 l^2 r_i f(M_i / l) of :func:`input_cost`."""
    return 2.0 * l * l * r_i * _half_entropy(M_i / l)


@jit
def actor_argument(grad_sigma, B, r, l, W_a):
    """y = R^-1 B^T grad_sigma^T W_a / (2 l) [1], the argument of the actor's tanh."""
    n = grad_sigma.shape[1]
    n_u = B.shape[1]
    gW = np.zeros(n)  # grad_sigma^T W_a = gradient of the actor's value estimate
    for j in range(grad_sigma.shape[0]):
        w = W_a[j]
        if w != 0.0:
            for i in range(n):
                gW[i] += grad_sigma[j, i] * w
    y = np.zeros(n_u)
    for a in range(n_u):
        acc = 0.0
        for i in range(n):
            acc += B[i, a] * gW[i]
        y[a] = acc / (2.0 * l * r[a])
    return y


@jit
def actor(grad_sigma, B, r, l, W_a):
    """Actor output M = -l tanh(R^-1 B^T grad_sigma^T W_a / (2 l)), |M_i| < l (eq. 41)."""
    y = actor_argument(grad_sigma, B, r, l, W_a)
    return -l * np.tanh(y)


@jit
def weight_rates(x, grad_sigma, B, drift, Q, r, l, W_a, W_c, A1, A2, p_a, p_c, tau, w_a, w_c):
    """Actor output and the weight update laws (eq. 41-45).

    Parameters
    ----------
    x : float64[n]
        State of the cost x^T Q x (the paper's S).
    grad_sigma : float64[N, n]
        Gradient of the basis at x.
    B : float64[n, n_u]
        Input matrix.
    drift : float64[n]
        f(x), the part of dx/dt not due to M (the paper's U_s + Lambda).
    Q : float64[n, n]
        State weight (symmetric positive definite).
    r : float64[n_u]
        Diagonal of R (> 0).
    l : float
        Input bound (> 0).
    W_a, W_c : float64[N]
        Actor and critic weights.
    A1, A2 : float64[N]
        Diagonals of the actor and critic learning rates.
    p_a, p_c, tau, w_a, w_c : float
        Synchronisation gains, sign-approximation width, leakages.

    Returns
    -------
    M : float64[n_u]
        Actor output.
    dW_a, dW_c : float64[N]
        Weight rates.
    delta_hjb : float
        Bellman (HJB) residual delta_HJB.
    """
    N = grad_sigma.shape[0]
    n = grad_sigma.shape[1]
    n_u = B.shape[1]
    y = actor_argument(grad_sigma, B, r, l, W_a)
    M = np.empty(n_u)
    for a in range(n_u):
        M[a] = -l * math.tanh(y[a])
    xdot = drift.copy()  # model dx/dt under the actor: B M + f
    for i in range(n):
        for a in range(n_u):
            xdot[i] += B[i, a] * M[a]
    theta = np.zeros(N)  # grad_sigma (B M + f): the model's d sigma / dt
    tt = 0.0
    tW = 0.0
    for j in range(N):
        for i in range(n):
            theta[j] += grad_sigma[j, i] * xdot[i]
        tt += theta[j] * theta[j]
        tW += theta[j] * W_c[j]
    xQx = 0.0
    for i in range(n):
        for jj in range(n):
            xQx += x[i] * Q[i, jj] * x[jj]
    delta = xQx + input_cost(M, l, r) + tW
    norm2 = (tt + 1.0) * (tt + 1.0)
    tbW = tW / norm2  # theta_bar^T W_c
    BPsi = np.zeros(n)
    for a in range(n_u):
        psi = -M[a] / l - math.tanh(y[a] / tau)  # tanh(y) - tanh(y / tau)
        for i in range(n):
            BPsi[i] += B[i, a] * psi
    dW_a = np.empty(N)
    dW_c = np.empty(N)
    for j in range(N):
        H_j = 0.0  # (grad_sigma B Psi)_j
        for i in range(n):
            H_j += grad_sigma[j, i] * BPsi[i]
        syn = W_c[j] - W_a[j]
        H_grad = -l * H_j * tbW
        dW_a[j] = -A1[j] * ((p_a / p_c) * H_grad - p_a * syn + (p_a * w_a / p_c) * W_a[j])
        dW_c[j] = -A2[j] * (theta[j] / norm2 * delta + p_c * syn + w_c * W_c[j])
    return M, dW_a, dW_c, delta


@jit
def _block_dot(g, W, start):
    """sum_q g[q] W[start + q] over one channel's 5 basis functions; as :func:`actor_argument`,
    a zero weight contributes nothing (not even inf * 0)."""
    acc = 0.0
    for q in range(5):
        w = W[start + q]
        if w != 0.0:
            acc += g[q] * w
    return acc


@jit(inline="always")
def paper_weight_rates(x, B, drift, Q, r, l, W_a, W_c, A1, A2, p_a, p_c, tau, w_a, w_c, dW_a, dW_c):
    """:func:`weight_rates` for the paper's basis on 3 channels with 3 inputs, allocation-free.

    The same laws, arguments and operation order (the results are the same to the last bit for
    finite inputs), but grad_sigma is not formed: the basis gradient is block-diagonal by
    channel (:func:`paper_basis_gradient`), row j = 5 i + q holding the slope g_j = d sigma_j /
    d S_i only, so every product with it is one multiplication (:func:`paper_weight_rate_tuples`).

    Parameters
    ----------
    x, drift, r : 3 floats (tuple or array)
        As for :func:`weight_rates` (n = n_u = 3), grad_sigma = ``paper_basis_gradient(x)``.
    B, Q : 9 floats (tuple or array)
        As for :func:`weight_rates`, row-major (``B.ravel()``).
    l, W_a, W_c, A1, A2, p_a, p_c, tau, w_a, w_c
        As for :func:`weight_rates` (N = 15).
    dW_a, dW_c : float64[15]
        Filled with the weight rates (their contents on entry are not read).

    Returns
    -------
    M : tuple of 3 floats
        Actor output M = -l tanh(y).
    delta_hjb : float
        Bellman (HJB) residual delta_HJB.
    """
    M, delta, rates_a, rates_c = paper_weight_rate_tuples(
        x, B, drift, Q, r, l, W_a, W_c, A1, A2, p_a, p_c, tau, w_a, w_c
    )
    for j in range(N_PAPER_BASIS):
        dW_a[j] = rates_a[j]
        dW_c[j] = rates_c[j]
    return M, delta


@jit
def _rate_pair(
    g_j, BPsi_i, xdot_i, wa_j, wc_j, a1_j, a2_j, l, tbW, norm2, delta, p_a, p_c, ratio, leak, w_c
):
    """(dW_a_j, dW_c_j) of basis function j on channel i (eq. 44-45); ``ratio`` = p_a / p_c and
    ``leak`` = p_a w_a / p_c, computed once per evaluation."""
    syn = wc_j - wa_j
    H_grad = -l * (g_j * BPsi_i) * tbW  # (grad_sigma B Psi)_j = g_j (B Psi)_i
    return (
        -a1_j * (ratio * H_grad - p_a * syn + leak * wa_j),
        -a2_j * (g_j * xdot_i / norm2 * delta + p_c * syn + w_c * wc_j),
    )


@jit
def _block_rates(
    i, g_i, BPsi_i, xdot_i, W_a, W_c, A1, A2, l, tbW, norm2, delta, p_a, p_c, ratio, leak, w_c
):
    """The rates (dW_a, dW_c) of channel i's 5 basis functions j = 5 i + q, as two 5-tuples
    (``ratio`` and ``leak`` as for :func:`_rate_pair`)."""
    b = 5 * i
    r0 = _rate_pair(
        g_i[0],
        BPsi_i,
        xdot_i,
        W_a[b],
        W_c[b],
        A1[b],
        A2[b],
        l,
        tbW,
        norm2,
        delta,
        p_a,
        p_c,
        ratio,
        leak,
        w_c,
    )
    r1 = _rate_pair(
        g_i[1],
        BPsi_i,
        xdot_i,
        W_a[b + 1],
        W_c[b + 1],
        A1[b + 1],
        A2[b + 1],
        l,
        tbW,
        norm2,
        delta,
        p_a,
        p_c,
        ratio,
        leak,
        w_c,
    )
    r2 = _rate_pair(
        g_i[2],
        BPsi_i,
        xdot_i,
        W_a[b + 2],
        W_c[b + 2],
        A1[b + 2],
        A2[b + 2],
        l,
        tbW,
        norm2,
        delta,
        p_a,
        p_c,
        ratio,
        leak,
        w_c,
    )
    r3 = _rate_pair(
        g_i[3],
        BPsi_i,
        xdot_i,
        W_a[b + 3],
        W_c[b + 3],
        A1[b + 3],
        A2[b + 3],
        l,
        tbW,
        norm2,
        delta,
        p_a,
        p_c,
        ratio,
        leak,
        w_c,
    )
    r4 = _rate_pair(
        g_i[4],
        BPsi_i,
        xdot_i,
        W_a[b + 4],
        W_c[b + 4],
        A1[b + 4],
        A2[b + 4],
        l,
        tbW,
        norm2,
        delta,
        p_a,
        p_c,
        ratio,
        leak,
        w_c,
    )
    return (r0[0], r1[0], r2[0], r3[0], r4[0]), (r0[1], r1[1], r2[1], r3[1], r4[1])


@jit(inline="always")  # inlined: its ~90 tuple entries are not passed through a call
def paper_weight_rate_tuples(x, B, drift, Q, r, l, W_a, W_c, A1, A2, p_a, p_c, tau, w_a, w_c):
    """:func:`paper_weight_rates` with the weight rates returned as tuples: no array is written.

    The controller passes its weights and learning rates as tuples too, so that nothing in its
    evaluation holds an array (each array held across a branch costs an atomic reference-count
    pair per call; this runs four times per RK4 step).

    Parameters
    ----------
    x, B, drift, Q, r, l, W_a, W_c, A1, A2, p_a, p_c, tau, w_a, w_c
        As for :func:`paper_weight_rates`; W_a, W_c, A1, A2 tuples or arrays of 15 floats.

    Returns
    -------
    M : tuple of 3 floats
        Actor output M = -l tanh(y).
    delta_hjb : float
        Bellman (HJB) residual delta_HJB.
    dW_a, dW_c : tuple of 15 floats
        The weight rates [1/s].
    """
    g = (_paper_slopes(x[0]), _paper_slopes(x[1]), _paper_slopes(x[2]))
    # actor: gW = grad_sigma^T W_a (channel i: its block only), y = R^-1 B^T gW / (2 l)
    gW = (_block_dot(g[0], W_a, 0), _block_dot(g[1], W_a, 5), _block_dot(g[2], W_a, 10))
    y0 = (B[0] * gW[0] + B[3] * gW[1] + B[6] * gW[2]) / (2.0 * l * r[0])
    y1 = (B[1] * gW[0] + B[4] * gW[1] + B[7] * gW[2]) / (2.0 * l * r[1])
    y2 = (B[2] * gW[0] + B[5] * gW[1] + B[8] * gW[2]) / (2.0 * l * r[2])
    M = (-l * math.tanh(y0), -l * math.tanh(y1), -l * math.tanh(y2))
    # theta = grad_sigma (B M + f): theta_j = g_j (B M + f)_i
    xdot = (
        drift[0] + B[0] * M[0] + B[1] * M[1] + B[2] * M[2],
        drift[1] + B[3] * M[0] + B[4] * M[1] + B[5] * M[2],
        drift[2] + B[6] * M[0] + B[7] * M[1] + B[8] * M[2],
    )
    tt = 0.0
    tW = 0.0
    for i in range(3):  # channel i, its block of rows j = 5 i + q
        g_i, xdot_i = g[i], xdot[i]
        for q in range(5):
            theta = g_i[q] * xdot_i
            tt += theta * theta
            tW += theta * W_c[5 * i + q]
    xQx = 0.0
    for i in range(3):
        for k in range(3):
            xQx += x[i] * Q[3 * i + k] * x[k]
    cost = (
        _input_cost_term(M[0], l, r[0])
        + _input_cost_term(M[1], l, r[1])
        + _input_cost_term(M[2], l, r[2])
    )
    delta = xQx + cost + tW
    norm2 = (tt + 1.0) * (tt + 1.0)
    tbW = tW / norm2  # theta_bar^T W_c
    # B Psi, Psi = tanh(y) - tanh(y / tau)
    psi = (
        -M[0] / l - math.tanh(y0 / tau),
        -M[1] / l - math.tanh(y1 / tau),
        -M[2] / l - math.tanh(y2 / tau),
    )
    BPsi = (
        B[0] * psi[0] + B[1] * psi[1] + B[2] * psi[2],
        B[3] * psi[0] + B[4] * psi[1] + B[5] * psi[2],
        B[6] * psi[0] + B[7] * psi[1] + B[8] * psi[2],
    )
    ratio, leak = p_a / p_c, p_a * w_a / p_c  # the same quotients for every basis function
    a0, c0 = _block_rates(
        0,
        g[0],
        BPsi[0],
        xdot[0],
        W_a,
        W_c,
        A1,
        A2,
        l,
        tbW,
        norm2,
        delta,
        p_a,
        p_c,
        ratio,
        leak,
        w_c,
    )
    a1, c1 = _block_rates(
        1,
        g[1],
        BPsi[1],
        xdot[1],
        W_a,
        W_c,
        A1,
        A2,
        l,
        tbW,
        norm2,
        delta,
        p_a,
        p_c,
        ratio,
        leak,
        w_c,
    )
    a2, c2 = _block_rates(
        2,
        g[2],
        BPsi[2],
        xdot[2],
        W_a,
        W_c,
        A1,
        A2,
        l,
        tbW,
        norm2,
        delta,
        p_a,
        p_c,
        ratio,
        leak,
        w_c,
    )
    return M, delta, a0 + a1 + a2, c0 + c1 + c2
