"""Regional LPV state-feedback design by LMIs, switched by sweep angle (ref [9]).

Reading of the printed parameters (gamma = 3.5, delta_sigma = 5 deg,
lambda = 0.5, epsilon = 1e-4, n_c = 4, sigma in [5, 25] deg): the sweep range
is cut into ``n_c`` regions of width ``delta_sigma``; in each, one gain
``K_j = Y_j X_j^-1`` is synthesised (:mod:`lpv.synthesis.lmi`) for the design models
(:func:`lpv.linearize.design_point`) at the region's grid points, widened by
the overlap bands of half-width ``delta_o`` around the interior boundaries.

Grid of region ``j = [lo, hi]``: ``points_per_region`` equally spaced points
from ``lo`` to ``hi`` (at least the ends and the middle), and for every
interior boundary ``b`` of the region the band points ``b - delta_o, b,
b + delta_o``: adjacent regions therefore share their band's grid points. In
strict mode (``strict=True``) all regions share one certificate X (sharing X
between neighbours chains through the range), so every blended gain meets
the decay, disk and level LMIs at the shared band points (the LMIs are
affine in Y).

Regions that leave the model's sweep range, or whose trim would need more
than the surface deflection limit, are reported (status
``outside_model_range`` / ``trim_infeasible``) instead of solved.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from pydantic import Field, model_validator

from lpv.controllers.schedule import ScheduleTable, schedule_table
from lpv.linearize import SWEEP_LIMITS_DEG, DesignPoint, design_point, trim
from lpv.specs import LmiSpec, Spec, Weights
from lpv.synthesis.lmi import LinearPlant, Synthesis, synthesize
from lpv.synthesis.relax import ADVISED_STATUSES, Relaxation, relax
from nonlinear.vehicle import DEG
from safeio.description import entries
from safeio.errors import ConfigError

__all__ = [
    "RegionDesign",
    "RegionalDesign",
    "RegionalSpec",
    "ScheduledDesign",
    "design_regional",
    "region_grid",
]

#: an operating attitude (roll, pitch, yaw) [deg]
AttitudeDeg = entries(3, ge=-180.0, le=180.0)


class RegionalSpec(Spec):
    """A regional design: regions, overlap, LMI specification, weights, operating attitude.

    The LMI defaults are the printed ref [9] parameters (gamma = 3.5, lambda = 0.5,
    epsilon = 1e-4) with the scaling chosen from the plants, the same as ``LmiSpec()``.
    """

    prefix: ClassVar[str] = "lpv"

    sweep_range_deg: tuple[float, float] = Field(
        (5.0, 25.0), description="designed sweep range, start < end [deg]"
    )
    n_regions: int = Field(4, ge=1, le=50, description="number of regions n_c [-]")
    overlap_deg: float = Field(
        1.0,
        ge=0.0,
        le=90.0,
        description="half-width delta_o of each overlap band, < half a region [deg]",
    )
    points_per_region: int = Field(
        3, ge=2, le=50, description="equally spaced grid points per region, ends included [-]"
    )
    lmi: LmiSpec = Field(
        default_factory=LmiSpec, description="decay, level, strictness, disk, gain bound, scaling"
    )
    weights: Weights = Field(default_factory=Weights, description="performance weights of z")
    attitude_deg: AttitudeDeg = Field(
        (0.0, 10.15, 0.0),
        description="operating attitude Omega* of the linearisations, |pitch| < 85 [deg]",
    )
    strict: bool = Field(
        False, description="one certificate X shared by all regions (provably stable blends)"
    )

    @model_validator(mode="after")
    def _consistent(self):
        lo, hi = self.sweep_range_deg
        if not lo < hi:
            raise ValueError("sweep_range_deg: must have start < end [deg]")
        width = (hi - lo) / self.n_regions
        if self.n_regions > 1 and self.overlap_deg >= width / 2:
            raise ValueError(
                f"overlap_deg: must be >= 0 and < half the region width ({width / 2:g} deg)"
            )
        if abs(self.attitude_deg[1]) >= 85.0:
            raise ValueError("attitude_deg: the pitch must satisfy |pitch| < 85 deg")
        return self

    @property
    def width_deg(self) -> float:
        """Region width delta_sigma [deg]."""
        return (self.sweep_range_deg[1] - self.sweep_range_deg[0]) / self.n_regions

    @property
    def boundaries_deg(self) -> np.ndarray:
        """Interior region boundaries [deg]."""
        lo = self.sweep_range_deg[0]
        return lo + self.width_deg * np.arange(1, self.n_regions)

    def region_limits_deg(self, j: int) -> tuple[float, float]:
        lo = self.sweep_range_deg[0]
        return lo + j * self.width_deg, lo + (j + 1) * self.width_deg


def region_grid(spec: RegionalSpec, j: int) -> np.ndarray:
    """Design grid of region ``j`` [deg]: equally spaced points plus its overlap-band points.

    Parameters
    ----------
    spec : RegionalSpec
        The regional design specification.
    j : int
        Region position, from 0 (region number ``j + 1``).

    Returns
    -------
    numpy.ndarray
        Increasing sweeps [deg].
    """
    lo, hi = spec.region_limits_deg(j)
    pts = list(np.linspace(lo, hi, spec.points_per_region))
    ov = spec.overlap_deg
    if ov > 0:
        if j > 0:
            pts += [lo - ov, lo, lo + ov]
        if j < spec.n_regions - 1:
            pts += [hi - ov, hi, hi + ov]
    return np.unique(np.round(pts, 12))


@dataclass(frozen=True)
class RegionDesign:
    """One region: its sweep interval, grid, design models and synthesis outcome.

    Regions are numbered from 1 wherever a person reads the number (:attr:`number`: the name
    ``"region 1"``, the messages, the command line, the designer, :meth:`RegionalDesign.to_pandas`);
    ``index`` is the region's position in ``RegionalDesign.regions``, from 0 as in any sequence.

    Attributes
    ----------
    index : int
        Position in ``RegionalDesign.regions``, from 0 (``number - 1``).
    limits_deg : tuple of 2 float
        The region's sweep interval [deg].
    grid_deg : tuple of float
        Its design grid, overlap-band points included [deg].
    points : tuple of DesignPoint
        The design models there.
    synthesis : Synthesis
        The LMI synthesis outcome: gain, certificate, status, times.
    relaxation : Relaxation or None
        For a region whose status says nothing about what binds: which family binds and the
        least-relaxed alternatives found (:func:`lpv.synthesis.relax.relax`; also in the message);
        else None.
    """

    index: int
    limits_deg: tuple[float, float]
    grid_deg: tuple[float, ...]
    points: tuple[DesignPoint, ...]
    synthesis: Synthesis
    relaxation: Relaxation | None = None

    @property
    def number(self) -> int:
        """The region's number, from 1, as in its name and every message [-]."""
        return self.index + 1

    @property
    def K(self) -> np.ndarray | None:
        """The region's gain ``synthesis.K`` [N m per design-state unit], for ``du = +K x``
        (python-control's ``u = -K x`` gain is ``-K``); None if not solved."""
        return self.synthesis.K

    @property
    def certified(self) -> bool:
        """The region's synthesis is certified (``synthesis.certified``)."""
        return self.synthesis.certified

    def as_dict(self) -> dict:
        """Region report; every grid point holds what re-checking it needs, on its own.

        Per grid point: the design model A, B, Bw, C, D, the trim, the region's gain K,
        the scaling the LMIs were solved in, the solver, its status and times, and the
        recomputed decay rate and H-infinity norm.
        """
        syn = self.synthesis.as_dict()
        last = self.synthesis.last_attempt
        solve = {
            "state_scale": None if last is None else list(last.state_scale),
            "input_scale": None if last is None else list(last.input_scale),
            "scaling": None if last is None else last.scaling,
            "solver": None if last is None else last.solver,
            "status": self.synthesis.status,
            "solve_time_s": self.synthesis.solve_time_s,
            "compile_time_s": self.synthesis.compile_time_s,
        }
        pts = []
        for k, dp in enumerate(self.points):
            entry = {
                "sigma_deg": dp.sigma_deg,
                "A": dp.A.tolist(),
                "B": dp.B.tolist(),
                "Bw": dp.Bw.tolist(),
                "C": dp.C.tolist(),
                "D": dp.D.tolist(),
                "u_trim": dp.trim.u.tolist(),
                "trim_surfaces_deg": (dp.trim.surfaces / DEG).tolist(),
                "K": syn["K"],
                **solve,
            }
            if k < len(self.synthesis.points):
                pr = self.synthesis.points[k]
                entry.update(decay=pr.decay, hinf=pr.hinf)
            pts.append(entry)
        syn.pop("points")
        out = {
            "index": self.index,
            "limits_deg": list(self.limits_deg),
            "grid_deg": list(self.grid_deg),
            "synthesis": syn,
            "grid_points": pts,
        }
        if self.relaxation is not None:
            out["relaxation"] = dataclasses.asdict(self.relaxation)
        return out


