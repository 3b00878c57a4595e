"""The paper's controller: non-singular prescribed-time sliding mode with actor-critic ADP (PT-ADP).

Implements CONTROLLER.md (paper sections 3-5, typesetting errors fixed as marked there) on the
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

Options (each recorded by :meth:`PTADP.options`; defaults are the paper's):

``exponent``
    ``"corrected"`` (default): alpha's exponent is m = 1 - pi/(2 k T_c), the only one for which
    chi is finite at e1 = 0 and Lemma 1 holds on the surface. ``"printed"``: the exponent
    pi/(2 k T_c) of the paper's eq. 26, kept to demonstrate that it fails.
``adp``
    ``True`` (default): the actor-critic runs. ``False``: M_RL = 0, v = 0, U_RL = 0, weights frozen.
``adp_scaling``
    How the actor-critic sees the loop (CONTROLLER.md "Units matter"): with the paper's SI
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

import numpy as np

from nonlinear import layout as L
from nonlinear._jit import jit
from nonlinear.adp import N_PAPER_BASIS, paper_basis_gradient, weight_rates
from nonlinear.controllers.base import Controller, check_positive, check_vector
from nonlinear.plant import R_dot, R_matrix, gravity_moment, inertia, inertia_derivative
from nonlinear.sliding import exponent_m, h_and_prime, norm, reaching_gain, switch
from workbench.errors import ConfigError, unknown_name

NB = N_PAPER_BASIS
CHANNELS = ("gamma", "phi", "psi")
EXPONENTS = ("corrected", "printed")
SCALINGS = ("none", "degrees", "normalized")
SWITCHINGS = ("sign", "boundary_layer")

# --- packed parameters pc ----------------------------------------------------------------------
(C_K, C_Q_ALPHA, C_M, C_EPS, C_XI, C_L, C_PA, C_PC, C_TAU, C_WA, C_WC,
 C_ADP, C_WIDTH, C_SS, C_SM) = range(15)
C_C = 15             # c (3)
C_QW = 18            # Q, row-major (9)
C_R = 27             # diagonal of R (3)
C_A1 = 30            # diagonal of A1 (15)
C_A2 = C_A1 + NB     # diagonal of A2 (15)
NC = C_A2 + NB

# --- controller states xc -----------------------------------------------------------------------
X_LAM, X_WA, X_WC = 0, 3, 3 + NB
NXC = 3 + 2 * NB

# --- logged signals sig ---------------------------------------------------------------------------
S_S, S_CHI, S_V, S_MRL, S_URL, S_US = 0, 3, 6, 9, 12, 15
S_UPS, S_HJB, S_NWA, S_NWC = 18, 19, 20, 21
NSIG = 22


# --- work array of one evaluation (:func:`_sliding_mode`) -----------------------------------------
W_S, W_CHI, W_LAM, W_US = 0, 3, 6, 9   # S, chi, Lambda, U_s (3 each)
W_B, W_BINV = 12, 21                   # B = R J^-1 and B^-1 = J R^-1, row-major (9 each)
W_UPS = 30                             # Upsilon(S)
W_X, W_DRIFT, W_BT = 31, 34, 37        # the ADP's frame: s_S S, s_S (U_s + Lambda), s_S s_M B (3, 3, 9)
NW = 46


@jit
def _inverse3_into(A, out):
    """out = A^-1 for a 3x3 A (cofactors)."""
    c00 = A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]
    c01 = A[1, 2] * A[2, 0] - A[1, 0] * A[2, 2]
    c02 = A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]
    inv_det = 1.0 / (A[0, 0] * c00 + A[0, 1] * c01 + A[0, 2] * c02)
    out[0, 0] = c00 * inv_det
    out[1, 0] = c01 * inv_det
    out[2, 0] = c02 * inv_det
    out[0, 1] = (A[0, 2] * A[2, 1] - A[0, 1] * A[2, 2]) * inv_det
    out[1, 1] = (A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]) * inv_det
    out[2, 1] = (A[0, 1] * A[2, 0] - A[0, 0] * A[2, 1]) * inv_det
    out[0, 2] = (A[0, 1] * A[1, 2] - A[0, 2] * A[1, 1]) * inv_det
    out[1, 2] = (A[0, 2] * A[1, 0] - A[0, 0] * A[1, 2]) * inv_det
    out[2, 2] = (A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]) * inv_det


@jit
def _mv(A, x):
    """A x for a 3x3 A (explicit: no BLAS call for 3x3)."""
    out = np.empty(3)
    for i in range(3):
        out[i] = A[i, 0] * x[0] + A[i, 1] * x[1] + A[i, 2] * x[2]
    return out


@jit
def _sliding_mode(y, xc, pc, pn):
    """One evaluation of the sliding-mode part at measurement y, nominal model pn.

    Returns the work array (layout ``W_*``): S, chi, Lambda = chi + F, U_s, B = R J^-1,
    B^-1 = J R^-1, Upsilon(S), and the actor-critic's view of them under the ``adp_scaling``
    option: x~ = s_S S, drift~ = s_S (U_s + Lambda), B~ = s_S B s_M. Few temporaries: this runs
    five times per RK4 step.
    """
    w = np.empty(NW)
    Om, omega, d1 = y[L.Y_OM:L.Y_OM + 3], y[L.Y_W:L.Y_W + 3], y[L.Y_D1]
    R = R_matrix(Om)
    J = inertia(d1, pn)
    B = w[W_B:W_B + 9].reshape((3, 3))
    Binv = w[W_BINV:W_BINV + 9].reshape((3, 3))
    _inverse3_into(J, Binv)            # J^-1 for now
    for i in range(3):
        for j in range(3):
            B[i, j] = R[i, 0] * Binv[0, j] + R[i, 1] * Binv[1, j] + R[i, 2] * Binv[2, j]
    Rinv = np.empty((3, 3))
    _inverse3_into(R, Rinv)
    for i in range(3):
        for j in range(3):
            Binv[i, j] = J[i, 0] * Rinv[0, j] + J[i, 1] * Rinv[1, j] + J[i, 2] * Rinv[2, j]
    dOm = _mv(R, omega)
    Rdw = _mv(R_dot(Om, dOm), omega)
    dJ = inertia_derivative(d1, pn)
    Msg = gravity_moment(Om, d1, pn)
    on_grav, d1d = pn[L.P_ON_GRAV], y[L.Y_D1D]
    Jw0 = J[0, 0] * omega[0] + J[0, 1] * omega[1] + J[0, 2] * omega[2]
    Jw1 = J[1, 0] * omega[0] + J[1, 1] * omega[1] + J[1, 2] * omega[2]
    Jw2 = J[2, 0] * omega[0] + J[2, 1] * omega[1] + J[2, 2] * omega[2]
    # rhs = -omega x J omega - Jdot omega + M_SG
    rhs0 = -(omega[1] * Jw2 - omega[2] * Jw1) + on_grav * Msg[0]
    rhs1 = -(omega[2] * Jw0 - omega[0] * Jw2) + on_grav * Msg[1]
    rhs2 = -(omega[0] * Jw1 - omega[1] * Jw0) + on_grav * Msg[2]
    rhs0 -= d1d * (dJ[0, 0] * omega[0] + dJ[0, 1] * omega[1] + dJ[0, 2] * omega[2])
    rhs1 -= d1d * (dJ[1, 0] * omega[0] + dJ[1, 1] * omega[1] + dJ[1, 2] * omega[2])
    rhs2 -= d1d * (dJ[2, 0] * omega[0] + dJ[2, 1] * omega[1] + dJ[2, 2] * omega[2])
    k, q, eps = pc[C_K], pc[C_Q_ALPHA], pc[C_EPS]
    for i in range(3):
        e1 = Om[i] - y[L.Y_OMC + i]
        e2 = dOm[i] - y[L.Y_DOMC + i]
        hv, hp = h_and_prime(e1, k, q, eps)
        F = Rdw[i] + B[i, 0] * rhs0 + B[i, 1] * rhs1 + B[i, 2] * rhs2 - y[L.Y_DDOMC + i]
        chi = 0.0 if e2 == 0.0 else (0.5 + hp) * e2  # no inf * 0 for the printed exponent
        w[W_S + i] = e2 + 0.5 * e1 + hv
        w[W_CHI + i] = chi
        w[W_LAM + i] = chi + F
    G, ups = reaching_gain(norm(w[W_S:W_S + 3]), k, pc[C_M])
    width = pc[C_WIDTH]
    for i in range(3):
        S_i = w[W_S + i]
        w[W_US + i] = -G * S_i - w[W_LAM + i] - xc[X_LAM + i] * switch(S_i, width)
    w[W_UPS] = ups
    sS, sM = pc[C_SS], pc[C_SM]
    for i in range(3):
        w[W_X + i] = sS * w[W_S + i]
        w[W_DRIFT + i] = sS * (w[W_US + i] + w[W_LAM + i])
    for j in range(9):
        w[W_BT + j] = sS * sM * w[W_B + j]
    return w


@jit
def _adp(w, xc, pc):
    """The actor-critic on the loop, in the frame of the ``adp_scaling`` option.

    The ADP sees x~ = s_S S, B~ = s_S B s_M, drift~ = s_S (U_s + Lambda), bound l~ = l / s_M;
    returns (M_RL = s_M M~ [N m], dW_a, dW_c, delta_HJB).
    """
    x = w[W_X:W_X + 3]
    Mt, dWa, dWc, delta = weight_rates(
        x, paper_basis_gradient(x), w[W_BT:W_BT + 9].reshape((3, 3)), w[W_DRIFT:W_DRIFT + 3],
        pc[C_QW:C_QW + 9].reshape((3, 3)), pc[C_R:C_R + 3], pc[C_L] / pc[C_SM],
        xc[X_WA:X_WA + NB], xc[X_WC:X_WC + NB], pc[C_A1:C_A1 + NB], pc[C_A2:C_A2 + NB],
        pc[C_PA], pc[C_PC], pc[C_TAU], pc[C_WA], pc[C_WC])
    return pc[C_SM] * Mt, dWa, dWc, delta


@jit
def _output(t, y, xc, pc, pn, sig):
    w = _sliding_mode(y, xc, pc, pn)
    M_rl = np.zeros(3)
    delta = 0.0
    if pc[C_ADP] != 0.0:
        M_rl, dWa, dWc, delta = _adp(w, xc, pc)
    ups = w[W_UPS]
    U_rl = np.empty(3)
    total = np.empty(3)
    for i in range(3):
        rho = w[W_B + 3 * i] * M_rl[0] + w[W_B + 3 * i + 1] * M_rl[1] + w[W_B + 3 * i + 2] * M_rl[2]
        a = 0.5 * ups * w[W_S + i]
        v = max(0.0, -rho * a / (a * a + pc[C_XI]))
        U_rl[i] = -v * a
        total[i] = w[W_US + i] + U_rl[i]
        sig[S_S + i] = w[W_S + i]
        sig[S_CHI + i] = w[W_CHI + i]
        sig[S_V + i] = v
        sig[S_MRL + i] = M_rl[i]
    Binv = w[W_BINV:W_BINV + 9].reshape((3, 3))
    sig[S_URL:S_URL + 3] = _mv(Binv, U_rl)
    sig[S_US:S_US + 3] = _mv(Binv, w[W_US:W_US + 3])
    sig[S_UPS] = ups
    sig[S_HJB] = delta
    na = 0.0
    nc = 0.0
    for j in range(NB):
        na += xc[X_WA + j] ** 2
        nc += xc[X_WC + j] ** 2
    sig[S_NWA] = math.sqrt(na)
    sig[S_NWC] = math.sqrt(nc)
    return _mv(Binv, total)


@jit
def _derivative(t, y, xc, u, pc, pn):
    w = _sliding_mode(y, xc, pc, pn)
    dxc = np.zeros(NXC)
    for i in range(3):
        dxc[X_LAM + i] = pc[C_C + i] * abs(w[W_S + i])
    if pc[C_ADP] != 0.0:
        M_rl, dWa, dWc, delta = _adp(w, xc, pc)
        dxc[X_WA:X_WA + NB] = dWa
        dxc[X_WC:X_WC + NB] = dWc
    return dxc


def _matrix3(field: str, value, *, diagonal_only: bool) -> np.ndarray:
    """A symmetric positive definite 3x3 weight from a scalar (s I), 3 diagonal entries or a 3x3."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(field, "must be a number, 3 numbers (diagonal) or a 3x3 matrix", value) from None
    if a.ndim == 0 or a.shape == (3,):
        a = np.diag(np.broadcast_to(a, (3,)))
    if a.shape != (3, 3):
        raise ConfigError(field, "must be a number, 3 numbers (diagonal) or a 3x3 matrix", value)
    if not np.all(np.isfinite(a)):
        raise ConfigError(field, "must be finite", value)
    if diagonal_only and np.any(a != np.diag(np.diag(a))):
        raise ConfigError(field, "must be diagonal (the input cost L(M) of eq. 35 is defined for diagonal R)", value)
    if not np.allclose(a, a.T, rtol=0.0, atol=1e-12 * np.abs(a).max()):
        raise ConfigError(field, "must be symmetric", value)
    if np.linalg.eigvalsh(a).min() <= 0.0:
        raise ConfigError(field, "must be positive definite (every eigenvalue > 0)", value)
    return a


