"""A per-test bound on wall time for code that must not block (reads of pipes and devices).

A regression that makes a read wait on a named pipe would hang the test run; under
:func:`no_hang` it fails instead, with :class:`Hung`. It is a guard, not a measurement: the
bound is generous and nothing is asserted about the time taken.
"""

from __future__ import annotations

import signal
from contextlib import contextmanager


class Hung(AssertionError):
    """The guarded block was still running when its bound passed."""


@contextmanager
def no_hang(seconds: int = 20):
    """Raise :class:`Hung` in the guarded block if it runs longer than ``seconds`` [s].

    Parameters
    ----------
    seconds : int, optional
        The bound [s] (SIGALRM; main thread only).
    """
    def _fire(signum, frame):
        raise Hung(f"still running after {seconds} s: a read blocked")

    previous = signal.signal(signal.SIGALRM, _fire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
