"""Performance metrics of a closed-loop run (:ref:`report-metrics`), each defined once.

Every metric is a pure function of a time grid ``t`` [s] (strictly
increasing, finite) and one signal sampled on it; integrals use the
trapezoidal rule, so non-uniform grids are handled. :func:`method_metrics`
applies them to one :class:`nonlinear.result.SimResult` and returns the
``methods.<name>`` entry of the report's ``metrics.json``.

Conventions
-----------
* **Settling time** ``t_s(th)`` is the last time ``|e|`` exceeds ``th``,
  on the clock of ``t``. It is ``None`` (``null`` in JSON) when the signal
  never settles, i.e. when ``|e| > th`` at the last sample: the run's end
  is never reported as a settling time. A signal that never exceeds ``th``
  settled at ``t[0]``. Between the last sample above ``th`` and the next one
  the crossing time is interpolated linearly, so ``t_s`` is not quantised
  to the sampling step.
* **Errors** are the signals ``e_gamma``, ``e_phi``, ``e_psi`` of a result
  (``Omega - Omega_c`` [rad]); metrics of them are reported in deg.
* **Moments** are the moments the surfaces actually produced
  (``Mg_x``, ``Mg_y``, ``Mg_z`` [N m]); **chattering** is measured on the
  moment command ``u_x``, ``u_y``, ``u_z`` [N m].
* A **saturation flag** (``sat_a``, ``sat_e``, ``sat_r``) is set when it is
  non-zero: the surface command is at or beyond the deflection limit, or the
  surface's rate limiter is active (``rate_sat_a``.., :func:`rate_saturation`).

Channels: roll = gamma / x / aileron, pitch = phi / y / elevator,
yaw = psi / z / rudder (:ref:`model-states`).
"""

from __future__ import annotations

import enum
import math

import numpy as np

from hmv.registry import REGISTRY
from nonlinear import stream as _stream
from safeio.errors import ConfigError

#: Per channel: (error signal [rad], moment command [N m], produced moment [N m], saturation flag).
CHANNELS = {
    "roll": ("e_gamma", "u_x", "Mg_x", "sat_a"),
    "pitch": ("e_phi", "u_y", "Mg_y", "sat_e"),
    "yaw": ("e_psi", "u_z", "Mg_z", "sat_r"),
}
#: Per channel: the flag of the surface's rate limiter (also counted in the saturation flag).
RATE_SATURATION_FLAGS = {"roll": "rate_sat_a", "pitch": "rate_sat_e", "yaw": "rate_sat_r"}
#: Settling thresholds [deg] (the simulator's stream uses the same).
SETTLING_THRESHOLDS_DEG = _stream.SETTLING_THRESHOLDS_DEG
#: Window of the steady accuracy, at the end of the run [s] (the stream's too).
STEADY_WINDOW_S = _stream.STEADY_WINDOW_S


