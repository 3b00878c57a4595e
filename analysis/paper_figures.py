"""The paper's figures 3-14: attitude, body rate, attitude error and moment of each channel.

Each figure family is one function taking ``{method_name: SimResult}`` (methods overlaid, in the
dict's order) and a channel, and returning a :class:`matplotlib.figure.Figure`;
:func:`paper_figures` builds and saves all twelve under the paper's numbering
(:data:`PAPER_FIGURES`). They are drawn and saved as every figure of :mod:`analysis.figures` is
(plain Figure objects, matplotlib's default style, reproducible PNG bytes). Bad input is a
:class:`~safeio.errors.ConfigError` naming the argument.

Every figure marks the prescribed time ``T_c`` (vertical dotted line) and, when the sweep command
changes during the run, the morphing interval (grey band); angle, rate and error figures mark the
command (dashed black; for body rates the commanded Euler-angle rate, labelled as such); moment
figures show the surface moment actually produced, with the actuator limit and, optionally, the
moment command (see :func:`moment_figure`). Angles are shown in deg, rates in deg/s, moments in N m.
Long signals are drawn through :func:`analysis.figures.envelope` (per-pixel extremes kept), which
keeps a report's twelve figures at a few seconds.

The moment figures' limit is the capability of the plant flown (:func:`moment_capability`: its
surface gain, with the plant's effectiveness and its sweep dependence, at the deflection limit,
along the run's sweep), not the nominal model's rating.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from analysis.figures import (
    _check_results,
    _colours,
    _draw,
    _finish,
    _new_figure,
    _positive,
    envelope,
    method_label,
    save_figure,
)
from safeio.errors import ConfigError, unknown_name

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


def _check_channel(channel: str) -> tuple:
    if channel not in _CHANNELS:
        raise unknown_name("channel", channel, _CHANNELS)
    return _CHANNELS[channel]


def _signal(result, name: str, display_unit: str) -> np.ndarray:
    """A result's signal converted to the display unit (deg, deg/s or N m)."""
    scale = {
        ("rad", "deg"): 180.0 / math.pi,
        ("rad/s", "deg/s"): 180.0 / math.pi,
        ("N m", "N m"): 1.0,
    }
    unit = result.units.get(name)
    if (unit, display_unit) not in scale:
        raise ConfigError(f"signal {name}", f"unit must convert to {display_unit}", unit)
    return np.asarray(result[name], dtype=float) * scale[unit, display_unit]


def _mark_time(ax, results, prescribed_time_s: float, twice: bool = False) -> None:
    """Prescribed time T_c (and 2 T_c) and the morphing interval."""
    ax.axvline(
        prescribed_time_s,
        color="0.25",
        linestyle=":",
        linewidth=1.2,
        label=f"$T_c$ = {prescribed_time_s:g} s",
    )
    if twice:
        ax.axvline(
            2.0 * prescribed_time_s,
            color="0.55",
            linestyle=":",
            linewidth=1.0,
            label=f"$2T_c$ = {2.0 * prescribed_time_s:g} s",
        )
    first = next(iter(results.values()))
    if "delta1_c" in first:
        d1c = np.asarray(first["delta1_c"])
        moving = np.flatnonzero((d1c != d1c[0]) & (d1c != d1c[-1]))
        if moving.size:
            t = first.t
            lo, hi = t[max(moving[0] - 1, 0)], t[min(moving[-1] + 1, t.size - 1)]
            ax.axvspan(lo, hi, color="0.6", alpha=0.12, linewidth=0, label="sweep manoeuvre")


