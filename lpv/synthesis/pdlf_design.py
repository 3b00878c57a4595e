"""The rate-bounded (``pdlf``) design of the vehicle.

One smooth gain ``K(sigma)`` for the whole sweep range.

The design plants are the ref [9] design models (:func:`lpv.linearize.design_point`) on a sweep
grid, with the plant's own sweep-rate term ``sigma_dot A_rate``
(:func:`lpv.rate_jacobian.rate_jacobian`; the unsteady morphing moment and the sweep mechanism are
outside, as in the analysis). The synthesis is :func:`lpv.synthesis.pdlf_synthesis.synthesize_pdlf`;
the gain flown is ``K(sigma) = Y(sigma) X(sigma)^-1`` sampled on a fine table and blended linearly
between neighbouring samples by :mod:`lpv.controllers.schedule` (:meth:`PdlfDesign.schedule_table`),
so the controllers' compiled schedule flies it. Units: sweep [deg], rate bound [deg/s].
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Annotated, ClassVar

import numpy as np
from pydantic import Field, model_validator

from lpv.controllers.schedule import ScheduleTable, schedule_table
from lpv.gridded import Basis, GriddedLPV, polynomial_basis
from lpv.linearize import SWEEP_LIMITS_DEG, Weights, design_point
from lpv.rate_jacobian import rate_jacobian
from lpv.synthesis.pdlf_synthesis import GriddedPlant, PdlfOptions, PdlfResult, synthesize_pdlf
from nonlinear.plant import R_matrix
from nonlinear.vehicle import DEG
from safeio.description import Spec
from safeio.errors import ConfigError

__all__ = [
    "INPUT_SCALE",
    "STATE_SCALE",
    "PdlfDesign",
    "PdlfSpec",
    "design_pdlf",
    "design_plants",
    "flown_schedule",
    "gains_at",
]

#: Scaling of the design state [e1 (rad), e2 (rad/s), xi (rad s)] of the LMIs: 0.1 deg, 0.1 deg/s,
#: 0.1 deg s.
STATE_SCALE = (0.1 * DEG,) * 9
#: Scaling of the moment input [N m]: the 250 N m actuator capability.
INPUT_SCALE = (250.0,) * 3


def _default_options() -> PdlfOptions:
    """ref [9]'s decay 0.5 and gamma 3.5, strictness 1e-4, the physical scaling of the LMIs."""
    return PdlfOptions(
        decay=0.5, gamma=3.5, epsilon=1e-4, state_scale=STATE_SCALE, input_scale=INPUT_SCALE
    )


#: a sweep of the design range: the model's range [deg]
SweepDeg = Annotated[float, Field(ge=SWEEP_LIMITS_DEG[0], le=SWEEP_LIMITS_DEG[1])]


