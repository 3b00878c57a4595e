"""Regional LPV state-feedback design by LMIs, switched by sweep angle (BASELINES.md ref [9]).

Reading of the printed parameters (gamma = 3.5, delta_sigma = 5 deg,
lambda = 0.5, epsilon = 1e-4, n_c = 4, sigma in [5, 25] deg): the sweep range
is cut into ``n_c`` regions of width ``delta_sigma``; in each, one gain
``K_j = Y_j X_j^-1`` is synthesised (:mod:`lpv.lmi`) for the design models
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

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from lpv.linearize import SWEEP_LIMITS_DEG, DesignPoint, Weights, design_point, trim
from lpv.lmi import LinearPlant, LmiSpec, Synthesis, synthesize
from lpv.schedule import pack_schedule
from nonlinear.vehicle import DEG
from safeio.errors import ConfigError

__all__ = ["RegionalSpec", "RegionDesign", "RegionalDesign", "design_regional", "region_grid",
           "DEFAULT_STATE_SCALE", "DEFAULT_INPUT_SCALE"]

#: Scaling of the design state [e1 (rad), e2 (rad/s), xi (rad s)]: 0.1 deg, 0.1 deg/s, 0.1 deg s
#: (with d in N m this puts the certificate X~ near 1, well above the printed eps = 1e-4).
DEFAULT_STATE_SCALE = (0.1 * DEG,) * 9
#: Scaling of the moment input [N m]: the 250 N m actuator capability.
DEFAULT_INPUT_SCALE = (250.0,) * 3


def _ref9_lmi() -> LmiSpec:
    """The printed ref [9] parameters (fixed gamma: least-effort objective, no gain bound needed)."""
    return LmiSpec(decay=0.5, gamma=3.5, epsilon=1e-4, state_scale=DEFAULT_STATE_SCALE,
                   input_scale=DEFAULT_INPUT_SCALE)


@dataclass(frozen=True)
class RegionalSpec:
    """A regional design: regions, overlap, LMI specification, weights, operating attitude.

    Parameters
    ----------
    sweep_range_deg : (float, float)
        Designed sweep range [deg] (ref [9]: 5 to 25).
    n_regions : int
        Number of regions n_c (ref [9]: 4, so delta_sigma = 5 deg).
    overlap_deg : float
        Half-width delta_o of each overlap band [deg] (default 1; < half a region).
    points_per_region : int
        Equally spaced grid points per region, ends included (>= 2; default 3).
    lmi : LmiSpec
        Decay rate, level, strictness, pole disk, gain bound, scaling.
    weights : Weights
        Performance weights of z.
    attitude_deg : (float, float, float)
        Operating attitude Omega* of the linearisations [deg].
    strict : bool
        One certificate X shared by all regions (provably stable blends).
    """

    sweep_range_deg: tuple[float, float] = (5.0, 25.0)
    n_regions: int = 4
    overlap_deg: float = 1.0
    points_per_region: int = 3
    lmi: LmiSpec = field(default_factory=_ref9_lmi)
    weights: Weights = field(default_factory=Weights)
    attitude_deg: tuple[float, float, float] = (0.0, 10.15, 0.0)
    strict: bool = False

    def __post_init__(self):
        try:
            lo, hi = (float(v) for v in self.sweep_range_deg)
        except (TypeError, ValueError):
            raise ConfigError("lpv.sweep_range_deg", "must be two numbers [deg]", self.sweep_range_deg) from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ConfigError("lpv.sweep_range_deg", "must be finite with start < end [deg]", self.sweep_range_deg)
        object.__setattr__(self, "sweep_range_deg", (lo, hi))
        if isinstance(self.n_regions, bool) or not isinstance(self.n_regions, (int, np.integer)) \
                or not 1 <= self.n_regions <= 50:
            raise ConfigError("lpv.n_regions", "must be an integer in [1, 50]", self.n_regions)
        if isinstance(self.points_per_region, bool) or not isinstance(self.points_per_region, (int, np.integer)) \
                or not 2 <= self.points_per_region <= 50:
            raise ConfigError("lpv.points_per_region", "must be an integer in [2, 50]", self.points_per_region)
        width = (hi - lo) / self.n_regions
        ov = float(self.overlap_deg)
        if not math.isfinite(ov) or ov < 0 or (self.n_regions > 1 and ov >= width / 2):
            raise ConfigError("lpv.overlap_deg", f"must be >= 0 and < half the region width ({width / 2:g} deg)",
                              self.overlap_deg)
        object.__setattr__(self, "overlap_deg", ov)
        if not isinstance(self.lmi, LmiSpec):
            raise ConfigError("lpv.lmi", "must be an LmiSpec", type(self.lmi).__name__)
        if not isinstance(self.weights, Weights):
            raise ConfigError("lpv.weights", "must be a Weights", type(self.weights).__name__)
        att = np.asarray(self.attitude_deg, dtype=float).ravel()
        if att.shape != (3,) or not np.all(np.isfinite(att)) or abs(att[1]) >= 85.0:
            raise ConfigError("lpv.attitude_deg", "must be 3 finite angles with |pitch| < 85 deg", self.attitude_deg)
        object.__setattr__(self, "attitude_deg", tuple(att.tolist()))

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

    def replace(self, **changes) -> "RegionalSpec":
        return replace(self, **changes)

    def as_dict(self) -> dict:
        return {"sweep_range_deg": list(self.sweep_range_deg), "n_regions": self.n_regions,
                "width_deg": self.width_deg, "overlap_deg": self.overlap_deg,
                "points_per_region": self.points_per_region, "lmi": self.lmi.as_dict(),
                "weights": {"W_e": list(self.weights.W_e), "W_u": list(self.weights.W_u)},
                "attitude_deg": list(self.attitude_deg), "strict": self.strict}


def region_grid(spec: RegionalSpec, j: int) -> np.ndarray:
    """Design grid of region ``j`` [deg]: equally spaced points plus its overlap-band points."""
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
    """One region: its sweep interval, grid, design models and synthesis outcome."""

    index: int
    limits_deg: tuple[float, float]
    grid_deg: tuple[float, ...]
    points: tuple[DesignPoint, ...]
    synthesis: Synthesis

    @property
    def certified(self) -> bool:
        return self.synthesis.certified

    def as_dict(self) -> dict:
        """Region report incl. per grid point the linearised A, B (and Bw, trim) and the gain."""
        syn = self.synthesis.as_dict()
        pts = []
        for k, dp in enumerate(self.points):
            entry = {"sigma_deg": dp.sigma_deg, "A": dp.A.tolist(), "B": dp.B.tolist(), "Bw": dp.Bw.tolist(),
                     "u_trim": dp.trim.u.tolist(), "trim_surfaces_deg": (dp.trim.surfaces / DEG).tolist(),
                     "K": syn["K"]}
            if k < len(self.synthesis.points):
                pr = self.synthesis.points[k]
                entry.update(decay=pr.decay, hinf=pr.hinf)
            pts.append(entry)
        syn.pop("points")
        return {"index": self.index, "limits_deg": list(self.limits_deg), "grid_deg": list(self.grid_deg),
                "synthesis": syn, "grid_points": pts}


@dataclass(frozen=True)
class RegionalDesign:
    """A complete regional design (the ``lpv design`` result).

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

    spec: RegionalSpec
    regions: tuple[RegionDesign, ...]
    trim_sigma_deg: np.ndarray
    trim_u: np.ndarray
    design_time_s: float
    from_cache: bool = False

    @property
    def certified(self) -> bool:
        """Every region certified."""
        return all(r.certified for r in self.regions)

    @property
    def gains(self) -> list[np.ndarray]:
        return [r.synthesis.K for r in self.regions]

    def schedule_table(self) -> np.ndarray:
        """Packed schedule (:func:`lpv.schedule.pack_schedule`); needs every region's gain."""
        missing = [r.synthesis.name for r in self.regions if r.synthesis.K is None]
        if missing:
            reasons = "; ".join(r.synthesis.message for r in self.regions if r.synthesis.K is None)
            raise ConfigError("lpv design", f"no gain for {', '.join(missing)}: {reasons}")
        return pack_schedule(self.spec.boundaries_deg * DEG, self.spec.overlap_deg * DEG, self.gains,
                             self.trim_sigma_deg * DEG, self.trim_u)

    def as_dict(self) -> dict:
        return {"spec": self.spec.as_dict(), "certified": self.certified, "design_time_s": self.design_time_s,
                "from_cache": self.from_cache,
                "boundaries_deg": self.spec.boundaries_deg.tolist(),
                "regions": [r.as_dict() for r in self.regions],
                "trim_table": {"sigma_deg": self.trim_sigma_deg.tolist(), "u_trim": self.trim_u.tolist()}}


