"""The rate-bounded analysis' LMIs compiled once per structure and re-solved with new numbers.

Known answers: the solver's data equal those of the same LMIs written with numbers (built here
the plain way, the symmetric part formed explicitly) for random systems; the scalar system's bound
(recomputed without an LMI solver in test_rate_bounded.py) is the same bits however the compiled
problem was used before; an unstable system has no bound, also after a stable one of its structure.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import lpv.analysis.rate_bounded as rb
from lpv.gridded import GriddedLPV, polynomial_basis
from tests.lpv.lpv_examples import lpvtools_worst_case, scalar_system


def _constant_lmis(system: GriddedLPV, eps: float):
    """The analysis LMIs with the system's numbers as constants (0.5 (M + M^T) formed)."""
    import cvxpy as cp

    N, n, q, p = system.dims
    X = [cp.Variable((n, n), symmetric=True) for _ in range(system.basis.size)]
    gamma = cp.Variable(nonneg=True)
    cons = []
    for k in range(N):
        f, df = system.basis.values[k], system.basis.derivatives[k]
        Xk = sum(float(fi) * Xi for fi, Xi in zip(f, X) if fi != 0.0)
        dXk = sum(float(fi) * Xi for fi, Xi in zip(df, X) if fi != 0.0)
        cons.append(Xk >> eps * np.eye(n))
        B, C, D = system.B[k], system.C[k], system.D[k]
        for sign in system.rate_signs:
            A = system.vertex_A(k, sign)
            top = A.T @ Xk + Xk @ A
            if sign != 0.0 and not isinstance(dXk, int):
                top = top + sign * system.rate_bound * dXk
            M = cp.bmat([[top, Xk @ B, C.T], [B.T @ Xk, -gamma * np.eye(q), D.T],
                         [C, D, -gamma * np.eye(p)]])
            cons.append(0.5 * (M + M.T) << -eps * np.eye(n + q + p))
    return cp.Problem(cp.Minimize(gamma), cons)


def _solver_data(problem, drop_zeros: bool):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        data, _, _ = problem.get_problem_data("CLARABEL")
    A = data["A"].copy()
    if drop_zeros:
        A.eliminate_zeros()
    return A.tocsc(), data["b"], data["c"]


def _random_system(seed: int, rate_bound: float) -> GriddedLPV:
    rng = np.random.default_rng(seed)
    N, n, q, p = 4, 3, 2, 2
    grid = np.linspace(0.0, 1.0, N)
    A = rng.normal(size=(N, n, n)) - 4.0 * np.eye(n)
    A[:, 0, 2] = 0.0  # structural zeros, as the vehicle's matrices have
    B, C = rng.normal(size=(N, n, q)), rng.normal(size=(N, p, n))
    D = rng.normal(size=(N, p, q)) * 0.1
    return GriddedLPV(grid, A, B, C, D, polynomial_basis(grid, "1,s"), rate_bound, label="random")


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**31 - 1), st.sampled_from([0.0, 0.3, 2.0]))
def test_the_solver_gets_the_lmis_written_with_numbers(seed, nu):
    system = _random_system(seed, nu)
    structure = rb._structure(system, 1e-8, "CLARABEL")
    with rb.COMPILED.borrowed(structure, lambda: rb._AnalysisLmis(structure)) as lmis:
        lmis.set_data(system, system.rate_bound)
        A1, b1, c1 = _solver_data(lmis.problem, drop_zeros=True)
    A0, b0, c0 = _solver_data(_constant_lmis(system, 1e-8), drop_zeros=False)
    # the same stored pattern, the same right-hand side and cost; coefficients to round-off (the
    # sums of one variable's terms may be taken in another order)
    assert A1.shape == A0.shape and np.array_equal(A1.indptr, A0.indptr)
    assert np.array_equal(A1.indices, A0.indices)
    assert np.max(np.abs(A1.data - A0.data)) <= 1e-14 * np.max(np.abs(A0.data))
    assert np.array_equal(b1, b0) and np.array_equal(c1, c0)


def _bits(result):
    return (result.status, result.gamma, result.gamma_certified, [x.tobytes() for x in result.X])


def test_the_same_bits_first_after_another_and_on_a_private_entry():
    system = scalar_system(0.5)
    other = system.replace(A=system.A * 1.7, B=system.B * 0.6).with_rate_bound(2.0)
    structure = rb._structure(system, 1e-8, "CLARABEL")
    assert rb._structure(other, 1e-8, "CLARABEL") == structure
    rb.COMPILED.clear()
    first = rb.analyze_rate_bounded(system)
    assert first.certified and structure in rb.COMPILED
    misses = rb.COMPILED.misses
    rb.analyze_rate_bounded(other)
    after_another = rb.analyze_rate_bounded(system)
    assert rb.COMPILED.misses == misses  # both re-used the compiled problem
    with rb.COMPILED.borrowed(structure, lambda: None):  # the kept entry is lent out
        private = rb.analyze_rate_bounded(system)
    assert rb.COMPILED.misses == misses + 1
    assert _bits(after_another) == _bits(first) == _bits(private)


def test_the_demo_is_the_same_bits_after_another_system_of_its_structure():
    demo = lpvtools_worst_case()
    rb.COMPILED.clear()
    first = rb.analyze_rate_bounded(demo)
    rb.analyze_rate_bounded(lpvtools_worst_case(rate_bound=3.0 * demo.rate_bound, delta=0.2))
    assert _bits(rb.analyze_rate_bounded(demo)) == _bits(first)


def test_an_unstable_system_after_a_stable_one_has_no_bound():
    # x' = a x + b d with a > 0 at a grid point: no X > 0 makes 2 a X < 0 there
    stable = scalar_system(0.5)
    unstable = stable.replace(A=np.abs(stable.A))
    rb.COMPILED.clear()
    alone = rb.analyze_rate_bounded(unstable)
    assert rb.analyze_rate_bounded(stable).certified
    result = rb.analyze_rate_bounded(unstable)
    assert result.status not in ("optimal", "optimal_inaccurate") and not result.certified
    assert result.gamma is None and result.X == () and result.status == alone.status
