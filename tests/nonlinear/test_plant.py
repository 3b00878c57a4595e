"""Compiled plant (docs/model.rst): kinematics, actuators, sweep mechanism, surfaces, allocation, disturbance."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from nonlinear import layout as L
from nonlinear import actuators, plant
from nonlinear.vehicle import DEG, VehicleModel

NOMINAL = VehicleModel()
P = NOMINAL.pack()
SWEEP0 = NOMINAL.sweep0_deg * DEG
angles = st.tuples(st.floats(-170, 170), st.floats(-80, 80), st.floats(-170, 170))
rates = st.tuples(*[st.floats(-2.0, 2.0)] * 3)


def skew(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def dcm(om):
    """C_bn for 3-2-1 angles [gamma, phi, psi] (scipy)."""
    return Rotation.from_euler("ZYX", [om[2], om[1], om[0]]).as_matrix().T


# --- kinematics (eq. 4) --------------------------------------------------------
@settings(deadline=None)  # first calls load compiled code
@given(angles)
def test_body_from_inertial_is_the_321_rotation(om_deg):
    om = np.array(om_deg) * DEG
    np.testing.assert_allclose(plant.body_from_inertial(om), dcm(om), atol=1e-14)


@settings(deadline=None)  # first calls load compiled code
@given(angles, rates)
def test_euler_rates_reproduce_the_attitude_kinematics(om_deg, w):
    # d C_bn / dt = -[omega x] C_bn with dOmega/dt = R(Omega) omega
    om, w = np.array(om_deg) * DEG, np.array(w)
    dom = plant.R_matrix(om) @ w
    h = 1e-6
    dC = (dcm(om + h * dom) - dcm(om - h * dom)) / (2 * h)
    np.testing.assert_allclose(dC, -skew(w) @ dcm(om), atol=1e-7 * (1 + np.abs(dom).max()))


@settings(deadline=None)  # first calls load compiled code
@given(angles, rates)
def test_R_dot_is_the_derivative_of_R_along_the_motion(om_deg, dom):
    om, dom = np.array(om_deg) * DEG, np.array(dom)
    h = 1e-6
    fd = (plant.R_matrix(om + h * dom) - plant.R_matrix(om - h * dom)) / (2 * h)
    np.testing.assert_allclose(plant.R_dot(om, dom), fd, atol=1e-6 * (1 + np.abs(dom).max()))


@settings(deadline=None)  # first calls load compiled code
@given(st.lists(st.floats(-1e3, 1e3), min_size=3, max_size=3), st.floats(0.0, 60.0))
def test_solve3_solves_the_inertia_system(b, sweep_deg):
    J = plant.inertia(sweep_deg * DEG, NOMINAL.replace(J_xz=8.0).pack())
    np.testing.assert_allclose(J @ plant.solve3(J, np.array(b)), b, atol=1e-9)


@settings(deadline=None)  # first calls load compiled code
@given(st.integers(1, 18), st.integers(1, 18), st.integers(0, 2**32 - 1))
def test_small_matvec_is_the_matrix_vector_product_summed_in_index_order(m, n, seed):
    # known answer: the sum over j of A[i, j] x[j], accumulated left to right in floats
    rng = np.random.default_rng(seed)
    A, x = rng.normal(size=(m, n)) * 10.0 ** rng.integers(-3, 4), rng.normal(size=n)
    y = plant.small_matvec(A, x)
    np.testing.assert_allclose(y, A @ x, rtol=1e-12, atol=1e-12 * np.abs(A).sum())
    assert y.tolist() == [sum(float(a) * float(b) for a, b in zip(A[i], x)) for i in range(m)]
    if m == n == 3:  # the 3 x 3 product of the plant, the same sums
        assert y.tolist() == plant.matvec(A, x).tolist()


def test_small_matvec_reads_a_strided_block_as_its_values():
    # the controllers pass slices of larger arrays (rows of a gain table, parts of a state)
    big = np.arange(40.0).reshape(5, 8)
    x = np.arange(-6.0, 6.0)[::3]  # integers: every sum is exact, in any order
    assert plant.small_matvec(big[1:4, 2:6], x).tolist() == (big[1:4, 2:6] @ x).tolist()


# --- second-order actuators and sweep mechanism (eq. 8-11) --------------------------------
def rk4(f, x, dt, n):
    """Integrate dx/dt = f(t, x) with RK4; returns all states (n + 1 rows)."""
    out = np.empty((n + 1, x.size))
    out[0] = x
    for k in range(n):
        t = k * dt
        k1 = f(t, x)
        k2 = f(t + dt / 2, x + dt / 2 * k1)
        k3 = f(t + dt / 2, x + dt / 2 * k2)
        k4 = f(t + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out[k + 1] = x
    return out


def quiet_plant(**fields):
    """Plant without moments on the body (aero, gravity moment, disturbance off)."""
    return NOMINAL.replace(aerodynamics=False, gravity_moment=False, disturbance=False, **fields).pack()


def at_rest(sweep=SWEEP0):
    x = np.zeros(L.NX)
    x[L.OM + 1] = 10.15 * DEG
    x[L.D1] = sweep
    return x


def peak(t, y):
    """Time and value of the maximum, refined by a parabola through the three samples."""
    k = int(np.argmax(y))
    a, b, c = y[k - 1], y[k], y[k + 1]
    shift = 0.5 * (a - c) / (a - 2 * b + c)
    return t[k] + shift * (t[1] - t[0]), b - 0.25 * (a - c) * shift


def second_order_peak(freq_hz, zeta):
    wd = 2 * math.pi * freq_hz * math.sqrt(1 - zeta**2)
    return math.pi / wd, math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))


def test_surface_actuator_step_has_25_hz_0_7_overshoot_and_peak_time():
    p = quiet_plant()
    cmd = np.array([5.0, -3.0, 2.0]) * DEG
    dt = 1e-5
    xs = rk4(lambda t, x: plant.plant_rhs(t, x, cmd, SWEEP0, p), at_rest(), dt, 5000)
    t = np.arange(xs.shape[0]) * dt
    t_peak, overshoot = second_order_peak(25.0, 0.7)
    assert overshoot == pytest.approx(0.046, abs=1e-3)
    for i in range(3):
        tp, yp = peak(t, xs[:, L.D2 + i] / cmd[i])
        assert tp == pytest.approx(t_peak, abs=1e-6)          # 0.02829 s
        assert yp - 1.0 == pytest.approx(overshoot, abs=1e-7)
    assert np.all(xs[:, L.D1] == SWEEP0)  # the sweep mechanism is not driven


def test_sweep_mechanism_step_has_0_5_hz_0_7_overshoot_and_peak_time():
    p = quiet_plant()
    step = 5.0 * DEG
    dt = 1e-3
    xs = rk4(lambda t, x: plant.plant_rhs(t, x, np.zeros(3), SWEEP0 + step, p), at_rest(), dt, 2500)
    t = np.arange(xs.shape[0]) * dt
    t_peak, overshoot = second_order_peak(0.5, 0.7)
    tp, yp = peak(t, (xs[:, L.D1] - SWEEP0) / step)
    assert tp == pytest.approx(t_peak, abs=1e-5)              # 1.400 s
    assert yp - 1.0 == pytest.approx(overshoot, abs=1e-8)
    np.testing.assert_allclose(xs[1:-1, L.D1D], np.gradient(xs[:, L.D1], dt)[1:-1], atol=2e-6)
    # the surfaces are not driven
    np.testing.assert_array_equal(xs[:, L.D2:], 0.0)


def test_surface_command_beyond_limit_is_clipped_and_moment_limited_to_250_nm():
    p = quiet_plant()
    cmd = np.array([30.0, -45.0, 21.0]) * DEG
    dt = 1e-5
    xs = rk4(lambda t, x: plant.plant_rhs(t, x, cmd, SWEEP0, p), at_rest(), dt, 8000)
    _, overshoot = second_order_peak(25.0, 0.7)
    lim = 20.0 * DEG
    # the actuator is driven towards the clipped command ...
    np.testing.assert_allclose(np.abs(xs[:, L.D2:L.D2 + 3]).max(axis=0), lim * (1 + overshoot), rtol=1e-6)
    # ... and the deflection acting on the airframe never exceeds the limit: |g delta_2| <= 250 N m
    mg = np.array([plant.moments(0.0, x, cmd, p)[1] for x in xs[::20]])
    assert np.abs(mg).max() == pytest.approx(250.0, rel=1e-12)
    np.testing.assert_allclose(mg[-1], np.sign(cmd) * 250.0, rtol=1e-3)


def test_rate_limited_actuator_follows_the_analytic_ramp():
    """Beyond the rate limit R the rate loop is saturated: d delta/dt = R (1 - exp(-t / tau)),
    tau = 1 / (2 z2 w2), so delta(t) = R (t - tau (1 - exp(-t / tau))): a ramp of slope R."""
    rate_limit = 50.0  # deg/s
    p = quiet_plant(surface_rate_limit_deg_s=rate_limit)
    cmd = np.array([10.0, -10.0, 5.0]) * DEG
    dt = 1e-5
    xs = rk4(lambda t, x: plant.plant_rhs(t, x, cmd, SWEEP0, p), at_rest(), dt, 40000)
    t = np.arange(xs.shape[0]) * dt
    w2, z2, R = 2 * math.pi * 25.0, 0.7, rate_limit * DEG
    tau = 1.0 / (2 * z2 * w2)
    ramp = R * (t - tau * (1.0 - np.exp(-t / tau)))
    for i in range(3):
        # saturated while the rate command w2 (cmd - delta) / (2 z2) exceeds R
        saturated = np.abs(cmd[i] - xs[:, L.D2 + i]) > 2 * z2 * R / w2
        np.testing.assert_allclose(xs[saturated, L.D2 + i], np.sign(cmd[i]) * ramp[saturated], rtol=0, atol=1e-12)
        assert np.abs(xs[:, L.D2D + i]).max() <= R * (1 + 1e-12)   # the rate never passes the limit
        assert saturated[:int(0.09 / dt)].all()                     # 5 deg take 0.1 s at 50 deg/s
    np.testing.assert_allclose(xs[-1, L.D2:L.D2 + 3], cmd, rtol=1e-6)


def test_rate_limit_changes_nothing_below_it():
    """Below the limit the actuator is the linear one, to the bit."""
    p_inf, p_lim = quiet_plant(), quiet_plant(surface_rate_limit_deg_s=400.0)
    for delta, rate, cmd in [(0.01, 0.5, 0.02), (-0.1, -2.0, -0.09), (0.2, 0.0, 0.25)]:   # |v_c| < R
        a = actuators.surface_acceleration(delta, rate, cmd, p_lim)
        assert a == actuators.surface_acceleration(delta, rate, cmd, p_inf)
        assert a == w2_sq(p_inf) * (cmd - delta) - 2.0 * 0.7 * math.sqrt(w2_sq(p_inf)) * rate


def w2_sq(p):
    return p[L.P_W2] * p[L.P_W2]


def test_rate_saturation_is_flagged_and_counted_as_saturation():
    p, aux = quiet_plant(surface_rate_limit_deg_s=50.0), np.empty(L.NAUX)
    x = at_rest()
    cmd = np.array([10.0, 0.05, -19.0]) * DEG   # rate commands 28.0, 0.14, 53.3 rad/s vs R = 0.87 rad/s
    plant.plant_aux(0.0, x, cmd, p, aux)
    np.testing.assert_array_equal(aux[L.A_RSAT:L.A_RSAT + 3], [1.0, 0.0, 1.0])
    np.testing.assert_array_equal(aux[L.A_SAT:L.A_SAT + 3], [1.0, 0.0, 1.0])   # no deflection limit reached
    plant.plant_aux(0.0, x, cmd, quiet_plant(), aux)                         # no rate limit: no flag
    np.testing.assert_array_equal(aux[L.A_RSAT:L.A_RSAT + 3], 0.0)


def test_ideal_actuators_apply_the_command_directly():
    p = NOMINAL.replace(actuators=False).pack()
    cmd = np.array([30.0, -2.0, 1.0]) * DEG
    mg = plant.moments(0.0, at_rest(), cmd, p)[1]
    np.testing.assert_allclose(mg, plant.surface_gain(SWEEP0, p) * cmd, rtol=1e-14)


# --- virtual surfaces and their inverse (eq. 7, 14) -----------------------------------------
def test_surface_moment_at_the_20_degree_limit_is_250_nm_at_initial_sweep():
    np.testing.assert_allclose(plant.surface_gain(SWEEP0, P) * 20.0 * DEG, 250.0, rtol=1e-14)


@pytest.mark.parametrize("ds_deg", [-10.0, 5.0, 10.0, 30.0])
def test_surface_effectiveness_falls_10_percent_per_10_degrees_of_sweep(ds_deg):
    np.testing.assert_allclose(plant.surface_gain(SWEEP0 + ds_deg * DEG, P) * 20.0 * DEG,
                               250.0 * (1.0 - 0.1 * ds_deg / 10.0), rtol=1e-14)


def measurement(om, w, d1, d1c):
    y = np.zeros(L.NY)
    y[L.Y_OM:L.Y_OM + 3], y[L.Y_W:L.Y_W + 3] = om, w
    y[L.Y_D1], y[L.Y_D1C] = d1, d1c
    return y


@settings(deadline=None)  # first calls load compiled code
@given(angles, rates, st.floats(0.0, 60.0), st.floats(0.0, 60.0),
       st.lists(st.floats(-400.0, 400.0), min_size=3, max_size=3))
def test_allocation_is_the_exact_inverse_of_the_surface_moment(om_deg, w, d1_deg, d1c_deg, u):
    y = measurement(np.array(om_deg) * DEG, np.array(w), d1_deg * DEG, d1c_deg * DEG)
    u = np.array(u)
    d2c = plant.allocate(y, u, P)
    mb = plant.airframe_moment(y[:3], y[3:6], y[L.Y_D1], P)
    g = plant.surface_gain(y[L.Y_D1C], P)
    # g(d1c) g^-1(u - M_b) + M_b = u  and  g^-1(M_b + g(d1c) delta_2) = delta_2
    scale = 1e-13 * (1.0 + np.abs(mb).max() + np.abs(u).max())  # round-off of u - M_b
    np.testing.assert_allclose(mb + g * d2c, u, rtol=0, atol=scale)
    d2 = np.array([0.3, -0.1, 0.2])
    np.testing.assert_allclose(plant.allocate(y, mb + g * d2, P), d2, rtol=0, atol=scale)


# --- disturbance ------------------------------------------------------------------
@settings(deadline=None)  # first calls load compiled code
@given(st.floats(0.0, 20.0), st.floats(-0.1, 0.1))
def test_disturbance_is_external_sinusoids_plus_morphing_rate_term(t, d1dot):
    x = at_rest()
    x[L.D1D] = d1dot
    ext = [10 * math.sin(0.5 * math.pi * t), 20 * math.sin(0.4 * math.pi * t + 0.5),
           15 * math.sin(0.3 * math.pi * t + 1.0)]
    expected = np.array(ext) + 1000.0 * d1dot * np.array([0.2, 1.0, 0.3])
    np.testing.assert_allclose(plant.disturbance(t, x, P), expected, atol=1e-10)
    np.testing.assert_array_equal(plant.disturbance(t, x, NOMINAL.replace(disturbance=False).pack()), 0.0)


def test_unsteady_pitch_moment_at_peak_paper_sweep_rate_is_about_35_nm():
    x = at_rest()
    x[L.D1D] = 2.0 * DEG  # the paper sweep's peak rate, 10 deg (1 - cos pi) / 10 s
    d_us = plant.disturbance(0.0, x, P)[1]  # d_ext_y(0) = 20 sin(0.5)
    assert d_us - 20 * math.sin(0.5) == pytest.approx(34.9, abs=0.05)


P_XZ = NOMINAL.replace(J_xz=6.0).pack()


# --- rigid-body equation --------------------------------------------------------------
@settings(deadline=None)  # first calls load compiled code
@given(angles, rates, st.floats(0.0, 60.0), st.floats(-0.5, 0.5),
       st.lists(st.floats(-0.3, 0.3), min_size=3, max_size=3), st.floats(0.0, 20.0))
def test_plant_rhs_satisfies_eq_1_and_the_kinematics(om_deg, w, d1_deg, d1dot, d2, t):
    p = P_XZ
    x = at_rest(d1_deg * DEG)
    x[L.OM:L.OM + 3], x[L.W:L.W + 3], x[L.D1D] = np.array(om_deg) * DEG, w, d1dot
    x[L.D2:L.D2 + 3] = d2
    dx = plant.plant_rhs(t, x, np.zeros(3), 0.0, p)
    w = np.array(w)
    J = plant.inertia(x[L.D1], p)
    Jdot = plant.inertia_derivative(x[L.D1], p) * d1dot
    total = sum(plant.moments(t, x, np.zeros(3), p))
    # J omega_dot + omega x J omega + Jdot omega = M_b + g + M_SG + d
    np.testing.assert_allclose(J @ dx[L.W:L.W + 3] + np.cross(w, J @ w) + Jdot @ w, total,
                               rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(dx[L.OM:L.OM + 3], plant.R_matrix(x[:3]) @ w, rtol=1e-13, atol=1e-14)
    aux = np.empty(L.NAUX)
    plant.plant_aux(t, x, np.zeros(3), p, aux)
    np.testing.assert_allclose(aux[L.A_M:L.A_M + 3], total, rtol=1e-13, atol=1e-10)


def test_aux_flags_saturation_and_alpha_validity():
    x, aux = at_rest(), np.empty(L.NAUX)
    plant.plant_aux(0.0, x, np.array([25.0, 19.0, -20.0]) * DEG, P, aux)
    np.testing.assert_array_equal(aux[L.A_SAT:L.A_SAT + 3], [1.0, 0.0, 1.0])
    assert aux[L.A_VALID] == 1.0
    x[L.OM + 1] = 14.0 * DEG  # alpha = 14 deg, outside the 0-12 deg fits
    plant.plant_aux(0.0, x, np.zeros(3), P, aux)
    assert aux[L.A_VALID] == 0.0