class PdlfSpec(Spec):
    """A pdlf design: grid, rate bound, basis, LMI options, weights, operating attitude.

    Each field's bounds are declared once, in its ``Field``; a bad value raises
    :class:`~safeio.errors.ConfigError` on ``pdlf.<field>`` stating its range.
    """

    prefix: ClassVar[str] = "pdlf"

    sweep_range_deg: tuple[SweepDeg, SweepDeg] = Field(
        (5.0, 25.0), description="designed sweep range, start < end, within the model's range [deg]"
    )
    n_points: int = Field(
        9, ge=2, le=60, description="equally spaced design sweeps, ends included [-]"
    )
    rate_bound_deg_s: float = Field(
        10.0, ge=0.0, le=1e4, description="bound nu on |sigma_dot| [deg/s]"
    )
    basis: str = Field(
        "1,s,s2",
        description="monomials of the normalised sweep, e.g. 1,s,s2 "
        "(lpv.gridded.polynomial_basis) [-]",
    )
    options: PdlfOptions = Field(
        default_factory=_default_options,
        description="decay, level, pole "
        "disk, gain bound, strictness, solver (default ref [9]'s decay 0.5 "
        "and gamma 3.5) [-]",
    )
    weights: Weights = Field(default_factory=Weights, description="performance weights of z [-]")
    attitude_deg: tuple[float, float, float] = Field(
        (0.0, 10.15, 0.0), description="operating attitude [deg]"
    )
    rate_terms: bool = Field(True, description="carry the plant's sweep-rate term [-]")

    @model_validator(mode="after")
    def _range_and_basis(self):
        lo, hi = self.sweep_range_deg
        if not lo < hi:
            raise ValueError(
                f"sweep_range_deg: must satisfy start < end [deg] (got {lo:g}, {hi:g})"
            )
        try:
            polynomial_basis(np.array([lo, hi]), self.basis)
        except ConfigError as err:
            raise ValueError(f"basis: {err.message}") from None
        return self

    @property
    def grid_deg(self) -> np.ndarray:
        return np.linspace(*self.sweep_range_deg, self.n_points)

    def as_dict(self) -> dict:
        return {
            "method": "pdlf",
            "sweep_range_deg": list(self.sweep_range_deg),
            "n_points": self.n_points,
            "rate_bound_deg_s": self.rate_bound_deg_s,
            "basis": self.basis,
            "options": self.options.as_dict(),
            "weights": {"W_e": list(self.weights.W_e), "W_u": list(self.weights.W_u)},
            "attitude_deg": list(self.attitude_deg),
            "rate_terms": self.rate_terms,
        }


def design_plants(
    nominal,
    grid_deg,
    *,
    weights: Weights | None = None,
    attitude_deg=(0.0, 10.15, 0.0),
    rate_bound_deg_s: float = 0.0,
    basis: str | Basis = "1,s,s2",
    rate_terms: bool = True,
):
    """The design models on a grid as a :class:`GriddedPlant`, and their design points (trims).

    Parameters
    ----------
    nominal : VehicleModel
        The model linearised (a controller's nominal one).
    grid_deg : array_like
        Increasing design sweeps [deg].
    weights : Weights, optional
        Performance weights of z.
    attitude_deg : sequence of 3 float, optional
        Operating attitude [deg].
    rate_bound_deg_s : float, optional
        Bound nu on the sweep rate [deg/s].
    basis : str or Basis, optional
        Basis of X(sigma) and Y(sigma) (:func:`lpv.gridded.polynomial_basis`).
    rate_terms : bool, optional
        Carry the plant's sweep-rate term in A.

    Returns
    -------
    plant : GriddedPlant
        The design models on the grid.
    points : list of DesignPoint
        The design point (trim and linearisation) at each sweep.
    """
    grid = np.asarray(grid_deg, dtype=float).ravel()
    att = np.asarray(attitude_deg, dtype=float)
    points = [design_point(nominal, s, weights=weights, attitude_deg=att) for s in grid]
    A_rate = None
    if rate_terms:
        A_rate = np.zeros((grid.size, 9, 9))
        for k, dp in enumerate(points):
            A1, _ = rate_jacobian(nominal, dp.trim)
            T = np.eye(6)
            T[3:, 3:] = R_matrix(dp.trim.attitude)
            A_rate[k, :6, :6] = T @ A1 @ np.linalg.inv(T) * DEG  # per deg/s
    if not isinstance(basis, Basis):
        basis = polynomial_basis(grid, basis)
    notes = (
        "Jdot*omega in A(sigma, sigma_dot)" if rate_terms else "Jdot*omega left out of A",
        (
            "unsteady morphing moment K_us*sigma_dot and the sweep mechanism left out (as in the "
            "analysis)"
        ),
        "surface actuators left out (the design model)",
    )
    plant = GriddedPlant(
        grid,
        np.array([dp.A for dp in points]),
        np.array([dp.B for dp in points]),
        np.array([dp.Bw for dp in points]),
        np.array([dp.C for dp in points]),
        np.array([dp.D for dp in points]),
        basis,
        rate_bound_deg_s,
        A_rate,
        notes,
    )
    return plant, points


