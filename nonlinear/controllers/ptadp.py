"""The paper's controller: non-singular prescribed-time sliding mode with actor-critic ADP (PT-ADP).

Implements the paper's sections 3-5, its typesetting errors fixed (:ref:`controller-corrections`),
on the controller interface of :mod:`nonlinear.controllers.base`, with the controller's *nominal*
model only (``pn``: J(delta_1), dJ/d delta_1, M_SG, and the kinematics R, Rdot). Per channel i =
roll gamma, pitch phi, yaw psi:

Error system (eq. 16, [fix] Rdot omega and ddOmega_c kept, R J^-1 d)::

    e1 = Omega - Omega_c,  e2 = R omega - dOmega_c,  d/dt e2 = F + B u + DeltaD,  B = R J^-1
    F  = Rdot omega + R J^-1 (-omega x J omega - Jdot omega + M_SG) - ddOmega_c

Surface, reaching law and final law (eq. 26-32, 46; :mod:`nonlinear.sliding`)::

    S = e2 + e1/2 + h(e1),   Lambda = chi + F,   Upsilon = [(2/pi) arctan(k ||S||^2 / 2)]^m
    U_s  = -Upsilon (S/||S||^2 + S/2 + k^2 ||S||^2 S/4) - Lambda - diag(lambda) sign(S)
    U_RL = -Upsilon diag(v) S / 2,   v_i = max{0, -rho_i Upsilon S_i/2 / ((Upsilon S_i/2)^2 + xi)}
    rho  = B M_RL,   u = B^-1 (U_s + U_RL),   d lambda_i / dt = c_i |S_i|

with M_RL and the weight laws of the actor-critic (:mod:`nonlinear.adp`), basis of eq. 47 on S,
drift U_s + Lambda. ``u`` is the commanded total aerodynamic moment (the simulator allocates it
with g^-1, eq. 14). The errors are not wrapped (the commands of the scenarios are small angles).

Controller states ``xc``: lambda (3), W_a (15), W_c (15), integrated with the plant (and, in two
variants, z (3) and M_f (3): ``switching`` below).

Parameters: :class:`PTADP.Params` (defaults: the paper's Table 1 as resolved in
:ref:`controller-parameters`). Its options, in more words than one line each:

``exponent``
    ``"corrected"`` (default): alpha's exponent is m = 1 - pi/(2 k T_c), the only one for which
    chi is finite at e1 = 0 and Lemma 1 holds on the surface. ``"printed"``: the exponent
    pi/(2 k T_c) of the paper's eq. 26, kept to demonstrate that it fails.
``adp``
    ``True`` (default): the actor-critic runs. ``False``: M_RL = 0, v = 0, U_RL = 0, weights frozen.
``adp_scaling``
    How the actor-critic sees the loop (:ref:`controller-units`): with the paper's SI
    parameters (l = 250 N m, R = I) the actor's output is of order 1e-3 N m, so the ADP changes
    nothing measurable. The ADP works on x~ = s_S S with input M~ = M / s_M, i.e. B~ = s_S B s_M,
    drift~ = s_S (U_s + Lambda), bound l~ = l / s_M, Q and R unchanged, and M_RL = s_M M~:

    * ``"none"`` (default, the paper's): s_S = 1, s_M = 1 (S in rad/s, M in N m);
    * ``"degrees"``: s_S = 180/pi (the ADP's S, cost and basis in deg/s), s_M = 1;
    * ``"normalized"``: s_S = 1, s_M = l (the ADP's input is the torque normalised by l,
      bound 1; R then weights (M/l)^2 instead of M^2 [N^2 m^2]).
``switching``
    The switching term lambda_i sign(S_i) of U_s, replaced in a variant (:ref:`implementation`):

    * ``"sign"`` (default, the paper's exact sign(S));
    * ``"boundary_layer"``: lambda_i sat(S_i / width), ``boundary_width`` fixed [rad/s];
    * ``"boundary_layer_sampled"``: lambda_i sat(S_i / phi_i), phi_i = kappa lambda_i (T_s/2 + tau),
      the change of S_i that the switching term makes over the loop's delay (``layer_factor``
      kappa, ``computer_sample_time_s`` T_s, ``computer_delay_s`` tau);
    * ``"implicit"``: backward Euler on the sample time h = T_s, lambda_i proj_[-1,1](S_i /
      (lambda_i h)) = clip(S_i / h, -lambda_i, lambda_i)
      (:func:`nonlinear.sliding.implicit_switch`);
    * ``"super_twisting"``: alpha |S_i|^(1/2) sign(S_i) + z_i, dz_i/dt = beta sign(S_i), with
      alpha = 1.5 L^(1/2) and beta = 1.1 L (``st_gain`` L); lambda still adapts but is not used.
``delay_compensation_s``
    Horizon tau_p > 0: the law is evaluated at the measurement predicted tau_p ahead by the nominal
    model driven by the command of the sliding-mode part (or the low-passed command M_f).
``moment_lowpass_hz``
    Corner f_c: the command is M_f, dM_f/dt = a (u - M_f), a = (1 - exp(-2 pi f_c T_s)) / T_s.

A variant with the super-twisting integrals or the low-pass carries 39 states (z, M_f after the
33 of the printed law); every other carries the printed law's 33.

Logged signals (``sig.<name>``): S, chi, v, M_RL, U_RL and U_s expressed as moments
(B^-1 U_RL, B^-1 U_s), per channel; Upsilon; delta_HJB; |W_a|, |W_c|.
"""

from __future__ import annotations

import math
from collections import namedtuple
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field, model_validator