# --- input checks ----------------------------------------------------------
def _series(t, x, name: str = "signal") -> tuple[np.ndarray, np.ndarray]:
    """Validated float64 copies of a time grid and a signal on it."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ConfigError("t", "must be a 1-D array of at least 2 samples", t.shape)
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0.0):
        raise ConfigError("t", "must be finite and strictly increasing")
    if x.shape != t.shape:
        raise ConfigError(name, f"must have the shape of t {t.shape}", x.shape)
    if not np.all(np.isfinite(x)):
        raise ConfigError(name, "must be finite (a diverged run has no metrics)")
    return t, x


def _positive(value: float, name: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ConfigError(name, "must be a finite number > 0", value)
    return value


# --- metrics of one signal ---------------------------------------------------
class Settling(enum.Enum):
    """What a settling time is when it is not a time: the run did not settle.

    A metric's ``None`` settling time (``null`` in JSON) and a study's ``inf`` one both mean
    "did not settle" there; a table that shows one passes :data:`NOT_SETTLED` instead
    (:func:`settled_or_not`), so that a formatter tells it apart from an absent value
    (``None``: no run, not applicable) and from an unbounded one (``inf``).
    """

    NOT_SETTLED = "did not settle"


#: the marker of a run that did not settle by its end
NOT_SETTLED = Settling.NOT_SETTLED


def settled_or_not(t_s: float | None) -> float | Settling:
    """A settling time of a completed run, with :data:`NOT_SETTLED` for the one that did not settle.

    Parameters
    ----------
    t_s : float or None
        A settling time [s] of a completed run (:func:`settling_time`): None or +inf when the run
        did not settle by its end.

    Returns
    -------
    float or Settling
        ``t_s`` [s] as a float, or :data:`NOT_SETTLED`.
    """
    if t_s is None or t_s is NOT_SETTLED or (isinstance(t_s, float) and t_s == math.inf):
        return NOT_SETTLED
    return float(t_s)


def settling_time(t, e, threshold: float) -> float | None:
    """Last time the magnitude of an error exceeds a threshold.

    Parameters
    ----------
    t : array_like, shape (n,)
        Time [s], strictly increasing.
    e : array_like, shape (n,)
        Error signal, in the unit of ``threshold``.
    threshold : float
        Band half-width th > 0, in the unit of ``e``.

    Returns
    -------
    float or None
        ``t_s`` [s] on the clock of ``t``: the time at which ``|e|`` comes down
        through ``th`` for the last time (linear interpolation between the two
        samples around the crossing); ``t[0]`` when ``|e| <= th`` throughout;
        ``None`` when ``|e| > th`` at the last sample (never settled).
    """
    t, e = _series(t, e, "e")
    th = _positive(threshold, "threshold")
    a = np.abs(e)
    above = np.flatnonzero(a > th)
    if above.size == 0:
        return float(t[0])
    k = int(above[-1])
    if k == t.size - 1:
        return None
    # |e| > th at k, <= th at k + 1: linear crossing inside [t_k, t_k+1]
    frac = (a[k] - th) / (a[k] - a[k + 1])
    return float(t[k] + frac * (t[k + 1] - t[k]))


def steady_accuracy(t, e, window: float = STEADY_WINDOW_S) -> float:
    """Largest error magnitude over the final window of a run.

    Parameters
    ----------
    t : array_like, shape (n,)
        Time [s], strictly increasing.
    e : array_like, shape (n,)
        Error signal (any unit; the result has the same unit).
    window : float
        Window length [s], counted back from ``t[-1]``; must not exceed the run
        duration ``t[-1] - t[0]`` (a longer window would mix in the transient).

    Returns
    -------
    float
        ``max |e(t)|`` over ``t >= t[-1] - window``, in the unit of ``e``.
    """
    t, e = _series(t, e, "e")
    window = _positive(window, "window")
    duration = t[-1] - t[0]
    if window > duration:
        raise ConfigError("window", f"must not exceed the run duration {duration:g} s", window)
    return float(np.max(np.abs(e[t >= t[-1] - window])))


def peak(t, x) -> float:
    """Peak magnitude ``max |x|``, in the unit of ``x`` (``t`` [s] only checked).

    Parameters
    ----------
    t : array_like
        Strictly increasing times [s].
    x : array_like
        The signal at those times.

    Returns
    -------
    float
        ``max |x|`` [unit of x].
    """
    _, x = _series(t, x, "x")
    return float(np.max(np.abs(x)))


def rms(t, x) -> float:
    """Time-weighted root mean square ``sqrt( (1/T) integral x^2 dt )``, unit of ``x``.

    ``T = t[-1] - t[0]`` [s]; trapezoidal rule.

    Parameters
    ----------
    t : array_like
        Strictly increasing times [s].
    x : array_like
        The signal at those times.

    Returns
    -------
    float
        The RMS value [unit of x].
    """
    t, x = _series(t, x, "x")
    return math.sqrt(energy(t, x) / (t[-1] - t[0]))


def effort(t, x) -> float:
    """Control effort ``integral |x| dt`` (trapezoidal); N m s for a moment in N m.

    Parameters
    ----------
    t : array_like
        Strictly increasing times [s].
    x : array_like
        The signal at those times.

    Returns
    -------
    float
        The effort [unit of x times s].
    """
    t, x = _series(t, x, "x")
    return float(np.trapezoid(np.abs(x), t))


def energy(t, x) -> float:
    """Moment energy ``integral x^2 dt`` (trapezoidal); N^2 m^2 s for a moment in N m.

    Parameters
    ----------
    t : array_like
        Strictly increasing times [s].
    x : array_like
        The signal at those times.

    Returns
    -------
    float
        The energy [unit of x squared times s].
    """
    t, x = _series(t, x, "x")
    return float(np.trapezoid(x * x, t))


def chattering(t, x) -> float:
    """Total variation per second ``sum |x_(k+1) - x_k| / (t[-1] - t[0])``.

    For a command in N m the result is in N m/s. A sinusoid of amplitude A and
    frequency f [Hz] over whole periods gives 4 A f.

    Parameters
    ----------
    t : array_like
        Strictly increasing times [s].
    x : array_like
        The signal at those times.

    Returns
    -------
    float
        The total variation per second [unit of x per s].
    """
    t, x = _series(t, x, "x")
    return float(np.sum(np.abs(np.diff(x))) / (t[-1] - t[0]))


def saturation_fraction(t, flags) -> float:
    """Fraction of time any saturation flag is set (non-zero), in [0, 1].

    Parameters
    ----------
    t : array_like, shape (n,)
        Time [s], strictly increasing.
    flags : array_like, shape (n,) or (k, n)
        One flag signal or ``k`` of them; a sample counts as saturated when any
        of its flags is non-zero.

    Returns
    -------
    float
        ``(1/T) integral 1[any flag set] dt`` (trapezoidal), ``T = t[-1] - t[0]``.
    """
    flags = np.asarray(flags, dtype=float)
    if flags.ndim == 2:
        for i, row in enumerate(flags):
            _series(t, row, f"flags[{i}]")
        flags = flags.T
    elif flags.ndim == 1:
        _series(t, flags, "flags")
        flags = flags[:, None]
    else:
        raise ConfigError("flags", "must be 1-D or 2-D (one row per flag)", flags.shape)
    t = np.asarray(t, dtype=float)
    on = np.any(flags != 0.0, axis=1).astype(float)
    return float(np.trapezoid(on, t) / (t[-1] - t[0]))


# --- all metrics of one run ----------------------------------------------------------
def _controller_class(result):
    """The registered class of the run's controller (None: not registered, or not recorded)."""
    name = result.meta.get("controller")
    return REGISTRY.get(name) if isinstance(name, str) else None


