"""Vehicle model (docs/model.rst): mass properties, centre-of-mass shift, flight condition, aerodynamics.

Reference values are computed here independently of the implementation: the
wings' inertia by Gauss quadrature over two rods, the gravity vector and the
airflow by scipy's rotations, the coefficients from the data file's own check
values.
"""

import math
import re
from decimal import Decimal
from importlib import resources

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from nonlinear import aero, plant
from nonlinear.atmosphere import G0, standard_atmosphere
from nonlinear.vehicle import DEG, Mismatch, VehicleModel
from safeio.errors import ConfigError

NOMINAL = VehicleModel()
P = NOMINAL.pack()
SWEEP0 = NOMINAL.sweep0_deg * DEG
sweeps_deg = st.floats(0.0, 60.0, allow_nan=False)


def dcm_body_from_inertial(om):
    """C_bn for 3-2-1 Euler angles [roll gamma, pitch phi, yaw psi] (scipy)."""
    gamma, phi, psi = om
    return Rotation.from_euler("ZYX", [psi, phi, gamma]).as_matrix().T


def rod_pair_inertia(vehicle, sweep):
    """Inertia of the two wings about O [kg m^2]: each a uniform rod of length 2 l_w,
    integrated exactly (3-point Gauss-Legendre is exact for the quadratic integrand)."""
    nodes, weights = np.polynomial.legendre.leggauss(3)
    J = np.zeros((3, 3))
    for side in (1.0, -1.0):
        centre = np.array([vehicle.x_pivot - vehicle.l_wing * math.sin(sweep),
                           side * (vehicle.y_pivot + vehicle.l_wing * math.cos(sweep)), 0.0])
        direction = np.array([-math.sin(sweep), side * math.cos(sweep), 0.0])
        for s, w in zip(nodes, weights):
            r = centre + s * vehicle.l_wing * direction
            dm = vehicle.m1 * w / 2.0
            J += dm * (r @ r * np.eye(3) - np.outer(r, r))
    return J


# --- mass properties -----------------------------------------------------------
def test_total_inertia_at_initial_sweep_is_the_papers():
    np.testing.assert_allclose(plant.inertia(SWEEP0, P), np.diag([90.0, 200.0, 200.0]), rtol=0, atol=1e-9)


def test_product_of_inertia_parameter_enters_the_total():
    p = NOMINAL.replace(J_xz=5.0).pack()
    J = plant.inertia(SWEEP0, p)
    np.testing.assert_allclose(J, [[90.0, 0.0, -5.0], [0.0, 200.0, 0.0], [-5.0, 0.0, 200.0]], atol=1e-9)


@settings(deadline=None)  # first calls load compiled code
@given(sweeps_deg)
def test_inertia_change_equals_two_rods_by_quadrature(sweep_deg):
    # the fuselage is rigid: J(delta_1) - J(delta_1(0)) is the wings' change alone
    d1 = sweep_deg * DEG
    expected = np.diag([90.0, 200.0, 200.0]) + rod_pair_inertia(NOMINAL, d1) - rod_pair_inertia(NOMINAL, SWEEP0)
    np.testing.assert_allclose(plant.inertia(d1, P), expected, rtol=0, atol=1e-10)


@settings(deadline=None)  # first calls load compiled code
@given(sweeps_deg)
def test_inertia_derivative_matches_central_differences(sweep_deg):
    d1, h = sweep_deg * DEG, 1e-5
    fd = (plant.inertia(d1 + h, P) - plant.inertia(d1 - h, P)) / (2.0 * h)
    # central-difference truncation ~ h^2 |J'''| / 6 with |J'''| ~ 30 kg m^2: ~ 1e-9
    np.testing.assert_allclose(plant.inertia_derivative(d1, P), fd, rtol=0, atol=1e-7)


def test_inertia_is_symmetric_positive_definite_over_the_sweep_range():
    for d1 in np.linspace(0.0, 60.0, 121) * DEG:
        J = plant.inertia(d1, P)
        np.testing.assert_array_equal(J, J.T)
        assert np.linalg.eigvalsh(J).min() > 0.0
    assert np.linalg.eigvalsh(NOMINAL.fuselage_inertia()).min() > 0.0