from nonlinear import layout as L
from nonlinear._jit import jit
from nonlinear._offsets import PTADP_NSIG as NSIG
from nonlinear._offsets import PTADP_S_CHI as S_CHI
from nonlinear._offsets import PTADP_S_HJB as S_HJB
from nonlinear._offsets import PTADP_S_MRL as S_MRL
from nonlinear._offsets import PTADP_S_NWA as S_NWA
from nonlinear._offsets import PTADP_S_NWC as S_NWC
from nonlinear._offsets import PTADP_S_S as S_S
from nonlinear._offsets import PTADP_S_UPS as S_UPS
from nonlinear._offsets import PTADP_S_URL as S_URL
from nonlinear._offsets import PTADP_S_US as S_US
from nonlinear._offsets import PTADP_S_V as S_V
from nonlinear._offsets import PTADP_X_LAM as X_LAM
from nonlinear._offsets import PTADP_X_MF as X_MF
from nonlinear._offsets import PTADP_X_WA as X_WA
from nonlinear._offsets import PTADP_X_WC as X_WC
from nonlinear._offsets import PTADP_X_Z as X_Z
from nonlinear.adp import N_PAPER_BASIS, paper_weight_rate_tuples
from nonlinear.compiled_params import params_record, record_from
from nonlinear.controllers.base import Controller, Parameters, TuningKnob, matrix3, vector
from nonlinear.packed_arrays import PTADP_BASE_STATES as BASE_STATES
from nonlinear.packed_arrays import PTADP_SIGNALS as SIGNALS
from nonlinear.packed_arrays import PTADP_STATES as STATES
from nonlinear.plant import (
    euler_rate_dot_terms,
    euler_rate_terms,
    gravity_moment_terms,
    inertia_terms,
    row_dot,
)
from nonlinear.sliding import (
    exponent_m,
    h_and_prime,
    implicit_switch,
    norm,
    reaching_gain,
    super_twisting_term,
    switch,
)

NB = N_PAPER_BASIS
#: the type of ``PTADP.Params.R``
_DIAGONAL_R = matrix3(
    diagonal_only=True, reason="the input cost L(M) of eq. 35 is defined for diagonal R"
)


# --- one evaluation, held in scalars and tuples ---------------------------------------------------
# Numba keeps tuples off the heap, while a small array costs an allocation, and an array that a
# compiled function holds across a branch or a call that can raise costs an atomic
# reference-count pair per call. The arrays are therefore read once, branch-free, into the
# tuples below (:func:`_read`); the evaluation works on those alone, and the results are written
# at the end (the derivative's array is allocated after the evaluation).
#: One measurement with the nominal model's mass properties at it: attitude, body rates, sweep
#: and its rate, the commands (3-tuples), J(delta_1) (row-major 9-tuple), the diagonal of
#: dJ/d delta_1, M_SG and its switch.
Measurement = namedtuple(
    "Measurement",
    (
        "roll",
        "pitch",
        "yaw",
        "w0",
        "w1",
        "w2",
        "d1d",
        "Om_c",
        "dOm_c",
        "ddOm_c",
        "J",
        "dJ",
        "Msg",
        "on_grav",
    ),
)
#: The controller's states: lambda (3), W_a, W_c (15 each), and the super-twisting integrals z
#: and the low-passed moment M_f (3 each; zeros in an instance that does not carry them). The
#: parameters cross as the record :data:`PtadpParams`, read by name (``params.p_a``).
States = namedtuple("States", ("lam", "W_a", "W_c", "z", "M_f"))
#: The sliding-mode part at one measurement (:func:`_sliding_mode`): S, chi, Lambda = chi + F and
#: U_s per channel (3-tuples), B = R J^-1 and B^-1 = J R^-1 (row-major 9-tuples), Upsilon(S).
SlidingMode = namedtuple("SlidingMode", ("S", "chi", "Lam", "U_s", "B", "B_inv", "ups"))


@jit
def _take3(a, o):
    return a[o], a[o + 1], a[o + 2]


@jit
def _take15(a, o):
    return (
        a[o],
        a[o + 1],
        a[o + 2],
        a[o + 3],
        a[o + 4],
        a[o + 5],
        a[o + 6],
        a[o + 7],
        a[o + 8],
        a[o + 9],
        a[o + 10],
        a[o + 11],
        a[o + 12],
        a[o + 13],
        a[o + 14],
    )


@jit(inline="always")
def _row_major(A):
    """A 3x3 matrix given as 3 rows, as a row-major 9-tuple."""
    r0, r1, r2 = A
    return r0[0], r0[1], r0[2], r1[0], r1[1], r1[2], r2[0], r2[1], r2[2]


@jit(inline="always")
def _diagonal(A):
    """The diagonal of a 3x3 matrix given as 3 rows (3-tuple)."""
    return A[0][0], A[1][1], A[2][2]


@jit(inline="always")
def _read_measurement(y, pn):
    """The :data:`Measurement` of ``y`` with the nominal model ``pn``."""
    roll, pitch, d1 = y[L.Y_OM], y[L.Y_OM + 1], y[L.Y_D1]
    J, dJ = inertia_terms(d1, pn)
    return Measurement(
        roll,
        pitch,
        y[L.Y_OM + 2],
        y[L.Y_W],
        y[L.Y_W + 1],
        y[L.Y_W + 2],
        y[L.Y_D1D],
        _take3(y, L.Y_OMC),
        _take3(y, L.Y_DOMC),
        _take3(y, L.Y_DDOMC),
        J,
        dJ,
        gravity_moment_terms(roll, pitch, d1, pn),
        pn[L.P_ON_GRAV],
    )


@jit(inline="always")
def _read(y, xc, pn):
    """(:data:`Measurement`, :data:`States`) of the printed law from the arrays, with no branch
    (z and M_f zeros)."""
    zeros = (0.0, 0.0, 0.0)
    states = States(_take3(xc, X_LAM), _take15(xc, X_WA), _take15(xc, X_WC), zeros, zeros)
    return _read_measurement(y, pn), states


