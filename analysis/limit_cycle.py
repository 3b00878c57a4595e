"""Detection of a sustained oscillation (a limit cycle) in a logged signal.

A signal is in a limit cycle over a window when, after its slow part is removed, its power is
concentrated in one narrow band (a consistent period), and that oscillation neither dies out nor
stays below a stated floor. The detector's thresholds (keyword arguments of
:func:`detect_limit_cycle`, defaults below):

* window: the last half of the run (:data:`WINDOW_FRACTION`), so a transient does not count;
* slow part: a linear trend is removed, and, when ``highpass_hz`` is given, everything below it
  (a zero-phase 2nd-order Butterworth high-pass): a *forced* response at the reference's or the
  disturbance's frequency is not a limit cycle. :func:`surface_limit_cycles` uses
  :data:`FORCED_BAND_HZ`, above the paper scenario's reference and disturbance lines
  (0.6-1 rad/s, below 0.2 Hz);
* spectrum: the periodogram of the window (Hann taper, zero-padded 8 times); its peak is searched
  above ``highpass_hz`` and above ``min_cycles / window length`` (at least :data:`MIN_CYCLES`
  whole cycles in the window); the *band* is the peak frequency ``f_p`` times
  ``[1 / (1 + BAND), 1 + BAND]`` (:data:`BAND`);
* periodic: the band holds at least :data:`CONCENTRATION_MIN` of the power, and at least
  :data:`EXCESS_MIN` times the band's share of the examined frequency range (what white noise
  would put there);
* sustained: the rms of the last third of the window at least :data:`DECAY_RATIO_MIN` times that
  of the first third (a decaying oscillation is not a limit cycle), and the amplitude at least
  ``amplitude_floor``.

The frequency is the power-weighted mean frequency of the band; the amplitude is that of the
band's sinusoid, ``sqrt(2 P_band)`` (``P_band`` the band's mean power). The fractions of time at a
limit count the window's samples whose rate (or position) is within ``limit_tolerance``
(relative) of its limit, or those the simulator flagged.

Validation (tests/analysis/test_limit_cycle.py): a sinusoid in noise (frequency within 1 %), a
decaying and a settled run and white noise (no detection), and an ideal relay around
``K/(s(s+1)(s+2))``, whose frequency the describing function predicts (the known answer, within
5 %).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy import signal as _signal

from safeio.errors import ConfigError

__all__ = [
    "AMPLITUDE_FLOOR_RAD",
    "BAND",
    "CONCENTRATION_MIN",
    "DECAY_RATIO_MIN",
    "EXCESS_MIN",
    "FORCED_BAND_HZ",
    "LIMIT_TOLERANCE",
    "MIN_CYCLES",
    "SURFACES",
    "WINDOW_FRACTION",
    "LimitCycle",
    "describe",
    "detect_limit_cycle",
    "surface_limit_cycles",
]

#: default window: the last this fraction of the run [-]
WINDOW_FRACTION = 0.5
#: high-pass corner of :func:`surface_limit_cycles` [Hz]: slower motion is the forced response
FORCED_BAND_HZ = 1.0
#: fewest whole cycles in the window for a detection [-]
MIN_CYCLES = 5
#: relative half-width of the band around the spectral peak [-]
BAND = 0.2
#: smallest share of the filtered signal's power in the band [-]
CONCENTRATION_MIN = 0.4
#: smallest ratio of that share to the band's share of the examined frequency range [-]
EXCESS_MIN = 10.0
#: smallest ratio of the last third's rms to the first third's of a sustained oscillation [-]
DECAY_RATIO_MIN = 0.7
#: smallest surface deflection amplitude of :func:`surface_limit_cycles` [rad] (0.05 deg)
AMPLITUDE_FLOOR_RAD = math.radians(0.05)
#: relative distance to a limit within which a sample counts as at the limit [-]
LIMIT_TOLERANCE = 0.05
#: the control surfaces of a run: ``{channel: (deflection, deflection rate, rate-limiter flag)}``
SURFACES = {
    "roll": ("delta2_a", "delta2_a_dot", "rate_sat_a"),
    "pitch": ("delta2_e", "delta2_e_dot", "rate_sat_e"),
    "yaw": ("delta2_r", "delta2_r_dot", "rate_sat_r"),
}


@dataclass(frozen=True)
class LimitCycle:
    """A detected limit cycle.

    Attributes
    ----------
    frequency_hz : float
        Its frequency: the power-weighted mean frequency of the band [Hz].
    amplitude : float
        Amplitude of the band's sinusoid, ``sqrt(2 P_band)`` [signal's unit].
    cycles : float
        Cycles in the window, frequency times window length [-].
    concentration : float
        Share of the filtered signal's power in the band [-].
    decay_ratio : float
        rms of the last third of the window over that of the first third [-].
    rate_peak : float or None
        Largest ``|rate|`` in the window [unit/s] (``None``: no rate given).
    fraction_at_rate_limit : float or None
        Fraction of the window's time at the rate limit [-] (``None``: no rate and limit, and no
        flag, given).
    fraction_at_position_limit : float or None
        Fraction of the window's time at the position limit [-] (``None``: no limit given).
    window_s : tuple of float
        The window examined ``(t0, t1)`` [s].
    """

    frequency_hz: float
    amplitude: float
    cycles: float
    concentration: float
    decay_ratio: float
    rate_peak: float | None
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


def _positive(value, name: str, allow_zero: bool = False, allow_inf: bool = False) -> float:
    ok = isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)
    v = float(value) if ok else math.nan
    finite = math.isfinite(v) or (allow_inf and v == math.inf)
    if not (finite and (v >= 0.0 if allow_zero else v > 0.0)):
        kind = "a number" if allow_inf else "a finite number"
        raise ConfigError(name, f"must be {kind} " + (">= 0" if allow_zero else "> 0"), value)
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
    """The window's signal on a uniform grid of its own span and size, without its slow part."""
    uniform = np.linspace(t[0], t[-1], t.size)
    if not np.allclose(t, uniform, rtol=0.0, atol=1e-6 * (t[-1] - t[0]) / t.size):
        x = np.interp(uniform, t, x)
    x = _signal.detrend(x, type="linear")
    if highpass_hz is None:
        return x
    fs = (t.size - 1) / float(t[-1] - t[0])
    if not highpass_hz < 0.5 * fs:
        raise ConfigError(
            "highpass_hz", f"must be below the Nyquist frequency {0.5 * fs:g} Hz", highpass_hz
        )
    sos = _signal.butter(2, highpass_hz, btype="highpass", fs=fs, output="sos")
    return _signal.sosfiltfilt(sos, x)


