"""Tests of the vehicle's output-feedback LPV design and the ``lpv_of`` controller.

Known answers: residualisation of a diagonal system (the fast mode's DC contribution moves to
``D``), the generalised plant's actuator poles (25 Hz, damping 0.7, the plant's actuators), and
at a design sweep the flown controller is that grid point's synthesised one. The flights check
properties of the runs (settled, accuracy, saturation), not recorded numbers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from analysis.metrics import method_metrics
from hmv.registry import make_controller
from lpv.synthesis.vehicle_of import (
    N_CTRL,
    N_MEAS,
    N_W,
    N_Z,
    LpvOfParams,
    generalized_plant_at,
    residualise,
)
from nonlinear.scenario import SCENARIOS
from nonlinear.simulator import simulate
from nonlinear.vehicle import DEG, VehicleModel
from safeio.errors import ConfigError


@pytest.fixture(scope="module")
def controller():
    return make_controller("lpv_of", VehicleModel())


def test_residualise_moves_the_fast_mode_into_the_feedthrough():
    A, B, C, D = np.diag([-1.0, -2000.0]), np.array([[1.0], [1.0]]), np.array([[1.0, 1.0]]), [[0.0]]
    (Ar, Br, Cr, Dr), removed = residualise(A, B, C, D, 100.0)
    assert removed == 1 and Ar.shape == (1, 1)
    assert Ar[0, 0] == pytest.approx(-1.0)
    assert (Br @ Cr)[0, 0] == pytest.approx(1.0)            # the slow residue 1/(s + 1)
    assert Dr[0, 0] == pytest.approx(1.0 / 2000.0)           # the fast mode's DC gain


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_residualise_keeps_the_dc_gain_and_the_slow_poles(seed):
    rng = np.random.default_rng(seed)
    slow = -rng.uniform(0.5, 20.0, 3)
    fast = -rng.uniform(2e3, 1e4, 2)
    # a non-normal A whose eigenvectors V are conditioned at most 3 (an orthogonal matrix times a
    # diagonal in [1, 3]): its eigenvalues are then fixed by A to about 1e-12 relative. With V a
    # random matrix plus 3 I, cond(V) reached 1.6e4 (seed 5390), and even np.linalg.eigvals(A)
    # was 2.5e-6 off the pole at -1.29 that A was built with
    Q = np.linalg.qr(rng.normal(size=(5, 5)))[0]
    V = Q @ np.diag(rng.uniform(1.0, 3.0, 5))
    A = V @ np.diag(np.r_[slow, fast]) @ np.linalg.inv(V)
    B, C, D = rng.normal(size=(5, 2)), rng.normal(size=(3, 5)), rng.normal(size=(3, 2))
    (Ar, Br, Cr, Dr), removed = residualise(A, B, C, D, 500.0)
    assert removed == 2
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(Ar).real), np.sort(slow), rtol=1e-9)
    dc = D - C @ np.linalg.solve(A, B)
    dc_r = Dr - Cr @ np.linalg.solve(Ar, Br)
    np.testing.assert_allclose(dc_r, dc, rtol=1e-8, atol=1e-10)


def test_generalised_plant_holds_the_25_hz_actuators_and_measures_v():
    p = LpvOfParams()
    P = generalized_plant_at(VehicleModel(), 15.0, p)
    assert P.A.shape == (15, 15) and P.B.shape == (15, N_W + N_CTRL)
    assert P.C.shape == (N_Z + N_MEAS, 15)
    poles = np.linalg.eigvals(P.A)
    wn = 2 * math.pi * 25.0
    actuator = poles[np.abs(np.abs(poles) - wn) < 1.0]
    assert actuator.size == 6                                   # three second-order actuators
    # the central-difference Jacobian resolves them to about 1e-5
    np.testing.assert_allclose(-actuator.real / np.abs(actuator), 0.7, atol=1e-4)
    # y = [e1; e2; xi] + the noise weights (rad, rad/s, rad s)
    C2, D21 = P.C[N_Z:], P.D[N_Z:, :N_W]
    np.testing.assert_array_equal(C2[:, :6], np.vstack([np.eye(6), np.zeros((3, 6))]))
    np.testing.assert_array_equal(C2[6:, 12:], np.eye(3))
    np.testing.assert_allclose(np.diag(D21[:, 3:]), np.r_[[p.noise_attitude_deg * DEG] * 3,
                                                          [p.noise_rate_deg_s * DEG] * 3,
                                                          [p.noise_integral_deg_s * DEG] * 3])
    assert np.all(P.D[N_Z:, N_W:] == 0)                         # strictly proper u -> y


def test_design_is_certified_and_flies_at_the_grid_the_synthesised_controller(controller):
    result = controller.design.result
    assert result.certified
    assert result.gamma_certified <= result.gamma_design * (1 + 1e-3)
    assert controller.check.stable and np.all(np.isfinite(controller.check.hinf))
    K = result.controller
    for k, sweep in enumerate(controller.design.grid_deg):
        if controller.design.removed_states[k]:
            continue
        A, B, C, D = controller.frozen_controller(float(sweep))
        for flown, synthesised in ((A, K.A[k]), (B, K.B[k]), (C, K.C[k]), (D, K.D[k])):
            np.testing.assert_allclose(flown, synthesised, rtol=1e-12, atol=1e-12)


def test_its_frozen_loops_have_margins(controller):
    """What ``lpv margins --controller lpv_of`` reports: stable loops with the actuators, a disk
    margin, and every channel's phase margin positive, at the three design sweeps."""
    from lpv.analysis.loops import frozen_margins

    study = frozen_margins(controller, [10.0, 15.0, 20.0]).as_dict()
    for point in study["points"]:
        assert point["stable"], point["sigma_deg"]
        assert point["disk_margin"] is not None and point["disk_margin"] > 0
        assert all(c["phase_margin_deg"] > 0 for c in point["channels"])