@dataclass(frozen=True)
class ScheduledDesign:
    """A gain per region of a :class:`RegionalSpec` layout, with the trim table: what is flown.

    The common part of :class:`RegionalDesign` (LMI gains) and :class:`lpv.synthesis.lqr.LqrDesign`
    (LQR gains): the same fields, the gains and the packed schedule.

    Attributes
    ----------
    spec : RegionalSpec or lpv.synthesis.lqr.LqrSpec
        The specification (:attr:`layout` is its regional layout).
    regions : tuple
        One region per interval of the layout, each with its gain ``K`` (None if not solved).
    trim_sigma_deg, trim_u : ndarray
        Trim table for the feed-forward u_trim(sigma): sweeps [deg], moments [N m] (one row
        per sweep).
    design_time_s : float
        Wall time of the design [s] (of the original design when cached).
    from_cache : bool
        Read from the design cache (:mod:`lpv.cache`) instead of designed.
    """

    spec: object
    regions: tuple
    trim_sigma_deg: np.ndarray
    trim_u: np.ndarray
    design_time_s: float
    from_cache: bool = False

    @property
    def layout(self) -> RegionalSpec:
        """The regional layout of the gains: sweep range, boundaries, overlap [deg]."""
        return self.spec

    @property
    def gains(self) -> list[np.ndarray]:
        """The regions' gains ``K`` in order [N m per design-state unit]."""
        return [r.K for r in self.regions]

    def schedule_table(self) -> ScheduleTable:
        """The schedule of the gains and the trim table, as the compiled law reads it.

        Returns
        -------
        lpv.controllers.schedule.ScheduleTable
            Boundaries and overlap of the layout, the gains and the trim table
            (:func:`lpv.controllers.schedule.schedule_table`).
        """
        lay = self.layout
        return schedule_table(
            lay.boundaries_deg * DEG,
            lay.overlap_deg * DEG,
            self.gains,
            self.trim_sigma_deg * DEG,
            self.trim_u,
        )

    def trim_table_dict(self) -> dict:
        """The trim table, JSON-ready: ``sigma_deg`` [deg] and ``u_trim`` [N m]."""
        return {"sigma_deg": self.trim_sigma_deg.tolist(), "u_trim": self.trim_u.tolist()}


