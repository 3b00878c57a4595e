"""Simulation of a gridded LPV system along a parameter trajectory (``lpv.simulate``).

The system is :class:`~lpv.gridded.GriddedLPV`'s ``x' = A(sigma, sigma_dot) x + B(sigma) d``,
``z = C(sigma) x + D(sigma) d``, with ``A(sigma, sigma_dot) = A(sigma) + sigma_dot A_rate(sigma)``
(the closed loop of :func:`lpv.synthesis.output_feedback.closed_loop` carries the controller's rate
term there). Between grid points every matrix is interpolated linearly, the interpolation
:meth:`GriddedLPV.interpolated` states. A controller of :func:`lpv.synthesize` is rebuilt between
its grid points by :meth:`~lpv.synthesis.output_feedback.OutputFeedbackResult.controller_on`;
simulate its closed loop on such a finer grid, where the linear interpolation is then close.

The scheme: over each step ``[t_i, t_i+1]`` the input is linear (first-order hold) and the
matrices are frozen at the step's midpoint ``sigma((t_i + t_i+1) / 2)``, ``sigma_dot`` likewise
(``sigma`` and ``sigma_dot`` linear between their samples); the step is then exact, by the
matrix exponential of python-control's ``forced_response``. On a frozen trajectory the scheme
is therefore python-control's own; along a moving one its error is second order in the step.

Units: ``t`` [s], ``sigma`` in the system's parameter unit, ``sigma_dot`` in that unit per second.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from lpv.gridded import GriddedLPV
from safeio.errors import ConfigError

__all__ = ["LpvResponse", "simulate"]


@dataclass(frozen=True)
class LpvResponse:
    """A simulated response.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Times [s].
    states : ndarray, shape (n, T)
        ``x(t)``.
    outputs : ndarray, shape (p, T)
        ``z(t)``.
    inputs : ndarray, shape (q, T)
        ``d(t)``.
    sigma, sigma_dot : ndarray, shape (T,)
        The trajectory [unit], [unit/s].
    notes : tuple of str
        The interpolation, and where the trajectory leaves the rate bound.
    """

    t: np.ndarray
    states: np.ndarray
    outputs: np.ndarray
    inputs: np.ndarray
    sigma: np.ndarray
    sigma_dot: np.ndarray
    notes: tuple


class _Interpolant:
    """The system's matrices at any sigma in its grid, linear between grid points."""

    def __init__(self, system: GriddedLPV):
        self.grid = system.grid
        self.A, self.B, self.C, self.D = system.A, system.B, system.C, system.D
        self.A_rate = system.A_rate

    def _lin(self, arr, sigma):
        if self.grid.size == 1:
            return arr[0]
        j = int(np.clip(np.searchsorted(self.grid, sigma) - 1, 0, self.grid.size - 2))
        w = (sigma - self.grid[j]) / (self.grid[j + 1] - self.grid[j])
        return (1.0 - w) * arr[j] + w * arr[j + 1]

    def at(self, sigma, sigma_dot):
        A = self._lin(self.A, sigma)
        if self.A_rate is not None:
            A = A + sigma_dot * self._lin(self.A_rate, sigma)
        return A, self._lin(self.B, sigma), self._lin(self.C, sigma), self._lin(self.D, sigma)


def _trajectory(trajectory, t):
    if isinstance(trajectory, dict):
        sigma, sigma_dot = trajectory.get("sigma"), trajectory.get("sigma_dot")
    else:
        try:
            sigma, sigma_dot = trajectory
        except (TypeError, ValueError):
            raise ConfigError(
                "trajectory",
                "must be {'sigma': array, 'sigma_dot': array} or a pair "
                "(sigma, sigma_dot) sampled at t",
            ) from None
    out = []
    for name, value in (("trajectory.sigma", sigma), ("trajectory.sigma_dot", sigma_dot)):
        if value is None:
            raise ConfigError(name, "is needed, one value per time (or a scalar for a constant)")
        arr = np.asarray(value, dtype=float)
        arr = np.full(t.size, float(arr)) if arr.ndim == 0 else arr.reshape(-1)
        if arr.shape != t.shape or not np.all(np.isfinite(arr)):
            raise ConfigError(name, f"must be {t.size} finite values, one per time", arr.shape)
        out.append(arr)
    return out


