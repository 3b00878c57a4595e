"""The sweep-rate term of the vehicle's linearisation, ``A_rate = d^2 f / (d x d sigma_dot)``.

With the wings moving, the rotational equation gains ``-Jdot omega = -(dJ/d sigma) sigma_dot
omega``: about ``omega* = 0`` it leaves the trim unchanged and adds ``sigma_dot A_rate(sigma)`` to
``A``. :func:`rate_jacobian` computes ``A_rate`` from the compiled plant equations by a mixed
central difference on the steps of :func:`lpv.linearize.central_steps` (exact for this bilinear
term; the affinity in ``sigma_dot`` is checked by a second rate step and reported). It is used by
the gridded closed loops (:mod:`lpv.gridded_build`) and the rate-bounded design plants
(:mod:`lpv.synthesis.pdlf_design`). Units: sweep [rad], sweep rate [rad/s].
"""

from __future__ import annotations

import numpy as np

from lpv.linearize import central_steps
from nonlinear import layout as L
from nonlinear.plant import allocate, plant_rhs
from nonlinear.vehicle import VehicleModel
from safeio.errors import ConfigError

__all__ = ["rate_jacobian"]


def _packed(nominal, actuators: bool) -> np.ndarray:
    if not isinstance(nominal, VehicleModel):
        raise ConfigError(
            "nominal", "must be a VehicleModel (nonlinear.vehicle)", type(nominal).__name__
        )
    p = nominal.pack()
    p[L.P_ON_ACT] = 1.0 if actuators else 0.0
    p[L.P_ON_DIST] = (
        0.0  # d enters through B; the unsteady morphing moment is reported, not modelled
    )
    return p


def _rhs(xr, u, sigma, rate, p, actuators):
    """Reduced right-hand side at sweep ``sigma`` moving at ``rate`` [rad, rad/s]."""
    x = np.zeros(L.NX)
    x[:6] = xr[:6]
    if actuators:
        x[L.D2 : L.D2 + 6] = xr[6:12]
    x[L.D1], x[L.D1D] = sigma, rate
    y = np.zeros(L.NY)
    y[: L.Y_OMC] = x[: L.Y_OMC]
    y[L.Y_D1C] = sigma
    dx = plant_rhs(0.0, x, allocate(y, np.ascontiguousarray(u), p), sigma, p)
    return dx[:6] if not actuators else np.concatenate([dx[:6], dx[L.D2 : L.D2 + 6]])


def rate_jacobian(
    nominal, tr, *, actuators: bool = False, rate_step: float = 1.0
) -> tuple[np.ndarray, float]:
    """``A_rate = d^2 f / (d x d sigma_dot)`` at a trim, in the plant's reduced coordinates.

    Parameters
    ----------
    nominal : VehicleModel or ndarray
    tr : lpv.linearize.Trim
    actuators : bool
        States ``[Omega, omega]`` (6) or with the actuators ``[..., delta_2, d delta_2/dt]`` (12).
    rate_step : float
        Sweep-rate step of the mixed difference [rad/s].

    Returns
    -------
    A_rate : ndarray
        [1/s per rad/s].
    nonaffinity : float
        ``max |A_rate(rate_step) - A_rate(rate_step / 10)| / max(|A_rate|, tiny)``: how far ``A``
        is from affine in the sweep rate (rounding level for the vehicle model).
    """
    p = _packed(nominal, actuators)
    x0 = np.concatenate(
        [tr.attitude, np.zeros(3)] + ([tr.surfaces, np.zeros(3)] if actuators else [])
    )

    def mixed(s):
        out = np.empty((x0.size, x0.size))
        for j, h, xp, xm in central_steps(x0, 1.0):
            out[:, j] = (
                _rhs(xp, tr.u, tr.sigma, s, p, actuators)
                - _rhs(xm, tr.u, tr.sigma, s, p, actuators)
                - _rhs(xp, tr.u, tr.sigma, -s, p, actuators)
                + _rhs(xm, tr.u, tr.sigma, -s, p, actuators)
            ) / (4.0 * h * s)
        return out

    A1, A2 = mixed(rate_step), mixed(0.1 * rate_step)
    scale = max(float(np.max(np.abs(A1))), 1e-300)
    return A1, float(np.max(np.abs(A1 - A2)) / scale)
