"""Tests of nonlinear.eso: fal, sig, the tracking differentiator and the ESO.

The observer and differentiator are integrated here by a compiled fixed-step
RK4 (the simulator's method and its default step, 1 ms) and compared with
predictions derived from their gains:

* ESO, linear core. While ``|z1 - x| <= delta`` the error ``e = (z1 - x, z2 - f)``
  obeys ``e' = A e + [0, -f']`` with ``A = [[-l1, 1], [-l2, 0]]`` and
  ``l_k = beta_k / delta**(1 - theta)``. For a constant ``f = d0`` and
  ``z1(0) = x(0)``, ``z2(0) = 0``: ``e(t) = expm(A t) [0, -d0]``. For
  ``f = a sin(w t)``: in steady state
  ``z2 - f = Re(G(jw) a e^{jwt})`` (as a sine), ``G(s) = -s (s + l1) / (s**2 + l1 s + l2)``,
  and ``z1 - x`` has amplitude ``a w / |l2 - w**2 + j l1 w|``. The test checks
  the precondition ``|z1 - x| <= delta`` (so the linear reading applies) and the
  prediction.
* TD, linear case ``tau = 1``: ``Y2(s) / V(s) = s r**2 k1 / (s**2 + r k2 s + r**2 k1)``,
  so the steady derivative error of ``a sin(w t)`` is ``a w |H(jw) - 1|`` with
  ``H = r**2 k1 / (-w**2 + j r k2 w + r**2 k1)``.
* TD, finite-time case (``tau = 0.5``, printed): quasi-static (slow-manifold)
  reading. With ``y2 ~ v'`` and ``y2' ~ v''``, the position lag solves
  ``k1 sig(e1, tau) = -(v''/r**2 + k2 sig(v'/r, 2 tau/(1 + tau)))``; the
  derivative error is ``y2 - v' = e1'``. Its peak is predicted to first order in
  ``w / r``: asserted within 10 % for ``w <= r / 2``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from nonlinear._jit import jit
from nonlinear.eso import eso_rhs, fal, sig, td_rhs

DT = 1e-3  # the simulator's default step [s]

# printed gains of ref [13] (docs/baselines.rst), per observer: beta1, beta2, theta, delta
ATTITUDE_ESO = (np.array([100.0, 150.0, 150.0]), np.array([300.0, 450.0, 350.0]), 0.8, 0.001)
RATE_ESO = (np.array([120.0, 100.0, 90.0]), np.array([450.0, 350.0, 350.0]), 0.8, 0.001)

thetas = st.floats(0.05, 1.0)
deltas = st.floats(1e-6, 10.0)
reals = st.floats(-1e3, 1e3)


# --- fal and sig ----------------------------------------------------------------

@given(x=reals, theta=thetas, delta=deltas)
@settings(deadline=None)  # the first example includes compilation
def test_fal_is_odd(x, theta, delta):
    assert fal(-x, theta, delta) == -fal(x, theta, delta)


@given(theta=thetas, delta=deltas)
@settings(deadline=None)  # the first example includes compilation
def test_fal_branches_meet_at_delta(theta, delta):
    inner = fal(delta, theta, delta)  # linear branch, |x| = delta
    outer = fal(np.nextafter(delta, np.inf), theta, delta)  # power branch
    assert inner == pytest.approx(delta**theta, rel=1e-12)
    assert outer == pytest.approx(inner, rel=1e-12)
    assert fal(-delta, theta, delta) == -inner


@given(x=reals, y=reals, theta=thetas, delta=deltas)
@settings(deadline=None)  # the first example includes compilation
def test_fal_is_lipschitz_with_the_core_slope(x, y, theta, delta):
    # slope delta**(theta-1) in the core, theta |x|**(theta-1) < that outside
    bound = delta ** (theta - 1.0) * abs(x - y)
    assert abs(fal(x, theta, delta) - fal(y, theta, delta)) <= bound * (1 + 1e-9) + 1e-300


@given(x=reals, eta=st.floats(0.05, 1.0))
@settings(deadline=None)  # the first example includes compilation
def test_sig_is_odd_and_its_magnitude_is_the_power(x, eta):
    assert sig(-x, eta) == -sig(x, eta)
    assert abs(sig(x, eta)) == pytest.approx(abs(x) ** eta, rel=1e-12)
    assert math.copysign(1.0, sig(x, eta)) == math.copysign(1.0, x) or x == 0.0


@given(x=reals, y=reals, eta=st.floats(0.05, 1.0))
@settings(deadline=None)  # the first example includes compilation
def test_sig_is_holder_continuous(x, y, eta):
    # |sig(x) - sig(y)| <= 2**(1-eta) |x - y|**eta (worst case y = -x): continuous at 0 too
    lhs = abs(sig(x, eta) - sig(y, eta))
    assert lhs <= 2 ** (1 - eta) * abs(x - y) ** eta * (1 + 1e-9) + 1e-12


# --- compiled RK4 harnesses ----------------------------------------------------

@jit
def _plant_f(t, d0, amp, freq):
    """The disturbance f(t) = d0 + amp sin(freq t) of one channel."""
    return d0 + amp * np.sin(freq * t)


@jit
def _eso_closed_rhs(t, s, b_gain, u_amp, d0, amp, freq, beta1, beta2, theta, delta):
    """State s = [x(3), z1(3), z2(3)]; plant x' = b u(t) + f(t), ESO input b u."""
    u = u_amp * np.sin(0.7 * t)
    ds = np.empty(9)
    for i in range(3):
        b = b_gain[i] * u
        ds[i] = b + _plant_f(t, d0[i], amp[i], freq[i])
        ds[3 + i], ds[6 + i] = eso_rhs(s[3 + i], s[6 + i], s[i], b, beta1[i], beta2[i], theta, delta)
    return ds


