"""Building blocks of the ref [13] baseline: fal, sig, tracking differentiator, ESO.

Han's active-disturbance-rejection family, as read in :ref:`baselines-ref13`.
All functions are compiled, pure and scalar: one channel each, so that a
controller looping over its three channels allocates nothing per call.

Notation (documented once):

* ``fal(x, theta, delta)`` = ``x / delta**(1 - theta)`` for ``|x| <= delta``,
  else ``|x|**theta * sign(x)``: a power law with a linear core of half-width
  ``delta`` (``0 < theta <= 1``, ``delta > 0``); continuous, odd and Lipschitz
  with constant ``delta**(theta - 1)``.
* ``sig(x, eta)`` = ``|x|**eta * sign(x)`` (the paper's ``sig^eta``).
* Finite-time tracking differentiator (TD) of a signal ``v`` with gain ``r``,
  coefficients ``kappa1``, ``kappa2`` and exponent ``tau``::

      y1' = y2
      y2' = -r**2 * ( kappa1 sig(y1 - v, tau) + kappa2 sig(y2 / r, 2 tau / (1 + tau)) )

  ``y1`` follows ``v`` and ``y2`` its derivative. The gain ``r`` is a pure
  time scale: the TD with gain ``r`` on ``v(t)`` is the TD with gain 1 on
  ``v(s / r)`` in the time ``s = r t`` (``y2`` scaled by ``r``).
* Second-order fal-based extended state observer (ESO) of a state ``x`` with
  ``x' = b + f``, ``b`` known, ``f`` the unknown "total disturbance"::

      e  = z1 - x
      z1' = z2 + b - beta1 fal(e, theta, delta)
      z2' =    - beta2 fal(e, theta, delta)

  ``z1`` estimates ``x`` and ``z2`` estimates ``f``. Inside the linear core
  (``|e| <= delta``) the error dynamics are linear with gains
  ``l_k = beta_k / delta**(1 - theta)``:
  ``e1' = e2 - l1 e1``, ``e2' = -l2 e1 - f'`` (``e2 = z2 - f``), so
  ``(z2 - f) / f = -(s**2 + l1 s) / (s**2 + l1 s + l2)``.

Units: those of the channel (rad and rad/s for the attitude loop, rad/s and
rad/s**2 for the rate loop). ``r`` is in 1/s; ``beta1`` and ``beta2`` are in
``1/s * [x]**(1 - theta)`` and ``1/s**2 * [x]**(1 - theta)``, so that ``l1`` is
in 1/s and ``l2`` in 1/s**2.
"""

from __future__ import annotations

import math

from nonlinear._jit import jit


@jit
def fal(x, theta, delta):
    """Han's fal function: linear core ``|x| <= delta``, power ``theta`` outside.

    Parameters
    ----------
    x : float
        Argument (an observer error, channel units).
    theta : float
        Exponent, ``0 < theta <= 1``.
    delta : float
        Half-width of the linear core, ``> 0``, channel units.

    Returns
    -------
    float
        ``x / delta**(1 - theta)`` if ``|x| <= delta`` else ``|x|**theta sign(x)``.
    """
    if abs(x) <= delta:
        return x / delta ** (1.0 - theta)
    return math.copysign(abs(x) ** theta, x)


@jit
def sig(x, eta):
    """Signed power ``|x|**eta sign(x)`` (the paper's ``sig^eta(x)``), ``eta > 0``; 0 at 0."""
    return math.copysign(abs(x) ** eta, x)


@jit
def td_rhs(y1, y2, v, r, kappa1, kappa2, tau):
    """Right-hand side of the finite-time tracking differentiator, one channel.

    Parameters
    ----------
    y1, y2 : float
        Differentiator states: the tracked signal and its derivative estimate.
    v : float
        The signal to track (its units; ``y2`` in its units per second).
    r : float
        Gain (inverse time scale) [1/s], ``> 0``.
    kappa1, kappa2 : float
        Coefficients, ``> 0``.
    tau : float
        Exponent, ``0 < tau <= 1`` (``tau = 1``: linear second-order filter).

    Returns
    -------
    dy1, dy2 : float
        Time derivatives of ``y1`` and ``y2``.
    """
    dy2 = -r * r * (kappa1 * sig(y1 - v, tau) + kappa2 * sig(y2 / r, 2.0 * tau / (1.0 + tau)))
    return y2, dy2


@jit
def eso_rhs(z1, z2, x, b, beta1, beta2, theta, delta):
    """Right-hand side of the second-order fal-based ESO, one channel.

    Parameters
    ----------
    z1, z2 : float
        Observer states: estimate of ``x`` and of the total disturbance ``f``.
    x : float
        Measured state.
    b : float
        Known part of ``x'`` (the observer's input).
    beta1, beta2 : float
        Observer gains, ``>= 0``.
    theta : float
        fal exponent, ``0 < theta <= 1``.
    delta : float
        fal linear-core half-width, ``> 0`` (units of ``x``).

    Returns
    -------
    dz1, dz2 : float
        Time derivatives of ``z1`` and ``z2``.
    """
    f = fal(z1 - x, theta, delta)
    return z2 + b - beta1 * f, -beta2 * f
