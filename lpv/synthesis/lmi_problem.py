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

Compiled once. A problem is compiled once per structure in a process
(:class:`LmiStructure`: dimensions, plants per group, families, shared certificate,
fixed or minimised level, solver), with the scaled plants' matrices, the spec's
values and the effort weights as cvxpy parameters, and kept in :data:`COMPILED`;
each solve sets the parameters and re-uses cvxpy's map from them to the solver's
data. :func:`run_solver` gives the solver the matrix a problem built from the
numbers would give it (stored zeros dropped), so a solve is the same bits whatever
was solved before it, and agrees with a problem built afresh to the problem's
rounding sensitivity.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

from lpv.synthesis.problem_store import ProblemStore
from safeio.errors import ConfigError

__all__ = [
    "COMPILED",
    "FAMILIES",
    "LinearPlant",
    "LmiProblem",
    "LmiStructure",
    "residual",
    "run_solver",
    "scale_plant",
]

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

    The steps of ``problem.solve`` (cvxpy's problem data, the solver, the solution unpacked), with
    two differences that make the solver see the same problem however cvxpy built the data:
    entries of the constraint matrix that are zero are dropped (a parametrised problem stores every
    entry a parameter can reach, even where the parameter's value is zero, and the solver's
    factorisation and decomposition depend on the stored pattern); and a solve never starts
    from the solver of an earlier solve (no warm start), so it does not depend on what was solved
    before.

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

    options = solver_options(solver)
    try:
        with warnings.catch_warnings():
            # cvxpy warns on inaccurate solutions; the status is reported instead
            warnings.simplefilter("ignore", UserWarning)
            data, chain, inverse_data = problem.get_problem_data(solver, solver_opts=options)
            matrix = data["A"].copy()
            matrix.eliminate_zeros()
            data["A"] = matrix
            solution = chain.solve_via_data(
                problem, data, warm_start=False, verbose=False, solver_opts=options
            )
            problem.unpack_results(solution, chain, inverse_data)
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


@dataclass(frozen=True)
class LmiStructure:
    """What fixes a compiled :class:`LmiProblem`: everything but the plants' numbers.

    Attributes
    ----------
    dims : tuple of int
        (n states, m inputs, q disturbances, p performance outputs) of every plant.
    group_sizes : tuple of int
        Plants per group.
    families : tuple of str
        The families imposed (beyond the certificate), in the order of :data:`FAMILIES`.
    shared : bool
        One X for every group.
    minimise_level : bool
        ``gamma`` is a variable (the spec's ``gamma`` is None).
    solver : str
        The cvxpy solver the problem is compiled for.

    The spec's values (decay rate, margin, disk radius, gain bound, fixed level) are parameters
    of the compiled problem, as the plants are: a change of them is solved by the same one.
    """

    dims: tuple[int, int, int, int]
    group_sizes: tuple[int, ...]
    families: tuple[str, ...]
    shared: bool
    minimise_level: bool
    solver: str

    @classmethod
    def of(cls, groups, spec, families, shared: bool) -> LmiStructure:
        """The structure of the problem of ``groups`` with ``families`` under ``spec``.

        Parameters
        ----------
        groups : list of list of LinearPlant
            The plants, one list per group.
        spec : lpv.specs.LmiSpec
            The specification (its level and solver enter the structure).
        families : sequence of str
            The families to impose.
        shared : bool
            One X for every group.

        Returns
        -------
        LmiStructure
            The structure.
        """
        chosen = set(families)
        return cls(
            tuple(groups[0][0].dims),
            tuple(len(group) for group in groups),
            tuple(f for f in FAMILIES if f in chosen and f != "certificate"),
            bool(shared),
            spec.gamma is None,
            str(spec.solver),
        )


class _ParametrisedLmis:
    """The cvxpy problem of one :class:`LmiStructure`, its plants and spec values as parameters.

    Compiled by cvxpy at its first solve (disciplined parametrised programming); every later solve
    sets the parameters (:meth:`load`) and re-uses the compiled map from the parameters to the
    solver's data.
    """

    def __init__(self, structure: LmiStructure):
        # imported here, not at module level: a cached design (lpv.cache) need not import it
        import cvxpy as cp

        n, m, q, p = structure.dims
        families = structure.families
        n_groups = len(structure.group_sizes)
        In, Im = np.eye(n), np.eye(m)
        n_cert = 1 if structure.shared else n_groups
        self.X = [cp.Variable((n, n), symmetric=True, name=f"X{j}") for j in range(n_cert)]
        self.Y = [cp.Variable((m, n), name=f"Y{j}") for j in range(n_groups)]
        self.gamma = cp.Variable(nonneg=True, name="gamma") if structure.minimise_level else None
        self.P = [cp.Variable((m, m), symmetric=True, name=f"P{j}") for j in range(n_groups)]
        eps = self.margin = cp.Parameter(name="epsilon")
        self.shift = cp.Parameter(name="two_lambda_plus_epsilon")
        self.disk = cp.Parameter(name="r_minus_epsilon") if "pole_disk" in families else None
        self.kappa2 = cp.Parameter(name="kappa_squared") if "gain_bound" in families else None
        self.level = None if structure.minimise_level else cp.Parameter(name="gamma")
        fixed_level = "bounded_real" in families and not structure.minimise_level
        self.weight = cp.Parameter(m, name="effort_weight") if fixed_level else None
        self.plants = [
            [
                tuple(
                    cp.Parameter(shape, name=f"{name}{j}_{k}")
                    for name, shape in (
                        ("A", (n, n)),
                        ("B", (n, m)),
                        ("Bw", (n, q)),
                        ("C", (p, n)),
                        ("D", (p, m)),
                    )
                )
                for k in range(size)
            ]
            for j, size in enumerate(structure.group_sizes)
        ]
        gamma = self.gamma if structure.minimise_level else self.level
        homogeneous = "bounded_real" not in families
        cert = (lambda j: self.X[0]) if structure.shared else (lambda j: self.X[j])
        cons = [X >> (In if homogeneous else FLOOR * In) for X in self.X]
        if "gain_bound" in families:
            kappa2 = self.kappa2
            mus = [cp.Variable(nonneg=True, name=f"mu{j}") for j in range(n_cert)]
            for j, Y in enumerate(self.Y):
                X, mu = cert(j), mus[0 if structure.shared else j]
                cons += [X >> mu * In, _sym(cp.bmat([[kappa2 * mu * Im, Y], [Y.T, X]])) >> 0]
        for j, group in enumerate(self.plants):
            X, Y = cert(j), self.Y[j]
            if fixed_level:
                cons.append(_sym(cp.bmat([[self.P[j], Y], [Y.T, X]])) >> 0)
            for A, B, Bw, C, D in group:
                AXBY = A @ X + B @ Y
                if "decay" in families:
                    cons.append(_sym(AXBY + AXBY.T + self.shift * X) << 0)
                if "pole_disk" in families:
                    r = self.disk
                    cons.append(_sym(cp.bmat([[-r * X, AXBY], [AXBY.T, -r * X]])) << 0)
                if "bounded_real" in families:
                    CXDY = C @ X + D @ Y
                    M = cp.bmat(
                        [
                            [AXBY + AXBY.T + eps * X, Bw, CXDY.T],
                            [Bw.T, -gamma * np.eye(q), np.zeros((q, p))],
                            [CXDY, np.zeros((p, q)), -gamma * np.eye(p)],
                        ]
                    )
                    cons.append(_sym(M) << 0)
        if homogeneous:
            objective = 0
        elif structure.minimise_level:
            objective = self.gamma
        else:
            objective = sum(self.weight @ cp.diag(P) for P in self.P)
        self.problem = cp.Problem(cp.Minimize(objective), cons)

    def load(self, groups, spec, input_scale) -> None:
        """Set the parameters to ``groups``' plants and ``spec``'s values; forget the last solution.

        Parameters
        ----------
        groups : list of list of LinearPlant
            The scaled plants, of this structure's sizes.
        spec : lpv.specs.LmiSpec
            The specification.
        input_scale : ndarray
            ``T_u`` diagonal.
        """
        eps = spec.epsilon
        self.margin.value = eps
        self.shift.value = 2.0 * spec.decay + eps
        if self.disk is not None:
            self.disk.value = spec.pole_disk - eps
        if self.kappa2 is not None:
            self.kappa2.value = spec.gain_bound**2
        if self.level is not None:
            self.level.value = spec.gamma
        if self.weight is not None:
            tu = np.asarray(input_scale, dtype=float)
            effort_unit = float(np.exp(np.mean(np.log(tu))))  # c
            self.weight.value = (tu / effort_unit) ** 2
        for group, parameters in zip(groups, self.plants):
            for pl, (A, B, Bw, C, D) in zip(group, parameters):
                A.value, B.value, Bw.value, C.value, D.value = pl.A, pl.B, pl.Bw, pl.C, pl.D
        for variable in self.problem.variables():
            variable.value = None

    def values(self):
        """Copies of the solved ``(X list, Y list, gamma)`` (None where there is no value)."""

        def copy(variable):
            return None if variable.value is None else np.array(variable.value, dtype=float)

        gamma = None if self.gamma is None else self.gamma.value
        return [copy(X) for X in self.X], [copy(Y) for Y in self.Y], gamma


#: The compiled problems of this process, one per :class:`LmiStructure` (the Pareto search of a
#: report designs many members of one structure).
COMPILED = ProblemStore(capacity=16)


class LmiProblem:
    """The cvxpy problem of some groups of *scaled* plants with some constraint families.

    The problem is compiled once per structure (:class:`LmiStructure`) in a process, with the
    plants and the spec's values as cvxpy parameters, and kept in :data:`COMPILED`; each
    :meth:`solve` sets them and solves. The cvxpy objects (``problem``) are shared by the problems
    of one structure: :meth:`solution` returns this problem's own solution.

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

    Attributes
    ----------
    structure : LmiStructure
        What the compiled problem depends on.
    problem : cvxpy.Problem or None
        The problem of the last :meth:`solve` (None before it); a later solve of the same
        structure may overwrite its values.
    """

    def __init__(self, groups, spec, families, shared: bool, input_scale, runner=None):
        self.spec = spec
        self.runner = run_solver if runner is None else runner
        self.families = tuple(families)
        self.structure = LmiStructure.of(groups, spec, families, shared)
        self._groups = groups
        self._input_scale = np.asarray(input_scale, dtype=float)
        self.problem = None
        n_cert = 1 if shared else len(groups)
        self._values = ([None] * n_cert, [None] * len(groups), None)

    def solve(self) -> tuple[str, float, float]:
        """Solve; ``(status, solve time [s], compile time [s])``.

        The status is ``solver_error`` on a failure.
        """
        structure = self.structure
        with COMPILED.borrowed(structure, lambda: _ParametrisedLmis(structure)) as lmis:
            lmis.load(self._groups, self.spec, self._input_scale)
            problem = self.problem = lmis.problem
            before = problem.solver_stats
            start = time.perf_counter()
            status = self.runner(problem, self.spec.solver)
            wall = time.perf_counter() - start
            solved = status != "solver_error" and problem.solver_stats is not before
            stats = problem.solver_stats if solved else None
            compile_time = (
                float(getattr(problem, "compilation_time", None) or 0.0) if solved else 0.0
            )
            self._values = lmis.values()
        solve_time = getattr(stats, "solve_time", None)
        if solve_time is None:
            solve_time = max(0.0, wall - compile_time)
        return status, float(solve_time), compile_time

    def solution(self, j: int):
        """``(X~, Y~, gamma)`` of group ``j``."""
        Xs, Ys, level = self._values
        X = Xs[0 if len(Xs) == 1 else j]
        gamma = float(level) if self.structure.minimise_level else self.spec.gamma
        return 0.5 * (X + X.T), Ys[j], gamma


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