@jit
def _run_eso(T, dt, b_gain, u_amp, d0, amp, freq, beta1, beta2, theta, delta):
    """RK4 run; returns t[k], the observer errors e1 = z1 - x and e2 = z2 - f."""
    steps = int(round(T / dt))
    s = np.zeros(9)
    s[3:6] = s[0:3]  # z1(0) = x(0), z2(0) = 0
    t_log = np.empty(steps + 1)
    e1 = np.empty((steps + 1, 3))
    e2 = np.empty((steps + 1, 3))
    t = 0.0
    for k in range(steps + 1):
        t_log[k] = t
        for i in range(3):
            e1[k, i] = s[3 + i] - s[i]
            e2[k, i] = s[6 + i] - _plant_f(t, d0[i], amp[i], freq[i])
        if k == steps:
            break
        args = (b_gain, u_amp, d0, amp, freq, beta1, beta2, theta, delta)
        k1 = _eso_closed_rhs(t, s, *args)
        k2 = _eso_closed_rhs(t + dt / 2, s + dt / 2 * k1, *args)
        k3 = _eso_closed_rhs(t + dt / 2, s + dt / 2 * k2, *args)
        k4 = _eso_closed_rhs(t + dt, s + dt * k3, *args)
        s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t = (k + 1) * dt
    return t_log, e1, e2


@jit
def _run_td(T, dt, amp, freq, r, kappa1, kappa2, tau):
    """RK4 run of the TD on v = amp sin(freq t) from rest; returns t, y1, y2."""
    steps = int(round(T / dt))
    y1 = 0.0
    y2 = 0.0
    t_log = np.empty(steps + 1)
    out1 = np.empty(steps + 1)
    out2 = np.empty(steps + 1)
    t = 0.0
    for k in range(steps + 1):
        t_log[k] = t
        out1[k] = y1
        out2[k] = y2
        if k == steps:
            break
        v = amp * np.sin(freq * t)
        vh = amp * np.sin(freq * (t + dt / 2))
        ve = amp * np.sin(freq * (t + dt))
        a1, a2 = td_rhs(y1, y2, v, r, kappa1, kappa2, tau)
        b1, b2 = td_rhs(y1 + dt / 2 * a1, y2 + dt / 2 * a2, vh, r, kappa1, kappa2, tau)
        c1, c2 = td_rhs(y1 + dt / 2 * b1, y2 + dt / 2 * b2, vh, r, kappa1, kappa2, tau)
        d1, d2 = td_rhs(y1 + dt * c1, y2 + dt * c2, ve, r, kappa1, kappa2, tau)
        y1 = y1 + dt / 6 * (a1 + 2 * b1 + 2 * c1 + d1)
        y2 = y2 + dt / 6 * (a2 + 2 * b2 + 2 * c2 + d2)
        t = (k + 1) * dt
    return t_log, out1, out2


def _core_gains(beta1, beta2, theta, delta):
    scale = delta ** (1.0 - theta)
    return beta1 / scale, beta2 / scale


# --- ESO ------------------------------------------------------------------------

@pytest.mark.parametrize("gains", [ATTITUDE_ESO, RATE_ESO], ids=["attitude", "rate"])
def test_eso_constant_disturbance_follows_linear_core_prediction(gains):
    beta1, beta2, theta, delta = gains
    l1, l2 = _core_gains(*gains)
    d0 = 0.5 * delta * l1  # peak |z1 - x| ~ d0 / l1 = delta / 2: inside the core
    b_gain = np.array([2.0, -1.0, 0.5])
    T = 4.0
    t, e1, e2 = _run_eso(T, DT, b_gain, 1.0, d0, np.zeros(3), np.ones(3), beta1, beta2, theta, delta)
    assert np.abs(e1).max() <= delta  # precondition of the linear reading
    for i in range(3):
        A = np.array([[-l1[i], 1.0], [-l2[i], 0.0]])
        pred = np.array([scipy.linalg.expm(A * tk) @ [0.0, -d0[i]] for tk in t[::50]])
        np.testing.assert_allclose(e2[::50, i], pred[:, 1], rtol=0, atol=1e-9 * d0[i])
        np.testing.assert_allclose(e1[::50, i], pred[:, 0], rtol=0, atol=1e-9 * delta)
    # the estimate converges at the slow core pole p_s
    # (overdamped: e2 = -d0 (p_f e^{-p_s t} - p_s e^{-p_f t}) / (p_f - p_s), p_s + p_f = l1)
    p_s = l1 / 2 - np.sqrt(l1**2 / 4 - l2)
    p_f = l1 - p_s
    assert np.all(np.abs(e2[-1]) <= 1.01 * d0 * p_f / (p_f - p_s) * np.exp(-p_s * T))