@jit(inline="always")
def _read_all(y, xc, pn):
    """(:data:`Measurement`, :data:`States`, the mass moments of M_SG (:func:`_gravity`),
    1.0 with the states z and M_f or 0.0 without) from the arrays, with no branch.

    Every array is read here, before the choice of path (:func:`_on_printed_path`): numba then
    keeps no reference count for them across it. z and M_f are read from the last six states
    and zeroed in an instance of 33 states, which never uses them.
    """
    n = xc.shape[0]
    extended = min(1.0, float(n - X_Z))  # 0.0 or 1.0: n is 33 or 39
    first = min(X_Z, n - 6)
    z0, z1, z2 = _take3(xc, first)
    f0, f1, f2 = _take3(xc, first + 3)
    z = (extended * z0, extended * z1, extended * z2)
    M_f = (extended * f0, extended * f1, extended * f2)
    d1 = y[L.Y_D1]
    s1x = pn[L.P_XP] - pn[L.P_LW] * math.sin(d1)  # as nonlinear.plant.gravity_moment_terms
    mass = (
        pn[L.P_S0X] * pn[L.P_M0] + 2.0 * s1x * pn[L.P_M1],
        pn[L.P_S0Z] * pn[L.P_M0],
        pn[L.P_GRAV],
    )
    states = States(_take3(xc, X_LAM), _take15(xc, X_WA), _take15(xc, X_WC), z, M_f)
    return _read_measurement(y, pn), states, mass, extended


@jit(inline="always")
def _gravity(roll, pitch, mass):
    """M_SG = (m r_c) x g_b at roll and pitch [rad], from ``mass`` = (m r_c,x, m r_c,z, g) of
    :func:`_read_all`: :func:`nonlinear.plant.gravity_moment_terms`, operation for operation."""
    mrx, mrz, g = mass
    cp = math.cos(pitch)
    gx, gy, gz = -g * math.sin(pitch), g * cp * math.sin(roll), g * cp * math.cos(roll)
    return -mrz * gy, mrz * gx - mrx * gz, mrx * gy


@jit
def _inverse3(A):
    """A^-1 of a 3x3 matrix (cofactors)."""
    c00 = A[4] * A[8] - A[5] * A[7]
    c01 = A[5] * A[6] - A[3] * A[8]
    c02 = A[3] * A[7] - A[4] * A[6]
    inv_det = 1.0 / (A[0] * c00 + A[1] * c01 + A[2] * c02)
    return (
        c00 * inv_det,
        (A[2] * A[7] - A[1] * A[8]) * inv_det,
        (A[1] * A[5] - A[2] * A[4]) * inv_det,
        c01 * inv_det,
        (A[0] * A[8] - A[2] * A[6]) * inv_det,
        (A[2] * A[3] - A[0] * A[5]) * inv_det,
        c02 * inv_det,
        (A[1] * A[6] - A[0] * A[7]) * inv_det,
        (A[0] * A[4] - A[1] * A[3]) * inv_det,
    )


@jit
def _product(A, B):
    """A B for 3x3 matrices (row-major 9-tuples)."""
    return (
        row_dot(A, 0, B[0], B[3], B[6]),
        row_dot(A, 0, B[1], B[4], B[7]),
        row_dot(A, 0, B[2], B[5], B[8]),
        row_dot(A, 1, B[0], B[3], B[6]),
        row_dot(A, 1, B[1], B[4], B[7]),
        row_dot(A, 1, B[2], B[5], B[8]),
        row_dot(A, 2, B[0], B[3], B[6]),
        row_dot(A, 2, B[1], B[4], B[7]),
        row_dot(A, 2, B[2], B[5], B[8]),
    )


@jit(inline="always")  # inlined: its sines and cosines are shared with M_SG's of the same angles
def _euler_kinematics(roll, pitch, w0, w1, w2):
    """R(Omega) of eq. 4 (a row-major 9-tuple), dOmega/dt = R omega and Rdot omega (3-tuples)."""
    R = euler_rate_terms(roll, pitch)
    dOm = (row_dot(R, 0, w0, w1, w2), row_dot(R, 1, w0, w1, w2), row_dot(R, 2, w0, w1, w2))
    Rd = euler_rate_dot_terms(roll, pitch, dOm[0], dOm[1])
    Rdw = (row_dot(Rd, 0, w0, w1, w2), row_dot(Rd, 1, w0, w1, w2), row_dot(Rd, 2, w0, w1, w2))
    return R, dOm, Rdw


@jit
def _surface_channel(e1, e2, F_i, k, q, eps):
    """(S_i, chi_i, Lambda_i = chi_i + F_i) of one channel with errors e1, e2 (eq. 26-30,
    :mod:`nonlinear.sliding`)."""
    hv, hp = h_and_prime(e1, k, q, eps)
    chi = 0.0 if e2 == 0.0 else (0.5 + hp) * e2  # no inf * 0 for the printed exponent
    return e2 + 0.5 * e1 + hv, chi, chi + F_i


@jit
def _switching_term(S_i, lam_i, z_i, params):
    """The switching term of channel i [rad/s^2] of the ``switching`` option.

    The laws (:ref:`implementation`): lambda_i sign(S_i) or sat(S_i / width) (law 0), lambda_i
    sat(S_i / phi_i) with phi_i = layer lambda_i (1), lambda_i proj(S_i / (lambda_i h)) (2),
    super-twisting (3).
    """
    law = params.switching_law
    if law == 0.0:
        return lam_i * switch(S_i, params.width)
    if law == 1.0:
        return lam_i * switch(S_i, params.layer * lam_i)
    if law == 2.0:
        return implicit_switch(S_i, lam_i, params.computer_sample_time_s)
    return super_twisting_term(S_i, z_i, params.st_alpha)


