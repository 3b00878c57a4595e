"""The convergence criterion of the simulated margins, and how far a run is from its threshold.

A run of a perturbed loop converges (:func:`converges`) when no surface is saturated (deflection
or rate) in its second half and the peak body rate of the judged channel over the last quarter,
``peak_last`` (:func:`residual_rate`), is at most one of three thresholds: its peak over the
quarter before, ``floor`` times its peak over the whole run, or :data:`RESIDUAL_FACTOR` times the
unperturbed loop's residual (the module docstring of :mod:`analysis.simulated_margins` says why).

A bisection decides its margin on the runs at the ends of its final bracket. A run's *slack*
(:func:`criterion_slack`) is the relative change of ``peak_last`` that would flip its decision:
the largest threshold over ``peak_last``, minus 1. A margin one of whose bracket ends has a slack
below :data:`NEAR_THRESHOLD` in magnitude is *decided near the threshold*
(:func:`near_threshold`): a change too small to matter otherwise could flip that decision and move
the margin by more than the bisection's tolerance, so the margin is resolved only to the
criterion's run-to-run sensitivity. A run judged in every channel (:func:`least_slack`) is also
decided within that sensitivity when the channel that decides it moves at rounding level only
(:data:`ROUNDING_LEVEL`): that channel's slack follows the rounding of the others' motion, and
moves by up to 1.9 when a design parameter changes by 1e-8.
"""

from __future__ import annotations

import math

import numpy as np

_RATES = ("p", "q", "r")

#: a perturbed loop whose residual oscillation stays within this factor of the unperturbed one's
#: converges
RESIDUAL_FACTOR = 2.0
#: a margin is decided near the criterion's threshold (:func:`near_threshold`) when a run at an
#: end of its final bracket has a slack (:func:`criterion_slack`) of magnitude below this fraction.
#: Measured on the report's margins (ideal computer, and realistic computer per channel and all
#: channels): the 112 end runs of the 56 brackets with two ends, flown again with the excitation
#: changed by 1e-8 or 1e-6 of itself or the pitch command by 1e-8 deg, moved a slack by at most
#: 3.6e-6 (6e-8 for the changes of 1e-8) and flipped none of the 336 decisions; a change of 1e-8
#: of lpv_ref9's gamma moved none of its nine per-channel margins. The ends of the 36 margins that
#: agree with their linear reference within tolerance are no nearer than 3.0e-4. 1e-4 lies
#: between: about 30 times the largest change measured, below every margin the linear reference
#: confirms. (At 5 %, 70 of the 101 margins would be marked: a bracket narrowed to the tolerance
#: on a smooth slack curve has both ends near 0 whatever the margin's resolution.)
NEAR_THRESHOLD = 1e-4
#: a channel whose peak body rate over a run is below this fraction of the largest channel's moves
#: at rounding level only: with the pitch channel excited and the others at rest, the roll and yaw
#: rates of the realistic-computer runs peak at 2e-20 to 8e-14 of pitch's. Such a channel's slack
#: is not resolved: a change of 1e-8 of a design parameter moved it by 0.01 (lqr) to 1.9
#: (lpv_ref9), and the all-channel delay margin by up to 6.6 ms (lpv_ref9; :func:`least_slack`)
ROUNDING_LEVEL = 1e-9


