"""The result of an output-feedback synthesis, and its re-check from the solved matrices.

:class:`OutputFeedbackResult` is what :func:`lpv.synthesis.output_feedback.synthesize` returns;
:func:`result_from_solution` computes it from a solution - the certificate ``X``, ``Y`` and the
free matrices - with NumPy alone: the controller rebuilt by the reconstruction of
:mod:`lpv.synthesis.output_feedback`, the largest eigenvalue of every synthesis LMI, the level
the closed loop's Lyapunov matrix proves (``gamma_certified``), the frozen loops and the verdict.
The synthesis calls it after its solves, and the design cache calls it on a stored solution with
plants linearised afresh (:mod:`lpv.synthesis.vehicle_of_entry`), so both give the same figures.

Units: those of the plant (``sigma`` in its parameter unit, rates per second).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from lpv.analysis.hinf import hinf_norm
from lpv.analysis.rate_bounded import required_gamma
from lpv.generalized_plant import GriddedPlant
from lpv.gridded import Basis, GriddedLPV
from lpv.synthesis.of_controller import (
    _certificate_system,
    _combine,
    _frozen,
    _io_scaled,
    _reconstruct,
    _scaled_blocks,
    _synthesis_matrix,
    closed_loop,
    closed_loop_certificate,
    io_scaling,
    plant_state_scaling,
)
from safeio.errors import ConfigError

__all__ = ["ACTIVE_FRACTION", "CERTIFY_RTOL", "OutputFeedbackResult", "result_from_solution"]

#: Relative agreement required between the level solved for and the NumPy-certified one
CERTIFY_RTOL = 1e-3
#: A bound counts as active when an eigenvalue of X or Y reaches this fraction of it
ACTIVE_FRACTION = 0.99


@dataclass(frozen=True)
class OutputFeedbackResult:
    """Outcome of one output-feedback synthesis.

    Attributes
    ----------
    status : str
        cvxpy status of the last solve (``optimal``, ``infeasible``, ...) or ``solver_error``.
    certified : bool
        See the module's re-check.
    gamma : float or None
        The least level of the first solve.
    gamma_design : float or None
        The level the controller was built for (``gamma`` or ``(1 + back_off) gamma``).
    gamma_certified : float or None
        Least level the closed loop's Lyapunov matrix proves (NumPy; ``inf``: none).
    controller : GriddedLPV or None
        ``y -> u`` on the plant's grid, ``A_rate`` its rate term [per (unit/s)].
    X, Y : tuple of ndarray
        ``X_i``, ``Y_j`` (scaled coordinates, :attr:`state_scale`).
    free : dict
        ``Ah`` (N, vertices, n, n), ``Bh``, ``Ch``, ``Dh`` (N, ...): the free matrices (scaled).
    rate_signs : tuple of float
        The rate vertices imposed.
    frozen_hinf : ndarray or None
        H-infinity norm of the frozen closed loop (``sigma_dot = 0``) per grid point.
    residual : float or None
        Largest eigenvalue of every synthesis LMI at the returned matrices (NumPy).
    coupling_margin : float or None
        Smallest eigenvalue of ``[[Y, I], [I, X]]`` over the grid.
    bound_active : bool
        An eigenvalue of X or Y reached 99 % of ``x_bound``.
    rate_bound : float
        nu [unit/s] (``inf``: rate-unbounded).
    basis_X, basis_Y : tuple of str
    back_off : float
    x_bound : float
    solver : str
    solve_time_s : float
        Wall time of building and solving every SDP [s].
    message : str
    state_scale : ndarray or None
        Diagonal of ``T``.
    numerics : tuple of str
        What was done for the numerics (scaling, bounds, back-off).
    io_scale : tuple of ndarray
        ``(S_u, S_y)`` of :func:`io_scaling`.
    bases : tuple of Basis
        ``(basis_X, basis_Y)``, to rebuild the controller off the grid.
    grid : ndarray or None
        The design grid [unit].
    """

    status: str
    certified: bool
    gamma: float | None
    gamma_design: float | None
    gamma_certified: float | None
    controller: GriddedLPV | None
    X: tuple
    Y: tuple
    free: dict
    rate_signs: tuple
    frozen_hinf: np.ndarray | None
    residual: float | None
    coupling_margin: float | None
    bound_active: bool
    rate_bound: float
    basis_X: tuple
    basis_Y: tuple
    back_off: float
    x_bound: float
    solver: str
    solve_time_s: float
    message: str
    state_scale: np.ndarray | None = None
    numerics: tuple = field(default=())
    io_scale: tuple = field(default=(), repr=False)
    bases: tuple = field(default=(), repr=False)
    grid: np.ndarray | None = field(default=None, repr=False)

    def controller_on(self, plant: GriddedPlant) -> GriddedLPV:
        """The controller rebuilt on another grid inside the design grid (between grid points).

        ``X(sigma)`` and ``Y(sigma)`` come from the basis functions (which must be evaluable off
        the grid), the free matrices are interpolated linearly between the design's grid points,
        and the formulas of the module rebuild ``A_K, B_K, C_K, D_K`` with the given plant's
        matrices: the controller's own state coordinates, ``N = I - X Y``, follow sigma smoothly,
        where interpolating the controller's matrices would mix coordinates.

        Parameters
        ----------
        plant : GriddedPlant
            The plant on the new grid (exact, or :meth:`GriddedLPV.interpolated`), same partition.

        Returns
        -------
        GriddedLPV
            The controller ``y -> u`` on ``plant``'s grid.
        """
        if self.controller is None:
            raise ConfigError("result", "has no controller", self.status)
        g = plant.system.grid
        if g.min() < self.grid[0] - 1e-12 or g.max() > self.grid[-1] + 1e-12:
            raise ConfigError("plant.grid", f"must lie in [{self.grid[0]:g}, {self.grid[-1]:g}]")
        bX, bY = (b.at(g) for b in self.bases)

        def lin(arr):
            flat = arr.reshape(arr.shape[0], -1)
            cols = [np.interp(g, self.grid, flat[:, j]) for j in range(flat.shape[1])]
            return np.stack(cols, axis=1).reshape((g.size,) + arr.shape[1:])

        free = {k: lin(v) for k, v in self.free.items()}
        Su, Sy = self.io_scale
        blocks = _scaled_blocks(plant, self.state_scale, Su, Sy)
        nu = self.rate_bound if math.isfinite(self.rate_bound) else 0.0
        return _reconstruct(
            plant,
            blocks,
            self.state_scale,
            bX,
            bY,
            list(self.X),
            list(self.Y),
            free,
            self.rate_signs,
            nu,
            Su,
            Sy,
        )

    def as_dict(self, *, include_matrices: bool = True) -> dict:
        """A JSON-ready summary (infinite figures as None).

        Parameters
        ----------
        include_matrices : bool
            Add ``X_i``, ``Y_j`` and the controller's matrices per grid point.

        Returns
        -------
        dict
            The result's figures.
        """

        def num(v):
            return float(v) if v is not None and np.isfinite(v) else None

        out = {
            "status": self.status,
            "certified": self.certified,
            "gamma": num(self.gamma),
            "gamma_design": num(self.gamma_design),
            "gamma_certified": num(self.gamma_certified),
            "back_off": self.back_off,
            "rate_bound": num(self.rate_bound),
            "rate_unbounded": not math.isfinite(self.rate_bound),
            "rate_vertices": list(self.rate_signs),
            "basis_X": list(self.basis_X),
            "basis_Y": list(self.basis_Y),
            "residual": num(self.residual),
            "coupling_margin": num(self.coupling_margin),
            "x_bound": self.x_bound,
            "bound_active": self.bound_active,
            "solver": self.solver,
            "solve_time_s": self.solve_time_s,
            "message": self.message,
            "numerics": list(self.numerics),
            "frozen_hinf": None if self.frozen_hinf is None else [num(v) for v in self.frozen_hinf],
        }
        if include_matrices and self.controller is not None:
            k = self.controller
            out["X"] = [m.tolist() for m in self.X]
            out["Y"] = [m.tolist() for m in self.Y]
            out["state_scale"] = self.state_scale.tolist()
            out["controller"] = {
                "grid": k.grid.tolist(),
                "A": k.A.tolist(),
                "A_rate": None if k.A_rate is None else k.A_rate.tolist(),
                "B": k.B.tolist(),
                "C": k.C.tolist(),
                "D": k.D.tolist(),
            }
        return out


def result_from_solution(
    plant: GriddedPlant,
    X_list,
    Y_list,
    free: dict,
    *,
    basis_X: Basis,
    basis_Y: Basis,
    rate_bound: float,
    gamma: float,
    gamma_design: float,
    status: str,
    back_off: float,
    x_bound: float,
    solver: str,
    solve_time_s: float,
    numerics: tuple = (),
    free_status: tuple = (),
    state_scale=None,
) -> OutputFeedbackResult:
    """The result of a solved synthesis: the controller rebuilt and every figure re-checked.

    From the certificate ``X_i``, ``Y_j`` and the free matrices (balanced coordinates) this
    computes, with NumPy alone, what :func:`synthesize` reports after its solves: the controller
    at every grid point (the module's reconstruction), the largest eigenvalue of every synthesis
    LMI, the coupling margin, whether the bound on X and Y is active, ``gamma_certified`` (the
    closed loop's Lyapunov matrix), the frozen closed loops' H-infinity norms and the verdict.
    It is how a stored solution is re-checked on plants linearised afresh (the design cache).

    Parameters
    ----------
    plant : GriddedPlant
        The generalised plant of the synthesis.
    X_list, Y_list : sequence of ndarray
        ``X_i``, ``Y_j`` (balanced coordinates).
    free : dict
        ``Ah`` (N, vertices, n, n), ``Bh``, ``Ch``, ``Dh`` (N, ...), balanced and io-scaled.
    basis_X, basis_Y : Basis
        The bases of the synthesis.
    rate_bound : float
        nu [unit/s] (``inf``: rate-unbounded).
    gamma, gamma_design : float
        The least level of the first solve and the level the free matrices were solved at.
    status : str
        The solver status of the certificate's solve.
    back_off, x_bound : float
        The synthesis settings (:func:`synthesize`).
    solver : str
        The solver used.
    solve_time_s : float
        Wall time of the solves [s].
    numerics : tuple of str, optional
        What was done for the numerics (the bound's note is added when it is active).
    free_status : tuple of str, optional
        Statuses of the free matrices' solve (for the message).
    state_scale : ndarray, optional
        Diagonal of ``T`` (default :func:`lpv.synthesis.of_controller.plant_state_scaling`).

    Returns
    -------
    OutputFeedbackResult
        The result; ``certified`` by the module's re-check.
    """
    bX, bY = basis_X, basis_Y
    nu = float(rate_bound)
    N, n = plant.dims["points"], plant.dims["states"]
    Su, Sy = io_scaling(plant)
    T = (
        plant_state_scaling(_io_scaled(plant, Su, Sy))
        if state_scale is None
        else np.asarray(state_scale, dtype=float)
    )
    blocks = _scaled_blocks(plant, T, Su, Sy)
    moves = (
        math.isfinite(nu)
        and nu > 0
        and (np.any(bX.derivatives) or np.any(bY.derivatives) or plant.system.A_rate is not None)
    )
    signs = (1.0, -1.0) if moves else (0.0,)
    nu_eff = nu if math.isfinite(nu) else 0.0
    X_list, Y_list = list(X_list), list(Y_list)
    numerics = list(numerics)
    I = np.eye(n)
    residual, margin, top = -np.inf, np.inf, 0.0
    for k in range(N):
        Xk, dXk = _combine(bX, k, X_list)
        Yk, dYk = _combine(bY, k, Y_list)
        for j, sign in enumerate(signs):
            M = _synthesis_matrix(
                blocks,
                k,
                sign,
                nu_eff,
                Xk,
                dXk,
                Yk,
                dYk,
                free["Ah"][k, j],
                free["Bh"][k],
                free["Ch"][k],
                free["Dh"][k],
                gamma_design,
                np.block,
                np.eye,
            )
            residual = max(residual, float(np.linalg.eigvalsh(M)[-1]))
        margin = min(margin, float(np.linalg.eigvalsh(np.block([[Yk, I], [I, Xk]]))[0]))
        top = max(top, float(np.linalg.eigvalsh(Xk)[-1]), float(np.linalg.eigvalsh(Yk)[-1]))
    bound_active = top >= ACTIVE_FRACTION * x_bound
    if bound_active:
        numerics.append(
            f"the bound on X, Y is active (largest eigenvalue {top:.3g}): gamma is that of the "
            "bounded problem"
        )
    controller = _reconstruct(plant, blocks, T, bX, bY, X_list, Y_list, free, signs, nu_eff, Su, Sy)
    cl = closed_loop(plant, controller)
    P_list = closed_loop_certificate(bX, bY, X_list, Y_list, T)
    g_cert, _ = required_gamma(_certificate_system(cl, T), P_list, start=gamma_design)
    frozen = np.array([hinf_norm(*_frozen(cl, k)).value for k in range(N)])
    stable = bool(np.all(np.isfinite(frozen)))
    certified = np.isfinite(g_cert) and g_cert <= gamma_design * (1 + CERTIFY_RTOL) and stable
    if certified:
        message = (
            f"certified: gamma {g_cert:.6g} proved by the closed loop's Lyapunov matrix (minimum "
            f"{gamma:.6g}, designed for {gamma_design:.6g})"
        )
    elif not stable:
        message = "not certified: a frozen closed loop is unstable at a grid point"
    elif not np.isfinite(g_cert):
        message = (
            f"not certified: the closed loop's Lyapunov matrix proves no gamma (status {status})"
        )
    else:
        message = (
            f"not certified: the closed loop proves gamma {g_cert:.6g}, the design level is "
            f"{gamma_design:.6g} (status {status}, controller solves {sorted(set(free_status))})"
        )
    return OutputFeedbackResult(
        status,
        bool(certified),
        gamma,
        gamma_design,
        float(g_cert),
        controller,
        tuple(X_list),
        tuple(Y_list),
        free,
        signs,
        frozen,
        residual,
        margin,
        bool(bound_active),
        rate_bound=nu,
        basis_X=bX.names,
        basis_Y=bY.names,
        back_off=float(back_off),
        x_bound=float(x_bound),
        solver=solver,
        state_scale=T,
        io_scale=(Su, Sy),
        bases=(bX, bY),
        grid=plant.system.grid,
        solve_time_s=solve_time_s,
        message=message,
        numerics=tuple(numerics),
    )
