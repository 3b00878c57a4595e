"""Rate-bounded induced-L2 analysis of a gridded LPV system by a parameter-dependent Lyapunov LMI.

For :class:`lpv.gridded.GriddedLPV` find ``X_i = X_i^T`` and the least ``gamma`` with, at every
grid point ``sigma_k`` and both rate vertices ``s = +-1``::

    X_k = sum_i f_i(sigma_k) X_i >= eps I,     dX_k = sum_i f_i'(sigma_k) X_i,
    A_ks = A(sigma_k, s nu)

    [[A_ks^T X_k + X_k A_ks + s nu dX_k,  X_k B_k,   C_k^T ],
     [B_k^T X_k,                        -gamma I,   D_k^T ],      <= -eps I.
     [C_k,                               D_k,      -gamma I]]

With ``V = x^T X(sigma) x`` this gives ``dV/dt <= gamma |d|^2 - |z|^2 / gamma`` for every
trajectory through the grid points with ``|sigma_dot| <= nu`` (the inequality is affine in
``sigma_dot``, so the two vertices cover the interval), hence ``||z||_2 <= gamma ||d||_2`` from
rest. As with every gridded analysis, the LMIs hold at the grid points only; the check on a
finer grid (:func:`check_on_grid`) tests the certificate in between.

Limits: a constant basis gives the quadratic bound, rate-unbounded when ``A`` does not depend on
the rate (with ``A_rate`` it still sees ``A(sigma, +-nu)``); ``nu = 0`` with
:func:`lpv.gridded.pointwise_basis` decouples into one bounded-real lemma per point, whose optimum
is the worst frozen-point H-infinity norm.

Certificate re-check. The returned ``X_i`` are re-checked with NumPy, independently of cvxpy:
every ``X_k`` positive definite, and ``gamma_certified``, the least ``gamma`` (bisection,
relative accuracy 1e-9) for which every recomputed LMI matrix is negative definite with these
``X_i``. Only a cvxpy status ``optimal`` with a finite ``gamma_certified`` within 1e-3 of the
solver's ``gamma`` certifies.

Compiled once. The LMIs are a cvxpy problem with the scaled system's numbers as parameters, one
per structure (grid points, states, inputs, outputs, basis functions, rate vertices, epsilon,
solver), compiled at its first analysis in a process and kept (``COMPILED``, at most 6); every
later analysis of that structure only maps its numbers to the solver's data. The solver gets the
constraint matrix of the same LMIs written with numbers (its stored zeros dropped), so an analysis
gives the same bits whether it is a process's first, follows another of its structure, or runs on a
private copy while the kept one is in use.

Scaling. The LMIs are solved for the state ``x = T x~`` (``T`` diagonal, the diagonal Gramian
balancing of :func:`state_scaling`, or given); ``d``, ``z`` and so ``gamma`` are not scaled; ``X_i``
are returned in the original coordinates (``X = T^-T X~ T^-1``).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

from lpv.gridded import GriddedLPV
from lpv.synthesis.lmi_problem import solver_options
from lpv.synthesis.problem_store import ProblemStore
from safeio.bisection import bisection_steps
from safeio.errors import ConfigError

__all__ = [
    "SOLVERS",
    "FineGridCheck",
    "RateBoundedResult",
    "analyze_rate_bounded",
    "check_on_grid",
    "lmi_matrix",
    "required_gamma",
    "state_scaling",
]

SOLVERS = ("CLARABEL", "SCS")
#: Relative agreement required between the solver's gamma and the NumPy-certified one.
CERTIFY_RTOL = 1e-3


@dataclass(frozen=True)
class RateBoundedResult:
    """Outcome of one rate-bounded analysis.

    Attributes
    ----------
    status : str
        cvxpy status (``optimal``, ``infeasible``, ...) or ``solver_error``.
    certified : bool
        ``optimal`` and the NumPy re-check gives a ``gamma_certified`` within 1e-3 of ``gamma``.
    gamma : float or None
        The solver's optimum.
    gamma_certified : float or None
        Least gamma the returned ``X_i`` prove, recomputed with NumPy (``inf``: they prove none).
    X : tuple of ndarray
        ``X_i`` in the system's state coordinates.
    min_eig_X : float or None
        Smallest eigenvalue of ``X(sigma_k)`` over the grid (scaled coordinates).
    residual : float or None
        Largest eigenvalue of every LMI at the solver's gamma (NumPy; <= 0 up to solver tolerance).
    rate_bound : float
    basis : tuple of str
    solver : str
    compile_time_s, solve_time_s, build_time_s : float
        cvxpy compilation (a structure's first analysis in the process compiles, later ones map
        the new numbers), the solver's own time, and building the cvxpy expressions (at a
        structure's first analysis) and setting the parameters [s].
    message : str
    state_scale : ndarray or None
        The diagonal state scaling the LMIs were solved in.
    """

    status: str
    certified: bool
    gamma: float | None
    gamma_certified: float | None
    X: tuple
    min_eig_X: float | None
    residual: float | None
    rate_bound: float
    basis: tuple[str, ...]
    solver: str
    compile_time_s: float
    solve_time_s: float
    build_time_s: float
    message: str
    state_scale: np.ndarray | None = None

    def certificate(self, basis_values) -> np.ndarray:
        """``X(sigma) = sum_i f_i(sigma) X_i`` for one row of basis values."""
        return sum(float(f) * Xi for f, Xi in zip(np.ravel(basis_values), self.X))

    def as_dict(self, *, include_X: bool = True) -> dict:
        finite = self.gamma_certified is not None and np.isfinite(self.gamma_certified)
        out = {
            "status": self.status,
            "certified": self.certified,
            "gamma": self.gamma,
            "gamma_certified": self.gamma_certified if finite else None,
            "min_eig_X_scaled": self.min_eig_X,
            "residual": self.residual,
            "rate_bound": self.rate_bound,
            "basis": list(self.basis),
            "solver": self.solver,
            "compile_time_s": self.compile_time_s,
            "solve_time_s": self.solve_time_s,
            "build_time_s": self.build_time_s,
            "message": self.message,
        }
        if include_X:
            out["X"] = [Xi.tolist() for Xi in self.X]
        return out


def state_scaling(system: GriddedLPV) -> np.ndarray:
    """Diagonal state scaling ``T``: the diagonal balancing of a frozen point.

    ``T_i = (W_c,ii / W_o,ii)^(1/4)``.

    ``W_c`` and ``W_o`` are the controllability and observability Gramians of ``(A, B, C)`` at the
    middle grid point (or the nearest stable one), so every scaled state is about as reachable from
    ``d`` as it is visible in ``z``. Without a stable point, the balancing of the stacked ``|A|``.

    Parameters
    ----------
    system : GriddedLPV
        The system.

    Returns
    -------
    numpy.ndarray
        The diagonal of ``T``, one entry per state.
    """
    import scipy.linalg

    N, n, _, _ = system.dims
    for k in sorted(range(N), key=lambda j: abs(j - N // 2)):
        A, B, C = system.A[k], system.B[k], system.C[k]
        if np.max(np.linalg.eigvals(A).real) >= 0:
            continue
        wc = np.diag(scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T))
        wo = np.diag(scipy.linalg.solve_continuous_lyapunov(A.T, -C.T @ C))
        floor_c, floor_o = 1e-12 * max(np.max(wc), 1e-300), 1e-12 * max(np.max(wo), 1e-300)
        T = (np.maximum(wc, floor_c) / np.maximum(wo, floor_o)) ** 0.25
        if np.all(np.isfinite(T)) and np.all(T > 0):
            return T
    S = np.sum(np.abs(system.A), axis=0) + np.diag(np.full(n, 1e-300))
    _, (scale, _) = scipy.linalg.matrix_balance(S, permute=False, separate=True)
    return np.asarray(scale, dtype=float)


def _scaled(system: GriddedLPV, T: np.ndarray) -> GriddedLPV:
    Ti = 1.0 / T
    A = system.A * Ti[None, :, None] * T[None, None, :]
    A_rate = None if system.A_rate is None else system.A_rate * Ti[None, :, None] * T[None, None, :]
    return system.replace(
        A=A, B=system.B * Ti[None, :, None], C=system.C * T[None, None, :], A_rate=A_rate
    )


def lmi_matrix(
    system: GriddedLPV, k: int, sign: float, Xk: np.ndarray, dXk: np.ndarray, gamma: float
) -> np.ndarray:
    """The bounded-real matrix at grid point ``k`` and rate vertex ``sign`` (NumPy).

    Parameters
    ----------
    system : GriddedLPV
        The system.
    k : int
        Grid point index.
    sign : float
        Rate vertex, +1 or -1 (``sigma_dot = sign nu``).
    Xk : ndarray
        ``X(sigma_k)``.
    dXk : ndarray
        ``dX/dsigma`` at ``sigma_k``.
    gamma : float
        The level [-].

    Returns
    -------
    numpy.ndarray
        The symmetric bounded-real matrix; negative definite when the LMI holds.
    """
    A = system.vertex_A(k, sign)
    B, C, D = system.B[k], system.C[k], system.D[k]
    q, p = B.shape[1], C.shape[0]
    top = A.T @ Xk + Xk @ A + sign * system.rate_bound * dXk
    M = np.block(
        [[top, Xk @ B, C.T], [B.T @ Xk, -gamma * np.eye(q), D.T], [C, D, -gamma * np.eye(p)]]
    )
    return 0.5 * (M + M.T)


def _point_certificates(system, X_list, k):
    f, df = system.basis.values[k], system.basis.derivatives[k]
    Xk = sum(fi * Xi for fi, Xi in zip(f, X_list))
    dXk = sum(fi * Xi for fi, Xi in zip(df, X_list))
    return 0.5 * (Xk + Xk.T), 0.5 * (dXk + dXk.T)


def required_gamma(
    system: GriddedLPV, X_list, *, start: float | None = None, rtol: float = 1e-9
) -> tuple[float, np.ndarray]:
    """Least ``gamma`` with every LMI matrix negative definite for the given ``X_i``.

    Found by bisection in NumPy.

    Parameters
    ----------
    system : GriddedLPV
        The system.
    X_list : sequence of ndarray
        The ``X_i`` of the certificate.
    start : float, optional
        First upper bracket of the bisection.
    rtol : float, optional
        Relative tolerance of the bisection.

    Returns
    -------
    gamma : float
        ``inf`` where some ``X(sigma_k)`` is not positive definite, or the ``(1,1)`` block
        (the Lyapunov inequality alone) is not negative definite: then no gamma works.
    per_point : ndarray, shape (N,)
        The least gamma of each grid point (both rate vertices).
    """
    N = system.grid.size
    per_point = np.empty(N)
    for k in range(N):
        Xk, dXk = _point_certificates(system, X_list, k)
        if np.linalg.eigvalsh(Xk)[0] <= 0.0:
            per_point[k] = np.inf
            continue
        worst = 0.0
        for sign in system.rate_signs:

            def feasible(g, k=k, sign=sign, Xk=Xk, dXk=dXk):
                return np.linalg.eigvalsh(lmi_matrix(system, k, sign, Xk, dXk, g))[-1] < 0.0

            A = system.vertex_A(k, sign)
            top = A.T @ Xk + Xk @ A + sign * system.rate_bound * dXk
            if np.linalg.eigvalsh(0.5 * (top + top.T))[-1] >= 0.0:
                worst = np.inf
                break
            hi = max(start or 1.0, 1e-12)
            while not feasible(hi):
                hi *= 2.0
                if hi > 1e15:
                    hi = np.inf
                    break
            if not np.isfinite(hi):
                worst = np.inf
                break
            lo = hi / 2.0
            while lo > 1e-15 and feasible(lo):
                hi, lo = lo, lo / 2.0
            for _ in range(bisection_steps("rtol", lo, hi, rtol * lo)):  # rtol hi >= rtol lo
                if hi - lo <= rtol * hi:
                    break
                mid = 0.5 * (lo + hi)
                if feasible(mid):
                    hi = mid
                else:
                    lo = mid
            worst = max(worst, hi)
        per_point[k] = worst
    return float(np.max(per_point)), per_point


#: The analysis problems compiled in this process, one per structure (grid points, states,
#: inputs, outputs, basis functions, rate vertices, epsilon, solver)
COMPILED = ProblemStore(capacity=6)


class _AnalysisLmis:
    """The analysis LMIs of one structure, the scaled system's numbers as cvxpy parameters.

    ``structure`` is ``(N, n, q, p, basis functions, rate signs, epsilon, solver)``. The problem
    is DPP: cvxpy compiles it at its first solve and maps new parameter values straight to the
    solver's data at every later one. At point ``k`` and vertex ``s`` the parameters are
    ``f_i(sigma_k) A_ks``, ``f_i(sigma_k) B_k``, ``s nu f_i'(sigma_k)``, ``C_k`` and ``D_k``, so
    every product in the LMIs is that of one parameter with one variable, as in the same LMIs
    written with numbers (:func:`analyze_rate_bounded`'s module notes).
    """

    def __init__(self, structure):
        import cvxpy as cp  # here: building systems and reading results need no cvxpy

        N, n, q, p, n_basis, signs, eps, solver = structure
        self.signs, self.solver = signs, solver
        self.X = [cp.Variable((n, n), symmetric=True, name=f"X{i}") for i in range(n_basis)]
        self.gamma = cp.Variable(nonneg=True, name="gamma")
        self.f = cp.Parameter((N, n_basis), name="f")
        self.fA = [[[cp.Parameter((n, n)) for _ in self.X] for _ in signs] for _ in range(N)]
        self.fB = [[cp.Parameter((n, q)) for _ in self.X] for _ in range(N)]
        self.rate = cp.Parameter((N * len(signs), n_basis), name="rate")
        self.C = [cp.Parameter((p, n)) for _ in range(N)]
        self.D = [cp.Parameter((p, q)) for _ in range(N)]
        cons = []
        for k in range(N):
            Xk = sum(self.f[k, i] * Xi for i, Xi in enumerate(self.X))
            cons.append(Xk >> eps * np.eye(n))
            XB = sum(Xi @ self.fB[k][i] for i, Xi in enumerate(self.X))
            C, D = self.C[k], self.D[k]
            for j in range(len(signs)):
                row = k * len(signs) + j
                top = sum(
                    self.fA[k][j][i].T @ Xi + Xi @ self.fA[k][j][i] + self.rate[row, i] * Xi
                    for i, Xi in enumerate(self.X)
                )
                # M is symmetric term by term (the X_i are symmetric variables) and cvxpy reads
                # its upper triangle, so no 0.5 (M + M^T) is formed: fewer nodes to compile
                M = cp.bmat(
                    [
                        [top, XB, C.T],
                        [XB.T, -self.gamma * np.eye(q), D.T],
                        [C, D, -self.gamma * np.eye(p)],
                    ]
                )
                cons.append(M << -eps * np.eye(n + q + p))
        self.problem = cp.Problem(cp.Minimize(self.gamma), cons)

    def set_data(self, scaled: GriddedLPV, rate_bound: float) -> None:
        """The parameters of the scaled system ``scaled`` with rate bound ``rate_bound``."""
        values, slopes = scaled.basis.values, scaled.basis.derivatives
        self.f.value = np.asarray(values, dtype=float)
        rate = np.zeros(self.rate.shape)
        for k in range(values.shape[0]):
            for i, fi in enumerate(values[k]):
                self.fB[k][i].value = float(fi) * scaled.B[k]
            for j, sign in enumerate(self.signs):
                A = scaled.vertex_A(k, sign)
                for i, fi in enumerate(values[k]):
                    self.fA[k][j][i].value = float(fi) * A
                if sign != 0.0:
                    rate[k * len(self.signs) + j] = [
                        sign * rate_bound * float(d) for d in slopes[k]
                    ]
            self.C[k].value, self.D[k].value = scaled.C[k], scaled.D[k]
        self.rate.value = rate

    def solve(self) -> tuple[str, float, float, str | None]:
        """Solve with the parameters set: status, compilation and solver time [s], failure.

        The constraint matrix's stored zeros are dropped (a parametrised problem stores every
        entry a parameter can reach, and the solver's factorisation and chordal decomposition
        follow the stored pattern), so the solver sees the pattern of the numbers themselves; no
        solve starts from an earlier one (no warm start), and the variables hold no earlier values.
        """
        import cvxpy as cp

        for variable in (*self.X, self.gamma):
            variable.value = None
        options = solver_options(self.solver)
        start = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                data, chain, inverse = self.problem.get_problem_data(
                    self.solver, solver_opts=options
                )
                matrix = data["A"].copy()
                matrix.eliminate_zeros()
                data["A"] = matrix
                compile_time = time.perf_counter() - start
                solution = chain.solve_via_data(
                    self.problem, data, warm_start=False, verbose=False, solver_opts=options
                )
                self.problem.unpack_results(solution, chain, inverse)
        except cp.error.SolverError as exc:
            return "solver_error", 0.0, 0.0, str(exc)
        stats = self.problem.solver_stats
        solve_time = float(stats.solve_time or 0.0) if stats is not None else 0.0
        return str(self.problem.status), compile_time, solve_time, None


def _structure(system: GriddedLPV, epsilon: float, solver: str) -> tuple:
    """What fixes the compiled problem of ``system``'s analysis (its key in ``COMPILED``)."""
    N, n, q, p = system.dims
    return (N, n, q, p, system.basis.size, tuple(system.rate_signs), epsilon, solver)


