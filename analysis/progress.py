"""How long computations show their progress: a tqdm bar on a terminal, else one line per stage.

A bar redrawn in place is right on a terminal and useless in a log: redirected to a file or a
pipe, a study or the report would otherwise say nothing for minutes. :func:`progress_mode` picks
the form, and :func:`stage_line` prints the line of one finished stage to stderr::

    montecarlo-paper: 48/300 runs (12.4 s; 61.0 s in all)
    report: Lemma 1 (0.8 s; 312.5 s in all)
"""

from __future__ import annotations

import sys
import time

__all__ = ["StageLines", "progress_mode", "stage_line", "terminal"]


def terminal() -> bool:
    """Whether both stdout and stderr are terminals (a bar can be drawn where the user looks).

    Returns
    -------
    bool
        False as soon as either stream is redirected to a file or a pipe, or is missing.
    """
    return all(
        callable(getattr(stream, "isatty", None)) and stream.isatty()
        for stream in (sys.stdout, sys.stderr)
    )


def progress_mode(progress: bool | None) -> str:
    """How progress is shown.

    Parameters
    ----------
    progress : bool or None
        True: a bar; False: nothing; None: a bar on a terminal (:func:`terminal`), else lines.

    Returns
    -------
    str
        ``"bar"`` (tqdm on stderr), ``"lines"`` (one :func:`stage_line` per stage) or ``"off"``.
    """
    if progress is None:
        return "bar" if terminal() else "lines"
    return "bar" if progress else "off"


def stage_line(name: str, stage: str, stage_s: float, elapsed_s: float) -> None:
    """Print ``<name>: <stage> (<stage_s> s; <elapsed_s> s in all)`` to stderr, flushed.

    Parameters
    ----------
    name : str
        What is running (a study's name, ``report``).
    stage : str
        The stage that has just finished, or the count of finished steps.
    stage_s : float
        Wall time of that stage [s].
    elapsed_s : float
        Wall time since the computation started [s].
    """
    print(
        f"{name}: {stage} ({stage_s:.1f} s; {elapsed_s:.1f} s in all)", file=sys.stderr, flush=True
    )


class StageLines:
    """``stage(label)`` after each stage: one :func:`stage_line` each when not on a terminal.

    Parameters
    ----------
    name : str
        What is running, the start of each line (``study margins``).
    progress : bool or None, optional
        As in :func:`progress_mode`; lines are printed only in its ``"lines"`` mode.

    Attributes
    ----------
    start : float
        ``time.perf_counter()`` at creation [s].
    """

    def __init__(self, name: str, progress: bool | None = None):
        self.name, self.lines = name, progress_mode(progress) == "lines"
        self.start = self._last = time.perf_counter()

    def __call__(self, label: str) -> None:
        now = time.perf_counter()
        if self.lines:
            stage_line(self.name, label, now - self._last, now - self.start)
        self._last = now