def _plant(dp: DesignPoint) -> LinearPlant:
    return LinearPlant(dp.A, dp.B, dp.Bw, dp.C, dp.D, label=f"sigma={dp.sigma_deg:.6g}deg")


def design_regional(nominal, spec: RegionalSpec | None = None) -> RegionalDesign:
    """Linearise on every region's grid and synthesise one gain per region.

    Parameters
    ----------
    nominal : nonlinear.vehicle.VehicleModel
        The controller's nominal model.
    spec : RegionalSpec, optional
        Defaults to the ref [9] reading with the printed parameters.

    Returns
    -------
    RegionalDesign
        Never raises on infeasibility: each region carries its status.
    """
    spec = RegionalSpec() if spec is None else spec
    start = time.perf_counter()
    lim_lo, lim_hi = SWEEP_LIMITS_DEG
    att = np.asarray(spec.attitude_deg) * DEG
    names = [f"region {j + 1}" for j in range(spec.n_regions)]
    grids, points, pre = [], [], {}
    for j in range(spec.n_regions):
        grid = region_grid(spec, j)
        grids.append(grid)
        if grid[0] < lim_lo or grid[-1] > lim_hi:
            pre[j] = Synthesis(names[j], "outside_model_range", False, "model_range",
                               f"{names[j]}: grid {grid[0]:g}..{grid[-1]:g} deg leaves the model's sweep range "
                               f"[{lim_lo:g}, {lim_hi:g}] deg; not solved")
            points.append(())
            continue
        pts = tuple(design_point(nominal, s * DEG, weights=spec.weights, attitude_rad=att) for s in grid)
        points.append(pts)
        bad = [f"{dp.sigma_deg:g} deg" for dp in pts if not dp.trim.within_limits]
        if bad:
            pre[j] = Synthesis(names[j], "trim_infeasible", False, "trim",
                               f"{names[j]}: trim needs more than the surface deflection limit at {', '.join(bad)}; "
                               "not solved")
    todo = [j for j in range(spec.n_regions) if j not in pre]
    results = dict(pre)
    if todo:
        if spec.strict and len(todo) < spec.n_regions:
            for j in todo:
                results[j] = Synthesis(names[j], "not_solved", False, "model_range",
                                       f"{names[j]}: strict mode needs every region; another region is invalid")
        else:
            groups = [[_plant(dp) for dp in points[j]] for j in todo]
            for j, syn in zip(todo, synthesize(groups, spec.lmi, names=[names[j] for j in todo],
                                               shared_certificate=spec.strict)):
                results[j] = syn
    regions = tuple(RegionDesign(j, spec.region_limits_deg(j), tuple(grids[j].tolist()), points[j], results[j])
                    for j in range(spec.n_regions))
    table = {}
    for pts in points:
        for dp in pts:
            table[round(dp.sigma_deg, 9)] = dp.trim.u
    if not table:
        s = float(np.clip(np.mean(spec.sweep_range_deg), lim_lo, lim_hi))
        table[s] = trim(nominal, s * DEG, att).u
    sig = np.array(sorted(table))
    return RegionalDesign(spec, regions, sig, np.array([table[s] for s in sig]), time.perf_counter() - start)
