"""Tests of ``lpv.simulate``, the grid-wise loop analysis and the gridded generalised plant files.

Known answers: a frozen trajectory is python-control's ``forced_response`` (to 1e-9), and the
disk margin of the integrator loop ``L = 1/s`` is ``alpha = 2`` with a phase margin of 90 deg
(``S = s / (s + 1)``, ``(S - T) / 2`` peaks at 1/2).
"""

from __future__ import annotations

import control
import numpy as np
import pytest

import lpv
from lpv.generalized_plant import GriddedPlant, load_plant_npz, trigonometric_basis
from lpv.gridded import GriddedLPV, constant_basis
from lpv.analysis.loop_analysis import loop_analysis
from lpv.synthesis.output_feedback import closed_loop, synthesize
from safeio.errors import ConfigError
from tests.lpv.of_examples import lti_plant, rotation_plant


@pytest.fixture(scope="module")
def designed():
    plant, _ = lti_plant()
    moving = GriddedPlant(plant.system.replace(A_rate=np.zeros_like(plant.system.A) + 0.05), 1, 1)
    result = synthesize(moving, rate_bound=2.0)
    assert result.certified, result.message
    return moving, result


@pytest.mark.parametrize("k, sigma_dot", [(0, 0.0), (2, 1.5)])
def test_frozen_trajectory_matches_forced_response(designed, k, sigma_dot):
    plant, result = designed
    cl = closed_loop(plant, result.controller)
    t = np.linspace(0.0, 6.0, 601)
    w = np.vstack([np.sin(2.0 * t), np.where(t > 1.0, 1.0, 0.0)])
    response = lpv.simulate(cl, {"sigma": cl.grid[k], "sigma_dot": sigma_dot}, w, t)
    frozen = control.ss(cl.A[k] + sigma_dot * cl.A_rate[k], cl.B[k], cl.C[k], cl.D[k])
    reference = control.forced_response(frozen, t, w)
    assert np.max(np.abs(response.outputs - reference.outputs)) <= 1e-9
    assert np.max(np.abs(response.states - reference.states)) <= 1e-9


def test_moving_trajectory_converges_with_the_step():
    grid = np.array([0.0, 1.0])
    A = np.array([[[-1.0]], [[-3.0]]])
    system = GriddedLPV(
        grid, A, np.ones((2, 1, 1)), np.ones((2, 1, 1)), np.zeros((2, 1, 1)), constant_basis(2)
    )
    exact = np.exp(-(2.0 + 4.0 / 3.0))  # x' = -(1 + 2 sigma) x, sigma = t^2 / 4, x(0) = 1, at t = 2
    errors = []
    for steps in (20, 40):
        t = np.linspace(0.0, 2.0, steps + 1)
        r = lpv.simulate(system, (t**2 / 4.0, t / 2.0), np.zeros(t.size), t, x0=[1.0])
        errors.append(abs(r.states[0, -1] - exact))
    assert 0 < errors[0] < 1e-2
    assert errors[1] < errors[0] / 3.5  # second order in the step


@pytest.mark.parametrize(
    "trajectory, inputs, t, field",
    [
        ({"sigma": 5.0, "sigma_dot": 0.0}, np.zeros(3), [0, 1, 2], "trajectory.sigma"),
        ({"sigma": 0.5}, np.zeros(3), [0, 1, 2], "trajectory.sigma_dot"),
        (
            {"sigma": 0.5, "sigma_dot": [0, np.nan, 0]},
            np.zeros(3),
            [0, 1, 2],
            "trajectory.sigma_dot",
        ),
        ({"sigma": 0.5, "sigma_dot": 0.0}, np.zeros(4), [0, 1, 2], "inputs"),
        ({"sigma": 0.5, "sigma_dot": 0.0}, np.zeros(3), [0, 2, 1], "t"),
    ],
)
def test_bad_simulation_inputs_name_the_field(trajectory, inputs, t, field):
    grid = np.array([0.0, 1.0])
    system = GriddedLPV(
        grid,
        -np.ones((2, 1, 1)),
        np.ones((2, 1, 1)),
        np.ones((2, 1, 1)),
        np.zeros((2, 1, 1)),
        constant_basis(2),
    )
    with pytest.raises(ConfigError) as info:
        lpv.simulate(system, trajectory, inputs, t)
    assert info.value.field == field


