"""The controller of an output-feedback synthesis: scalings, reconstruction, loop, certificate.

The formulas are those stated in :mod:`lpv.synthesis.output_feedback`: the balancing of the plant
(states by :func:`plant_state_scaling`, controls and measurements by :func:`io_scaling`), the
synthesis LMI's matrix (:func:`_synthesis_matrix`, cvxpy or NumPy), the controller rebuilt from
``X, Y`` and the free matrices (``N = I - X Y``), the closed loop ``w -> z`` (:func:`closed_loop`)
and its Lyapunov matrix ``P = [[X, N], [N^T, Y X Y - Y]]`` (:func:`closed_loop_certificate`).

Units: those of the plant (``sigma`` in its parameter unit, rates per second).
"""

from __future__ import annotations

import numpy as np

from lpv.analysis.rate_bounded import state_scaling
from lpv.generalized_plant import GriddedPlant
from lpv.gridded import Basis, GriddedLPV, constant_basis
from safeio.errors import ConfigError

__all__ = ["closed_loop", "closed_loop_certificate", "io_scaling", "plant_state_scaling"]


def io_scaling(plant: GriddedPlant) -> tuple[np.ndarray, np.ndarray]:
    """Scalings ``u = S_u u~``, ``y~ = S_y y`` giving ``D12 S_u``, ``S_y D21`` unit singular values.

    ``S_u = (D12^T D12)^-1/2`` and ``S_y = (D21 D21^T)^-1/2`` averaged over the grid (the identity
    where ``D12`` or ``D21`` is rank deficient): the controller ``S_u K~ S_y`` is unchanged, and so
    is ``gamma``.

    Parameters
    ----------
    plant : GriddedPlant
        The plant.

    Returns
    -------
    S_u : ndarray, shape (n_ctrl, n_ctrl)
    S_y : ndarray, shape (n_meas, n_meas)
    """
    b = plant.blocks()
    out = []
    for D, gram in ((b["D12"], lambda M: M.T @ M), (b["D21"], lambda M: M @ M.T)):
        G = np.mean([gram(M) for M in D], axis=0)
        w, V = np.linalg.eigh(G)
        if w[0] <= 1e-12 * max(w[-1], 1e-300):
            out.append(np.eye(G.shape[0]))
        else:
            out.append(V @ np.diag(w**-0.5) @ V.T)
    return out[0], out[1]


def _io_scaled(plant: GriddedPlant, Su: np.ndarray, Sy: np.ndarray) -> GriddedPlant:
    """The plant with ``u = S_u u~`` and ``y~ = S_y y``."""
    s, d = plant.system, plant.dims
    R = np.eye(d["w"] + d["u"])
    R[d["w"] :, d["w"] :] = Su
    L = np.eye(d["z"] + d["y"])
    L[d["z"] :, d["z"] :] = Sy
    return GriddedPlant(s.replace(B=s.B @ R, C=L @ s.C, D=L @ s.D @ R), plant.n_meas, plant.n_ctrl)


def _scaled_blocks(plant: GriddedPlant, T: np.ndarray, Su: np.ndarray, Sy: np.ndarray) -> dict:
    b = plant.blocks()
    Ti = 1.0 / T
    out = dict(b)
    out["A"] = b["A"] * Ti[None, :, None] * T[None, None, :]
    out["B1"], out["B2"] = b["B1"] * Ti[None, :, None], (b["B2"] @ Su) * Ti[None, :, None]
    out["C1"], out["C2"] = b["C1"] * T[None, None, :], (Sy @ b["C2"]) * T[None, None, :]
    out["D12"], out["D21"], out["D22"] = b["D12"] @ Su, Sy @ b["D21"], Sy @ b["D22"] @ Su
    A_rate = plant.system.A_rate
    out["A_rate"] = None if A_rate is None else A_rate * Ti[None, :, None] * T[None, None, :]
    return out


def _vertex_A(blocks, k, sign, nu):
    if blocks["A_rate"] is None or sign == 0.0:
        return blocks["A"][k]
    return blocks["A"][k] + sign * nu * blocks["A_rate"][k]


def _combine(basis: Basis, k: int, mats):
    """``(sum f_i M_i, sum f_i' M_i)`` at grid point k (cvxpy expressions or arrays)."""
    f, df = basis.values[k], basis.derivatives[k]
    tiny = 1e-12 * max(
        float(np.max(np.abs(basis.values))), float(np.max(np.abs(basis.derivatives)))
    )
    value = sum(float(c) * M for c, M in zip(f, mats) if abs(c) > tiny)
    slope = sum(float(c) * M for c, M in zip(df, mats) if abs(c) > tiny)
    return value, slope


