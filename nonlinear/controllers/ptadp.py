"""The paper's controller: non-singular prescribed-time sliding mode with actor-critic ADP (PT-ADP).

Implements the paper's sections 3-5, its typesetting errors fixed (:ref:`controller-corrections`), on the
controller interface of :mod:`nonlinear.controllers.base`, with the controller's *nominal* model
only (``pn``: J(delta_1), dJ/d delta_1, M_SG, and the kinematics R, Rdot). Per channel
i = roll gamma, pitch phi, yaw psi:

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

Controller states ``xc``: lambda (3), W_a (15), W_c (15), integrated with the plant.

Parameters: :class:`PTADP.Params` (defaults: the paper's Table 1 as resolved in :ref:`controller-parameters`).
Its options, in more words than one line each:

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
    ``"sign"`` (default, the paper's exact sign(S)) or ``"boundary_layer"``: sat(S / width)
    with ``boundary_width`` [rad/s].

Logged signals (``sig.<name>``): S, chi, v, M_RL, U_RL and U_s expressed as moments
(B^-1 U_RL, B^-1 U_s), per channel; Upsilon; delta_HJB; |W_a|, |W_c|.
"""

from __future__ import annotations

import math
from collections import namedtuple
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from nonlinear import layout as L
from nonlinear._jit import jit
from nonlinear.adp import N_PAPER_BASIS, paper_weight_rates
from nonlinear.controllers.base import Controller, Parameters, matrix3, vector
from nonlinear.packing import Packing, entries, entry, numbered
from nonlinear.plant import (euler_rate_dot_terms, euler_rate_terms, gravity_moment_terms, inertia_terms,
                             row_dot)
from nonlinear.sliding import exponent_m, h_and_prime, norm, reaching_gain, switch

NB = N_PAPER_BASIS
CHANNELS = L.STATE_NAMES[:3]   # gamma, phi, psi

#: packed parameters pc: the gains, then c, Q (row-major), the diagonals of R, A1 and A2
PARAMS = Packing("C_", "NC", (
    entry("K"), entry("Q_ALPHA"), entry("M"), entry("EPS"), entry("XI"), entry("L"), entry("PA"), entry("PC"),
    entry("TAU"), entry("WA"), entry("WC"), entry("ADP"), entry("WIDTH"), entry("SS"), entry("SM"),
    entries("C", "c", CHANNELS), numbered("QW", "Q", 9), numbered("R", "R", 3),
    numbered("A1", "A1_", NB), numbered("A2", "A2_", NB),
))
#: controller states xc
STATES = Packing("X_", "NXC", (
    entries("LAM", "lambda", CHANNELS, "rad/s^2"), numbered("WA", "W_a", NB, "1"), numbered("WC", "W_c", NB, "1"),
))
#: logged signals sig
SIGNALS = Packing("S_", "NSIG", (
    entries("S", "S", CHANNELS, "rad/s"), entries("CHI", "chi", CHANNELS, "rad/s^2"),
    entries("V", "v", CHANNELS, "1/s"), entries("MRL", "M_RL", "xyz", "N m"), entries("URL", "U_RL", "xyz", "N m"),
    entries("US", "U_s", "xyz", "N m"), entry("UPS", "Upsilon", "1"), entry("HJB", "delta_HJB", "1"),
    entry("NWA", "W_a_norm", "1"), entry("NWC", "W_c_norm", "1"),
))
for _packing in (PARAMS, STATES, SIGNALS):
    _packing.export(globals())


# --- one evaluation, held in scalars and tuples ---------------------------------------------------
# Numba keeps tuples off the heap, while a small array costs an allocation and every array view,
# or array argument of a call that is not inlined, an atomic reference-count pair: the hot path
# holds its values in scalars and tuples.
#: The sliding-mode part at one measurement (:func:`_sliding_mode`): S, chi, Lambda = chi + F and
#: U_s per channel (3-tuples), B = R J^-1 and B^-1 = J R^-1 (row-major 9-tuples), Upsilon(S).
SlidingMode = namedtuple("SlidingMode", ("S", "chi", "Lam", "U_s", "B", "B_inv", "ups"))