def _band(t: np.ndarray, x: np.ndarray, f_low: float, band: float) -> tuple[float, float, float]:
    """Frequency [Hz], share of the power and share of the frequency range ``[f_low, Nyquist]``
    of the band around the periodogram's peak above ``f_low``."""
    n = x.size
    dt = (t[-1] - t[0]) / (n - 1)
    power = np.abs(np.fft.rfft(x * np.hanning(n), 8 * n)) ** 2
    f = np.fft.rfftfreq(8 * n, dt)
    searched = f >= f_low
    if not np.any(searched[1:]):
        return math.nan, 0.0, 1.0
    peak = f[np.argmax(np.where(searched, power, -1.0))]
    inside = (f >= peak / (1.0 + band)) & (f <= peak * (1.0 + band))
    total = float(np.sum(power[1:]))
    share = float(np.sum(power[inside])) / total if total > 0.0 else 0.0
    frequency = float(np.sum(f[inside] * power[inside]) / np.sum(power[inside]))
    f_hi = min(peak * (1.0 + band), f[-1])
    range_share = (f_hi - max(peak / (1.0 + band), f_low)) / (f[-1] - f_low)
    return frequency, share, range_share


def _fraction_at(t: np.ndarray, flags: np.ndarray) -> float:
    """Time-weighted fraction of samples flagged (trapezoidal weights)."""
    w = np.zeros_like(t)
    dt = np.diff(t)
    w[:-1] += 0.5 * dt
    w[1:] += 0.5 * dt
    return float(np.sum(w * flags) / np.sum(w))


