"""Figures of the paper's section 6 (figures 3-14) and generic study figures.

Each paper figure family is one function taking ``{method_name: SimResult}`` (methods overlaid, in the dict's order)
and a channel, and returning a :class:`matplotlib.figure.Figure`; :func:`paper_figures` builds and saves all twelve
under the paper's numbering (:data:`PAPER_FIGURES`). Figures are drawn on plain :class:`~matplotlib.figure.Figure`
objects (never pyplot, never ``show()``), under matplotlib's default style whatever the user's ``matplotlibrc``, and
saved by :func:`save_figure` as PNG without the ``Software`` metadata: the same input gives the same bytes. Bad
input is a :class:`~safeio.errors.ConfigError` naming the argument.

Every time-history figure marks the prescribed time ``T_c`` (vertical dotted line) and, when the sweep command
changes during the run, the morphing interval (grey band); angle, rate and error figures mark the command (dashed
black; for body rates the commanded Euler-angle rate, labelled as such); moment figures show the surface moment
actually produced, with the actuator limit and, optionally, the moment command (see :func:`moment_figure`). Angles
are shown in deg, rates in deg/s, moments in N m. Long signals are drawn through :func:`envelope` (per-pixel
extremes kept), which keeps a report's twelve figures at a few seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import matplotlib as mpl
import matplotlib.style
import numpy as np
from matplotlib.figure import Figure

from safeio.errors import ConfigError, unknown_name
from safeio.files import atomic_open

#: Display label and colour of the known methods; others get the next free colours.
METHOD_STYLE = {
    "ptadp": ("PT-ADP (proposed)", "C3"),
    "lpv_ref9": ("regional LPV, ref. [9]", "C0"),
    "esoft": ("ESO finite-time, ref. [13]", "C2"),
    "lqr": ("scheduled LQR", "C1"),
    "pd": ("PD", "C4"),
}
_SPARE_COLOURS = ("C5", "C6", "C7", "C8", "C9")

#: Channel -> (channel label, angle symbol, rate symbol, axis letter).
_CHANNELS = {
    "roll": ("roll", "gamma", "p", "x"),
    "pitch": ("pitch", "phi", "q", "y"),
    "yaw": ("yaw", "psi", "r", "z"),
}
_GREEK = {"gamma": "\u03b3", "phi": "\u03c6", "psi": "\u03c8"}

#: The paper's figures 3-14: (number, family, channel), in the paper's order.
PAPER_FIGURES = tuple(
    (number, family, channel)
    for start, family in ((3, "angle"), (6, "rate"), (9, "angle_error"), (12, "moment"))
    for number, channel in zip(range(start, start + 3), ("roll", "pitch", "yaw"))
)

#: Bins of :func:`envelope` (the axes are about 650 px wide at the saved resolution).
DISPLAY_BINS = 1500

_RC = {"figure.dpi": 100, "savefig.dpi": 120,
       "axes.grid": True, "grid.alpha": 0.35, "legend.fontsize": "small",
       "lines.linewidth": 1.4}


# --- common helpers ------------------------------------------------------------------
def method_label(name: str) -> str:
    """Display label of a method (its registry name when unknown)."""
    return METHOD_STYLE.get(name, (name, None))[0]


def _colours(names) -> dict:
    spare = iter(_SPARE_COLOURS * (1 + len(names) // len(_SPARE_COLOURS)))
    return {n: METHOD_STYLE[n][1] if n in METHOD_STYLE else next(spare) for n in names}


def _check_results(results) -> dict:
    if not isinstance(results, dict) or not results:
        raise ConfigError("results", "must be a non-empty dict {method_name: SimResult}", type(results).__name__)
    return results


def _check_channel(channel: str) -> tuple:
    if channel not in _CHANNELS:
        raise unknown_name("channel", channel, _CHANNELS)
    return _CHANNELS[channel]


def _positive(value, name: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ConfigError(name, "must be a finite number > 0", value)
    return value


def _signal(result, name: str, display_unit: str) -> np.ndarray:
    """A result's signal converted to the display unit (deg, deg/s or N m)."""
    scale = {("rad", "deg"): 180.0 / math.pi, ("rad/s", "deg/s"): 180.0 / math.pi, ("N m", "N m"): 1.0}
    unit = result.units.get(name)
    if (unit, display_unit) not in scale:
        raise ConfigError(f"signal {name}", f"unit must convert to {display_unit}", unit)
    return np.asarray(result[name], dtype=float) * scale[unit, display_unit]


