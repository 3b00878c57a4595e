"""The RK4 simulator on the full plant: conservation laws, convergence order, exact closed-loop
error dynamics, logging, and the errors that stop a run.

Every run uses the PD controller, whose compiled loop is built once per session
(``compiled_loop`` caches it per compiled law); one extra loop is compiled for the
NaN-producing test controller below.
"""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nonlinear import layout as L
from nonlinear import plant
from nonlinear._jit import jit
from hmv.registry import make_controller
from nonlinear.controllers.base import Controller
from nonlinear.simulator import simulate
from nonlinear.vehicle import DEG, Mismatch
from nonlinear.scenario import build_scenario
from safeio.errors import ConfigError, DivergenceError

QUIET = {"aerodynamics": False, "gravity_moment": False, "disturbance": False}
NO_ALPHA_GUARD = {"alpha": "off"}  # the fits' validity range: irrelevant without aerodynamics


def no_control(scenario):
    """PD with zero gains and no feedback linearisation: u = 0 exactly."""
    return make_controller("pd", scenario.vehicle, k_p=0.0, k_d=0.0, feedback_linearisation=False)


def pd(scenario, **options):
    return make_controller("pd", scenario.vehicle, **options)


def attitude(res):
    return res.vector("gamma", "phi", "psi")


def rates(res):
    return res.vector("p", "q", "r")


def angular_momentum_and_energy(res, p):
    """Inertial angular momentum C_nb J omega [N m s] and 1/2 omega^T J omega [J] per sample."""
    J = np.array([plant.inertia(d1, p) for d1 in res["delta1"]])
    Jw = np.einsum("kij,kj->ki", J, rates(res))
    om = attitude(res)
    C_nb = Rotation.from_euler("ZYX", om[:, ::-1]).as_matrix()  # body to inertial
    H = np.einsum("kij,kj->ki", C_nb, Jw)
    T = 0.5 * np.einsum("ki,ki->k", rates(res), Jw)
    # what d/dt (C_nb J omega) would be without the -Jdot omega term of eq. 1
    Jdot_w = np.array([plant.inertia_derivative(d1, p) @ w * d1d
                       for d1, d1d, w in zip(res["delta1"], res["delta1_dot"], rates(res))])
    return H, T, np.einsum("kij,kj->ki", C_nb, Jdot_w)


def torque_free(sweep_end_deg):
    return build_scenario("paper", vehicle=QUIET, initial_rates_deg_s=(20.0, 2.0, 3.0), guards=NO_ALPHA_GUARD,
                          reference={"sweep_end_deg": sweep_end_deg, "sweep_duration_s": 10.0})


def assert_torque_free(res):
    np.testing.assert_array_equal(res.vector("u_x", "u_y", "u_z"), 0.0)
    np.testing.assert_array_equal(res.vector("delta2_a", "delta2_e", "delta2_r"), 0.0)
    np.testing.assert_array_equal(res.vector("M_x", "M_y", "M_z"), 0.0)
    assert np.abs(res["phi"]).max() < 60.0 * DEG  # far from the gimbal-lock guard


# --- conservation laws --------------------------------------------------------
def test_angular_momentum_is_conserved_while_the_wings_sweep():
    scenario = torque_free(sweep_end_deg=40.0)
    res = simulate(scenario, no_control(scenario))
    assert_torque_free(res)
    assert res["delta1"][-1] == pytest.approx(40.0 * DEG, abs=0.05 * DEG)
    H, T, jdot_part = angular_momentum_and_energy(res, scenario.plant.pack())
    drift = np.abs(H - H[0]).max()
    assert drift < 1e-9 * np.linalg.norm(H[0])
    # without the Jdot omega term, d/dt H would be -C_nb Jdot omega: its integral is of
    # order 10 % of |H|, ten orders of magnitude above the drift
    without_jdot = np.abs(np.cumsum(jdot_part, axis=0) * scenario.dt_s).max()
    assert without_jdot > 0.05 * np.linalg.norm(H[0])
    assert without_jdot > 1e6 * drift
    # the sweep mechanism works on the body: the kinetic energy is not conserved here
    assert np.ptp(T) > 0.05 * T[0]