def _integrator_loop():
    P = control.ss([[0.0]], [[1.0, 1.0]], [[1.0], [1.0]], [[0.0, 0.0], [0.0, 0.0]])  # w, u -> z, y
    plant = GriddedPlant.from_statespace([P, P], [0.0, 1.0], 1, 1)
    K = GriddedLPV(
        plant.system.grid,
        np.full((2, 1, 1), -1.0),
        np.zeros((2, 1, 1)),
        np.zeros((2, 1, 1)),
        np.full((2, 1, 1), -1.0),
        constant_basis(2),
    )  # u = -y, with a stable spare state
    return plant, K


def test_disk_margin_of_the_integrator_loop_is_the_known_answer():
    plant, K = _integrator_loop()
    for point in loop_analysis(plant, K):
        assert point.stable
        assert point.disk_input["alpha"] == pytest.approx(2.0, rel=1e-3)
        assert point.disk_input["phase_deg"] == pytest.approx(90.0, rel=1e-3)
        assert point.peaks["Si"] == pytest.approx(1.0, rel=1e-6)


def test_stability_check_catches_the_flipped_feedback_sign():
    plant, K = _integrator_loop()
    flipped = K.replace(C=-K.C, D=-K.D)
    points = loop_analysis(plant, flipped)
    assert all(not p.stable and p.max_real_pole > 0 for p in points)
    assert all(p.disk_input == {} and p.peaks == {} and p.systems == {} for p in points)


def test_designed_loop_is_stable_with_margins(designed):
    plant, result = designed
    points = loop_analysis(plant, result.controller)
    assert all(p.stable for p in points)
    assert all(0 < p.disk_input["alpha"] < 2 and 0 < p.disk_output["alpha"] < 2 for p in points)
    assert all(isinstance(p.systems["So"], control.StateSpace) for p in points)
    flipped = result.controller.replace(C=-result.controller.C, D=-result.controller.D)
    assert not any(p.stable for p in loop_analysis(plant, flipped))


def test_plant_file_round_trip_and_partition_checks(tmp_path):
    plant = rotation_plant(3)
    path = tmp_path / "plant.npz"
    plant.save_npz(path)
    back = load_plant_npz(path)
    assert (back.n_meas, back.n_ctrl) == (2, 2)
    assert np.array_equal(back.system.A, plant.system.A) and back.system.rate_bound == 5.0
    assert back.system.basis.names == ("1", "cos", "sin")
    assert load_plant_npz(path, n_meas=1, n_ctrl=1).dims["y"] == 1


@pytest.mark.parametrize(
    "extra, kwargs, field",
    [
        ({"n_meas": 2.5}, {}, "--system array 'n_meas'"),
        ({"n_ctrl": np.array([1, 1])}, {}, "--system array 'n_ctrl'"),
        ({"n_meas": 9}, {}, "n_meas"),
        ({}, {}, "--meas"),
        ({"A": np.full((3, 8, 8), np.nan)}, {"n_meas": 2, "n_ctrl": 2}, "A"),
    ],
)
def test_bad_plant_files_name_the_field(tmp_path, extra, kwargs, field):
    s = rotation_plant(3).system
    arrays = {
        "grid": s.grid,
        "A": s.A,
        "B": s.B,
        "C": s.C,
        "D": s.D,
        "basis": s.basis.values,
        "basis_derivative": s.basis.derivatives,
        "n_ctrl": 2,
    }
    arrays.update(extra)
    if not extra:
        arrays.pop("n_ctrl")
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    with pytest.raises(ConfigError) as info:
        load_plant_npz(path, **kwargs)
    assert info.value.field == field


def test_trigonometric_basis_derivatives_and_bad_terms():
    grid = np.linspace(-np.pi, np.pi, 7)
    b = trigonometric_basis(grid, "1,cos,sin2")
    assert np.allclose(b.derivatives[:, 1], -np.sin(grid)) and np.allclose(
        b.derivatives[:, 2], 2 * np.cos(2 * grid)
    )
    for spec in ("1,tan", "cos,cos", "sin9", ""):
        with pytest.raises(ConfigError):
            trigonometric_basis(grid, spec)
