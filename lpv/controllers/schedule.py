"""Gain scheduling on the measured sweep angle (compiled; ref [9], step 3).

The sweep range is cut into regions at the boundaries ``b_1 < ... < b_(n-1)``.
Around each boundary lies an overlap band of half-width ``delta_o``; inside it
the gain is the weighted blend ``K = w K_j + (1 - w) K_(j+1)``, ``w`` going
linearly from 1 at ``b - delta_o`` to 0 at ``b + delta_o``; elsewhere it is the
region's own ``K_j`` (the end regions' gains hold beyond the range). The trim
moment ``u_trim(sigma)`` is interpolated linearly in a table.

The same compiled functions serve the controllers and the Python-side
verification, so what is verified is what flies.

Packed table ``pc`` (float64)::

    pc[0]                         n, number of regions
    pc[1]                         delta_o [rad]
    pc[2]                         n_t, trim-table size
    pc[3 : 2+n]                   boundaries [rad] (n - 1)
    next 27 n                     gains K_j, row-major 3 x 9 [N m per design-state unit]
    next n_t                      trim-table sweeps [rad], increasing
    next 3 n_t                    u_trim, row-major n_t x 3 [N m]
"""

from __future__ import annotations

import numpy as np

from nonlinear._jit import jit
from safeio.errors import ConfigError

__all__ = ["blend_weight", "pack_schedule", "scheduled_gain", "scheduled_trim"]

NU, NXD = 3, 9


def pack_schedule(boundaries, overlap, gains, trim_sigma, trim_u) -> np.ndarray:
    """Pack a schedule into a flat table.

    The table :func:`scheduled_gain` and :func:`scheduled_trim` read.

    Parameters
    ----------
    boundaries : sequence of float
        Interior region boundaries [rad], increasing (``len(gains) - 1`` of them).
    overlap : float
        Half-width delta_o of each overlap band [rad]; bands must not meet.
    gains : sequence of ndarray
        One 3 x 9 gain per region, flown as ``du = +K v`` (python-control's gain is ``-K``).
    trim_sigma, trim_u : array_like
        Trim table: sweeps [rad] (increasing) and u_trim [N m], shape (n_t, 3).

    Returns
    -------
    numpy.ndarray
        The flat table.
    """
    gains = [np.asarray(k, dtype=float) for k in gains]
    b = np.asarray(boundaries, dtype=float).ravel()
    n = len(gains)
    if n < 1 or any(k.shape != (NU, NXD) for k in gains):
        raise ConfigError("gains", f"must be one or more {NU} x {NXD} matrices")
    if b.size != n - 1 or np.any(np.diff(b) <= 0):
        raise ConfigError("boundaries", f"must be {n - 1} increasing values", boundaries)
    if not (overlap >= 0.0) or (b.size > 1 and 2.0 * overlap >= np.min(np.diff(b))):
        raise ConfigError("overlap", "must be >= 0 and less than half the region width", overlap)
    ts = np.asarray(trim_sigma, dtype=float).ravel()
    tu = np.asarray(trim_u, dtype=float).reshape(-1, NU)
    if ts.size < 1 or tu.shape[0] != ts.size or np.any(np.diff(ts) <= 0):
        raise ConfigError("trim table", "needs increasing sweeps and one u_trim row each")
    return np.concatenate(
        [
            [float(n), float(overlap), float(ts.size)],
            b,
            np.concatenate([k.ravel() for k in gains]),
            ts,
            tu.ravel(),
        ]
    )


@jit
def blend_weight(sigma, boundary, overlap):
    """Weight w of the lower region's gain in the band around ``boundary`` (1 below, 0 above)."""
    if overlap <= 0.0:
        return 1.0 if sigma < boundary else 0.0
    w = (boundary + overlap - sigma) / (2.0 * overlap)
    return min(1.0, max(0.0, w))


@jit
def scheduled_gain(sigma, pc):
    """The 3 x 9 gain K(sigma) at the measured sweep ``sigma`` [rad].

    One pass over the boundaries: inside a band (bands do not meet) the blend
    of its two regions, else the gain of the region ``sigma`` lies in.
    """
    n = int(pc[0])
    dov = pc[1]
    g0 = 3 + n - 1
    j = 0
    for k in range(n - 1):
        b = pc[3 + k]
        if abs(sigma - b) < dov:
            w = blend_weight(sigma, b, dov)
            lower = pc[g0 + 27 * k : g0 + 27 * (k + 1)].reshape((NU, NXD))
            upper = pc[g0 + 27 * (k + 1) : g0 + 27 * (k + 2)].reshape((NU, NXD))
            return w * lower + (1.0 - w) * upper
        if sigma >= b:
            j = k + 1
    return pc[g0 + 27 * j : g0 + 27 * (j + 1)].copy().reshape((NU, NXD))


@jit
def scheduled_trim(sigma, pc):
    """u_trim(sigma) [N m], linear in the trim table (held beyond its ends)."""
    n = int(pc[0])
    nt = int(pc[2])
    t0 = 3 + n - 1 + 27 * n
    ts = pc[t0 : t0 + nt]
    tu = pc[t0 + nt : t0 + nt + 3 * nt].reshape((nt, NU))
    u = np.empty(NU)
    for i in range(NU):
        u[i] = np.interp(sigma, ts, tu[:, i])
    return u