def test_kinetic_energy_and_angular_momentum_are_conserved_at_fixed_sweep():
    scenario = torque_free(sweep_end_deg=10.0)
    res = simulate(scenario, no_control(scenario))
    assert_torque_free(res)
    np.testing.assert_array_equal(res["delta1"], 10.0 * DEG)
    H, T, _ = angular_momentum_and_energy(res, scenario.plant.pack())
    assert np.abs(T - T[0]).max() < 1e-10 * T[0]
    assert np.abs(H - H[0]).max() < 1e-9 * np.linalg.norm(H[0])
    # and the body does tumble: the rates change by much more than the tolerances
    assert np.ptp(res["q"]) > 1e-2


# --- integration accuracy -------------------------------------------------------------
def convergence_ratio(hold, dts=(1e-3, 5e-4, 2.5e-4), duration=2.0):
    """max |x_h - x_h/2| / max |x_h/2 - x_h/4| over Omega and omega on the coarse grid."""
    runs = []
    for dt in dts:
        # the pitch transient peaks near 13 deg, outside the fits' 0-12 deg: the extrapolated
        # polynomials are just as smooth, which is all this check needs
        scenario = build_scenario("sinusoid", duration_s=duration, dt_s=dt, guards=NO_ALPHA_GUARD)
        res = simulate(scenario, pd(scenario), hold=hold, log_every=int(round(dts[0] / dt)))
        assert res.vector("sat_a", "sat_e", "sat_r").max() == 0.0  # no clipping: a smooth run
        runs.append(np.hstack([attitude(res), rates(res)]))
    d1, d2 = np.abs(runs[0] - runs[1]).max(), np.abs(runs[1] - runs[2]).max()
    return d1 / d2, d1


def test_rk4_is_fourth_order_on_a_smooth_closed_loop_run():
    ratio, difference = convergence_ratio(hold=False)
    assert 12.0 <= ratio <= 20.0  # 2^4 = 16
    assert difference > 1e-12  # well above round-off


def test_zero_order_hold_makes_the_loop_first_order_in_dt():
    # with the command held over each step the discrete loop itself depends on dt
    ratio, _ = convergence_ratio(hold=True)
    assert 1.5 <= ratio <= 2.5


def test_exact_model_pd_gives_the_designed_error_dynamics_while_sweeping():
    # nominal = plant, ideal surfaces, no disturbance, sweep-independent effectiveness (so that
    # g^-1 at the commanded sweep is exact): the computed torque cancels M_b, M_SG, Jdot omega
    # and omega x J omega, leaving e'' + k_d e' + k_p e = 0 with a double pole at -2:
    # e(t) = e(0) (1 + 2 t) exp(-2 t)
    scenario = build_scenario("paper", duration_s=5.0, mismatch=Mismatch().model_dump(),
                              vehicle={"disturbance": False, "actuators": False, "effectiveness_slope": 0.0})
    res = simulate(scenario, pd(scenario, k_p=4.0, k_d=4.0), hold=False)
    e = res.vector("e_gamma", "e_phi", "e_psi")
    np.testing.assert_allclose(e[0], np.array([-5.0, 2.0, 4.0]) * DEG, atol=1e-15)
    t = res.t[:, None]
    np.testing.assert_allclose(e, e[0] * (1 + 2 * t) * np.exp(-2 * t), rtol=0, atol=1e-10)
    assert np.ptp(res["delta1"]) > 3.0 * DEG  # the wings did sweep
    assert np.abs(res["Msg_y"]).max() > 5.0  # and M_SG was there to cancel


# --- logging -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def paper_run():
    scenario = build_scenario("paper")
    return scenario, simulate(scenario, pd(scenario))