def moment_capability(plant, sweep_rad) -> np.ndarray:
    """The moment each surface of ``plant`` produces at its deflection limit, along a sweep.

    ``g_i(delta_1) delta_max``, from the plant's own packed parameters and surface gain
    (:func:`nonlinear.plant.surface_gain`): the effectiveness of the plant (its mismatch) and
    the gain's sweep dependence are counted, so this is where the plant flown saturates.

    Parameters
    ----------
    plant : VehicleModel
        The vehicle flown (a scenario's ``plant``: the nominal model with its mismatch).
    sweep_rad : array_like of float
        Sweep angle delta_1 per sample [rad].

    Returns
    -------
    numpy.ndarray or None
        Shape (samples, 3): the capability of the roll, pitch and yaw surfaces [N m]; ``None``
        when the plant's surfaces are ideal (``actuators`` off: no limit).
    """
    from nonlinear import layout
    from nonlinear.plant import surface_gain

    if not plant.actuators:
        return None
    p = plant.pack()
    sweeps = np.asarray(sweep_rad, dtype=float).reshape(-1)
    if not np.all(np.isfinite(sweeps)):
        raise ConfigError("sweep_rad", "must be finite")
    unique, index = np.unique(sweeps, return_inverse=True)
    gains = np.array([surface_gain(float(d), p) for d in unique]).reshape(-1, 3)
    return np.abs(gains[index]) * p[layout.P_D2MAX]


