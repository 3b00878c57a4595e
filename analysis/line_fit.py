"""Stepped-sine line fits and -3 dB crossings: the estimation half of :mod:`analysis.bandwidth`.

A window of whole periods is fitted by least squares on the sine and cosine of each excitation
line and a constant; the residual's amplitude in the frequency bins next to a line is that line's
noise. From the fitted ``G = M/d`` per line come the input sensitivity ``S = 1 + G`` and the
complementary sensitivity ``T = -G``, their signal-to-noise ratios and 95 % intervals, and the
-3 dB crossings over the measurable points (the definitions are in :mod:`analysis.bandwidth`).

A crossing is bracketed by two neighbouring measurable grid points and found on the fit of the
measured points around it: the polynomial in log frequency through the gains in dB of the bracket
and of its measurable neighbours on either side (a cubic through four points where they are
measurable). A straight line between the two bracketing points alone is off by the gain's
curvature: on LQR's pitch S with 10 points over 5-300 rad/s that was 2.5 % against the linear
loop, the fit 0.003 % (tests/analysis/test_bandwidth.py).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

#: the -3 dB level, 10^(-3/20) (as python-control's ``bandwidth``)
LEVEL_3DB = 10.0 ** (-3.0 / 20.0)
#: smallest signal-to-noise ratio of a measurable point (1-sigma gain error below 7 %)
SNR_MIN = 10.0
#: two-sided 95 % normal quantile of the gain interval
Z_95 = 1.959963984540054
#: neighbouring frequency bins on each side of a line used for its noise
NOISE_BINS = 3


def regressors(t: np.ndarray, freqs) -> np.ndarray:
    """The fit's regressors: ``sin(w t)``, ``cos(w t)`` of each line, then a constant.

    Parameters
    ----------
    t : ndarray
        Sample times [s], shape (n,).
    freqs : sequence of float
        The lines [rad/s].

    Returns
    -------
    ndarray
        Shape (n, 2 len(freqs) + 1): columns sin, cos of each line in order, then ones.
    """
    columns = [f(w * t) for w in freqs for f in (np.sin, np.cos)]
    return np.column_stack(columns + [np.ones_like(t)])


def least_squares(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Least-squares coefficients of ``Y ~ X b``, by the normal equations.

    The regressors (sines and cosines over whole periods of the lowest line, a constant) are close
    to orthogonal, so the Gram matrix is well conditioned, and this is some hundred times faster
    than an SVD solve.

    Parameters
    ----------
    X : ndarray
        Regressors, shape (n, m) (:func:`regressors`).
    Y : ndarray
        Signals, shape (n,) or (n, k).

    Returns
    -------
    ndarray
        Coefficients, shape (m,) or (m, k), in the unit of ``Y``.
    """
    return np.linalg.solve(X.T @ X, X.T @ Y)


def complex_amplitudes(coef: np.ndarray, n_lines: int) -> np.ndarray:
    """The complex amplitude of each line.

    From ``a sin(w t) + b cos(w t) = Re{(b - j a) e^(j w t)}``.

    Parameters
    ----------
    coef : ndarray
        Coefficients of :func:`least_squares` on :func:`regressors` (sin, cos per line first).
    n_lines : int
        Lines to convert.

    Returns
    -------
    ndarray of complex
        ``b - j a`` per line, shape (n_lines,) or (n_lines, k), in the unit of the signal.
    """
    return np.array([coef[2 * k + 1] - 1j * coef[2 * k] for k in range(n_lines)])


