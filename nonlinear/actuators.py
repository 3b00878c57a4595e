"""The surface actuators: the rate-limited second-order loop and what it produces.

Each of the three surfaces is a 25 Hz second-order actuator written as a position loop around a
rate loop (:func:`surface_acceleration`), its command clipped at the deflection limit and its
rate at ``D2RATE``; :func:`surface_outputs` gives the moment a surface produces and its limit
flags, for the logged signals and the streamed metrics alike.
"""

from __future__ import annotations

from nonlinear import layout as L
from nonlinear._jit import jit


@jit
def _position_error(delta2, delta2c, p):
    """clip(delta_2c) - delta_2 [rad].

    The command clipped at the deflection limit, minus the deflection.
    """
    lim = p[L.P_D2MAX]
    return min(max(delta2c, -lim), lim) - delta2


@jit
def surface_acceleration(delta2, rate, delta2c, p):
    """d^2 delta_2/dt^2 of one rate-limited surface actuator [rad/s^2].

    The 25 Hz second-order actuator written as a position loop around a rate loop::

        v_c = w2 (clip(delta_2c) - delta_2) / (2 z2),
        d^2 delta_2/dt^2 = 2 z2 w2 (sat_R(v_c) - d delta_2/dt)

    with ``sat_R`` the clip at the rate limit ``R`` (``D2RATE``). While ``|v_c| <= R`` this is
    exactly ``w2^2 (clip(delta_2c) - delta_2) - 2 z2 w2 d delta_2/dt`` (evaluated in that form);
    beyond it the surface rate tends to ``+-R`` with the time constant ``1 / (2 z2 w2)`` and the
    deflection ramps at that rate. (``|v_c| > R`` is tested as ``|w2 e| > 2 z2 R``: no division.)
    """
    w2, z2, limit = p[L.P_W2], p[L.P_Z2], p[L.P_D2RATE]
    error = _position_error(delta2, delta2c, p)
    if w2 * error > 2.0 * z2 * limit:
        return 2.0 * z2 * w2 * (limit - rate)
    if w2 * error < -2.0 * z2 * limit:
        return 2.0 * z2 * w2 * (-limit - rate)
    return w2 * w2 * error - 2.0 * z2 * w2 * rate


@jit(inline="always")
def surface_outputs(delta2, delta2c, g0, k, lim, on_act, w2, z2, rate_limit):
    """One surface's produced moment and limit flags, from scalars.

    :func:`nonlinear.plant.plant_aux` and the streamed metrics both use it.

    Parameters
    ----------
    delta2, delta2c : float
        Deflection and its command [rad].
    g0, k : float
        The surface's moment per deflection at the reference sweep [N m/rad] and the sweep's gain
        factor [-].
    lim, on_act, w2, z2, rate_limit : float
        ``P_D2MAX`` [rad], ``P_ON_ACT``, ``P_W2`` [rad/s], ``P_Z2`` and ``P_D2RATE`` [rad/s].

    Returns
    -------
    moment : float
        ``g0 k`` times the acting deflection [N m] (:func:`nonlinear.plant.surface_deflection`).
    rate_limited, saturated : float
        1.0 or 0.0: the rate limiter is active (``|v_c| > R``, :func:`surface_acceleration`);
        the command is at or beyond the deflection limit or the rate limiter is active.
    """
    deflection = delta2c if on_act == 0.0 else min(max(delta2, -lim), lim)
    rate_limited = (
        on_act != 0.0 and abs(w2 * (min(max(delta2c, -lim), lim) - delta2)) > 2.0 * z2 * rate_limit
    )
    saturated = (on_act != 0.0 and abs(delta2c) >= lim) or rate_limited
    return g0 * k * deflection, 1.0 if rate_limited else 0.0, 1.0 if saturated else 0.0
