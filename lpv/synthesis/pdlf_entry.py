"""The design cache's form of a ``pdlf`` design, and its re-check when it is read back.

An entry of the design cache (:mod:`lpv.cache`, kind ``"pdlf"``) is data anyone who can write the
folder may have edited, so it holds only what the solver gave - the certificate's basis
coefficients ``X~_i``, ``Y~_i`` in the LMIs' scaled coordinates, the level ``gamma``, the effort
bound ``rho``, the status, the verdict and its message, the largest LMI eigenvalue and the solve
times - with the specification and the trim table. The design plants are not stored.
:func:`recompute_pdlf` trusts none of the figures: it linearises the design plants afresh on the
requested nominal model (:func:`lpv.synthesis.pdlf_design.design_plants`), judges the stored
solution on them with the synthesis' own NumPy code
(:func:`lpv.synthesis.pdlf_synthesis.certify_pdlf`: every LMI's largest eigenvalue, then the
frozen closed loop of ``K = Y X^-1`` at every grid point against the decay rate and the level),
and requires

* the stored trim table to be the current model's (:data:`PLANT_RTOL`), every trim within the
  surface limits,
* the certificate to hold on the fresh plants (the verdict *certified*),
* a fixed level to be the specification's,
* the stored largest eigenvalue and message to be the recomputed ones (:data:`FIGURE_RTOL`; they
  are the same arithmetic on the same numbers, so a genuine entry meets it exactly).

The design served carries the recomputed result and the fresh plants, so what is printed of it is
true of what it flies, and it is the fresh design bit for bit (its gain table, its figures),
except for ``from_cache``. ``rho``, the solver's effort bound, is not part of the certificate and
is served as stored. Units: those of :mod:`lpv.synthesis.pdlf_design`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lpv.analysis.agreement import agrees
from lpv.controllers.schedule import ScheduleTable
from lpv.gridded import polynomial_basis
from lpv.synthesis.pdlf_design import PdlfDesign, PdlfSpec, design_plants, flown_schedule
from lpv.synthesis.pdlf_synthesis import PdlfResult, certify_pdlf

__all__ = ["FIGURE_RTOL", "PLANT_RTOL", "StoredPdlfDesign", "recompute_pdlf"]

#: Relative tolerance of a stored trim against the current model's
PLANT_RTOL = 1e-9
#: Relative tolerance of a stored figure (the largest LMI eigenvalue) against the recomputed one
FIGURE_RTOL = 1e-9


@dataclass(frozen=True)
class StoredPdlfDesign:
    """What the design cache keeps of a ``pdlf`` design (module docstring).

    Attributes
    ----------
    spec : PdlfSpec
        The design specification.
    status : str
        Solver status of the synthesis.
    certified : bool
        The synthesis' verdict.
    message : str
        Its one-sentence summary.
    gamma : float
        The level solved for [-].
    rho : float or None
        The effort bound of a fixed-level solve [-].
    residual : float
        Largest eigenvalue over every LMI (NumPy, scaled problem) [-].
    X_lmi, Y_lmi : tuple of ndarray
        The solver's ``X~_i`` (9, 9) and ``Y~_i`` (3, 9), scaled coordinates.
    compile_time_s, solve_time_s : float
        cvxpy's compilation and the solver's wall times of the original solve [s].
    trim_sigma_deg : ndarray
        The design sweeps [deg].
    trim_u : ndarray
        Trim moment per design sweep (N, 3) [N m].
    design_time_s : float
        Processor time of the original design [s].
    from_cache : bool
        Read from the design cache.
    """

    spec: PdlfSpec
    status: str
    certified: bool
    message: str
    gamma: float
    rho: float | None
    residual: float
    X_lmi: tuple
    Y_lmi: tuple
    compile_time_s: float
    solve_time_s: float
    trim_sigma_deg: np.ndarray
    trim_u: np.ndarray
    design_time_s: float
    from_cache: bool = False

    @classmethod
    def of(cls, design: PdlfDesign) -> StoredPdlfDesign:
        """The stored form of a design that has a solution.

        Parameters
        ----------
        design : PdlfDesign
            The design (its synthesis gave ``X_i``, ``Y_i``).

        Returns
        -------
        StoredPdlfDesign
            Its solution, verdict, times and trim table.
        """
        r = design.result
        if not r.X_lmi:
            raise TypeError("a pdlf design without a solution is not stored")
        return cls(
            spec=design.spec,
            status=str(r.status),
            certified=bool(r.certified),
            message=str(r.message),
            gamma=float(r.gamma),
            rho=None if r.rho is None else float(r.rho),
            residual=float(r.residual),
            X_lmi=tuple(np.asarray(x, dtype=float) for x in r.X_lmi),
            Y_lmi=tuple(np.asarray(y, dtype=float) for y in r.Y_lmi),
            compile_time_s=float(r.compile_time_s),
            solve_time_s=float(r.solve_time_s),
            trim_sigma_deg=np.asarray(design.trim_sigma_deg, dtype=float),
            trim_u=np.asarray(design.trim_u, dtype=float),
            design_time_s=float(design.design_time_s),
            from_cache=design.from_cache,
        )

    def _result(self) -> PdlfResult:
        """The stored ``X_i``, ``Y_i`` in physical units (the arithmetic of ``certify_pdlf``)."""
        opts = self.spec.options
        n, m = np.shape(self.Y_lmi[0])[1], np.shape(self.Y_lmi[0])[0]
        tx = np.ones(n) if opts.state_scale is None else np.asarray(opts.state_scale, dtype=float)
        tu = np.ones(m) if opts.input_scale is None else np.asarray(opts.input_scale, dtype=float)
        return PdlfResult(
            self.status,
            self.certified,
            self.message,
            self.gamma,
            X=tuple(np.asarray(x) * tx[:, None] * tx[None, :] for x in self.X_lmi),
            Y=tuple(np.asarray(y) * tu[:, None] * tx[None, :] for y in self.Y_lmi),
            options=opts,
        )

    def schedule_table(self, samples: int = 41) -> ScheduleTable:
        """The flown schedule of the stored solution (:func:`flown_schedule`), ``samples`` gains."""
        basis = polynomial_basis(self.spec.grid_deg, self.spec.basis)
        return flown_schedule(
            self.spec, basis, self._result(), self.trim_sigma_deg, self.trim_u, samples
        )


def recompute_pdlf(nominal, stored: StoredPdlfDesign):
    """The design of a stored entry rebuilt on the current model, its certificate re-checked.

    Parameters
    ----------
    nominal : nonlinear.vehicle.VehicleModel
        The model the design is said to be made for (its design plants are linearised afresh).
    stored : StoredPdlfDesign
        The entry read back.

    Returns
    -------
    design : PdlfDesign or None
        The design with the fresh plants and trims and the recomputed result (``from_cache`` as
        stored); None when the entry does not hold up.
    why : str
        ``""``, or one sentence saying what does not hold.
    """
    spec = stored.spec
    grid = spec.grid_deg
    if not np.array_equal(np.asarray(stored.trim_sigma_deg, dtype=float), grid):
        return None, "its trim sweeps are not its specification's grid"
    n_basis = polynomial_basis(grid, spec.basis).size
    shapes_ok = (
        len(stored.X_lmi) == n_basis
        and len(stored.Y_lmi) == n_basis
        and all(np.shape(x) == (9, 9) for x in stored.X_lmi)
        and all(np.shape(y) == (3, 9) for y in stored.Y_lmi)
        and all(np.all(np.isfinite(a)) for a in (*stored.X_lmi, *stored.Y_lmi))
    )
    if not shapes_ok:
        return None, f"its certificate is not {n_basis} finite matrices X (9 x 9) and Y (3 x 9)"
    plant, points = design_plants(
        nominal,
        grid,
        weights=spec.weights,
        attitude_deg=spec.attitude_deg,
        rate_bound_deg_s=spec.rate_bound_deg_s,
        basis=spec.basis,
        rate_terms=spec.rate_terms,
    )
    trims = np.array([dp.trim.u for dp in points])
    if not all(dp.trim.within_limits for dp in points) or not agrees(
        stored.trim_u, trims, PLANT_RTOL
    ):
        return None, "its trims are not the current model's"
    if spec.options.gamma is not None and float(stored.gamma) != float(spec.options.gamma):
        return None, f"its level {stored.gamma:g} is not the specification's {spec.options.gamma:g}"
    result = certify_pdlf(
        plant,
        spec.options,
        str(stored.status),
        stored.X_lmi,
        stored.Y_lmi,
        float(stored.gamma),
        None if stored.rho is None else float(stored.rho),
        compile_time_s=float(stored.compile_time_s),
        solve_time_s=float(stored.solve_time_s),
    )
    if not result.certified:
        return None, (
            f"its certificate does not hold on the current model's plants ({result.message})"
        )
    if not agrees(result.residual, stored.residual, FIGURE_RTOL) or result.message != str(
        stored.message
    ):
        return None, "its stored figures are not those of its certificate"
    design = PdlfDesign(
        spec,
        plant,
        result,
        plant.grid.copy(),
        trims,
        float(stored.design_time_s),
        from_cache=bool(stored.from_cache),
    )
    return design, ""