def simulate(system: GriddedLPV, trajectory, inputs, t, *, x0=None) -> LpvResponse:
    """The response of a gridded LPV system along ``sigma(t)``, ``sigma_dot(t)`` (``lpvlsim``).

    Parameters
    ----------
    system : GriddedLPV
        The system (a closed loop ``w -> z``, for example).
    trajectory : dict or tuple
        ``{"sigma": ..., "sigma_dot": ...}`` (or the pair), each sampled at ``t`` or a scalar;
        ``sigma`` inside the grid [unit], ``sigma_dot`` [unit/s]. They are not checked against
        each other: ``sigma_dot`` is the rate the system is told (a frozen test holds ``sigma``
        and may state any rate).
    inputs : array_like, shape (q, T) or (T,) when q = 1
        ``d(t)``, linear between samples.
    t : array_like, shape (T,)
        Strictly increasing times [s], at least two.
    x0 : array_like, optional
        Initial state (default zero).

    Returns
    -------
    LpvResponse
        States and outputs at the times ``t``.
    """
    if not isinstance(system, GriddedLPV):
        raise ConfigError("system", "must be a GriddedLPV", type(system).__name__)
    t = np.asarray(t, dtype=float).reshape(-1)
    if t.size < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ConfigError(
            "t", "must be at least two finite, strictly increasing times [s]", t.shape
        )
    sigma, sigma_dot = _trajectory(trajectory, t)
    lo, hi = system.grid[0], system.grid[-1]
    if sigma.min() < lo - 1e-12 or sigma.max() > hi + 1e-12:
        raise ConfigError(
            "trajectory.sigma",
            f"must lie in the grid [{lo:g}, {hi:g}]",
            [float(sigma.min()), float(sigma.max())],
        )
    _N, n, q, _p = system.dims
    u = np.asarray(inputs, dtype=float)
    u = u.reshape(1, -1) if u.ndim == 1 else u
    if u.shape != (q, t.size) or not np.all(np.isfinite(u)):
        raise ConfigError("inputs", f"must be finite, shape ({q}, {t.size})", u.shape)
    x = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float).reshape(-1)
    if x.shape != (n,) or not np.all(np.isfinite(x)):
        raise ConfigError("x0", f"must be {n} finite values", x.shape)
    model = _Interpolant(system)
    states = np.empty((n, t.size))
    outputs = np.empty((system.dims[3], t.size))
    states[:, 0] = x
    steps = np.diff(t)
    uniform = (t[-1] - t[0]) / (t.size - 1)
    if np.allclose(steps, uniform):
        steps = np.full(steps.size, uniform)  # python-control's step on equally spaced times
    last = None
    for i in range(t.size - 1):
        dt = steps[i]
        A, B, _, _ = model.at(
            0.5 * (sigma[i] + sigma[i + 1]), 0.5 * (sigma_dot[i] + sigma_dot[i + 1])
        )
        key = (dt, A.tobytes(), B.tobytes())
        if key != last:
            M = np.block(
                [
                    [A * dt, B * dt, np.zeros((n, q))],
                    [np.zeros((q, n + q)), np.eye(q)],
                    [np.zeros((q, n + 2 * q))],
                ]
            )
            E = scipy.linalg.expm(M)
            Ad, Bd1 = E[:n, :n], E[:n, n + q :]
            Bd0 = E[:n, n : n + q] - Bd1
            last = key
        states[:, i + 1] = Ad @ states[:, i] + Bd0 @ u[:, i] + Bd1 @ u[:, i + 1]
    for i in range(t.size):
        _, _, C, D = model.at(sigma[i], sigma_dot[i])
        outputs[:, i] = C @ states[:, i] + D @ u[:, i]
    notes = [
        (
            "matrices between grid points interpolated linearly; each step frozen at its midpoint, "
            "input linear over the step"
        )
    ]
    if system.rate_bound > 0 and np.max(np.abs(sigma_dot)) > system.rate_bound * (1 + 1e-12):
        notes.append(
            f"|sigma_dot| reaches {np.max(np.abs(sigma_dot)):.4g}, beyond the system's rate bound "
            f"{system.rate_bound:g}: outside what a rate-bounded certificate covers"
        )
    return LpvResponse(t, states, outputs, u, sigma, sigma_dot, tuple(notes))
