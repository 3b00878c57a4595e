"""The scheduled linear controllers: ``lpv_ref9`` (ref [9], LMIs) and ``lqr`` (gain-scheduled LQR).

Both fly the same law, scheduled on the *measured* sweep ``sigma = y[Y_D1]``::

    e1 = Omega - Omega_c,   e2 = R(Omega) omega - dOmega_c,   xi' = e1 (controller state)
    u  = u_trim(sigma) + K(sigma) [e1; e2; xi]

with ``K(sigma)`` the regional gains blended in the overlap bands and
``u_trim`` the trim moment table (:mod:`lpv.schedule`, compiled, read inside
the compiled output). The surface command follows from ``u`` by the nominal
``g^-1`` in the simulator, as for every controller. The gains are designed
once, at construction, on the controller's nominal model, and kept in the
persistent design cache (:mod:`lpv.cache`; ``cache=False`` for a fresh solve):
``self.cache_info`` says whether this construction was served from it.
"""

from __future__ import annotations

import numpy as np

from lpv.cache import cached_build
from lpv.linearize import Weights
from lpv.lmi import LmiSpec
from lpv.lqr import LqrSpec, design_lqr
from lpv.regional import DEFAULT_INPUT_SCALE, DEFAULT_STATE_SCALE, RegionalSpec, design_regional
from lpv.schedule import scheduled_gain, scheduled_trim
from lpv.verify import verify_design, verify_schedule
from nonlinear import layout as L
from nonlinear._jit import jit
from nonlinear.controllers.base import Controller
from nonlinear.plant import R_matrix
from safeio.errors import ConfigError

__all__ = ["LpvRef9", "Lqr"]


@jit
def _output(t, y, xc, pc, pn, sig):
    Om = y[L.Y_OM:L.Y_OM + 3]
    sigma = y[L.Y_D1]
    x = np.empty(9)
    x[0:3] = Om - y[L.Y_OMC:L.Y_OMC + 3]
    x[3:6] = R_matrix(Om) @ y[L.Y_W:L.Y_W + 3] - y[L.Y_DOMC:L.Y_DOMC + 3]
    x[6:9] = xc
    u_ff = scheduled_trim(sigma, pc)
    u_fb = scheduled_gain(sigma, pc) @ x
    sig[0] = sigma
    sig[1:4] = u_ff
    sig[4:7] = u_fb
    return u_ff + u_fb


@jit
def _derivative(t, y, xc, u, pc, pn):
    return y[L.Y_OM:L.Y_OM + 3] - y[L.Y_OMC:L.Y_OMC + 3]


class _Scheduled(Controller):
    """Shared description of the scheduled state-feedback controllers."""

    state_names = ("xi_gamma", "xi_phi", "xi_psi")
    state_units = ("rad s",) * 3
    signal_names = ("sigma_meas", "u_trim_x", "u_trim_y", "u_trim_z", "u_fb_x", "u_fb_y", "u_fb_z")
    signal_units = ("rad",) + ("N m",) * 6
    output = staticmethod(_output)
    derivative = staticmethod(_derivative)

    def pack(self) -> np.ndarray:
        return self._table

    def check_scenario(self, scenario) -> None:
        """Reject a scenario whose sweep leaves the design range (the gains would be extrapolated).

        Called by :func:`nonlinear.simulator.simulate` before the run.
        """
        lo, hi = self._sweep_range_deg
        checks = (("scenario.initial_sweep_deg", scenario.initial_sweep_deg),
                  ("scenario.reference.sweep_start_deg", scenario.reference.sweep_start_deg),
                  ("scenario.reference.sweep_end_deg", scenario.reference.sweep_end_deg))
        for field, value in checks:
            if not lo <= value <= hi:
                raise ConfigError(field, f"must lie in the {self.name} design range [{lo:g}, {hi:g}] deg "
                                         f"(set {self.name}.sweep_range_deg to fly beyond it)", value)


def _layout(name, n_regions, sweep_range_deg, overlap_deg, points_per_region, attitude_deg, **extra):
    try:
        return RegionalSpec(sweep_range_deg=tuple(sweep_range_deg), n_regions=n_regions, overlap_deg=overlap_deg,
                            points_per_region=points_per_region, attitude_deg=tuple(attitude_deg), **extra)
    except ConfigError as err:
        raise ConfigError(err.field.replace("lpv.", f"{name}."), str(err).split(": ", 1)[1]) from None
    except TypeError:
        raise ConfigError(name, "sweep_range_deg and attitude_deg must be sequences of numbers") from None


