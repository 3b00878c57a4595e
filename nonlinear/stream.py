"""Run metrics accumulated inside the compiled simulation loop (no log needed).

At every step the loop hands :func:`stream_sample` the step's tracking errors, moment
command, produced moments, saturation flags, controller signals and states. The
accumulators hold just enough to give, at the end of the run, every metric that
``analysis.metrics.method_metrics`` computes from a full log:

* settling time per threshold: the last step above the band, ``|e|`` there and at the
  next step (the crossing is interpolated at the end exactly as from the log);
* steady accuracy: a ring buffer of ``|e|`` over the final window (its length in steps is
  fixed, so memory does not grow with the run);
* peak ``|M|``; the trapezoidal integrals of ``|M|``, ``M^2`` and of the saturation
  indicator, and the total variation of the command, each summed with Neumaier's
  compensated summation;
* the peak of every controller signal, and the largest and final Euclidean norm of groups
  of controller states (the ADP weight vectors);
* the guard statistics (:func:`check_guards`: per guard the first crossing, the worst excess
  and the number of steps outside the limit).

The trapezoid terms are formed as the log's NumPy code forms them (``d * (y_k + y_k-1) /
2.0`` with ``d = t_k - t_k-1``); only the order of summation differs (NumPy sums pairwise).
Every summed term is non-negative, so the compensated sum and NumPy's pairwise sum both lie
within a few ``eps`` of the exact sum: :data:`SUM_RELATIVE_BOUND` bounds their difference.
Peaks, norms, settling times and the steady accuracy are bit-identical to the log's.

Channels are roll, pitch, yaw (errors ``e_gamma``.., commands ``u_x``.., produced moments
``Mg_x``.., flags ``sat_a``..).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, ClassVar

import numpy as np
from pydantic import Field

from nonlinear import layout as L
from nonlinear._jit import jit
from nonlinear._offsets import (
    C_CHATTER,
    C_EFFORT,
    C_ENERGY,
    C_PEAK,
    C_PREV_ABS,
    C_PREV_ON,
    C_PREV_SQ,
    C_PREV_U,
    C_SAT,
    C_SETTLE,
    G_ALPHA,
    G_ATTITUDE,
    G_ATTITUDE_MAX,
    G_RATES,
    G_RATES_MAX,
    GL_FIRST_STEP,
    GL_FIRST_VALUE,
    GL_STEPS,
    GL_WORST_EXCESS,
    GL_WORST_VALUE,
    N_TOTAL,
    T_COUNT,
    T_PREV_ON,
    T_PREV_T,
    T_SAT,
    T_SLOT,
)
from nonlinear.actuators import surface_outputs
from safeio.description import Spec

#: Settling thresholds [deg] and final window of the steady accuracy [s] (the report's).
SETTLING_THRESHOLDS_DEG = (0.1, 0.01)
STEADY_WINDOW_S = 5.0
#: rad -> deg, the factor ``numpy.degrees`` multiplies by
RAD_TO_DEG = 180.0 / math.pi
#: Largest relative difference between a compensated streaming sum of non-negative terms and
#: NumPy's pairwise sum of the same terms: NumPy's error is at most ``(16 + log2 n) eps`` of the
#: sum (8 interleaved running sums over blocks of 128, then pairs), the compensated sum's
#: ``2 eps``; 64 eps covers runs up to 2^46 steps. RMS, a square root, is within half of it.
SUM_RELATIVE_BOUND = 64 * np.finfo(float).eps

# the accumulators' columns are declared in nonlinear.packed_arrays (STREAM_CHANNEL, STREAM_TOTAL):
# per channel, after the C_SETTLE fixed columns, 3 per settling threshold j: the last step above
# threshold j, |e| there, |e| at the step after


@jit(inline="always")
def _neumaier(s, lost, value):
    """``(s + value, lost + the low-order part the sum lost)``: one step of Neumaier's summation."""
    total = s + value
    if abs(s) >= abs(value):
        return total, lost + ((s - total) + value)
    return total, lost + ((value - total) + s)


@jit
def _compensated_add(acc, row, col, value):
    """acc[row, col] += value, the lost low-order part kept in acc[row, col + 1] (Neumaier)."""
    acc[row, col], acc[row, col + 1] = _neumaier(acc[row, col], acc[row, col + 1], value)


@jit
def _record(guard_log, row, k, value, excess):
    """Note a guard crossing at step k (value in the guard's unit, excess beyond the limit)."""
    if guard_log[row, GL_STEPS] == 0.0:
        guard_log[row, GL_FIRST_STEP] = k
        guard_log[row, GL_FIRST_VALUE] = value
    if excess > guard_log[row, GL_WORST_EXCESS]:
        guard_log[row, GL_WORST_EXCESS] = excess
        guard_log[row, GL_WORST_VALUE] = value
    guard_log[row, GL_STEPS] += 1.0