def test_paper_run_logs_every_step_with_units(paper_run):
    scenario, res = paper_run
    assert res.t.shape == (20001,)
    np.testing.assert_allclose(np.diff(res.t), 1e-3, rtol=1e-9)
    expected = (list(L.STATE_NAMES) + ["u_x", "u_y", "u_z", "delta1_c"] + list(L.AUX_NAMES)
                + [f"{n}_c" for n in ("gamma", "phi", "psi")] + ["e_gamma", "e_phi", "e_psi"]
                + ["sig.e1_gamma", "sig.e1_phi", "sig.e1_psi"])
    assert set(expected) <= set(res.names)
    assert all(np.all(np.isfinite(res[n])) for n in res.names)
    units = res.units
    assert units["phi"] == "rad" and units["q"] == "rad/s" and units["u_y"] == "N m"
    assert units["Mg_y"] == "N m" and units["sat_e"] == "1" and units["e_psi"] == "rad"
    assert res.meta["controller"] == "pd" and res.meta["scenario"]["name"] == "paper"


def test_logged_signals_are_consistent(paper_run):
    scenario, res = paper_run
    np.testing.assert_allclose(res["phi_c"], 8.15 * DEG, rtol=1e-15)
    np.testing.assert_array_equal(res["e_phi"], res["phi"] - res["phi_c"])
    np.testing.assert_array_equal(res["sig.e1_psi"], res["e_psi"])
    s = np.clip(res.t / 10.0, 0.0, 1.0)
    np.testing.assert_allclose(res["delta1_c"], (10 + 10 * (s - np.sin(2 * np.pi * s) / (2 * np.pi))) * DEG,
                               rtol=0, atol=1e-14)
    p = scenario.plant.pack()
    lim = 20.0 * DEG
    for axis, surface in zip("xyz", "aer"):
        total = res[f"Mb_{axis}"] + res[f"Mg_{axis}"] + res[f"Msg_{axis}"] + res[f"d_{axis}"]
        np.testing.assert_allclose(res[f"M_{axis}"], total, rtol=1e-12, atol=1e-9)
        i = "xyz".index(axis)
        gain = np.array([plant.surface_gain(d1, p)[i] for d1 in res["delta1"][::100]])
        np.testing.assert_allclose(res[f"Mg_{axis}"][::100],
                                   gain * np.clip(res[f"delta2_{surface}"][::100], -lim, lim), rtol=1e-12)
        np.testing.assert_array_equal(res[f"sat_{surface}"], np.abs(res[f"delta2c_{surface}"]) >= lim)


def test_first_command_is_the_pd_law_allocated_by_the_nominal_model(paper_run):
    scenario, res = paper_run
    om0 = np.array([0.0, 10.15, 0.0]) * DEG
    e0 = om0 - np.array([5.0, 8.15, -4.0]) * DEG
    # omega(0) = 0 and M_SG(delta_1(0)) = 0: u = -J R^-1 k_p e
    u0 = -np.diag([90.0, 200.0, 200.0]) @ np.linalg.solve(plant.R_matrix(om0), 4.0 * e0)
    np.testing.assert_allclose(res.vector("u_x", "u_y", "u_z")[0], u0, rtol=1e-12)
    pn = scenario.vehicle.pack()
    mb = plant.airframe_moment(om0, np.zeros(3), 10.0 * DEG, pn)
    np.testing.assert_allclose(res.vector("delta2c_a", "delta2c_e", "delta2c_r")[0],
                               (u0 - mb) / plant.surface_gain(10.0 * DEG, pn), rtol=1e-12)


def test_log_every_subsamples_the_same_run_and_runs_are_deterministic(paper_run):
    scenario, res = paper_run
    coarse = simulate(scenario, pd(scenario), log_every=10)
    assert coarse.t.shape == (2001,)
    np.testing.assert_allclose(coarse.t, res.t[::10], rtol=1e-12)
    for name in res.names:
        np.testing.assert_array_equal(coarse[name], res[name][::10], err_msg=name)


def test_log_every_must_be_a_positive_integer(paper_run):
    scenario, _ = paper_run
    for bad in (0, -3, 2.5):
        with pytest.raises(ConfigError, match="log_every"):
            simulate(scenario, pd(scenario), log_every=bad)


