"""Workbench error types: every rejected input or failed run raises one of these.

The command line prints ``str(error)`` on one line to stderr and exits with
status 2; no traceback unless ``--debug`` is given.
"""

from __future__ import annotations

import difflib
import pickle


class WorkbenchError(Exception):
    """Base class of every error the workbench raises on purpose."""


class _Shown(str):
    """A value's repr standing in for the value (shown exactly as the value was)."""

    def __repr__(self) -> str:
        return str(self)


class ConfigError(WorkbenchError, ValueError):
    """A configuration value, argument or file is invalid.

    Parameters
    ----------
    field : str
        Dotted name of the offending field (``"ptadp.k"``, ``"vehicle.J0"``).
    message : str
        What is wrong and the allowed range or form.
    value : object, optional
        The rejected value, shown in the message.
    """

    def __init__(self, field: str, message: str, value: object = ...):
        self.field = field
        self.message = message
        self.value = value
        shown = "" if value is ... else f" (got {value!r})"
        super().__init__(f"{field}: {message}{shown}")

    def __reduce__(self):
        # rebuilt from its own arguments, so that it crosses a process boundary (a pool worker)
        # as itself; a value that cannot be pickled travels as its repr
        value = self.value
        try:
            pickle.dumps(value)
        except Exception:  # noqa: BLE001  (any unpicklable value)
            value = _Shown(repr(value))
        return type(self), (self.field, self.message, value)


class DivergenceError(WorkbenchError, RuntimeError):
    """A simulation left the valid state space (non-finite value or gimbal lock).

    Parameters
    ----------
    time_s : float
        Simulation time of the failure [s].
    signal : str
        Name of the offending signal (``"phi"``, ``"controller.W_c[3]"``, ...).
    reason : str
        What happened to it (``"is not finite"``).
    last_state : dict
        The last finite plant state, by signal name.

    Attributes
    ----------
    time_s, signal, reason, last_state
        The parameters, as given.
    """

    def __init__(self, time_s: float, signal: str, reason: str, last_state: dict):
        self.time_s = time_s
        self.signal = signal
        self.reason = reason
        self.last_state = last_state
        shown = ", ".join(f"{k}={v:.6g}" for k, v in last_state.items())
        super().__init__(
            f"simulation stopped at t = {time_s:.4f} s: {signal} {reason}; last finite state: "
            f"{shown}"
        )

    def __reduce__(self):
        return type(self), (self.time_s, self.signal, self.reason, dict(self.last_state))


class WorkbenchWarning(UserWarning):
    """Base class of the workbench's warnings (the command line prints them on one line)."""


class GuardWarning(WorkbenchWarning):
    """A physical-limit guard set to ``"warn"`` was crossed during a run.

    Parameters
    ----------
    guard : str
        ``"alpha"``, ``"rates"`` or ``"attitude"`` (:class:`nonlinear.scenario.Guards`).
    message : str
        The warning's text: which limit, by how much, when.

    Attributes
    ----------
    guard, message
        The parameters, as given.
    """

    def __init__(self, guard: str, message: str):
        self.guard = guard
        self.message = message
        super().__init__(message)

    def __reduce__(self):
        return type(self), (self.guard, self.message)


class CacheWarning(WorkbenchWarning):
    """A cache could not be used as it is (corrupt entry, folder not writable); the work goes on
    without it, or after rebuilding the entry."""


def unknown_name(field: str, name: str, known) -> ConfigError:
    """A ConfigError for an unknown name, with a close-match suggestion.

    Parameters
    ----------
    field : str
        The field or option that named it (``"--controller"``).
    name : str
        The unknown name.
    known : iterable of str
        The names allowed there.

    Returns
    -------
    ConfigError
        The error to raise: the allowed names, sorted, and the closest one if any is close.
    """
    known = sorted(known)
    close = difflib.get_close_matches(str(name), known, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return ConfigError(field, f"unknown name {name!r}, expected one of {known}{hint}")