class LpvRef9(_Scheduled):
    """Ref [9]: regional LPV state feedback by LMIs, switched (with blending) by the measured sweep.

    Parameters (printed ones first; BASELINES.md)
    ----------
    gamma : float or None
        H-infinity level (3.5); None minimises it per region (then give ``gain_bound``).
    decay : float
        Decay rate lambda [1/s] (0.5).
    epsilon : float
        LMI strictness margin (1e-4).
    n_regions : int
        Number of regions n_c (4).
    sweep_range_deg : (float, float)
        Designed sweep range [deg] ((5, 25); region width delta_sigma = 5 deg).
    overlap_deg : float
        Half-width of the overlap bands [deg] (1; ours).
    pole_disk : float or None
        Radius [rad/s] of the closed-loop pole disk (None: off).
    strict : bool
        One certificate shared by all regions (provably stable blends).
    gain_bound : float or None
        Bound on the scaled gain norm (see :class:`lpv.lmi.LmiSpec`).
    W_e, W_u : float or sequence of 3
        Performance weights [N m/rad], [-] (2000, 1; ours).
    attitude_deg : sequence of 3
        Operating attitude of the linearisations [deg].
    points_per_region : int
        Equally spaced design points per region (3).
    verify : bool
        Verify the design on a fine grid at construction (``self.verification``).
    cache : bool
        Read and write the persistent design cache (:mod:`lpv.cache`); False solves afresh.
    """

    name = "lpv_ref9"

    def __init__(self, nominal, *, gamma: float | None = 3.5, decay: float = 0.5, epsilon: float = 1e-4,
                 n_regions: int = 4, sweep_range_deg=(5.0, 25.0), overlap_deg: float = 1.0,
                 pole_disk: float | None = None, strict: bool = False, gain_bound: float | None = None,
                 W_e=2000.0, W_u=1.0, attitude_deg=(0.0, 10.15, 0.0), points_per_region: int = 3,
                 verify: bool = True, cache: bool = True):
        super().__init__(nominal)
        try:
            lmi = LmiSpec(decay=decay, gamma=gamma, epsilon=epsilon, pole_disk=pole_disk, gain_bound=gain_bound,
                          state_scale=DEFAULT_STATE_SCALE, input_scale=DEFAULT_INPUT_SCALE)
            weights = Weights(W_e=W_e, W_u=W_u)
        except ConfigError as err:
            raise ConfigError(err.field.replace("lmi.", "lpv_ref9.").replace("weights.", "lpv_ref9."),
                              str(err).split(": ", 1)[1]) from None
        spec = _layout("lpv_ref9", n_regions, sweep_range_deg, overlap_deg, points_per_region, attitude_deg,
                       lmi=lmi, weights=weights, strict=bool(strict))
        self.spec = spec
        self._sweep_range_deg = spec.sweep_range_deg
        built = cached_build("regional", nominal, spec, design=lambda: design_regional(nominal, spec),
                             verify=(lambda d: verify_design(nominal, d) if d.certified else None) if verify else None,
                             keep=lambda d: d.certified, cache=cache)
        self.design, self.verification, self.cache_info = built.design, built.verification, built.info
        if not self.design.certified:
            reasons = "; ".join(r.synthesis.message for r in self.design.regions if not r.certified)
            raise ConfigError("lpv_ref9", f"the LMI design is not certified: {reasons}")
        self._table = self.design.schedule_table()

    def options(self) -> dict:
        d = self.spec.as_dict()
        return {"gamma": d["lmi"]["gamma"], "decay": d["lmi"]["decay"], "epsilon": d["lmi"]["epsilon"],
                "n_regions": d["n_regions"], "sweep_range_deg": d["sweep_range_deg"],
                "overlap_deg": d["overlap_deg"], "pole_disk": d["lmi"]["pole_disk"], "strict": d["strict"],
                "gain_bound": d["lmi"]["gain_bound"], "W_e": d["weights"]["W_e"], "W_u": d["weights"]["W_u"],
                "attitude_deg": d["attitude_deg"], "points_per_region": d["points_per_region"]}


class Lqr(_Scheduled):
    """Gain-scheduled LQR (python-control ``lqr``) on the ref [9] linearisations and switching.

    Parameters
    ----------
    e1_max_deg, e2_max_deg_s, xi_max_deg_s, u_max : float
        Bryson's-rule maxima of e1 [deg], e2 [deg/s], xi [deg s], u [N m] (5, 10, 5, 250).
    n_regions, sweep_range_deg, overlap_deg, attitude_deg, points_per_region
        The region layout, as for ``lpv_ref9``.
    verify : bool
        Verify the closed loops on a fine grid at construction (``self.verification``).
    cache : bool
        Read and write the persistent design cache (:mod:`lpv.cache`); False designs afresh.
    """

    name = "lqr"

    def __init__(self, nominal, *, e1_max_deg: float = 5.0, e2_max_deg_s: float = 10.0,
                 xi_max_deg_s: float = 5.0, u_max: float = 250.0, n_regions: int = 4,
                 sweep_range_deg=(5.0, 25.0), overlap_deg: float = 1.0, attitude_deg=(0.0, 10.15, 0.0),
                 points_per_region: int = 3, verify: bool = True, cache: bool = True):
        super().__init__(nominal)
        layout = _layout("lqr", n_regions, sweep_range_deg, overlap_deg, points_per_region, attitude_deg)
        spec = self.spec = LqrSpec(e1_max_deg=e1_max_deg, e2_max_deg_s=e2_max_deg_s, xi_max_deg_s=xi_max_deg_s,
                                   u_max=u_max, layout=layout)
        self._sweep_range_deg = layout.sweep_range_deg

        def check(design):
            return verify_schedule(nominal, design.schedule_table(), layout.sweep_range_deg,
                                   weights=layout.weights, attitude_deg=layout.attitude_deg)

        built = cached_build("lqr", nominal, spec, design=lambda: design_lqr(nominal, spec),
                             verify=check if verify else None, cache=cache)
        self.design, self.verification, self.cache_info = built.design, built.verification, built.info
        self._table = self.design.schedule_table()

    def options(self) -> dict:
        lay = self.spec.layout
        return {"e1_max_deg": self.spec.e1_max_deg, "e2_max_deg_s": self.spec.e2_max_deg_s,
                "xi_max_deg_s": self.spec.xi_max_deg_s, "u_max": self.spec.u_max, "n_regions": lay.n_regions,
                "sweep_range_deg": list(lay.sweep_range_deg), "overlap_deg": lay.overlap_deg,
                "attitude_deg": list(lay.attitude_deg), "points_per_region": lay.points_per_region}
