"""The prescribed-time sliding surface (properties 1 and 2 of docs/controller.rst).

Property 1: S, chi and the reaching term are finite and continuous at e1 = 0 and S = 0, equal
the literal formulas of docs/controller.rst where those are well defined, and chi is the derivative
of the surface along a trajectory. Property 2: Lemma 1's reaching time T_c s0^(1-m), integrated.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from nonlinear import sliding as sl

T_C = 1.5
K = 1.4 * math.pi / T_C
M = sl.exponent_m(K, T_C)
PRINTED = 1.0 - M
EPS = 0.005


# --- the literal formulas of docs/controller.rst (numpy, valid away from e = 0) ---------------------
def alpha_literal(e, q, k=K):
    return ((2 / np.pi) * np.arctan(k * e**2 / 2)) ** q


def alpha_prime_literal(e, q, k=K):
    base = (2 / np.pi) * np.arctan(k * e**2 / 2)
    return q * base ** (q - 1) * (2 / np.pi) * k * e / (1 + k**2 * e**4 / 4)


def h_literal(e, q, k=K, eps=EPS):
    a = alpha_literal(e, q, k)
    return a * (np.tanh(a / eps) / e + e / 2 + k**2 * e**3 / 4)


def h_prime_literal(e, q, k=K, eps=EPS):
    a, ap = alpha_literal(e, q, k), alpha_prime_literal(e, q, k)
    return (ap * (np.tanh(a / eps) / e + e / 2 + k**2 * e**3 / 4)
            + a * (ap / (eps * e * np.cosh(a / eps) ** 2) - np.tanh(a / eps) / e**2
                   + 0.5 + 3 * k**2 * e**2 / 4))


MODERATE = np.concatenate([-np.logspace(-3, 0.5, 40), np.logspace(-3, 0.5, 40)])


@pytest.mark.parametrize("q", [M, PRINTED], ids=["corrected", "printed"])
def test_surface_functions_equal_the_literal_formulas(q):
    for e in MODERATE:
        assert sl.alpha(e, K, q) == pytest.approx(alpha_literal(e, q), rel=1e-13)
        assert sl.alpha_prime(e, K, q) == pytest.approx(alpha_prime_literal(e, q), rel=1e-12)
        assert sl.h(e, K, q, EPS) == pytest.approx(h_literal(e, q), rel=1e-12)
        assert sl.h_prime(e, K, q, EPS) == pytest.approx(h_prime_literal(e, q), rel=1e-10, abs=1e-12)


@pytest.mark.parametrize("q", [M, PRINTED], ids=["corrected", "printed"])
def test_derivatives_match_central_differences(q):
    for e in MODERATE:
        d = 1e-6 * abs(e)
        fd_h = (sl.h(e + d, K, q, EPS) - sl.h(e - d, K, q, EPS)) / (2 * d)
        fd_a = (sl.alpha(e + d, K, q) - sl.alpha(e - d, K, q)) / (2 * d)
        assert sl.h_prime(e, K, q, EPS) == pytest.approx(fd_h, rel=1e-6)
        assert sl.alpha_prime(e, K, q) == pytest.approx(fd_a, rel=1e-6)


def test_corrected_surface_is_finite_with_exact_limits_at_zero():
    assert sl.h(0.0, K, M, EPS) == 0.0
    assert sl.h_prime(0.0, K, M, EPS) == 0.0
    assert sl.alpha_prime(0.0, K, M) == 0.0
    S, chi = sl.surface(np.zeros(3), np.array([0.3, -0.2, 0.0]), K, M, EPS)
    np.testing.assert_array_equal(S, [0.3, -0.2, 0.0])
    np.testing.assert_array_equal(chi, [0.15, -0.1, 0.0])  # (1/2 + h'(0)) e2 with h'(0) = 0
    # continuity, with the leading-order behaviour of the module docstring:
    # h ~ (k/pi)^(2m) |e|^(4m-1) sign(e) / eps,  h' ~ (4m - 1) (k/pi)^(2m) |e|^(4m-2) / eps
    c2 = (K / math.pi) ** (2 * M)
    for d in [1e-5, 1e-8, 1e-20, 1e-90, 1e-101, 1e-150, 1e-250, 1e-300]:
        for e in (d, -d):
            h_lead = c2 * math.copysign(abs(e) ** (4 * M - 1), e) / EPS
            hp_lead = (4 * M - 1) * c2 * abs(e) ** (4 * M - 2) / EPS
            assert sl.h(e, K, M, EPS) == pytest.approx(h_lead, rel=1e-3)
            assert sl.h_prime(e, K, M, EPS) == pytest.approx(hp_lead, rel=1e-3)
    # subnormal errors: still finite and tending to the limits
    for e in [5e-324, -1e-310]:
        assert abs(sl.h(e, K, M, EPS)) < 1e-300
        assert 0.0 < sl.h_prime(e, K, M, EPS) < 1e-150


def test_branch_switch_at_1e_100_is_seamless():
    """h_and_prime changes formula at |e| = 1e-100; both sides must follow the same power law."""
    for q in (M, PRINTED):
        below = sl.h_and_prime(1e-100 * (1 - 1e-12), K, q, EPS)
        above = sl.h_and_prime(1e-100 * (1 + 1e-12), K, q, EPS)
        assert below[0] == pytest.approx(above[0], rel=1e-10)
        assert below[1] == pytest.approx(above[1], rel=1e-10)


def test_printed_exponent_makes_chi_singular_at_zero():
    """The paper's printed exponent pi/(2kT_c): h stays finite, h' ~ |e|^(4q-2) -> inf."""
    assert sl.h(0.0, K, PRINTED, EPS) == 0.0
    assert sl.h_prime(0.0, K, PRINTED, EPS) == math.inf
    c2 = (K / math.pi) ** (2 * PRINTED)
    previous = 0.0
    for d in [1e-6, 1e-9, 1e-12, 1e-50]:
        hp = sl.h_prime(d, K, PRINTED, EPS)
        assert hp == pytest.approx((4 * PRINTED - 1) * c2 * d ** (4 * PRINTED - 2) / EPS, rel=1e-2)
        assert hp > previous
        previous = hp
    assert previous > 1e20
    _, chi = sl.surface(np.array([1e-12]), np.array([0.1]), K, PRINTED, EPS)
    assert chi[0] > 1e4  # the corrected surface gives chi = 0.05 there
    _, chi = sl.surface(np.array([1e-12]), np.array([0.1]), K, M, EPS)
    assert chi[0] == pytest.approx(0.05, rel=1e-4)


def test_chi_is_the_derivative_of_the_surface_along_a_trajectory():
    """dS/dt = d(e2)/dt + chi, by central differences along a trajectory crossing e1 = 0."""
    def e1(t):
        return np.array([0.05 * np.sin(3 * t) + 0.02 * np.cos(7 * t) - 0.01,
                         0.3 * np.exp(-t) * np.cos(2 * t), -0.004 * t + 0.002])

    def e2(t):
        return np.array([0.15 * np.cos(3 * t) - 0.14 * np.sin(7 * t),
                         -0.3 * np.exp(-t) * (np.cos(2 * t) + 2 * np.sin(2 * t)), -0.004 + 0 * t])

    def e2_dot(t):
        return np.array([-0.45 * np.sin(3 * t) - 0.98 * np.cos(7 * t),
                         0.3 * np.exp(-t) * (np.cos(2 * t) + 2 * np.sin(2 * t))
                         - 0.3 * np.exp(-t) * (-2 * np.sin(2 * t) + 4 * np.cos(2 * t)), 0 * t])

    def residual(t, dt):
        S_plus, _ = sl.surface(e1(t + dt), e2(t + dt), K, M, EPS)
        S_minus, _ = sl.surface(e1(t - dt), e2(t - dt), K, M, EPS)
        _, chi = sl.surface(e1(t), e2(t), K, M, EPS)
        return (S_plus - S_minus) / (2 * dt) - (e2_dot(t) + chi), chi

    worst, scale = 0.0, 0.0
    for t in np.linspace(0.0, 3.0, 301):
        res, chi = residual(t, 1e-6)
        assert np.all(np.isfinite(res))
        away = np.abs(e1(t)) > 1e-3  # h' is only Hoelder-continuous (exponent 4m - 2) at e1 = 0
        worst = max(worst, np.max(np.abs(res[away]), initial=0.0))
        scale = max(scale, np.max(np.abs(chi)))
    assert worst < 1e-6 * scale, (worst, scale)
    # at t = 0.5, e1[2] = 0 exactly: the difference quotient tends to chi(0) = e2/2 at the rate
    # dt^(4m - 2) of the Hoelder continuity of h', i.e. a factor 10^(4m - 2) = 3.7 per decade
    errors = [abs(residual(0.5, dt)[0][2]) for dt in (1e-5, 1e-6, 1e-7, 1e-8)]
    for coarse, fine in zip(errors, errors[1:]):
        assert coarse / fine == pytest.approx(10 ** (4 * M - 2), rel=0.1)


def test_reaching_term_is_continuous_at_zero_and_equals_the_formula():
    r, ups = sl.reaching_term(np.zeros(3), K, M)
    assert ups == 0.0 and np.all(r == 0.0)
    rng = np.random.default_rng(1)
    for scale in [1e-300, 1e-120, 1e-40, 1e-8, 1e-3, 0.1, 1.0, 5.0]:
        S = scale * rng.standard_normal(3)
        n = np.linalg.norm(S) if scale > 1e-100 else sl.norm(S)
        r, ups = sl.reaching_term(S, K, M)
        assert sl.upsilon(S, K, M) == ups
        if n > 1e-100:
            assert ups == pytest.approx(alpha_literal(n, M), rel=1e-12)
        else:
            assert ups == pytest.approx((K / math.pi) ** M * n ** (2 * M), rel=1e-12)
        # magnitude ~ Upsilon/||S|| ~ (k/pi)^m ||S||^(2m-1) -> 0 as S -> 0
        assert np.all(np.isfinite(r))
        if scale <= 1e-8:
            lead = (K / math.pi) ** M * n ** (2 * M - 1)
            assert np.linalg.norm(r) == pytest.approx(lead, rel=1e-6)
        if scale >= 1e-3:
            literal = -alpha_literal(n, M) * (S / n**2 + S / 2 + K**2 * n**2 * S / 4)
            np.testing.assert_allclose(r, literal, rtol=1e-12)


def test_norm_does_not_underflow_or_overflow():
    S = np.array([3e-200, -4e-200, 0.0])
    assert sl.norm(S) == pytest.approx(5e-200, rel=1e-15)
    assert sl.norm(np.array([3e200, 4e200, 0.0])) == pytest.approx(5e200, rel=1e-15)


def test_switch_sign_and_boundary_layer():
    assert [sl.switch(s, 0.0) for s in (-2.0, 0.0, 1e-300)] == [-1.0, 0.0, 1.0]
    assert [sl.switch(s, 0.01) for s in (-2.0, 0.005, 0.0)] == [-1.0, 0.5, 0.0]


# --- Lemma 1 --------------------------------------------------------------------------------
def test_reaching_time_is_below_Tc_and_increases_to_it():
    V0 = np.logspace(-8, 12, 200)
    T = sl.reaching_time(V0, K, T_C)
    assert np.all(np.diff(T) > 0) and np.all(T < T_C)
    assert T[-1] == pytest.approx(T_C, rel=1e-6)
    assert sl.reaching_time(0.0, K, T_C) == 0.0


def _time_to_reach(V_end, V0, k, T_c):
    m = sl.exponent_m(k, T_c)

    def rhs(t, V):
        return [-(1 + k * k * V[0] ** 2) * ((2 / np.pi) * np.arctan(k * max(V[0], 0.0))) ** m]

    def event(t, V):
        return V[0] - V_end
    event.terminal, event.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 2 * T_c), [V0], method="DOP853", rtol=1e-12, atol=1e-22, events=event)
    assert sol.status == 1, "V did not reach V_end within 2 T_c"
    return sol.t_events[0][0]


@settings(max_examples=40, deadline=None)
@given(log_V0=st.floats(-6.0, 9.0), T_c=st.floats(0.05, 20.0), k_factor=st.floats(1.01, 5.0))
def test_lemma1_equality_case_reaches_zero_at_the_exact_time(log_V0, T_c, k_factor):
    """dV/dt = -(1 + k^2 V^2) s^m reaches V = 1e-9 at T(V0) - T(1e-9), always before T_c."""
    k = k_factor * math.pi / T_c
    V0 = 10.0**log_V0
    t_hit = _time_to_reach(1e-9, V0, k, T_c)
    exact = sl.reaching_time(V0, k, T_c) - sl.reaching_time(1e-9, k, T_c)
    assert t_hit == pytest.approx(exact, abs=1e-8 * T_c)
    assert sl.reaching_time(V0, k, T_c) < T_c


@settings(max_examples=200, deadline=None)
@given(e=st.floats(-3.0, 3.0), T_c=st.floats(0.1, 10.0), k_factor=st.floats(1.01, 5.0),
       eps=st.floats(1e-4, 0.1))
def test_on_the_surface_the_lemma1_inequality_holds(e, T_c, k_factor, eps):
    """On S = 0 (e2 = -e/2 - h(e)), V = e^2/2 obeys dV/dt <= -(1 + V + k^2 V^2) alpha + k_p eps
    with alpha = [(2/pi) arctan(k V)]^m (Theorem 1's inequality, with the corrected exponent)."""
    k = k_factor * math.pi / T_c
    m = sl.exponent_m(k, T_c)
    V = e * e / 2
    dV = e * (-e / 2 - sl.h(e, k, m, eps))
    bound = -(1 + V + k * k * V * V) * ((2 / np.pi) * np.arctan(k * V)) ** m + sl.K_P * eps
    assert dV <= bound + 1e-12 * (1 + abs(bound))