def gains_at(spec: PdlfSpec, basis: Basis, result: PdlfResult, sweep_deg) -> np.ndarray:
    """``K(sigma) = Y(sigma) X(sigma)^-1`` at sweeps inside the design range.

    Parameters
    ----------
    spec : PdlfSpec
        The design specification (its sweep range).
    basis : Basis
        The basis of ``X(sigma)`` and ``Y(sigma)`` on the design grid.
    result : PdlfResult
        The synthesis (its ``X_i``, ``Y_i``).
    sweep_deg : float or array_like
        Sweeps [deg] within the design range.

    Returns
    -------
    ndarray
        Shape (M, 3, 9) [N m per design-state unit].
    """
    if not result.X:
        raise ConfigError("pdlf design", f"has no gain: {result.message}")
    sig = np.atleast_1d(np.asarray(sweep_deg, dtype=float))
    lo, hi = spec.sweep_range_deg
    if not np.all((sig >= lo - 1e-9) & (sig <= hi + 1e-9)):  # NaN fails too
        raise ConfigError(
            "sweep_deg", f"must lie in the design range [{lo:g}, {hi:g}] deg", sig.tolist()
        )
    values = basis.at(sig).values
    return np.array([result.gain(v) for v in values])


def flown_schedule(
    spec: PdlfSpec, basis: Basis, result: PdlfResult, trim_sigma_deg, trim_u, samples: int = 41
) -> ScheduleTable:
    """The schedule (:func:`lpv.controllers.schedule.schedule_table`) flying ``K(sigma)``.

    ``samples`` equally spaced gains over the range, each a region centred on its sample, and
    blending bands of 0.999 of the half-width between them: linear interpolation of the gain
    between neighbouring samples, up to 0.1 % of the spacing held flat.

    Parameters
    ----------
    spec : PdlfSpec
        The design specification (its sweep range).
    basis : Basis
        The basis of ``X(sigma)`` and ``Y(sigma)`` on the design grid.
    result : PdlfResult
        The synthesis.
    trim_sigma_deg, trim_u : ndarray
        The trim table: design sweeps [deg] and trim moments (N, 3) [N m].
    samples : int, optional
        Gains sampled over the range, 2..400.

    Returns
    -------
    ScheduleTable
        What the compiled law reads.
    """
    if not isinstance(samples, (int, np.integer)) or not 2 <= samples <= 400:
        raise ConfigError("samples", "must be an integer in [2, 400]", samples)
    lo, hi = spec.sweep_range_deg
    centres = np.linspace(lo, hi, samples)
    boundaries = 0.5 * (centres[1:] + centres[:-1])
    overlap = 0.4995 * (centres[1] - centres[0])
    return schedule_table(
        boundaries * DEG,
        overlap * DEG,
        list(gains_at(spec, basis, result, centres)),
        np.asarray(trim_sigma_deg) * DEG,
        trim_u,
    )