def _state_norms(result, t, groups) -> dict:
    """The largest and final Euclidean norm of each ``(key, prefix)`` group of logged states
    ``xc.<prefix>*``."""
    norms = {}
    for key, prefix in groups:
        names = [n for n in result.names if n.startswith(f"xc.{prefix}")]
        if names:
            columns = [_series(t, result[n], n)[1] for n in names]
            norm = np.sqrt(np.sum(np.square(columns), axis=0))
            norms[f"{key}_max"] = float(norm.max())
            norms[f"{key}_final"] = float(norm[-1])
    return norms


def method_metrics(
    result, thresholds_deg=SETTLING_THRESHOLDS_DEG, steady_window_s: float = STEADY_WINDOW_S
) -> dict:
    """Every metric of :ref:`report-metrics` for one run.

    The ``methods.<name>`` entry of ``metrics.json``.

    Parameters
    ----------
    result : nonlinear.result.SimResult
        A run holding, per channel, the error (``e_gamma``.. [rad]), the moment
        command (``u_x``.. [N m]), the produced moment (``Mg_x``.. [N m]) and the
        saturation flag (``sat_a``..); see :data:`CHANNELS`.
    thresholds_deg : sequence of float
        Settling thresholds [deg].
    steady_window_s : float
        Window of the steady accuracy [s] (at most the run's duration).

    Returns
    -------
    dict
        ``{"channels": {"roll"|"pitch"|"yaw": {"settling_time_s": {"<th>": float
        or None}, "steady_accuracy_deg", "peak_moment_Nm", "rms_moment_Nm",
        "effort_Nms", "energy_N2m2s", "chattering_Nm_per_s",
        "saturation_fraction"}}, "saturation_fraction"}``, keys of thresholds
        formatted with ``str(float)`` (``"0.1"``, ``"0.01"``); ``None`` is a
        settling time never reached. For a controller whose class declares ``peaks`` or
        ``state_norms`` (:class:`~nonlinear.controllers.base.Controller`), also an entry under
        its name with each peak and each norm's ``<key>_max`` and ``<key>_final`` (those
        logged): for PT-ADP ``"ptadp": {"peak_M_RL_Nm", "peak_U_RL_Nm", "W_a_norm_max",
        "W_a_norm_final", "W_c_norm_max", "W_c_norm_final"}``. Plain floats, JSON-ready.
    """
    t = result.t
    thresholds = [_positive(th, "thresholds_deg") for th in thresholds_deg]
    channels = {}
    for channel, (error, command, moment, flag) in CHANNELS.items():
        e_deg = np.degrees(result[error])
        m = result[moment]
        channels[channel] = {
            "settling_time_s": {str(th): settling_time(t, e_deg, th) for th in thresholds},
            "steady_accuracy_deg": steady_accuracy(t, e_deg, steady_window_s),
            "peak_moment_Nm": peak(t, m),
            "rms_moment_Nm": rms(t, m),
            "effort_Nms": effort(t, m),
            "energy_N2m2s": energy(t, m),
            "chattering_Nm_per_s": chattering(t, result[command]),
            "saturation_fraction": saturation_fraction(t, result[flag]),
        }
    flags = np.vstack([result[flag] for *_, flag in CHANNELS.values()])
    out = {"channels": channels, "saturation_fraction": saturation_fraction(t, flags)}
    cls = _controller_class(result)
    if cls is not None:
        own = {
            key: float(max(peak(t, result[f"sig.{n}"]) for n in names))
            for key, names in cls.peaks.items()
            if all(f"sig.{n}" in result for n in names)
        }
        own.update(_state_norms(result, t, cls.state_norms))
        if own:
            out[cls.name] = own
    return out


