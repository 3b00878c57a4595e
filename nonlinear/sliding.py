"""Non-singular prescribed-time sliding surface and reaching law (paper eq. 26-32, corrected).

The corrections: :ref:`controller-surface`.

Notation, per attitude channel (the paper's, defined once here):

* ``e`` = e_1i, the attitude error Omega_i - Omega_c,i [rad]; ``e2`` = e_2i its rate [rad/s];
* ``k`` the sliding gain (the paper's k = 1.4 pi / T_c, a pure number applied to e in rad);
* ``q`` the exponent of alpha: ``m = 1 - pi / (2 k T_c)`` (corrected, the default of every
  caller) or ``1 - m = pi / (2 k T_c)`` (as printed in eq. 26, kept only to demonstrate that it
  makes chi singular at e = 0);
* ``eps`` the tanh width of the surface [1].

Units: the paper adds e1 [rad] to e2 [rad/s] with unit coefficients, i.e. its constants carry
1/s; S and h are given in rad/s, chi in rad/s^2, as the controller uses them.

Surface::

    alpha(e) = [ (2/pi) arctan(k e^2 / 2) ]^q
    h(e)     = alpha(e) ( tanh(alpha/eps) / e + e/2 + k^2 e^3 / 4 ),   h(0) = 0
    S        = e2 + e/2 + h(e)                          [rad/s]
    chi      = (1/2 + h'(e)) e2,   so that dS/dt = d(e2)/dt + chi      [rad/s^2]

Numerics. Every quotient that is 0/0 at e = 0 is evaluated as a power of |e|: with
z = k e^2 / 2, g(z) = arctan(z) / z and c = k / pi,

    alpha = c^q g^q |e|^(2q),     alpha / e = sign(e) c^q g^q |e|^(2q - 1),
    alpha' = 2 q (alpha / e) / (g (1 + z^2)),
    h  = T(x) (alpha/e)^2 e / eps + alpha (e/2 + k^2 e^3/4),      x = alpha / eps, T(x) = tanh(x)/x
    h' = (alpha/e)^2 / eps [ 2 q (T + sech^2 x) / (g (1 + z^2)) - T ]
         + alpha [ 2 q (1/2 + k^2 e^2 / 4) / (g (1 + z^2)) + 1/2 + 3 k^2 e^2 / 4 ]

(below |e| = 1e-100, where e^2 would underflow, the powers are taken through logarithms), so no
intermediate over- or underflows for |e| down to the smallest double, and the values at
e = 0 are the exact limits: h(0) = 0 for q > 1/4; h'(0) = 0 for q > 1/2 (corrected exponent,
(alpha/e)^2 ~ |e|^(4m - 2)) and h'(0) = +inf for q < 1/2 (printed exponent).
"""

from __future__ import annotations

import math

import numpy as np

from nonlinear._jit import jit

#: Lemma 2's constant: 0 <= |x| - x tanh(x / eps) <= K_P * eps for every real x.
K_P = 0.2785


def exponent_m(k: float, T_c: float) -> float:
    """The corrected exponent m = 1 - pi / (2 k T_c) [1]; m > 1/2 exactly when k > pi / T_c.

    Parameters
    ----------
    k : float
        Gain of the reaching law, > pi / T_c for m > 1/2.
    T_c : float
        Prescribed time [s], > 0.

    Returns
    -------
    float
        The exponent m [-].
    """
    return 1.0 - math.pi / (2.0 * k * T_c)


def reaching_time(V0, k: float, T_c: float):
    """Lemma 1's exact reaching time T(V0) = T_c s0^(1 - m), s0 = (2/pi) arctan(k V0) [s].

    It is the time at which the solution of the equality case
    dV/dt = -(1 + k^2 V^2) [(2/pi) arctan(k V)]^m reaches V = 0 from V(0) = V0 >= 0; it is
    below T_c for every finite V0 (the prescribed-time property).

    Parameters
    ----------
    V0 : float or array_like
        Initial value of the Lyapunov function (>= 0).
    k : float
        Gain, k > pi / T_c.
    T_c : float
        Prescribed time [s], > 0.

    Returns
    -------
    float or ndarray
        T(V0) [s], shaped like ``V0``.
    """
    s0 = (2.0 / np.pi) * np.arctan(k * np.asarray(V0, dtype=float))
    return T_c * s0 ** (1.0 - exponent_m(k, T_c))


# --- scalar helpers ------------------------------------------------------------------------