@jit
def _inverse3(A):
    """A^-1 of a 3x3 matrix (cofactors)."""
    c00 = A[4] * A[8] - A[5] * A[7]
    c01 = A[5] * A[6] - A[3] * A[8]
    c02 = A[3] * A[7] - A[4] * A[6]
    inv_det = 1.0 / (A[0] * c00 + A[1] * c01 + A[2] * c02)
    return (c00 * inv_det, (A[2] * A[7] - A[1] * A[8]) * inv_det, (A[1] * A[5] - A[2] * A[4]) * inv_det,
            c01 * inv_det, (A[0] * A[8] - A[2] * A[6]) * inv_det, (A[2] * A[3] - A[0] * A[5]) * inv_det,
            c02 * inv_det, (A[1] * A[6] - A[0] * A[7]) * inv_det, (A[0] * A[4] - A[1] * A[3]) * inv_det)


@jit
def _product(A, B):
    """A B for 3x3 matrices (row-major 9-tuples)."""
    return (row_dot(A, 0, B[0], B[3], B[6]), row_dot(A, 0, B[1], B[4], B[7]), row_dot(A, 0, B[2], B[5], B[8]),
            row_dot(A, 1, B[0], B[3], B[6]), row_dot(A, 1, B[1], B[4], B[7]), row_dot(A, 1, B[2], B[5], B[8]),
            row_dot(A, 2, B[0], B[3], B[6]), row_dot(A, 2, B[1], B[4], B[7]), row_dot(A, 2, B[2], B[5], B[8]))


@jit
def _euler_kinematics(roll, pitch, w0, w1, w2):
    """R(Omega) of eq. 4 (a row-major 9-tuple), dOmega/dt = R omega and Rdot omega (3-tuples)."""
    R = euler_rate_terms(roll, pitch)
    dOm = (row_dot(R, 0, w0, w1, w2), row_dot(R, 1, w0, w1, w2), row_dot(R, 2, w0, w1, w2))
    Rd = euler_rate_dot_terms(roll, pitch, dOm[0], dOm[1])
    Rdw = (row_dot(Rd, 0, w0, w1, w2), row_dot(Rd, 1, w0, w1, w2), row_dot(Rd, 2, w0, w1, w2))
    return R, dOm, Rdw


@jit
def _surface_channel(y, i, dOm_i, F_i, k, q, eps):
    """(S_i, chi_i, Lambda_i = chi_i + F_i) of channel i (eq. 26-30, :mod:`nonlinear.sliding`)."""
    e1 = y[L.Y_OM + i] - y[L.Y_OMC + i]
    e2 = dOm_i - y[L.Y_DOMC + i]
    hv, hp = h_and_prime(e1, k, q, eps)
    chi = 0.0 if e2 == 0.0 else (0.5 + hp) * e2  # no inf * 0 for the printed exponent
    return e2 + 0.5 * e1 + hv, chi, chi + F_i


