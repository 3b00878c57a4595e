"""Gain-scheduled LQR on the ref [9] linearisations and switching (a plain baseline).

The same regions, overlap bands and design models as :mod:`lpv.synthesis.regional`;
in each region one LQR gain (python-control ``lqr``) for the design model at
the region's middle sweep, with Bryson's rule weights::

    Q = diag(1/e1_max^2 I3, 1/e2_max^2 I3, 1/xi_max^2 I3),   R = I3 / u_max^2

(defaults: 5 deg - the largest initial error of the paper scenario - 10 deg/s,
5 deg s, and the 250 N m actuator capability). Scheduling, trim feed-forward
and blending are those of ref [9] (:mod:`lpv.controllers.schedule`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from pydantic import Field

from lpv.linearize import SWEEP_LIMITS_DEG, DesignPoint, design_point
from lpv.specs import Spec
from lpv.synthesis.regional import RegionalSpec, ScheduledDesign
from nonlinear.vehicle import DEG
from safeio.errors import ConfigError

__all__ = ["LqrDesign", "LqrRegion", "LqrSpec", "design_lqr"]


class LqrSpec(Spec):
    """Bryson maxima and the region layout.

    Only the layout's regions, overlap, weights and attitude are used.
    """

    prefix: ClassVar[str] = "lqr"

    e1_max_deg: float = Field(
        5.0, gt=0.0, le=180.0, description="Bryson maximum of the attitude error e1 [deg]"
    )
    e2_max_deg_s: float = Field(
        10.0, gt=0.0, le=1e4, description="Bryson maximum of the rate error e2 [deg/s]"
    )
    xi_max_deg_s: float = Field(
        5.0, gt=0.0, le=1e4, description="Bryson maximum of the integral state xi [deg s]"
    )
    u_max: float = Field(250.0, gt=0.0, le=1e6, description="Bryson maximum of each moment [N m]")
    layout: RegionalSpec = Field(
        default_factory=RegionalSpec, description="regions, overlap and attitude"
    )

    def weights(self) -> tuple[np.ndarray, np.ndarray]:
        """(Q, R) of Bryson's rule (design state in rad, rad/s, rad s; moment in N m)."""
        q = [1 / (self.e1_max_deg * DEG) ** 2] * 3 + [1 / (self.e2_max_deg_s * DEG) ** 2] * 3
        q += [1 / (self.xi_max_deg_s * DEG) ** 2] * 3
        return np.diag(q), np.eye(3) / self.u_max**2


@dataclass(frozen=True)
class LqrRegion:
    """One region's LQR: the design point it used, its gain and closed-loop poles.

    Attributes
    ----------
    index : int
        Position in ``LqrDesign.regions``, from 0; the region's number is ``index + 1`` (as in
        :class:`lpv.synthesis.regional.RegionDesign`).
    limits_deg : tuple of 2 float
        The region's sweep range [deg].
    point : DesignPoint
        The linearisation at the region's middle.
    K : ndarray
        The gain [N m per unit of the design state], for ``du = +K x``: the negative of the
        gain ``control.lqr`` returns (python-control's ``u = -K x``).
    poles : ndarray
        Closed-loop poles of the design model [1/s].
    """

    index: int
    limits_deg: tuple[float, float]
    point: DesignPoint
    K: np.ndarray
    poles: np.ndarray

    def as_dict(self) -> dict:
        dp = self.point
        return {
            "index": self.index,
            "limits_deg": list(self.limits_deg),
            "sigma_deg": dp.sigma_deg,
            "A": dp.A.tolist(),
            "B": dp.B.tolist(),
            "K": self.K.tolist(),
            "poles": [[float(p.real), float(p.imag)] for p in self.poles],
        }


@dataclass(frozen=True)
class LqrDesign(ScheduledDesign):
    """A scheduled LQR design.

    The fields and schedule of :class:`lpv.synthesis.regional.ScheduledDesign`.

    ``from_cache``: read from the design cache (:mod:`lpv.cache`); ``design_time_s`` is then the
    original.

    Attributes
    ----------
    spec : LqrSpec
        The specification.
    regions : tuple of LqrRegion
        One gain per region.
    trim_sigma_deg : ndarray
        Sweeps of the trim table [deg].
    trim_u : ndarray
        Trim moments there [N m], one row per sweep.
    design_time_s : float
        Time the design took [s].
    from_cache : bool
        Read from the design cache.
    """

    @property
    def layout(self) -> RegionalSpec:
        """The regional layout of the gains (``spec.layout``)."""
        return self.spec.layout

    def to_pandas(self):
        """One row per region: its interval, design sweep, gain norm and slowest closed-loop pole.

        Returns
        -------
        pandas.DataFrame
            Columns ``region`` (number from 1), ``lo_deg``, ``hi_deg``, ``sigma_deg`` [deg],
            ``gain_norm`` (largest singular value of K) and ``decay`` (``-max Re`` of the design
            model's poles) [1/s].
        """
        import pandas as pd

        return pd.DataFrame(
            [
                {
                    "region": r.index + 1,
                    "lo_deg": r.limits_deg[0],
                    "hi_deg": r.limits_deg[1],
                    "sigma_deg": r.point.sigma_deg,
                    "gain_norm": float(np.linalg.norm(r.K, 2)),
                    "decay": float(-np.max(np.real(r.poles))),
                }
                for r in self.regions
            ]
        )

    def as_dict(self) -> dict:
        return {
            "spec": self.spec.as_dict(),
            "design_time_s": self.design_time_s,
            "from_cache": self.from_cache,
            "regions": [r.as_dict() for r in self.regions],
            "trim_table": self.trim_table_dict(),
        }


def design_lqr(nominal, spec: LqrSpec | None = None) -> LqrDesign:
    """One LQR gain per region at the region's middle sweep.

    The trim table is on the region ends and middles.

    Parameters
    ----------
    nominal : VehicleModel
        The model linearised.
    spec : LqrSpec, optional
        The specification (default :class:`LqrSpec`).

    Returns
    -------
    LqrDesign
        The scheduled design.
    """
    import control  # here, not at module level: a cached controller need not import it (lpv.cache)

    spec = LqrSpec() if spec is None else spec
    lay = spec.layout
    lo, hi = lay.sweep_range_deg
    if lo < SWEEP_LIMITS_DEG[0] or hi > SWEEP_LIMITS_DEG[1]:
        raise ConfigError(
            "lqr.sweep_range_deg",
            f"must lie in the model's range {list(SWEEP_LIMITS_DEG)} deg",
            lay.sweep_range_deg,
        )
    start = time.perf_counter()
    att = np.asarray(lay.attitude_deg)
    Q, R = spec.weights()
    regions, table = [], {}
    for j in range(lay.n_regions):
        a, b = lay.region_limits_deg(j)
        for s in (a, b):
            table[round(s, 9)] = design_point(
                nominal, s, weights=lay.weights, attitude_deg=att
            ).trim.u
        dp = design_point(nominal, 0.5 * (a + b), weights=lay.weights, attitude_deg=att)
        table[round(dp.sigma_deg, 9)] = dp.trim.u
        K_lqr, _, poles = control.lqr(dp.A, dp.B, Q, R)
        regions.append(LqrRegion(j, (a, b), dp, -np.asarray(K_lqr), np.asarray(poles)))
    sig = np.array(sorted(table))
    return LqrDesign(
        spec, tuple(regions), sig, np.array([table[s] for s in sig]), time.perf_counter() - start
    )
