"""Switching certificates (lpv.analysis.switching): dwell time on known answers, the sweep's switching, ref [9]."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lpv.analysis.switching import dwell_time, lyapunov_decay, regional_certificate, sweep_switches
from safeio.errors import ConfigError


def test_two_mode_dwell_time_known_answer():
    # P1 = diag(1, 4), P2 = diag(4, 1): lambda_max(P2 P1^-1) = lambda_max(P1 P2^-1) = 4;
    # A = -0.5 I gives A^T P + P A = -P, so lambda = 0.5 and tau = ln 4 / (2 * 0.5) = ln 4
    P = [np.diag([1.0, 4.0]), np.diag([4.0, 1.0])]
    A = -0.5 * np.eye(2)
    decays = [lyapunov_decay(Pi, [A]) for Pi in P]
    assert decays == pytest.approx([0.5, 0.5], rel=1e-12)
    cert = dwell_time(P, decays)
    assert cert.mu == pytest.approx(4.0, rel=1e-12)
    assert cert.dwell_time_s == pytest.approx(math.log(4.0), rel=1e-12)
    # a rotated pair: P2 = R P1 R^T with a 90 deg rotation is the same certificate
    R = np.array([[0.0, -1.0], [1.0, 0.0]])
    assert dwell_time([P[0], R @ P[0] @ R.T], [0.5, 0.5]).mu == pytest.approx(4.0, rel=1e-12)
    # equal Lyapunov matrices need no dwell time
    assert dwell_time([P[0], P[0]], [0.5, 0.5]).dwell_time_s == 0.0
    with pytest.raises(ConfigError, match="positive definite"):
        dwell_time([P[0], -P[1]], [0.5, 0.5])


def test_lyapunov_decay_known_answer():
    assert lyapunov_decay(np.eye(2), [np.diag([-1.0, -2.0])]) == pytest.approx(1.0, rel=1e-12)


def test_sweep_switches_of_the_printed_sweep():
    # 10 -> 20 deg over 10 s: the command's peak rate is 2 deg/s at 5 s, where it is locally a ramp;
    # a second-order mechanism lags a ramp by 2 zeta / w1 = 2 * 0.7 / pi = 0.446 s (0.5 Hz, zeta 0.7)
    sweep = sweep_switches([10.0, 15.0, 20.0], duration_s=10.0)
    assert sweep.crossed_deg[0] == 15.0
    assert sweep.switch_times_s[0] == pytest.approx(5.0 + 1.4 / math.pi, abs=0.01)
    assert sweep.peak_rate_deg_s == pytest.approx(2.0, rel=1e-3)
    faster = sweep_switches([10.0, 15.0, 20.0], duration_s=1.0)
    assert (
        faster.peak_rate_deg_s > 5 * sweep.peak_rate_deg_s
        and faster.min_interval_s < sweep.min_interval_s
    )


def test_ref9_switching_certificate(vehicle, ref9_design):
    cert = regional_certificate(ref9_design, nominal=vehicle, rate_bound_deg_s=10.0)
    assert cert["with_certified_decay"]["decay"] == 0.5
    assert cert["with_frozen_decay"]["decay"] >= 0.5 * (
        1 - 1e-3
    )  # the design certifies lambda = 0.5
    for key in ("with_certified_decay", "with_frozen_decay", "with_rate_terms"):
        c = cert[key]
        assert c["mu"] >= 1.0 and c["dwell_time_s"] == pytest.approx(
            math.log(c["mu"]) / (2 * c["decay"])
        )


def _array_rk4_trajectory(w1, z1, start_deg, end_deg, duration_s, settle_s, step_s):
    """The sweep mechanism integrated with its state as a two-entry array (RK4, the form the
    trajectory had before it was integrated on two floats): the reference of the test below."""
    from nonlinear.reference import Reference, sweep_command
    from nonlinear.vehicle import DEG

    r = Reference(
        sweep_start_deg=start_deg,
        sweep_end_deg=end_deg,
        sweep_t0_s=0.0,
        sweep_duration_s=duration_s,
    ).pack()
    n = math.ceil((duration_s + settle_s) / step_s)
    t = np.arange(n + 1) * step_s
    x = np.array([start_deg * DEG, 0.0])
    sig, rate = np.empty(n + 1), np.empty(n + 1)

    def f(tk, xk):
        cmd = sweep_command(tk, r)[0]
        return np.array([xk[1], w1 * w1 * (cmd - xk[0]) - 2.0 * z1 * w1 * xk[1]])

    for k in range(n + 1):
        sig[k], rate[k] = x
        if k == n:
            break
        tk = t[k]
        k1 = f(tk, x)
        k2 = f(tk + step_s / 2, x + step_s / 2 * k1)
        k3 = f(tk + step_s / 2, x + step_s / 2 * k2)
        k4 = f(tk + step_s, x + step_s * k3)
        x = x + step_s / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return t, sig, rate


@pytest.mark.parametrize(
    "start_deg, end_deg, duration_s, settle_s, step_s",
    [
        (10.0, 20.0, 10.0, 10.0, 1e-3),  # the printed manoeuvre
        (10.0, 20.0, 1e-3, 10.0, 1e-3),  # a step command
        (20.0, 7.5, 2.0, 3.0, 2e-3),  # backwards, another step
        (5.0, 25.0, 1.0, 3.0, 1e-3),
    ],
)
def test_sweep_trajectory_on_floats_is_the_array_rk4_bit_for_bit(
    start_deg, end_deg, duration_s, settle_s, step_s
):
    from lpv.analysis.switching import _sweep_trajectory
    from nonlinear import layout as L
    from nonlinear.vehicle import VehicleModel

    p = VehicleModel().pack()
    w1, z1 = float(p[L.P_W1]), float(p[L.P_Z1])
    args = (w1, z1, start_deg, end_deg, duration_s, settle_s, step_s)
    expected = _array_rk4_trajectory(*args)
    got = _sweep_trajectory(*args)
    assert abs(got[1][-1] - end_deg * math.pi / 180) < 1e-3  # it does settle on the command
    for a, b in zip(got, expected):
        assert a.shape == b.shape
        assert np.array_equal(a, b)  # every sample bit for bit
        assert not a.flags.writeable
    assert _sweep_trajectory(*args) is got  # kept, not integrated again