def line_noise(t: np.ndarray, residual: np.ndarray, line: float, lines, window_s: float) -> float:
    """RMS amplitude of ``residual`` in the bins next to ``line`` [unit of the residual].

    Parameters
    ----------
    t, residual : ndarray
        The fitted window and the fit's residual.
    line : float
        The excitation line [rad/s].
    lines : sequence of float
        Every line of the run (bins within half a bin of one are left out).
    window_s : float
        Window length [s]; a bin is ``2 pi / window_s`` wide.

    Returns
    -------
    float
        The noise amplitude [unit of the residual].
    """
    spacing = 2.0 * math.pi / window_s
    bins = [line + j * spacing for j in range(-NOISE_BINS, NOISE_BINS + 1) if j != 0]
    bins = [
        w
        for w in bins
        if w > 0.5 * spacing and all(abs(w - other) > 0.5 * spacing for other in lines)
    ]
    coef = least_squares(regressors(t, bins), residual)
    amplitudes = np.abs(complex_amplitudes(coef, len(bins)))
    return float(np.sqrt(np.mean(amplitudes**2)))


def _crossing(freqs, gains, points, j: int, level: float) -> float:
    """Frequency where the gain crosses ``level`` between the measurable points ``points[j]`` and
    ``points[j + 1]`` (neighbouring grid points), on the polynomial in log w through the gains in
    dB of those two and of their measurable neighbours (up to four points)."""
    from scipy.optimize import brentq

    k0, k1 = points[j], points[j + 1]
    measurable = set(points)
    ks = [k for k in (k0 - 1, k0, k1, k1 + 1) if k in measurable]
    x = np.log(np.asarray([freqs[k] for k in ks], dtype=float))
    y = 20.0 * np.log10(np.asarray([gains[k] for k in ks], dtype=float))
    fit = np.polynomial.Polynomial.fit(x, y, len(ks) - 1)
    target = 20.0 * math.log10(level)
    lo, hi = math.log(freqs[k0]), math.log(freqs[k1])
    if (fit(lo) - target) * (fit(hi) - target) > 0.0:  # rounding at an end exactly on the level
        return float(freqs[k0] if abs(fit(lo) - target) <= abs(fit(hi) - target) else freqs[k1])
    return math.exp(brentq(lambda v: fit(v) - target, lo, hi, xtol=1e-12))


def _bracketed(freqs, gains, points, j: int, level: float) -> tuple[float | None, str]:
    k0, k1 = points[j], points[j + 1]
    if k1 != k0 + 1:
        return None, (
            f"crosses -3 dB between {freqs[k0]:.4g} and {freqs[k1]:.4g} rad/s, across "
            f"{k1 - k0 - 1} point(s) that are not measurable"
        )
    return _crossing(freqs, gains, points, j, level), ""


def first_upward_crossing(
    freqs, gains, measurable, level: float = LEVEL_3DB
) -> tuple[float | None, str]:
    """First crossing of ``level`` from below, over the measurable points only, and only between
    neighbouring grid points (a crossing whose bracket spans a point that is not measurable is not
    reported as a number), on the fit of the measured points around the bracket.

    Parameters
    ----------
    freqs : ndarray
        Increasing frequencies [rad/s].
    gains : ndarray
        Gains there [-] (None or NaN where not measurable).
    measurable : ndarray of bool
        Which points count.
    level : float, optional
        The level crossed [-] (default -3 dB).

    Returns
    -------
    frequency : float or None
        [rad/s]; None when not bracketed by measurable points.
    note : str
        Empty when found; else why (``"above -3 dB from the lowest measurable point (x rad/s)"``,
        ``"below -3 dB up to the highest measurable point (x rad/s)"``, ``"no measurable point"``).
    """
    points = [k for k, ok in enumerate(measurable) if ok]
    if not points:
        return None, "no measurable point"
    if gains[points[0]] >= level:
        return None, f"above -3 dB from the lowest measurable point ({freqs[points[0]]:.4g} rad/s)"
    for j, (k0, k1) in enumerate(itertools.pairwise(points)):
        if gains[k0] < level <= gains[k1]:
            return _bracketed(freqs, gains, points, j, level)
    return None, f"below -3 dB up to the highest measurable point ({freqs[points[-1]]:.4g} rad/s)"


