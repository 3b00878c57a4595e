"""Figures of the fair comparison, the bandwidth summary and the sweep-rate study.

* :func:`pareto_figure` - every tuning family's sweep
  (:func:`analysis.comparison.comparison_study`): worst t_s(0.1 deg) and steady accuracy against the
  summed moment energy and the peak moment, Pareto members filled, each baseline's matched member
  and printed parameters marked.
* :func:`distance_figure` - each baseline family's normalised distance D to the reference against
  its knob, every member simulated (grid and search), admissible ones filled, the matched member
  marked.
* :func:`bandwidth_summary_figure` - omega_B of one channel against the sweep, every method of the
  bandwidth study (PT-ADP included), one colour each.
* :func:`sweep_rate_figure` - the sweep-rate study's peak tracking error and peak moment against the
  manoeuvre's peak sweep rate, per controller.

Drawn on :mod:`analysis.figures`' plain Figures (Agg). A run that never settled has no finite
t_s: it is drawn at the top edge of its axis with an open triangle, labelled "not settled", never
at a made-up value.
"""

from __future__ import annotations

import itertools
import math

from analysis import figures
from safeio.errors import ConfigError

_AXES = (("t_s_0.1_s", "worst t_s(0.1 deg) [s]"), ("steady_accuracy_deg", "steady accuracy [deg]"))
_COSTS = (("energy_N2m2s", "moment energy (sum) [N^2 m^2 s]"), ("peak_moment_Nm", "peak |M| [N m]"))


def _finite(row, key) -> bool:
    return row["status"] == "ok" and math.isfinite(row[key])


def pareto_figure(study: dict):
    """The 2 x 2 Pareto figure of a comparison study (module docstring).

    Rows: worst t_s(0.1 deg) [s] and steady accuracy [deg]; columns: summed moment energy
    [N^2 m^2 s] and peak moment [N m]; log axes. Diverged runs and points without a finite cost are
    left out.

    Parameters
    ----------
    study : dict
        :func:`analysis.comparison.comparison_study`'s result: ``sweeps`` ({method: rows, each with
        ``status``, ``value``, ``pareto`` and the four metrics above}), ``matched`` and ``printed``
        ({method: row}), ``reference`` (PT-ADP's printed row).

    Returns
    -------
    matplotlib.figure.Figure
        Each family's sweep as a line (Pareto members filled, unsettled runs as open triangles at
        the top edge), matched members as stars, printed members as crosses, the reference as a
        diamond.

    Raises
    ------
    ConfigError
        When ``study`` has no family sweep.
    """
    if not study.get("sweeps"):
        raise ConfigError("study", "has no family sweep to draw")
    colours = figures._colours(list(study["sweeps"]))

    def build():
        fig = figures.Figure(figsize=(9.6, 7.2))
        fig.subplots_adjust(left=0.08, right=0.98, bottom=0.17, top=0.94, hspace=0.3, wspace=0.22)
        axes = fig.subplots(2, 2, squeeze=False)
        for i, (y_key, y_label) in enumerate(_AXES):
            for j, (x_key, x_label) in enumerate(_COSTS):
                ax = axes[i][j]
                for method, rows in study["sweeps"].items():
                    _draw_family(ax, method, rows, x_key, y_key, colours[method], i == 0 and j == 0)
                for method, row in study["matched"].items():
                    if _finite(row, y_key) and _finite(row, x_key):
                        ax.plot(
                            row[x_key],
                            row[y_key],
                            marker="*",
                            markersize=13,
                            linestyle="none",
                            color=colours[method],
                            markeredgecolor="k",
                            label=f"{method} matched" if i == 0 and j == 0 else "_nolegend_",
                        )
                for method, row in study["printed"].items():
                    if _finite(row, y_key) and _finite(row, x_key):
                        ax.plot(
                            row[x_key],
                            row[y_key],
                            marker="X",
                            markersize=9,
                            linestyle="none",
                            color=colours[method],
                            markeredgecolor="k",
                            label=f"{method} printed" if i == 0 and j == 0 else "_nolegend_",
                        )
                ref = study["reference"]
                ax.plot(
                    ref[x_key],
                    ref[y_key],
                    marker="D",
                    markersize=8,
                    linestyle="none",
                    color="k",
                    label="ptadp printed (reference)" if i == 0 and j == 0 else "_nolegend_",
                )
                ax.set_xscale("log")
                ax.set_yscale("log")
                ax.set_xlabel(x_label)
                ax.set_ylabel(y_label)
        fig.legend(loc="lower center", ncol=4, fontsize="small", frameon=False)
        fig.suptitle("Tuning families on the paper scenario (filled: Pareto member of its family)")
        return fig

    return figures._draw(build)