@jit(inline="always")
def _surface(ms, params):
    """The sliding-mode part at measurement ``ms`` with ``params`` but its switching term:
    (S, chi, Lambda, B, R, G, Upsilon), G the reaching gain of -G S, R = R(Omega) of eq. 4.

    Error system (eq. 16): B = R J^-1, F = Rdot omega + B (-omega x J omega - Jdot omega + M_SG)
    - ddOmega_c; surface, Lambda = chi + F and the reaching gain (eq. 26-32).
    """
    roll, pitch, d1d = ms.roll, ms.pitch, ms.d1d
    w0, w1, w2 = ms.w0, ms.w1, ms.w2
    R, dOm, Rdw = _euler_kinematics(roll, pitch, w0, w1, w2)
    J, (djx, djy, djz), Msg, on_grav = ms.J, ms.dJ, ms.Msg, ms.on_grav
    B = _product(R, _inverse3(J))
    Jw0, Jw1, Jw2 = row_dot(J, 0, w0, w1, w2), row_dot(J, 1, w0, w1, w2), row_dot(J, 2, w0, w1, w2)
    # rhs = -omega x J omega - Jdot omega + M_SG
    rhs0 = -(w1 * Jw2 - w2 * Jw1) + on_grav * Msg[0] - d1d * (djx * w0)
    rhs1 = -(w2 * Jw0 - w0 * Jw2) + on_grav * Msg[1] - d1d * (djy * w1)
    rhs2 = -(w0 * Jw1 - w1 * Jw0) + on_grav * Msg[2] - d1d * (djz * w2)
    k, q, eps = params.k, params.q_alpha, params.eps
    c, dc, ddc = ms.Om_c, ms.dOm_c, ms.ddOm_c
    ch0 = _surface_channel(
        roll - c[0],
        dOm[0] - dc[0],
        Rdw[0] + B[0] * rhs0 + B[1] * rhs1 + B[2] * rhs2 - ddc[0],
        k,
        q,
        eps,
    )
    ch1 = _surface_channel(
        pitch - c[1],
        dOm[1] - dc[1],
        Rdw[1] + B[3] * rhs0 + B[4] * rhs1 + B[5] * rhs2 - ddc[1],
        k,
        q,
        eps,
    )
    ch2 = _surface_channel(
        ms.yaw - c[2],
        dOm[2] - dc[2],
        Rdw[2] + B[6] * rhs0 + B[7] * rhs1 + B[8] * rhs2 - ddc[2],
        k,
        q,
        eps,
    )
    S = (ch0[0], ch1[0], ch2[0])
    Lam = (ch0[2], ch1[2], ch2[2])
    G, ups = reaching_gain(norm(S), k, params.m)  # G S: the prescribed-time reaching term
    return S, (ch0[1], ch1[1], ch2[1]), Lam, B, R, G, ups


@jit(inline="always")
def _printed_U_s(S, Lam, G, st, params):
    """U_s = -G S - Lambda - diag(lambda) sign(S) (sat(S / width) with the fixed boundary layer)."""
    width, lam = params.width, st.lam
    return (
        -G * S[0] - Lam[0] - lam[0] * switch(S[0], width),
        -G * S[1] - Lam[1] - lam[1] * switch(S[1], width),
        -G * S[2] - Lam[2] - lam[2] * switch(S[2], width),
    )


@jit(inline="always")
def _sliding_mode(ms, st, params):
    """The printed law's sliding-mode part at measurement ``ms``, states ``st`` (:func:`_read`),
    as a :data:`SlidingMode`: U_s = -G S - Lambda - diag(lambda) sign(S) (sat(S / width) with the
    fixed boundary layer)."""
    S, chi, Lam, B, R, G, ups = _surface(ms, params)
    U_s = _printed_U_s(S, Lam, G, st, params)
    return SlidingMode(S, chi, Lam, U_s, B, _product(ms.J, _inverse3(R)), ups)


@jit(inline="always")
def _sliding_mode_variant(ms, st, params):
    """:func:`_sliding_mode` with the switching term of the variant's ``switching`` option
    (``st`` from :func:`_read_all`)."""
    S, chi, Lam, B, R, G, ups = _surface(ms, params)
    lam, z = st.lam, st.z
    U_s = (
        -G * S[0] - Lam[0] - _switching_term(S[0], lam[0], z[0], params),
        -G * S[1] - Lam[1] - _switching_term(S[1], lam[1], z[1], params),
        -G * S[2] - Lam[2] - _switching_term(S[2], lam[2], z[2], params),
    )
    return SlidingMode(S, chi, Lam, U_s, B, _product(ms.J, _inverse3(R)), ups)


@jit(inline="always")
def _adp(sm, st, params):
    """The actor-critic on the loop (eq. 41-45), in the frame of the ``adp_scaling`` option.

    The ADP sees x~ = s_S S, B~ = s_S B s_M, drift~ = s_S (U_s + Lambda), bound l~ = l / s_M;
    returns (M_RL = s_M M~ [N m] as 3 floats, delta_HJB, dW_a, dW_c), the rates as 15-tuples.
    """
    sS, sM = params.s_S, params.s_M
    S, U_s, Lam, B = sm.S, sm.U_s, sm.Lam, sm.B
    sSM = sS * sM
    Bt = (
        sSM * B[0],
        sSM * B[1],
        sSM * B[2],
        sSM * B[3],
        sSM * B[4],
        sSM * B[5],
        sSM * B[6],
        sSM * B[7],
        sSM * B[8],
    )
    Mt, delta, dW_a, dW_c = paper_weight_rate_tuples(
        (sS * S[0], sS * S[1], sS * S[2]),
        Bt,
        (sS * (U_s[0] + Lam[0]), sS * (U_s[1] + Lam[1]), sS * (U_s[2] + Lam[2])),
        _row_major(params.Q),
        _diagonal(params.R),
        params.l / sM,
        st.W_a,
        st.W_c,
        params.A1,
        params.A2,
        params.p_a,
        params.p_c,
        params.tau,
        params.w_a,
        params.w_c,
    )
    return (sM * Mt[0], sM * Mt[1], sM * Mt[2]), delta, dW_a, dW_c


@jit
def _gain_projection(ups, S_i, rho_i, xi):
    """(v_i, U_RL,i): v_i = max{0, -rho_i a / (a^2 + xi)}, U_RL,i = -v_i a, a = Upsilon S_i / 2."""
    a = 0.5 * ups * S_i
    v = max(0.0, -rho_i * a / (a * a + xi))
    return v, -v * a