@pytest.mark.parametrize("gains", [ATTITUDE_ESO, RATE_ESO], ids=["attitude", "rate"])
def test_eso_sinusoidal_disturbance_matches_transfer_function(gains):
    beta1, beta2, theta, delta = gains
    l1, l2 = _core_gains(*gains)
    # the paper scenario's external-disturbance frequencies (docs/model.rst) [rad/s]
    freq = np.array([0.5, 0.4, 0.3]) * np.pi
    den = np.abs(l2 - freq**2 + 1j * l1 * freq)
    amp = 0.5 * delta * den / freq  # steady |z1 - x| = delta / 2: inside the core
    G = -(1j * freq) * (1j * freq + l1) / (l2 - freq**2 + 1j * l1 * freq)
    T = 12.0
    t, e1, e2 = _run_eso(T, DT, np.array([1.0, 1.0, 1.0]), 3.0, np.zeros(3), amp, freq,
                         beta1, beta2, theta, delta)
    assert np.abs(e1).max() <= delta  # transient included
    late = t > T - 2 * np.pi / freq.min()  # one full period of the slowest channel
    for i in range(3):
        # e2 = Im(G a e^{jwt}) for f = Im(a e^{jwt})
        pred = np.imag(G[i] * amp[i] * np.exp(1j * freq[i] * t[late]))
        np.testing.assert_allclose(e2[late, i], pred, rtol=0, atol=1e-4 * amp[i] * abs(G[i]))
        assert np.abs(e1[late, i]).max() == pytest.approx(0.5 * delta, rel=0.01)


# --- tracking differentiator ----------------------------------------------------

@pytest.mark.parametrize("r,k1,k2,freq", [(2.0, 10.0, 10.0, 1.0), (5.0, 4.0, 3.0, 2.0)])
def test_linear_td_derivative_error_matches_transfer_function(r, k1, k2, freq):
    amp = 0.3
    H = r**2 * k1 / (-freq**2 + 1j * r * k2 * freq + r**2 * k1)
    predicted = amp * freq * abs(H - 1.0)
    T = 20.0
    t, _, y2 = _run_td(T, DT, amp, freq, r, k1, k2, 1.0)
    late = t > T - 2 * np.pi / freq
    err = y2[late] - amp * freq * np.cos(freq * t[late])
    assert np.abs(err).max() == pytest.approx(predicted, rel=0.01)


def _quasi_static_derivative_error(t, amp, freq, r, k1, k2, tau):
    vd = amp * freq * np.cos(freq * t)
    vdd = -amp * freq**2 * np.sin(freq * t)
    rhs = -(vdd / r**2 + k2 * np.sign(vd) * np.abs(vd / r) ** (2 * tau / (1 + tau))) / k1
    e1 = np.sign(rhs) * np.abs(rhs) ** (1 / tau)
    return np.gradient(e1, t)


@pytest.mark.parametrize("amp,freq", [(1.0, 0.3), (0.1, 0.3), (1.0, 1.0), (0.1, 1.0)])
def test_finite_time_td_tracks_sinusoid_derivative(amp, freq):
    r, k1, k2, tau = 2.0, 10.0, 10.0, 0.5  # printed r_z, kappa_z1, kappa_z2, tau
    T = 10.0 + 2 * 2 * np.pi / freq
    t, y1, y2 = _run_td(T, DT, amp, freq, r, k1, k2, tau)
    late = t > T - 2 * np.pi / freq
    err = y2[late] - amp * freq * np.cos(freq * t[late])
    predicted = np.abs(_quasi_static_derivative_error(t[late], amp, freq, r, k1, k2, tau)).max()
    assert np.abs(err).max() == pytest.approx(predicted, rel=0.10)


@given(scale=st.floats(0.5, 4.0))
@settings(max_examples=5, deadline=None)
def test_td_gain_is_a_time_scale(scale):
    # TD with gain r on v(t) == TD with gain 1 on v(s / r), s = r t, with y2 scaled by r
    amp, freq, T = 0.7, 0.8, 3.0
    t, y1, y2 = _run_td(T, DT, amp, freq, scale, 10.0, 10.0, 0.5)
    s, z1, z2 = _run_td(scale * T, scale * DT, amp, freq / scale, 1.0, 10.0, 10.0, 0.5)
    np.testing.assert_allclose(y1, z1, atol=1e-9)
    np.testing.assert_allclose(y2, scale * z2, atol=1e-9 * scale)
