"""The actor-critic component (nonlinear.adp) in isolation.

Besides the pieces (basis gradient, input cost, update laws against a literal numpy transcription),
the update laws run on linear-quadratic problems whose optimal value is known from the Riccati
equation (python-control ``lqr``): dx/dt = A x + B (M + probe), cost x^T Q x + L(M), quadratic
basis sigma = [x_i x_j, i <= j], so that J = x^T P x is W = [P_11, 2 P_12, P_22] exactly, a large
input bound l = 1000 (L(M) = R M^2 to 1e-7) and a probing signal for excitation, leakage zero.

Findings (measured by these tests, numbers in the docstrings):

* the critic law is right: with the actor frozen (A1 = 0) and the synchronisation off (p_c -> 0)
  it converges to the value of the frozen policy - the Riccati solution when the actor holds it,
  the Lyapunov solution for another stabilising policy - to 1e-4 relative or better;
* the full laws of the paper (eq. 44-45) do *not* converge to the Riccati solution, even on a
  stable scalar plant: the actor term H_grad, built on Psi = tanh(y) - tanh(y/tau), does not vanish
  at the optimum (for |y| << tau, Psi ~ -y/tau) and drives both weights upward without bound
  (W_c = 1572 after 200 s against P = 0.414); replacing tanh(y/tau) by ~0 (tau huge) leaves a
  bounded, biased estimate (~0.75 P);
* an open-loop unstable plant started from zero weights is not stabilised (the laws have no
  stabilising term): the state diverges while the weights barely move.
"""

import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from nonlinear import adp
from nonlinear._jit import jit

PAPER_GAINS = dict(A1=5.0, A2=10.0, p_a=0.15, p_c=0.05, tau=0.005)


