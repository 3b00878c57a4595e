"""Rate-bounded state-feedback synthesis (lpv.synthesis.pdlf_synthesis, lpv.synthesis.pdlf_design).

Known answers: with one free matrix per point and nu = 0 the synthesis is the frozen-point H-infinity
state-feedback problem, whose optimal level the Riccati bisection of lpv.analysis.hinf gives without any LMI;
with constant X and Y it is the one-group common-X synthesis of lpv.synthesis.lmi.
"""

from __future__ import annotations

import numpy as np
import pytest

from lpv.gridded import Basis, constant_basis, pointwise_basis
from lpv.gridded_build import finer_grid
from lpv.analysis.hinf import state_feedback_level
from lpv.synthesis.lmi import LinearPlant, LmiSpec, synthesize
from lpv.synthesis.pdlf_design import PdlfSpec, design_pdlf
from lpv.synthesis.pdlf_synthesis import GriddedPlant, PdlfOptions, synthesize_pdlf
from lpv.controllers.schedule import scheduled_gain
from lpv.analysis.worst_trajectory import trajectory_lower_bound
from nonlinear.vehicle import DEG
from safeio.errors import ConfigError


def _toy(basis=None, rate_bound=0.0):
    grid = np.array([0.0, 0.5, 1.0])
    A = np.array([[[0.0, 1.0], [a, -1.0]] for a in (-1.0, 0.0, 1.0)])
    B = np.tile(np.array([[0.0], [1.0]]), (3, 1, 1))
    Bw = np.tile(np.array([[1.0], [0.5]]), (3, 1, 1))
    C = np.tile(np.array([[1.0, 0.0], [0.0, 0.0]]), (3, 1, 1))
    D = np.tile(np.array([[0.0], [1.0]]), (3, 1, 1))
    basis = Basis(np.stack([np.ones(3), grid], 1), np.stack([np.zeros(3), np.ones(3)], 1)) if basis is None else basis
    return GriddedPlant(grid, A, B, Bw, C, D, basis, rate_bound)


OPTS = PdlfOptions(epsilon=1e-8)


def test_pointwise_basis_at_zero_rate_gives_the_worst_frozen_level():
    plant = _toy(pointwise_basis(3))
    result = synthesize_pdlf(plant, OPTS)
    frozen = max(state_feedback_level(plant.A[k], plant.B[k], plant.Bw[k], plant.C[k], plant.D[k]) for k in range(3))
    assert result.certified and result.gamma == pytest.approx(frozen, rel=1e-4)


def test_constant_basis_is_the_common_x_synthesis():
    plant = _toy(constant_basis(3))
    result = synthesize_pdlf(plant, OPTS)
    group = [LinearPlant(plant.A[k], plant.B[k], plant.Bw[k], plant.C[k], plant.D[k]) for k in range(3)]
    common = synthesize([group], LmiSpec(decay=0.0, gamma=None, epsilon=1e-8))[0]
    assert result.certified and common.certified
    assert result.gamma == pytest.approx(common.gamma, rel=1e-3)
    assert np.allclose(result.K[0], result.K[2])                   # one gain: X and Y constant


def test_gamma_non_decreasing_in_the_rate_bound():
    gammas = [synthesize_pdlf(_toy(rate_bound=nu), OPTS).gamma for nu in (0.0, 0.3, 1.0, 3.0, 30.0)]
    assert all(b >= a * (1 - 1e-6) for a, b in zip(gammas, gammas[1:])), gammas
    assert gammas[-1] > gammas[0] * 1.001       # the rate bound matters here
    constant = synthesize_pdlf(_toy(constant_basis(3)), OPTS).gamma
    assert gammas[-1] <= constant * (1 + 1e-6)


def test_bad_input():
    with pytest.raises(ConfigError, match="basis_derivative"):
        Basis(np.ones((3, 2)), np.ones((3, 1)))
    with pytest.raises(ConfigError, match="rate_bound"):
        _toy(rate_bound=-1.0)
    with pytest.raises(ConfigError, match="basis"):
        PdlfSpec(basis="")
    with pytest.raises(ConfigError, match="pdlf.rate_bound_deg_s"):
        PdlfSpec(rate_bound_deg_s=-0.1)


@pytest.fixture(scope="module")
def vehicle_design(vehicle):
    return design_pdlf(vehicle, PdlfSpec(rate_bound_deg_s=10.0))


def test_vehicle_design_is_certified_and_self_contained(vehicle_design):
    d = vehicle_design
    assert d.certified and d.result.status == "optimal"
    assert np.min(d.result.decay) >= 0.5 and np.max(d.result.hinf) <= 3.5
    report = d.as_dict()
    assert len(report["synthesis"]["X"]) == 3 and len(report["synthesis"]["Y"]) == 3
    for point in report["grid_points"]:
        A, B, K = (np.array(point[k]) for k in ("A", "B", "K"))
        assert -np.max(np.linalg.eigvals(A + B @ K).real) >= 0.5
    # the packed schedule flies K(sigma) = Y X^-1 between the samples
    table = d.schedule_table()
    for s in (6.3, 12.5, 17.1, 24.4):
        K = d.gain_at(s)[0]
        assert np.max(np.abs(scheduled_gain(s * DEG, table) - K)) <= 1e-4 * np.max(np.abs(K))


