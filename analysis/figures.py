"""The workbench's figures: method styles, reproducible PNG files, line and distribution figures.

Figures are drawn on plain :class:`~matplotlib.figure.Figure` objects (never pyplot, never
``show()``), under matplotlib's default style whatever the user's ``matplotlibrc``, and saved by
:func:`save_figure` as PNG without the ``Software`` metadata: the same input gives the same bytes.
Every method has one label and one colour in every figure (:data:`METHOD_STYLE`).
:func:`line_figure` draws study curves (``Curve``: lines, points, bars or bands) and
:func:`distribution_figure` per-method distributions; the paper's figures 3-14 are in
:mod:`analysis.paper_figures`. Bad input is a :class:`~safeio.errors.ConfigError` naming the
argument.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import matplotlib as mpl
import matplotlib.style
import numpy as np
from matplotlib.figure import Figure

from safeio.errors import ConfigError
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

#: Bins of :func:`envelope` (the axes are about 650 px wide at the saved resolution).
DISPLAY_BINS = 1500

_RC = {
    "figure.dpi": 100,
    "savefig.dpi": 120,
    "axes.grid": True,
    "grid.alpha": 0.35,
    "legend.fontsize": "small",
    "lines.linewidth": 1.4,
}


# --- common helpers ------------------------------------------------------------------
def method_label(name: str) -> str:
    """Display label of a method: its :data:`METHOD_STYLE` label, else its registry name.

    Parameters
    ----------
    name : str
        Registry name of the method.

    Returns
    -------
    str
        The label shown in legends.
    """
    return METHOD_STYLE.get(name, (name, None))[0]


def _colours(names) -> dict:
    spare = iter(_SPARE_COLOURS * (1 + len(names) // len(_SPARE_COLOURS)))
    return {n: METHOD_STYLE[n][1] if n in METHOD_STYLE else next(spare) for n in names}


def _check_results(results) -> dict:
    if not isinstance(results, dict) or not results:
        raise ConfigError(
            "results", "must be a non-empty dict {method_name: SimResult}", type(results).__name__
        )
    return results


def _positive(value, name: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ConfigError(name, "must be a finite number > 0", value)
    return value


def _new_figure(rows: int = 1) -> tuple[Figure, list]:
    """``rows`` stacked axes sharing time, with fixed margins.

    A layout engine would cost more than the drawing.
    """
    height = 4.0 if rows == 1 else 5.6
    fig = Figure(figsize=(6.4, height))
    fig.subplots_adjust(
        left=0.13, right=0.97, bottom=0.5 / height, top=1.0 - 0.35 / height, hspace=0.08
    )
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    return fig, list(axes)


def envelope(t, y, bins: int = DISPLAY_BINS) -> tuple[np.ndarray, np.ndarray]:
    """Samples kept for drawing a long signal.

    Per bin of samples, its first, last, smallest and largest one.

    With more bins than the axes have pixels the drawn line is the same as the full signal's
    (every extreme survives), at a fraction of the drawing cost.

    Parameters
    ----------
    t, y : array_like
        Sample times [s] and values (any unit), of the same length.
    bins : int, optional
        Bins; a signal of at most ``4 * bins`` samples is returned unchanged.

    Returns
    -------
    t, y : numpy.ndarray
        The samples kept, in time order.
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    n = t.size
    if n <= 4 * bins:
        return t, y
    width = -(-n // bins)
    padded = np.concatenate([y, np.full(width * bins - n, y[-1])]).reshape(bins, width)
    start = np.arange(bins) * width
    keep = np.concatenate(
        [start, start + width - 1, start + padded.argmin(axis=1), start + padded.argmax(axis=1)]
    )
    keep = np.unique(np.minimum(keep, n - 1))
    return t[keep], y[keep]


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


# --- saving ------------------------------------------------------------------------------
def save_figure(fig: Figure, path) -> Path:
    """Save a figure as PNG with reproducible bytes (no ``Software`` metadata).

    The PNG is written to a temporary file in the target's folder and renamed to ``path``: an
    interruption leaves the previous file (or none), never a partial one.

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


def line_figure(
    curves,
    *,
    xlabel: str,
    ylabel: str,
    title: str,
    logx: bool = False,
    logy: bool = False,
    hlines=(),
    vlines=(),
) -> Figure:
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

    Returns
    -------
    matplotlib.figure.Figure
        The figure (not saved; :func:`save_figure` writes it).
    """
    curves = list(curves)
    if not curves:
        raise ConfigError("curves", "must hold at least one Curve")
    for name, text in (("xlabel", xlabel), ("ylabel", ylabel), ("title", title)):
        if not isinstance(text, str) or not text.strip():
            raise ConfigError(name, "must be a non-empty string (axis labels carry units)", text)
    styles = {
        "line": {"linestyle": "-"},
        "scatter": {"linestyle": "none", "marker": "o", "markersize": 4},
        "line+marker": {"linestyle": "-", "marker": "o", "markersize": 4},
    }

    def build():
        fig, (ax,) = _new_figure()
        for i, c in enumerate(curves):
            if c.kind not in styles:
                raise ConfigError(f"curves[{i}].kind", f"must be one of {sorted(styles)}", c.kind)
            x, y = np.asarray(c.x, dtype=float), np.asarray(c.y, dtype=float)
            if x.shape != y.shape or x.ndim != 1:
                raise ConfigError(
                    f"curves[{i}]",
                    "x and y must be 1-D arrays of the same length",
                    (x.shape, y.shape),
                )
            if c.yerr is None:
                ax.plot(x, y, label=c.label, color=c.colour, **styles[c.kind])
            else:
                ax.errorbar(
                    x,
                    y,
                    yerr=np.asarray(c.yerr, dtype=float),
                    label=c.label,
                    color=c.colour,
                    capsize=2,
                    **styles[c.kind],
                )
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


#: decades of the finite values beyond which a distribution's value axis is logarithmic
LOG_AXIS_DECADES = 1.0


def spans_decades(values, decades: float = LOG_AXIS_DECADES) -> bool:
    """Whether positive values span more than ``decades`` decades (a log axis shows them all).

    Parameters
    ----------
    values : array_like
        Values in any unit; non-finite ones are ignored.
    decades : float
        Decades the largest finite value must exceed the smallest by.

    Returns
    -------
    bool
        True when every finite value is > 0 and max / min > 10 ** ``decades``; False otherwise
        (a zero or negative value, or no finite value, keeps a linear axis).
    """
    v = np.asarray(values, dtype=float).ravel()
    v = v[np.isfinite(v)]
    return bool(v.size and np.all(v > 0) and v.max() > 10.0**decades * v.min())


def distribution_figure(samples: dict, *, ylabel: str, title: str, kind: str = "box") -> Figure:
    """Distribution of one quantity per method (Monte Carlo studies).

    Parameters
    ----------
    samples : dict of str to array_like
        Values by method name; ``None``, NaN and infinite entries (a run that never settled) are
        left out of the plot and counted in the method's label (``"3 of 50 not finite"``).
    ylabel : str
        Quantity with unit (``"settling time t_s(0.1 deg) [s]"``); the value axis.
    title : str
    kind : {"box", "hist"}
        Box plot per method, or overlaid histograms (value on the x axis).

    Returns
    -------
    matplotlib.figure.Figure
        The value axis is logarithmic when the finite values of all methods span more than
        :data:`LOG_AXIS_DECADES` decades (:func:`spans_decades`), so that no method is drawn as a
        flat line at 0 beside another; the axis label then says "(log axis)".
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
        v = np.asarray(
            [np.nan if s is None else s for s in np.ravel(np.asarray(values, dtype=object))],
            dtype=float,
        )
        finite = v[np.isfinite(v)]
        missing = v.size - finite.size
        data.append(finite)
        labels.append(name + (f"\n({missing} of {v.size}\nnot finite)" if missing else ""))
    colours = _colours(list(samples))
    log = spans_decades(np.concatenate(data))
    axis_label = f"{ylabel} (log axis)" if log else ylabel

    def build():
        fig, (ax,) = _new_figure()
        if kind == "box":
            ax.boxplot(
                [d if d.size else [np.nan] for d in data], tick_labels=labels
            )  # short names: no overlap
            ax.tick_params(axis="x", labelsize="small")
            ax.set_ylabel(axis_label)
            if log:
                ax.set_yscale("log")
        else:
            present = [d for d in data if d.size]
            together = np.concatenate(present) if present else np.array([])
            edges = (
                np.geomspace(together.min(), together.max(), 21)
                if log
                else np.histogram_bin_edges(together, bins=20)
                if present
                else 20
            )
            for d, label, name in zip(data, labels, samples):
                if d.size:
                    ax.hist(
                        d,
                        bins=edges,
                        alpha=0.5,
                        color=colours[name],
                        label=label.replace("\n", " "),
                    )
            ax.set_xlabel(axis_label)
            if log:
                ax.set_xscale("log")
            ax.set_ylabel("runs")
            ax.legend(loc="best")
        ax.set_title(title)
        return fig

    return _draw(build)