@pytest.mark.parametrize("scenario", ["paper", "paper_realistic"])
def test_it_settles_on_the_paper_scenario(controller, scenario):
    """The paper's commands and sweep, ideal and with the realistic 500 Hz flight computer."""
    metrics = method_metrics(simulate(SCENARIOS[scenario](), controller))
    for channel, m in metrics["channels"].items():
        assert m["settling_time_s"]["0.1"] is not None, channel      # within 0.1 deg before 20 s
        assert m["steady_accuracy_deg"] < 0.1, channel
        assert m["saturation_fraction"] < 0.05, channel


def test_a_sweep_outside_the_design_range_is_refused(controller):
    scenario = SCENARIOS["paper"]().replace(reference={"sweep_end_deg": 25.0})
    with pytest.raises(ConfigError) as info:
        simulate(scenario, controller)
    assert info.value.field == "scenario.reference.sweep_end_deg"


@pytest.mark.parametrize("params, field", [
    ({"sweep_range_deg": (20.0, 10.0)}, "sweep_range_deg"),
    ({"n_points": 1}, "n_points"),
    ({"back_off": 2.0}, "back_off"),
    ({"noise_rate_deg_s": -1.0}, "noise_rate_deg_s"),
    ({"rate_bound_deg_s": math.inf}, "rate_bound_deg_s"),
    ({"u_max_Nm": 0.0}, "u_max_Nm"),
    ({"attitude_deg": (0.0, 89.0, 0.0)}, "attitude_deg"),
    ({"basis": "q"}, "basis"),
    ({"basis": "s"}, "basis"),
    ({"basis": "1,s,s9"}, "basis"),
])
def test_bad_parameters_name_the_field(params, field):
    with pytest.raises(ConfigError) as info:
        make_controller("lpv_of", VehicleModel(), **params)
    assert field in info.value.field or field in str(info.value)


def test_every_numeric_parameter_has_a_range():
    from safeio.description import field_table

    for row in field_table(LpvOfParams):
        if isinstance(row.default, (str, bool)):   # a text or a switch has no range
            continue
        assert row.lower is not None and row.upper is not None, row.name