@jit(inline="always")
def _command(sm, st, params, M_rl, delta):
    """The moment command u [N m] (3 floats) and the logged signals (a tuple in the order of
    :data:`SIGNALS`) from the sliding-mode part and the actor's M_RL and delta_HJB."""
    ups, xi, S, B, Binv = sm.ups, params.xi, sm.S, sm.B, sm.B_inv
    # U_RL = -Upsilon diag(v) S / 2 with rho = B M_RL (eq. 46)
    v0, U_rl0 = _gain_projection(ups, S[0], row_dot(B, 0, M_rl[0], M_rl[1], M_rl[2]), xi)
    v1, U_rl1 = _gain_projection(ups, S[1], row_dot(B, 1, M_rl[0], M_rl[1], M_rl[2]), xi)
    v2, U_rl2 = _gain_projection(ups, S[2], row_dot(B, 2, M_rl[0], M_rl[1], M_rl[2]), xi)
    U_s0, U_s1, U_s2 = sm.U_s
    u = (
        row_dot(Binv, 0, U_s0 + U_rl0, U_s1 + U_rl1, U_s2 + U_rl2),  # u = B^-1 (U_s + U_RL)
        row_dot(Binv, 1, U_s0 + U_rl0, U_s1 + U_rl1, U_s2 + U_rl2),
        row_dot(Binv, 2, U_s0 + U_rl0, U_s1 + U_rl1, U_s2 + U_rl2),
    )
    na = 0.0
    nc = 0.0
    for j in range(NB):
        na += st.W_a[j] ** 2
        nc += st.W_c[j] ** 2
    sig = (
        S[0],
        S[1],
        S[2],
        sm.chi[0],
        sm.chi[1],
        sm.chi[2],
        v0,
        v1,
        v2,
        M_rl[0],
        M_rl[1],
        M_rl[2],
        row_dot(Binv, 0, U_rl0, U_rl1, U_rl2),
        row_dot(Binv, 1, U_rl0, U_rl1, U_rl2),
        row_dot(Binv, 2, U_rl0, U_rl1, U_rl2),
        row_dot(Binv, 0, U_s0, U_s1, U_s2),
        row_dot(Binv, 1, U_s0, U_s1, U_s2),
        row_dot(Binv, 2, U_s0, U_s1, U_s2),
        ups,
        delta,
        math.sqrt(na),
        math.sqrt(nc),
    )
    return u, sig


#: the weight rates with the ADP off
_FROZEN = (0.0,) * NB


@jit
def _predicted(ms, u, horizon, mass):
    """The :data:`Measurement` ``ms`` with its attitude and body rates predicted ``horizon`` [s]
    ahead by the nominal model driven by the moment command ``u`` [N m], and M_SG at the predicted
    attitude (``mass`` of :func:`_read_all`; :ref:`implementation-prediction`)::

        omega^ = omega + horizon J^-1 (-omega x J omega - Jdot omega + M_SG + u)
        Omega^ = Omega + horizon R(Omega) (omega + omega^) / 2
    """
    w0, w1, w2 = ms.w0, ms.w1, ms.w2
    J, (djx, djy, djz), Msg, on_grav, d1d = ms.J, ms.dJ, ms.Msg, ms.on_grav, ms.d1d
    Jw0, Jw1, Jw2 = row_dot(J, 0, w0, w1, w2), row_dot(J, 1, w0, w1, w2), row_dot(J, 2, w0, w1, w2)
    rhs0 = -(w1 * Jw2 - w2 * Jw1) + on_grav * Msg[0] - d1d * (djx * w0) + u[0]
    rhs1 = -(w2 * Jw0 - w0 * Jw2) + on_grav * Msg[1] - d1d * (djy * w1) + u[1]
    rhs2 = -(w0 * Jw1 - w1 * Jw0) + on_grav * Msg[2] - d1d * (djz * w2) + u[2]
    Ji = _inverse3(J)
    p0 = w0 + horizon * row_dot(Ji, 0, rhs0, rhs1, rhs2)
    p1 = w1 + horizon * row_dot(Ji, 1, rhs0, rhs1, rhs2)
    p2 = w2 + horizon * row_dot(Ji, 2, rhs0, rhs1, rhs2)
    R = euler_rate_terms(ms.roll, ms.pitch)
    a0, a1, a2 = 0.5 * (w0 + p0), 0.5 * (w1 + p1), 0.5 * (w2 + p2)
    roll = ms.roll + horizon * row_dot(R, 0, a0, a1, a2)
    pitch = ms.pitch + horizon * row_dot(R, 1, a0, a1, a2)
    yaw = ms.yaw + horizon * row_dot(R, 2, a0, a1, a2)
    return Measurement(
        roll,
        pitch,
        yaw,
        p0,
        p1,
        p2,
        d1d,
        ms.Om_c,
        ms.dOm_c,
        ms.ddOm_c,
        J,
        ms.dJ,
        _gravity(roll, pitch, mass),
        on_grav,
    )


@jit(inline="always")
def _on_printed_path(params, extended):
    """Whether the instance runs the printed law (sign(S) or the fixed boundary layer, no
    prediction, no low-pass, the 33 states): :func:`_printed_terms`, else :func:`_variant_terms`
    (``extended`` of :func:`_read_all`).

    The two give the same at such an instance; the printed law's compiled path carries none of
    the variants' branches and settings."""
    return (
        params.switching_law == 0.0
        and params.delay_compensation_s == 0.0
        and params.lowpass_rate == 0.0
        and extended == 0.0
    )


@jit
def _evaluate(y, xc, params, pn):
    """:func:`_printed_terms` at the arrays."""
    ms, st = _read(y, xc, pn)
    return _printed_terms(ms, st, params)


@jit(inline="always")
def _printed_terms(ms, st, params):
    """The printed law's whole evaluation at one measurement: (u, the logged signals, dxc's
    entries as (lambda rates, dW_a, dW_c) tuples; the weight rates are zeros with the ADP off)."""
    sm = _sliding_mode(ms, st, params)
    M_rl, delta, dW_a, dW_c = (0.0, 0.0, 0.0), 0.0, _FROZEN, _FROZEN
    if params.adp:
        M_rl, delta, dW_a, dW_c = _adp(sm, st, params)
    u, sig = _command(sm, st, params, M_rl, delta)
    c = params.c  # d lambda_i / dt = c_i |S_i|
    lam_rates = (c[0] * abs(sm.S[0]), c[1] * abs(sm.S[1]), c[2] * abs(sm.S[2]))
    return u, sig, (lam_rates, dW_a, dW_c)


