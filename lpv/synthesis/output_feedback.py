"""Rate-bounded induced-L2 output-feedback synthesis on a grid (``lpv.synthesize``).

The problem is that of Wu, Yang, Packard and Becker (IJRNC 1996) and Wu's thesis: for the gridded
generalised plant of :class:`lpv.generalized_plant.GriddedPlant` find a full-order controller
``x_K' = A_K(sigma, sigma_dot) x_K + B_K(sigma) y``, ``u = C_K(sigma) x_K + D_K(sigma) y`` and the
least ``gamma`` with ``||z||_2 <= gamma ||w||_2`` from rest for every trajectory with
``|sigma_dot| <= nu``. It is solved in the linearising change of variables of Scherer, Gahinet
and Chilali with the parameter-dependent Lyapunov matrices of Wu (Apkarian and Adams' form of the
derivative terms). With

    X(sigma) = sum_i f_i(sigma) X_i,   Y(sigma) = sum_j g_j(sigma) Y_j,
    X' = s nu sum_i f_i'(sigma) X_i,   Y' = s nu sum_j g_j'(sigma) Y_j      (s = +-1),

the LMIs at every grid point ``sigma_k`` and rate vertex ``s`` are (``A = A(sigma_k, s nu)``)::

    [[A Y + Y A^T + B2 Ch + Ch^T B2^T - Y',  *,                                   *,      *     ],
     [Ah_s + (A + B2 Dh C2)^T,  X A + A^T X + Bh C2 + C2^T Bh^T + X',             *,      *     ],
     [(B1 + B2 Dh D21)^T,       (X B1 + Bh D21)^T,                          -gamma I,     *     ],
     [C1 Y + D12 Ch,            C1 + D12 Dh C2,                D11 + D12 Dh D21,   -gamma I]] < 0,

    [[Y, I], [I, X]] > 0,     X <= x_bound I,   Y <= x_bound I,

with the free matrices ``Bh, Ch, Dh`` per grid point and ``Ah_s`` per grid point and rate vertex;
``gamma`` is minimised. For fixed ``X, Y`` and their rates the existence of the free matrices is
the pair of conditions of Wu's theorem (the elimination lemma), so the optimum is Wu's. ``D11``
may be nonzero; ``D22 = 0`` is required (absorb a nonzero ``D22`` into the controller first).

Rate-unbounded special case: with constant bases (one function equal to one for both ``X`` and
``Y``) the derivative terms vanish, one vertex is imposed, and the controller and certificate hold
for every rate (``rate_bound=math.inf``); a plant whose ``A`` depends on the rate has no
rate-unbounded problem.

Back-off: ``back_off=b > 0`` re-solves with ``gamma <= (1 + b) gamma_min`` maximising the
smallest eigenvalue ``t`` of ``[[Y, I], [I, X]]``, which keeps ``X - Y^-1`` away from singular
and so the reconstruction well conditioned (LPVTools' ``BackOffFactor`` does the same).

Reconstruction (``M = I``, ``N = I - X Y``, invertible since ``X - Y^-1 > 0``), at each grid
point and rate vertex::

    D_K = Dh,    C_K = Ch - D_K C2 Y,    B_K = N^-1 (Bh - X B2 D_K),
    A_K = N^-1 (Ah_s + X Y' - X (A + B2 D_K C2) Y - N B_K C2 Y - X B2 C_K),

so ``A_K`` is affine in ``sigma_dot`` (``A_K = A_K0 + sigma_dot A_K,rate``) and the closed loop's
Lyapunov matrix is ``P = [[X, N], [N^T, Y X Y - Y]]``. The controller is a
:class:`~lpv.gridded.GriddedLPV` ``y -> u`` whose ``A_rate`` carries the rate term; between grid
points its matrices are interpolated linearly, as :meth:`GriddedLPV.interpolated` states.

Re-check (NumPy, independent of cvxpy): the largest eigenvalue of every synthesis LMI at the
returned matrices, and ``gamma_certified``, the least level the closed loop proves with ``P`` (its
bounded-real LMI, :func:`lpv.analysis.rate_bounded.lmi_matrix`, at every grid point and vertex, by
:func:`lpv.analysis.rate_bounded.required_gamma`). Only a solver status ``optimal``, a finite
``gamma_certified`` within 1e-3 of the level solved for, and a stable frozen closed loop at every
grid point certify.

Numerical care: the LMIs are solved for the balanced state ``x = T x~`` (diagonal ``T``,
:func:`lpv.analysis.rate_bounded.state_scaling`); ``w``, ``u``, ``z``, ``y`` and so ``gamma`` and
the controller are not scaled. ``X`` and ``Y`` are bounded by ``x_bound`` (scaled coordinates), so
directions in which they could grow without bound (weight states the controls do not reach) do not
break the solver; the result says whether the bound is active.

Units: ``sigma`` in the plant's parameter unit, ``nu`` in that unit per second.
"""

