"""Summary figures of a study table (:mod:`analysis.study`).

* :func:`distribution_figures` - Monte Carlo: per controller, the
  distribution of the worst-channel settling time t_s(0.1 deg), steady
  accuracy and peak surface moment (runs that diverged or never settled are
  counted in the labels, not drawn).
* :func:`sweep_figure` - a metric against one swept parameter, per
  controller (median over the runs at each value - replicates and other
  grid parameters - with their minimum and maximum); for
  a prescribed time ``<controller>.T_c`` the line ``t_s = T_c`` is drawn.

Figures are drawn and saved with :mod:`analysis.figures` (Agg, no pyplot,
PNG without ``Software`` metadata: the same table gives the same bytes).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from analysis import figures
from analysis.study.summaries import SUMMARY_METRICS, worst_channel
from safeio.errors import ConfigError

#: File name of each Monte Carlo figure, by worst-channel metric.
DISTRIBUTION_FILES = {
    "settling_time_s.0.1": "mc_settling_time.png",
    "steady_accuracy_deg": "mc_accuracy.png",
    "peak_moment_Nm": "mc_peak_moment.png",
}


def _controllers(table) -> list[str]:
    if table is None or len(table) == 0:
        raise ConfigError("table", "is empty: no runs to draw")
    return list(dict.fromkeys(table["controller"]))


def distribution_figure(table, metric: str, *, kind: str = "box"):
    """Distribution of one worst-channel metric per controller (a Figure).

    Parameters
    ----------
    table : pandas.DataFrame
        A study table (:func:`analysis.study.run_study`), one row per run, with the columns
        ``controller`` and ``roll.<metric>``, ``pitch.<metric>``, ``yaw.<metric>``.
    metric : str
        Per-channel metric name without the channel, e.g. ``"peak_moment_Nm"``; its axis label (with
        unit) comes from :data:`analysis.study.SUMMARY_METRICS` when listed there.
    kind : {"box", "hist"}
        Box plot per controller, or overlaid histograms
        (:func:`analysis.figures.distribution_figure`).

    Returns
    -------
    matplotlib.figure.Figure
        The worst channel's value of every run, per controller in the table's order; diverged (NaN)
        and never settled (inf) runs are not drawn but counted in the controller's label.

    Raises
    ------
    ConfigError
        When ``table`` is empty.
    """
    samples = {}
    for name in _controllers(table):
        rows = table[table["controller"] == name]
        samples[name] = worst_channel(rows, metric).to_numpy()
    label = SUMMARY_METRICS.get(metric, metric)
    n = max(len(v) for v in samples.values())
    return figures.distribution_figure(
        samples,
        ylabel=f"worst channel {label}",
        title=f"Monte Carlo, {n} runs: worst channel {label.split(' [')[0]}",
        kind=kind,
    )


def distribution_figures(table, out_dir) -> list[Path]:
    """Save the Monte Carlo figures of :data:`DISTRIBUTION_FILES` present in ``table``.

    Parameters
    ----------
    table : pandas.DataFrame
        A study table (:func:`distribution_figure`); a metric without its ``roll.<metric>`` column
        is skipped.
    out_dir : path-like
        Folder of the PNG files, created if missing.

    Returns
    -------
    list of pathlib.Path
        The files written, in the order of :data:`DISTRIBUTION_FILES` (box plots).

    Raises
    ------
    ConfigError
        When ``table`` is empty but has a metric's columns.
    """
    out_dir = Path(out_dir)
    paths = []
    for metric, file_name in DISTRIBUTION_FILES.items():
        if f"roll.{metric}" in table.columns:
            paths.append(
                figures.save_figure(distribution_figure(table, metric), out_dir / file_name)
            )
    return paths


def sweep_figure(table, param: str, metric: str = "settling_time_s.0.1"):
    """A worst-channel metric against a swept parameter, per controller (a Figure).

    Parameters
    ----------
    table : pandas.DataFrame
        A study table with the column ``param.<param>``.
    param : str
        The swept study parameter (``"ptadp.T_c"``); the x axis, its unit read from the name
        (``T_c`` and ``*_s`` [s], ``*_deg`` [deg], ``*_Nm`` [N m], ``*_rad`` [rad], else [-]).
    metric : str
        Per-channel metric name without the channel (default: settling time t_s(0.1 deg) [s]).

    Returns
    -------
    matplotlib.figure.Figure
        Per controller the median over the completed runs at each value of ``param`` (replicates and
        other grid parameters), with their minimum and maximum as points when they differ; for
        ``<controller>.T_c`` against a settling time, the line ``t_s = T_c``. Runs that never
        settled are left out and counted in the title.

    Raises
    ------
    ConfigError
        When ``param`` is not a parameter of the table, the table is empty, or no run has a finite
        value.
    """
    column = f"param.{param}"
    if column not in table.columns:
        swept = [c[len("param.") :] for c in table.columns if c.startswith("param.")]
        raise ConfigError(
            "param", f"is not a parameter of this table; parameters are {swept}", param
        )
    curves = []
    unsettled = 0
    for name in _controllers(table):
        rows = table[(table["controller"] == name) & (table["status"] == "ok")]
        values = worst_channel(rows, metric)
        xs, med, lo, hi = [], [], [], []
        for x, group in values.groupby(rows[column], sort=True):
            finite = group.to_numpy()[np.isfinite(group.to_numpy())]
            unsettled += group.size - finite.size
            if finite.size:
                xs.append(x)
                med.append(np.median(finite))
                lo.append(finite.min())
                hi.append(finite.max())
        if xs:
            label, colour = figures.METHOD_STYLE.get(name, (name, None))
            curves.append(figures.Curve(xs, med, f"{label} (median)", "line+marker", colour))
            if np.any(np.asarray(hi) > np.asarray(lo)):
                curves.append(
                    figures.Curve(xs, lo, f"{label} (min, max over its runs)", "scatter", colour)
                )
                curves.append(figures.Curve(xs, hi, "_nolegend_", "scatter", colour))
    if param.endswith(".T_c") and metric.startswith("settling_time_s"):
        grid = np.unique(table[column].to_numpy(dtype=float))
        curves.append(figures.Curve(grid, grid, "prescribed: t_s = T_c", "line", "0.3"))
    if not curves:
        raise ConfigError(
            "table", f"has no finite {metric} to draw (every run diverged or never settled)"
        )
    label = SUMMARY_METRICS.get(metric, metric)
    note = f" ({unsettled} runs never settled/not drawn)" if unsettled else ""
    return figures.line_figure(
        curves,
        xlabel=_axis_label(param),
        ylabel=f"worst channel {label}",
        title=f"{label.split(' [')[0]} against {param}{note}",
    )


def _axis_label(param: str) -> str:
    if param.endswith("T_c"):
        return f"{param} [s]"
    for suffix, unit in (("_deg", "deg"), ("_s", "s"), ("_Nm", "N m"), ("_rad", "rad")):
        if param.split("[")[0].endswith(suffix):
            return f"{param} [{unit}]"
    return f"{param} [-]"


def sweep_figures(table, params, out_dir, metric: str = "settling_time_s.0.1") -> list[Path]:
    """Save :func:`sweep_figure` for each swept parameter as ``sweep_<param>.png``.

    Parameters
    ----------
    table : pandas.DataFrame
        A study table with a ``param.<param>`` column for each of ``params``.
    params : iterable of str
        Swept study parameters (``"ptadp.T_c"``); characters other than letters, digits and ``._-``
        are replaced by ``_`` in the file name.
    out_dir : path-like
        Folder of the PNG files, created if missing.
    metric : str
        Per-channel metric drawn (:func:`sweep_figure`).

    Returns
    -------
    list of pathlib.Path
        The files written, one per parameter, in order.

    Raises
    ------
    ConfigError
        As :func:`sweep_figure`.
    """
    out_dir = Path(out_dir)
    paths = []
    for param in params:
        safe = "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in param)
        paths.append(
            figures.save_figure(sweep_figure(table, param, metric), out_dir / f"sweep_{safe}.png")
        )
    return paths


def sensitivity_figure(
    measurement: dict, channel: str, *, reference: dict | None = None, title: str = ""
):
    """|S_i| and |T_i| of one channel against frequency, per amplitude (a Figure).

    Measured points are drawn with their 95 % intervals; points that are not measurable are left
    out and counted in the legend.

    Parameters
    ----------
    measurement : dict
        :func:`analysis.bandwidth.measure_bandwidth` output.
    channel : str
        ``"roll"``, ``"pitch"`` or ``"yaw"``.
    reference : dict, optional
        :func:`analysis.bandwidth.linear_reference` of the same grid, drawn as lines.
    title : str, optional
        Figure title (default: the controller, the channel and the sweep [deg] of the measurement).

    Returns
    -------
    matplotlib.figure.Figure
        Gains [-] against frequency [rad/s], log-log, with the -3 dB line and the actuator
        bandwidth.

    Raises
    ------
    ConfigError
        When the measurement has no measurable point in ``channel``.
    """
    curves = []
    # one colour per (S or T, amplitude): blues for |S|, reds for |T|, never the same twice
    palette = {
        "S": ("tab:blue", "tab:cyan", "navy", "tab:purple"),
        "T": ("tab:red", "tab:orange", "darkred", "tab:brown"),
    }
    for index, block in enumerate(measurement.get("amplitudes", [])):
        c = block["channels"][channel]
        for key in ("S", "T"):
            colour = palette[key][index % len(palette[key])]
            ok = [k for k, g in enumerate(c[key]["gain"]) if g is not None]
            if not ok:
                continue
            x = [c["frequencies_rad_s"][k] for k in ok]
            y = [c[key]["gain"][k] for k in ok]
            err = [
                [y[j] - c[key]["interval"][k][0] for j, k in enumerate(ok)],
                [c[key]["interval"][k][1] - y[j] for j, k in enumerate(ok)],
            ]
            lost = len(c[key]["gain"]) - len(ok)
            label = f"|{key}| measured, {block['amplitude_Nm']:g} N m" + (
                f" ({lost} not measurable)" if lost else ""
            )
            kind = (
                "line+marker" if reference is None else "scatter"
            )  # a reference is drawn as the lines
            curves.append(figures.Curve(x, y, label, kind, colour, err))
    if reference is not None:
        x = measurement["amplitudes"][0]["channels"][channel]["frequencies_rad_s"]
        curves.append(figures.Curve(x, reference[channel]["S_gain"], "|S| linear", "line", "0.2"))
        curves.append(figures.Curve(x, reference[channel]["T_gain"], "|T| linear", "line", "0.5"))
    if not curves:
        raise ConfigError(
            "measurement", "has no measurable point to draw", measurement.get("controller")
        )
    spec = measurement["spec"]
    return figures.line_figure(
        curves,
        xlabel="frequency [rad/s]",
        ylabel="gain [-]",
        logx=True,
        logy=True,
        title=title
        or f"{measurement['controller']} {channel}: input sensitivity at "
        f"{spec['sweep_deg']:g} deg sweep",
        hlines=[(10 ** (-3 / 20), "-3 dB")],
        vlines=[(measurement["actuator_bandwidth_rad_s"], "actuator bandwidth")],
    )
