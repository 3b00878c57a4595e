"""Bounds of bisection loops: the most halvings a bracket needs, the least tolerance it can reach.

A bisection halves its bracket until the bracket is no wider than the tolerance. In floating point
a bracket cannot be narrower than the spacing of the floats at its ends, so a tolerance below a few
of those spacings is never met and the loop would not end. :func:`bisection_steps` refuses such a
tolerance and gives the loop its bound, ``ceil(log2(width / tolerance))`` halvings (plus a spare
one for rounding); :func:`geometric_bisection_steps` does the same for a relative tolerance on a
positive bracket halved in log space (``mid = sqrt(lo hi)``).
"""

from __future__ import annotations

import math

from safeio.errors import ConfigError

#: least tolerance, in float spacings of the bracket's larger end
MIN_SPACINGS = 8
#: least relative tolerance of a geometric bisection (8 float spacings of 1)
MIN_RELATIVE_TOLERANCE = MIN_SPACINGS * 2.0**-52


def least_tolerance(lo: float, hi: float) -> float:
    """The least tolerance bisecting ``[lo, hi]`` can meet: :data:`MIN_SPACINGS` float spacings.

    Parameters
    ----------
    lo, hi : float
        Ends of the bracket (either order), finite, in the unit of the bisected quantity.

    Returns
    -------
    float
        ``MIN_SPACINGS * ulp(max(|lo|, |hi|))``, in the unit of the ends.
    """
    return MIN_SPACINGS * math.ulp(max(abs(lo), abs(hi)))


def bisection_steps(field: str, lo: float, hi: float, tolerance: float) -> int:
    """The most halvings that bring the bracket ``[lo, hi]`` to width ``tolerance``.

    Parameters
    ----------
    field : str
        The name of the tolerance, for the error (``"margins.delay_tolerance_s"``).
    lo, hi : float
        Ends of the bracket (either order), finite.
    tolerance : float
        Largest width of the final bracket, in the unit of the ends.

    Returns
    -------
    int
        ``ceil(log2(|hi - lo| / tolerance)) + 1`` (0 when the bracket is already narrow enough).

    Raises
    ------
    ConfigError
        On ``field`` when the tolerance is not finite or below :func:`least_tolerance`.
    """
    least = least_tolerance(lo, hi)
    if not (math.isfinite(tolerance) and tolerance >= least):
        raise ConfigError(
            field,
            f"must be >= {least:.3g}, {MIN_SPACINGS} float spacings of the searched "
            f"range [{min(lo, hi):g}, {max(lo, hi):g}] (a bisection cannot narrow "
            "its bracket below them)",
            tolerance,
        )
    width = abs(hi - lo)
    return 0 if width <= tolerance else math.ceil(math.log2(width / tolerance)) + 1


def geometric_bisection_steps(field: str, lo: float, hi: float, rtol: float) -> int:
    """The most halvings in log space that bring ``hi / lo`` of a positive bracket to ``1 + rtol``.

    Parameters
    ----------
    field : str
        The name of the relative tolerance, for the error.
    lo, hi : float
        Ends of the bracket, ``0 < lo <= hi``, finite.
    rtol : float
        Relative width of the final bracket [-].

    Returns
    -------
    int
        ``ceil(log2(log(hi / lo) / log1p(rtol))) + 1`` (0 when the bracket is already narrow
        enough).

    Raises
    ------
    ConfigError
        On ``field`` when ``rtol`` is not finite or below :data:`MIN_RELATIVE_TOLERANCE`.
    """
    if not (math.isfinite(rtol) and rtol >= MIN_RELATIVE_TOLERANCE):
        raise ConfigError(
            field,
            f"must be >= {MIN_RELATIVE_TOLERANCE:.3g}, {MIN_SPACINGS} float spacings "
            "of 1 (a bisection cannot narrow its bracket below them)",
            rtol,
        )
    ratio = math.log(hi / lo)
    step = math.log1p(rtol)
    return 0 if ratio <= step else math.ceil(math.log2(ratio / step)) + 1
