"""Rate-bounded state-feedback synthesis with a parameter-dependent Lyapunov function (``pdlf``).

For the plants ``x' = A(sigma, sigma_dot) x + B u + Bw d``, ``z = C x + D u`` on a sweep grid, find
``X(sigma) = sum_i f_i(sigma) X_i`` and ``Y(sigma) = sum_i f_i(sigma) Y_i`` such that at every grid
point and both rate vertices ``s = +-1`` (``A_s = A + s nu A_rate``, ``dX = sum_i f_i' X_i``)::

    certificate    X >= eps I
    bounded_real   [[He(A_s X + B Y) - s nu dX, Bw, (C X + D Y)^T],
                    [Bw^T, -gamma I, 0], [C X + D Y, 0, -gamma I]] <= -eps I
    decay          He(A_s X + B Y) - s nu dX + 2 lambda X <= -eps I
    pole_disk      [[-r X, A X + B Y], [(.)^T, -r X]] <= -eps I          (frozen poles in |s| < r)
    gain_bound     X >= mu_k I, [[kappa^2 mu_k I, Y], [Y^T, X]] >= 0      (||K~(sigma_k)|| <= kappa)

and fly ``K(sigma) = Y(sigma) X(sigma)^-1``. With ``V = x^T X(sigma)^-1 x``,
``dV/dt = -x^T X^-1 (..) X^-1 x`` and ``d(X^-1)/dt = -X^-1 sigma_dot dX X^-1``: the inequalities
give ``||z||_2 <= gamma ||d||_2`` and decay ``lambda`` for every sweep through the grid points with
``|sigma_dot| <= nu``. Objectives as in :mod:`lpv.synthesis.lmi`: ``gamma=None`` minimises gamma; a
fixed gamma minimises ``rho`` with ``[[rho I, Y], [Y^T, X]] >= 0`` at every point (the least
effort).

Limits: ``nu = 0`` with one free matrix per point (:func:`lpv.gridded.pointwise_basis`) decouples
into the frozen-point syntheses (the worst frozen optimal gamma); a constant basis is the common-X
synthesis of a one-region regional design on the same points.

Certification (as the regional design): status ``optimal``, every LMI recomputed with NumPy at the
solution (largest eigenvalue < 0), and at every grid point the frozen closed loop of
``K = Y X^-1`` recomputed without LMIs (decay and H-infinity norm against the spec). Scaling: the
LMIs are built for ``x = T_x x~``, ``u = T_u u~`` (``d``, ``z``, ``gamma`` unscaled); results are in
physical units.
"""

from __future__ import annotations

import copy
import warnings
from dataclasses import dataclass, field
from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import Field, field_validator

from lpv.analysis.hinf import hinf_norm
from lpv.gridded import Basis
from lpv.specs import LmiSpec
from lpv.synthesis.lmi_problem import FAMILIES, solver_options
from safeio.description import Spec
from safeio.errors import ConfigError

__all__ = [
    "FAMILIES",
    "GriddedPlant",
    "PdlfOptions",
    "PdlfResult",
    "active_families",
    "certify_pdlf",
    "synthesize_pdlf",
]

#: Relative tolerance of the recomputed decay and H-infinity norm against the certificate.
VERIFY_RTOL = 1e-4


