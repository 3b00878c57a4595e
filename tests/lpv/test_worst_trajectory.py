"""Lower bounds from simulated parameter trajectories (lpv.analysis.worst_trajectory)."""

from __future__ import annotations

import numpy as np

from lpv.gridded import GriddedLPV, constant_basis
from lpv.gridded_build import finer_grid
from lpv.analysis.hinf import hinf_norm
from lpv.analysis.rate_bounded import analyze_rate_bounded, check_on_grid
from lpv.analysis.worst_trajectory import trajectory_lower_bound, triangle_wave
from tests.lpv.lpv_examples import lpvtools_worst_case


def test_lti_system_gives_its_hinf_norm_from_below():
    # the same lightly damped system at both grid points: the measured ratio approaches the
    # H-infinity norm (known) from below; the finite window costs a little
    A = np.array([[0.0, 1.0], [-4.0, -0.4]])
    B, C, D = np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]), np.zeros((1, 1))
    system = GriddedLPV(np.array([0.0, 1.0]), np.array([A, A]), np.array([B, B]), np.array([C, C]),
                        np.array([D, D]), constant_basis(2), 1.0)
    norm = hinf_norm(A, B, C, D).value
    bound = trajectory_lower_bound(system, horizon_s=60.0, steps=1200, iterations=30)
    assert 0.97 * norm <= bound.gamma_lower <= norm * (1 + 1e-6)


def test_triangle_wave_respects_the_rate_and_the_range():
    t = np.linspace(0, 20, 2001)
    sigma, rate = triangle_wave(t, 2.0, 7.0, 0.5, 4.0)
    assert sigma.min() >= 2.0 - 1e-12 and sigma.max() <= 7.0 + 1e-12 and np.all(np.abs(rate) == 0.5)
    assert np.max(np.abs(np.diff(sigma) / np.diff(t))) <= 0.5 + 1e-9


def test_demo_lower_bound_lies_between_frozen_and_the_certificate():
    # the worst trajectory found sweeps at the full rate and beats every frozen point; it cannot
    # exceed what the certificate proves along the interpolated system it travels through
    demo = lpvtools_worst_case()
    bound = trajectory_lower_bound(demo, steps=600, iterations=15)
    frozen = max(hinf_norm(demo.A[k], demo.B[k], demo.C[k], demo.D[k]).value for k in range(demo.grid.size))
    assert bound.gamma_lower > frozen and bound.trajectory.startswith("triangle")
    result = analyze_rate_bounded(demo)
    fine = check_on_grid(result, demo.interpolated(finer_grid(demo.grid, 8)))
    assert bound.gamma_lower <= np.max(fine.gamma_required)