# --- pieces ---------------------------------------------------------------------------------
def test_paper_basis_gradient_matches_finite_differences():
    rng = np.random.default_rng(0)
    for _ in range(20):
        S = rng.uniform(-2, 2, 3)
        grad = adp.paper_basis_gradient(S)
        assert grad.shape == (15, 3)
        for i in range(3):
            d = np.zeros(3)
            d[i] = 1e-6
            fd = (adp.paper_basis(S + d) - adp.paper_basis(S - d)) / 2e-6
            np.testing.assert_allclose(grad[:, i], fd, rtol=1e-7, atol=1e-9)
        # block-diagonal by channel: sigma's channel-i block depends on S_i only
        for j in range(15):
            assert np.count_nonzero(grad[j]) <= 1 and (grad[j, j // 5] != 0 or S[j // 5] == 0)


@pytest.mark.parametrize("l,r", [(250.0, 1.0), (1.0, 3.0)])
def test_input_cost_is_the_integral_of_eq35(l, r):
    for x in [-0.999999, -0.7, -0.2, -1e-3, 0.0, 1e-6, 0.05, 0.3, 0.95]:
        M = x * l
        integral, _ = quad(lambda z: 2 * l * r * np.arctanh(z / l), 0.0, M, epsabs=0, epsrel=1e-12)
        assert adp.input_cost(np.array([M]), l, np.array([r])) == pytest.approx(integral, rel=1e-9, abs=1e-300)


def test_input_cost_limits():
    l, r = 250.0, np.array([1.0, 2.0, 0.5])
    assert adp.input_cost(np.array([l, -l, 0.0]), l, r) == pytest.approx(2 * l * l * math.log(2) * 3.0, rel=1e-15)
    M = np.array([1e-4, -2e-3, 3e-2])  # quadratic for |M| << l: L = sum r M^2 (1 + M^2 / (6 l^2) + ...)
    assert adp.input_cost(M, l, r) == pytest.approx(float(np.sum(r * M**2)), rel=1e-7)
    assert math.isnan(adp.input_cost(np.array([1.5 * l]), l, np.array([1.0])))


@settings(max_examples=100, deadline=None)
@given(W=st.lists(st.floats(-1e6, 1e6), min_size=15, max_size=15),
       S=st.lists(st.floats(-10, 10), min_size=3, max_size=3), l=st.floats(1e-3, 1e4))
def test_actor_output_is_bounded_by_l(W, S, l):
    grad = adp.paper_basis_gradient(np.array(S))
    B = np.diag([1 / 90, 1 / 200, 1 / 200])
    M = adp.actor(grad, B, np.ones(3), l, np.array(W))
    assert np.all(np.abs(M) <= l)
    assert adp.input_cost(M, l, np.ones(3)) <= 3 * 2 * l * l * math.log(2) * (1 + 1e-12)


def _weight_rates_literal(x, G, B, f, Q, r, l, Wa, Wc, A1, A2, p_a, p_c, tau, w_a, w_c):
    """The update laws of docs/controller.rst (ADP),, transcribed literally with numpy."""
    Rinv = np.diag(1 / r)
    y = Rinv @ B.T @ G.T @ Wa / (2 * l)
    M = -l * np.tanh(y)
    theta = G @ (B @ M + f)
    theta_bar = theta / (theta @ theta + 1) ** 2
    L = sum(2 * l * r[i] * (M[i] * np.arctanh(M[i] / l) + l / 2 * np.log(1 - M[i] ** 2 / l**2))
            for i in range(len(M)))
    delta = x @ Q @ x + L + theta @ Wc
    Psi = np.tanh(y) - np.tanh(y / tau)
    H = -l * G @ B @ Psi * (theta_bar @ Wc)
    syn = Wc - Wa
    dWa = -A1 * ((p_a / p_c) * H - p_a * syn + (p_a * w_a / p_c) * Wa)
    dWc = -A2 * (theta_bar * delta + p_c * syn + w_c * Wc)
    return M, dWa, dWc, delta


def test_weight_rates_equal_the_literal_laws():
    rng = np.random.default_rng(3)
    for _ in range(50):
        x = rng.normal(0, 0.3, 3)
        G = adp.paper_basis_gradient(x)
        B = np.diag(rng.uniform(0.004, 0.02, 3)) + 1e-3 * rng.normal(size=(3, 3))
        f = rng.normal(0, 1, 3)
        Q = np.diag(rng.uniform(0.5, 3, 3))
        r = rng.uniform(0.5, 2, 3)
        l = rng.uniform(1, 300)
        Wa, Wc = rng.normal(0, 50, 15), rng.normal(0, 50, 15)
        A1, A2 = rng.uniform(1, 10, 15), rng.uniform(1, 10, 15)
        args = (x, G, B, f, Q, r, l, Wa, Wc, A1, A2, 0.15, 0.05, 0.005, 0.01, 0.02)
        got = adp.weight_rates(*args)
        want = _weight_rates_literal(*args)
        for g, w in zip(got, want):
            np.testing.assert_allclose(g, w, rtol=1e-9, atol=1e-12 * np.max(np.abs(w)))



@pytest.mark.parametrize("as_tuples", [False, True])
def test_paper_weight_rates_equal_weight_rates_to_the_last_bit(as_tuples):
    """The controller's allocation-free specialisation (block-diagonal basis gradient, B and Q
    row-major) is the same computation in the same order as weight_rates with the paper's basis:
    equal to the last bit, zero weights (skipped by the actor) included, S over 7 decades."""
    rng = np.random.default_rng(11)
    for _ in range(200):
        x = rng.normal(0, 0.3, 3) * 10.0 ** rng.uniform(-6, 1)
        B = np.diag(rng.uniform(0.004, 0.02, 3)) + 1e-3 * rng.normal(size=(3, 3))
        f = rng.normal(0, 1, 3)
        Q = np.diag(rng.uniform(0.5, 3, 3))
        Q[0, 2] = Q[2, 0] = 0.1
        r = rng.uniform(0.5, 2, 3)
        l = rng.uniform(1, 300)
        Wa, Wc = rng.normal(0, 50, 15), rng.normal(0, 50, 15)
        Wa[rng.uniform(size=15) < 0.3] = 0.0
        A1, A2 = rng.uniform(1, 10, 15), rng.uniform(1, 10, 15)
        gains = (0.15, 0.05, 0.005, 0.01, 0.02)
        M, dWa, dWc, delta = adp.weight_rates(x, adp.paper_basis_gradient(x), B, f, Q, r, l, Wa, Wc, A1, A2, *gains)
        small = (x, B.ravel(), f, Q.ravel(), r)
        if as_tuples:
            small = tuple(tuple(float(v) for v in a) for a in small)
        got_a, got_c = np.full(15, np.nan), np.full(15, np.nan)
        M2, delta2 = adp.paper_weight_rates(*small[:4], small[4], l, Wa, Wc, A1, A2, *gains, got_a, got_c)
        np.testing.assert_array_equal(M2, M)
        assert delta2 == delta
        np.testing.assert_array_equal(got_a, dWa)
        np.testing.assert_array_equal(got_c, dWc)
        # the controller's form: weights and learning rates as tuples, the rates returned as tuples
        M3, delta3, rates_a, rates_c = adp.paper_weight_rate_tuples(
            *small[:4], small[4], l, *(tuple(float(v) for v in a) for a in (Wa, Wc, A1, A2)), *gains)
        assert M3 == tuple(M) and delta3 == delta
        assert np.array(rates_a).tobytes() == dWa.tobytes() and np.array(rates_c).tobytes() == dWc.tobytes()


# --- linear-quadratic problems --------------------------------------------------------------
@jit
def _quadratic_basis_gradient(x):
    """Gradient of sigma = [x_i x_j, i <= j] (row-major upper triangle)."""
    n = x.shape[0]
    g = np.zeros((n * (n + 1) // 2, n))
    j = 0
    for i in range(n):
        for k in range(i, n):
            g[j, i] += x[k]
            g[j, k] += x[i]
            j += 1
    return g


@jit
def _lq_rhs(t, z, A, B, Q, r, l, A1, A2, p_a, p_c, tau, probe_amp, probe_freq):
    n = A.shape[0]
    N = n * (n + 1) // 2
    x = z[:n]
    drift = A @ x
    M, dWa, dWc, _ = adp.weight_rates(x, _quadratic_basis_gradient(x), B, drift, Q, r, l,
                                      z[n:n + N], z[n + N:], A1, A2, p_a, p_c, tau, 0.0, 0.0)
    probe = 0.0
    for f in probe_freq:
        probe += probe_amp * math.sin(f * t)
    out = np.empty_like(z)
    out[:n] = drift + B @ (M + probe)
    out[n:n + N] = dWa
    out[n + N:] = dWc
    return out


@jit
def _lq_run(z0, dt, n_steps, A, B, Q, r, l, A1, A2, p_a, p_c, tau, probe_amp, probe_freq):
    """RK4 of plant state and weights together; returns the state every second."""
    z = z0.copy()
    per_s = int(round(1.0 / dt))
    out = np.empty((n_steps // per_s + 1, z.shape[0]))
    out[0] = z
    for s in range(n_steps):
        t = s * dt
        a = (A, B, Q, r, l, A1, A2, p_a, p_c, tau, probe_amp, probe_freq)
        k1 = _lq_rhs(t, z, *a)
        k2 = _lq_rhs(t + dt / 2, z + dt / 2 * k1, *a)
        k3 = _lq_rhs(t + dt / 2, z + dt / 2 * k2, *a)
        k4 = _lq_rhs(t + dt, z + dt * k3, *a)
        z = z + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if (s + 1) % per_s == 0:
            out[(s + 1) // per_s] = z
    return out


PLANTS = {  # A, B, Q, diag R, x0
    "stable_scalar": (np.array([[-1.0]]), np.array([[1.0]]), np.eye(1), np.array([1.0]), np.array([1.0])),
    "stable_two_state": (np.array([[0.0, 1.0], [-1.0, -2.0]]), np.array([[0.0], [1.0]]), np.eye(2),
                         np.array([1.0]), np.array([1.0, 0.0])),
    "unstable_two_state": (np.array([[0.0, 1.0], [1.0, -1.0]]), np.array([[0.0], [1.0]]), np.eye(2),
                           np.array([1.0]), np.array([1.0, 0.0])),
}
PROBE_FREQ = np.array([1.0, 2.3, 3.7, 5.9, 0.7, 11.0])  # rad/s


def _weights(P):
    """W of J = x^T P x in the basis [x_i x_j, i <= j]."""
    n = P.shape[0]
    return np.array([P[i, k] * (1.0 if i == k else 2.0) for i in range(n) for k in range(i, n)])


def _policy_matrix(W, n):
    """The P with x^T P x = W^T sigma(x)."""
    P = np.zeros((n, n))
    j = 0
    for i in range(n):
        for k in range(i, n):
            P[i, k] = P[k, i] = W[j] * (1.0 if i == k else 0.5)
            j += 1
    return P


def _run(plant, Wa0, Wc0, T, *, A1, A2, p_a, p_c, tau, probe_amp=1.0, l=1e3, dt=1e-3):
    A, B, Q, r, x0 = PLANTS[plant]
    n, N = A.shape[0], len(Wa0)
    out = _lq_run(np.concatenate([x0, Wa0, Wc0]), dt, int(round(T / dt)), A, B, Q, r, l,
                  np.full(N, A1), np.full(N, A2), p_a, p_c, tau, probe_amp, PROBE_FREQ)
    return out[:, :n], out[:, n:n + N], out[:, n + N:]


def _riccati(plant):
    A, B, Q, r, _ = PLANTS[plant]
    K, P, _ = control.lqr(A, B, Q, np.diag(r))
    return P


@pytest.mark.parametrize("plant", list(PLANTS))
def test_critic_converges_to_the_riccati_solution_under_the_optimal_actor(plant):
    """Actor frozen at the Riccati weights (A1 = 0), synchronisation off (p_c = 1e-6):
    from W_c = 0 the critic reaches P (care/lqr) to < 1e-3 relative in 100 s (measured ~1e-5)."""
    W_star = _weights(_riccati(plant))
    _, Wa, Wc = _run(plant, W_star, np.zeros_like(W_star), 100.0,
                     A1=0.0, A2=10.0, p_a=0.15, p_c=1e-6, tau=0.005, probe_amp=3.0)
    np.testing.assert_array_equal(Wa[-1], W_star)
    err = np.linalg.norm(Wc[-1] - W_star) / np.linalg.norm(W_star)
    assert err < 1e-3, (plant, Wc[-1], W_star, err)


@pytest.mark.parametrize("plant", ["stable_scalar", "stable_two_state"])
def test_critic_evaluates_a_non_optimal_stabilising_policy(plant):
    """Frozen actor W_a = 2 W_Riccati: the critic reaches the Lyapunov solution of that policy."""
    A, B, Q, r, _ = PLANTS[plant]
    Wa0 = 2 * _weights(_riccati(plant))
    K = np.diag(1 / r) @ B.T @ _policy_matrix(Wa0, A.shape[0])  # M = -R^-1 B^T P_a x (l large)
    P_K = control.lyap((A - B @ K).T, Q + K.T @ np.diag(r) @ K)
    _, _, Wc = _run(plant, Wa0, np.zeros_like(Wa0), 100.0, A1=0.0, A2=10.0, p_a=0.15, p_c=1e-6, tau=0.005)
    err = np.linalg.norm(Wc[-1] - _weights(P_K)) / np.linalg.norm(_weights(P_K))
    assert err < 1e-3, (plant, Wc[-1], _weights(P_K), err)


@pytest.mark.parametrize("plant", ["stable_scalar", "stable_two_state"])
def test_paper_laws_do_not_converge_to_riccati_on_stable_plants(plant):
    """Finding: with the paper's gains (A1 = 5, A2 = 10, p_a = 0.15, p_c = 0.05, tau = 0.005),
    zero leakage, zero initial weights and probing amplitude 0.5, both weights grow without bound
    on a stable plant. Measured after 200 s (the same to 0.3 % with dt = 0.5 ms): scalar
    W_c = 1572 for P = 0.414; two-state W_c[2] = 1551 for P_22 = 0.414 (its W_c[1] is sensitive to
    the step: 33 at 1 ms, 91 at 0.5 ms). With larger probing the weights reach the thousands and
    the integration itself becomes step-size dependent (stiff high-gain actor), so it is not used."""
    W_star = _weights(_riccati(plant))
    x, Wa, Wc = _run(plant, np.zeros_like(W_star), np.zeros_like(W_star), 200.0, probe_amp=0.5, **PAPER_GAINS)
    assert np.all(np.isfinite(Wc)) and np.max(np.abs(x[-20:])) < 0.01  # the loop itself is fine
    assert Wc[-1, -1] > 100 * W_star[-1]  # far from the Riccati solution ...
    assert Wc[-1, -1] > Wc[100, -1] > Wc[20, -1]  # ... and still growing
    assert abs(Wa[-1, -1] - Wc[-1, -1]) < 0.01 * Wc[-1, -1]  # actor and critic synchronised


def test_the_drift_comes_from_the_tanh_y_over_tau_term():
    """Diagnostic: with tau huge (Psi = tanh(y) - tanh(y/tau) ~ tanh(y)) the same laws stay
    bounded near, but not at, the Riccati solution (measured W_c ~ 0.75 P)."""
    W_star = _weights(_riccati("stable_scalar"))
    _, Wa, Wc = _run("stable_scalar", np.zeros(1), np.zeros(1), 200.0, probe_amp=0.5,
                     **{**PAPER_GAINS, "tau": 1e3})
    ratio = Wc[-50:, 0] / W_star[0]
    assert np.all((ratio > 0.5) & (ratio < 1.0)), ratio


def test_paper_laws_do_not_stabilise_an_unstable_plant_from_zero_weights():
    """Finding: open-loop unstable two-state plant, zero initial weights: the state diverges
    (|x| > 1e6 within 30 s) and the critic stays far from P (the laws have no stabilising term)."""
    W_star = _weights(_riccati("unstable_two_state"))
    x, _, Wc = _run("unstable_two_state", np.zeros(3), np.zeros(3), 30.0, probe_amp=0.5, **PAPER_GAINS)
    assert np.max(np.abs(x[-1])) > 1e6
    assert np.linalg.norm(Wc[-1] - W_star) > 0.5 * np.linalg.norm(W_star)