@jit
def check_guards(k, x, alpha, p, g, guard_log):
    """Check the physical-limit guards on the state x at step k; the row of a "stop" guard
    that is crossed (0 alpha, 1 rates, 2 attitude), else -1. Crossings are recorded in
    ``guard_log`` (rows by guard, columns ``GL_*``)."""
    # x, p and g are read before the first branch, so numba keeps no reference count for them
    on_alpha, on_rates, on_attitude = g[G_ALPHA], g[G_RATES], g[G_ATTITUDE]
    rates_max, attitude_max = g[G_RATES_MAX], g[G_ATTITUDE_MAX]
    lo, hi = p[L.P_ALPHA_MIN], p[L.P_ALPHA_MAX]
    rate = max(abs(x[L.W]), abs(x[L.W + 1]), abs(x[L.W + 2]))
    angle = max(abs(x[L.OM]), abs(x[L.OM + 1]), abs(x[L.OM + 2]))
    stop = -1
    if on_alpha != 0.0 and (alpha < lo or alpha > hi):
        _record(guard_log, 0, k, alpha, lo - alpha if alpha < lo else alpha - hi)
        if on_alpha == 2.0:
            stop = 0
    if on_rates != 0.0 and rate > rates_max:
        _record(guard_log, 1, k, rate, rate - rates_max)
        if on_rates == 2.0 and stop < 0:
            stop = 1
    if on_attitude != 0.0 and angle > attitude_max:
        _record(guard_log, 2, k, angle, angle - attitude_max)
        if on_attitude == 2.0 and stop < 0:
            stop = 2
    return stop


@jit
def metric_output_terms(x, delta2c, p):
    """The moments the surfaces produce [N m] and the saturation flags (1.0 or 0.0) at state x,
    as ``plant_aux`` computes them: a tuple of six floats (:func:`metric_outputs`)."""
    # every array entry is read first (no branch, no division before): no reference counts
    delta1, d2 = x[L.D1], (x[L.D2], x[L.D2 + 1], x[L.D2 + 2])
    c = (delta2c[0], delta2c[1], delta2c[2])
    g0 = (p[L.P_G0], p[L.P_G0 + 1], p[L.P_G0 + 2])
    lim, on_act, slope = p[L.P_D2MAX], p[L.P_ON_ACT], p[L.P_GEFF_SLOPE]
    sweep_ref, sweep_unit = p[L.P_SWEEP_REF], p[L.P_SWEEP_UNIT]
    w2, z2, rate_limit = p[L.P_W2], p[L.P_Z2], p[L.P_D2RATE]
    k = 1.0 + slope * ((delta1 - sweep_ref) / sweep_unit)  # _gain_factor, on the scalars read
    m0, _r0, s0 = surface_outputs(d2[0], c[0], g0[0], k, lim, on_act, w2, z2, rate_limit)
    m1, _r1, s1 = surface_outputs(d2[1], c[1], g0[1], k, lim, on_act, w2, z2, rate_limit)
    m2, _r2, s2 = surface_outputs(d2[2], c[2], g0[2], k, lim, on_act, w2, z2, rate_limit)
    return m0, m1, m2, s0, s1, s2


@jit
def metric_outputs(x, delta2c, p, out):
    """The moments the surfaces produce [N m] (``out[0:3]``) and the saturation flags
    (``out[3:6]``, 1.0 or 0.0) at state x, as ``plant_aux`` computes them."""
    out[0], out[1], out[2], out[3], out[4], out[5] = metric_output_terms(x, delta2c, p)