def test_python_reference_inertia_agrees_with_compiled():
    for d1 in np.linspace(0.0, 60.0, 13) * DEG:
        np.testing.assert_allclose(NOMINAL.fuselage_inertia() + NOMINAL.wing_inertia(d1),
                                   plant.inertia(d1, P), atol=1e-12)


def test_inertia_mismatch_scales_the_total_at_initial_sweep():
    p = NOMINAL.with_mismatch(Mismatch.paper()).pack()
    np.testing.assert_allclose(plant.inertia(SWEEP0, p), 1.05 * np.diag([90.0, 200.0, 200.0]), atol=1e-9)


# --- centre-of-mass shift M_SG (eq. 6) ------------------------------------------
def design_gravity_moment(vehicle, om, sweep):
    """M_SG = (m r_c) x (m g_b): O is the centre of mass at sweep0, so m r_c is the wings'
    centre-of-mass displacement since sweep0; g_b = C_bn [0, 0, g] (NED, z down)."""
    s1x = lambda d: vehicle.x_pivot - vehicle.l_wing * math.sin(d)
    m_rc = np.array([2.0 * vehicle.m1 * (s1x(sweep) - s1x(vehicle.sweep0_deg * DEG)), 0.0, 0.0])
    return np.cross(m_rc, dcm_body_from_inertial(om) @ np.array([0.0, 0.0, G0]))


@settings(deadline=None)  # first calls load compiled code
@given(st.floats(-60, 60), st.floats(-80, 80), st.floats(-180, 180))
def test_gravity_moment_is_zero_at_initial_sweep_for_any_attitude(g, ph, ps):
    om = np.array([g, ph, ps]) * DEG
    np.testing.assert_allclose(plant.gravity_moment(om, SWEEP0, P), 0.0, atol=1e-12)


@settings(deadline=None)  # first calls load compiled code
@given(st.floats(-60, 60), st.floats(-80, 80), st.floats(-180, 180), sweeps_deg)
def test_gravity_moment_matches_the_design_formula(g, ph, ps, sweep_deg):
    om = np.array([g, ph, ps]) * DEG
    expected = design_gravity_moment(NOMINAL, om, sweep_deg * DEG)
    np.testing.assert_allclose(plant.gravity_moment(om, sweep_deg * DEG, P), expected, rtol=1e-12, atol=1e-12)


def test_ten_degrees_more_sweep_gives_about_40_newton_metres_nose_up():
    om = np.array([0.0, 10.15, 0.0]) * DEG
    m = plant.gravity_moment(om, SWEEP0 + 10.0 * DEG, P)
    # 2 m1 l_w (sin 20 deg - sin 10 deg) g cos(10.15 deg) = 39.04 N m
    by_hand = 2 * 20.0 * 0.6 * (math.sin(20 * DEG) - math.sin(10 * DEG)) * G0 * math.cos(10.15 * DEG)
    assert m[1] == pytest.approx(by_hand, rel=1e-12)
    assert 35.0 < m[1] < 45.0
    assert abs(m[0]) < 1e-12 and abs(m[2]) < 1e-12


# --- flight condition ---------------------------------------------------------------
def test_flight_condition_at_mach_8_35_km_is_model_md():
    f = NOMINAL.flight
    assert f["rho"] == pytest.approx(8.463e-3, rel=1e-3)
    assert f["a"] == pytest.approx(308.3, rel=1e-3)
    assert f["V"] == pytest.approx(2466.0, rel=1e-3)
    assert f["qbar"] == pytest.approx(25.7e3, rel=2e-3)
    assert P[plant.L.P_QBAR] == pytest.approx(0.5 * f["rho"] * f["V"] ** 2, rel=1e-14)


@pytest.mark.parametrize("z, temperature, density", [
    (0.0, 288.15, 1.2250), (11_000.0, 216.77, 0.36480), (20_000.0, 216.65, 8.8910e-2),
    (35_000.0, 236.51, 8.4634e-3), (50_000.0, 270.65, 1.0269e-3)])