def _synthesis_matrix(blocks, k, sign, nu, X, dX, Y, dY, Ah, Bh, Ch, Dh, gamma, bmat, eye):
    """The synthesis LMI's matrix at point k, vertex ``sign`` (cvxpy: ``bmat=cp.bmat``; NumPy)."""
    A = _vertex_A(blocks, k, sign, nu)
    B1, B2, C1, C2 = (blocks[m][k] for m in ("B1", "B2", "C1", "C2"))
    D11, D12, D21 = (blocks[m][k] for m in ("D11", "D12", "D21"))
    nw, nz = B1.shape[1], C1.shape[0]
    rate = sign * nu if sign != 0.0 else 0.0
    M11 = A @ Y + Y @ A.T + B2 @ Ch + (B2 @ Ch).T
    M22 = X @ A + A.T @ X + Bh @ C2 + (Bh @ C2).T
    if rate != 0.0:
        if not isinstance(dY, int):
            M11 = M11 - rate * dY
        if not isinstance(dX, int):
            M22 = M22 + rate * dX
    M21 = Ah + (A + B2 @ Dh @ C2).T
    M31 = (B1 + B2 @ Dh @ D21).T
    M32 = (X @ B1 + Bh @ D21).T
    M41 = C1 @ Y + D12 @ Ch
    M42 = C1 + D12 @ Dh @ C2
    M43 = D11 + D12 @ Dh @ D21
    M = bmat(
        [
            [M11, M21.T, M31.T, M41.T],
            [M21, M22, M32.T, M42.T],
            [M31, M32, -gamma * eye(nw), M43.T],
            [M41, M42, M43, -gamma * eye(nz)],
        ]
    )
    return 0.5 * (M + M.T)


def plant_state_scaling(plant: GriddedPlant) -> np.ndarray:
    """Diagonal Gramian balancing of the plant, shifted to be stable where it is not.

    :func:`lpv.analysis.rate_bounded.state_scaling` of the system with ``A - a I``, ``a`` one more
    than the largest real part of any frozen eigenvalue (0 for a stable plant): the Gramians then
    exist, and the scaling evens out how much each state is driven and seen.

    Parameters
    ----------
    plant : GriddedPlant
        The plant (all inputs and outputs).

    Returns
    -------
    numpy.ndarray
        The diagonal of ``T``.
    """
    s = plant.system
    worst = max(float(np.max(np.linalg.eigvals(A).real)) for A in s.A)
    shift = 0.0 if worst < 0 else worst + 1.0
    shifted = s.replace(A=s.A - shift * np.eye(s.A.shape[1])[None], A_rate=None)
    return state_scaling(shifted)


def _reconstruct(plant, blocks, T, bX, bY, X_list, Y_list, free, signs, nu, Su, Sy) -> GriddedLPV:
    """The controller ``y -> u`` at every grid point (see the module's formulas)."""
    N, n = plant.system.grid.size, plant.dims["states"]
    AK0, AKr, BK, CK, DK = [], [], [], [], []
    for k in range(N):
        X, _ = _combine(bX, k, X_list)
        Y, dY = _combine(bY, k, Y_list)
        B2, C2 = blocks["B2"][k], blocks["C2"][k]
        Nm = np.eye(n) - X @ Y
        Dk = free["Dh"][k]
        Ck = free["Ch"][k] - Dk @ C2 @ Y
        Bk = np.linalg.solve(Nm, free["Bh"][k] - X @ B2 @ Dk)
        vertex = []
        for j, sign in enumerate(signs):
            A = _vertex_A(blocks, k, sign, nu)
            rate = sign * nu
            XdY = rate * (X @ dY) if not isinstance(dY, int) else 0.0
            inner = (
                free["Ah"][k, j] + XdY - X @ (A + B2 @ Dk @ C2) @ Y - Nm @ Bk @ C2 @ Y - X @ B2 @ Ck
            )
            vertex.append(np.linalg.solve(Nm, inner))
        if len(signs) == 2:
            AK0.append(0.5 * (vertex[0] + vertex[1]))
            AKr.append((vertex[0] - vertex[1]) / (2.0 * nu))
        else:
            AK0.append(vertex[0])
            AKr.append(np.zeros((n, n)))
        BK.append(Bk @ Sy)
        CK.append(Su @ Ck)
        DK.append(Su @ Dk @ Sy)
    notes = (
        "controller state in the coordinates of N = I - X Y (balanced plant coordinates)",
        "between grid points the controller's matrices are interpolated linearly",
    )
    unbounded = not np.any(AKr)
    return GriddedLPV(
        plant.system.grid,
        np.array(AK0),
        np.array(BK),
        np.array(CK),
        np.array(DK),
        _constant(N),
        nu,
        None if unbounded else np.array(AKr),
        parameter_unit=plant.system.parameter_unit,
        notes=notes,
        label="output-feedback controller",
    )


def _constant(N: int) -> Basis:
    return constant_basis(N)