@jit(
    inline="always"
)  # inlined into the simulator's loop: its 14 arrays are the loop's, held anyway
def stream_sample(
    k,
    t,
    x,
    y,
    u,
    outputs,
    sig,
    xc,
    thresholds,
    acc,
    total,
    ring,
    sig_peak,
    norm_group,
    norm_max,
    norm_final,
):
    """Fold step k (time t [s]) into the accumulators.

    ``outputs`` holds the produced moments and saturation flags (:func:`metric_outputs`);
    ``norm_group[j]`` is the group of controller state j (-1: none). The steps come in order from
    0, one call each: step k's errors go to row ``k % ring.shape[0]`` of ``ring``, which
    ``total[T_SLOT]`` holds (advanced by one a call instead of an integer division per step).
    """
    first = total[T_COUNT] == 0.0
    d = t - total[T_PREV_T]
    slot = int(total[T_SLOT])
    any_on = 0.0
    for i in range(3):
        a = abs((x[L.OM + i] - y[L.Y_OMC + i]) * RAD_TO_DEG)
        ring[slot, i] = a
        for j in range(thresholds.size):
            col = C_SETTLE + 3 * j
            if a > thresholds[j]:
                acc[i, col] = k
                acc[i, col + 1] = a
                acc[i, col + 2] = -1.0
            elif acc[i, col + 2] < 0.0:
                acc[i, col + 2] = a
        m = outputs[i]
        m_abs, m_sq = abs(m), m * m
        on = 1.0 if outputs[3 + i] != 0.0 else 0.0
        if on != 0.0:
            any_on = 1.0
        acc[i, C_PEAK] = max(acc[i, C_PEAK], m_abs)
        if not first:
            _compensated_add(acc, i, C_EFFORT, d * (m_abs + acc[i, C_PREV_ABS]) / 2.0)
            _compensated_add(acc, i, C_ENERGY, d * (m_sq + acc[i, C_PREV_SQ]) / 2.0)
            _compensated_add(acc, i, C_CHATTER, abs(u[i] - acc[i, C_PREV_U]))
            _compensated_add(acc, i, C_SAT, d * (on + acc[i, C_PREV_ON]) / 2.0)
        acc[i, C_PREV_ABS], acc[i, C_PREV_SQ], acc[i, C_PREV_U], acc[i, C_PREV_ON] = (
            m_abs,
            m_sq,
            u[i],
            on,
        )
    if not first:
        total[T_SAT], total[T_SAT + 1] = _neumaier(
            total[T_SAT], total[T_SAT + 1], d * (any_on + total[T_PREV_ON]) / 2.0
        )
    total[T_PREV_ON], total[T_PREV_T] = any_on, t
    total[T_COUNT] += 1.0
    total[T_SLOT] = slot + 1.0 if slot + 1 < ring.shape[0] else 0.0
    for j in range(sig.size):
        sig_peak[j] = max(sig_peak[j], abs(sig[j]))
    if norm_max.size:
        norm_final[:] = 0.0  # the sums of squares, then the norms
        for j in range(xc.size):
            if norm_group[j] >= 0:
                norm_final[norm_group[j]] += xc[j] * xc[j]
        for g in range(norm_max.size):
            norm_final[g] = math.sqrt(norm_final[g])
            if first or norm_final[g] > norm_max[g]:
                norm_max[g] = norm_final[g]


#: a settling threshold [deg]: above 0, at most a half turn
_Threshold = Annotated[float, Field(gt=0.0, le=180.0)]


class StreamSpec(Spec):
    """What the stream measures.

    Each field's bounds are declared once, in its ``Field``; a bad value raises
    :class:`~safeio.errors.ConfigError` on ``stream.<field>`` stating its range.
    """

    prefix: ClassVar[str] = "stream"

    thresholds_deg: tuple[_Threshold, ...] = Field(
        SETTLING_THRESHOLDS_DEG, description="settling thresholds [deg]"
    )
    window_s: float = Field(
        STEADY_WINDOW_S, gt=0.0, le=86400.0, description="final window of the steady accuracy [s]"
    )
    norm_groups: tuple[tuple[str, str], ...] = Field(
        (),
        description="(key, prefix): the largest and final Euclidean norm of the controller "
        "states whose names start with prefix, reported under key [-]",
    )