def analyze_rate_bounded(
    system: GriddedLPV, *, solver: str = "CLARABEL", epsilon: float = 1e-8, state_scale=None
) -> RateBoundedResult:
    """Least induced-L2 bound ``gamma`` from d to z provable with the system's basis and rate bound.

    Parameters
    ----------
    system : GriddedLPV
    solver : str
        ``"CLARABEL"`` (default) or ``"SCS"``.
    epsilon : float
        Strictness margin of every LMI (scaled problem), in (0, 1e-2].
    state_scale : array_like, optional
        Diagonal of ``T`` (default :func:`state_scaling`).

    Returns
    -------
    RateBoundedResult
        Never raises on infeasibility: the status says what happened.
    """
    solver = str(solver).upper()
    if solver not in SOLVERS:
        raise ConfigError("solver", f"must be one of {list(SOLVERS)}", solver)
    if not (0 < float(epsilon) <= 1e-2):
        raise ConfigError("epsilon", "must be in (0, 1e-2]", epsilon)
    N, n = system.dims[:2]
    zero_rows = np.flatnonzero(~np.any(system.basis.values, axis=1))
    if zero_rows.size:
        raise ConfigError(
            "basis",
            "every function vanishes at some grid point, so X there is 0, never > 0",
            system.grid[zero_rows].tolist(),
        )
    T = (
        state_scaling(system)
        if state_scale is None
        else np.asarray(state_scale, dtype=float).ravel()
    )
    if T.shape != (n,) or np.any(~np.isfinite(T)) or np.any(T <= 0):
        raise ConfigError("state_scale", f"must be {n} finite values > 0", state_scale)
    scaled = _scaled(system, T)
    names = system.basis.names
    structure = _structure(system, float(epsilon), solver)
    start = time.perf_counter()
    with COMPILED.borrowed(structure, lambda: _AnalysisLmis(structure)) as lmis:
        lmis.set_data(scaled, system.rate_bound)
        build = time.perf_counter() - start
        status, compile_time, solve_time, failure = lmis.solve()
        solved = status in ("optimal", "optimal_inaccurate") and lmis.gamma.value is not None
        if solved:
            X_scaled = [0.5 * (Xi.value + Xi.value.T) for Xi in lmis.X]
            g = float(lmis.gamma.value)
    if failure is not None:
        return RateBoundedResult(
            "solver_error",
            False,
            None,
            None,
            (),
            None,
            None,
            system.rate_bound,
            names,
            solver,
            0.0,
            0.0,
            build,
            f"{solver} failed: {failure}",
            T,
        )
    if not solved:
        return RateBoundedResult(
            status,
            False,
            None,
            None,
            (),
            None,
            None,
            system.rate_bound,
            names,
            solver,
            compile_time,
            solve_time,
            build,
            f"no certificate: {solver} status {status} (basis {','.join(names)}, "
            f"rate bound {system.rate_bound:g})",
            T,
        )
    min_eig = min(
        np.linalg.eigvalsh(_point_certificates(scaled, X_scaled, k)[0])[0] for k in range(N)
    )
    residual = max(
        np.linalg.eigvalsh(lmi_matrix(scaled, k, s, *_point_certificates(scaled, X_scaled, k), g))[
            -1
        ]
        for k in range(N)
        for s in system.rate_signs
    )
    g_cert, _ = required_gamma(scaled, X_scaled, start=g)
    certified = status == "optimal" and np.isfinite(g_cert) and g_cert <= g * (1.0 + CERTIFY_RTOL)
    Ti = 1.0 / T
    X_phys = tuple(Xs * Ti[:, None] * Ti[None, :] for Xs in X_scaled)
    if certified:
        message = f"certified: gamma {g_cert:.6g} (solver {g:.6g})"
    elif not np.isfinite(g_cert):
        message = f"not certified: the returned X proves no gamma (status {status})"
    else:
        message = (
            f"not certified: the returned X proves gamma {g_cert:.6g}, the solver claims {g:.6g} "
            f"(status {status})"
        )
    return RateBoundedResult(
        status,
        bool(certified),
        g,
        float(g_cert),
        X_phys,
        float(min_eig),
        float(residual),
        system.rate_bound,
        names,
        solver,
        compile_time,
        solve_time,
        build,
        message,
        T,
    )