@dataclass(frozen=True)
class GriddedPlant:
    """Open-loop design plants on a grid (one state realisation), with the certificate's basis.

    Attributes
    ----------
    grid : ndarray (N,)
    A, B, Bw, C, D : ndarray
        Shapes (N, n, n), (N, n, m), (N, n, q), (N, p, n), (N, p, m).
    basis : Basis
    rate_bound : float
        nu [grid unit / s], >= 0.
    A_rate : ndarray or None
        ``dA / d sigma_dot`` (N, n, n).
    notes : tuple of str
    """

    grid: np.ndarray
    A: np.ndarray
    B: np.ndarray
    Bw: np.ndarray
    C: np.ndarray
    D: np.ndarray
    basis: Basis
    rate_bound: float = 0.0
    A_rate: np.ndarray | None = None
    notes: tuple[str, ...] = ()

    def __post_init__(self):
        from lpv.gridded import GriddedLPV

        # the shared checks (grid, A, Bw, C, basis, rate bound, A_rate) of the d -> z system
        GriddedLPV(
            self.grid,
            self.A,
            self.Bw,
            self.C,
            np.zeros((np.shape(self.C)[0], np.shape(self.C)[1], np.shape(self.Bw)[2])),
            self.basis,
            self.rate_bound,
            self.A_rate,
        )
        N, n, m = np.shape(self.B)[0], np.shape(self.A)[1], np.shape(self.B)[-1]
        B, D = np.asarray(self.B, dtype=float), np.asarray(self.D, dtype=float)
        if B.shape != (N, n, m) or B.shape[0] != np.size(self.grid) or not np.all(np.isfinite(B)):
            raise ConfigError(
                "B", f"must be finite with shape ({np.size(self.grid)}, {n}, m)", B.shape
            )
        if D.shape != (N, np.shape(self.C)[1], m) or not np.all(np.isfinite(D)):
            raise ConfigError(
                "D", f"must be finite with shape {(N, np.shape(self.C)[1], m)}", D.shape
            )
        for name in ("grid", "A", "Bw", "C"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=float))
        object.__setattr__(self, "B", B)
        object.__setattr__(self, "D", D)
        object.__setattr__(self, "rate_bound", float(self.rate_bound))
        if self.A_rate is not None:
            object.__setattr__(self, "A_rate", np.asarray(self.A_rate, dtype=float))

    @property
    def dims(self):
        """(N, n states, m inputs, q disturbances, p outputs)."""
        return self.grid.size, self.A.shape[1], self.B.shape[2], self.Bw.shape[2], self.C.shape[1]

    @property
    def rate_signs(self):
        moves = self.rate_bound > 0 and (np.any(self.basis.derivatives) or self.A_rate is not None)
        return (1.0, -1.0) if moves else (0.0,)

    def vertex_A(self, k, sign):
        if self.A_rate is None or sign == 0.0:
            return self.A[k]
        return self.A[k] + sign * self.rate_bound * self.A_rate[k]


def _lmi_field(name: str, default, description: str | None = None):
    """The declaration of :class:`lpv.specs.LmiSpec`'s field ``name`` (its bounds and unit), with
    another default (and description)."""
    info = copy.copy(LmiSpec.model_fields[name])
    info.default = default
    if description is not None:
        info.description = description
    return info


_Positive = Annotated[float, Field(gt=0.0)]


class PdlfOptions(Spec):
    """What the synthesis must certify.

    As :class:`lpv.synthesis.lmi.LmiSpec`, on the scaled problem.

    The bounds are :class:`~lpv.specs.LmiSpec`'s; a bad value raises
    :class:`~safeio.errors.ConfigError` on ``pdlf.<field>`` stating its range.
    """

    prefix: ClassVar[str] = "pdlf"

    decay: float = _lmi_field("decay", 0.0)
    gamma: float | None = _lmi_field("gamma", None)
    epsilon: float = _lmi_field("epsilon", 1e-6)
    pole_disk: float | None = _lmi_field(
        "pole_disk", None, "radius of the disk |s| < r holding every frozen pole; None: off [rad/s]"
    )
    gain_bound: float | None = _lmi_field(
        "gain_bound", None, "bound kappa on the scaled gain norm ||K~(sigma_k)||; None: off [-]"
    )
    state_scale: tuple[_Positive, ...] | None = _lmi_field(
        "state_scale", None, "diagonal of T_x, one entry per state; None: ones [state units]"
    )
    input_scale: tuple[_Positive, ...] | None = _lmi_field(
        "input_scale", None, "diagonal of T_u, one entry per input; None: ones [input units]"
    )
    solver: Literal["CLARABEL", "SCS"] = _lmi_field(
        "solver", "CLARABEL", "conic solver called through cvxpy [-]"
    )

    @field_validator("solver", mode="before")
    @classmethod
    def _upper(cls, value):
        return value.upper() if isinstance(value, str) else value

    @field_validator("state_scale", "input_scale", mode="before")
    @classmethod
    def _flat(cls, value):
        if isinstance(value, np.ndarray):
            value = value.ravel().tolist()
        if isinstance(value, (list, tuple)) and len(value) == 0:
            raise ValueError("must have one entry per state or input, or be None")
        return value

    def as_dict(self) -> dict:
        return {
            k: getattr(self, k)
            for k in (
                "decay",
                "gamma",
                "epsilon",
                "pole_disk",
                "gain_bound",
                "state_scale",
                "input_scale",
                "solver",
            )
        }