def _draw_family(ax, method, rows, x_key, y_key, colour, labelled):
    ok = sorted(
        (r for r in rows if _finite(r, x_key) and r["status"] == "ok"), key=lambda r: r["value"]
    )
    settled = [r for r in ok if math.isfinite(r[y_key])]
    label = figures.method_label(method) if labelled else "_nolegend_"
    ax.plot(
        [r[x_key] for r in settled],
        [r[y_key] for r in settled],
        color=colour,
        linewidth=0.8,
        label=label,
    )
    for r in settled:
        ax.plot(
            r[x_key],
            r[y_key],
            marker="o",
            markersize=5,
            linestyle="none",
            color=colour,
            markerfacecolor=colour if r.get("pareto") else "white",
        )
    unsettled = [r for r in ok if not math.isfinite(r[y_key])]
    if unsettled:  # no finite value: marked at the top edge, not drawn at a number
        ax.plot(
            [r[x_key] for r in unsettled],
            [1.0] * len(unsettled),
            marker="^",
            markersize=6,
            linestyle="none",
            color=colour,
            markerfacecolor="white",
            transform=ax.get_xaxis_transform(),
            clip_on=False,
            label=f"{method} not settled" if labelled else "_nolegend_",
        )


def distance_figure(study: dict):
    """Each baseline family's distance D to the reference against its knob, the chosen member
    marked.

    Parameters
    ----------
    study : dict
        :func:`analysis.comparison.comparison_study`'s result: ``searched`` ({method: rows, each
        with ``value``, ``distance`` (D [-]), ``admissible``, ``searched``}), ``matched``
        ({method: row with ``value``}) and ``families`` ({method: ``knob``, ``unit``}).

    Returns
    -------
    matplotlib.figure.Figure
        One panel per baseline: D (log axis) against the knob (log axis), grid points as circles
        and searched members as small dots (filled: admissible; open: saturated more than the
        stated fraction or in a limit cycle), D = 1 (qualifying) as a dashed line, the matched
        member as a star. A member that never settled (D infinite) is an open triangle at the
        top edge (a chosen one, a star there), never a made-up value.

    Raises
    ------
    ConfigError
        When ``study`` has no searched family.
    """
    searched = study.get("searched") or {}
    if not searched:
        raise ConfigError("study", "has no matched-member search to draw")
    methods = list(searched)
    colours = figures._colours(methods)

    def build():
        fig = figures.Figure(figsize=(4.0 * len(methods), 3.6))
        fig.subplots_adjust(left=0.07, right=0.98, bottom=0.2, top=0.84, wspace=0.3)
        axes = fig.subplots(1, len(methods), squeeze=False)[0]
        for ax, method in zip(axes, methods):
            _distance_panel(ax, method, study, colours[method])
        fig.suptitle(
            "Distance to the reference along each family (star: matched; open: not "
            "admissible; triangle at the top: never settled; dashed: D = 1)",
            fontsize="small",
        )
        return fig

    return figures._draw(build)