@dataclass(frozen=True)
class PdlfDesign:
    """A pdlf design of the vehicle: spec, plants, synthesis, trim table.

    Attributes
    ----------
    spec : PdlfSpec
    plant : GriddedPlant
    result : PdlfResult
    trim_sigma_deg, trim_u : ndarray
        u_trim at the design sweeps [deg], [N m].
    design_time_s : float
        Processor time of the linearisation and synthesis [s] (the original one on a cache hit).
    from_cache : bool
        Read back from the design cache (:mod:`lpv.synthesis.pdlf_entry`) and re-checked.
    """

    spec: PdlfSpec
    plant: GriddedPlant
    result: PdlfResult
    trim_sigma_deg: np.ndarray
    trim_u: np.ndarray
    design_time_s: float
    from_cache: bool = False

    @property
    def certified(self) -> bool:
        return self.result.certified

    def gain_at(self, sweep_deg) -> np.ndarray:
        """``K(sigma)`` [N m per design-state unit] at sweeps ``sweep_deg`` [deg] inside the design
        range, shape (M, 3, 9)."""
        return gains_at(self.spec, self.plant.basis, self.result, sweep_deg)

    def schedule_table(self, samples: int = 41) -> ScheduleTable:
        """The schedule (:func:`flown_schedule`) flying ``K(sigma)`` with ``samples`` gains."""
        return flown_schedule(
            self.spec, self.plant.basis, self.result, self.trim_sigma_deg, self.trim_u, samples
        )

    def closed_loop(self, grid_deg, nominal, *, basis: str | Basis | None = None) -> GriddedLPV:
        """The closed loop ``d -> z`` with ``K(sigma)`` on another grid, re-linearised.

        For the analysis.
        """
        plant, _ = design_plants(
            nominal,
            grid_deg,
            weights=self.spec.weights,
            attitude_deg=self.spec.attitude_deg,
            rate_bound_deg_s=self.spec.rate_bound_deg_s,
            rate_terms=self.spec.rate_terms,
            basis=self.spec.basis if basis is None else basis,
        )
        K = self.gain_at(plant.grid)
        A = plant.A + plant.B @ K
        C = plant.C + plant.D @ K
        return GriddedLPV(
            plant.grid,
            A,
            plant.Bw,
            C,
            np.zeros((plant.grid.size, C.shape[1], plant.Bw.shape[2])),
            plant.basis,
            plant.rate_bound,
            plant.A_rate,
            parameter_unit="deg",
            notes=plant.notes,
            label="pdlf",
        )

    def as_dict(self) -> dict:
        """Self-contained JSON: per grid point A, B, Bw, C, D and K, the X_i and Y_i."""
        res = self.result.as_dict()
        K = res.pop("K")
        pts = []
        for k, s in enumerate(self.plant.grid):
            pts.append(
                {
                    "sigma_deg": float(s),
                    "A": self.plant.A[k].tolist(),
                    "B": self.plant.B[k].tolist(),
                    "Bw": self.plant.Bw[k].tolist(),
                    "C": self.plant.C[k].tolist(),
                    "D": self.plant.D[k].tolist(),
                    "A_rate": None if self.plant.A_rate is None else self.plant.A_rate[k].tolist(),
                    "basis": self.plant.basis.values[k].tolist(),
                    "basis_derivative": self.plant.basis.derivatives[k].tolist(),
                    "u_trim": self.trim_u[k].tolist(),
                    "K": None if K is None else K[k],
                }
            )
        return {
            "spec": self.spec.as_dict(),
            "certified": self.certified,
            "design_time_s": self.design_time_s,
            "synthesis": res,
            "grid_points": pts,
            "notes": list(self.plant.notes),
        }


def design_pdlf(nominal, spec: PdlfSpec | None = None) -> PdlfDesign:
    """Linearise on the grid and synthesise ``X(sigma)``, ``Y(sigma)``.

    It never raises on infeasibility.

    Parameters
    ----------
    nominal : VehicleModel
        The model linearised (a controller's nominal one).
    spec : PdlfSpec, optional
        The design specification (default :class:`PdlfSpec`).

    Returns
    -------
    PdlfDesign
        The synthesis, the grid, the trims and the sampled schedule.
    """
    spec = PdlfSpec() if spec is None else spec
    start = time.perf_counter()
    plant, points = design_plants(
        nominal,
        spec.grid_deg,
        weights=spec.weights,
        attitude_deg=spec.attitude_deg,
        rate_bound_deg_s=spec.rate_bound_deg_s,
        basis=spec.basis,
        rate_terms=spec.rate_terms,
    )
    bad = [f"{dp.sigma_deg:g} deg" for dp in points if not dp.trim.within_limits]
    if bad:
        result = PdlfResult(
            "trim_infeasible",
            False,
            f"trim needs more than the surface deflection limit at {', '.join(bad)}; not solved",
            options=spec.options,
        )
    else:
        result = synthesize_pdlf(plant, spec.options)
    return PdlfDesign(
        spec,
        plant,
        result,
        plant.grid.copy(),
        np.array([dp.trim.u for dp in points]),
        time.perf_counter() - start,
    )