def _new_figure(rows: int = 1) -> tuple[Figure, list]:
    """``rows`` stacked axes sharing time, fixed margins (a layout engine costs more than the drawing)."""
    height = 4.0 if rows == 1 else 5.6
    fig = Figure(figsize=(6.4, height))
    fig.subplots_adjust(left=0.13, right=0.97, bottom=0.5 / height, top=1.0 - 0.35 / height, hspace=0.08)
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    return fig, list(axes)


def envelope(t, y, bins: int = DISPLAY_BINS) -> tuple[np.ndarray, np.ndarray]:
    """Samples kept for drawing a long signal: per bin of samples, its first,
    last, smallest and largest one (in time order).

    With more bins than the axes have pixels the drawn line is the same as the
    full signal's (every extreme survives), at a fraction of the drawing cost.
    Signals of at most ``4 bins`` samples are returned unchanged.
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    n = t.size
    if n <= 4 * bins:
        return t, y
    width = -(-n // bins)
    padded = np.concatenate([y, np.full(width * bins - n, y[-1])]).reshape(bins, width)
    start = np.arange(bins) * width
    keep = np.concatenate([start, start + width - 1, start + padded.argmin(axis=1), start + padded.argmax(axis=1)])
    keep = np.unique(np.minimum(keep, n - 1))
    return t[keep], y[keep]


def _mark_time(ax, results, prescribed_time_s: float, twice: bool = False) -> None:
    """Prescribed time T_c (and 2 T_c) and the morphing interval."""
    ax.axvline(prescribed_time_s, color="0.25", linestyle=":", linewidth=1.2,
               label=f"$T_c$ = {prescribed_time_s:g} s")
    if twice:
        ax.axvline(2.0 * prescribed_time_s, color="0.55", linestyle=":", linewidth=1.0,
                   label=f"$2T_c$ = {2.0 * prescribed_time_s:g} s")
    first = next(iter(results.values()))
    if "delta1_c" in first:
        d1c = np.asarray(first["delta1_c"])
        moving = np.flatnonzero((d1c != d1c[0]) & (d1c != d1c[-1]))
        if moving.size:
            t = first.t
            lo, hi = t[max(moving[0] - 1, 0)], t[min(moving[-1] + 1, t.size - 1)]
            ax.axvspan(lo, hi, color="0.6", alpha=0.12, linewidth=0, label="sweep manoeuvre")


def _finish(fig: Figure, axes, title: str, ylabels) -> Figure:
    for ax, ylabel in zip(axes, ylabels):
        ax.set_ylabel(ylabel)
    axes[-1].set_xlabel("time t [s]")
    axes[0].set_title(title)
    axes[0].legend(loc="best")
    return fig


def _draw(build):
    """Run a figure builder under matplotlib's default style plus :data:`_RC`."""
    with mpl.style.context(["default", _RC]):
        return build()