from __future__ import annotations

import math
import time
import warnings

import numpy as np

from lpv.analysis.rate_bounded import SOLVERS
from lpv.generalized_plant import GriddedPlant
from lpv.gridded import Basis, GriddedLPV
from lpv.synthesis.lmi_problem import solver_options
from lpv.synthesis.of_controller import (
    _combine,
    _distinct_points,
    _io_scaled,
    _scaled_blocks,
    _synthesis_matrix,
    _vertex_A,
    closed_loop,
    closed_loop_certificate,
    io_scaling,
    plant_state_scaling,
)
from lpv.synthesis.of_result import (
    CERTIFY_RTOL,
    OutputFeedbackResult,
    result_from_solution,
)
from safeio.errors import ConfigError

__all__ = [
    "CERTIFY_RTOL",
    "OutputFeedbackResult",
    "closed_loop",
    "closed_loop_certificate",
    "result_from_solution",
    "synthesize",
]

#: Default bound on the eigenvalues of X and Y (scaled coordinates)
X_BOUND = 1e4
#: Clarabel's "almost solved" tolerances: the least gamma is approached where X - Y^-1 turns
#: singular, and there the duality gap can stall near 1e-4 relative; such a solve is reported
#: ``optimal_inaccurate`` with its iterate (the back-off re-solve and the re-check certify)
SYNTHESIS_TOLERANCES = {
    "CLARABEL": {"reduced_tol_gap_rel": 1e-3, "reduced_tol_gap_abs": 1e-3, "reduced_tol_feas": 1e-6}
}
#: Weight of the mean eigenvalue of X and Y in the first solve's objective: it keeps them finite
#: where the least gamma is approached only as they grow without bound
REGULARISATION = 1e-5