@jit(inline="always")
def _printed_rates(ms, st, params):
    """dxc's entries of :func:`_printed_terms` (the same operations), without what only the
    command and the logged signals need (B^-1, the gain projection, u, the weight norms)."""
    S, chi, Lam, B, _R, G, ups = _surface(ms, params)
    dW_a, dW_c = _FROZEN, _FROZEN
    if params.adp:  # _adp reads S, U_s, Lambda and B of the sliding-mode part only
        sm = SlidingMode(S, chi, Lam, _printed_U_s(S, Lam, G, st, params), B, None, ups)
        dW_a, dW_c = _adp(sm, st, params)[2:]
    c = params.c
    return (c[0] * abs(S[0]), c[1] * abs(S[1]), c[2] * abs(S[2])), dW_a, dW_c


@jit
def _evaluate_variant(y, xc, params, pn):
    """:func:`_variant_terms` at the arrays."""
    ms, st, mass, _ = _read_all(y, xc, pn)
    return _variant_terms(ms, st, params, mass)


@jit
def _variant_terms(ms, st, params, mass):
    """:func:`_printed_terms` of a variant (:ref:`implementation`), from :func:`_read_all`:
    (u, the logged signals, dxc's entries as (lambda rates, dW_a, dW_c, dz, dM_f) tuples; dz and
    dM_f zeros in a variant without those states)."""
    if (
        params.delay_compensation_s > 0.0
    ):  # delay compensation: the law is evaluated at the predicted measurement
        applied = st.M_f
        if (
            params.lowpass_rate == 0.0
        ):  # the command of the sliding-mode part at the measurement as read
            first = _sliding_mode_variant(ms, st, params)
            applied = (
                row_dot(first.B_inv, 0, first.U_s[0], first.U_s[1], first.U_s[2]),
                row_dot(first.B_inv, 1, first.U_s[0], first.U_s[1], first.U_s[2]),
                row_dot(first.B_inv, 2, first.U_s[0], first.U_s[1], first.U_s[2]),
            )
        ms = _predicted(ms, applied, params.delay_compensation_s, mass)
    sm = _sliding_mode_variant(ms, st, params)
    M_rl, delta, dW_a, dW_c = (0.0, 0.0, 0.0), 0.0, _FROZEN, _FROZEN
    if params.adp:
        M_rl, delta, dW_a, dW_c = _adp(sm, st, params)
    u, sig = _command(sm, st, params, M_rl, delta)
    c = params.c
    lam_rates = (
        c[0] * abs(sm.S[0]),
        c[1] * abs(sm.S[1]),
        c[2] * abs(sm.S[2]),
    )  # d lambda_i / dt = c_i |S_i|
    b = params.st_beta  # d z_i / dt = beta sign(S_i) (super-twisting; 0 otherwise)
    z_rates = (b * switch(sm.S[0], 0.0), b * switch(sm.S[1], 0.0), b * switch(sm.S[2], 0.0))
    mf_rates = (0.0, 0.0, 0.0)
    if params.lowpass_rate > 0.0:  # the low-passed moment is the command; d M_f / dt = a (u - M_f)
        M_f, a = st.M_f, params.lowpass_rate
        mf_rates = (a * (u[0] - M_f[0]), a * (u[1] - M_f[1]), a * (u[2] - M_f[2]))
        u = M_f
    return u, sig, (lam_rates, dW_a, dW_c, z_rates, mf_rates)


@jit(inline="always")
def _vector3(v):
    out = np.empty(3)
    out[0], out[1], out[2] = v
    return out


@jit(inline="always")
def _printed_state_rates(rates):
    """dxc (float64[33]) from the tuples of :func:`_evaluate`."""
    lam_rates, dW_a, dW_c = rates
    dxc = np.empty(BASE_STATES)
    dxc[X_LAM], dxc[X_LAM + 1], dxc[X_LAM + 2] = lam_rates
    for j in range(NB):
        dxc[X_WA + j] = dW_a[j]
        dxc[X_WC + j] = dW_c[j]
    return dxc


@jit(inline="always")
def _state_rates(rates, n):
    """dxc (float64[n], n the instance's number of states) from the tuples of
    :func:`_evaluate_variant`."""
    lam_rates, dW_a, dW_c, z_rates, mf_rates = rates
    dxc = np.empty(n)
    dxc[X_LAM], dxc[X_LAM + 1], dxc[X_LAM + 2] = lam_rates
    for j in range(NB):
        dxc[X_WA + j] = dW_a[j]
        dxc[X_WC + j] = dW_c[j]
    if n > X_Z:
        dxc[X_Z], dxc[X_Z + 1], dxc[X_Z + 2] = z_rates
        dxc[X_MF], dxc[X_MF + 1], dxc[X_MF + 2] = mf_rates
    return dxc


# the tuple of logged signals that _command returns is in this order
assert (S_S, S_CHI, S_V, S_MRL, S_URL, S_US, S_UPS, S_HJB, S_NWA, S_NWC, NSIG) == (
    0,
    3,
    6,
    9,
    12,
    15,
    18,
    19,
    20,
    21,
    22,
)


@jit(inline="always")
def _write_signals(sig, values):
    for i in range(NSIG):
        sig[i] = values[i]


@jit
def _output(t, y, xc, params, pn, sig):
    ms, st, mass, extended = _read_all(y, xc, pn)
    if _on_printed_path(params, extended):
        u, values, _ = _printed_terms(ms, st, params)
    else:
        u, values, _ = _variant_terms(ms, st, params, mass)
    _write_signals(sig, values)
    return _vector3(u)


@jit
def _derivative(t, y, xc, u, params, pn):
    n = xc.shape[0]
    ms, st, mass, extended = _read_all(y, xc, pn)
    if _on_printed_path(params, extended):
        return _printed_state_rates(_printed_rates(ms, st, params))
    return _state_rates(_variant_terms(ms, st, params, mass)[2], n)


@jit
def _output_and_derivative(t, y, xc, params, pn, sig):
    """(:func:`_output`, :func:`_derivative`) at one measurement from one evaluation of the
    surface and the actor-critic (PT-ADP's derivative does not depend on u)."""
    n = xc.shape[0]
    ms, st, mass, extended = _read_all(y, xc, pn)
    if _on_printed_path(params, extended):
        u, values, rates = _printed_terms(ms, st, params)
        dxc = _printed_state_rates(rates)
    else:
        u, values, rates = _variant_terms(ms, st, params, mass)
        dxc = _state_rates(rates, n)
    _write_signals(sig, values)
    return _vector3(u), dxc


