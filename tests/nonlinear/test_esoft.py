"""Tests of the ref [13] baseline (nonlinear.controllers.esoft) on the simulator.

Bounds below were measured on the paper scenario with the printed parameters
(t_s(0.1 deg) = 1.24-1.74 s, steady accuracy 0.009-0.038 deg, peak moment
114 N m, no saturation) and are asserted with margin. The residual error is
the external sinusoidal disturbance left by the ESO's slow disturbance
estimate (linear-core bandwidth about beta_2 / beta_1 ~ 3 rad/s, see
tests/nonlinear/test_eso.py): without it the finite-time law settles below
0.01 deg (measured 2.0-4.6 s, accuracy 2e-5 deg).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from analysis.metrics import method_metrics
from nonlinear import layout as L
from hmv.registry import make_controller
from nonlinear.controllers.esoft import ESOFT
from nonlinear.plant import cross, inertia
from nonlinear.scenario import paper
from nonlinear.simulator import simulate
from safeio.errors import ConfigError

CHANNELS = ("roll", "pitch", "yaw")


@pytest.fixture(scope="module")
def paper_run():
    scenario = paper()
    return simulate(scenario, make_controller("esoft", scenario.vehicle))


@pytest.fixture(scope="module")
def undisturbed_run():
    scenario = paper().replace(vehicle={"d_amplitude": (0.0, 0.0, 0.0)})
    return simulate(scenario, ESOFT(scenario.vehicle))


def test_paper_scenario_converges_with_printed_parameters(paper_run):
    m = method_metrics(paper_run)
    for ch in CHANNELS:
        c = m["channels"][ch]
        assert c["settling_time_s"]["0.1"] is not None and c["settling_time_s"]["0.1"] < 2.5, ch
        assert c["steady_accuracy_deg"] < 0.06, ch
        assert c["peak_moment_Nm"] < 200.0, ch
    assert m["saturation_fraction"] == 0.0


def test_without_external_disturbance_the_error_settles_below_001_deg(undisturbed_run):
    m = method_metrics(undisturbed_run)
    for ch in CHANNELS:
        c = m["channels"][ch]
        assert c["settling_time_s"]["0.01"] is not None and c["settling_time_s"]["0.01"] < 7.0, ch
        assert c["steady_accuracy_deg"] < 1e-3, ch


def test_attitude_observer_sees_no_disturbance_in_exact_kinematics(paper_run):
    # dOmega/dt = R(Omega) omega holds exactly in the plant, so the attitude
    # ESO started at Omega(0) keeps its disturbance estimate at zero
    f_hat = np.array([paper_run[f"xc.eso_att.f.{a}"] for a in ("gamma", "phi", "psi")])
    assert np.abs(f_hat).max() < 1e-9


def test_rate_observer_in_closed_loop_behaves_as_its_linear_core(paper_run):
    # The rate ESO sees omega' = J^-1 (u - omega x J omega) + f with the nominal J;
    # f (model error, M_SG, Jdot omega, d, actuator lag) is recovered from the log
    # (omega' by central differences). Started at z1 = omega(0), z2 = 0, the linear
    # core predicts z2 = l2 / (s^2 + l1 s + l2) f, l_k = beta_k / delta**(1 - theta).
    r, t = paper_run, paper_run.t
    pn = paper().vehicle.pack()
    omega = np.column_stack([r[a] for a in "pqr"])
    u = np.column_stack([r[f"u_{a}"] for a in "xyz"])
    omega_dot = np.gradient(omega, t, axis=0)
    f = np.empty_like(omega)
    for k in range(t.size):
        J = inertia(r["delta1"][k], pn)
        f[k] = omega_dot[k] - np.linalg.solve(J, u[k] - cross(omega[k], J @ omega[k]))
    c = ESOFT(paper().vehicle)
    scale = c.delta_rate ** (1.0 - c.theta_rate)
    late = t > 1.0
    for i, axis in enumerate("pqr"):
        l1, l2 = c.beta_rate1[i] / scale, c.beta_rate2[i] / scale
        _, predicted, _ = scipy.signal.lsim(([l2], [1.0, l1, l2]), f[:, i], t)
        z2 = r[f"xc.eso_rate.f.{axis}"]
        assert np.abs(z2 - predicted).max() < 0.01 * np.abs(f[:, i]).max(), axis
        # and the prediction explains the estimation error z2 - f itself
        assert (np.abs(z2 - predicted)[late].max()
                < 0.02 * np.abs(z2 - f[:, i])[late].max()), axis


def test_initial_state_starts_observers_at_the_measurement():
    scenario = paper()
    c = ESOFT(scenario.vehicle)
    y0 = np.arange(L.NY, dtype=float) * 0.01
    xc = c.initial_state_at(y0)
    names = c.state_names
    assert xc.shape == (c.n_states,) == (len(c.state_units),)
    for i, ax in enumerate(("gamma", "phi", "psi")):
        assert xc[names.index(f"eso_att.Omega.{ax}")] == y0[L.Y_OM + i]
        assert xc[names.index(f"td_att.Omega_c.{ax}")] == y0[L.Y_OMC + i]
        assert xc[names.index(f"td_att.dOmega_c.{ax}")] == y0[L.Y_DOMC + i]
        assert xc[names.index(f"eso_att.f.{ax}")] == 0.0
    for i, ax in enumerate("pqr"):
        assert xc[names.index(f"eso_rate.omega.{ax}")] == y0[L.Y_W + i]
        assert xc[names.index(f"eso_rate.f.{ax}")] == 0.0


def test_defaults_are_the_printed_parameters():
    opts = ESOFT(paper().vehicle).options()
    printed = {"r_z": 2.0, "kappa_z1": 10.0, "kappa_z2": 10.0, "tau": 0.5, "kappa_1": 0.6,
               "kappa_2": 0.5, "kappa_3": 2.0, "kappa_4": 1.0, "eta": 0.7, "r_Omega": 2.0,
               "beta_att1": [100.0, 150.0, 150.0], "beta_att2": [300.0, 450.0, 350.0],
               "delta_att": 0.001, "theta_att": 0.8, "beta_rate1": [120.0, 100.0, 90.0],
               "beta_rate2": [450.0, 350.0, 350.0], "delta_rate": 0.001, "theta_rate": 0.8}
    assert opts == printed


@pytest.mark.parametrize("field,value", [
    ("theta_att", 0.0), ("theta_att", 1.5), ("theta_rate", -0.2), ("tau", 1.01), ("eta", 0.0),
    ("delta_att", 0.0), ("delta_rate", -1e-3),
    ("beta_att1", [100.0, -1.0, 150.0]), ("beta_rate2", -5.0), ("kappa_1", -0.6),
    ("kappa_4", float("nan")), ("r_z", 0.0), ("r_Omega", -2.0), ("kappa_z1", 0.0),
    ("beta_att2", [1.0, 2.0]),
])
def test_invalid_parameters_are_rejected_by_name(field, value):
    with pytest.raises(ConfigError) as info:
        make_controller("esoft", paper().vehicle, **{field: value})
    assert info.value.field == f"esoft.{field}"


def test_unknown_parameter_is_rejected():
    with pytest.raises(ConfigError, match="beta_att1"):
        make_controller("esoft", paper().vehicle, beta_at1=1.0)