@jit
def _arctan_ratio(z):
    """g(z) = arctan(z) / z for z >= 0, with g(0) = 1."""
    if z < 1e-8:
        return 1.0 - z * z / 3.0
    return math.atan(z) / z


@jit
def _tanh_parts(x):
    """(tanh(x) / x, sech^2(x)) for x >= 0, from one expm1 (accurate for every x; T(0) = 1)."""
    em = math.expm1(-2.0 * x)  # exp(-2x) - 1
    sech2 = 4.0 * (1.0 + em) / ((2.0 + em) * (2.0 + em))
    if x < 1e-8:
        return 1.0 - x * x / 3.0, sech2
    return -em / ((2.0 + em) * x), sech2


@jit
def _alpha_parts(e, k, q):
    """(alpha, alpha/e, g(z), z) at error e; alpha/e taken as its limit 0 at e = 0 when 2q > 1."""
    r = abs(e)
    z = 0.5 * k * e * e
    g = _arctan_ratio(z)
    cg = (k / math.pi * g) ** q
    alpha = cg * r ** (2.0 * q)
    if e == 0.0:
        if 2.0 * q > 1.0:
            return alpha, 0.0, g, z
        return alpha, math.nan, g, z
    return alpha, math.copysign(cg * r ** (2.0 * q - 1.0), e), g, z


# --- the surface -----------------------------------------------------------------------------


@jit
def alpha(e, k, q):
    """alpha(e) = [(2/pi) arctan(k e^2 / 2)]^q [1]."""
    return _alpha_parts(e, k, q)[0]


@jit
def alpha_prime(e, k, q):
    """d alpha / d e [1/rad]; 0 at e = 0 for q > 1/2, undefined (nan) there for q <= 1/2."""
    _a, a_e, g, z = _alpha_parts(e, k, q)
    return 2.0 * q * a_e / (g * (1.0 + z * z))


@jit
def h_and_prime(e, k, q, eps):
    """(h(e), h'(e)) in one evaluation (the forms of the module docstring, via logarithms).

    h(e) = alpha(e) (tanh(alpha/eps)/e + e/2 + k^2 e^3/4) [rad/s], 0 at e = 0 for q > 1/4;
    h'(e) [1/s], exact limit at e = 0: 0 for q > 1/2, (k/pi)/eps for q = 1/2, +inf for q < 1/2
    (the printed exponent).
    """
    if e == 0.0:
        p = 4.0 * q - 2.0
        if p > 0.0:
            return 0.0, 0.0
        if p == 0.0:
            return 0.0, (k / math.pi) ** (2.0 * q) * (4.0 * q - 1.0) / eps
        return 0.0, math.inf
    z = 0.5 * k * e * e
    g = _arctan_ratio(z)
    r = abs(e)
    if r > 1e-100:  # e^2 and every power below are normal numbers
        a = (k / math.pi * g * r * r) ** q  # alpha
        a2 = (a / r) ** 2  # (alpha / e)^2
        a2e = a2 * r  # (alpha / e)^2 |e|
    else:  # the same through logarithms (no underflow of e^2)
        lcg = math.log(k / math.pi * g)
        lr = math.log(r)
        a = math.exp(q * (lcg + 2.0 * lr))
        a2 = math.exp(2.0 * q * lcg + (4.0 * q - 2.0) * lr)
        a2e = math.exp(2.0 * q * lcg + (4.0 * q - 1.0) * lr)
    x = a / eps
    T, sech2 = _tanh_parts(x)
    den = g * (1.0 + z * z)
    k2e2 = k * k * e * e
    hv = T * math.copysign(a2e, e) / eps + a * e * (0.5 + 0.25 * k2e2)
    hp = a2 / eps * (2.0 * q * (T + sech2) / den - T) + a * (
        2.0 * q * (0.5 + 0.25 * k2e2) / den + 0.5 + 0.75 * k2e2
    )
    return hv, hp


@jit
def h(e, k, q, eps):
    """h(e) = alpha(e) (tanh(alpha/eps)/e + e/2 + k^2 e^3/4) [rad/s]; h(0) = 0.

    See :func:`h_and_prime`.
    """
    return h_and_prime(e, k, q, eps)[0]


@jit
def h_prime(e, k, q, eps):
    """dh/de [1/s] (see :func:`h_and_prime`)."""
    return h_and_prime(e, k, q, eps)[1]


