"""Where a signal's energy is: below and above a frequency, and in a time window.

:func:`band_energy` splits ``integral x^2 dt`` over a window into the part below a cut-off frequency
and the part at and above it. The split is the orthonormal type-II discrete cosine transform of the
window's samples (:func:`scipy.fft.dct`): its basis functions ``cos(pi k (n + 1/2) / N)`` have the
frequencies ``omega_k = pi k / (N dt)`` [rad/s], and the transform keeps the sum of squares
(Parseval), so the two parts add up exactly to the window's energy ``dt sum x_n^2``. The cosine
transform extends the window evenly, not periodically, so a trend or an offset that differs at the
two ends of the window does not leak into the high band as a jump would.

:func:`located_energy` applies it to a run's produced moments, per channel, over a transient
window and the steady window after it, and :func:`located_runs` to several members flown (the
report's claim C3: the transient window is 0 .. 2 T_c, the cut 20 rad/s).
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np
from scipy.fft import dct

from analysis.backends import parallel_map
from analysis.metrics import CHANNELS
from analysis.runs import cached_controller, simulate_quietly
from safeio.errors import ConfigError

#: default frequency between the low and the high band [rad/s]
CUT_RAD_S = 20.0


def band_energy(
    t, x, cut_rad_s: float = CUT_RAD_S, window: tuple[float, float] | None = None
) -> dict:
    """``integral x^2 dt`` over ``window`` split below and at/above ``cut_rad_s`` (module
    docstring).

    Parameters
    ----------
    t : array_like
        Uniformly spaced sample times [s], increasing.
    x : array_like
        The signal, same length (for a moment in N m the energies are in N^2 m^2 s).
    cut_rad_s : float
        Frequency between the bands [rad/s], > 0.
    window : (float, float), optional
        ``(start, end)`` [s]: the samples with ``start <= t < end`` (the last one included when
        ``end`` is the last time). Default: the whole record.

    Returns
    -------
    dict
        ``low`` and ``high`` [x^2 s] (their sum is ``total``, ``dt sum x_n^2``), ``total``,
        ``samples`` and the window actually used, ``start_s`` and ``end_s`` [s].

    Raises
    ------
    ConfigError
        When ``t`` and ``x`` differ in length, hold fewer than 2 samples or a value that is not
        finite, ``t`` is not uniformly spaced, ``cut_rad_s`` is not a finite number > 0, or the
        window is empty or inverted.
    """
    t = np.asarray(t, dtype=float).ravel()
    x = np.asarray(x, dtype=float).ravel()
    if t.size != x.size or t.size < 2:
        raise ConfigError(
            "x", f"must have as many samples as t, at least 2 (got {x.size} and {t.size})"
        )
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x))):
        raise ConfigError("x", "must be finite (a NaN or an infinity in the signal or the times)")
    dt = (t[-1] - t[0]) / (t.size - 1)
    if not dt > 0 or np.max(np.abs(np.diff(t) - dt)) > 1e-6 * dt:
        raise ConfigError("t", "must be increasing and uniformly spaced")
    number = isinstance(cut_rad_s, (int, float)) and not isinstance(cut_rad_s, bool)
    if not (number and math.isfinite(cut_rad_s) and cut_rad_s > 0):
        raise ConfigError("cut_rad_s", "must be a finite number > 0 [rad/s]", cut_rad_s)
    if window is not None:
        start, end = (float(v) for v in window)
        if not end > start:
            raise ConfigError("window", "must be (start, end) with end > start [s]", window)
        keep = (t >= start) & ((t < end) | (t == t[-1]) & (end >= t[-1]))
        t, x = t[keep], x[keep]
        if t.size < 2:
            raise ConfigError("window", "must hold at least 2 samples of the record [s]", window)
    coefficients = dct(x, type=2, norm="ortho")
    omega = math.pi * np.arange(x.size) / (x.size * dt)
    squares = coefficients**2 * dt
    high = float(np.sum(squares[omega >= cut_rad_s]))
    total = float(np.sum(x * x) * dt)
    return {
        "low": total - high,
        "high": high,
        "total": total,
        "samples": int(x.size),
        "start_s": float(t[0]),
        "end_s": float(t[-1]),
    }


def located_energy(result, split_s: float, cut_rad_s: float = CUT_RAD_S) -> dict:
    """Each channel's produced-moment energy by band and by window: transient and steady.

    Parameters
    ----------
    result : SimulationResult
        A logged run with the produced moments ``Mg_x``, ``Mg_y``, ``Mg_z`` [N m].
    split_s : float
        End of the transient window and start of the steady one [s] (the report: 2 T_c).
    cut_rad_s : float
        Frequency between the bands [rad/s].

    Returns
    -------
    dict
        ``{"cut_rad_s", "split_s", "channels": {channel: {"transient": {"low", "high"},
        "steady": {"low", "high"}}}}`` [N^2 m^2 s]; the four parts of a channel add up to its
        energy over the run (``dt sum M_n^2``).

    Raises
    ------
    ConfigError
        When ``split_s`` is not inside the run (:func:`band_energy`).
    """
    t = np.asarray(result.t, dtype=float)
    if not (isinstance(split_s, (int, float)) and t[0] < split_s < t[-1]):
        raise ConfigError("split_s", f"must lie inside the run ({t[0]:g}, {t[-1]:g}) [s]", split_s)
    channels = {}
    for channel, (_, _, moment, _) in CHANNELS.items():
        m = result[moment]
        parts = {}
        for name, window in (("transient", (t[0], split_s)), ("steady", (split_s, t[-1]))):
            e = band_energy(t, m, cut_rad_s, window)
            parts[name] = {"low": e["low"], "high": e["high"]}
        channels[channel] = parts
    return {"cut_rad_s": float(cut_rad_s), "split_s": float(split_s), "channels": channels}


def _located_point(job, scenario, split_s, cut_rad_s):
    _label, method, params = job
    outcome = simulate_quietly(scenario, cached_controller(method, scenario.vehicle, params))
    return located_energy(outcome.result, split_s, cut_rad_s) if outcome.ok else None


def located_runs(
    scenario,
    members: dict,
    split_s: float,
    cut_rad_s: float = CUT_RAD_S,
    workers: int | None = None,
) -> dict:
    """Each member flown on ``scenario`` with a log, its produced moments' :func:`located_energy`.

    Parameters
    ----------
    scenario : Scenario
        The scenario run (the paper's).
    members : dict
        ``{label: (method, params)}``.
    split_s : float
        End of the transient window [s].
    cut_rad_s : float
        Frequency between the bands [rad/s].
    workers : int, optional
        Processes (:func:`analysis.backends.parallel_map`).

    Returns
    -------
    dict
        ``{"split_s", "cut_rad_s", "members": {label: located energy, or None for a run that
        diverged}}``.
    """
    jobs = [(label, method, params) for label, (method, params) in members.items()]
    point = partial(_located_point, scenario=scenario, split_s=split_s, cut_rad_s=cut_rad_s)
    found = parallel_map(point, jobs, workers)
    return {
        "split_s": float(split_s),
        "cut_rad_s": float(cut_rad_s),
        "members": {label: row for (label, _, _), row in zip(jobs, found)},
    }
