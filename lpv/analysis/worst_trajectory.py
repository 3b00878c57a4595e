"""A lower bound of the rate-bounded induced-L2 gain from simulated worst-case sweep trajectories.

Any admissible trajectory ``sigma(t)`` (inside the grid, ``|sigma_dot| <= nu``) and any input
``d`` on ``[0, T]`` from rest give ``||z||_2 / ||d||_2 <= gamma_LPV``, so the largest ratio found
bounds the induced gain from below. For each candidate trajectory (the worst frozen point held
still, and triangle waves at the full rate ``nu`` of several amplitudes about it) the worst input
is sought by power iteration on the sampled operator ``d -> z`` (exact discretisation per step,
input held over a step, and its exact adjoint), and the best input found is then evaluated on the
continuous-time system by a fine RK4 integration (``z`` energy by Simpson's rule): the reported
ratio is that of a real input on a real admissible trajectory, up to the integration error.

Between grid points the matrices are interpolated linearly (the gridded system says nothing
else there); ``A`` carries ``sigma_dot A_rate`` when the system has a rate term.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from lpv.analysis.hinf import hinf_norm
from lpv.gridded import GriddedLPV
from safeio.errors import ConfigError

__all__ = ["TrajectoryBound", "trajectory_lower_bound", "triangle_wave"]


@dataclass(frozen=True)
class TrajectoryBound:
    """The best lower bound found, with the trajectory that gave it.

    Attributes
    ----------
    gamma_lower : float
        ``||z||_2 / ||d||_2`` of the best input on the best trajectory (continuous-time evaluation).
    trajectory : str
        Which candidate (``"frozen at 15 deg"``, ``"triangle 10..20 deg at 5 deg/s"``).
    candidates : tuple of (str, float)
        Every candidate and its ratio.
    horizon_s, step_s : float
        Length of the simulated window and the input's hold step [s].
    time_s : float
    notes : tuple of str
    """

    gamma_lower: float
    trajectory: str
    candidates: tuple[tuple[str, float], ...]
    horizon_s: float
    step_s: float
    time_s: float
    notes: tuple[str, ...]

    def as_dict(self) -> dict:
        return {
            "gamma_lower": self.gamma_lower,
            "trajectory": self.trajectory,
            "candidates": [{"trajectory": c, "ratio": r} for c, r in self.candidates],
            "horizon_s": self.horizon_s,
            "step_s": self.step_s,
            "time_s": self.time_s,
            "notes": list(self.notes),
        }


def triangle_wave(t, lo: float, hi: float, rate: float, start: float):
    """``sigma(t)`` bouncing between ``lo`` and ``hi`` at ``|sigma_dot| = rate``.

    It starts at ``start``, upwards.

    Parameters
    ----------
    t : ndarray
        Times [s].
    lo, hi : float
        The turning points.
    rate : float
        ``|sigma_dot|`` [per s].
    start : float
        ``sigma(0)``, in [lo, hi].

    Returns
    -------
    sigma, sigma_dot : ndarray
    """
    t = np.asarray(t, dtype=float)
    span = hi - lo
    if span <= 0 or rate <= 0:
        return np.full(t.shape, float(start)), np.zeros(t.shape)
    phase = np.mod((start - lo) + rate * t, 2.0 * span)
    up = phase < span
    return np.where(up, lo + phase, hi - (phase - span)), np.where(up, rate, -rate)


class _Interpolant:
    """Matrices of a gridded system at any sweep, linear between grid points."""

    def __init__(self, system: GriddedLPV):
        self.system = system

    def __call__(self, sigma, sigma_dot):
        s = self.system
        g = s.grid
        if g.size == 1:
            idx = np.zeros(np.size(sigma), dtype=int)
            w = np.zeros(np.size(sigma))
        else:
            x = np.clip(np.asarray(sigma, dtype=float).ravel(), g[0], g[-1])
            idx = np.clip(np.searchsorted(g, x, side="right") - 1, 0, g.size - 2)
            w = (x - g[idx]) / (g[idx + 1] - g[idx])
        j = np.minimum(idx + 1, g.size - 1)

        def lerp(arr):
            return (1.0 - w)[:, None, None] * arr[idx] + w[:, None, None] * arr[j]

        A = lerp(s.A)
        if s.A_rate is not None:
            A = A + np.asarray(sigma_dot, dtype=float).ravel()[:, None, None] * lerp(s.A_rate)
        return A, lerp(s.B), lerp(s.C), lerp(s.D)


def _expm(M):
    """``exp(M)`` of a stack of matrices.

    Scaling and squaring with a degree-12 Taylor polynomial.
    """
    norm = float(np.max(np.sum(np.abs(M), axis=-2))) if M.size else 0.0
    r = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    X = M / 2.0**r
    E = np.broadcast_to(np.eye(M.shape[-1]), M.shape).copy()
    term = E.copy()
    for j in range(1, 13):  # remainder below 0.5^13 / 13! ~ 2e-14
        term = term @ X / j
        E += term
    for _ in range(r):
        E = E @ E
    return E


def _discretise(A, B, C, D, h):
    """Per hold step the map ``[x_k; d_k] -> [z_k; x_k+1]`` (exact for the frozen step matrices)."""
    K, n, q = B.shape
    M = np.zeros((K, n + q, n + q))
    M[:, :n, :n], M[:, :n, n:] = A * h, B * h
    E = _expm(M)
    return np.concatenate([np.concatenate([C, D], axis=2), E[:, :n, :]], axis=1)


def _forward(S, n, d):
    buf = np.zeros(S.shape[2])
    p = S.shape[1] - n
    z = np.empty((d.shape[0], p))
    for k in range(d.shape[0]):
        buf[n:] = d[k]
        out = S[k] @ buf
        z[k] = out[:p]
        buf[:n] = out[p:]
    return z


def _adjoint(S, n, w):
    p = S.shape[1] - n
    buf = np.zeros(S.shape[1])
    out = np.empty((w.shape[0], S.shape[2] - n))
    for k in range(w.shape[0] - 1, -1, -1):
        buf[:p] = w[k]
        back = S[k].T @ buf
        out[k] = back[n:]
        buf[p:] = back[:n]
    return out


def _continuous_ratio(interp, path, d, h, substeps):
    """``||z|| / ||d||`` of the held input ``d``.

    By RK4 with ``substeps`` per hold step (Simpson for ``z``).
    """
    K, _q = d.shape
    dt = h / substeps
    t = np.arange(2 * K * substeps + 1) * (dt / 2.0)  # every RK4 stage time
    sig, sig_dot = path(t)
    A, B, C, D = interp(sig, sig_dot)
    n = A.shape[1]
    x = np.zeros(n)
    z2 = np.empty(K * substeps * 2 + 1)
    for k in range(K):
        dk = d[k]
        for m in range(substeps):
            i = 2 * (k * substeps + m)
            z2[i] = np.sum((C[i] @ x + D[i] @ dk) ** 2)
            k1 = A[i] @ x + B[i] @ dk
            k2 = A[i + 1] @ (x + 0.5 * dt * k1) + B[i + 1] @ dk
            k3 = A[i + 1] @ (x + 0.5 * dt * k2) + B[i + 1] @ dk
            z2[i + 1] = np.sum((C[i + 1] @ (x + 0.25 * dt * (k2 + k3)) + D[i + 1] @ dk) ** 2)
            k4 = A[i + 2] @ (x + dt * k3) + B[i + 2] @ dk
            x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    z2[-1] = np.sum((C[-1] @ x + D[-1] @ d[-1]) ** 2)
    if not np.all(np.isfinite(z2)):
        return np.nan
    z_energy = dt / 6.0 * np.sum(z2[0:-1:2] + 4.0 * z2[1::2] + z2[2::2])
    return math.sqrt(z_energy / (np.sum(d**2) * h))


def trajectory_lower_bound(
    system: GriddedLPV,
    *,
    horizon_s: float | None = None,
    steps: int = 1200,
    iterations: int = 25,
    amplitudes=(1.0, 0.5, 0.25, 0.125),
    seed: int = 0,
) -> TrajectoryBound:
    """Largest ``||z|| / ||d||`` found over candidate trajectories with ``|sigma_dot| <= nu``.

    Parameters
    ----------
    system : GriddedLPV
        Every frozen point should be stable (an unstable one gives ``inf``: no bound exists).
    horizon_s : float, optional
        Simulated window [s]; default ``10 / slowest decay`` capped to [5, 120] s.
    steps : int
        Hold steps of the input over the window (>= 50).
    iterations : int
        Power iterations per trajectory (>= 3).
    amplitudes : sequence of float
        Half-amplitudes of the triangle waves, as fractions of half the grid span.
    seed : int
        Seed of the starting input.

    Returns
    -------
    TrajectoryBound
        The largest gain found and the trajectory that gave it.
    """
    start = time.perf_counter()
    if not isinstance(steps, (int, np.integer)) or steps < 50:
        raise ConfigError("steps", "must be an integer >= 50", steps)
    if not isinstance(iterations, (int, np.integer)) or iterations < 3:
        raise ConfigError("iterations", "must be an integer >= 3", iterations)
    N = system.grid.size
    frozen = [hinf_norm(system.A[k], system.B[k], system.C[k], system.D[k]) for k in range(N)]
    if not all(np.isfinite(f.value) for f in frozen):
        bad = [float(system.grid[k]) for k in range(N) if not np.isfinite(frozen[k].value)]
        return TrajectoryBound(
            np.inf,
            f"frozen at {bad[0]:g} (unstable)",
            (),
            0.0,
            0.0,
            time.perf_counter() - start,
            ("a frozen point is unstable: no finite gain",),
        )
    k_worst = int(np.argmax([f.value for f in frozen]))
    decay = min(-np.max(np.linalg.eigvals(system.A[k]).real) for k in range(N))
    T = float(np.clip(10.0 / decay, 5.0, 120.0)) if horizon_s is None else float(horizon_s)
    if not (math.isfinite(T) and T > 0):
        raise ConfigError("horizon_s", "must be finite and > 0 [s]", horizon_s)
    h = T / steps
    radius = max(
        np.max(np.abs(np.linalg.eigvals(system.vertex_A(k, s))))
        for k in range(N)
        for s in system.rate_signs
    )
    substeps = int(min(max(4, math.ceil(h * radius)), 64))
    interp = _Interpolant(system)
    lo, hi, nu = float(system.grid[0]), float(system.grid[-1]), system.rate_bound
    centre = float(system.grid[k_worst])
    paths = [
        (f"frozen at {centre:g}", lambda t: (np.full(np.shape(t), centre), np.zeros(np.shape(t))))
    ]
    if nu > 0 and N > 1:
        half = 0.5 * (hi - lo)
        for a in amplitudes:
            a_lo = (
                min(max(centre - a * half, lo), hi - 2 * a * half) if 2 * a * half < hi - lo else lo
            )
            a_hi = min(a_lo + 2 * a * half, hi)
            paths.append(
                (
                    f"triangle {a_lo:g}..{a_hi:g} at {nu:g}/s",
                    lambda t, a_lo=a_lo, a_hi=a_hi: triangle_wave(
                        t, a_lo, a_hi, nu, centre if a_lo <= centre <= a_hi else a_lo
                    ),
                )
            )
    rng = np.random.default_rng(seed)
    q = system.dims[2]
    candidates = []
    for name, path in paths:
        t_mid = (np.arange(steps) + 0.5) * h
        A, B, C, D = interp(*path(t_mid))
        S = _discretise(A, B, C, D, h)
        n = A.shape[1]
        d = rng.standard_normal((steps, q))
        d /= np.linalg.norm(d)
        for _ in range(iterations):
            d = _adjoint(S, n, _forward(S, n, d))
            norm = np.linalg.norm(d)
            if norm == 0.0:
                break
            d /= norm
        ratio = _continuous_ratio(interp, path, d, h, substeps)
        candidates.append((name, float(ratio)))
    finite = [c for c in candidates if np.isfinite(c[1])]
    best = max(finite, key=lambda c: c[1]) if finite else ("none", np.nan)
    notes = [
        "matrices between grid points interpolated linearly",
        (
            f"input held over {h:.4g} s steps on a {T:g} s window from rest; RK4 with "
            f"{substeps} substeps"
        ),
    ]
    return TrajectoryBound(
        best[1], best[0], tuple(candidates), T, h, time.perf_counter() - start, tuple(notes)
    )