@jit
def surface(e1, e2, k, q, eps):
    """Sliding variables S and the known part chi of their derivative, per channel.

    Parameters
    ----------
    e1 : float64[n]
        Attitude errors Omega - Omega_c [rad].
    e2 : float64[n]
        Error rates d Omega/dt - d Omega_c/dt [rad/s].
    k, q, eps : float
        Gain, exponent of alpha (m or the printed 1 - m) and tanh width.

    Returns
    -------
    S : float64[n]
        S_i = e2_i + e1_i / 2 + h(e1_i) [rad/s].
    chi : float64[n]
        chi_i = (1/2 + h'(e1_i)) e2_i [rad/s^2], dS/dt = d(e2)/dt + chi.
    """
    n = e1.shape[0]
    S = np.empty(n)
    chi = np.empty(n)
    for i in range(n):
        hv, hp = h_and_prime(e1[i], k, q, eps)
        S[i] = e2[i] + 0.5 * e1[i] + hv
        chi[i] = 0.0 if e2[i] == 0.0 else (0.5 + hp) * e2[i]  # no inf * 0 for the printed q
    return S, chi


# --- the reaching law --------------------------------------------------------------------------


@jit
def norm(S):
    """Euclidean norm of S (array or tuple) without under- or overflow of the squares."""
    big = 0.0
    for i in range(len(S)):
        big = max(big, abs(S[i]))
    if big == 0.0 or not math.isfinite(big):
        return big
    acc = 0.0
    for i in range(len(S)):
        acc += (S[i] / big) ** 2
    return big * math.sqrt(acc)


@jit
def upsilon(S, k, m):
    """Upsilon(S) = [(2/pi) arctan(k ||S||^2 / 2)]^m [1] (eq. 32; exponent m as printed)."""
    return alpha(norm(S), k, m)


@jit
def reaching_gain(n, k, m):
    """(G, Upsilon) at ||S|| = n >= 0, with G = Upsilon (1/n^2 + 1/2 + k^2 n^2 / 4) [1/s].

    The prescribed-time part of U_s is -G S; G S has magnitude Upsilon/n + ... ~ n^(2m - 1),
    evaluated as a power of n, and G = 0 at n = 0 (the limit of G S for m > 1/2).
    """
    if n == 0.0:
        return 0.0, 0.0
    ups, ups_over_n, _g, _z = _alpha_parts(n, k, m)
    return ups_over_n / n + ups * (0.5 + 0.25 * k * k * n * n), ups


@jit
def reaching_term(S, k, m):
    """The prescribed-time part of U_s and Upsilon(S) (eq. 31).

    Returns ``(r, Upsilon)`` with ``r = -Upsilon(S) (S/||S||^2 + S/2 + k^2 ||S||^2 S / 4)``
    [rad/s^2], 0 at S = 0 (see :func:`reaching_gain`).
    """
    G, ups = reaching_gain(norm(S), k, m)
    return -G * S, ups


@jit
def switch(s, width):
    """sign(s) (width = 0, the paper's) or the boundary layer sat(s / width) (width > 0)."""
    if width > 0.0:
        return min(1.0, max(-1.0, s / width))
    return 0.0 if s == 0.0 else math.copysign(1.0, s)


@jit
def implicit_switch(s, gain, step):
    """The implicit (backward-Euler) sampled switching term ``gain * zeta`` [rad/s^2].

    ``zeta`` is the projection of ``s / (gain step)`` onto [-1, 1], the solution of
    ``s_next = s - step gain zeta`` with ``zeta`` in Sgn(s_next) (:ref:`implementation-implicit`),
    so that ``gain * zeta = clip(s / step, -gain, gain)``: exactly 0 at ``s = 0``, ``gain *
    sign(s)`` once ``|s| >= gain * step``.

    Parameters
    ----------
    s : float
        Sliding variable [rad/s].
    gain : float
        Switching gain lambda >= 0 [rad/s^2].
    step : float
        Sample time h > 0 of the discretisation [s].

    Returns
    -------
    float
        The switching term [rad/s^2].
    """
    return min(gain, max(-gain, s / step))


@jit
def super_twisting_term(s, z, alpha):
    """The super-twisting switching term ``alpha |s|^(1/2) sign(s) + z`` [rad/s^2].

    Parameters
    ----------
    s : float
        Sliding variable [rad/s].
    z : float
        The integral state, dz/dt = beta sign(s) [rad/s^2].
    alpha : float
        Proportional gain [rad^(1/2) / s^(3/2)].

    Returns
    -------
    float
        The switching term [rad/s^2].
    """
    return alpha * math.copysign(math.sqrt(abs(s)), s) + z
