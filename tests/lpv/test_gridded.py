"""Gridded LPV systems (lpv.gridded) and the vehicle's closed loops on a grid (lpv.gridded_build)."""

from __future__ import annotations

import control
import numpy as np
import pytest

from lpv.gridded import Basis, GriddedLPV, load_npz, polynomial_basis
from lpv.gridded_build import finer_grid, rate_jacobian, schedule_system
from lpv.linearize import trim
from nonlinear.plant import inertia, inertia_derivative
from nonlinear.vehicle import DEG
from safeio.errors import ConfigError
from tests.lpv.lpv_examples import lpvtools_worst_case


def test_polynomial_basis_derivatives_match_finite_differences():
    grid = np.linspace(5.0, 25.0, 9)
    basis = polynomial_basis(grid, "1,s,s2,s3")
    h = 1e-5
    up, down = basis.at(grid + h), basis.at(grid - h)
    assert basis.names == ("1", "s", "s2", "s3")
    assert np.allclose((up.values - down.values) / (2 * h), basis.derivatives, rtol=1e-7, atol=1e-9)
    with pytest.raises(ConfigError, match="terms"):
        polynomial_basis(grid, "1,x")
    with pytest.raises(ConfigError, match="at least one"):
        polynomial_basis(grid, " ")


def test_from_statespace_and_file_round_trip(tmp_path):
    demo = lpvtools_worst_case()
    systems = [control.ss(demo.A[k], demo.B[k], demo.C[k], demo.D[k]) for k in range(demo.grid.size)]
    again = GriddedLPV.from_statespace(systems, demo.grid, demo.basis, rate_bound=0.1)
    for name in "ABCD":
        assert np.array_equal(getattr(again, name), getattr(demo, name))
    with pytest.raises(ConfigError, match="continuous-time"):
        GriddedLPV.from_statespace([control.ss(demo.A[0], demo.B[0], demo.C[0], demo.D[0], 0.1)] * 6, demo.grid,
                                   demo.basis)
    demo = demo.replace(A_rate=0.01 * demo.A)
    demo.save_npz(tmp_path / "demo.npz")
    loaded = load_npz(tmp_path / "demo.npz")
    assert loaded.rate_bound == demo.rate_bound and loaded.basis.names == demo.basis.names
    assert np.array_equal(loaded.A_rate, demo.A_rate)
    assert np.array_equal(loaded.basis.derivatives, demo.basis.derivatives)
    # interpolation keeps the grid points and is linear in between
    mid = demo.interpolated([2.0, 2.5, 7.0])
    assert np.array_equal(mid.A[0], demo.A[0]) and np.allclose(mid.A[1], 0.5 * (demo.A[0] + demo.A[1]))


def test_inconsistent_shapes_are_rejected():
    demo = lpvtools_worst_case()
    with pytest.raises(ConfigError, match="B: must have shape"):
        demo.replace(B=demo.B[:, :2])
    with pytest.raises(ConfigError, match="strictly increasing"):
        demo.replace(grid=demo.grid[::-1])
    with pytest.raises(ConfigError, match="basis_derivative"):
        Basis(np.ones((6, 2)), np.ones((6, 3)))
    with pytest.raises(ConfigError, match="at least one function"):
        Basis(np.ones((6, 0)), np.ones((6, 0)))
    with pytest.raises(ConfigError, match="rate_bound"):
        demo.with_rate_bound(-1.0)
    with pytest.raises(ConfigError, match="finite"):
        demo.replace(A=demo.A * np.nan)


def test_rate_jacobian_is_the_inertia_term(vehicle):
    # d(omega')/d(omega) gains -J^-1 dJ/dsigma sigma_dot about omega* = 0 (the Jdot omega term):
    # known from the analytic inertia derivative
    tr = trim(vehicle, 15)
    A1, nonaffinity = rate_jacobian(vehicle, tr)
    J, dJ = inertia(15 * DEG, vehicle.pack()), inertia_derivative(15 * DEG, vehicle.pack())
    assert np.allclose(A1[3:, 3:], -np.linalg.solve(J, dJ), rtol=1e-6, atol=1e-12)
    assert np.max(np.abs(A1[:3])) == 0.0 and nonaffinity < 1e-6


def test_schedule_system_of_the_regional_design(vehicle, ref9_design):
    grid = np.array([10.0, 15.0, 20.0])
    system = schedule_system(vehicle, ref9_design.schedule_table(), grid, weights=ref9_design.spec.weights,
                             rate_bound_deg_s=5.0)
    assert system.dims == (3, 9, 3, 6) and system.parameter_unit == "deg"
    assert any("Jdot" in n for n in system.notes) and any("K_us" in n for n in system.notes)
    assert all(np.max(np.linalg.eigvals(A).real) < -0.5 for A in system.A)   # the design's decay 0.5
    full = schedule_system(vehicle, ref9_design.schedule_table(), grid, weights=ref9_design.spec.weights,
                           actuators=True, rate_terms=False)
    assert full.dims == (3, 15, 3, 6) and full.A_rate is None
    assert any("left out of A" in n for n in full.notes)
    assert np.array_equal(finer_grid(grid, 4), np.linspace(10, 20, 9))