def residual_rate(result, channel: int) -> float:
    """Peak body rate of ``channel`` over the last quarter of a run [rad/s].

    Parameters
    ----------
    result : nonlinear.result.SimResult
        A completed run (body rates ``p``, ``q``, ``r`` [rad/s]).
    channel : int
        Channel index (0 roll, 1 pitch, 2 yaw).

    Returns
    -------
    float
    """
    rate = np.abs(result[_RATES[channel]])
    return float(rate[rate.size - rate.size // 4 :].max())


def _thresholds(result, channel: int, floor: float, residual: float):
    """Whether a surface saturates in the second half of a run, its residual :func:`residual_rate`
    and the three thresholds of :func:`converges` (the previous quarter's peak, ``floor`` times the
    run's peak, :data:`RESIDUAL_FACTOR` times ``residual``) [rad/s]."""
    rate = np.abs(result[_RATES[channel]])
    n = rate.size
    saturated = any(np.any(result[flag][n // 2 :] != 0.0) for flag in ("sat_a", "sat_e", "sat_r"))
    thresholds = (
        float(rate[n - n // 2 : n - n // 4].max()),
        floor * float(rate.max()),
        RESIDUAL_FACTOR * residual,
    )
    return saturated, residual_rate(result, channel), thresholds


def converges(result, channel: int, floor: float, residual: float = 0.0) -> bool:
    """The convergence criterion of the module docstring on one completed run.

    Parameters
    ----------
    result : nonlinear.result.SimResult
        A completed run (body rates and saturation flags ``sat_a``, ``sat_e``, ``sat_r``).
    channel : int
        Index of the perturbed channel (0 roll, 1 pitch, 2 yaw).
    floor, residual : float
        :attr:`analysis.simulated_margins.MarginSpec.floor`; the unperturbed loop's
        :func:`residual_rate` [rad/s] (0: not compared).

    Returns
    -------
    bool
    """
    saturated, peak_last, thresholds = _thresholds(result, channel, floor, residual)
    if saturated:
        return False  # a saturated limit cycle, not a converging loop
    return any(peak_last <= threshold for threshold in thresholds)


def criterion_slack(result, channel: int, floor: float, residual: float = 0.0) -> float | None:
    """How far a run is from the threshold of :func:`converges`: the largest of its three
    thresholds over its residual ``peak_last`` (:func:`residual_rate`), minus 1.

    Computed as ``(largest threshold - peak_last) / peak_last``, whose sign is that of the
    comparison: ``slack >= 0`` exactly when the run converges by the rate tests. ``|slack|`` is
    the relative change of ``peak_last`` (or of the thresholds) that would flip the decision.

    Parameters
    ----------
    result : nonlinear.result.SimResult or None
        A completed run, as :func:`converges`; None for a failed run (diverged, or stopped by the
        rate guard).
    channel : int
        Index of the judged channel (0 roll, 1 pitch, 2 yaw).
    floor, residual : float
        As :func:`converges` (``residual`` [rad/s]).

    Returns
    -------
    float or None
        The slack [-]: >= 0 for a run that converges, < 0 for one that does not with no surface
        saturated, ``inf`` when ``peak_last`` is 0 (converged at any threshold); None for a failed
        run or one with a surface saturated in its second half: such a run does not converge,
        decided by that fact and not by a threshold, so it has no slack.
    """
    if result is None:
        return None
    saturated, peak_last, thresholds = _thresholds(result, channel, floor, residual)
    if saturated:
        return None
    if peak_last == 0.0:
        return math.inf
    return (max(thresholds) - peak_last) / peak_last


def near_threshold(slacks) -> bool:
    """Whether a margin is decided near the criterion's threshold: some end of its final bracket
    has a known slack (:func:`criterion_slack`) of magnitude below :data:`NEAR_THRESHOLD`.

    Parameters
    ----------
    slacks : sequence of (float or None)
        The slacks of the bracket's ends (None: no slack, a saturated or failed run or no run).

    Returns
    -------
    bool
    """
    return any(s is not None and abs(s) < NEAR_THRESHOLD for s in slacks)


def least_slack(result, floor: float, residuals) -> tuple[float | None, bool]:
    """The slack of a run judged in every channel (it converges when all three do), and whether
    the channel that decides it moves at rounding level only.

    Parameters
    ----------
    result : nonlinear.result.SimResult or None
        A completed run; None for a failed one.
    floor : float
        As :func:`converges`.
    residuals : sequence of 3 float
        Each channel's unperturbed residual [rad/s].

    Returns
    -------
    slack : float or None
        The least of the three channels' :func:`criterion_slack` (None when any has none: the
        saturation flags are the run's, not a channel's).
    rounding_level : bool
        Whether the channel of that least slack has a peak body rate over the run below
        :data:`ROUNDING_LEVEL` times the largest channel's (its rates are the rounding of the
        others' motion, and its slack is not resolved) and decides the run: not when a channel
        with real motion fails too. False for a run without slack.
    """
    slacks = [criterion_slack(result, i, floor, residuals[i]) for i in range(3)]
    if None in slacks:
        return None, False
    peaks = [float(np.abs(result[rate]).max()) for rate in _RATES]
    rounding = [peak < ROUNDING_LEVEL * max(peaks) for peak in peaks]
    least = min(slacks)
    moving = [s for s, r in zip(slacks, rounding) if not r]
    # a run that fails in a channel with real motion is decided there, whatever the others do
    decided_by_rounding = rounding[slacks.index(least)] and (least >= 0 or min(moving) >= 0)
    return least, decided_by_rounding