@jit(inline="always")
def _sliding_mode(y, xc, pc, pn):
    """The sliding-mode part at measurement y with nominal model pn, as a :data:`SlidingMode`.

    Error system (eq. 16): B = R J^-1, F = Rdot omega + B (-omega x J omega - Jdot omega + M_SG)
    - ddOmega_c; surface, Lambda = chi + F and U_s (eq. 26-32). Scalars and tuples only: this
    runs five times per RK4 step (inlined into output and derivative: no call with arrays).
    """
    roll, pitch, d1, d1d = y[L.Y_OM], y[L.Y_OM + 1], y[L.Y_D1], y[L.Y_D1D]
    w0, w1, w2 = y[L.Y_W], y[L.Y_W + 1], y[L.Y_W + 2]
    R, dOm, Rdw = _euler_kinematics(roll, pitch, w0, w1, w2)
    # nominal J(delta_1) and the diagonal of dJ/d delta_1
    J, (djx, djy, djz) = inertia_terms(d1, pn)
    B = _product(R, _inverse3(J))
    Msg = gravity_moment_terms(roll, pitch, d1, pn)
    on_grav = pn[L.P_ON_GRAV]
    Jw0, Jw1, Jw2 = row_dot(J, 0, w0, w1, w2), row_dot(J, 1, w0, w1, w2), row_dot(J, 2, w0, w1, w2)
    # rhs = -omega x J omega - Jdot omega + M_SG
    rhs0 = -(w1 * Jw2 - w2 * Jw1) + on_grav * Msg[0] - d1d * (djx * w0)
    rhs1 = -(w2 * Jw0 - w0 * Jw2) + on_grav * Msg[1] - d1d * (djy * w1)
    rhs2 = -(w0 * Jw1 - w1 * Jw0) + on_grav * Msg[2] - d1d * (djz * w2)
    k, q, eps = pc[C_K], pc[C_Q_ALPHA], pc[C_EPS]
    ch0 = _surface_channel(y, 0, dOm[0], Rdw[0] + B[0] * rhs0 + B[1] * rhs1 + B[2] * rhs2 - y[L.Y_DDOMC], k, q, eps)
    ch1 = _surface_channel(y, 1, dOm[1], Rdw[1] + B[3] * rhs0 + B[4] * rhs1 + B[5] * rhs2 - y[L.Y_DDOMC + 1],
                           k, q, eps)
    ch2 = _surface_channel(y, 2, dOm[2], Rdw[2] + B[6] * rhs0 + B[7] * rhs1 + B[8] * rhs2 - y[L.Y_DDOMC + 2],
                           k, q, eps)
    S = (ch0[0], ch1[0], ch2[0])
    Lam = (ch0[2], ch1[2], ch2[2])
    # U_s = -G S - Lambda - diag(lambda) sign(S), G S the prescribed-time reaching term
    G, ups = reaching_gain(norm(S), k, pc[C_M])
    width = pc[C_WIDTH]
    U_s = (-G * S[0] - Lam[0] - xc[X_LAM] * switch(S[0], width),
           -G * S[1] - Lam[1] - xc[X_LAM + 1] * switch(S[1], width),
           -G * S[2] - Lam[2] - xc[X_LAM + 2] * switch(S[2], width))
    return SlidingMode(S, (ch0[1], ch1[1], ch2[1]), Lam, U_s, B, _product(J, _inverse3(R)), ups)


@jit(inline="always")
def _adp(sm, xc, pc, dW_a, dW_c):
    """The actor-critic on the loop (eq. 41-45), in the frame of the ``adp_scaling`` option.

    The ADP sees x~ = s_S S, B~ = s_S B s_M, drift~ = s_S (U_s + Lambda), bound l~ = l / s_M;
    fills the weight rates dW_a, dW_c and returns (M_RL = s_M M~ [N m] as 3 floats, delta_HJB).
    """
    sS, sM = pc[C_SS], pc[C_SM]
    S, U_s, Lam, B = sm.S, sm.U_s, sm.Lam, sm.B
    sSM = sS * sM
    Bt = (sSM * B[0], sSM * B[1], sSM * B[2], sSM * B[3], sSM * B[4], sSM * B[5], sSM * B[6], sSM * B[7], sSM * B[8])
    q = C_QW
    Q = (pc[q], pc[q + 1], pc[q + 2], pc[q + 3], pc[q + 4], pc[q + 5], pc[q + 6], pc[q + 7], pc[q + 8])
    Mt, delta = paper_weight_rates(
        (sS * S[0], sS * S[1], sS * S[2]), Bt,
        (sS * (U_s[0] + Lam[0]), sS * (U_s[1] + Lam[1]), sS * (U_s[2] + Lam[2])),
        Q, (pc[C_R], pc[C_R + 1], pc[C_R + 2]), pc[C_L] / sM,
        xc[X_WA:X_WA + NB], xc[X_WC:X_WC + NB], pc[C_A1:C_A1 + NB], pc[C_A2:C_A2 + NB],
        pc[C_PA], pc[C_PC], pc[C_TAU], pc[C_WA], pc[C_WC], dW_a, dW_c)
    return (sM * Mt[0], sM * Mt[1], sM * Mt[2]), delta