def detect_limit_cycle(
    t,
    signal,
    *,
    rate=None,
    rate_limit: float | None = None,
    position_limit: float | None = None,
    at_rate_limit=None,
    window=None,
    amplitude_floor: float = 0.0,
    highpass_hz: float | None = None,
    min_cycles: int = MIN_CYCLES,
    band: float = BAND,
    concentration_min: float = CONCENTRATION_MIN,
    excess_min: float = EXCESS_MIN,
    decay_ratio_min: float = DECAY_RATIO_MIN,
    limit_tolerance: float = LIMIT_TOLERANCE,
) -> LimitCycle | None:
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
        The rate limit (> 0; infinite: no limit) [unit/s].
    position_limit : float, optional
        The position limit of ``signal`` (> 0; infinite: no limit) [signal's unit].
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
    band : float, optional
        Relative half-width of the band around the spectral peak (> 0) [-].
    concentration_min : float, optional
        Smallest share of the power in the band (> 0) [-].
    excess_min : float, optional
        Smallest ratio of that share to the band's share of the examined range (> 0) [-].
    decay_ratio_min : float, optional
        Smallest late / early amplitude ratio (> 0) [-].
    limit_tolerance : float, optional
        Relative distance to a limit counted as at the limit (in [0, 1)) [-].

    Returns
    -------
    LimitCycle or None
        The limit cycle, or ``None`` when the window's power is not concentrated in one band
        (above ``min_cycles`` cycles per window), or the oscillation decays or stays below
        ``amplitude_floor``.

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
    if (
        isinstance(min_cycles, bool)
        or not isinstance(min_cycles, (int, np.integer))
        or min_cycles < 2
    ):
        raise ConfigError("min_cycles", "must be an integer >= 2", min_cycles)
    half_width = _positive(band, "band")
    concentration_floor = _positive(concentration_min, "concentration_min")
    excess_floor = _positive(excess_min, "excess_min")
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
    r = None if rate is None else _array(rate, "rate", t.size)[inside]
    r_limit = None if rate_limit is None else _positive(rate_limit, "rate_limit", allow_inf=True)
    rate_peak = None if r is None else float(np.max(np.abs(r)))
    if at_rate_limit is not None:
        flags = _array(at_rate_limit, "at_rate_limit", t.size)[inside] > 0.5
        rate_fraction = _fraction_at(tw, flags)
    elif r is not None and r_limit is not None:
        rate_fraction = _fraction_at(tw, np.abs(r) >= (1.0 - tol) * r_limit)
    position_fraction = None
    if position_limit is not None:
        limit = _positive(position_limit, "position_limit", allow_inf=True)
        position_fraction = _fraction_at(tw, np.abs(x[inside]) >= (1.0 - tol) * limit)

    xf = _filtered(tw, x[inside], hp)
    mean_power = float(np.mean(xf * xf))
    if mean_power == 0.0:
        return None
    f_low = max(hp or 0.0, min_cycles / (t1 - t0))
    frequency, share, range_share = _band(tw, xf, f_low, half_width)
    if not (share >= concentration_floor and share >= excess_floor * range_share):
        return None
    third = xf.size // 3
    early, late = float(np.mean(xf[:third] ** 2)), float(np.mean(xf[-third:] ** 2))
    decay = math.sqrt(late / early) if early > 0.0 else 0.0
    amplitude = math.sqrt(2.0 * share * mean_power)
    if decay < decay_min or amplitude < floor:
        return None
    return LimitCycle(
        frequency,
        amplitude,
        frequency * (t1 - t0),
        share,
        decay,
        rate_peak,
        rate_fraction,
        position_fraction,
        (t0, t1),
    )


def surface_limit_cycles(
    result,
    *,
    window=None,
    rate_limit_rad_s: float | None = None,
    position_limit_rad: float | None = None,
    amplitude_floor_rad: float = AMPLITUDE_FLOOR_RAD,
    highpass_hz: float = FORCED_BAND_HZ,
) -> dict:
    """The limit cycle of each control surface's deflection in a run.

    The fraction at the rate limit is the simulator's own rate-limiter flag when the run logs it
    (else the logged rate against ``rate_limit_rad_s``); ``rate_peak`` is the largest logged
    deflection rate in the window.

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
    amplitude_floor_rad : float, optional
        Smallest deflection amplitude of a limit cycle [rad] (default
        :data:`AMPLITUDE_FLOOR_RAD`).
    highpass_hz : float, optional
        Corner of the high-pass that removes the forced response [Hz].

    Returns
    -------
    dict
        ``{"roll"|"pitch"|"yaw": LimitCycle or None}``; amplitude in rad, ``rate_peak`` in rad/s.
    """
    out = {}
    names = set(result.names)
    for channel, (deflection, rate, flag) in SURFACES.items():
        out[channel] = detect_limit_cycle(
            result.t,
            result[deflection],
            rate=result[rate],
            rate_limit=rate_limit_rad_s,
            at_rate_limit=result[flag] if flag in names else None,
            position_limit=position_limit_rad,
            window=window,
            amplitude_floor=amplitude_floor_rad,
            highpass_hz=highpass_hz,
        )
    return out


def describe(
    cycle: LimitCycle | None, amplitude_unit: str = "", amplitude_scale: float = 1.0
) -> str:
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
    text = (
        f"limit cycle at {cycle.frequency_hz:.1f} Hz, amplitude "
        f"{cycle.amplitude * amplitude_scale:.3g}"
    )
    text += f" {amplitude_unit}" if amplitude_unit else ""
    if cycle.rate_peak is not None:
        text += f", peak rate {cycle.rate_peak * amplitude_scale:.3g} {amplitude_unit}/s".replace(
            " /s", "/s"
        )
    if cycle.fraction_at_rate_limit is not None:
        text += f", {100.0 * cycle.fraction_at_rate_limit:.0f} % at the rate limit"
    return text