class PTADP(Controller):
    """Non-singular prescribed-time sliding mode with actor-critic ADP (the paper's method).

    A vector parameter takes one number for every entry; a weight matrix takes a number
    ``s`` (``s I``), its 3 diagonal entries or the 3x3 matrix.

    Parameters
    ----------
    nominal : nonlinear.vehicle.VehicleModel
        The controller's own model of the vehicle.
    **params
        Keyword parameters declared by ``Params`` (:func:`hmv.registry.parameter_table`).
    """

    name = "ptadp"
    tuning = TuningKnob("T_c", "s", 0.4, 10.0, False, (("T_c", 1.0, 1.0),))
    #: the actor's moment and the reinforcement-learning command, per axis [N m]
    peaks: ClassVar[dict[str, tuple[str, ...]]] = {
        "peak_M_RL_Nm": ("M_RL_x", "M_RL_y", "M_RL_z"),
        "peak_U_RL_Nm": ("U_RL_x", "U_RL_y", "U_RL_z"),
    }
    #: the actor's and the critic's weight vectors
    state_norms = (("W_a_norm", "W_a"), ("W_c_norm", "W_c"))

    class Params(Parameters):
        T_c: float = Field(
            1.5,
            ge=0.01,
            le=1000.0,
            description="prescribed time T_c (from 10 simulation steps of 1 ms to 1000 s) [s]",
        )
        k: float | None = Field(
            None,
            gt=0.0,
            le=1e4,
            description=(
                "sliding gain, > pi / T_c; None: 1.4 pi / T_c (1.4 pi / 0.01 s = 440 at the least "
                "T_c) [1/s]"
            ),
        )
        eps: float = Field(
            0.005,
            gt=0.0,
            le=1.0,
            description="tanh width of the surface term h (1 rad: 57 deg) [rad]",
        )
        xi: float = Field(
            1e-4, gt=0.0, le=1.0, description="gain-projection regulariser xi [rad^2/s^2]"
        )
        Q: matrix3() = Field(
            2.0, validate_default=True, description="ADP state weight, symmetric positive definite"
        )
        R: _DIAGONAL_R = Field(
            1.0, validate_default=True, description="ADP input weight, diagonal positive definite"
        )
        l: float = Field(
            250.0,
            ge=1.0,
            le=1e5,
            description=(
                "actuator capability bounding M_RL (the range of vehicle.surface_moment_max) [N m]"
            ),
        )
        lambda0: vector(3, ge=0.0, le=1e3) = Field(
            0.05, validate_default=True, description="initial switching gains [rad/s^2]"
        )
        c: vector(3, ge=0.0, le=1e3) = Field(
            (0.05, 0.1, 0.1), description="switching-gain adaptation rates [1/s]"
        )
        A1: vector(NB, ge=0.0, le=1e4) = Field(
            5.0, validate_default=True, description="actor learning rates [-]"
        )
        A2: vector(NB, ge=0.0, le=1e4) = Field(
            10.0, validate_default=True, description="critic learning rates [-]"
        )
        p_c: float = Field(0.05, gt=0.0, le=1e3, description="critic synchronisation gain [-]")
        p_a: float = Field(0.15, ge=0.0, le=1e3, description="actor synchronisation gain [-]")
        tau: float = Field(0.005, gt=0.0, le=1.0, description="sign-approximation width in Psi [-]")
        w_a: float = Field(0.01, ge=0.0, le=1e3, description="actor weight leakage [-]")
        w_c: float = Field(0.01, ge=0.0, le=1e3, description="critic weight leakage [-]")
        W_a0: vector(NB, ge=-1e3, le=1e3) = Field(
            0.0, validate_default=True, description="initial actor weights [-]"
        )
        W_c0: vector(NB, ge=-1e3, le=1e3) = Field(
            0.5, validate_default=True, description="initial critic weights [-]"
        )
        exponent: Literal["corrected", "printed"] = Field(
            "corrected", description="exponent of the surface term (module docstring)"
        )
        adp: bool = Field(True, description="run the actor-critic; False: M_RL = 0, weights frozen")
        adp_scaling: Literal["none", "degrees", "normalized"] = Field(
            "none", description="frame the actor-critic works in (module docstring)"
        )
        switching: Literal[
            "sign", "boundary_layer", "boundary_layer_sampled", "implicit", "super_twisting"
        ] = Field(
            "sign",
            description="switching term: the printed sign(S) or a variant (module docstring)",
        )
        boundary_width: float = Field(
            0.005,
            gt=0.0,
            le=10.0,
            description="boundary-layer width, with switching = boundary_layer [rad/s]",
        )
        computer_sample_time_s: float = Field(
            0.002,
            gt=0.0,
            le=0.1,
            description="sample time T_s of the computer the variants are designed for [s]",
        )
        computer_delay_s: float = Field(
            0.004,
            ge=0.0,
            le=0.1,
            description="delay tau of that computer (boundary_layer_sampled) [s]",
        )
        layer_factor: float = Field(
            1.0,
            gt=0.0,
            le=100.0,
            description="kappa of the sampled boundary layer phi = kappa lambda (T_s/2 + tau) [-]",
        )
        st_gain: float = Field(
            1.0,
            gt=0.0,
            le=1e6,
            description="super-twisting L: alpha = 1.5 L^(1/2), beta = 1.1 L [rad/s^3]",
        )
        delay_compensation_s: float = Field(
            0.0,
            ge=0.0,
            le=0.1,
            description="horizon the measurement is predicted across (0: none) [s]",
        )
        moment_lowpass_hz: float | None = Field(
            None,
            gt=0.0,
            le=1000.0,
            description="corner of the moment command's first-order low-pass (None: none) [Hz]",
        )

        @model_validator(mode="after")
        def _gain_above_pi_over_T_c(self):
            if self.k is not None and self.k <= math.pi / self.T_c:
                raise ValueError(
                    f"k: must be > pi / T_c = {math.pi / self.T_c:.6g} "
                    f"(so that m = 1 - pi / (2 k T_c) > 1/2) (got {self.k!r})"
                )
            return self

    state_names, state_units = STATES.names[:BASE_STATES], STATES.units[:BASE_STATES]
    signal_names, signal_units = SIGNALS.names, SIGNALS.units
    output = staticmethod(_output)
    derivative = staticmethod(_derivative)
    output_and_derivative = staticmethod(_output_and_derivative)

    def __init__(self, nominal, **params):
        super().__init__(nominal, **params)
        if self.switching == "super_twisting" or self.moment_lowpass_hz is not None:
            self.state_names, self.state_units = STATES.names, STATES.units  # with z and M_f

    @property
    def k(self) -> float:
        """The sliding gain k [1/s] (1.4 pi / T_c unless given)."""
        return 1.4 * math.pi / self.T_c if self.params.k is None else self.params.k

    @property
    def m(self) -> float:
        """The corrected exponent m = 1 - pi / (2 k T_c)."""
        return exponent_m(self.k, self.T_c)

    def scale_factors(self) -> tuple[float, float]:
        """(s_S, s_M) of the ``adp_scaling`` option (module docstring)."""
        return {"none": (1.0, 1.0), "degrees": (180.0 / math.pi, 1.0), "normalized": (1.0, self.l)}[
            self.adp_scaling
        ]

    def lowpass_rate(self) -> float:
        """The moment low-pass's rate coefficient [1/s], 0 when there is none.

        a = (1 - exp(-2 pi f_c T_s)) / T_s.

        Advanced by forward Euler once per sample of T_s (the discrete update), M_f then follows
        the exact zero-order-hold discretisation of the filter 1 / (1 + s / (2 pi f_c)).
        """
        if self.moment_lowpass_hz is None:
            return 0.0
        T_s = self.computer_sample_time_s
        return -math.expm1(-2.0 * math.pi * self.moment_lowpass_hz * T_s) / T_s

    def pack(self) -> PtadpParams:
        p = self.params
        m = self.m
        s_S, s_M = self.scale_factors()
        law = {
            "sign": 0.0,
            "boundary_layer": 0.0,
            "boundary_layer_sampled": 1.0,
            "implicit": 2.0,
            "super_twisting": 3.0,
        }[p.switching]
        twisting = p.switching == "super_twisting"
        return record_from(
            PtadpParams,
            p,
            k=self.k,
            q_alpha=m if p.exponent == "corrected" else 1.0 - m,
            m=m,
            width=p.boundary_width if p.switching == "boundary_layer" else 0.0,
            s_S=s_S,
            s_M=s_M,
            switching_law=law,
            layer=p.layer_factor * (0.5 * p.computer_sample_time_s + p.computer_delay_s),
            st_alpha=1.5 * math.sqrt(p.st_gain) if twisting else 0.0,
            st_beta=1.1 * p.st_gain if twisting else 0.0,
            lowpass_rate=self.lowpass_rate(),
        )

    def initial_state(self) -> np.ndarray:
        """lambda(0), W_a(0), W_c(0), then z(0) = 0 and M_f(0) = 0 in a variant that has them."""
        extra = np.zeros(len(self.state_names) - BASE_STATES)
        return np.concatenate([self.lambda0, self.W_a0, self.W_c0, extra])

    def options(self) -> dict:
        """The parameters with k resolved and m added; R as its diagonal, a uniform weight
        vector as one number, ``boundary_width`` None unless the boundary layer is on."""
        out = {}
        for key, value in super().options().items():
            if key in ("A1", "A2", "W_a0", "W_c0") and not np.ptp(value):
                value = value[0]
            out[key] = value
            if key == "k":
                out["k"], out["m"] = self.k, self.m
        out["R"] = np.diag(self.R).tolist()
        if self.switching != "boundary_layer":
            out["boundary_width"] = None
        for key, used in self.variant_settings_used().items():
            if not used:
                out[key] = None
        return out

    def variant_settings_used(self) -> dict:
        """Whether each implementation-variant setting acts in this instance (``{name: bool}``)."""
        sw, lowpass = self.switching, self.moment_lowpass_hz is not None
        return {
            "computer_sample_time_s": sw in ("boundary_layer_sampled", "implicit") or lowpass,
            "computer_delay_s": sw == "boundary_layer_sampled",
            "layer_factor": sw == "boundary_layer_sampled",
            "st_gain": sw == "super_twisting",
        }