@jit
def _gain_projection(ups, S_i, rho_i, xi):
    """(v_i, U_RL,i): v_i = max{0, -rho_i a / (a^2 + xi)}, U_RL,i = -v_i a, a = Upsilon S_i / 2."""
    a = 0.5 * ups * S_i
    v = max(0.0, -rho_i * a / (a * a + xi))
    return v, -v * a


@jit(inline="always")
def _command(sm, xc, pc, sig, dW_a, dW_c):
    """The moment command u [N m] from the sliding-mode part; fills the logged signals and, with
    the ADP on, the weight rates dW_a, dW_c (left as they are with it off)."""
    M_rl = (0.0, 0.0, 0.0)
    delta = 0.0
    if pc[C_ADP] != 0.0:
        M_rl, delta = _adp(sm, xc, pc, dW_a, dW_c)
    ups, xi, S, B, Binv = sm.ups, pc[C_XI], sm.S, sm.B, sm.B_inv
    # U_RL = -Upsilon diag(v) S / 2 with rho = B M_RL (eq. 46)
    v0, U_rl0 = _gain_projection(ups, S[0], row_dot(B, 0, M_rl[0], M_rl[1], M_rl[2]), xi)
    v1, U_rl1 = _gain_projection(ups, S[1], row_dot(B, 1, M_rl[0], M_rl[1], M_rl[2]), xi)
    v2, U_rl2 = _gain_projection(ups, S[2], row_dot(B, 2, M_rl[0], M_rl[1], M_rl[2]), xi)
    U_s0, U_s1, U_s2 = sm.U_s
    u = np.empty(3)
    for i in range(3):
        u[i] = row_dot(Binv, i, U_s0 + U_rl0, U_s1 + U_rl1, U_s2 + U_rl2)  # u = B^-1 (U_s + U_RL)
        sig[S_S + i] = S[i]
        sig[S_CHI + i] = sm.chi[i]
        sig[S_MRL + i] = M_rl[i]
        sig[S_URL + i] = row_dot(Binv, i, U_rl0, U_rl1, U_rl2)
        sig[S_US + i] = row_dot(Binv, i, U_s0, U_s1, U_s2)
    sig[S_V], sig[S_V + 1], sig[S_V + 2] = v0, v1, v2
    sig[S_UPS] = ups
    sig[S_HJB] = delta
    na = 0.0
    nc = 0.0
    for j in range(NB):
        na += xc[X_WA + j] ** 2
        nc += xc[X_WC + j] ** 2
    sig[S_NWA] = math.sqrt(na)
    sig[S_NWC] = math.sqrt(nc)
    return u


@jit
def _output(t, y, xc, pc, pn, sig):
    rates = np.empty(2 * NB)  # not needed here: the derivative integrates them
    return _command(_sliding_mode(y, xc, pc, pn), xc, pc, sig, rates[:NB], rates[NB:])


@jit(inline="always")
def _switching_gain_rates(sm, pc, dxc):
    for i in range(3):
        dxc[X_LAM + i] = pc[C_C + i] * abs(sm.S[i])  # d lambda_i / dt = c_i |S_i|


@jit
def _derivative(t, y, xc, u, pc, pn):
    sm = _sliding_mode(y, xc, pc, pn)
    dxc = np.zeros(NXC)  # weights frozen without the ADP
    _switching_gain_rates(sm, pc, dxc)
    if pc[C_ADP] != 0.0:
        _adp(sm, xc, pc, dxc[X_WA:X_WA + NB], dxc[X_WC:X_WC + NB])
    return dxc