def _check_inputs(plant, n_meas, n_ctrl, basis_X, basis_Y, rate_bound, back_off, x_bound, epsilon):
    if isinstance(plant, GriddedLPV):
        if n_meas is None or n_ctrl is None:
            raise ConfigError(
                "n_meas", "and n_ctrl are needed with a GriddedLPV plant", (n_meas, n_ctrl)
            )
        plant = GriddedPlant(plant, n_meas, n_ctrl)
    elif not isinstance(plant, GriddedPlant):
        raise ConfigError("plant", "must be a GriddedPlant or a GriddedLPV", type(plant).__name__)
    for name, given, own in (("n_meas", n_meas, plant.n_meas), ("n_ctrl", n_ctrl, plant.n_ctrl)):
        if given is not None and given != own:
            plant = GriddedPlant(
                plant.system,
                n_meas if n_meas is not None else plant.n_meas,
                n_ctrl if n_ctrl is not None else plant.n_ctrl,
            )
            break
    N = plant.system.grid.size
    bases = []
    for name, basis in (("basis_X", basis_X), ("basis_Y", basis_Y)):
        basis = plant.system.basis if basis is None else basis
        if not isinstance(basis, Basis):
            raise ConfigError(name, "must be a Basis", type(basis).__name__)
        if basis.values.shape[0] != N:
            raise ConfigError(name, f"must have one row per grid point ({N})", basis.values.shape)
        if not np.all(np.any(basis.values, axis=1)):
            raise ConfigError(
                name, "every function vanishes at some grid point, so the matrix there is 0"
            )
        bases.append(basis)
    nu = plant.system.rate_bound if rate_bound is None else rate_bound
    try:
        nu = float(nu)
    except (TypeError, ValueError):
        raise ConfigError(
            "rate_bound", "must be a number >= 0 [unit/s] or inf", rate_bound
        ) from None
    if math.isnan(nu) or nu < 0:
        raise ConfigError("rate_bound", "must be >= 0 [unit/s] or inf (rate-unbounded)", rate_bound)
    if math.isinf(nu):
        moving = [name for name, b in zip(("basis_X", "basis_Y"), bases) if np.any(b.derivatives)]
        if moving:
            raise ConfigError(
                moving[0], "must be constant for a rate-unbounded synthesis (rate_bound inf)"
            )
        if plant.system.A_rate is not None:
            raise ConfigError("rate_bound", "must be finite: the plant's A depends on the rate", nu)
    for name, value, lo, hi in (
        ("back_off", back_off, 0.0, 1.0),
        ("x_bound", x_bound, 1.0, 1e12),
        ("epsilon", epsilon, 1e-14, 1e-3),
    ):
        try:
            ok = lo <= float(value) <= hi
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ConfigError(name, f"must be a number in [{lo:g}, {hi:g}]", value)
    if np.any(plant.blocks()["D22"]):
        raise ConfigError(
            "D22",
            "must be 0 (the synthesis assumes a strictly proper u -> y; absorb D22 "
            "into the controller first)",
            float(np.max(np.abs(plant.blocks()["D22"]))),
        )
    return plant, bases[0], bases[1], nu


def _diagnose(plant: GriddedPlant) -> str:
    """Why no controller can exist, where a frozen point already says so (PBH tests)."""
    b = plant.blocks()
    for k, sigma in enumerate(plant.system.grid):
        A, B2, C2 = b["A"][k], b["B2"][k], b["C2"][k]
        for lam in np.linalg.eigvals(A):
            if lam.real < 0:
                continue
            M = A - lam * np.eye(A.shape[0])
            if (
                np.linalg.matrix_rank(np.hstack([M, B2]), tol=1e-9 * max(1.0, np.abs(M).max()))
                < A.shape[0]
            ):
                return f"(A, B2) is not stabilisable at sigma = {sigma:g} (mode {lam:.4g})"
            if (
                np.linalg.matrix_rank(np.vstack([M, C2]), tol=1e-9 * max(1.0, np.abs(M).max()))
                < A.shape[0]
            ):
                return f"(C2, A) is not detectable at sigma = {sigma:g} (mode {lam:.4g})"
    return ""


def _solve(problem, solver):
    import cvxpy as cp

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            problem.solve(
                solver=solver, **solver_options(solver), **SYNTHESIS_TOLERANCES.get(solver, {})
            )
        return str(problem.status)
    except cp.error.SolverError:
        return "solver_error"


def _null(M: np.ndarray) -> np.ndarray:
    import scipy.linalg

    Z = scipy.linalg.null_space(M, rcond=1e-10)
    Z[np.abs(Z) < 1e-12] = 0.0  # round-off entries would only widen the solver's data range
    return Z


def _projected_matrices(blocks, k, sign, nu, X, dX, Y, dY, gamma, bmat, eye):
    """Wu's two conditions at point k, vertex ``sign``: the LMI projected on ker [B2^T D12^T] (Y)
    and on ker [C2 D21] (X), with ``gamma`` a variable or a number."""
    A = _vertex_A(blocks, k, sign, nu)
    B1, B2, C1, C2 = (blocks[m][k] for m in ("B1", "B2", "C1", "C2"))
    D11, D12, D21 = (blocks[m][k] for m in ("D11", "D12", "D21"))
    nw, nz = B1.shape[1], C1.shape[0]
    rate = sign * nu if sign != 0.0 else 0.0
    NY = _null(np.hstack([B2.T, D12.T]))
    NX = _null(np.hstack([C2, D21]))
    top_Y = A @ Y + Y @ A.T
    top_X = A.T @ X + X @ A
    if rate != 0.0:
        if not isinstance(dY, int):
            top_Y = top_Y - rate * dY
        if not isinstance(dX, int):
            top_X = top_X + rate * dX
    out = []
    for top, left, right, Nm, D, p, q in (
        (top_Y, Y @ C1.T, B1, NY, D11, nz, nw),
        (top_X, X @ B1, C1.T, NX, D11.T, nw, nz),
    ):
        M = bmat(
            [[top, left, right], [left.T, -gamma * eye(p), D], [right.T, D.T, -gamma * eye(q)]]
        )
        W = np.block([[Nm, np.zeros((Nm.shape[0], q))], [np.zeros((q, Nm.shape[1])), np.eye(q)]])
        R = W.T @ M @ W
        out.append(0.5 * (R + R.T))
    return out