class Stream:
    """The accumulators of one run (allocated for a controller and a step), then its summary.

    Parameters
    ----------
    spec : StreamSpec
        The thresholds, steady window and state groups to measure.
    dt : float
        Integration step [s]; sample ``k`` is at ``k * dt``.
    n_steps : int
        Steps of the run (it has ``n_steps + 1`` samples); caps the ring buffer of the steady
        window.
    state_names : sequence of str
        Names of the controller states, in the order of the state vector ``xc``; matched against the
        prefixes of ``spec.norm_groups`` (a group no state matches is dropped).
    n_signals : int
        Number of controller signals whose peak ``|s|`` is tracked.
    """

    def __init__(self, spec: StreamSpec, dt: float, n_steps: int, state_names, n_signals: int):
        self.spec, self.dt = spec, float(dt)
        self.thresholds = np.array([float(th) for th in spec.thresholds_deg])
        self.acc = np.zeros((3, C_SETTLE + 3 * self.thresholds.size))
        for j in range(self.thresholds.size):
            self.acc[:, C_SETTLE + 3 * j] = -1.0  # never above
        self.total = np.zeros(N_TOTAL)
        self.ring = np.zeros((min(int(spec.window_s / self.dt) + 2, n_steps + 1), 3))
        self.sig_peak = np.zeros(n_signals)
        groups = [
            (key, prefix)
            for key, prefix in spec.norm_groups
            if any(n.startswith(prefix) for n in state_names)
        ]
        self.norm_keys = tuple(key for key, _ in groups)
        self.norm_group = np.array(
            [
                next((g for g, (_, prefix) in enumerate(groups) if n.startswith(prefix)), -1)
                for n in state_names
            ],
            dtype=np.int64,
        ).reshape(len(state_names))
        self.norm_max, self.norm_final = np.zeros(len(groups)), np.zeros(len(groups))

    @property
    def arrays(self) -> tuple:
        """The arguments of :func:`stream_sample` after ``thresholds``."""
        return (
            self.acc,
            self.total,
            self.ring,
            self.sig_peak,
            self.norm_group,
            self.norm_max,
            self.norm_final,
        )

    def summary(self, signal_names) -> StreamSummary:
        """The run's figures (raw: unit conversions and names are the analysis layer's)."""
        count = int(self.total[T_COUNT])
        settling = []
        for i in range(3):
            per = []
            for j, th in enumerate(self.thresholds):
                k, a_k, a_next = self.acc[i, C_SETTLE + 3 * j : C_SETTLE + 3 * j + 3]
                if k < 0:
                    per.append(0.0)
                elif int(k) == count - 1:
                    per.append(None)
                else:
                    t_k, t_next = int(k) * self.dt, (int(k) + 1) * self.dt
                    per.append(float(t_k + (a_k - th) / (a_k - a_next) * (t_next - t_k)))
            settling.append(tuple(per))
        t_last = (count - 1) * self.dt
        steps = np.arange(max(count - self.ring.shape[0], 0), count)
        window = steps[steps * self.dt >= t_last - self.spec.window_s]
        steady = tuple(
            float(self.ring[window % self.ring.shape[0], i].max()) if count else math.nan
            for i in range(3)
        )
        window_fits = count >= 2 and self.spec.window_s <= t_last
        a = self.acc
        return StreamSummary(
            samples=count,
            duration_s=t_last,
            thresholds_deg=tuple(float(th) for th in self.thresholds),
            window_s=float(self.spec.window_s),
            settling_time_s=tuple(settling),
            steady_accuracy_deg=steady if window_fits else None,
            peak_moment_Nm=tuple(float(v) for v in a[:, C_PEAK]),
            effort_Nms=tuple(float(v) for v in a[:, C_EFFORT] + a[:, C_EFFORT + 1]),
            energy_N2m2s=tuple(float(v) for v in a[:, C_ENERGY] + a[:, C_ENERGY + 1]),
            total_variation_Nm=tuple(float(v) for v in a[:, C_CHATTER] + a[:, C_CHATTER + 1]),
            saturated_time_s=tuple(float(v) for v in a[:, C_SAT] + a[:, C_SAT + 1]),
            any_saturated_time_s=float(self.total[T_SAT] + self.total[T_SAT + 1]),
            signal_peaks=dict(zip(signal_names, (float(v) for v in self.sig_peak))),
            norm_max=dict(zip(self.norm_keys, (float(v) for v in self.norm_max))),
            norm_final=dict(zip(self.norm_keys, (float(v) for v in self.norm_final))),
        )


@dataclass(frozen=True)
class StreamSummary:
    """A run's streamed figures, per channel (roll, pitch, yaw) where a tuple of three.

    Attributes
    ----------
    samples : int
        Steps folded in (the full log's length).
    duration_s : float
        Time of the last sample [s].
    thresholds_deg, window_s
        The :class:`StreamSpec` measured.
    settling_time_s : tuple of tuple
        Per channel, per threshold: the settling time [s], ``None`` when never settled.
    steady_accuracy_deg : tuple of float or None
        Largest ``|e|`` [deg] over the final window; None when the window exceeds the run.
    peak_moment_Nm, effort_Nms, energy_N2m2s : tuple of float
        ``max |M|`` [N m], ``integral |M| dt`` [N m s], ``integral M^2 dt`` [N^2 m^2 s].
    total_variation_Nm : tuple of float
        ``sum |u_k+1 - u_k|`` of the moment command [N m].
    saturated_time_s : tuple of float
        ``integral 1[flag set] dt`` [s] per surface.
    any_saturated_time_s : float
        ``integral 1[any surface's flag set] dt`` [s].
    signal_peaks : dict of str to float
        ``max |s|`` of every controller signal, in its unit.
    norm_max, norm_final : dict of str to float
        Largest and final Euclidean norm of each state group of :attr:`StreamSpec.norm_groups`.
    """

    samples: int
    duration_s: float
    thresholds_deg: tuple
    window_s: float
    settling_time_s: tuple
    steady_accuracy_deg: tuple | None
    peak_moment_Nm: tuple
    effort_Nms: tuple
    energy_N2m2s: tuple
    total_variation_Nm: tuple
    saturated_time_s: tuple
    any_saturated_time_s: float
    signal_peaks: dict
    norm_max: dict
    norm_final: dict