def test_standard_atmosphere_matches_us1976_tables(z, temperature, density):
    # US 1976 tabulated values at geometric altitude z
    atm = standard_atmosphere(z)
    assert atm.temperature_K == pytest.approx(temperature, abs=0.01)
    assert atm.density_kg_m3 == pytest.approx(density, rel=2e-4)
    assert atm.speed_of_sound_m_s == pytest.approx(math.sqrt(1.4 * 287.05287 * atm.temperature_K), rel=1e-12)


def test_altitude_outside_the_standard_atmosphere_is_a_config_error():
    with pytest.raises(ConfigError, match="altitude_m"):
        standard_atmosphere(100_000.0)
    with pytest.raises(ConfigError, match="altitude_m"):
        standard_atmosphere(86_000.001)


def test_the_declared_top_altitude_runs():
    # the vehicle declares altitude_m in [0, 86000]; its top (geopotential 84 852.05 m) must run
    assert standard_atmosphere(86_000.0).temperature_K == pytest.approx(186.95, abs=0.01)
    assert VehicleModel(altitude_m=86_000.0).pack() is not None


def test_initial_attitude_gives_papers_angle_of_attack_and_no_sideslip():
    alpha, beta = plant.aero_angles(np.array([0.0, 10.15, 0.0]) * DEG, P)
    assert alpha == pytest.approx(10.15 * DEG, abs=1e-14)
    assert beta == pytest.approx(0.0, abs=1e-14)


@settings(deadline=None)  # first calls load compiled code
@given(st.floats(-60, 60), st.floats(-80, 80), st.floats(-180, 180), st.floats(-180, 180))
def test_aero_angles_from_the_inertially_fixed_velocity(g, ph, ps, heading):
    om = np.array([g, ph, ps]) * DEG
    p = NOMINAL.replace(heading_deg=heading).pack()
    u, v, w = dcm_body_from_inertial(om) @ [math.cos(heading * DEG), math.sin(heading * DEG), 0.0]
    alpha, beta = plant.aero_angles(om, p)
    assert alpha == pytest.approx(math.atan2(w, u), abs=1e-12)
    assert beta == pytest.approx(math.asin(v), abs=1e-12)


# --- aerodynamic coefficients ----------------------------------------------------------
def data_file_check_values():
    """{name: (value, half a unit of its last printed digit)} from the data file's comment."""
    text = resources.files("nonlinear").joinpath("data/winged_cone_moments.toml").read_text()
    block = text.split("Values at M = 8, A = 10.15 deg", 1)[1].split("\n[", 1)[0]
    pairs = re.findall(r"(C[lmn]_[a-z0-9]+)\s+(-?[0-9.]+(?:e-?[0-9]+)?)", block)
    return {name: (float(v), 0.5 * 10.0 ** Decimal(v).as_tuple().exponent) for name, v in pairs}


def test_data_file_lists_a_check_value_for_every_coefficient():
    assert sorted(data_file_check_values()) == sorted(aero.COEFFICIENTS)


@pytest.mark.parametrize("name", aero.COEFFICIENTS)
def test_coefficient_check_values_of_the_data_file_are_reproduced(name):
    value, half_digit = data_file_check_values()[name]
    assert abs(aero.coefficient(name, 10.15, 8.0) - value) <= half_digit * 1.0001


def test_pitch_stiffness_at_the_trim_point_is_model_md():
    h = 1e-4
    slope_per_deg = (aero.coefficient("Cm_0", 10.15 + h, 8.0) - aero.coefficient("Cm_0", 10.15 - h, 8.0)) / (2 * h)
    assert slope_per_deg / DEG == pytest.approx(-0.0222, abs=5e-5)


@settings(deadline=None)  # first calls load compiled code
@given(st.sampled_from(aero.COEFFICIENTS), st.floats(-5.0, 20.0), st.floats(4.0, 12.0))
def test_alpha_polynomial_at_fixed_mach_equals_the_full_fit(name, alpha_deg, mach):
    poly = aero.alpha_polynomial(name, mach)
    assert np.polynomial.polynomial.polyval(alpha_deg, poly) == pytest.approx(
        aero.coefficient(name, alpha_deg, mach), rel=1e-9, abs=1e-12)


