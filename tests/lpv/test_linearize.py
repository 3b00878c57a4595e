"""Tests of lpv.linearize: trim, Jacobians, the design model, against the nonlinear plant.

* Taylor check: f(x0 + t dx, v0 + t dv) - f(x0, v0) - t (A dx + B dv) must
  shrink like t^2 (a wrong Jacobian leaves an O(t) remainder).
* python-control's own ``linearize`` on the ``nlsys`` wrapper agrees (its
  one-sided difference is only accurate to about 1e-7).
* The model's allocation inverts its own airframe moment, so at trim
  u_trim = -M_SG exactly, and the moment input enters d omega/dt through
  J(sigma)^-1: B = R(Omega*) J^-1 in the e2 rows; d enters like u.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from lpv.linearize import (DESIGN_STATES, SWEEP_LIMITS_DEG, _params, _rhs, as_nlsys, design_point,
                           jacobians, plant_ss, trim)
from nonlinear.plant import R_matrix, gravity_moment, inertia
from nonlinear.vehicle import DEG
from safeio.errors import ConfigError

SWEEPS_DEG = (5.0, 12.5, 25.0)


@pytest.mark.parametrize("sigma_deg", SWEEPS_DEG)
def test_trim_is_an_equilibrium_and_cancels_the_gravity_moment(vehicle, sigma_deg):
    tr = trim(vehicle, sigma_deg)
    assert tr.residual < 1e-10 and tr.within_limits
    expected = -gravity_moment(tr.attitude, tr.sigma, vehicle.pack())
    assert np.allclose(tr.u, expected, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("actuators", [False, True])
@pytest.mark.parametrize("sigma_deg", SWEEPS_DEG)
def test_jacobians_pass_the_taylor_check(vehicle, sigma_deg, actuators):
    tr = trim(vehicle, sigma_deg)
    A, Bv = jacobians(vehicle, tr, actuators=actuators)
    p = _params(vehicle, actuators=actuators)
    x0 = np.concatenate([tr.attitude, np.zeros(3)] + ([tr.surfaces, np.zeros(3)] if actuators else []))
    v0 = np.concatenate([tr.u, np.zeros(3)])
    rng = np.random.default_rng(int(sigma_deg * 10))
    dx = rng.normal(size=x0.size) * 0.01
    dv = rng.normal(size=6) * 5.0
    f0 = _rhs(x0, v0, tr.sigma, p, actuators)[0]
    rem = []
    for t in (1.0, 0.5, 0.25, 0.125):
        f = _rhs(x0 + t * dx, v0 + t * dv, tr.sigma, p, actuators)[0]
        rem.append(np.linalg.norm(f - f0 - t * (A @ dx + Bv @ dv)))
    scale = np.linalg.norm(A @ dx + Bv @ dv)
    # second order: halving t divides the remainder by about 4 (or it is at rounding level)
    for big, small in zip(rem[1:], rem[2:]):
        assert small <= big / 3.0 or small <= 1e-9 * scale


@pytest.mark.parametrize("sigma_deg", SWEEPS_DEG)
def test_agrees_with_python_control_linearize(vehicle, sigma_deg):
    tr = trim(vehicle, sigma_deg)
    ours = plant_ss(vehicle, tr)
    theirs = control.linearize(as_nlsys(vehicle, tr.sweep_deg), np.concatenate([tr.attitude, np.zeros(3)]),
                               np.concatenate([tr.u, np.zeros(3)]))
    assert np.allclose(ours.A, theirs.A, atol=1e-6)
    assert np.allclose(ours.B, theirs.B, rtol=1e-6, atol=1e-9)
    assert ours.state_labels[:3] == ["gamma", "phi", "psi"] and ours.input_labels[0] == "u_x"


@pytest.mark.parametrize("sigma_deg", SWEEPS_DEG)
def test_design_model_structure(vehicle, sigma_deg):
    dp = design_point(vehicle, sigma_deg)
    p = vehicle.pack()
    RJi = R_matrix(dp.trim.attitude) @ np.linalg.inv(inertia(dp.trim.sigma, p))
    assert np.allclose(dp.B[3:6], RJi, rtol=1e-7, atol=1e-12)
    assert np.allclose(dp.B[:3], 0.0) and np.allclose(dp.B[6:], 0.0)
    assert np.allclose(dp.Bw, dp.B, rtol=1e-7, atol=1e-12)
    assert np.allclose(dp.A[:3, 3:6], np.eye(3), atol=1e-8)     # d e1/dt = e2
    assert np.allclose(dp.A[6:, :3], np.eye(3)) and np.allclose(dp.A[6:, 3:], 0.0)   # d xi/dt = e1
    sys = dp.ss()
    assert sys.state_labels == list(DESIGN_STATES) and sys.ninputs == 6 and sys.noutputs == 6


def test_sweep_outside_model_range_is_rejected(vehicle):
    with pytest.raises(ConfigError, match="sweep"):
        trim(vehicle, SWEEP_LIMITS_DEG[1] + 5.0)
    with pytest.raises(ConfigError, match="attitude"):
        trim(vehicle, 10.0, [0.0, 1.6 / DEG, 0.0])


@pytest.mark.parametrize("x0", [np.array([0.3, -2.0, 150.0]), np.array([0.0, 0.5, -400.0])])
def test_the_central_jacobian_gives_the_known_derivatives(x0):
    """On f(x) = (sin x0 * x1, x1^3, exp(x2 / 100)) the columns are the analytic derivatives."""
    from lpv.linearize import central_jacobian, central_steps

    def f(x):
        return np.array([np.sin(x[0]) * x[1], x[1] ** 3, np.exp(x[2] / 100.0)])

    exact = np.array([[np.cos(x0[0]) * x0[1], np.sin(x0[0]), 0.0],
                      [0.0, 3 * x0[1] ** 2, 0.0],
                      [0.0, 0.0, np.exp(x0[2] / 100.0) / 100.0]])
    J = central_jacobian(f, x0, 1.0)
    np.testing.assert_allclose(J, exact, rtol=1e-8, atol=1e-9 * np.max(np.abs(exact)))
    steps = list(central_steps(x0, 1.0))
    assert [j for j, *_ in steps] == [0, 1, 2]
    for j, h, xp, xm in steps:
        assert h == np.finfo(float).eps ** (1 / 3) * max(abs(x0[j]), 1.0)
        assert np.array_equal(np.delete(xp, j), np.delete(x0, j)) and xp[j] - xm[j] == pytest.approx(2 * h)


def test_the_memo_returns_what_a_fresh_computation_gives_and_keys_on_the_model(vehicle, monkeypatch):
    """trim and jacobians remember their results per process (lpv.linearize._MEMO): a remembered
    result equals a fresh one bit for bit, cannot be changed in place, and a different model (a
    changed inertia) or operating point is a different entry."""
    import lpv.linearize as lin

    remembered_trim = trim(vehicle, 12.5)
    remembered = jacobians(vehicle, remembered_trim, actuators=True)
    assert trim(vehicle, 12.5) is remembered_trim
    monkeypatch.setattr(lin, "_MEMO", {})
    fresh_trim = trim(vehicle, 12.5)
    fresh = jacobians(vehicle, fresh_trim, actuators=True)
    assert fresh_trim is not remembered_trim
    np.testing.assert_array_equal(fresh_trim.u, remembered_trim.u)
    for a, b in zip(fresh, remembered):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError):
        remembered[0][0, 0] = 1.0
    heavier = vehicle.replace(J0=tuple(2.0 * np.asarray(vehicle.J0)))
    assert not np.array_equal(jacobians(heavier, trim(heavier, 12.5), actuators=True)[1], fresh[1])
    assert not np.array_equal(trim(vehicle, 20.0).u, fresh_trim.u)
    monkeypatch.setattr(lin, "MEMO_SIZE", 2)
    for sweep in (6.0, 7.0, 8.0):
        trim(vehicle, sweep)
    assert len(lin._MEMO) <= 2