def _choice(field: str, value, allowed) -> str:
    if value not in allowed:
        raise unknown_name(field, value, allowed)
    return value


class PTADP(Controller):
    """Non-singular prescribed-time sliding mode with actor-critic ADP (the paper's method).

    Parameters (keyword-only; defaults: the paper's Table 1 as resolved in CONTROLLER.md)
    ----------
    nominal : nonlinear.vehicle.VehicleModel
        The controller's model of the vehicle.
    T_c : float
        Prescribed time [s], > 0 (1.5).
    k : float, optional
        Sliding gain, > pi / T_c (default 1.4 pi / T_c).
    eps : float
        Surface tanh width, > 0 (0.005).
    xi : float
        Gain-projection regulariser, > 0 (1e-4).
    Q, R : float, 3 floats or 3x3
        ADP cost weights, symmetric positive definite; R diagonal (2 I, I).
    l : float
        Actuator capability bounding M_RL [N m], > 0 (250).
    lambda0 : float or 3 floats
        Initial switching gains [rad/s^2], >= 0 (0.05).
    c : float or 3 floats
        Switching-gain adaptation rates [1/s], >= 0 (0.05, 0.1, 0.1).
    A1, A2 : float or 15 floats
        Actor and critic learning rates, >= 0 (5, 10).
    p_c : float
        Critic synchronisation gain, > 0 (0.05).
    p_a : float
        Actor synchronisation gain, >= 0 (0.15).
    tau : float
        Sign-approximation width in Psi, > 0 (0.005).
    w_a, w_c : float
        Weight leakages, >= 0 (0.01).
    W_a0, W_c0 : float or 15 floats
        Initial actor and critic weights (0, 0.5).
    exponent, adp, adp_scaling, switching, boundary_width
        Options, see the module docstring (``"corrected"``, True, ``"none"``, ``"sign"``,
        0.005 rad/s).
    """

    name = "ptadp"
    state_names = (tuple(f"lambda_{c}" for c in CHANNELS)
                   + tuple(f"W_a{j + 1}" for j in range(NB)) + tuple(f"W_c{j + 1}" for j in range(NB)))
    state_units = ("rad/s^2",) * 3 + ("1",) * (2 * NB)
    signal_names = (tuple(f"S_{c}" for c in CHANNELS) + tuple(f"chi_{c}" for c in CHANNELS)
                    + tuple(f"v_{c}" for c in CHANNELS) + ("M_RL_x", "M_RL_y", "M_RL_z")
                    + ("U_RL_x", "U_RL_y", "U_RL_z") + ("U_s_x", "U_s_y", "U_s_z")
                    + ("Upsilon", "delta_HJB", "W_a_norm", "W_c_norm"))
    signal_units = (("rad/s",) * 3 + ("rad/s^2",) * 3 + ("1/s",) * 3 + ("N m",) * 9
                    + ("1", "1", "1", "1"))
    output = staticmethod(_output)
    derivative = staticmethod(_derivative)

    def __init__(self, nominal, *, T_c: float = 1.5, k: float | None = None, eps: float = 0.005,
                 xi: float = 1e-4, Q=2.0, R=1.0, l: float = 250.0, lambda0=0.05,
                 c=(0.05, 0.1, 0.1), A1=5.0, A2=10.0, p_c: float = 0.05, p_a: float = 0.15,
                 tau: float = 0.005, w_a: float = 0.01, w_c: float = 0.01, W_a0=0.0, W_c0=0.5,
                 exponent: str = "corrected", adp: bool = True, adp_scaling: str = "none",
                 switching: str = "sign", boundary_width: float = 0.005):
        super().__init__(nominal)
        self.T_c = check_positive("ptadp.T_c", T_c)
        if k is None:
            k = 1.4 * math.pi / self.T_c
        self.k = check_positive("ptadp.k", k)
        if self.k <= math.pi / self.T_c:
            raise ConfigError("ptadp.k", f"must be > pi / T_c = {math.pi / self.T_c:.6g} "
                                         "(so that m = 1 - pi / (2 k T_c) > 1/2)", k)
        self.eps = check_positive("ptadp.eps", eps)
        self.xi = check_positive("ptadp.xi", xi)
        self.Q = _matrix3("ptadp.Q", Q, diagonal_only=False)
        self.R = _matrix3("ptadp.R", R, diagonal_only=True)
        self.l = check_positive("ptadp.l", l)
        self.lambda0 = check_vector("ptadp.lambda0", lambda0, 3, positive=True)
        self.c = check_vector("ptadp.c", c, 3, positive=True)
        self.A1 = check_vector("ptadp.A1", A1, NB, positive=True)
        self.A2 = check_vector("ptadp.A2", A2, NB, positive=True)
        self.p_c = check_positive("ptadp.p_c", p_c)
        self.p_a = check_positive("ptadp.p_a", p_a, allow_zero=True)
        self.tau = check_positive("ptadp.tau", tau)
        self.w_a = check_positive("ptadp.w_a", w_a, allow_zero=True)
        self.w_c = check_positive("ptadp.w_c", w_c, allow_zero=True)
        self.W_a0 = check_vector("ptadp.W_a0", W_a0, NB)
        self.W_c0 = check_vector("ptadp.W_c0", W_c0, NB)
        self.exponent = _choice("ptadp.exponent", exponent, EXPONENTS)
        if not isinstance(adp, (bool, np.bool_)):
            raise ConfigError("ptadp.adp", "must be true or false", adp)
        self.adp = bool(adp)
        self.adp_scaling = _choice("ptadp.adp_scaling", adp_scaling, SCALINGS)
        self.switching = _choice("ptadp.switching", switching, SWITCHINGS)
        self.boundary_width = check_positive("ptadp.boundary_width", boundary_width)

    @property
    def m(self) -> float:
        """The corrected exponent m = 1 - pi / (2 k T_c)."""
        return exponent_m(self.k, self.T_c)

    def scale_factors(self) -> tuple[float, float]:
        """(s_S, s_M) of the ``adp_scaling`` option (module docstring)."""
        return {"none": (1.0, 1.0), "degrees": (180.0 / math.pi, 1.0),
                "normalized": (1.0, self.l)}[self.adp_scaling]

    def pack(self) -> np.ndarray:
        pc = np.zeros(NC)
        m = self.m
        s_S, s_M = self.scale_factors()
        pc[C_K] = self.k
        pc[C_Q_ALPHA] = m if self.exponent == "corrected" else 1.0 - m
        pc[C_M] = m
        pc[C_EPS], pc[C_XI], pc[C_L] = self.eps, self.xi, self.l
        pc[C_PA], pc[C_PC], pc[C_TAU], pc[C_WA], pc[C_WC] = self.p_a, self.p_c, self.tau, self.w_a, self.w_c
        pc[C_ADP] = float(self.adp)
        pc[C_WIDTH] = self.boundary_width if self.switching == "boundary_layer" else 0.0
        pc[C_SS], pc[C_SM] = s_S, s_M
        pc[C_C:C_C + 3] = self.c
        pc[C_QW:C_QW + 9] = self.Q.ravel()
        pc[C_R:C_R + 3] = np.diag(self.R)
        pc[C_A1:C_A1 + NB] = self.A1
        pc[C_A2:C_A2 + NB] = self.A2
        return pc

    def initial_state(self) -> np.ndarray:
        return np.concatenate([self.lambda0, self.W_a0, self.W_c0])

    def options(self) -> dict:
        return {"T_c": self.T_c, "k": self.k, "m": self.m, "eps": self.eps, "xi": self.xi,
                "Q": self.Q.tolist(), "R": np.diag(self.R).tolist(), "l": self.l,
                "lambda0": self.lambda0.tolist(), "c": self.c.tolist(),
                "A1": self.A1.tolist() if np.ptp(self.A1) else float(self.A1[0]),
                "A2": self.A2.tolist() if np.ptp(self.A2) else float(self.A2[0]),
                "p_c": self.p_c, "p_a": self.p_a, "tau": self.tau, "w_a": self.w_a, "w_c": self.w_c,
                "W_a0": self.W_a0.tolist() if np.ptp(self.W_a0) else float(self.W_a0[0]),
                "W_c0": self.W_c0.tolist() if np.ptp(self.W_c0) else float(self.W_c0[0]),
                "exponent": self.exponent, "adp": self.adp, "adp_scaling": self.adp_scaling,
                "switching": self.switching,
                "boundary_width": self.boundary_width if self.switching == "boundary_layer" else None}
