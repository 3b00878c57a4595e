"""How a value is written for a reader.

The one formatter of the report's page and of the command line.
"""

from __future__ import annotations

import math


def fmt(value, digits: int = 4, absent: str = "-") -> str:
    """A value for a page or a terminal: the one formatter of the report and the command line.

    Parameters
    ----------
    value : object
        :data:`analysis.metrics.NOT_SETTLED`, None, a bool, a number, a dict or a sequence of
        them; anything else is shown as ``str(value)``.
    digits : int
        Significant digits of a float.
    absent : str
        What None is shown as: "-" (no value) by default; the command line's margins pass
        "unbounded", since a margin without its crossover is infinite.

    Returns
    -------
    str
        "never" for :data:`~analysis.metrics.NOT_SETTLED` (did not settle, and nothing else),
        ``absent`` for None (a report table holding "-" carries
        :data:`workbench.report.document.ABSENT_NOTE`), "unbounded" for +-inf,
        "n/a" for NaN, "yes"/"no" for a bool, an int as it is, a float with ``digits``
        significant digits (exponent notation, ``digits - 1`` decimals, when it is non-zero and
        below 1e-3 or at least 1e5 in magnitude), a dict as "key value, ..." (a sequence value
        in brackets) and a list or tuple as its items joined by ", ".
    """
    # imported here: the command line's help, which imports this module, stays free of NumPy and
    # numba
    from analysis.metrics import NOT_SETTLED

    if value is NOT_SETTLED:
        return "never"
    if value is None:
        return absent
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isinf(value):
            return "unbounded"
        if math.isnan(value):
            return "n/a"
        if value != 0 and (abs(value) < 1e-3 or abs(value) >= 1e5):
            return f"{value:.{digits - 1}e}"
        return f"{value:.{digits}g}"
    if isinstance(value, dict):
        return ", ".join(
            f"{k} ({fmt(v, digits, absent)})"
            if isinstance(v, (list, tuple))
            else f"{k} {fmt(v, digits, absent)}"
            for k, v in value.items()
        )
    if isinstance(value, (list, tuple)):
        return ", ".join(fmt(v, digits, absent) for v in value)
    return str(value)