def rate_saturation(result) -> dict:
    """Fraction of time each surface's rate limiter is active, and any of them.

    Parameters
    ----------
    result : nonlinear.result.SimResult
        A run holding the rate-limiter flags of :data:`RATE_SATURATION_FLAGS`.

    Returns
    -------
    dict
        ``{"channels": {"roll"|"pitch"|"yaw": float}, "any": float}``, fractions in [0, 1]
        (:func:`saturation_fraction`). These samples are also counted by the
        ``saturation_fraction`` entries of :func:`method_metrics`.
    """
    t = result.t
    channels = {
        ch: saturation_fraction(t, result[flag]) for ch, flag in RATE_SATURATION_FLAGS.items()
    }
    flags = np.vstack([result[flag] for flag in RATE_SATURATION_FLAGS.values()])
    return {"channels": channels, "any": saturation_fraction(t, flags)}


# --- the same metrics from the simulator's stream --------------------------------------
def stream_spec(thresholds_deg=SETTLING_THRESHOLDS_DEG, steady_window_s: float = STEADY_WINDOW_S):
    """The :class:`nonlinear.stream.StreamSpec` whose summary :func:`stream_metrics` turns into
    the :func:`method_metrics` of the same thresholds and window (checked here).

    Parameters
    ----------
    thresholds_deg : sequence of float, optional
        Settling thresholds [deg].
    steady_window_s : float, optional
        Length of the steady-accuracy window at the end of the run [s].

    Returns
    -------
    nonlinear.stream.StreamSpec
        What the simulator accumulates at each step.
    """
    thresholds = tuple(_positive(th, "thresholds_deg") for th in thresholds_deg)
    groups = dict(group for cls in REGISTRY.values() for group in cls.state_norms)
    return _stream.StreamSpec(
        thresholds_deg=thresholds,
        window_s=_positive(steady_window_s, "steady_window_s"),
        norm_groups=tuple(groups.items()),
    )


def stream_metrics(result) -> dict:
    """:func:`method_metrics` of a run from the metrics the simulator streamed at every step.

    Equal to ``method_metrics`` of the run's full log (``log_every = 1``): settling times,
    steady accuracy, peaks and norms bit for bit; the integrals (RMS, effort, energy),
    chattering and saturation fractions within
    :data:`nonlinear.stream.SUM_RELATIVE_BOUND` relative (the order of summation differs).
    Works on any log (decimated or none): the stream always saw every step.

    Parameters
    ----------
    result : nonlinear.result.SimResult
        A run simulated with ``stream=stream_spec(...)`` (the defaults give the report's
        thresholds and window, but not the ADP weight norms' names).

    Returns
    -------
    dict
        As :func:`method_metrics`.

    Raises
    ------
    ConfigError
        When the run has no stream, fewer than 2 samples, or is shorter than the window.
    """
    summary = getattr(result, "stream", None)
    if summary is None:
        raise ConfigError(
            "result", "has no streamed metrics (simulate it with nonlinear.simulator.simulate)"
        )
    if summary.samples < 2:
        raise ConfigError("t", "must be a 1-D array of at least 2 samples", (summary.samples,))
    duration = summary.duration_s
    if summary.steady_accuracy_deg is None:
        raise ConfigError(
            "window", f"must not exceed the run duration {duration:g} s", summary.window_s
        )
    channels = {}
    for i, channel in enumerate(CHANNELS):
        energy_i = summary.energy_N2m2s[i]
        channels[channel] = {
            "settling_time_s": {
                str(th): summary.settling_time_s[i][j]
                for j, th in enumerate(summary.thresholds_deg)
            },
            "steady_accuracy_deg": summary.steady_accuracy_deg[i],
            "peak_moment_Nm": summary.peak_moment_Nm[i],
            "rms_moment_Nm": math.sqrt(energy_i / duration),
            "effort_Nms": summary.effort_Nms[i],
            "energy_N2m2s": energy_i,
            "chattering_Nm_per_s": summary.total_variation_Nm[i] / duration,
            "saturation_fraction": summary.saturated_time_s[i] / duration,
        }
    out = {"channels": channels, "saturation_fraction": summary.any_saturated_time_s / duration}
    peaks = summary.signal_peaks
    cls = _controller_class(result)
    if cls is not None:
        own = {
            key: float(max(peaks[n] for n in names))
            for key, names in cls.peaks.items()
            if all(n in peaks for n in names)
        }
        for key, _ in cls.state_norms:
            if key in summary.norm_max:
                own[f"{key}_max"] = summary.norm_max[key]
                own[f"{key}_final"] = summary.norm_final[key]
        if own:
            out[cls.name] = own
    return out