@dataclass(frozen=True)
class RegionalDesign(ScheduledDesign):
    """A complete regional design (the ``lpv design`` result): LMI gains, one per region.

    Attributes
    ----------
    spec : RegionalSpec
    regions : tuple of RegionDesign
    trim_sigma_deg, trim_u : ndarray
        Trim table for the feed-forward u_trim(sigma) (every grid point of every region).
    design_time_s : float
        Wall time of linearisation plus synthesis [s] (of the original solve when cached).
    from_cache : bool
        Read from the design cache (:mod:`lpv.cache`) instead of solved.
    """

    @property
    def certified(self) -> bool:
        """Every region certified."""
        return all(r.certified for r in self.regions)

    def schedule_table(self) -> ScheduleTable:
        """The schedule (:func:`lpv.controllers.schedule.schedule_table`).

        It needs every region's gain.
        """
        missing = [r.synthesis.name for r in self.regions if r.synthesis.K is None]
        if missing:
            reasons = "; ".join(r.synthesis.message for r in self.regions if r.synthesis.K is None)
            raise ConfigError("lpv design", f"no gain for {', '.join(missing)}: {reasons}")
        return super().schedule_table()

    def to_pandas(self):
        """One row per region: its interval, status, certified figures and solve time.

        Returns
        -------
        pandas.DataFrame
            Columns ``region`` (the region's number, from 1, as in the messages),
            ``lo_deg``, ``hi_deg`` [deg], ``status``, ``certified``,
            ``gamma`` (achieved H-infinity level), ``decay`` [1/s], ``gain_norm`` (largest singular
            value of K [N m per design-state unit]), ``solve_time_s`` and ``compile_time_s`` [s].
        """
        import pandas as pd

        return pd.DataFrame(
            [
                {
                    "region": r.number,
                    "lo_deg": r.limits_deg[0],
                    "hi_deg": r.limits_deg[1],
                    "status": r.synthesis.status,
                    "certified": r.certified,
                    "gamma": r.synthesis.gamma,
                    "decay": r.synthesis.decay,
                    "gain_norm": float(np.linalg.norm(r.synthesis.K, 2))
                    if r.synthesis.K is not None
                    else float("nan"),
                    "solve_time_s": r.synthesis.solve_time_s,
                    "compile_time_s": r.synthesis.compile_time_s,
                }
                for r in self.regions
            ]
        )

    def as_dict(self) -> dict:
        return {
            "spec": self.spec.as_dict(),
            "certified": self.certified,
            "design_time_s": self.design_time_s,
            "from_cache": self.from_cache,
            "width_deg": self.spec.width_deg,
            "boundaries_deg": self.spec.boundaries_deg.tolist(),
            "regions": [r.as_dict() for r in self.regions],
            "trim_table": self.trim_table_dict(),
        }