@dataclass(frozen=True)
class PdlfResult:
    """Outcome of a pdlf synthesis (physical units).

    Attributes
    ----------
    status, certified, message
        cvxpy status; certified as described in the module; one sentence.
    family : str or None
        For an infeasible problem, the constraint family (:data:`FAMILIES`) whose addition made it
        so.
    gamma : float or None
        The certified level (the spec's when fixed).
    X, Y : tuple of ndarray
        ``X_i`` (n, n) and ``Y_i`` (m, n).
    K : ndarray or None
        ``K(sigma_k) = Y(sigma_k) X(sigma_k)^-1`` at every grid point (N, m, n), for
        ``du = +K x`` (``A + B K``; python-control's gain is ``-K``).
    decay, hinf : ndarray or None
        Recomputed frozen closed-loop decay rates [1/s] and H-infinity norms at the grid points.
    residual : float or None
        Largest eigenvalue over every LMI (NumPy, scaled problem).
    compile_time_s, solve_time_s : float
    rho : float or None
        The least effort bound: ``[[rho I, Y], [Y^T, X]] >= 0`` at every point.
    options : PdlfOptions
        The options the synthesis ran with.
    X_lmi, Y_lmi : tuple of ndarray
        The solver's ``X~_i``, ``Y~_i`` of the scaled LMIs (what :func:`certify_pdlf` judges and
        the design cache stores).
    """

    status: str
    certified: bool
    message: str
    gamma: float | None = None
    family: str | None = None
    X: tuple = ()
    Y: tuple = ()
    K: np.ndarray | None = None
    decay: np.ndarray | None = None
    hinf: np.ndarray | None = None
    residual: float | None = None
    rho: float | None = None
    compile_time_s: float = 0.0
    solve_time_s: float = 0.0
    options: PdlfOptions = field(default_factory=PdlfOptions)
    X_lmi: tuple = ()
    Y_lmi: tuple = ()

    def gain(self, basis_values) -> np.ndarray:
        """``K = Y(sigma) X(sigma)^-1`` for one row of basis values (``f_i(sigma)``)."""
        f = np.ravel(basis_values)
        Xs = sum(fi * Xi for fi, Xi in zip(f, self.X))
        Ys = sum(fi * Yi for fi, Yi in zip(f, self.Y))
        return np.linalg.solve(Xs.T, Ys.T).T

    def as_dict(self) -> dict:
        def arr(a):
            """Nested lists with None where a value is not finite.

            As an unstable point's H-inf norm.
            """
            if a is None:
                return None
            a = np.asarray(a, dtype=float)
            out = a.astype(object)
            out[~np.isfinite(a)] = None
            return out.tolist()

        return {
            "status": self.status,
            "certified": self.certified,
            "family": self.family,
            "message": self.message,
            "gamma": self.gamma,
            "rho": self.rho,
            "X": [Xi.tolist() for Xi in self.X],
            "Y": [Yi.tolist() for Yi in self.Y],
            "K": arr(self.K),
            "decay": arr(self.decay),
            "hinf": arr(self.hinf),
            "residual": self.residual,
            "compile_time_s": self.compile_time_s,
            "solve_time_s": self.solve_time_s,
            "options": self.options.as_dict(),
        }


def _sym(M):
    return 0.5 * (M + M.T)


