"""The design cache's form of an ``lpv_of`` design, and its re-check when it is read back.

An entry of the design cache (:mod:`lpv.cache`) is data anyone who can write the folder may have
edited, so it holds only what the solver gave - the certificate ``X``, ``Y`` and the free
matrices of the synthesis (balanced coordinates, :mod:`lpv.synthesis.output_feedback`), its
levels, status and notes - and the flown systems with the trims, which must match what is
recomputed. :func:`recompute_lpv_of` trusts none of the rest: it linearises the generalised
plant afresh from the current model, rebuilds the controller from the certificate and the free
matrices with the synthesis' own NumPy code
(:func:`lpv.synthesis.output_feedback.result_from_solution`: the LMIs' largest eigenvalue, the
level the closed loop's Lyapunov matrix proves, the frozen loops), and requires

* the stored design level ``gamma_design`` to be one the synthesis builds at from the stored
  minimum ``gamma``, ``(1 + back_off) gamma`` or ``gamma``, with the specification's back-off
  (:data:`FIGURE_RTOL`); with the verdict below, the level the certificate proves is then not
  above the design level, so an edit of either level alone is refused,
* the stored trims to be the current model's (:data:`PLANT_RTOL`),
* the stored verdict, certified, to be the recomputed one, and the stored ``gamma_certified``
  and frozen norms to be the recomputed ones (:data:`FIGURE_RTOL`; they are the same NumPy
  arithmetic on the same numbers, so a genuine entry meets it exactly),
* the stored flown systems to be the residualisation of the rebuilt controller
  (:func:`lpv.synthesis.vehicle_of.flown_systems`), to :data:`FIGURE_RTOL`.

The design served carries the recomputed result and the fresh plant, so what is printed of it is
true of what it flies. Units: those of :mod:`lpv.synthesis.vehicle_of`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lpv.analysis.agreement import agrees
from lpv.linearize import trim
from lpv.synthesis.output_feedback import X_BOUND, result_from_solution
from lpv.synthesis.vehicle_of import (
    LpvOfParams,
    VehicleOfDesign,
    design_basis,
    design_grid,
    design_rate_bound,
    flown_systems,
    flown_table,
    gridded_plant,
)

__all__ = ["FIGURE_RTOL", "PLANT_RTOL", "StoredOfDesign", "recompute_lpv_of"]

#: Relative tolerance of a stored trim against the current model's
PLANT_RTOL = 1e-9
#: Relative tolerance of a stored figure or flown matrix against the recomputed one
FIGURE_RTOL = 1e-9
#: the free matrices of the synthesis, in the order stored
FREE = ("Ah", "Bh", "Ch", "Dh")


@dataclass(frozen=True)
class StoredOfDesign:
    """What the design cache keeps of an ``lpv_of`` design (module docstring).

    Attributes
    ----------
    spec : LpvOfParams
        The knobs.
    grid_deg : ndarray
        The design sweeps [deg].
    status : str
        Solver status of the certificate's solve.
    certified : bool
        The synthesis' verdict.
    gamma, gamma_design, gamma_certified : float
        The least level, the design level and the level the closed loop proves [-].
    X, Y : tuple of ndarray
        ``X_i``, ``Y_j`` (balanced coordinates).
    free : tuple of ndarray
        ``Ah``, ``Bh``, ``Ch``, ``Dh`` (balanced, io-scaled).
    frozen_hinf : ndarray
        H-infinity norm of the frozen closed loop per grid point [-].
    solver : str
        The solver.
    solve_time_s : float
        Wall time of the solves [s].
    numerics : tuple of str
        What was done for the numerics (without the active-bound note, which is recomputed).
    trim_u_Nm : tuple of ndarray
        Trim moment per grid sweep [N m].
    systems : tuple of tuple
        Per grid point the flown ``(A, B, C, D)``, ``v -> du`` [N m].
    removed_states : tuple of int
        States residualised per grid point.
    design_time_s : float
        Processor time of the original design [s].
    from_cache : bool
        Read from the design cache.
    """

    spec: LpvOfParams
    grid_deg: np.ndarray
    status: str
    certified: bool
    gamma: float
    gamma_design: float
    gamma_certified: float
    X: tuple
    Y: tuple
    free: tuple
    frozen_hinf: np.ndarray
    solver: str
    solve_time_s: float
    numerics: tuple
    trim_u_Nm: tuple
    systems: tuple
    removed_states: tuple
    design_time_s: float
    from_cache: bool = False

    @classmethod
    def of(cls, design: VehicleOfDesign) -> StoredOfDesign:
        """The stored form of a design that gave a controller.

        Parameters
        ----------
        design : VehicleOfDesign
            The design (its synthesis gave a controller).

        Returns
        -------
        StoredOfDesign
            Its certificate, free matrices, levels, flown systems and trims.
        """
        r = design.result
        if r.controller is None:
            raise TypeError("a design without a controller is not stored")
        bound_note = "the bound on X, Y is active"
        return cls(
            spec=design.params,
            grid_deg=np.asarray(design.grid_deg, dtype=float),
            status=str(r.status),
            certified=bool(r.certified),
            gamma=float(r.gamma),
            gamma_design=float(r.gamma_design),
            gamma_certified=float(r.gamma_certified),
            X=tuple(r.X),
            Y=tuple(r.Y),
            free=tuple(np.asarray(r.free[name]) for name in FREE),
            frozen_hinf=np.asarray(r.frozen_hinf, dtype=float),
            solver=str(r.solver),
            solve_time_s=float(r.solve_time_s),
            numerics=tuple(n for n in r.numerics if not n.startswith(bound_note)),
            trim_u_Nm=tuple(np.asarray(u, dtype=float) for u in design.trim_u_Nm),
            systems=tuple(tuple(s[m] for m in "ABCD") for s in design.systems),
            removed_states=tuple(int(k) for k in design.removed_states),
            design_time_s=float(design.design_time_s),
            from_cache=design.from_cache,
        )

    def schedule_table(self) -> np.ndarray:
        """The flown table (:func:`lpv.synthesis.vehicle_of.flown_table`) of the stored systems."""
        return flown_table(self.grid_deg, [dict(zip("ABCD", s)) for s in self.systems])


def _levels_consistent(gamma: float, gamma_design: float, back_off: float) -> bool:
    """Whether ``gamma_design`` is a level the synthesis builds at from the minimum ``gamma``.

    It is ``(1 + back_off) gamma`` after the back-off re-solve, or ``gamma`` when there was none
    or it failed (:func:`lpv.synthesis.output_feedback.synthesize`); both are dimensionless.
    """
    if not (np.isfinite(gamma) and gamma > 0):
        return False
    return agrees(gamma_design, gamma * (1.0 + back_off), FIGURE_RTOL) or agrees(
        gamma_design, gamma, FIGURE_RTOL
    )


def recompute_lpv_of(nominal, stored: StoredOfDesign):
    """The design of a stored entry rebuilt on the current model, every figure recomputed.

    Parameters
    ----------
    nominal : nonlinear.vehicle.VehicleModel
        The model the design is said to be made for (its plants are linearised afresh).
    stored : StoredOfDesign
        The entry read back.

    Returns
    -------
    design : VehicleOfDesign or None
        The design with the rebuilt controller, the recomputed result and the fresh plant and
        trims (``from_cache`` as stored); None when the entry does not hold up.
    why : str
        ``""``, or one sentence saying what does not hold.
    """
    p = stored.spec
    grid = design_grid(p)
    if not np.array_equal(np.asarray(stored.grid_deg, dtype=float), grid):
        return None, "its grid is not its specification's"
    if not _levels_consistent(float(stored.gamma), float(stored.gamma_design), p.back_off):
        return None, (
            "its levels are not those of its synthesis (the design level must be gamma or "
            f"(1 + back_off) gamma, back_off {p.back_off:g})"
        )
    trims = tuple(trim(nominal, float(s), p.attitude_deg).u for s in grid)
    if len(stored.trim_u_Nm) != grid.size or not all(
        agrees(a, b, PLANT_RTOL) for a, b in zip(stored.trim_u_Nm, trims)
    ):
        return None, "its trims are not the current model's"
    plant = gridded_plant(nominal, p, grid)
    basis = design_basis(p, grid)
    result = result_from_solution(
        plant,
        [np.asarray(x, dtype=float) for x in stored.X],
        [np.asarray(y, dtype=float) for y in stored.Y],
        {name: np.asarray(m, dtype=float) for name, m in zip(FREE, stored.free)},
        basis_X=basis,
        basis_Y=basis,
        rate_bound=design_rate_bound(p, basis),
        gamma=float(stored.gamma),
        gamma_design=float(stored.gamma_design),
        status=str(stored.status),
        back_off=p.back_off,
        x_bound=X_BOUND,
        solver=str(stored.solver),
        solve_time_s=float(stored.solve_time_s),
        numerics=tuple(stored.numerics),
    )
    if result.certified != bool(stored.certified):
        return None, (
            f"its certificate does not give its verdict on the current model's plants "
            f"({result.message})"
        )
    if not agrees(result.gamma_certified, stored.gamma_certified, FIGURE_RTOL) or not agrees(
        result.frozen_hinf, stored.frozen_hinf, FIGURE_RTOL
    ):
        return None, "its stored figures are not those of its certificate"
    systems, removed = flown_systems(result, p)
    same_flown = tuple(removed) == tuple(stored.removed_states) and all(
        len(s) == 4 and all(agrees(s[i], f[m], FIGURE_RTOL) for i, m in enumerate("ABCD"))
        for s, f in zip(stored.systems, systems)
    )
    if len(stored.systems) != len(systems) or not same_flown:
        return None, "its flown systems are not the residualisation of its controller"
    design = VehicleOfDesign(
        p,
        result,
        plant,
        trims,
        systems,
        removed,
        float(stored.design_time_s),
        from_cache=bool(stored.from_cache),
    )
    return design, ""
