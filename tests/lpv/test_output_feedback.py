"""Tests of the rate-bounded output-feedback synthesis (:mod:`lpv.synthesis.output_feedback`).

Known answers: the LTI limit (python-control's ``hinfsyn`` optimum, SLICOT's Riccati-based
gamma iteration) and the LPVTools gridded synthesis tutorial (its printed backed-off level). The
rotation design is solved once per module (about 20 s).
"""

from __future__ import annotations

import itertools
import math

import control
import numpy as np
import pytest

import lpv
from lpv.generalized_plant import GriddedPlant
from lpv.gridded import constant_basis, polynomial_basis
from lpv.analysis.hinf import hinf_norm
from lpv.synthesis.output_feedback import closed_loop, synthesize
from lpv.analysis.rate_bounded import lmi_matrix
from safeio.errors import ConfigError
from tests.lpv.of_examples import (
    ROTATION_BACK_OFF,
    ROTATION_PUBLISHED_GAMMA,
    lti_plant,
    rotation_plant,
)


@pytest.fixture(scope="module")
def rotation():
    plant = rotation_plant()
    return plant, lpv.synthesize(
        plant, 2, 2, plant.system.basis, plant.system.basis, 5.0, back_off=ROTATION_BACK_OFF
    )


def test_lti_limit_equals_hinfsyn():
    plant, P = lti_plant()
    result = synthesize(plant, rate_bound=0.0)
    _K, _CL, gam, _rcond = control.hinfsyn(P, 1, 1)
    assert result.certified, result.message
    assert result.gamma == pytest.approx(gam, rel=1e-3)
    assert result.gamma_certified == pytest.approx(gam, rel=1e-3)


def test_rate_unbounded_special_case_is_the_lti_optimum_and_ignores_the_rate():
    plant, P = lti_plant()
    basis = constant_basis(plant.system.grid.size)
    result = synthesize(plant, basis_X=basis, basis_Y=basis, rate_bound=math.inf)
    assert result.certified and result.rate_signs == (0.0,)
    assert result.as_dict()["rate_unbounded"]
    assert result.controller.A_rate is None  # no rate term: the controller holds for any rate
    assert result.gamma == pytest.approx(control.hinfsyn(P, 1, 1)[2], rel=1e-3)


def _moving_plant(points=3):
    """Control and measurement directions turning with sigma (through 2 rad over the grid)."""
    grid = np.linspace(0.0, 1.0, points)
    systems = []
    for s in grid:
        c, sn = np.cos(2 * s), np.sin(2 * s)
        A = [[0.5, 1.0], [-2.0, -0.3]]
        B = [[1.0, c], [0.5, sn]]
        C = [[1.0, 0.0], [0.0, 0.0], [c, sn]]
        D = [[0.0, 0.0], [0.0, 0.3], [0.2, 0.0]]
        systems.append(control.ss(A, B, C, D))
    return GriddedPlant.from_statespace(systems, grid, 1, 1, basis=polynomial_basis(grid, "1,s,s2"))


def test_gamma_does_not_decrease_as_the_rate_bound_grows():
    plant = _moving_plant()
    gammas = [synthesize(plant, rate_bound=nu).gamma for nu in (0.0, 0.3, 1.0, 3.0, 10.0)]
    assert all(g is not None for g in gammas)
    assert all(b >= a * (1 - 1e-4) for a, b in itertools.pairwise(gammas)), gammas
    assert gammas[-1] > gammas[0] * 2  # the rate costs something on this plant


def test_published_gridded_example_is_reproduced(rotation):
    _plant, result = rotation
    assert result.certified, result.message
    assert result.gamma_design == pytest.approx(ROTATION_PUBLISHED_GAMMA, rel=0.01)
    assert result.gamma_certified == pytest.approx(ROTATION_PUBLISHED_GAMMA, rel=0.01)
    assert result.gamma_design == pytest.approx((1 + ROTATION_BACK_OFF) * result.gamma, rel=1e-9)
    assert np.any(result.controller.A_rate)  # the controller depends on sigma_dot


def test_frozen_closed_loop_below_gamma_at_and_between_grid_points(rotation):
    _plant, result = rotation
    assert np.all(result.frozen_hinf < result.gamma_certified)
    fine = rotation_plant(25)
    cl = closed_loop(fine, result.controller_on(fine))
    norms = [hinf_norm(cl.A[k], cl.B[k], cl.C[k], cl.D[k]).value for k in range(cl.grid.size)]
    assert np.all(np.isfinite(norms)) and max(norms) < result.gamma_certified