# --- divergence ----------------------------------------------------------------------
def test_pitch_run_into_gimbal_lock_stops_with_phi_and_the_time():
    # a pure pitch rate about a principal axis is constant: phi = 10.15 deg + 150 deg/s t
    # reaches the 85 deg guard at t = 74.85 / 150 = 0.499 s
    scenario = build_scenario("paper", vehicle=QUIET, initial_rates_deg_s=(0.0, 150.0, 0.0),
                              reference={"sweep_end_deg": 10.0}, guards=NO_ALPHA_GUARD)
    with pytest.raises(DivergenceError) as info:
        simulate(scenario, no_control(scenario))
    err = info.value
    assert err.signal == "phi"
    assert 0.499 <= err.time_s <= 0.499 + scenario.dt_s + 1e-12
    assert f"t = {err.time_s:.4f} s" in str(err) and "phi" in str(err) and "gimbal" in str(err)
    assert all(math.isfinite(v) for v in err.last_state.values())
    assert abs(err.last_state["phi"]) <= 85.0 * DEG


def test_large_pitch_command_with_a_strong_underdamped_pd_overshoots_into_gimbal_lock():
    # without the (strongly stabilising, extrapolated) airframe moment: an 80 deg pitch command,
    # k_p = 25, k_d = 2 (damping 0.2) and surfaces saturated at 250 N m overshoot past 85 deg
    scenario = build_scenario("paper", duration_s=5.0, vehicle={"aerodynamics": False},
                              reference={"attitude_deg": (0.0, 80.0, 0.0)}, guards=NO_ALPHA_GUARD)
    with pytest.raises(DivergenceError, match="phi") as info:
        simulate(scenario, pd(scenario, k_p=25.0, k_d=2.0))
    # from rest it needs at least the time to turn 74.85 deg at the largest pitch acceleration:
    # (250 surfaces + 40 M_SG + 20 d_ext + 35 unsteady) N m / 200 kg m^2
    assert math.sqrt(2 * 74.85 * DEG / (345.0 / 200.0)) < info.value.time_s < 5.0
    assert info.value.last_state["q"] > 0.0


@jit
def _bad_output(t, y, xc, pc, pn, sig):
    u = np.zeros(3)
    if t >= pc[0]:
        u[1] = np.nan
    return u


@jit
def _bad_derivative(t, y, xc, u, pc, pn):
    dxc = np.zeros(1)
    if t >= pc[1]:
        dxc[0] = np.inf
    return dxc


class BadController(Controller):
    """Returns a NaN moment from t >= pc[0]; its state derivative is inf from t >= pc[1]."""

    name = "bad"
    state_names = ("junk",)
    state_units = ("1",)
    output = staticmethod(_bad_output)
    derivative = staticmethod(_bad_derivative)

    def __init__(self, nominal, nan_output_at, inf_state_at):
        super().__init__(nominal)
        self.times = (nan_output_at, inf_state_at)

    def pack(self):
        return np.array(self.times, dtype=float)


def test_controller_producing_nan_stops_the_run_naming_the_command_and_time():
    scenario = build_scenario("paper", duration_s=1.0)
    with pytest.raises(DivergenceError) as info:
        simulate(scenario, BadController(scenario.vehicle, 0.1203, 10.0))
    # the command is evaluated at step starts: first at t = 0.121 s
    assert info.value.signal == "u_y"
    assert info.value.time_s == pytest.approx(0.121, abs=1e-12)
    assert "u_y" in str(info.value) and "t = 0.1210 s" in str(info.value)


def test_non_finite_controller_state_stops_the_run_naming_the_state():
    scenario = build_scenario("paper", duration_s=1.0)
    with pytest.raises(DivergenceError) as info:
        simulate(scenario, BadController(scenario.vehicle, 10.0, 0.2503))
    # the derivative is first inf at the step from 0.250 s (its mid-step stage, 0.2505 s),
    # so the state after that step, at 0.251 s, is the first non-finite one
    assert info.value.signal == "xc.junk"
    assert info.value.time_s == pytest.approx(0.251, abs=1e-12)
    assert all(math.isfinite(v) for v in info.value.last_state.values())