#: PT-ADP's parameters in compiled code: the fields of ``PTADP.Params`` that the law reads
#: (``params.p_a``), then the values ``pack`` derives from them (:ref:`implementation`)
PtadpParams = params_record(
    "PtadpParams",
    PTADP.Params,
    __name__,
    derived={
        "k": "the sliding gain, resolved (1.4 pi / T_c unless given) [1/s]",
        "q_alpha": "the exponent of the surface term: m, or 1 - m with the printed exponent [-]",
        "m": "the corrected exponent m = 1 - pi / (2 k T_c) [-]",
        "width": "the fixed boundary layer's width (0: sign(S)) [rad/s]",
        "s_S": "the actor-critic's scale of S (adp_scaling) [-]",
        "s_M": "the actor-critic's scale of the moment (adp_scaling) [N m]",
        "switching_law": "0 sign or fixed boundary layer, 1 sampled layer, 2 implicit, "
        "3 super-twisting [-]",
        "layer": "the sampled boundary layer's time kappa (T_s/2 + tau) [s]",
        "st_alpha": "the super-twisting gain alpha = 1.5 L^(1/2) (0: off) [rad^(1/2)/s^(3/2)]",
        "st_beta": "the super-twisting gain beta = 1.1 L (0: off) [rad/s^3]",
        "lowpass_rate": "the moment low-pass's rate coefficient a (0: off) [1/s]",
    },
    exclude=(
        "T_c",
        "k",
        "lambda0",
        "W_a0",
        "W_c0",
        "exponent",
        "adp_scaling",
        "switching",
        "boundary_width",
        "computer_delay_s",
        "layer_factor",
        "st_gain",
        "moment_lowpass_hz",
    ),
    title="PT-ADP's parameters in compiled code.",
)
