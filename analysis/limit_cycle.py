"""Detection of a sustained oscillation (a limit cycle) in a logged signal.

A signal is in a limit cycle over a window when, after its slow part is removed, it oscillates
about zero with a consistent period and an amplitude that neither dies out nor stays below a
stated floor. The detector's thresholds (all keyword arguments of :func:`detect_limit_cycle`,
defaults below):

* window: the last half of the run (:data:`WINDOW_FRACTION`), so a transient does not count;
* slow part: a linear trend is removed, and, when ``highpass_hz`` is given, everything below it
  (a zero-phase 2nd-order Butterworth high-pass): a *forced* response at the reference's or the
  disturbance's frequency is not a limit cycle. :func:`surface_limit_cycles` uses
  :data:`FORCED_BAND_HZ`, above the paper scenario's reference and disturbance lines
  (0.6-1 rad/s, below 0.2 Hz);
* cycles: upward zero crossings with a hysteresis of :data:`HYSTERESIS` times the rms (a crossing
  counts only once the signal has been below ``-h`` and then reaches ``+h``); at least
  :data:`MIN_CYCLES` whole cycles in the window;
* periodic: the relative spread (standard deviation over mean) of the cycles' periods at most
  :data:`PERIOD_SPREAD_MAX`;
* sustained: the median amplitude of the last third of the cycles at least
  :data:`DECAY_RATIO_MIN` times that of the first third (a decaying oscillation is not a limit
  cycle), and the median amplitude at least ``amplitude_floor``.

The frequency is the number of whole cycles over the time between the first and the last counted
crossing; the amplitude is the median over the cycles of half the peak-to-peak of the filtered
signal. The fractions of time at a limit count the window's samples whose rate (or position) is
within ``limit_tolerance`` (relative) of its limit, or those the simulator flagged.

Validation (tests/analysis/test_limit_cycle.py): a sinusoid in noise (frequency within 1 %), a
decaying and a settled run (no detection), and an ideal relay around ``K/(s(s+1)(s+2))``, whose
frequency the describing function predicts (the known answer, within 5 %).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy import signal as _signal

from safeio.errors import ConfigError

__all__ = ["LimitCycle", "detect_limit_cycle", "surface_limit_cycles", "describe",
           "WINDOW_FRACTION", "FORCED_BAND_HZ", "HYSTERESIS", "MIN_CYCLES", "PERIOD_SPREAD_MAX",
           "DECAY_RATIO_MIN", "LIMIT_TOLERANCE", "SURFACES"]

#: default window: the last this fraction of the run [-]
WINDOW_FRACTION = 0.5
#: high-pass corner of :func:`surface_limit_cycles` [Hz]: slower motion is the forced response
FORCED_BAND_HZ = 1.0
#: hysteresis of the zero-crossing count, in units of the filtered signal's rms [-]
HYSTERESIS = 0.5
#: fewest whole cycles in the window for a detection [-]
MIN_CYCLES = 5
#: largest relative spread (std / mean) of the cycles' periods of a periodic signal [-]
PERIOD_SPREAD_MAX = 0.25
#: smallest ratio of the late cycles' amplitude to the early cycles' of a sustained one [-]
DECAY_RATIO_MIN = 0.7
#: relative distance to a limit within which a sample counts as at the limit [-]
LIMIT_TOLERANCE = 0.05
#: the control surfaces of a run: ``{channel: (deflection, deflection rate, rate-limiter flag)}``
SURFACES = {"roll": ("delta2_a", "delta2_a_dot", "rate_sat_a"),
            "pitch": ("delta2_e", "delta2_e_dot", "rate_sat_e"),
            "yaw": ("delta2_r", "delta2_r_dot", "rate_sat_r")}


@dataclass(frozen=True)
class LimitCycle:
    """A detected limit cycle.

    Attributes
    ----------
    frequency_hz : float
        Its frequency [Hz].
    amplitude : float
        Median half peak-to-peak of the filtered signal over the cycles [signal's unit].
    cycles : int
        Whole cycles counted in the window [-].
    period_spread : float
        Standard deviation over mean of the cycles' periods [-].
    decay_ratio : float
        Median amplitude of the last third of the cycles over that of the first third [-].
    fraction_at_rate_limit : float or None
        Fraction of the window's time at the rate limit [-] (``None``: no rate or limit given).
    fraction_at_position_limit : float or None
        Fraction of the window's time at the position limit [-] (``None``: no limit given).
    window_s : tuple of float
        The window examined ``(t0, t1)`` [s].
    """

    frequency_hz: float
    amplitude: float
    cycles: int
    period_spread: float
    decay_ratio: float
    fraction_at_rate_limit: float | None
    fraction_at_position_limit: float | None
    window_s: tuple[float, float]

    def as_dict(self) -> dict:
        """JSON-ready fields.

        Returns
        -------
        dict
            The attributes by name.
        """
        out = asdict(self)
        out["window_s"] = list(self.window_s)
        return out


def _array(values, name: str, n: int | None = None) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    if a.ndim != 1 or a.size < 2:
        raise ConfigError(name, "must be a 1-D array of at least 2 samples", f"shape {a.shape}")
    if n is not None and a.size != n:
        raise ConfigError(name, f"must have the {n} samples of t", f"{a.size} samples")
    if not np.all(np.isfinite(a)):
        raise ConfigError(name, "must be finite (no NaN or infinity)")
    return a


def _positive(value, name: str, allow_zero: bool = False) -> float:
    ok = isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)
    v = float(value) if ok else math.nan
    if not (math.isfinite(v) and (v >= 0.0 if allow_zero else v > 0.0)):
        raise ConfigError(name, "must be a finite number " + (">= 0" if allow_zero else "> 0"), value)
    return v


def _window(t: np.ndarray, window) -> tuple[float, float]:
    if window is None:
        return float(t[0] + (1.0 - WINDOW_FRACTION) * (t[-1] - t[0])), float(t[-1])
    try:
        t0, t1 = (float(w) for w in window)
    except (TypeError, ValueError):
        raise ConfigError("window", "must be a pair (t0, t1) of times [s]", window) from None
    if not (math.isfinite(t0) and math.isfinite(t1) and t[0] <= t0 < t1 <= t[-1]):
        raise ConfigError("window", f"must satisfy {t[0]:g} <= t0 < t1 <= {t[-1]:g} s", window)
    return t0, t1


def _filtered(t: np.ndarray, x: np.ndarray, highpass_hz: float | None) -> np.ndarray:
    """The window's signal on its own uniform grid without its slow part."""
    x = _signal.detrend(x, type="linear")
    if highpass_hz is None:
        return x
    fs = 1.0 / float(np.median(np.diff(t)))
    if not highpass_hz < 0.5 * fs:
        raise ConfigError("highpass_hz", f"must be below the Nyquist frequency {0.5 * fs:g} Hz", highpass_hz)
    sos = _signal.butter(2, highpass_hz, btype="highpass", fs=fs, output="sos")
    return _signal.sosfiltfilt(sos, x)


def _upward_crossings(t: np.ndarray, x: np.ndarray, h: float) -> np.ndarray:
    """Times of the upward zero crossings of ``x`` that follow a visit below ``-h`` and reach
    ``+h`` (linear interpolation of the last sign change before ``+h`` is reached)."""
    times = []
    armed = False
    last_below = -1
    for k in range(x.size):
        if x[k] <= -h:
            armed = True
        if x[k] < 0.0:
            last_below = k
        elif armed and x[k] >= h and last_below >= 0:
            j = last_below
            frac = -x[j] / (x[j + 1] - x[j])
            times.append(t[j] + frac * (t[j + 1] - t[j]))
            armed = False
    return np.asarray(times)


def _fraction_at(t: np.ndarray, flags: np.ndarray) -> float:
    """Time-weighted fraction of samples flagged (trapezoidal weights)."""
    w = np.zeros_like(t)
    dt = np.diff(t)
    w[:-1] += 0.5 * dt
    w[1:] += 0.5 * dt
    return float(np.sum(w * flags) / np.sum(w))


def detect_limit_cycle(t, signal, *, rate=None, rate_limit: float | None = None,
                       position_limit: float | None = None, at_rate_limit=None, window=None,
                       amplitude_floor: float = 0.0, highpass_hz: float | None = None,
                       min_cycles: int = MIN_CYCLES, period_spread_max: float = PERIOD_SPREAD_MAX,
                       decay_ratio_min: float = DECAY_RATIO_MIN,
                       limit_tolerance: float = LIMIT_TOLERANCE) -> LimitCycle | None:
    """The limit cycle of ``signal`` over a window, or ``None`` when there is none.

    Parameters
    ----------
    t : array_like of float
        Sample times, strictly increasing [s].
    signal : array_like of float
        The signal examined, one value per sample [any unit].
    rate : array_like of float, optional
        Its rate of change (e.g. a surface's deflection rate) [unit/s], for the fraction of time
        at ``rate_limit``.
    rate_limit : float, optional
        The rate limit (> 0) [unit/s].
    position_limit : float, optional
        The position limit of ``signal`` (> 0) [signal's unit].
    at_rate_limit : array_like of bool, optional
        The simulator's own rate-limiter flag per sample; used for the rate fraction instead of
        ``rate`` and ``rate_limit``.
    window : tuple of float, optional
        ``(t0, t1)`` examined [s] (default the last :data:`WINDOW_FRACTION` of the run).
    amplitude_floor : float, optional
        Smallest amplitude of a limit cycle (>= 0) [signal's unit].
    highpass_hz : float, optional
        Corner of the high-pass that removes the forced response [Hz] (default none: only the
        linear trend is removed).
    min_cycles : int, optional
        Fewest whole cycles (>= 2).
    period_spread_max : float, optional
        Largest std / mean of the periods (> 0) [-].
    decay_ratio_min : float, optional
        Smallest late / early amplitude ratio (> 0) [-].
    limit_tolerance : float, optional
        Relative distance to a limit counted as at the limit (in [0, 1)) [-].

    Returns
    -------
    LimitCycle or None
        The limit cycle, or ``None`` when the window has too few cycles, their periods are not
        consistent, their amplitude decays or stays below ``amplitude_floor``.

    Raises
    ------
    ConfigError
        An array that is not 1-D, finite or of the length of ``t``; ``t`` not strictly
        increasing; a window outside the run; a threshold out of its range.
    """
    t = _array(t, "t")
    if not np.all(np.diff(t) > 0.0):
        raise ConfigError("t", "must be strictly increasing")
    x = _array(signal, "signal", t.size)
    floor = _positive(amplitude_floor, "amplitude_floor", allow_zero=True)
    if isinstance(min_cycles, bool) or not isinstance(min_cycles, (int, np.integer)) or min_cycles < 2:
        raise ConfigError("min_cycles", "must be an integer >= 2", min_cycles)
    spread_max = _positive(period_spread_max, "period_spread_max")
    decay_min = _positive(decay_ratio_min, "decay_ratio_min")
    tol = _positive(limit_tolerance, "limit_tolerance", allow_zero=True)
    if tol >= 1.0:
        raise ConfigError("limit_tolerance", "must be in [0, 1)", limit_tolerance)
    hp = None if highpass_hz is None else _positive(highpass_hz, "highpass_hz")
    t0, t1 = _window(t, window)
    inside = (t >= t0) & (t <= t1)
    if np.count_nonzero(inside) < 16:
        raise ConfigError("window", "must hold at least 16 samples", (t0, t1))
    tw = t[inside]

    rate_fraction = None
    if at_rate_limit is not None:
        flags = _array(at_rate_limit, "at_rate_limit", t.size)[inside] > 0.5
        rate_fraction = _fraction_at(tw, flags)
    elif rate is not None and rate_limit is not None:
        r = _array(rate, "rate", t.size)[inside]
        limit = _positive(rate_limit, "rate_limit")
        rate_fraction = _fraction_at(tw, np.abs(r) >= (1.0 - tol) * limit)
    position_fraction = None
    if position_limit is not None:
        limit = _positive(position_limit, "position_limit")
        position_fraction = _fraction_at(tw, np.abs(x[inside]) >= (1.0 - tol) * limit)

    xf = _filtered(tw, x[inside], hp)
    rms = float(np.sqrt(np.mean(xf * xf)))
    if rms == 0.0:
        return None
    crossings = _upward_crossings(tw, xf, HYSTERESIS * rms)
    cycles = crossings.size - 1
    if cycles < min_cycles:
        return None
    periods = np.diff(crossings)
    spread = float(np.std(periods) / np.mean(periods))
    if spread > spread_max:
        return None
    amplitudes = np.array([0.5 * np.ptp(xf[(tw >= a) & (tw <= b)]) for a, b in zip(crossings, crossings[1:])])
    third = max(1, cycles // 3)
    early, late = float(np.median(amplitudes[:third])), float(np.median(amplitudes[-third:]))
    decay = late / early if early > 0.0 else 0.0
    amplitude = float(np.median(amplitudes))
    if decay < decay_min or amplitude < floor:
        return None
    frequency = cycles / float(crossings[-1] - crossings[0])
    return LimitCycle(frequency, amplitude, int(cycles), spread, decay, rate_fraction, position_fraction,
                      (t0, t1))


def surface_limit_cycles(result, *, window=None, rate_limit_rad_s: float | None = None,
                         position_limit_rad: float | None = None,
                         amplitude_floor_rad_s: float = math.radians(1.0),
                         highpass_hz: float = FORCED_BAND_HZ) -> dict:
    """The limit cycle of each control surface's deflection rate in a run.

    The rate is examined (it weights a fast oscillation above the slow forced motion); the
    fraction at the rate limit is the simulator's own rate-limiter flag when the run logs it.

    Parameters
    ----------
    result : nonlinear.result.SimResult
        A run logging the surfaces' deflections and rates (:data:`SURFACES`).
    window : tuple of float, optional
        ``(t0, t1)`` [s] (default the last half of the run).
    rate_limit_rad_s : float, optional
        The surfaces' rate limit [rad/s], for the fraction at it when the run logs no flag.
    position_limit_rad : float, optional
        The surfaces' deflection limit [rad].
    amplitude_floor_rad_s : float, optional
        Smallest rate amplitude of a limit cycle [rad/s] (default 1 deg/s).
    highpass_hz : float, optional
        Corner of the high-pass that removes the forced response [Hz].

    Returns
    -------
    dict
        ``{"roll"|"pitch"|"yaw": LimitCycle or None}``; the amplitude is the rate's [rad/s], the
        position fraction the deflection's.
    """
    out = {}
    names = set(result.names)
    for channel, (deflection, rate, flag) in SURFACES.items():
        t, r = result.t, result[rate]
        cycle = detect_limit_cycle(
            t, r, at_rate_limit=result[flag] if flag in names else None,
            rate=None if flag in names else r, rate_limit=rate_limit_rad_s, window=window,
            amplitude_floor=amplitude_floor_rad_s, highpass_hz=highpass_hz)
        if cycle is not None and position_limit_rad is not None:
            fraction = _position_fraction(t, result[deflection], position_limit_rad, cycle.window_s)
            cycle = LimitCycle(**{**asdict(cycle), "fraction_at_position_limit": fraction})
        out[channel] = cycle
    return out


def _position_fraction(t, x, limit: float, window) -> float:
    inside = (t >= window[0]) & (t <= window[1])
    return _fraction_at(t[inside], np.abs(x[inside]) >= (1.0 - LIMIT_TOLERANCE) * limit)


def describe(cycle: LimitCycle | None, amplitude_unit: str = "", amplitude_scale: float = 1.0) -> str:
    """One line for a report: ``"limit cycle at F Hz, amplitude A unit, x % at the rate limit"``
    or ``"none"``.

    Parameters
    ----------
    cycle : LimitCycle or None
        A detection.
    amplitude_unit : str, optional
        Unit shown after the amplitude.
    amplitude_scale : float, optional
        Factor from the amplitude's unit to the shown one (e.g. 180/pi for deg/s).

    Returns
    -------
    str
        The line.
    """
    if cycle is None:
        return "none"
    text = f"limit cycle at {cycle.frequency_hz:.1f} Hz, amplitude {cycle.amplitude * amplitude_scale:.3g}"
    text += f" {amplitude_unit}" if amplitude_unit else ""
    if cycle.fraction_at_rate_limit is not None:
        text += f", {100.0 * cycle.fraction_at_rate_limit:.0f} % at the rate limit"
    return text