def synthesize(
    plant,
    n_meas: int | None = None,
    n_ctrl: int | None = None,
    basis_X: Basis | None = None,
    basis_Y: Basis | None = None,
    rate_bound: float | None = None,
    *,
    back_off: float = 0.0,
    x_bound: float = X_BOUND,
    solver: str = "CLARABEL",
    epsilon: float = 1e-8,
    state_scale=None,
) -> OutputFeedbackResult:
    """Rate-bounded induced-L2 output-feedback controller of a gridded generalised plant.

    Parameters
    ----------
    plant : GriddedPlant or GriddedLPV
        The generalised plant ``[w; u] -> [z; y]``; a GriddedLPV needs ``n_meas`` and ``n_ctrl``.
    n_meas, n_ctrl : int, optional
        Numbers of measurements (last outputs) and controls (last inputs); override the plant's.
    basis_X, basis_Y : Basis, optional
        Bases of ``X(sigma)`` and ``Y(sigma)`` on the plant's grid (default: the plant's basis).
    rate_bound : float, optional
        nu [unit/s] (default: the plant's); ``math.inf`` with constant bases is the
        rate-unbounded synthesis.
    back_off : float
        ``b`` in [0, 1]: re-solve at ``gamma <= (1 + b) gamma_min`` for a better-conditioned
        controller (0: none).
    x_bound : float
        Bound on the eigenvalues of X and Y (scaled coordinates), in [1, 1e12].
    solver : str
        ``"CLARABEL"`` or ``"SCS"``.
    epsilon : float
        Strictness margin of every LMI, in [1e-14, 1e-3].
    state_scale : array_like, optional
        Diagonal of ``T`` (default :func:`lpv.synthesis.of_controller.plant_state_scaling`).

    Returns
    -------
    OutputFeedbackResult
        Never raises on infeasibility: the status and message say what happened.
    """
    import cvxpy as cp

    solver = str(solver).upper()
    if solver not in SOLVERS:
        raise ConfigError("solver", f"must be one of {list(SOLVERS)}", solver)
    plant, bX, bY, nu = _check_inputs(
        plant, n_meas, n_ctrl, basis_X, basis_Y, rate_bound, back_off, x_bound, epsilon
    )
    back_off, x_bound, eps = float(back_off), float(x_bound), float(epsilon)
    d = plant.dims
    N, n = d["points"], d["states"]
    Su, Sy = io_scaling(plant)
    T = (
        plant_state_scaling(_io_scaled(plant, Su, Sy))
        if state_scale is None
        else np.asarray(state_scale, dtype=float).ravel()
    )
    if T.shape != (n,) or np.any(~np.isfinite(T)) or np.any(T <= 0):
        raise ConfigError("state_scale", f"must be {n} finite values > 0", state_scale)
    blocks = _scaled_blocks(plant, T, Su, Sy)
    moves = (
        math.isfinite(nu)
        and nu > 0
        and (np.any(bX.derivatives) or np.any(bY.derivatives) or plant.system.A_rate is not None)
    )
    signs = (1.0, -1.0) if moves else (0.0,)
    nu_eff = nu if math.isfinite(nu) else 0.0
    numerics = [
        f"state balanced by the diagonal T (x = T x~), T in [{T.min():.3g}, {T.max():.3g}]",
        "u and y scaled so that D12 and D21 have unit singular values (where full rank)",
        (
            f"X, Y <= {x_bound:g} I in the balanced coordinates, and {REGULARISATION:g} x their "
            "mean eigenvalue added to gamma in the first solve"
        ),
    ]
    distinct = _distinct_points(plant, bX, bY)
    if len(distinct) < N:
        numerics.append(f"{N - len(distinct)} repeated grid point(s) imposed once")
    start = time.perf_counter()

    Xv = [cp.Variable((n, n), symmetric=True, name=f"X{i}") for i in range(bX.size)]
    Yv = [cp.Variable((n, n), symmetric=True, name=f"Y{j}") for j in range(bY.size)]
    gamma = cp.Variable(nonneg=True, name="gamma")
    t = cp.Variable(name="t")
    lmis, couplings, bounds, repeats = [], [], [], {}
    I = np.eye(n)
    for k in distinct:
        Xk, dXk = _combine(bX, k, Xv)
        Yk, dYk = _combine(bY, k, Yv)
        for sign in signs:
            for M in _projected_matrices(
                blocks, k, sign, nu_eff, Xk, dXk, Yk, dYk, gamma, cp.bmat, np.eye
            ):
                lmis.append(M << -eps * np.eye(M.shape[0]))
        # X(sigma_k), Y(sigma_k) repeat where the bases' values do (every point of a constant
        # basis): their coupling and bounds are imposed once, counted as often in the objective
        values = (bX.values[k].tobytes(), bY.values[k].tobytes())
        if values in repeats:
            repeats[values] += 1
            continue
        repeats[values] = 1
        couplings.append(cp.bmat([[Yk, I], [I, Xk]]))
        bounds += [Xk << x_bound * I, Yk << x_bound * I]
    strict = [C >> eps * np.eye(2 * n) for C in couplings]
    size = sum(w * cp.trace(C) for C, w in zip(couplings, repeats.values())) / (2 * n * N)
    problem = cp.Problem(cp.Minimize(gamma + REGULARISATION * size), lmis + strict + bounds)
    status = _solve(problem, solver)
    gamma_min = (
        float(gamma.value)
        if status in ("optimal", "optimal_inaccurate") and gamma.value is not None
        else None
    )
    common = {
        "rate_bound": nu,
        "basis_X": bX.names,
        "basis_Y": bY.names,
        "back_off": back_off,
        "x_bound": x_bound,
        "solver": solver,
        "state_scale": T,
        "io_scale": (Su, Sy),
        "bases": (bX, bY),
        "grid": plant.system.grid,
    }
    if gamma_min is None:
        reason = _diagnose(plant)
        what = "infeasible" if status.startswith("infeasible") else f"no solution ({status})"
        message = (
            f"{what}: no X(sigma), Y(sigma) on bases {','.join(bX.names)} / {','.join(bY.names)} "
            f"satisfy the LMIs at rate bound {nu:g} with X, Y <= {x_bound:g} I"
            + (f"; {reason}" if reason else "")
        )
        return OutputFeedbackResult(
            status,
            False,
            None,
            None,
            None,
            None,
            (),
            (),
            {},
            signs,
            None,
            None,
            None,
            False,
            solve_time_s=time.perf_counter() - start,
            message=message,
            numerics=tuple(numerics),
            **common,
        )
    gamma_design = gamma_min
    # the minimum-gamma X_i, Y_j, kept for when the back-off re-solve fails
    solution = [np.array(v.value, dtype=float) for v in (*Xv, *Yv)]
    if back_off > 0:
        level = gamma_min * (1.0 + back_off)
        stage2 = cp.Problem(
            cp.Maximize(t),
            lmis
            + bounds
            + [gamma <= level, t <= 1.0]
            + [C >> t * np.eye(2 * n) for C in couplings],
        )
        status2 = _solve(stage2, solver)
        if status2 in ("optimal", "optimal_inaccurate") and gamma.value is not None:
            status, gamma_design = status2, level
            solution = [np.array(v.value, dtype=float) for v in (*Xv, *Yv)]
            numerics.append(
                f"back-off: re-solved at gamma <= {level:.6g} = (1 + {back_off:g}) gamma_min, "
                "maximising the smallest eigenvalue t <= 1 of [[Y, I], [I, X]]"
            )
        else:
            numerics.append(
                f"back-off re-solve failed ({status2}); the controller is the minimum-gamma one"
            )
    X_list = [0.5 * (v + v.T) for v in solution[: len(Xv)]]
    Y_list = [0.5 * (v + v.T) for v in solution[len(Xv) :]]
    free, free_status, free_margin = _free_matrices(
        blocks, bX, bY, X_list, Y_list, signs, nu_eff, gamma_design, solver
    )
    elapsed = time.perf_counter() - start
    if not all(np.all(np.isfinite(v)) for v in free.values()):
        return OutputFeedbackResult(
            status,
            False,
            gamma_min,
            gamma_design,
            None,
            None,
            tuple(X_list),
            tuple(Y_list),
            free,
            signs,
            None,
            None,
            None,
            False,
            solve_time_s=elapsed,
            message=(
                "no controller: the controller matrices have no solution at the "
                f"fixed X, Y at some grid point (statuses {free_status})"
            ),
            numerics=tuple(numerics),
            **common,
        )

    numerics.append(
        f"controller matrices solved per grid point at the fixed X, Y and gamma "
        f"{gamma_design:.6g}, maximising the LMIs' margin: statuses {sorted(set(free_status))}, "
        f"least margin {min(free_margin):.3g}"
    )
    return result_from_solution(
        plant,
        X_list,
        Y_list,
        free,
        basis_X=bX,
        basis_Y=bY,
        rate_bound=nu,
        gamma=gamma_min,
        gamma_design=gamma_design,
        status=status,
        back_off=back_off,
        x_bound=x_bound,
        solver=solver,
        solve_time_s=elapsed,
        numerics=tuple(numerics),
        free_status=tuple(free_status),
        state_scale=T,
    )