def last_downward_crossing(
    freqs, gains, measurable, level: float = LEVEL_3DB
) -> tuple[float | None, str]:
    """Last crossing of ``level`` from above, over the measurable points only (see
    :func:`first_upward_crossing` for the returned note).

    Parameters
    ----------
    freqs, gains, measurable, level
        As for :func:`first_upward_crossing`.

    Returns
    -------
    frequency, note : float or None, str
        As for :func:`first_upward_crossing`.
    """
    points = [k for k, ok in enumerate(measurable) if ok]
    if not points:
        return None, "no measurable point"
    if gains[points[-1]] >= level:
        return (
            None,
            f"above -3 dB up to the highest measurable point ({freqs[points[-1]]:.4g} rad/s)",
        )
    for j in reversed(range(len(points) - 1)):
        k0, k1 = points[j], points[j + 1]
        if gains[k0] >= level > gains[k1]:
            return _bracketed(freqs, gains, points, j, level)
    return None, f"below -3 dB from the lowest measurable point ({freqs[points[0]]:.4g} rad/s)"


def gain_points(G: np.ndarray, noise_rel: np.ndarray, which: str, snr_min: float) -> dict:
    """Gain, phase, signal-to-noise ratio and 95 % interval of S = 1 + G or T = -G per point.

    Not measurable points (ratio below ``snr_min``) have ``gain``, ``phase_deg`` and ``interval``
    None; their ``snr`` is kept.

    Parameters
    ----------
    G : ndarray
        Measured M/d per line (complex).
    noise_rel : ndarray
        Noise amplitude relative to |d| per line [-].
    which : {"S", "T"}
        The map: ``S = 1 + G`` or ``T = -G``.
    snr_min : float
        Least signal-to-noise ratio of a measurable point [-].

    Returns
    -------
    dict
        Lists ``gain``, ``phase_deg``, ``snr``, ``interval`` and ``measurable``, one entry per
        point.
    """
    X = 1.0 + G if which == "S" else -G
    gain = np.abs(X)
    snr = gain / noise_rel
    half = Z_95 * noise_rel / math.sqrt(2.0)
    ok = snr >= snr_min
    return {
        "gain": [float(g) if m else None for g, m in zip(gain, ok)],
        "phase_deg": [float(np.degrees(np.angle(x))) if m else None for x, m in zip(X, ok)],
        "snr": [float(s) for s in snr],
        "interval": [
            [float(max(0.0, g - h)), float(g + h)] if m else None for g, h, m in zip(gain, half, ok)
        ],
        "measurable": [bool(m) for m in ok],
        "_gain": gain,
    }


def channel_summary(freqs, G, noise_rel, saturated, snr_min: float) -> dict:
    """One channel at one amplitude: S and T points and the two bandwidths.

    Parameters
    ----------
    freqs : ndarray
        The channel's lines [rad/s].
    G : ndarray
        Measured M/d per line (complex).
    noise_rel : ndarray
        Noise amplitude relative to |d| per line [-].
    saturated : ndarray of bool
        Whether a surface saturated in each line's window.
    snr_min : float
        Least signal-to-noise ratio of a measurable point [-].

    Returns
    -------
    dict
        ``S`` and ``T`` (:func:`gain_points`), ``omega_B_rad_s``, ``omega_BT_rad_s`` and their
        notes.
    """
    S, T = gain_points(G, noise_rel, "S", snr_min), gain_points(G, noise_rel, "T", snr_min)
    w_B, note_B = first_upward_crossing(freqs, S.pop("_gain"), S["measurable"])
    w_BT, note_BT = last_downward_crossing(freqs, T.pop("_gain"), T["measurable"])
    return {
        "frequencies_rad_s": [float(f) for f in freqs],
        "S": S,
        "T": T,
        "omega_B_rad_s": w_B,
        "omega_B_note": note_B,
        "omega_BT_rad_s": w_BT,
        "omega_BT_note": note_BT,
        "saturated": [bool(s) for s in saturated],
    }