def _lmis(plant, Xs, Ys, gamma, rho, opts, families, cp=None):
    """Every LMI matrix (cvxpy expressions, or NumPy arrays when ``cp`` is None) with its sign.

    ``(family, M, +1)`` asks ``M > 0``, ``(family, M, -1)`` asks ``M < 0`` (strict: the solve adds
    the margin eps); the ``effort`` bound ``[[rho I, Y], [Y^T, X]] >= 0`` is not strict.
    """
    bmat = np.block if cp is None else cp.bmat
    N, _n, m, q, p = plant.dims
    out = []
    for k in range(N):
        f, df = plant.basis.values[k], plant.basis.derivatives[k]
        X = sum(float(fi) * Xi for fi, Xi in zip(f, Xs) if fi != 0.0)
        dX = sum(float(fi) * Xi for fi, Xi in zip(df, Xs) if fi != 0.0)
        Y = sum(float(fi) * Yi for fi, Yi in zip(f, Ys) if fi != 0.0)
        out.append(("certificate", X, 1))
        B, Bw, C, D = plant.B[k], plant.Bw[k], plant.C[k], plant.D[k]
        for s in plant.rate_signs:
            AXBY = plant.vertex_A(k, s) @ X + B @ Y
            He = AXBY + AXBY.T
            if s != 0.0 and not isinstance(dX, int):
                He = He - s * plant.rate_bound * dX
            if "decay" in families:
                out.append(("decay", He + 2.0 * opts.decay * X, -1))
            if "bounded_real" in families:
                CXDY = C @ X + D @ Y
                M = bmat(
                    [
                        [He, Bw, CXDY.T],
                        [Bw.T, -gamma * np.eye(q), np.zeros((q, p))],
                        [CXDY, np.zeros((p, q)), -gamma * np.eye(p)],
                    ]
                )
                out.append(("bounded_real", M, -1))
        if "pole_disk" in families:
            AXBY = plant.A[k] @ X + B @ Y
            r = opts.pole_disk
            out.append(("pole_disk", bmat([[-r * X, AXBY], [AXBY.T, -r * X]]), -1))
        if rho is not None:
            out.append(("effort", bmat([[rho * np.eye(m), Y], [Y.T, X]]), 1))
    return out


def _problem(scaled, opts, families, cp, *, objective: bool):
    """The cvxpy problem of the given constraint families.

    A feasibility problem without the objective.
    """
    N, n, m, _q, _p = scaled.dims
    k_basis = scaled.basis.size
    Xv = [cp.Variable((n, n), symmetric=True, name=f"X{i}") for i in range(k_basis)]
    Yv = [cp.Variable((m, n), name=f"Y{i}") for i in range(k_basis)]
    gamma = cp.Variable(nonneg=True, name="gamma") if opts.gamma is None else opts.gamma
    rho = cp.Variable(nonneg=True, name="rho") if opts.gamma is not None and objective else None
    cons = []
    for family, M, sense in _lmis(scaled, Xv, Yv, gamma, rho, opts, families, cp):
        margin = 0.0 if family == "effort" else opts.epsilon * np.eye(M.shape[0])
        cons.append(_sym(M) >> margin if sense > 0 else _sym(M) << -margin)
    if "gain_bound" in families:
        mu = cp.Variable(
            N, nonneg=True, name="mu"
        )  # one per point: X_k >= mu_k I is exact for any mu_k > 0
        for k in range(N):
            f = scaled.basis.values[k]
            X = sum(float(fi) * Xi for fi, Xi in zip(f, Xv) if fi != 0.0)
            Y = sum(float(fi) * Yi for fi, Yi in zip(f, Yv) if fi != 0.0)
            cons += [
                X >> mu[k] * np.eye(n),
                _sym(cp.bmat([[opts.gain_bound**2 * mu[k] * np.eye(m), Y], [Y.T, X]])) >> 0,
            ]
        cons.append(mu >= opts.epsilon)
    if not objective:
        goal = 0
    else:
        goal = gamma if opts.gamma is None else rho
    return cp.Problem(cp.Minimize(goal), cons), Xv, Yv, gamma, rho


def _solve(problem, solver, cp) -> str:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            problem.solve(solver=solver, **solver_options(solver))
        return str(problem.status)
    except cp.error.SolverError:
        return "solver_error"


def _diagnose(scaled, opts, families, cp) -> str | None:
    """The first family (in :data:`FAMILIES` order) whose addition makes the LMIs infeasible."""
    for j in range(1, len(families) + 1):
        problem = _problem(scaled, opts, families[:j], cp, objective=False)[0]
        if _solve(problem, opts.solver, cp).startswith("infeasible"):
            return families[j - 1]
    return None