# --- airframe moment (eq. 7) ------------------------------------------------------------
QS = P[plant.L.P_QBAR] * NOMINAL.S_ref
V2 = 2.0 * P[plant.L.P_VEL]
B, C = NOMINAL.b_ref, NOMINAL.c_ref
TRIM = np.array([0.0, 10.15, 0.0]) * DEG


def moment(om=TRIM, omega=(0.0, 0.0, 0.0), sweep=SWEEP0, p=P):
    return plant.airframe_moment(np.asarray(om, float), np.asarray(omega, float), sweep, p)


def test_trim_point_pitch_moment_is_qbar_s_c_cm0():
    m = moment()
    assert m[1] == pytest.approx(QS * C * aero.coefficient("Cm_0", 10.15, 8.0), rel=1e-12)
    np.testing.assert_allclose(m[[0, 2]], 0.0, atol=1e-12)


@pytest.mark.parametrize("axis, rate, coeff, length, ref_len", [
    (0, 0, "Cl_p", B, B), (0, 2, "Cl_r", B, B), (1, 1, "Cm_q", C, C),
    (2, 0, "Cn_p", B, B), (2, 2, "Cn_r", B, B)])
def test_rate_derivatives_are_qbar_s_l_c_times_l_over_2v(axis, rate, coeff, length, ref_len):
    h = 1e-3
    up, down = np.zeros(3), np.zeros(3)
    up[rate], down[rate] = h, -h
    fd = (moment(omega=up)[axis] - moment(omega=down)[axis]) / (2 * h)
    assert fd == pytest.approx(QS * length * aero.coefficient(coeff, 10.15, 8.0) * ref_len / V2, rel=1e-8)


@pytest.mark.parametrize("axis, coeff", [(0, "Cl_beta"), (2, "Cn_beta")])
def test_sideslip_derivatives(axis, coeff):
    # a small roll at alpha = 10.15 deg turns the body: beta = asin(v/V) from the attitude
    h = 1e-5
    om_p, om_m = TRIM + [h, 0, 0], TRIM - [h, 0, 0]
    beta_p, beta_m = plant.aero_angles(om_p, P)[1], plant.aero_angles(om_m, P)[1]
    dm = moment(om=om_p)[axis] - moment(om=om_m)[axis]
    assert dm / (beta_p - beta_m) == pytest.approx(QS * B * aero.coefficient(coeff, 10.15, 8.0), rel=1e-5)


@pytest.mark.parametrize("ds_deg", [-10.0, 5.0, 10.0, 20.0])
def test_sweep_dependence_of_pitch_moment(ds_deg):
    s = ds_deg / 10.0
    expected = QS * C * ((1 + 0.5 * s) * aero.coefficient("Cm_0", 10.15, 8.0) - 0.002 * s)
    assert moment(sweep=SWEEP0 + ds_deg * DEG)[1] == pytest.approx(expected, rel=1e-12)


def test_aerodynamics_switch_removes_the_airframe_moment():
    p = NOMINAL.replace(aerodynamics=False).pack()
    np.testing.assert_array_equal(moment(omega=(0.1, 0.2, 0.3), p=p), 0.0)


def test_cm_alpha_mismatch_scales_the_slope_and_keeps_the_trim_value():
    p = NOMINAL.with_mismatch(Mismatch(Cm_alpha=1.2)).pack()
    h = 1e-3 * DEG

    def cm(pp, a):
        return moment(om=[0.0, a, 0.0], p=pp)[1]
    a0 = 10.15 * DEG
    assert cm(p, a0) == pytest.approx(cm(P, a0), rel=1e-12)
    slope = lambda pp: (cm(pp, a0 + h) - cm(pp, a0 - h)) / (2 * h)
    assert slope(p) / slope(P) == pytest.approx(1.2, rel=1e-6)


def test_effectiveness_mismatch_scales_every_surface_gain():
    p = NOMINAL.with_mismatch(Mismatch(effectiveness=0.9)).pack()
    np.testing.assert_allclose(plant.surface_gain(SWEEP0, p), 0.9 * plant.surface_gain(SWEEP0, P), rtol=1e-14)
