"""Rate-bounded induced-L2 analysis (lpv.analysis.rate_bounded): limits, known answers, NumPy re-checks, SCS.

Known answers: the LPVTools worst-case demo (figures in tests/lpv/lpv_examples.py) and a scalar
system whose bound is recomputed by a direct two-variable minimax without any LMI solver.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize

from lpv.gridded import constant_basis, pointwise_basis
from lpv.gridded_build import finer_grid
from lpv.analysis.hinf import hinf_norm
from lpv.analysis.rate_bounded import analyze_rate_bounded, check_on_grid, lmi_matrix
from safeio.errors import ConfigError
from tests.lpv.lpv_examples import (LPVTOOLS_RATE_BOUNDED, LPVTOOLS_RATE_UNBOUNDED, lpvtools_worst_case,
                                    scalar_system)


@pytest.fixture(scope="module")
def demo():
    return lpvtools_worst_case()


@pytest.fixture(scope="module")
def demo_result(demo):
    return analyze_rate_bounded(demo)


def test_reproduces_the_lpvtools_rate_bounded_demo(demo, demo_result):
    constant = analyze_rate_bounded(demo.with_basis(constant_basis(demo.grid.size)))
    assert constant.certified and demo_result.certified
    assert constant.gamma_certified == pytest.approx(LPVTOOLS_RATE_UNBOUNDED, rel=0.01)
    assert demo_result.gamma_certified == pytest.approx(LPVTOOLS_RATE_BOUNDED, rel=0.01)


def test_limits_on_the_same_grid(demo, demo_result):
    frozen = max(hinf_norm(demo.A[k], demo.B[k], demo.C[k], demo.D[k]).value for k in range(demo.grid.size))
    pointwise = analyze_rate_bounded(demo.with_basis(pointwise_basis(demo.grid.size)).with_rate_bound(0.0))
    assert pointwise.gamma_certified == pytest.approx(frozen, rel=1e-5)
    # a constant certificate does not see the rate: the same bound for any nu
    slow, fast = (analyze_rate_bounded(demo.with_basis(constant_basis(demo.grid.size)).with_rate_bound(nu))
                  for nu in (1e-3, 1e3))
    assert slow.gamma_certified == pytest.approx(fast.gamma_certified, rel=1e-5)
    gammas = [analyze_rate_bounded(demo.with_rate_bound(nu)).gamma_certified for nu in (0.0, 0.01, 0.1, 1.0, 10.0)]
    gammas.insert(3, demo_result.gamma_certified)
    assert gammas[0] == pytest.approx(frozen, rel=1e-5)
    assert all(b >= a * (1 - 1e-6) for a, b in zip(gammas, gammas[1:])), gammas
    assert gammas[-1] < slow.gamma_certified * (1 + 1e-6)


def _scalar_minimax(system):
    """min over (X0, X1) of the largest gamma any (point, rate sign) needs; scalar LMIs in closed form.

    With ``X_k = X0 + sigma_k X1`` the scalar bounded-real LMI holds iff ``L = 2 a_k X_k + s nu X1 < 0``
    and ``gamma > (X_k^2 b_k^2 + c_k^2) / -L``.
    """
    a, b, c = system.A[:, 0, 0], system.B[:, 0, 0], system.C[:, 0, 0]
    sigma, nu = system.grid, system.rate_bound

    def worst(x):
        X = x[0] + sigma * x[1]
        out = 0.0
        for s in (1.0, -1.0):
            L = 2 * a * X + s * nu * x[1]
            if np.any(X <= 0) or np.any(L >= 0):
                return 1e9
            out = max(out, float(np.max((X ** 2 * b ** 2 + c ** 2) / -L)))
        return out

    grid = [(x0, x1) for x0 in np.linspace(0.05, 3, 60) for x1 in np.linspace(-2, 2, 81)]
    best = min(grid, key=worst)
    return scipy.optimize.minimize(worst, best, method="Nelder-Mead",
                                   options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 4000}).fun


def test_scalar_example_against_a_direct_minimax():
    for nu in (0.0, 0.5, 2.0):
        system = scalar_system(nu)
        result = analyze_rate_bounded(system)
        assert result.certified
        assert result.gamma_certified == pytest.approx(_scalar_minimax(system), rel=1e-4)


def test_every_certificate_rechecked_with_numpy(demo, demo_result):
    # the returned X_i (original coordinates) make every LMI negative definite just above the
    # certified gamma, and some LMI fails just below it
    X = demo_result.X
    g = demo_result.gamma_certified
    worst_above, worst_below = -np.inf, -np.inf
    for k in range(demo.grid.size):
        f, df = demo.basis.values[k], demo.basis.derivatives[k]
        Xk, dXk = sum(fi * Xi for fi, Xi in zip(f, X)), sum(fi * Xi for fi, Xi in zip(df, X))
        assert np.linalg.eigvalsh(Xk)[0] > 0
        for s in (1.0, -1.0):
            worst_above = max(worst_above, np.linalg.eigvalsh(lmi_matrix(demo, k, s, Xk, dXk, g * (1 + 1e-6)))[-1])
            worst_below = max(worst_below, np.linalg.eigvalsh(lmi_matrix(demo, k, s, Xk, dXk, g * (1 - 1e-3)))[-1])
    assert worst_above < 0 <= worst_below


def test_scs_agrees_on_the_scalar_example():
    system = scalar_system(0.5)
    clarabel, scs = analyze_rate_bounded(system), analyze_rate_bounded(system, solver="SCS")
    assert scs.status == "optimal" and scs.certified
    assert scs.gamma_certified == pytest.approx(clarabel.gamma_certified, rel=1e-3)


def test_fine_grid_check(demo, demo_result):
    # on its own grid the certificate needs exactly its gamma; on the true system 4x finer (basis
    # evaluated by its functions) the grid points keep it and the report says what is needed between
    # (for this demo the 6-point certificate proves no gamma at some sweeps in between)
    same = check_on_grid(demo_result, demo)
    assert same.holds and np.max(same.gamma_required) == pytest.approx(demo_result.gamma_certified, rel=1e-6)
    fine = lpvtools_worst_case(grid=finer_grid(demo.grid, 4))
    check = check_on_grid(demo_result, fine)
    on_grid = np.isin(np.round(fine.grid, 9), np.round(demo.grid, 9))
    assert np.all(check.gamma_required[on_grid] <= demo_result.gamma_certified * (1 + 1e-6))
    coarse = [hinf_norm(demo.A[k], demo.B[k], demo.C[k], demo.D[k]).value for k in range(demo.grid.size)]
    assert np.allclose(check.frozen_hinf[on_grid], coarse, rtol=1e-7)
    # between the points the report is the truth, whatever it is: finite only where X(sigma) > 0 there
    for k in np.flatnonzero(~on_grid):
        Xk = demo_result.certificate(fine.basis.values[k])
        if np.linalg.eigvalsh(Xk)[0] <= 0:
            assert not np.isfinite(check.gamma_required[k])


def test_bad_input():
    system = scalar_system()
    with pytest.raises(ConfigError, match="solver"):
        analyze_rate_bounded(system, solver="MOSEK")
    with pytest.raises(ConfigError, match="basis"):
        analyze_rate_bounded(system.with_basis(type(system.basis)(np.array([[1.0, 0.0], [0.0, 0.0]]),
                                                                   np.zeros((2, 2)))))
    with pytest.raises(ConfigError, match="functions"):
        check_on_grid(analyze_rate_bounded(system), system.with_basis(constant_basis(2)))
