"""State-feedback synthesis by LMIs (cvxpy + Clarabel), one certificate per group of plants.

For the plants ``x' = A_k x + B_k u + Bw_k d``, ``z = C_k x + D_k u`` of one
group (the grid points of one sweep region) find ``X = X^T`` and ``Y`` such
that ``K = Y X^-1`` meets, at *every* plant of the group, with one ``X``
(the BASELINES.md ref [9] families; ``eps`` the strictness margin)::

    certificate    X >= eps I
    decay          He(A X + B Y) + 2 lambda X <= -eps I            (Re s < -lambda)
    pole_disk      [[-r X, A X + B Y], [(.)^T, -r X]] <= -eps I     (|s| < r)
    bounded_real   [[He(A X + B Y), Bw, (C X + D Y)^T],
                    [Bw^T, -gamma I, 0], [C X + D Y, 0, -gamma I]] <= -eps I   (||T_zd|| < gamma)
    gain_bound     X >= mu I,  [[kappa^2 mu I, Y], [Y^T, X]] >= 0               (||K|| <= kappa)

(``He(M) = M + M^T``). The gain bound is exact for every ``mu > 0`` (a
variable): ``K X K^T = Y X^-1 Y^T <= kappa^2 mu I`` and ``X >= mu I`` give
``K K^T <= kappa^2 I``. Without it, minimising ``gamma`` drives ``|K|`` to
about 1e6 (BASELINES.md).

Objectives. ``gamma=None``: minimise ``gamma`` (subject to the gain bound if
given). ``gamma`` fixed: minimise ``rho`` subject to
``[[rho I, Y], [Y^T, X]] >= 0`` (``rho >= lmax(K X K^T)``). The bounded-real
inequality gives ``d/dt x^T X^-1 x <= gamma |d|^2 - |z|^2 / gamma``, so the
states reachable with unit disturbance energy lie in ``x^T X^-1 x <= gamma``
and ``gamma rho`` bounds the peak ``|u~(t)|^2`` per unit disturbance energy
``int |d|^2 dt``: the least aggressive controller that meets the
specification, not an arbitrary interior point, in one solve.

Scaling. Every LMI is built for the scaled plant ``x = T_x x~``,
``u = T_u u~`` (``T = diag(scale)``); gains and certificates are returned
in physical units (``K = T_u K~ T_x^-1``, ``X = T_x X~ T_x^T``); ``eps``,
``kappa`` and the numerical re-check apply to the scaled problem. ``d`` and
``z`` are not scaled, so ``gamma`` keeps its physical meaning.

Only the cvxpy status ``optimal`` with a passing numerical re-check certifies a
design: the largest eigenvalue of every LMI recomputed with NumPy, and the
closed-loop decay rate and H-infinity norm of ``K = Y X^-1`` recomputed at
every plant without LMIs (an ill-conditioned X can satisfy the LMIs while
``Y X^-1`` does not);
``optimal_inaccurate``, infeasibility and solver errors become a
:class:`Synthesis` naming the group and the constraint family involved.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from lpv.hinf import hinf_norm
from safeio.checks import check_positive
from safeio.errors import ConfigError

__all__ = ["LinearPlant", "LmiSpec", "PointResult", "Synthesis", "synthesize", "FAMILIES"]

FAMILIES = ("certificate", "decay", "pole_disk", "gain_bound", "bounded_real")
SOLVERS = ("CLARABEL", "SCS")
#: Relative tolerance of the recomputed decay rate and H-infinity norm against the certificate.
VERIFY_RTOL = 1e-4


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
        expected = {"A": (n, n), "B": (n, self.B.shape[1]), "Bw": (n, self.Bw.shape[1]),
                    "C": (self.C.shape[0], n), "D": (self.C.shape[0], self.B.shape[1])}
        for name, shape in expected.items():
            if getattr(self, name).shape != shape:
                raise ConfigError(f"plant {self.label}.{name}", f"must have shape {shape}",
                                  getattr(self, name).shape)

    @property
    def dims(self) -> tuple[int, int, int, int]:
        """(n states, m inputs, q disturbances, p performance outputs)."""
        return self.A.shape[0], self.B.shape[1], self.Bw.shape[1], self.C.shape[0]


@dataclass(frozen=True)
class LmiSpec:
    """What a synthesis must certify.

    Parameters
    ----------
    decay : float
        Decay rate lambda [1/s]: every closed-loop pole has Re s < -lambda (>= 0).
    gamma : float or None
        H-infinity level from d to z; None minimises it.
    epsilon : float
        Strictness margin of every LMI and floor of X (scaled problem), in (0, 1).
    pole_disk : float or None
        Radius r [rad/s] of the disk |s| < r holding every closed-loop pole (None: off).
    gain_bound : float or None
        Upper bound kappa on ``||K~||_2`` of the scaled gain (None: unbounded). With
        ``gamma=None`` a bound is what keeps the gains finite (BASELINES.md).
    state_scale, input_scale : sequence of float or None
        Diagonals of T_x and T_u (None: ones).
    solver : str
        ``"CLARABEL"`` (default) or ``"SCS"``.
    """

    decay: float = 0.5
    gamma: float | None = 3.5
    epsilon: float = 1e-4
    pole_disk: float | None = None
    gain_bound: float | None = None
    state_scale: tuple[float, ...] | None = None
    input_scale: tuple[float, ...] | None = None
    solver: str = "CLARABEL"

    def __post_init__(self):
        def positive(name, value, *, allow_zero=False, optional=False):
            return None if value is None and optional else check_positive(f"lmi.{name}", value, allow_zero=allow_zero)

        object.__setattr__(self, "decay", positive("decay", self.decay, allow_zero=True))
        object.__setattr__(self, "gamma", positive("gamma", self.gamma, optional=True))
        eps = positive("epsilon", self.epsilon)
        if eps >= 1.0:
            raise ConfigError("lmi.epsilon", "must be in (0, 1)", self.epsilon)
        object.__setattr__(self, "epsilon", eps)
        object.__setattr__(self, "pole_disk", positive("pole_disk", self.pole_disk, optional=True))
        object.__setattr__(self, "gain_bound", positive("gain_bound", self.gain_bound, optional=True))
        for name in ("state_scale", "input_scale"):
            value = getattr(self, name)
            if value is not None:
                arr = np.asarray(value, dtype=float).ravel()
                if arr.size == 0 or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
                    raise ConfigError(f"lmi.{name}", "every entry must be finite and > 0", value)
                object.__setattr__(self, name, tuple(arr.tolist()))
        if str(self.solver).upper() not in SOLVERS:
            raise ConfigError("lmi.solver", f"must be one of {list(SOLVERS)}", self.solver)
        object.__setattr__(self, "solver", str(self.solver).upper())

    def as_dict(self) -> dict:
        """The specification as plain values (for JSON reports)."""
        return {"decay": self.decay, "gamma": self.gamma, "epsilon": self.epsilon,
                "pole_disk": self.pole_disk, "gain_bound": self.gain_bound,
                "state_scale": self.state_scale, "input_scale": self.input_scale,
                "solver": self.solver}


@dataclass(frozen=True)
class PointResult:
    """Closed-loop figures of one plant of a group with the group's gain (recomputed, no LMI).

    Attributes
    ----------
    label : str
    decay : float
        ``-max Re eig(A + B K)`` [1/s].
    hinf : float
        ``||(C + D K)(sI - A - B K)^-1 Bw||_inf`` (``inf`` if unstable).
    """

    label: str
    decay: float
    hinf: float


@dataclass(frozen=True)
class Synthesis:
    """Outcome of one group's synthesis.

    Attributes
    ----------
    name : str
        Group name (``"region 2"``).
    status : str
        cvxpy status of the final solve (``optimal``, ``optimal_inaccurate``,
        ``infeasible``...), ``solver_error``, or a caller's status for a group it
        did not solve.
    certified : bool
        ``status == "optimal"`` and the numerical re-check passed.
    family : str or None
        For a failure: the constraint family whose addition made the problem
        infeasible (one of :data:`FAMILIES`); for a success: None.
    message : str
        One readable sentence (what failed, at which plants).
    K : ndarray or None
        Gain, physical units (u = K x).
    X : ndarray or None
        Certificate, physical coordinates (``T_x X~ T_x^T``).
    gamma : float or None
        Certified H-infinity level.
    decay : float
        Certified decay rate [1/s].
    rho : float or None
        With a fixed ``gamma``: the minimised ``lmax(K~ X~ K~^T)`` (``gamma rho``
        bounds the peak ``|u~|^2`` per unit disturbance energy).
    kappa : float or None
        Gain bound the certificate proves for ``||K~||_2`` (the spec's).
    gain_norm_scaled : float or None
        ``||K~||_2`` actually obtained.
    residual : float or None
        Largest eigenvalue over every LMI (recomputed; <= 0 up to solver tolerance).
    solve_time_s, compile_time_s : float
        Solver time and cvxpy compilation time, summed over ``n_solves`` solves.
    n_solves : int
    points : tuple of PointResult
        The recomputed figures at every plant of the group.
    shared_with : tuple of str
        Groups solved jointly with this one (one shared X), else empty.
    """

    name: str
    status: str
    certified: bool
    family: str | None
    message: str
    K: np.ndarray | None = None
    X: np.ndarray | None = None
    gamma: float | None = None
    decay: float = 0.0
    rho: float | None = None
    kappa: float | None = None
    gain_norm_scaled: float | None = None
    residual: float | None = None
    solve_time_s: float = 0.0
    compile_time_s: float = 0.0
    n_solves: int = 0
    points: tuple[PointResult, ...] = ()
    shared_with: tuple[str, ...] = field(default=())

    def as_dict(self) -> dict:
        """Plain values (lists for arrays) for JSON reports."""
        def arr(a):
            return None if a is None else np.asarray(a).tolist()
        return {"name": self.name, "status": self.status, "certified": self.certified,
                "family": self.family, "message": self.message, "K": arr(self.K), "X": arr(self.X),
                "gamma": self.gamma, "decay": self.decay, "rho": self.rho, "kappa": self.kappa,
                "gain_norm_scaled": self.gain_norm_scaled, "residual": self.residual,
                "solve_time_s": self.solve_time_s, "compile_time_s": self.compile_time_s,
                "n_solves": self.n_solves, "shared_with": list(self.shared_with),
                "points": [{"label": p.label, "decay": p.decay, "hinf": p.hinf} for p in self.points]}


# --- problem construction --------------------------------------------------------
def _sym(M):
    return (M + M.T) / 2


def _scale(plant: LinearPlant, tx: np.ndarray, tu: np.ndarray) -> LinearPlant:
    return LinearPlant(plant.A * (1.0 / tx)[:, None] * tx[None, :], plant.B * (1.0 / tx)[:, None] * tu[None, :],
                       plant.Bw / tx[:, None], plant.C * tx[None, :], plant.D * tu[None, :], plant.label)


class _Problem:
    """The cvxpy problem of some groups of scaled plants with some constraint families."""

    def __init__(self, groups, spec: LmiSpec, families, shared: bool):
        import cvxpy as cp  # here, not at module level: a cached design (lpv.cache) need not import it

        self.spec = spec
        n, m, q, p = groups[0][0].dims
        eps = spec.epsilon
        In, Im = np.eye(n), np.eye(m)
        n_cert = 1 if shared else len(groups)
        self.X = [cp.Variable((n, n), symmetric=True, name=f"X{j}") for j in range(n_cert)]
        self.Y = [cp.Variable((m, n), name=f"Y{j}") for j in range(len(groups))]
        self.gamma = cp.Variable(nonneg=True, name="gamma") if spec.gamma is None else None
        self.rho = cp.Variable(nonneg=True, name="rho")
        gamma = self.gamma if spec.gamma is None else spec.gamma
        self.families = tuple(families)
        cert = (lambda j: self.X[0]) if shared else (lambda j: self.X[j])
        cons = [X >> eps * In for X in self.X]
        if "gain_bound" in families:
            kappa2 = spec.gain_bound ** 2
            mus = [cp.Variable(nonneg=True, name=f"mu{j}") for j in range(n_cert)]
            for j, Y in enumerate(self.Y):
                X, mu = cert(j), mus[0 if shared else j]
                cons += [mu >= eps, X >> mu * In, _sym(cp.bmat([[kappa2 * mu * Im, Y], [Y.T, X]])) >> 0]
        for j, group in enumerate(groups):
            X, Y = cert(j), self.Y[j]
            if "bounded_real" in families and spec.gamma is not None:
                cons.append(_sym(cp.bmat([[self.rho * Im, Y], [Y.T, X]])) >> 0)
            for pl in group:
                AXBY = pl.A @ X + pl.B @ Y
                if "decay" in families:
                    cons.append(_sym(AXBY + AXBY.T + 2.0 * spec.decay * X) << -eps * In)
                if "pole_disk" in families:
                    r = spec.pole_disk
                    cons.append(_sym(cp.bmat([[-r * X, AXBY], [AXBY.T, -r * X]])) << -eps * np.eye(2 * n))
                if "bounded_real" in families:
                    CXDY = pl.C @ X + pl.D @ Y
                    M = cp.bmat([[AXBY + AXBY.T, pl.Bw, CXDY.T],
                                 [pl.Bw.T, -gamma * np.eye(q), np.zeros((q, p))],
                                 [CXDY, np.zeros((p, q)), -gamma * np.eye(p)]])
                    cons.append(_sym(M) << -eps * np.eye(n + q + p))
        if "bounded_real" not in families:
            objective = 0
        else:
            objective = self.gamma if spec.gamma is None else self.rho
        self.problem = cp.Problem(cp.Minimize(objective), cons)
        self.solve_time = 0.0
        self.compile_time = 0.0

    def solve(self) -> str:
        """Solve; return the cvxpy status, or ``solver_error``."""
        import cvxpy as cp

        start = time.perf_counter()
        try:
            with warnings.catch_warnings():
                # cvxpy warns on inaccurate solutions; the status is reported instead
                warnings.simplefilter("ignore", UserWarning)
                self.problem.solve(solver=self.spec.solver)
        except cp.error.SolverError:
            self.solve_time += time.perf_counter() - start
            return "solver_error"
        stats = self.problem.solver_stats
        self.compile_time += float(self.problem.compilation_time or 0.0)
        self.solve_time += float(stats.solve_time if stats.solve_time is not None else 0.0)
        return str(self.problem.status)

    def solution(self, j: int):
        X = self.X[0 if len(self.X) == 1 else j].value
        gamma = self.spec.gamma if self.gamma is None else float(self.gamma.value)
        rho = float(self.rho.value) if self.rho.value is not None else None
        return 0.5 * (X + X.T), self.Y[j].value, gamma, rho


# --- numerical re-check ----------------------------------------------------------
def _residual(group, spec: LmiSpec, X, Y, gamma) -> float:
    """Largest eigenvalue over every LMI of the solution, each written as ``M <= 0``.

    Strict families include their margin (``M + eps I``); the gain bound is
    checked with the best ``mu = lmin(X)``, scaled by its size.
    """
    eps = spec.epsilon
    n = X.shape[0]
    worst = [np.max(np.linalg.eigvalsh(eps * np.eye(n) - X))]
    if spec.gain_bound is not None:
        m = Y.shape[0]
        mu = np.min(np.linalg.eigvalsh(X))
        G = np.block([[spec.gain_bound ** 2 * mu * np.eye(m), Y], [Y.T, X]])
        worst.append(np.max(np.linalg.eigvalsh(-G)) / max(1.0, np.abs(G).max()))
    for pl in group:
        M = pl.A @ X + pl.B @ Y
        worst.append(np.max(np.linalg.eigvalsh(M + M.T + 2 * spec.decay * X)) + eps)
        if spec.pole_disk is not None:
            r = spec.pole_disk
            worst.append(np.max(np.linalg.eigvalsh(np.block([[-r * X, M], [M.T, -r * X]]))) + eps)
        q, p = pl.Bw.shape[1], pl.C.shape[0]
        N = pl.C @ X + pl.D @ Y
        H = np.block([[M + M.T, pl.Bw, N.T], [pl.Bw.T, -gamma * np.eye(q), np.zeros((q, p))],
                      [N, np.zeros((p, q)), -gamma * np.eye(p)]])
        worst.append(np.max(np.linalg.eigvalsh(H)) + eps)
    return float(max(worst))


def _point_results(group, K) -> tuple[PointResult, ...]:
    out = []
    for pl in group:
        Acl = pl.A + pl.B @ K
        decay = float(-np.max(np.linalg.eigvals(Acl).real))
        out.append(PointResult(pl.label, decay, hinf_norm(Acl, pl.Bw, pl.C + pl.D @ K).value))
    return tuple(out)


# --- diagnosis -------------------------------------------------------------------
def _diagnose(scaled, spec, shared, names) -> tuple[str, str]:
    """The family whose addition first fails, and the plants that fail on their own with it."""
    order = ["decay"] + (["pole_disk"] if spec.pole_disk is not None else [])
    order += (["gain_bound"] if spec.gain_bound is not None else []) + ["bounded_real"]
    active: list[str] = []
    for fam in order:
        active.append(fam)
        status = _Problem(scaled, spec, active, shared).solve()
        if status != "optimal":
            alone = [f"{names[gi]} at {pl.label or 'plant'}" for gi, group in enumerate(scaled) for pl in group
                     if _Problem([[pl]], spec, active, False).solve() != "optimal"]
            where = (f"infeasible on their own: {', '.join(alone)}" if alone
                     else "each plant is feasible on its own, the common certificate is not")
            before = " + ".join(["certificate"] + active[:-1])
            return fam, f"adding {fam} to {before} gives status {status!r}; {where}"
    return "bounded_real", "every family passes when added one at a time; the full problem does not"


# --- the synthesis -----------------------------------------------------------------
def _scaled_groups(groups, spec):
    n, m = groups[0][0].A.shape[0], groups[0][0].B.shape[1]
    tx = np.ones(n) if spec.state_scale is None else np.asarray(spec.state_scale)
    tu = np.ones(m) if spec.input_scale is None else np.asarray(spec.input_scale)
    if tx.size != n:
        raise ConfigError("lmi.state_scale", f"must have {n} entries (one per state)", spec.state_scale)
    if tu.size != m:
        raise ConfigError("lmi.input_scale", f"must have {m} entries (one per input)", spec.input_scale)
    return [[_scale(pl, tx, tu) for pl in group] for group in groups], tx, tu


def _check_groups(groups, names):
    if len(groups) == 0:
        raise ConfigError("groups", "must contain at least one group of plants")
    if names is not None and len(names) != len(groups):
        raise ConfigError("names", f"must name every group ({len(groups)})", names)
    dims = None
    for group in groups:
        if len(group) == 0:
            raise ConfigError("groups", "every group needs at least one plant")
        for pl in group:
            if not isinstance(pl, LinearPlant):
                raise ConfigError("groups", "entries must be LinearPlant", type(pl).__name__)
            dims = dims or pl.dims
            if pl.dims != dims:
                raise ConfigError("groups", f"every plant must have the dimensions {dims}", pl.dims)


def synthesize(groups, spec: LmiSpec, *, names=None, shared_certificate: bool = False) -> list[Synthesis]:
    """Synthesise one state-feedback gain per group of plants.

    Parameters
    ----------
    groups : sequence of sequence of LinearPlant
        The plants each gain must handle (one common X per group).
    spec : LmiSpec
        Decay rate, H-infinity level, pole disk, strictness, gain bound, scaling.
    names : sequence of str, optional
        Group names for reports (default ``"group 1"``...).
    shared_certificate : bool, optional
        One X shared by every group (solved jointly): any convex blend of the
        groups' gains then meets the decay, disk and level LMIs at every plant
        that two groups share (the LMIs are affine in Y).

    Returns
    -------
    list of Synthesis
        One per group, in order. Infeasibility and solver errors are results, not exceptions.

    Raises
    ------
    ConfigError
        For malformed groups or a scaling of the wrong size.

    Examples
    --------
    >>> plant = LinearPlant([[-2.0]], [[3.0]], [[1.0]], [[1.0], [0.0]], [[0.0], [1.0]])
    >>> res = synthesize([[plant]], LmiSpec(decay=0.0, gamma=None, epsilon=1e-8))[0]
    >>> res.status, round(res.gamma, 4)   # optimal level 1/sqrt(a^2 + b^2)
    ('optimal', 0.2774)
    """
    if not isinstance(spec, LmiSpec):
        raise ConfigError("spec", "must be an LmiSpec", type(spec).__name__)
    _check_groups(groups, names)
    names = list(names) if names is not None else [f"group {j + 1}" for j in range(len(groups))]
    scaled, tx, tu = _scaled_groups(groups, spec)
    batches = [list(range(len(groups)))] if shared_certificate else [[j] for j in range(len(groups))]
    out: list[Synthesis] = []
    for batch in batches:
        out += _solve_batch([scaled[j] for j in batch], [groups[j] for j in batch], [names[j] for j in batch],
                            spec, shared_certificate, tx, tu)
    return out


def _solve_batch(scaled, groups, names, spec, shared, tx, tu) -> list[Synthesis]:
    families = ["decay", "bounded_real"] + (["pole_disk"] if spec.pole_disk is not None else [])
    families += ["gain_bound"] if spec.gain_bound is not None else []
    prob = _Problem(scaled, spec, families, shared)
    status = prob.solve()
    shared_with = tuple(names) if shared and len(names) > 1 else ()
    timing = {"solve_time_s": prob.solve_time, "compile_time_s": prob.compile_time, "n_solves": 1}
    if status != "optimal":
        family, why = _diagnose(scaled, spec, shared, names)
        return [Synthesis(nm, status, False, family, f"{nm}: status {status!r}: {why}", shared_with=shared_with,
                          **timing) for nm in names]
    out = []
    for j, nm in enumerate(names):
        Xs, Ys, gamma, rho = prob.solution(j)
        Ks = Ys @ np.linalg.inv(Xs)
        K = tu[:, None] * Ks / tx[None, :]
        X = tx[:, None] * Xs * tx[None, :]
        gnorm = float(np.linalg.norm(Ks, 2))
        points = _point_results(groups[j], K)
        res = _residual(scaled[j], spec, Xs, Ys, gamma)
        tol = 1e-6 * max(1.0, float(np.abs(Xs).max()))
        # the certificate promises these figures for K = Y X^-1: recompute them without LMIs
        broken = [pr.label or "plant" for pr in points
                  if pr.decay < spec.decay * (1 - VERIFY_RTOL) - 1e-9 or pr.hinf > gamma * (1 + VERIFY_RTOL)]
        if res > tol:
            ok, msg = False, f"{nm}: solver status optimal but the re-checked LMI residual {res:.3g} > {tol:.3g}"
        elif broken:
            ok, msg = False, (f"{nm}: the LMIs hold but K = Y X^-1 (||K~|| = {gnorm:.3g}, cond X~ = "
                              f"{np.linalg.cond(Xs):.3g}) misses the certified decay or level at "
                              f"{', '.join(broken)}: an ill-conditioned certificate; bound the gain")
        else:
            ok, msg = True, f"{nm}: certified: gamma = {gamma:.6g}, decay = {spec.decay:g}, ||K~|| = {gnorm:.4g}"
        out.append(Synthesis(nm, status, ok, None if ok else "certificate", msg, K=K, X=X, gamma=gamma,
                             decay=spec.decay, rho=rho if spec.gamma is not None else None,
                             kappa=spec.gain_bound, gain_norm_scaled=gnorm, residual=res,
                             points=points, shared_with=shared_with, **timing))
    return out