def closed_loop(plant: GriddedPlant, controller: GriddedLPV) -> GriddedLPV:
    """The closed loop ``w -> z`` of a generalised plant and a controller ``u = K y``.

    Parameters
    ----------
    plant : GriddedPlant
        The generalised plant (``D22 = 0``).
    controller : GriddedLPV
        ``y -> u`` on the same grid, its rate term in ``A_rate``.

    Returns
    -------
    GriddedLPV
        States ``[x; x_K]``; ``A_rate`` holds the plant's and the controller's rate terms; basis
        constant, the controller's rate bound (the one it was designed for).
    """
    if not isinstance(controller, GriddedLPV) or not np.array_equal(
        controller.grid, plant.system.grid
    ):
        raise ConfigError("controller", "must be a GriddedLPV on the plant's grid")
    b = plant.blocks()
    Ak, Bk, Ck, Dk = controller.A, controller.B, controller.C, controller.D
    if Bk.shape[2] != plant.n_meas or Ck.shape[1] != plant.n_ctrl:
        raise ConfigError(
            "controller",
            f"must map {plant.n_meas} measurements to {plant.n_ctrl} controls",
            (Bk.shape[2], Ck.shape[1]),
        )
    B2Dk = b["B2"] @ Dk
    A = np.block([[b["A"] + B2Dk @ b["C2"], b["B2"] @ Ck], [Bk @ b["C2"], Ak]])
    B = np.concatenate([b["B1"] + B2Dk @ b["D21"], Bk @ b["D21"]], axis=1)
    C = np.concatenate([b["C1"] + b["D12"] @ Dk @ b["C2"], b["D12"] @ Ck], axis=2)
    D = b["D11"] + b["D12"] @ Dk @ b["D21"]
    n, nk = b["A"].shape[1], Ak.shape[1]
    N = plant.system.grid.size
    A_rate = None
    if plant.system.A_rate is not None or controller.A_rate is not None:
        A_rate = np.zeros((N, n + nk, n + nk))
        if plant.system.A_rate is not None:
            A_rate[:, :n, :n] = plant.system.A_rate
        if controller.A_rate is not None:
            A_rate[:, n:, n:] = controller.A_rate
    return GriddedLPV(
        plant.system.grid,
        A,
        B,
        C,
        D,
        _constant(N),
        controller.rate_bound,
        A_rate,
        parameter_unit=plant.system.parameter_unit,
        label="closed loop w -> z",
        notes=tuple(plant.system.notes) + tuple(controller.notes),
    )


def closed_loop_certificate(basis_X: Basis, basis_Y: Basis, X_list, Y_list, state_scale) -> list:
    """The closed loop's Lyapunov matrix ``P = [[X, N], [N^T, Y X Y - Y]]`` and ``dP/dsigma``.

    Parameters
    ----------
    basis_X, basis_Y : Basis
        The synthesis bases.
    X_list, Y_list : sequence of ndarray
        ``X_i``, ``Y_j`` (balanced coordinates).
    state_scale : ndarray
        Diagonal ``T`` of the balancing; the plant block is returned in the plant's coordinates.

    Returns
    -------
    list of ndarray
        ``[P_1, ..., P_N, dP_1, ..., dP_N]`` for the basis of :func:`_certificate_system`.
    """
    N = basis_X.values.shape[0]
    Ti = 1.0 / np.asarray(state_scale, dtype=float)
    n = X_list[0].shape[0]
    S = np.block([[np.diag(Ti), np.zeros((n, n))], [np.zeros((n, n)), np.eye(n)]])
    values, slopes = [], []
    for k in range(N):
        X, dX = _combine(basis_X, k, X_list)
        Y, dY = _combine(basis_Y, k, Y_list)
        dX = np.zeros_like(X) if isinstance(dX, int) else dX
        dY = np.zeros_like(Y) if isinstance(dY, int) else dY
        Nm = np.eye(n) - X @ Y
        dN = -(dX @ Y + X @ dY)
        P = np.block([[X, Nm], [Nm.T, Y @ X @ Y - Y]])
        dP = np.block([[dX, dN], [dN.T, dY @ X @ Y + Y @ dX @ Y + Y @ X @ dY - dY]])
        values.append(S @ (0.5 * (P + P.T)) @ S)
        slopes.append(S @ (0.5 * (dP + dP.T)) @ S)
    return values + slopes


def _certificate_system(cl: GriddedLPV, T) -> GriddedLPV:
    """The closed loop with basis values ``[e_k | 0]``, derivatives ``[0 | e_k]`` (P, dP)."""
    N = cl.grid.size
    eye, zero = np.eye(N), np.zeros((N, N))
    basis = Basis(np.hstack([eye, zero]), np.hstack([zero, eye]))
    return cl.with_basis(basis)


def _frozen(cl: GriddedLPV, k: int):
    return cl.A[k], cl.B[k], cl.C[k], cl.D[k]


def _distinct_points(plant: GriddedPlant, bX: Basis, bY: Basis) -> list[int]:
    """Grid points whose LMIs differ (a repeated point, such as -pi and pi of a periodic
    parameter, would repeat its constraints exactly, and the solver's linear systems would be
    singular)."""
    s = plant.system
    seen, keep = [], []
    for k in range(s.grid.size):
        data = [
            s.A[k],
            s.B[k],
            s.C[k],
            s.D[k],
            bX.values[k],
            bX.derivatives[k],
            bY.values[k],
            bY.derivatives[k],
        ] + ([] if s.A_rate is None else [s.A_rate[k]])
        flat = np.concatenate([np.ravel(m) for m in data])
        if not any(np.allclose(flat, other, rtol=1e-12, atol=1e-12) for other in seen):
            seen.append(flat)
            keep.append(k)
    return keep