@dataclass(frozen=True)
class FineGridCheck:
    """The certificate of an analysis tested on another (finer) grid, with NumPy.

    Attributes
    ----------
    grid : ndarray
    gamma_required : ndarray
        Per point, the least gamma the analysis' ``X_i`` prove there (``inf``: none).
    frozen_hinf : ndarray
        Per point, the H-infinity norm of the frozen system (a lower bound of any rate-bounded
        gamma).
    gamma : float
        The gamma checked (the analysis' certified one).
    holds : bool
        ``max(gamma_required) <= gamma`` (relative 1e-6): the certificate holds between the grid
        points.
    notes : tuple of str
    """

    grid: np.ndarray
    gamma_required: np.ndarray
    frozen_hinf: np.ndarray
    gamma: float
    holds: bool
    notes: tuple[str, ...]

    def as_dict(self) -> dict:
        def finite(v):
            return [float(x) if np.isfinite(x) else None for x in v]

        return {
            "points": int(self.grid.size),
            "grid": self.grid.tolist(),
            "gamma_required": finite(self.gamma_required),
            "max_gamma_required": (
                float(np.max(self.gamma_required))
                if np.all(np.isfinite(self.gamma_required))
                else None
            ),
            "frozen_hinf": finite(self.frozen_hinf),
            "max_frozen_hinf": float(np.max(self.frozen_hinf)),
            "gamma": self.gamma,
            "holds": self.holds,
            "notes": list(self.notes),
        }


