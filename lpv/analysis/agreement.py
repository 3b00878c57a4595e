"""Whether a stored figure is the one computed afresh: the re-checks of the design cache's entries.

An entry of the design cache (:mod:`lpv.cache`) is re-checked by computing its figures again on
the current model (:mod:`lpv.synthesis.vehicle_of_entry`, :mod:`lpv.synthesis.pdlf_entry`); a
stored figure agrees with the fresh one when :func:`agrees` says so.
"""

from __future__ import annotations

import numpy as np

__all__ = ["agrees"]


def agrees(a, b, rtol: float) -> bool:
    """Whether arrays ``a`` and ``b`` agree to ``rtol`` of their largest entry.

    Parameters
    ----------
    a, b : array_like
        The stored and the recomputed figure (any unit, the same for both).
    rtol : float
        Relative tolerance [-], on the scale ``max(|a|, |b|)`` of the two arrays.

    Returns
    -------
    bool
        Same shape and ``max|a - b| <= rtol * scale``; where an entry is not finite (an
        unstable loop's infinite norm), both arrays must be equal entry for entry instead.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        return False
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        return bool(np.array_equal(a, b))
    scale = max(float(np.max(np.abs(a), initial=0.0)), float(np.max(np.abs(b), initial=0.0)))
    return bool(np.max(np.abs(a - b), initial=0.0) <= rtol * max(scale, 1e-300))