@jit
def _output_and_derivative(t, y, xc, pc, pn, sig):
    """(:func:`_output`, :func:`_derivative`) at one measurement from one evaluation of the
    surface and the actor-critic (PT-ADP's derivative does not depend on u)."""
    sm = _sliding_mode(y, xc, pc, pn)
    dxc = np.zeros(NXC)
    _switching_gain_rates(sm, pc, dxc)
    return _command(sm, xc, pc, sig, dxc[X_WA:X_WA + NB], dxc[X_WC:X_WC + NB]), dxc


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

    class Params(Parameters):
        T_c: float = Field(1.5, gt=0.0, description="prescribed time T_c [s]")
        k: float | None = Field(None, gt=0.0, description="sliding gain, > pi / T_c; None: 1.4 pi / T_c [1/s]")
        eps: float = Field(0.005, gt=0.0, description="tanh width of the surface term h [rad]")
        xi: float = Field(1e-4, gt=0.0, description="gain-projection regulariser xi [rad^2/s^2]")
        Q: matrix3() = Field(2.0, validate_default=True, description="ADP state weight, symmetric positive definite")
        R: matrix3(diagonal_only=True, reason="the input cost L(M) of eq. 35 is defined for diagonal R") = Field(
            1.0, validate_default=True, description="ADP input weight, diagonal positive definite")
        l: float = Field(250.0, gt=0.0, description="actuator capability bounding M_RL [N m]")
        lambda0: vector(3, ge=0.0) = Field(0.05, validate_default=True, description="initial switching gains [rad/s^2]")
        c: vector(3, ge=0.0) = Field((0.05, 0.1, 0.1), description="switching-gain adaptation rates [1/s]")
        A1: vector(NB, ge=0.0) = Field(5.0, validate_default=True, description="actor learning rates [-]")
        A2: vector(NB, ge=0.0) = Field(10.0, validate_default=True, description="critic learning rates [-]")
        p_c: float = Field(0.05, gt=0.0, description="critic synchronisation gain [-]")
        p_a: float = Field(0.15, ge=0.0, description="actor synchronisation gain [-]")
        tau: float = Field(0.005, gt=0.0, description="sign-approximation width in Psi [-]")
        w_a: float = Field(0.01, ge=0.0, description="actor weight leakage [-]")
        w_c: float = Field(0.01, ge=0.0, description="critic weight leakage [-]")
        W_a0: vector(NB) = Field(0.0, validate_default=True, description="initial actor weights [-]")
        W_c0: vector(NB) = Field(0.5, validate_default=True, description="initial critic weights [-]")
        exponent: Literal["corrected", "printed"] = Field("corrected", description="exponent of the surface term (module docstring)")
        adp: bool = Field(True, description="run the actor-critic; False: M_RL = 0, weights frozen")
        adp_scaling: Literal["none", "degrees", "normalized"] = Field("none", description="frame the actor-critic works in (module docstring)")
        switching: Literal["sign", "boundary_layer"] = Field("sign", description="sign(S) or sat(S / boundary_width)")
        boundary_width: float = Field(0.005, gt=0.0, description="boundary-layer width, with switching = boundary_layer [rad/s]")

        @model_validator(mode="after")
        def _gain_above_pi_over_T_c(self):
            if self.k is not None and self.k <= math.pi / self.T_c:
                raise ValueError(f"k: must be > pi / T_c = {math.pi / self.T_c:.6g} "
                                 f"(so that m = 1 - pi / (2 k T_c) > 1/2) (got {self.k!r})")
            return self

    state_names, state_units = STATES.names, STATES.units
    signal_names, signal_units = SIGNALS.names, SIGNALS.units
    output = staticmethod(_output)
    derivative = staticmethod(_derivative)
    output_and_derivative = staticmethod(_output_and_derivative)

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
        return {"none": (1.0, 1.0), "degrees": (180.0 / math.pi, 1.0),
                "normalized": (1.0, self.l)}[self.adp_scaling]

    def pack(self) -> np.ndarray:
        p = self.params
        m = self.m
        s_S, s_M = self.scale_factors()
        return PARAMS.pack(K=self.k, Q_ALPHA=m if p.exponent == "corrected" else 1.0 - m, M=m, EPS=p.eps,
                           XI=p.xi, L=p.l, PA=p.p_a, PC=p.p_c, TAU=p.tau, WA=p.w_a, WC=p.w_c, ADP=float(p.adp),
                           WIDTH=p.boundary_width if p.switching == "boundary_layer" else 0.0, SS=s_S, SM=s_M,
                           C=p.c, QW=np.ravel(p.Q), R=np.diag(p.R), A1=p.A1, A2=p.A2)

    def initial_state(self) -> np.ndarray:
        return np.concatenate([self.lambda0, self.W_a0, self.W_c0])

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
        return out