def test_certified_bound_holds_on_simulated_lpv_runs(vehicle, vehicle_design):
    # closed loop re-linearised on a 4x finer grid, sweeps at the full 10 deg/s rate bound:
    # every measured ||z|| / ||d|| stays below the certified gamma
    fine = vehicle_design.closed_loop(finer_grid(vehicle_design.plant.grid, 4), vehicle)
    runs = trajectory_lower_bound(fine, steps=400, iterations=10)
    assert len(runs.candidates) == 5
    assert all(ratio <= vehicle_design.result.gamma for _, ratio in runs.candidates)


@pytest.mark.slow
def test_pdlf_controller_flies_the_paper_scenario(vehicle, controllers):
    # the smooth rate-bounded gain through the compiled schedule law: it tracks the paper scenario
    # as the regional design does (late errors within 25 % of lpv_ref9's, axis by axis)
    from lpv.controllers.pdlf import Pdlf
    from nonlinear.scenario import paper
    from nonlinear.simulator import simulate

    scenario = paper()
    late = {}
    for name, controller in (("pdlf", Pdlf(vehicle)), ("lpv_ref9", controllers["lpv_ref9"])):
        run = simulate(scenario, controller)
        window = run.t > run.t[-1] - 2.0
        late[name] = np.array([np.max(np.abs(run[e][window])) for e in ("e_gamma", "e_phi", "e_psi")])
    assert np.all(np.isfinite(late["pdlf"])) and np.all(late["pdlf"] <= 1.25 * late["lpv_ref9"])


def test_infeasible_specifications_name_their_constraint_family():
    # a decay beyond the pole disk's radius cannot be met; a gain bound too small to stabilise neither
    result = synthesize_pdlf(_toy(), PdlfOptions(decay=5.0, pole_disk=2.0, epsilon=1e-8))
    assert not result.certified and result.status.startswith("infeasible") and result.family == "pole_disk"
    result = synthesize_pdlf(_toy(), PdlfOptions(decay=2.0, gain_bound=0.1, epsilon=1e-8))
    assert result.status.startswith("infeasible") and result.family == "gain_bound"
    assert "gain_bound" in result.message and result.as_dict()["family"] == "gain_bound"


def test_gain_bound_holds_at_every_point():
    free = synthesize_pdlf(_toy(), PdlfOptions(epsilon=1e-8))
    bounded = synthesize_pdlf(_toy(), PdlfOptions(gain_bound=2.0, epsilon=1e-8))
    assert bounded.certified and max(np.linalg.norm(K, 2) for K in bounded.K) <= 2.0 * (1 + 1e-6)
    assert max(np.linalg.norm(K, 2) for K in free.K) > 2.0 and bounded.gamma >= free.gamma


def test_the_attitude_error_weight_reaches_the_pdlf_design(vehicle):
    # W_e is the first block of the performance output z = [W_e e1; W_u (u - u_trim)]: the design
    # flown with W_e = 1e4 has the default design's (2000) e1 rows of C times 5, and a stronger gain
    # on e1 (the weight is what the tuning family moves)
    from lpv.controllers.pdlf import Pdlf

    weighted = Pdlf(vehicle, n_points=2, W_e=1.0e4)
    default = Pdlf(vehicle, n_points=2)
    assert weighted.spec.weights.W_e == (1.0e4,) * 3 and default.spec.weights.W_e == (2000.0,) * 3
    assert weighted.options()["weights"]["W_e"] == [1.0e4] * 3
    C_w, C_d = weighted.design.plant.C, default.design.plant.C
    assert np.allclose(C_w[:, :3, :], 5.0 * C_d[:, :3, :])
    assert np.allclose(C_w[:, 3:, :], C_d[:, 3:, :])
    gain_w, gain_d = weighted.design.gain_at([15.0])[0], default.design.gain_at([15.0])[0]
    assert np.linalg.norm(gain_w[:, :3]) > np.linalg.norm(gain_d[:, :3])


@pytest.mark.parametrize("value, message", [(0.0, "(0, 1e+07]"), (-5.0, "(0, 1e+07]"),
                                            (2.0e7, "(0, 1e+07]"), ((1.0, 2.0), "3 numbers"),
                                            ("heavy", "3 numbers")])
def test_bad_attitude_error_weights_name_the_field_and_its_range(vehicle, value, message):
    from hmv.registry import make_controller, parameter_table

    with pytest.raises(ConfigError, match=r"pdlf\.W_e") as err:
        make_controller("pdlf", vehicle, W_e=value)
    assert message in str(err.value)
    row = parameter_table("pdlf")["W_e"]
    assert (row.lower, row.upper, row.unit) == (0.0, 1.0e7, "N m/rad")