def _plant(dp: DesignPoint) -> LinearPlant:
    return LinearPlant(dp.A, dp.B, dp.Bw, dp.C, dp.D, label=f"sigma={dp.sigma_deg:.6g}deg")


def design_regional(
    nominal, spec: RegionalSpec | None = None, *, advise: bool = True, mapper=None
) -> RegionalDesign:
    """Linearise on every region's grid and synthesise one gain per region.

    Parameters
    ----------
    nominal : nonlinear.vehicle.VehicleModel
        The controller's nominal model.
    spec : RegionalSpec, optional
        Defaults to the ref [9] reading with the printed parameters.
    advise : bool, optional
        For a region whose status says nothing about what binds (``optimal_inaccurate``, an
        iteration limit, a solver error; :data:`lpv.synthesis.relax.ADVISED_STATUSES`), outside
        strict mode: find what to relax (:func:`lpv.synthesis.relax.relax`, a few more solves of
        that region) and append it to the region's message (and keep it as ``region.relaxation``;
        the synthesis's own ``family`` stays what the solver proved).
    mapper : callable, optional
        ``mapper(function, items) -> list``, like :func:`map`: solves the regions' LMI
        problems, which are independent outside strict mode, for example on a process pool
        (:func:`lpv.synthesis.lmi.synthesize`). The design is the same bits with or without
        it (only the solve times it reports differ). Default None: the regions are solved in
        this process, one after the other; a strict design (one shared certificate) is one
        problem and always is.

    Returns
    -------
    RegionalDesign
        Never raises on infeasibility: each region carries its status.
    """
    spec = RegionalSpec() if spec is None else spec
    start = time.perf_counter()
    lim_lo, lim_hi = SWEEP_LIMITS_DEG
    att = np.asarray(spec.attitude_deg)
    names = [f"region {j + 1}" for j in range(spec.n_regions)]
    grids, points, pre = [], [], {}
    for j in range(spec.n_regions):
        grid = region_grid(spec, j)
        grids.append(grid)
        if grid[0] < lim_lo or grid[-1] > lim_hi:
            pre[j] = Synthesis(
                names[j],
                "outside_model_range",
                False,
                "model_range",
                f"{names[j]}: grid {grid[0]:g}..{grid[-1]:g} deg leaves the model's sweep range "
                f"[{lim_lo:g}, {lim_hi:g}] deg; not solved",
            )
            points.append(())
            continue
        pts = tuple(design_point(nominal, s, weights=spec.weights, attitude_deg=att) for s in grid)
        points.append(pts)
        bad = [f"{dp.sigma_deg:g} deg" for dp in pts if not dp.trim.within_limits]
        if bad:
            pre[j] = Synthesis(
                names[j],
                "trim_infeasible",
                False,
                "trim",
                f"{names[j]}: trim needs more than the surface deflection limit at "
                f"{', '.join(bad)}; not solved",
            )
    todo = [j for j in range(spec.n_regions) if j not in pre]
    results, relaxations = dict(pre), {}
    if todo:
        if spec.strict and len(todo) < spec.n_regions:
            for j in todo:
                results[j] = Synthesis(
                    names[j],
                    "not_solved",
                    False,
                    "model_range",
                    f"{names[j]}: strict mode needs every region; another region is invalid",
                )
        else:
            groups = [[_plant(dp) for dp in points[j]] for j in todo]
            solved = synthesize(
                groups,
                spec.lmi,
                names=[names[j] for j in todo],
                shared_certificate=spec.strict,
                mapper=mapper,
            )
            for j, group, syn in zip(todo, groups, solved):
                if advise and not spec.strict and syn.status in ADVISED_STATUSES:
                    relaxations[j] = relax(group, spec.lmi, names[j])
                    advice = relaxations[j].advice
                    syn = dataclasses.replace(syn, message=f"{syn.message}; {advice}")
                results[j] = syn
    regions = tuple(
        RegionDesign(
            j,
            spec.region_limits_deg(j),
            tuple(grids[j].tolist()),
            points[j],
            results[j],
            relaxations.get(j),
        )
        for j in range(spec.n_regions)
    )
    table = {}
    for pts in points:
        for dp in pts:
            table[round(dp.sigma_deg, 9)] = dp.trim.u
    if not table:
        s = float(np.clip(np.mean(spec.sweep_range_deg), lim_lo, lim_hi))
        table[s] = trim(nominal, s, att).u
    sig = np.array(sorted(table))
    return RegionalDesign(
        spec, regions, sig, np.array([table[s] for s in sig]), time.perf_counter() - start
    )
