"""The report's mark of a simulated margin decided near its convergence criterion's threshold.

A bisected margin flagged ``near_threshold`` (an end run of its final bracket within
:data:`analysis.convergence_criterion.NEAR_THRESHOLD` of the criterion's threshold,
:func:`analysis.convergence_criterion.near_threshold`, or, judged in every channel, decided by a
channel at rounding level, :func:`analysis.convergence_criterion.least_slack`) is printed with
:data:`MARK`, and the table's caption gets :func:`footnote`.
"""

from __future__ import annotations

from analysis.convergence_criterion import NEAR_THRESHOLD
from workbench.formatting import fmt

#: appended to a margin decided near the criterion's threshold
MARK = " (near)"


def marked(cell, near) -> str | float:
    """A margin's table cell, marked when it was decided near the threshold.

    Parameters
    ----------
    cell : str or float
        The cell as the table prints it (a number is formatted by
        :func:`workbench.formatting.fmt` when marked).
    near : bool or None
        The bisection's ``near_threshold`` (None: not known, not marked).

    Returns
    -------
    str or float
        ``cell`` unchanged, or its text followed by :data:`MARK`.
    """
    if not near:
        return cell
    return (cell if isinstance(cell, str) else fmt(cell)) + MARK


def margin_cell(value, note, scale: float = 1.0, near=None) -> str:
    """A bisected margin's cell: its value times ``scale`` (3 significant digits), "beyond range"
    when the loop converges over the whole searched range, "none" when the unperturbed loop does
    not converge; marked (:func:`marked`) when decided near the criterion's threshold.

    Parameters
    ----------
    value : float or None
        The margin (None: no margin, ``note`` says why).
    note : str or None
        The bisection's note.
    scale : float
        Unit factor of the cell (1e3: seconds printed in ms).
    near : bool or None
        The bisection's ``near_threshold``.

    Returns
    -------
    str
    """
    if value is not None:
        cell = fmt(scale * value, 3)
    elif note and note.startswith("converges over the whole searched range"):
        cell = "beyond range"
    else:
        cell = "none"
    return marked(cell, near)


def footnote(rows) -> str:
    """The caption's footnote of the mark, when a cell of ``rows`` holds it.

    Parameters
    ----------
    rows : iterable of iterable
        The table's rows.

    Returns
    -------
    str
        One sentence, starting with a space, or '' when no cell is marked.
    """
    if not any(isinstance(c, str) and MARK in c for row in rows for c in row):
        return ""
    return (
        f" '{MARK.strip()}': decided near the convergence criterion's threshold (a run at an end "
        f"of the final bracket within {100 * NEAR_THRESHOLD:g} % of it, its last-quarter peak rate "
        "that near the largest threshold; or, for a margin judged in every channel, decided by a "
        "channel that moves at rounding level only), so the margin is resolved only to the "
        "run-to-run sensitivity of the criterion, not to the bisection tolerance."
    )