def _free_matrices(blocks, bX, bY, X_list, Y_list, signs, nu, gamma, solver):
    """``Ah`` per vertex and ``Bh, Ch, Dh`` per point at fixed X, Y and gamma, each point's LMIs
    made as negative as they go (largest eigenvalue ``-margin_k`` minimised, ``margin_k <= gamma``;
    the points are independent, so one solve maximises the sum)."""
    import cvxpy as cp

    N, n = bX.values.shape[0], X_list[0].shape[0]
    ny, nu_ = blocks["C2"].shape[1], blocks["B2"].shape[2]
    Ah = [[cp.Variable((n, n)) for _ in signs] for _ in range(N)]
    Bh = [cp.Variable((n, ny)) for _ in range(N)]
    Ch = [cp.Variable((nu_, n)) for _ in range(N)]
    Dh = [cp.Variable((nu_, ny)) for _ in range(N)]
    margin = cp.Variable(N)
    cons = [margin <= gamma]
    for k in range(N):
        Xk, dXk = _combine(bX, k, X_list)
        Yk, dYk = _combine(bY, k, Y_list)
        for j, sign in enumerate(signs):
            M = _synthesis_matrix(
                blocks,
                k,
                sign,
                nu,
                Xk,
                dXk,
                Yk,
                dYk,
                Ah[k][j],
                Bh[k],
                Ch[k],
                Dh[k],
                gamma,
                cp.bmat,
                np.eye,
            )
            cons.append(M << -margin[k] * np.eye(M.shape[0]))
    problem = cp.Problem(cp.Maximize(cp.sum(margin)), cons)
    status = _solve(problem, solver)
    ok = margin.value is not None and status in ("optimal", "optimal_inaccurate")

    def value(var):
        return var.value if ok else np.full(var.shape, np.nan)

    free = {
        "Ah": np.array([[value(a) for a in row] for row in Ah]),
        "Bh": np.array([value(b) for b in Bh]),
        "Ch": np.array([value(c) for c in Ch]),
        "Dh": np.array([value(d) for d in Dh]),
    }
    margins = margin.value if ok else np.full(N, -np.inf)
    return free, [status], [float(m) for m in margins]