def synthesize_pdlf(plant: GriddedPlant, options: PdlfOptions | None = None) -> PdlfResult:
    """Rate-bounded state-feedback synthesis; never raises on infeasibility (the status says so).

    Parameters
    ----------
    plant : GriddedPlant
        The design models on the grid.
    options : PdlfOptions, optional
        Level, decay, margins, scaling and solver (default :class:`PdlfOptions`).

    Returns
    -------
    PdlfResult
        The outcome, certified or not.
    """
    import cvxpy as cp

    opts = PdlfOptions() if options is None else options
    scaled, _tx, _tu = _scaled_plant(plant, opts)
    families = active_families(opts)
    problem, Xv, Yv, gamma, rho = _problem(scaled, opts, families, cp, objective=True)
    status = _solve(problem, opts.solver, cp)
    compile_time = float(problem.compilation_time or 0.0)
    solve_time = float(problem.solver_stats.solve_time or 0.0) if problem.solver_stats else 0.0
    if status == "solver_error":
        return PdlfResult(
            "solver_error",
            False,
            f"{opts.solver} failed on the pdlf LMIs",
            options=opts,
            compile_time_s=compile_time,
            solve_time_s=solve_time,
        )
    if status not in ("optimal", "optimal_inaccurate") or Xv[0].value is None:
        family = _diagnose(scaled, opts, families, cp) if status.startswith("infeasible") else None
        where = f"; infeasible once the {family} constraints are added" if family else ""
        return PdlfResult(
            status,
            False,
            f"no design: {opts.solver} status {status}{where}",
            family=family,
            compile_time_s=compile_time,
            solve_time_s=solve_time,
            options=opts,
        )
    return certify_pdlf(
        plant,
        opts,
        status,
        [_sym(Xi.value) for Xi in Xv],
        [Yi.value for Yi in Yv],
        float(gamma.value) if opts.gamma is None else opts.gamma,
        None if rho is None else float(rho.value),
        compile_time_s=compile_time,
        solve_time_s=solve_time,
    )


def _scaled_plant(plant: GriddedPlant, opts: PdlfOptions):
    """The plant in the LMIs' coordinates ``x = T_x x~``, ``u = T_u u~``, and ``T_x``, ``T_u``."""
    _N, n, m, _q, _p = plant.dims
    if np.any(~np.any(plant.basis.values, axis=1)):
        raise ConfigError(
            "basis", "every function vanishes at some grid point, so X there is 0, never > 0"
        )
    tx = np.ones(n) if opts.state_scale is None else np.asarray(opts.state_scale, dtype=float)
    tu = np.ones(m) if opts.input_scale is None else np.asarray(opts.input_scale, dtype=float)
    if tx.size != n or tu.size != m:
        raise ConfigError(
            "pdlf.state_scale", f"needs {n} state and {m} input scales", (tx.size, tu.size)
        )
    scaled = GriddedPlant(
        plant.grid,
        plant.A / tx[None, :, None] * tx[None, None, :],
        plant.B / tx[None, :, None] * tu[None, None, :],
        plant.Bw / tx[None, :, None],
        plant.C * tx[None, None, :],
        plant.D * tu[None, None, :],
        plant.basis,
        plant.rate_bound,
        None if plant.A_rate is None else plant.A_rate / tx[None, :, None] * tx[None, None, :],
    )
    return scaled, tx, tu


def active_families(opts: PdlfOptions) -> list[str]:
    """The constraint families (:data:`FAMILIES` order) the options ask for.

    Parameters
    ----------
    opts : PdlfOptions
        The synthesis options.

    Returns
    -------
    list of str
        ``certificate`` and ``bounded_real`` always; ``decay`` for a positive decay rate,
        ``pole_disk`` and ``gain_bound`` when given.
    """
    return [
        f
        for f in FAMILIES
        if f in ("certificate", "bounded_real")
        or (f == "decay" and opts.decay > 0)
        or (f == "pole_disk" and opts.pole_disk is not None)
        or (f == "gain_bound" and opts.gain_bound is not None)
    ]


