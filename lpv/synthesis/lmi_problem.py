"""The LMIs of a state-feedback synthesis, built for cvxpy, and their numerical re-check.

For the plants ``x' = A_k x + B_k u + Bw_k d``, ``z = C_k x + D_k u`` of one
group find ``X = X^T >= 0`` and ``Y`` such that ``K = Y X^-1`` meets at
every plant of the group, with one ``X`` (``He(M) = M + M^T``, ``eps`` the
strictness margin [1/s])::

    decay          He(A X + B Y) + (2 lambda + eps) X <= 0                        (Re s < -lambda)
    pole_disk      [[-(r - eps) X, A X + B Y], [(.)^T, -(r - eps) X]] <= 0        (|s| < r)
    bounded_real   [[He(A X + B Y) + eps X, Bw, (C X + D Y)^T],
                    [Bw^T, -gamma I, 0], [C X + D Y, 0, -gamma I]] <= 0            (||T_zd|| <
                    gamma)
    gain_bound     X~ >= mu I,  [[kappa^2 mu I, Y~], [Y~^T, X~]] >= 0              (||K~|| <= kappa)

The margins are proportional to ``X``: each LMI holds for the closed loop
with every pole shifted right by ``eps/2``, a physical statement. Every LMI
is a congruence of its physical form (``x = T_x x~``, ``u = T_u u~``,
``X = T_x X~ T_x``, ``Y = T_u Y~ T_x``; ``d`` and ``z`` are not scaled), so
the feasible set of ``(X, Y)`` does not depend on the scaling ``T``, with two
stated exceptions in the scaled coordinates: the gain bound (on
``K~ = T_u^-1 K T_x``), and the floor ``X~ >= FLOOR I`` (``FLOOR = 1e-6``) that
keeps an infeasible problem detectably infeasible; the floor is far from
active at the designs it is used for (``lmin(X~)`` is 0.02 on the default
ref [9] design). Without the bounded-real family (a feasibility test of
decay, disk and gain bound alone) the LMIs are homogeneous in ``(X, Y)`` and
``X~ >= I`` normalises them without loss of generality.

Objectives. ``gamma`` minimised, or with ``gamma`` fixed the moments' peaks
per unit disturbance energy: the bounded-real inequality gives
``d/dt x^T X^-1 x <= gamma |d|^2 - |z|^2 / gamma``, so ``x^T X^-1 x <= gamma
int |d|^2 dt`` and ``u_i(t)^2 <= gamma (K X K^T)_ii int |d|^2 dt``. The
objective is ``trace(K X K^T) = sum_i (K X K^T)_ii`` [input units^2], through
``P >= Y~ X~^-1 Y~^T`` (``[[P, Y~], [Y~^T, X~]] >= 0``) and
``trace(K X K^T) <= sum_i t_u,i^2 P_ii``, divided by ``c^2`` (``c`` the
geometric mean of ``T_u``, for conditioning). Both objectives are physical,
so the minimiser is the same for every scaling, up to the solver's
tolerance; the trace, unlike the largest eigenvalue, involves every input,
which leaves no flat direction in the gain to be settled by the solver's path.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

from safeio.errors import ConfigError

__all__ = ["FAMILIES", "LinearPlant", "LmiProblem", "residual", "run_solver", "scale_plant"]

#: The constraint families of the LMI designs (regional and pdlf), in the order a diagnosis adds
#: them.
FAMILIES = ("certificate", "decay", "pole_disk", "gain_bound", "bounded_real")
#: Floor of the scaled certificate, ``X~ >= FLOOR I`` (see the module notes).
FLOOR = 1e-6


@dataclass(frozen=True)
class LinearPlant:
    """One linear design plant ``x' = A x + B u + Bw d``, ``z = C x + D u``.

    Attributes
    ----------
    A, B, Bw, C, D : ndarray
        Shapes (n, n), (n, m), (n, q), (p, n), (p, m).
    label : str
        Name used in reports (for example ``"sigma=12.5deg"``).
    """

    A: np.ndarray
    B: np.ndarray
    Bw: np.ndarray
    C: np.ndarray
    D: np.ndarray
    label: str = ""

    def __post_init__(self):
        for name in ("A", "B", "Bw", "C", "D"):
            value = np.atleast_2d(np.asarray(getattr(self, name), dtype=float))
            if not np.all(np.isfinite(value)):
                raise ConfigError(f"plant {self.label}.{name}", "must be finite")
            object.__setattr__(self, name, value)
        n = self.A.shape[0]
        expected = {
            "A": (n, n),
            "B": (n, self.B.shape[1]),
            "Bw": (n, self.Bw.shape[1]),
            "C": (self.C.shape[0], n),
            "D": (self.C.shape[0], self.B.shape[1]),
        }
        for name, shape in expected.items():
            if getattr(self, name).shape != shape:
                raise ConfigError(
                    f"plant {self.label}.{name}",
                    f"must have shape {shape}",
                    getattr(self, name).shape,
                )

    @property
    def dims(self) -> tuple[int, int, int, int]:
        """(n states, m inputs, q disturbances, p performance outputs)."""
        return self.A.shape[0], self.B.shape[1], self.Bw.shape[1], self.C.shape[0]


def scale_plant(plant: LinearPlant, tx: np.ndarray, tu: np.ndarray) -> LinearPlant:
    """The plant in the coordinates ``x = diag(tx) x~``, ``u = diag(tu) u~`` (d, z unchanged).

    Parameters
    ----------
    plant : LinearPlant
        The plant.
    tx : ndarray
        Diagonal of ``T_x``.
    tu : ndarray
        Diagonal of ``T_u``.

    Returns
    -------
    LinearPlant
        The scaled plant.
    """
    return LinearPlant(
        plant.A * (1.0 / tx)[:, None] * tx[None, :],
        plant.B * (1.0 / tx)[:, None] * tu[None, :],
        plant.Bw / tx[:, None],
        plant.C * tx[None, :],
        plant.D * tu[None, :],
        plant.label,
    )


def _sym(M):
    return (M + M.T) / 2


def run_solver(problem, solver: str) -> str:
    """Solve a cvxpy problem with ``solver``; its status (``"solver_error"``: the solver failed).

    The default of :class:`LmiProblem`'s ``runner``; a test may pass another with
    the same signature (one that returns a chosen status).

    Parameters
    ----------
    problem : cvxpy.Problem
        The problem to solve.
    solver : str
        A cvxpy solver name, ``"CLARABEL"`` or ``"SCS"``.

    Returns
    -------
    str
        The cvxpy status, or ``"solver_error"``.
    """
    import cvxpy as cp

    try:
        with warnings.catch_warnings():
            # cvxpy warns on inaccurate solutions; the status is reported instead
            warnings.simplefilter("ignore", UserWarning)
            problem.solve(solver=solver, **solver_options(solver))
    except cp.error.SolverError:
        return "solver_error"
    return str(problem.status)


def solver_options(solver: str) -> dict:
    """The options every LMI solve passes to ``solver``.

    Clarabel runs on one thread: its thread pool, started in the process that solved first, does
    not survive a fork, and a solve in a forked worker (the process backend of the studies and the
    report) then waits on it forever. One thread also keeps the solves' arithmetic the same in
    every process.

    Parameters
    ----------
    solver : str
        The cvxpy solver name.

    Returns
    -------
    dict
        Keyword options for ``cvxpy.Problem.solve``.
    """
    return {"max_threads": 1} if str(solver).upper() == "CLARABEL" else {}


class LmiProblem:
    """The cvxpy problem of some groups of *scaled* plants with some constraint families.

    Parameters
    ----------
    groups : list of list of LinearPlant
        Scaled plants (:func:`scale_plant`), one list per group.
    spec : lpv.specs.LmiSpec
    families : sequence of str
        Families to impose (the certificate always is).
    shared : bool
        One X for every group.
    input_scale : ndarray
        ``T_u`` diagonal (for the physical effort objective).
    runner : callable, optional
        ``runner(problem, solver) -> status`` (default :func:`run_solver`).
    """

    def __init__(self, groups, spec, families, shared: bool, input_scale, runner=None):
        # imported here, not at module level: a cached design (lpv.cache) need not import it
        import cvxpy as cp

        self.spec = spec
        self.runner = run_solver if runner is None else runner
        n, m, q, p = groups[0][0].dims
        eps = spec.epsilon
        In, Im = np.eye(n), np.eye(m)
        n_cert = 1 if shared else len(groups)
        self.X = [cp.Variable((n, n), symmetric=True, name=f"X{j}") for j in range(n_cert)]
        self.Y = [cp.Variable((m, n), name=f"Y{j}") for j in range(len(groups))]
        self.gamma = cp.Variable(nonneg=True, name="gamma") if spec.gamma is None else None
        self.P = [cp.Variable((m, m), symmetric=True, name=f"P{j}") for j in range(len(groups))]
        tu = np.asarray(input_scale, dtype=float)
        effort_unit = float(np.exp(np.mean(np.log(tu))))  # c
        gamma = self.gamma if spec.gamma is None else spec.gamma
        self.families = tuple(families)
        homogeneous = "bounded_real" not in families
        cert = (lambda j: self.X[0]) if shared else (lambda j: self.X[j])
        cons = [X >> (In if homogeneous else FLOOR * In) for X in self.X]
        if "gain_bound" in families:
            kappa2 = spec.gain_bound**2
            mus = [cp.Variable(nonneg=True, name=f"mu{j}") for j in range(n_cert)]
            for j, Y in enumerate(self.Y):
                X, mu = cert(j), mus[0 if shared else j]
                cons += [X >> mu * In, _sym(cp.bmat([[kappa2 * mu * Im, Y], [Y.T, X]])) >> 0]
        for j, group in enumerate(groups):
            X, Y = cert(j), self.Y[j]
            if "bounded_real" in families and spec.gamma is not None:
                cons.append(_sym(cp.bmat([[self.P[j], Y], [Y.T, X]])) >> 0)
            for pl in group:
                AXBY = pl.A @ X + pl.B @ Y
                if "decay" in families:
                    cons.append(_sym(AXBY + AXBY.T + (2.0 * spec.decay + eps) * X) << 0)
                if "pole_disk" in families:
                    r = spec.pole_disk - eps
                    cons.append(_sym(cp.bmat([[-r * X, AXBY], [AXBY.T, -r * X]])) << 0)
                if "bounded_real" in families:
                    CXDY = pl.C @ X + pl.D @ Y
                    M = cp.bmat(
                        [
                            [AXBY + AXBY.T + eps * X, pl.Bw, CXDY.T],
                            [pl.Bw.T, -gamma * np.eye(q), np.zeros((q, p))],
                            [CXDY, np.zeros((p, q)), -gamma * np.eye(p)],
                        ]
                    )
                    cons.append(_sym(M) << 0)
        if homogeneous:
            objective = 0
        else:
            weight = (tu / effort_unit) ** 2
            objective = (
                self.gamma if spec.gamma is None else sum(weight @ cp.diag(P) for P in self.P)
            )
        self.problem = cp.Problem(cp.Minimize(objective), cons)

    def solve(self) -> tuple[str, float, float]:
        """Solve; ``(status, solve time [s], compile time [s])``.

        The status is ``solver_error`` on a failure.
        """
        start = time.perf_counter()
        status = self.runner(self.problem, self.spec.solver)
        wall = time.perf_counter() - start
        stats = self.problem.solver_stats if status != "solver_error" else None
        solve_time = getattr(stats, "solve_time", None)
        compile_time = float(getattr(self.problem, "compilation_time", None) or 0.0)
        if solve_time is None:
            solve_time = max(0.0, wall - compile_time)
        return status, float(solve_time), compile_time

    def solution(self, j: int):
        """``(X~, Y~, gamma)`` of group ``j``."""
        X = self.X[0 if len(self.X) == 1 else j].value
        gamma = self.spec.gamma if self.gamma is None else float(self.gamma.value)
        return 0.5 * (X + X.T), self.Y[j].value, gamma


def residual(group, spec, X, Y, gamma) -> float:
    """Largest relative eigenvalue over every LMI of a scaled solution, each written as ``M <= 0``.

    ``lmax(M) / s`` per LMI (margins included), ``s`` the largest entry of the terms that make
    ``M`` (so an LMI whose terms cancel is not divided by a near-zero ``max|M|``); the
    certificate as ``-lmin(X~) / max|X~|``, the gain bound with the best ``mu = lmin(X~)``.
    At most the solver's tolerance (about 1e-8) for a solution it calls optimal.

    Parameters
    ----------
    group : sequence of LinearPlant
        The scaled plants of one certificate.
    spec : LmiSpec
        The LMI specification (decay, pole disk, gain bound, epsilon).
    X : ndarray
        The scaled Lyapunov matrix.
    Y : sequence of ndarray
        The scaled ``Y = K X`` of each plant.
    gamma : float
        The H-infinity level [-].

    Returns
    -------
    float
        The largest relative eigenvalue [-]; <= 0 means every LMI holds.
    """

    def rel(M, *terms):
        size = max(float(np.abs(t).max()) for t in (M, *terms))
        return float(np.max(np.linalg.eigvalsh(_sym(M))) / max(size, 1e-300))

    eps = spec.epsilon
    worst = [rel(-X)]
    if spec.gain_bound is not None:
        m = Y.shape[0]
        floor = spec.gain_bound**2 * np.min(np.linalg.eigvalsh(X)) * np.eye(m)
        worst.append(rel(-np.block([[floor, Y], [Y.T, X]]), floor, Y, X))
    for pl in group:
        M = pl.A @ X + pl.B @ Y
        shift = (2 * spec.decay + eps) * X
        worst.append(rel(M + M.T + shift, M, shift))
        if spec.pole_disk is not None:
            r = spec.pole_disk - eps
            worst.append(rel(np.block([[-r * X, M], [M.T, -r * X]]), r * X, M))
        q, p = pl.Bw.shape[1], pl.C.shape[0]
        N = pl.C @ X + pl.D @ Y
        worst.append(
            rel(
                np.block(
                    [
                        [M + M.T + eps * X, pl.Bw, N.T],
                        [pl.Bw.T, -gamma * np.eye(q), np.zeros((q, p))],
                        [N, np.zeros((p, q)), -gamma * np.eye(p)],
                    ]
                ),
                M,
                pl.Bw,
                N,
                np.array(gamma),
            )
        )
    return float(max(worst))