def test_closed_loop_lyapunov_matrix_rechecked_at_both_rate_vertices(rotation):
    plant, result = rotation
    from lpv.synthesis.of_controller import _certificate_system, closed_loop_certificate

    cl = closed_loop(plant, result.controller)
    P = closed_loop_certificate(*result.bases, result.X, result.Y, result.state_scale)
    system = _certificate_system(cl, result.state_scale)
    N = cl.grid.size
    assert system.rate_signs == (1.0, -1.0)
    for k in range(N):
        assert np.linalg.eigvalsh(P[k])[0] > 0
        for sign in system.rate_signs:
            M = lmi_matrix(system, k, sign, P[k], P[N + k], result.gamma_certified * (1 + 1e-6))
            assert np.linalg.eigvalsh(M)[-1] < 0


def test_infeasible_plant_is_reported_with_the_reason():
    grid = np.array([0.0, 1.0])
    A = [[1.0, 0.0], [0.0, -1.0]]  # the unstable mode is not reached by u
    P = control.ss(
        A,
        [[1.0, 0.0], [0.0, 1.0]],
        [[1.0, 1.0], [0.0, 0.0], [1.0, 1.0]],
        [[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]],
    )
    result = synthesize(GriddedPlant.from_statespace([P, P], grid, 1, 1), rate_bound=0.0)
    assert not result.certified and result.controller is None and result.gamma is None
    assert "not stabilisable" in result.message


def _plant_with(**changes):
    plant, _ = lti_plant()
    return GriddedPlant(plant.system.replace(**changes), 1, 1) if changes else plant


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"n_meas": 3}, "n_meas"),
        ({"n_ctrl": 0}, "n_ctrl"),
        ({"rate_bound": -1.0}, "rate_bound"),
        ({"rate_bound": float("nan")}, "rate_bound"),
        ({"back_off": 2.0}, "back_off"),
        ({"x_bound": 0.0}, "x_bound"),
        ({"solver": "MOSEK"}, "solver"),
        ({"basis_X": constant_basis(5)}, "basis_X"),
        (
            {"basis_X": polynomial_basis(np.linspace(0, 1, 3), "1,s"), "rate_bound": math.inf},
            "basis_X",
        ),
    ],
)
def test_bad_arguments_name_the_field(kwargs, field):
    with pytest.raises(ConfigError) as info:
        synthesize(_plant_with(), **kwargs)
    assert info.value.field == field


def test_nonzero_D22_is_refused():
    plant, _ = lti_plant()
    D = plant.system.D.copy()
    D[:, -1, -1] = 0.1
    with pytest.raises(ConfigError) as info:
        synthesize(GriddedPlant(plant.system.replace(D=D), 1, 1), rate_bound=0.0)
    assert info.value.field == "D22"


def test_a_failed_back_off_gives_the_minimum_gamma_design(monkeypatch):
    # known answer: the design without back-off. The back-off stage is solved (its X, Y left in
    # the variables) and then reported failed; the controller is built from the first stage's
    # X, Y, kept, with no second solve of the first stage
    import lpv.synthesis.output_feedback as of

    plant, _ = lti_plant()
    reference = synthesize(plant, rate_bound=0.0)
    real, calls = of._solve, []

    def back_off_fails(problem, solver):
        calls.append(real(problem, solver))
        return "infeasible" if len(calls) == 2 else calls[-1]

    monkeypatch.setattr(of, "_solve", back_off_fails)
    failed = synthesize(plant, rate_bound=0.0, back_off=0.5)
    assert len(calls) == 3 and calls[1] == "optimal"  # first stage, back-off, controller matrices
    assert any("back-off re-solve failed" in note for note in failed.numerics)
    assert failed.gamma_design == reference.gamma_design == reference.gamma
    for a, b in zip((*failed.X, *failed.Y), (*reference.X, *reference.Y)):
        assert np.array_equal(a, b)
    for name in ("Ah", "Bh", "Ch", "Dh"):
        assert np.array_equal(failed.free[name], reference.free[name])
    assert failed.certified == reference.certified