def check_on_grid(result: RateBoundedResult, fine: GriddedLPV) -> FineGridCheck:
    """Test an analysis' ``X_i`` on the system ``fine``.

    ``fine`` has the same states and basis functions, on another grid.

    Parameters
    ----------
    result : RateBoundedResult
        The analysis whose ``X_i`` are tested.
    fine : GriddedLPV
        The same system on a finer grid.

    Returns
    -------
    FineGridCheck
        The least gamma the ``X_i`` prove on the fine grid and where it is worst.
    """
    from lpv.analysis.hinf import hinf_norm

    if not result.X:
        raise ConfigError("analysis", "has no certificate to check", result.status)
    if fine.basis.size != len(result.X):
        raise ConfigError(
            "fine.basis", f"must have the analysis' {len(result.X)} functions", fine.basis.size
        )
    T = result.state_scale if result.state_scale is not None else np.ones(fine.dims[1])
    scaled = _scaled(fine, T)
    X_scaled = [Xi * T[:, None] * T[None, :] for Xi in result.X]
    _, per_point = required_gamma(scaled, X_scaled, start=result.gamma_certified)
    frozen = np.array(
        [hinf_norm(fine.A[k], fine.B[k], fine.C[k], fine.D[k]).value for k in range(fine.grid.size)]
    )
    gamma = float(result.gamma_certified)
    holds = bool(np.all(per_point <= gamma * (1.0 + 1e-6)))
    return FineGridCheck(fine.grid, per_point, frozen, gamma, holds, fine.notes)