# --- the paper's figure families ------------------------------------------------------
def angle_figure(results: dict, channel: str, *, prescribed_time_s: float, number: int | None = None) -> Figure:
    """Attitude angle of one channel (paper figures 3-5) with its command.

    Parameters
    ----------
    results : dict of str to nonlinear.result.SimResult
        Runs by method name; each holds the angle (``gamma``/``phi``/``psi`` [rad]), the first its command (``*_c``).
    channel : {"roll", "pitch", "yaw"}
    prescribed_time_s : float
        T_c [s], marked by a vertical line.
    number : int, optional
        Figure number shown in the title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    results = _check_results(results)
    label, angle, _, _ = _check_channel(channel)
    return _tracking_figure(results, angle, "deg", f"{angle}_c", f"command {_GREEK[angle]}$_c$",
                            prescribed_time_s, _title(number, f"{label.capitalize()} angle"),
                            f"{label} angle {_GREEK[angle]} [deg]")


def rate_figure(results: dict, channel: str, *, prescribed_time_s: float, number: int | None = None) -> Figure:
    """Body rate of one channel (paper figures 6-8: p, q, r).

    The command marked is the commanded Euler-angle rate (``*_c_dot``), the only
    rate command of the scenario; it equals the body rate only at zero attitude
    angles, and is labelled as what it is. Parameters as :func:`angle_figure`.
    """
    results = _check_results(results)
    label, angle, rate, _ = _check_channel(channel)
    return _tracking_figure(results, rate, "deg/s", f"{angle}_c_dot",
                            f"command d{_GREEK[angle]}$_c$/dt (Euler rate)", prescribed_time_s,
                            _title(number, f"{label.capitalize()} rate"), f"{label} rate {rate} [deg/s]")


def _tracking_figure(results: dict, signal: str, unit: str, command: str, command_label: str,
                     prescribed_time_s: float, title: str, ylabel: str) -> Figure:
    """The body of :func:`angle_figure` and :func:`rate_figure`: one signal per method, the command dashed."""
    tc = _positive(prescribed_time_s, "prescribed_time_s")

    def build():
        fig, (ax,) = _new_figure()
        colours = _colours(list(results))
        for name, res in results.items():
            ax.plot(*envelope(res.t, _signal(res, signal, unit)), color=colours[name], label=method_label(name))
        first = next(iter(results.values()))
        ax.plot(*envelope(first.t, _signal(first, command, unit)), "k--", linewidth=1.0, label=command_label)
        _mark_time(ax, results, tc)
        return _finish(fig, [ax], title, [ylabel])
    return _draw(build)


def angle_error_figure(results: dict, channel: str, *, prescribed_time_s: float,
                       thresholds_deg=(0.1, 0.01), number: int | None = None) -> Figure:
    """Attitude error e1 = Omega - Omega_c of one channel (paper figures 9-11).

    Two panels: the error [deg] against its zero command, and ``|e1|`` on a
    log scale with the settling thresholds (default 0.1 and 0.01 deg), so that
    the accuracy claims can be read off. ``T_c`` and ``2 T_c`` (Theorem 3's
    bound for e1) are marked. Other parameters as :func:`angle_figure`.
    """
    results = _check_results(results)
    label, angle, _, _ = _check_channel(channel)
    tc = _positive(prescribed_time_s, "prescribed_time_s")
    thresholds = sorted((_positive(th, "thresholds_deg") for th in thresholds_deg), reverse=True)
    if not thresholds:
        raise ConfigError("thresholds_deg", "must hold at least one threshold [deg]", thresholds_deg)

    def build():
        fig, (ax, ax_log) = _new_figure(rows=2)
        colours = _colours(list(results))
        for name, res in results.items():
            e = _signal(res, f"e_{angle}", "deg")
            ax.plot(*envelope(res.t, e), color=colours[name], label=method_label(name))
            t_mag, magnitude = envelope(res.t, np.abs(e))
            ax_log.semilogy(t_mag, np.where(magnitude > 0.0, magnitude, np.nan), color=colours[name])
        first = next(iter(results.values()))
        ax.plot(first.t[[0, -1]], [0.0, 0.0], "k--", linewidth=1.0, label="command (zero error)")
        for i, th in enumerate(thresholds):
            ax_log.axhline(th, color="k", linestyle=("--", "-.", ":")[i % 3], linewidth=0.9,
                           label=f"|e| = {th:g} deg")
        ax_log.set_ylim(bottom=thresholds[-1] * 1e-3)
        for a in (ax, ax_log):
            _mark_time(a, results, tc, twice=True)
        ax_log.legend(loc="upper right")
        return _finish(fig, [ax, ax_log], _title(number, f"{label.capitalize()} angle error"),
                       [f"{label} error e$_{{1}}$ [deg]", "|e$_{1}$| [deg]"])
    return _draw(build)


def moment_figure(results: dict, channel: str, *, prescribed_time_s: float,
                  moment_limit_Nm: float | None = None, show_command: bool = False,
                  number: int | None = None) -> Figure:
    """Control moment of one channel (paper figures 12-14).

    Solid: the moment the surfaces actually produced (``Mg_*`` [N m]), the one
    the metrics use. ``moment_limit_Nm`` (the actuators' capability l), when
    given, is drawn at plus and minus its value. With ``show_command`` each
    method's moment command ``u_*`` is drawn dashed in its colour; it is the
    commanded *total* aerodynamic moment ``M_b + g`` (controllers/base.py), so
    it differs from the surface moment by the airframe moment ``M_b`` and is
    off by default. Other parameters as :func:`angle_figure`.
    """
    results = _check_results(results)
    label, _, _, axis = _check_channel(channel)
    tc = _positive(prescribed_time_s, "prescribed_time_s")
    limit = None if moment_limit_Nm is None else _positive(moment_limit_Nm, "moment_limit_Nm")

    def build():
        fig, (ax,) = _new_figure()
        colours = _colours(list(results))
        for name, res in results.items():
            ax.plot(*envelope(res.t, _signal(res, f"Mg_{axis}", "N m")), color=colours[name],
                    label=f"{method_label(name)}: surface moment")
            if show_command:
                ax.plot(*envelope(res.t, _signal(res, f"u_{axis}", "N m")), color=colours[name],
                        linestyle="--", linewidth=0.8, label=f"{method_label(name)}: command u (M$_b$ + g)")
        if limit is not None:
            for sign in (1.0, -1.0):
                ax.axhline(sign * limit, color="0.3", linestyle="-.", linewidth=0.9,
                           label=f"limit $\\pm${limit:g} N m" if sign > 0 else None)
        _mark_time(ax, results, tc)
        return _finish(fig, [ax], _title(number, f"{label.capitalize()} moment"),
                       [f"{label} surface moment M$_{{g,{axis}}}$ [N m]"])
    return _draw(build)


_FAMILIES = {"angle": angle_figure, "rate": rate_figure, "angle_error": angle_error_figure,
             "moment": moment_figure}


def _title(number, text: str) -> str:
    return text if number is None else f"Figure {number}: {text}"


def paper_file_name(number: int, family: str, channel: str) -> str:
    """File name of a paper figure: ``fig03_roll_angle.png`` ... ``fig14_yaw_moment.png``."""
    return f"fig{number:02d}_{channel}_{family}.png"


def paper_figures(results: dict, out_dir, *, prescribed_time_s: float,
                  moment_limit_Nm: float | None = None, thresholds_deg=(0.1, 0.01)) -> list[Path]:
    """Build and save the paper's figures 3-14 into ``out_dir``.

    Parameters
    ----------
    results : dict of str to nonlinear.result.SimResult
        Runs by method name (the paper overlays ptadp, lpv_ref9, esoft).
    out_dir : path-like
        Folder, created if missing.
    prescribed_time_s : float
    moment_limit_Nm : float, optional
        Actuator moment capability l [N m], drawn on the moment figures.
    thresholds_deg : sequence of float
        Settling thresholds drawn on the error figures [deg].

    Returns
    -------
    list of pathlib.Path
        The twelve files, in the paper's order (:func:`paper_file_name`).
    """
    out_dir = Path(out_dir)
    paths = []
    for number, family, channel in PAPER_FIGURES:
        options = {"moment": {"moment_limit_Nm": moment_limit_Nm},
                   "angle_error": {"thresholds_deg": thresholds_deg}}.get(family, {})
        fig = _FAMILIES[family](results, channel, prescribed_time_s=prescribed_time_s, number=number,
                                **options)
        paths.append(save_figure(fig, out_dir / paper_file_name(number, family, channel)))
    return paths


# --- saving ------------------------------------------------------------------------------
def save_figure(fig: Figure, path) -> Path:
    """Save a figure as PNG with reproducible bytes (no ``Software`` metadata).

    The PNG is written to a temporary file in the target's folder and renamed to ``path``: an interruption
    leaves the previous file (or none), never a partial one.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : path-like
        Target file; must end in ``.png``. Parent folders are created.

    Returns
    -------
    pathlib.Path
    """
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ConfigError("path", "must end in .png", str(path))
    with atomic_open(path) as handle, mpl.style.context(["default", _RC]):
        fig.savefig(handle, format="png", metadata={"Software": None})
    return path


# --- generic study figures ---------------------------------------------------------------
@dataclass(frozen=True)
class Curve:
    """One data series of :func:`line_figure`.

    Attributes
    ----------
    x, y : array_like
        Data, same length, in the axes' units.
    label : str
        Legend entry.
    kind : {"line", "scatter", "line+marker"}
        Drawing style (an exact curve as a line, simulated points as a scatter).
    colour : str, optional
        Matplotlib colour; default from the colour cycle.
    yerr : array_like, optional
        Shape (2, n): distances below and above each y of its interval, drawn as error bars.
    """

    x: object
    y: object
    label: str
    kind: str = "line"
    colour: str | None = None
    yerr: object = None


def line_figure(curves, *, xlabel: str, ylabel: str, title: str, logx: bool = False,
                logy: bool = False, hlines=(), vlines=()) -> Figure:
    """A generic labelled line/scatter figure for the studies.

    Parameters
    ----------
    curves : sequence of Curve
        Series to draw, in order.
    xlabel, ylabel : str
        Axis labels, with units (``"T_c [s]"``).
    title : str
    logx, logy : bool
        Logarithmic axes.
    hlines, vlines : sequence of (float, str)
        Reference lines ``(value, label)`` (a bound, a design value).
    """
    curves = list(curves)
    if not curves:
        raise ConfigError("curves", "must hold at least one Curve")
    for name, text in (("xlabel", xlabel), ("ylabel", ylabel), ("title", title)):
        if not isinstance(text, str) or not text.strip():
            raise ConfigError(name, "must be a non-empty string (axis labels carry units)", text)
    styles = {"line": {"linestyle": "-"}, "scatter": {"linestyle": "none", "marker": "o", "markersize": 4},
              "line+marker": {"linestyle": "-", "marker": "o", "markersize": 4}}

    def build():
        fig, (ax,) = _new_figure()
        for i, c in enumerate(curves):
            if c.kind not in styles:
                raise ConfigError(f"curves[{i}].kind", f"must be one of {sorted(styles)}", c.kind)
            x, y = np.asarray(c.x, dtype=float), np.asarray(c.y, dtype=float)
            if x.shape != y.shape or x.ndim != 1:
                raise ConfigError(f"curves[{i}]", "x and y must be 1-D arrays of the same length",
                                  (x.shape, y.shape))
            if c.yerr is None:
                ax.plot(x, y, label=c.label, color=c.colour, **styles[c.kind])
            else:
                ax.errorbar(x, y, yerr=np.asarray(c.yerr, dtype=float), label=c.label, color=c.colour, capsize=2,
                            **styles[c.kind])
        for value, label in hlines:
            ax.axhline(value, color="0.3", linestyle=":", linewidth=1.0, label=label)
        for value, label in vlines:
            ax.axvline(value, color="0.3", linestyle="-.", linewidth=1.0, label=label)
        if logx:
            ax.set_xscale("log")
        if logy:
            ax.set_yscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.legend(loc="best")
        return fig
    return _draw(build)


def distribution_figure(samples: dict, *, ylabel: str, title: str, kind: str = "box") -> Figure:
    """Distribution of one quantity per method (Monte Carlo studies).

    Parameters
    ----------
    samples : dict of str to array_like
        Values by method name; ``None``, NaN and infinite entries (a run that never settled) are left out of the
        plot and counted in the method's label (``"3 of 50 not finite"``).
    ylabel : str
        Quantity with unit (``"settling time t_s(0.1 deg) [s]"``); the value axis.
    title : str
    kind : {"box", "hist"}
        Box plot per method, or overlaid histograms (value on the x axis).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not isinstance(samples, dict) or not samples:
        raise ConfigError("samples", "must be a non-empty dict {method_name: values}")
    if kind not in ("box", "hist"):
        raise ConfigError("kind", "must be 'box' or 'hist'", kind)
    for name, text in (("ylabel", ylabel), ("title", title)):
        if not isinstance(text, str) or not text.strip():
            raise ConfigError(name, "must be a non-empty string (axis labels carry units)", text)
    data, labels = [], []
    for name, values in samples.items():
        v = np.asarray([np.nan if s is None else s for s in np.ravel(np.asarray(values, dtype=object))],
                       dtype=float)
        finite = v[np.isfinite(v)]
        missing = v.size - finite.size
        data.append(finite)
        labels.append(name + (f"\n({missing} of {v.size}\nnot finite)" if missing else ""))
    colours = _colours(list(samples))

    def build():
        fig, (ax,) = _new_figure()
        if kind == "box":
            ax.boxplot([d if d.size else [np.nan] for d in data], tick_labels=labels)   # short names: no overlap
            ax.tick_params(axis="x", labelsize="small")
            ax.set_ylabel(ylabel)
        else:
            present = [d for d in data if d.size]
            edges = np.histogram_bin_edges(np.concatenate(present), bins=20) if present else 20
            for d, label, name in zip(data, labels, samples):
                if d.size:
                    ax.hist(d, bins=edges, alpha=0.5, color=colours[name], label=label.replace("\n", " "))
            ax.set_xlabel(ylabel)
            ax.set_ylabel("runs")
            ax.legend(loc="best")
        ax.set_title(title)
        return fig
    return _draw(build)