def _distance_panel(ax, method: str, study: dict, colour):
    """One family's D against its knob (:func:`distance_figure`)."""
    family, match = study["families"][method], study["matched"][method]
    rows = sorted(study["searched"][method], key=lambda r: r["value"])
    finite = [r for r in rows if math.isfinite(r["distance"])]
    ax.plot(
        [r["value"] for r in finite], [r["distance"] for r in finite], color=colour, linewidth=0.8
    )
    for r in finite:
        ax.plot(
            r["value"],
            r["distance"],
            marker="." if r["searched"] else "o",
            linestyle="none",
            markersize=7 if r["searched"] else 6,
            color=colour,
            markerfacecolor=colour if r["admissible"] else "white",
        )
    top = ax.get_xaxis_transform()  # y in axes fraction: the top edge, for D infinite
    lost = [r for r in rows if not math.isfinite(r["distance"])]
    if lost:
        ax.plot(
            [r["value"] for r in lost],
            [1.0] * len(lost),
            marker="^",
            linestyle="none",
            color=colour,
            markerfacecolor="white",
            transform=top,
            clip_on=False,
        )
    if match["status"] == "ok":
        finite_match = math.isfinite(match["distance"])
        ax.plot(
            match["value"],
            match["distance"] if finite_match else 1.0,
            marker="*",
            markersize=14,
            linestyle="none",
            color=colour,
            markeredgecolor="k",
            clip_on=False,
            **({} if finite_match else {"transform": top}),
        )
    ax.axhline(1.0, color="0.4", linestyle="--", linewidth=0.8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(f"{family['knob']} [{family['unit']}]")
    ax.set_ylabel("D = max(t_s / t_s,ref, acc / acc_ref) [-]")
    ax.set_title(
        f"{figures.method_label(method)}: {match['rule'].split(' (')[0]}", fontsize="small"
    )


def bandwidth_summary_figure(study: dict, channel: str = "pitch", amplitude_index: int = 0):
    """omega_B of ``channel`` against the sweep for every method of a bandwidth study.

    One colour per method.

    A sweep whose crossing was not measured (or whose measurement failed) is left out and counted in
    the method's label.

    Parameters
    ----------
    study : dict
        :func:`analysis.paper_studies.bandwidth_study`'s result: per method ``sweeps_deg`` and
        ``points`` (one bandwidth measurement per sweep).
    channel : {"roll", "pitch", "yaw"}
        Channel whose omega_B is drawn.
    amplitude_index : int
        Which excitation amplitude of each measurement to draw (0: the first, the one every method
        has).

    Returns
    -------
    matplotlib.figure.Figure
        omega_B [rad/s] (log axis) against the sweep [deg], one line per method with a measured
        point, and the actuator bandwidth [rad/s] as a horizontal line.

    Raises
    ------
    ConfigError
        When ``study`` is empty or no method has a measured omega_B in ``channel``.
    """
    if not study:
        raise ConfigError("study", "has no method to draw")
    colours = figures._colours(list(study))
    curves, actuator = [], None
    for method, entry in study.items():
        xs, ys, lost = [], [], 0
        for sweep, p in zip(entry["sweeps_deg"], entry["points"]):
            if p["status"] != "ok":
                lost += 1
                continue
            actuator = p["actuator_bandwidth_rad_s"]
            w = p["amplitudes"][amplitude_index]["channels"][channel]["omega_B_rad_s"]
            if w is None:
                lost += 1
            else:
                xs.append(sweep)
                ys.append(w)
        label = figures.method_label(method) + (f" ({lost} sweep(s) not measured)" if lost else "")
        if xs:
            curves.append(figures.Curve(xs, ys, label, "line+marker", colours[method]))
    if not curves:
        raise ConfigError("study", f"has no measured omega_B in {channel}")
    hlines = [(actuator, "actuator bandwidth")] if actuator else []
    return figures.line_figure(
        curves,
        xlabel="sweep [deg]",
        ylabel=f"{channel} omega_B [rad/s]",
        logy=True,
        title=f"Measured bandwidth omega_B ({channel}) across the sweep",
        hlines=hlines,
    )


def sweep_rate_figure(rows: list[dict], key: str = "peak_error_deg"):
    """``key`` of the sweep-rate runs against the peak sweep rate, one curve per controller.

    Parameters
    ----------
    rows : list of dict
        :func:`analysis.paper_studies.sweep_rate_runs`'s rows (``label``, ``status``,
        ``measured_peak_rate_deg_s`` and ``key``); rows whose status is not ``"ok"`` are left out.
    key : {"peak_error_deg", "peak_moment_Nm"}
        Quantity drawn: peak ``|e1|`` after the first 2 s [deg] or peak ``|M|`` [N m].

    Returns
    -------
    matplotlib.figure.Figure
        ``key`` against the measured peak sweep rate [deg/s], log-log, one line per member label.

    Raises
    ------
    ConfigError
        When ``key`` is not one of the two, or no row is a completed run.
    """
    labels = {
        "peak_error_deg": "peak |e1| after the first 2 s [deg]",
        "peak_moment_Nm": "peak |M| [N m]",
    }
    if key not in labels:
        raise ConfigError("key", f"must be one of {sorted(labels)}", key)
    curves = []
    names = list(dict.fromkeys(r["label"] for r in rows))
    spare = itertools.cycle(("C0", "C9", "C4", "C1", "C3", "C5", "C6", "C7", "C8"))
    for name in names:
        mine = sorted(
            (r for r in rows if r["label"] == name and r["status"] == "ok"),
            key=lambda r: r["measured_peak_rate_deg_s"],
        )
        if mine:
            curves.append(
                figures.Curve(
                    [r["measured_peak_rate_deg_s"] for r in mine],
                    [r[key] for r in mine],
                    name,
                    "line+marker",
                    next(spare),
                )
            )
    if not curves:
        raise ConfigError("rows", "hold no completed run to draw")
    return figures.line_figure(
        curves,
        xlabel="peak sweep rate [deg/s]",
        ylabel=labels[key],
        logx=True,
        logy=True,
        title=f"Sweep 10 -> 20 deg at increasing rates: {labels[key].split(' [')[0]}",
    )