def certify_pdlf(
    plant: GriddedPlant,
    options: PdlfOptions,
    status: str,
    X_lmi,
    Y_lmi,
    gamma: float,
    rho: float | None,
    *,
    compile_time_s: float = 0.0,
    solve_time_s: float = 0.0,
) -> PdlfResult:
    """The verdict on a solution of the pdlf LMIs, recomputed with NumPy (module docstring).

    A fresh synthesis (:func:`synthesize_pdlf`) and a design read back from the design cache
    (:mod:`lpv.synthesis.pdlf_entry`) are judged by this one function: every LMI of the active
    families at the solution (largest eigenvalue < 0, scaled problem), then at every grid point
    the frozen closed loop of ``K = Y X^-1`` (decay rate and H-infinity norm against the options,
    :data:`VERIFY_RTOL`).

    Parameters
    ----------
    plant : GriddedPlant
        The design models on the grid (physical units).
    options : PdlfOptions
        The options the solution was solved for.
    status : str
        The solver's status; only ``optimal`` certifies.
    X_lmi, Y_lmi : sequence of ndarray
        The solver's ``X~_i`` (n, n) and ``Y~_i`` (m, n), in the LMIs' scaled coordinates.
    gamma : float
        The level solved for [-].
    rho : float or None
        The effort bound of a fixed-level solve [-] (not part of the certificate).
    compile_time_s, solve_time_s : float, optional
        cvxpy's compilation and the solver's wall times of the solve [s].

    Returns
    -------
    PdlfResult
        ``X_i``, ``Y_i`` in physical units, ``K`` and the frozen figures at the grid points, the
        largest LMI eigenvalue and the verdict.
    """
    opts = options
    N = plant.grid.size
    scaled, tx, tu = _scaled_plant(plant, opts)
    Xs = [np.asarray(Xi, dtype=float) for Xi in X_lmi]
    Ys = [np.asarray(Yi, dtype=float) for Yi in Y_lmi]
    g, r_val = float(gamma), rho
    residual = -np.inf
    for family, M, sense in _lmis(scaled, Xs, Ys, g, r_val, opts, active_families(opts)):
        if family != "effort":
            eig = np.linalg.eigvalsh(_sym(M))
            residual = max(residual, float(-eig[0] if sense > 0 else eig[-1]))
    X_phys = tuple(Xi * tx[:, None] * tx[None, :] for Xi in Xs)
    Y_phys = tuple(Yi * tu[:, None] * tx[None, :] for Yi in Ys)
    result = PdlfResult(
        status,
        False,
        "",
        g,
        X=X_phys,
        Y=Y_phys,
        residual=residual,
        rho=r_val,
        compile_time_s=compile_time_s,
        solve_time_s=solve_time_s,
        options=opts,
    )
    K = np.array([result.gain(plant.basis.values[k]) for k in range(N)])
    decay = np.array(
        [-np.max(np.linalg.eigvals(plant.A[k] + plant.B[k] @ K[k]).real) for k in range(N)]
    )
    hinf = np.array(
        [
            hinf_norm(
                plant.A[k] + plant.B[k] @ K[k], plant.Bw[k], plant.C[k] + plant.D[k] @ K[k]
            ).value
            for k in range(N)
        ]
    )
    bad = [
        f"{plant.grid[k]:g}"
        for k in range(N)
        if decay[k] < opts.decay * (1 - VERIFY_RTOL) - 1e-9 or hinf[k] > g * (1 + VERIFY_RTOL)
    ]
    certified = status == "optimal" and residual < 0 and not bad
    if certified:
        message = (
            f"certified: gamma {g:.6g}, decay {opts.decay:g} for |sigma_dot| <= "
            f"{plant.rate_bound:g}"
        )
    elif bad:
        message = f"not certified: K = Y X^-1 misses the spec at the frozen points {', '.join(bad)}"
    else:
        message = f"not certified: status {status}, largest LMI eigenvalue {residual:.3g} (NumPy)"
    return PdlfResult(
        status,
        certified,
        message,
        g,
        X=X_phys,
        Y=Y_phys,
        K=K,
        decay=decay,
        hinf=hinf,
        residual=residual,
        rho=r_val,
        compile_time_s=compile_time_s,
        solve_time_s=solve_time_s,
        options=opts,
        X_lmi=tuple(Xs),
        Y_lmi=tuple(Ys),
    )