# --- the paper's figure families ------------------------------------------------------
def angle_figure(
    results: dict, channel: str, *, prescribed_time_s: float, number: int | None = None
) -> Figure:
    """Attitude angle of one channel (paper figures 3-5) with its command.

    Parameters
    ----------
    results : dict of str to nonlinear.result.SimResult
        Runs by method name; each holds the angle (``gamma``/``phi``/``psi`` [rad]), the first its
        command (``*_c``).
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
    return _tracking_figure(
        results,
        angle,
        "deg",
        f"{angle}_c",
        f"command {_GREEK[angle]}$_c$",
        prescribed_time_s,
        _title(number, f"{label.capitalize()} angle"),
        f"{label} angle {_GREEK[angle]} [deg]",
    )


def rate_figure(
    results: dict, channel: str, *, prescribed_time_s: float, number: int | None = None
) -> Figure:
    """Body rate of one channel (paper figures 6-8: p, q, r).

    The command marked is the commanded Euler-angle rate (``*_c_dot``), the only rate command of the
    scenario; it equals the body rate only at zero attitude angles, and is labelled as what it is.

    Parameters
    ----------
    results, channel, prescribed_time_s, number
        As :func:`angle_figure`; each run holds the body rate (``p``/``q``/``r`` [rad/s], drawn in
        deg/s).

    Returns
    -------
    matplotlib.figure.Figure
        The figure (not saved; :func:`analysis.figures.save_figure` writes it).
    """
    results = _check_results(results)
    label, angle, rate, _ = _check_channel(channel)
    return _tracking_figure(
        results,
        rate,
        "deg/s",
        f"{angle}_c_dot",
        f"command d{_GREEK[angle]}$_c$/dt (Euler rate)",
        prescribed_time_s,
        _title(number, f"{label.capitalize()} rate"),
        f"{label} rate {rate} [deg/s]",
    )


def _tracking_figure(
    results: dict,
    signal: str,
    unit: str,
    command: str,
    command_label: str,
    prescribed_time_s: float,
    title: str,
    ylabel: str,
) -> Figure:
    """The body of :func:`angle_figure` and :func:`rate_figure`.

    One signal per method, the command dashed.
    """
    tc = _positive(prescribed_time_s, "prescribed_time_s")

    def build():
        fig, (ax,) = _new_figure()
        colours = _colours(list(results))
        for name, res in results.items():
            ax.plot(
                *envelope(res.t, _signal(res, signal, unit)),
                color=colours[name],
                label=method_label(name),
            )
        first = next(iter(results.values()))
        ax.plot(
            *envelope(first.t, _signal(first, command, unit)),
            "k--",
            linewidth=1.0,
            label=command_label,
        )
        _mark_time(ax, results, tc)
        return _finish(fig, [ax], title, [ylabel])

    return _draw(build)


def angle_error_figure(
    results: dict,
    channel: str,
    *,
    prescribed_time_s: float,
    thresholds_deg=(0.1, 0.01),
    number: int | None = None,
) -> Figure:
    """Attitude error e1 = Omega - Omega_c of one channel (paper figures 9-11).

    Two panels: the error [deg] against its zero command, and ``|e1|`` on a log scale with the
    settling thresholds, so that the accuracy claims can be read off. ``T_c`` and ``2 T_c``
    (Theorem 3's bound for e1) are marked.

    Parameters
    ----------
    results, channel, prescribed_time_s, number
        As :func:`angle_figure`; each run holds the error (``e_gamma``/``e_phi``/``e_psi`` [rad]).
    thresholds_deg : sequence of float, optional
        Settling thresholds drawn [deg], each > 0 (default 0.1 and 0.01).

    Returns
    -------
    matplotlib.figure.Figure
        The figure (not saved; :func:`analysis.figures.save_figure` writes it).
    """
    results = _check_results(results)
    label, angle, _, _ = _check_channel(channel)
    tc = _positive(prescribed_time_s, "prescribed_time_s")
    thresholds = sorted((_positive(th, "thresholds_deg") for th in thresholds_deg), reverse=True)
    if not thresholds:
        raise ConfigError(
            "thresholds_deg", "must hold at least one threshold [deg]", thresholds_deg
        )

    def build():
        fig, (ax, ax_log) = _new_figure(rows=2)
        colours = _colours(list(results))
        for name, res in results.items():
            e = _signal(res, f"e_{angle}", "deg")
            ax.plot(*envelope(res.t, e), color=colours[name], label=method_label(name))
            t_mag, magnitude = envelope(res.t, np.abs(e))
            ax_log.semilogy(
                t_mag, np.where(magnitude > 0.0, magnitude, np.nan), color=colours[name]
            )
        first = next(iter(results.values()))
        ax.plot(first.t[[0, -1]], [0.0, 0.0], "k--", linewidth=1.0, label="command (zero error)")
        for i, th in enumerate(thresholds):
            ax_log.axhline(
                th,
                color="k",
                linestyle=("--", "-.", ":")[i % 3],
                linewidth=0.9,
                label=f"|e| = {th:g} deg",
            )
        ax_log.set_ylim(bottom=thresholds[-1] * 1e-3)
        for a in (ax, ax_log):
            _mark_time(a, results, tc, twice=True)
        ax_log.legend(loc="upper right")
        return _finish(
            fig,
            [ax, ax_log],
            _title(number, f"{label.capitalize()} angle error"),
            [f"{label} error e$_{{1}}$ [deg]", "|e$_{1}$| [deg]"],
        )

    return _draw(build)


def moment_figure(
    results: dict,
    channel: str,
    *,
    prescribed_time_s: float,
    moment_limit_Nm: float | None = None,
    plant=None,
    show_command: bool = False,
    number: int | None = None,
) -> Figure:
    """Control moment of one channel (paper figures 12-14).

    Solid: the moment the surfaces actually produced (``Mg_*`` [N m]), the one the metrics use.

    Parameters
    ----------
    results, channel, prescribed_time_s, number
        As :func:`angle_figure`.
    moment_limit_Nm : float, optional
        A constant capability l [N m], drawn at plus and minus its value when given.
    plant : VehicleModel, optional
        The vehicle flown: its capability along the first run's sweep (:func:`moment_capability`)
        is drawn at plus and minus its value instead of ``moment_limit_Nm``.
    show_command : bool, optional
        Also draw each method's moment command ``u_*``, dashed in its colour (default off). It is
        the commanded *total* aerodynamic moment ``M_b + g`` (:mod:`nonlinear.controllers.base`),
        so it differs from the surface moment by the airframe moment ``M_b``.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (not saved; :func:`analysis.figures.save_figure` writes it).
    """
    results = _check_results(results)
    label, _, _, axis = _check_channel(channel)
    tc = _positive(prescribed_time_s, "prescribed_time_s")
    limit = None if moment_limit_Nm is None else _positive(moment_limit_Nm, "moment_limit_Nm")
    capability = None
    if plant is not None:
        first = next(iter(results.values()))
        capability = moment_capability(plant, first["delta1"])
        capability = None if capability is None else (first.t, capability[:, "xyz".index(axis)])

    def build():
        fig, (ax,) = _new_figure()
        colours = _colours(list(results))
        for name, res in results.items():
            ax.plot(
                *envelope(res.t, _signal(res, f"Mg_{axis}", "N m")),
                color=colours[name],
                label=f"{method_label(name)}: surface moment",
            )
            if show_command:
                ax.plot(
                    *envelope(res.t, _signal(res, f"u_{axis}", "N m")),
                    color=colours[name],
                    linestyle="--",
                    linewidth=0.8,
                    label=f"{method_label(name)}: command u (M$_b$ + g)",
                )
        if capability is not None:
            t, cap = capability
            text = (
                f"plant's capability $\\pm${cap[0]:.4g} N m"
                if np.ptp(cap) < 1e-9 * cap[0]
                else f"plant's capability $\\pm${cap[0]:.4g} -> {cap[-1]:.4g} N m"
            )
            for sign in (1.0, -1.0):
                ax.plot(
                    *envelope(t, sign * cap),
                    color="0.3",
                    linestyle="-.",
                    linewidth=0.9,
                    label=text if sign > 0 else None,
                )
        elif limit is not None:
            for sign in (1.0, -1.0):
                ax.axhline(
                    sign * limit,
                    color="0.3",
                    linestyle="-.",
                    linewidth=0.9,
                    label=f"limit $\\pm${limit:g} N m" if sign > 0 else None,
                )
        _mark_time(ax, results, tc)
        return _finish(
            fig,
            [ax],
            _title(number, f"{label.capitalize()} moment"),
            [f"{label} surface moment M$_{{g,{axis}}}$ [N m]"],
        )

    return _draw(build)


_FAMILIES = {
    "angle": angle_figure,
    "rate": rate_figure,
    "angle_error": angle_error_figure,
    "moment": moment_figure,
}


def _title(number, text: str) -> str:
    return text if number is None else f"Figure {number}: {text}"


def paper_file_name(number: int, family: str, channel: str) -> str:
    """File name of a paper figure: ``fig03_roll_angle.png`` ... ``fig14_yaw_moment.png``.

    Parameters
    ----------
    number : int
        The paper's figure number (two digits in the name).
    family : {"angle", "rate", "angle_error", "moment"}
        The figure family.
    channel : {"roll", "pitch", "yaw"}
        The channel.

    Returns
    -------
    str
        The file name.
    """
    return f"fig{number:02d}_{channel}_{family}.png"


def paper_figures(
    results: dict,
    out_dir,
    *,
    prescribed_time_s: float,
    moment_limit_Nm: float | None = None,
    plant=None,
    thresholds_deg=(0.1, 0.01),
) -> list[Path]:
    """Build and save the paper's figures 3-14 into ``out_dir``.

    Parameters
    ----------
    results : dict of str to nonlinear.result.SimResult
        Runs by method name (the paper overlays ptadp, lpv_ref9, esoft).
    out_dir : path-like
        Folder, created if missing.
    prescribed_time_s : float
    moment_limit_Nm : float, optional
        A constant actuator moment capability l [N m], drawn on the moment figures.
    plant : VehicleModel, optional
        The vehicle flown; its capability along the sweep is drawn instead (:func:`moment_figure`).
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
        options = {
            "moment": {"moment_limit_Nm": moment_limit_Nm, "plant": plant},
            "angle_error": {"thresholds_deg": thresholds_deg},
        }.get(family, {})
        fig = _FAMILIES[family](
            results, channel, prescribed_time_s=prescribed_time_s, number=number, **options
        )
        paths.append(save_figure(fig, out_dir / paper_file_name(number, family, channel)))
    return paths
