"""The designer's figures and tables: matplotlib figures (no pyplot state) and small HTML tables.

Each function takes the data of :mod:`workbench.designer_model` and returns a
``matplotlib.figure.Figure`` or an HTML string; none of them computes a design.
"""

from __future__ import annotations

import html

import numpy as np
from matplotlib.figure import Figure

from lpv.margins import CHANNELS

__all__ = ["certificate_table", "diagnosis_html", "pole_figure", "loop_figure", "response_figure",
           "nonlinear_figure", "metrics_table", "margins_table"]

_AXES = ("gamma", "phi", "psi")
_MOMENTS = ("u_x", "u_y", "u_z")
_COLOURS = ("tab:blue", "tab:orange", "tab:green")
#: line styles per axis, so that two curves on top of each other both show
_LINES = ("-", "--", "-.")
_STYLE = ("<style>table.hmv{border-collapse:collapse;font:13px sans-serif}"
          "table.hmv td,table.hmv th{border-bottom:1px solid #ddd;padding:3px 8px;text-align:right}"
          "table.hmv td:first-child,table.hmv th:first-child{text-align:left}"
          "table.hmv tr.failed td{color:#a00}</style>")


def _num(value, spec: str = ".4g") -> str:
    return "-" if value is None or not np.isfinite(value) else format(value, spec)


def certificate_table(rows: list[dict]) -> str:
    """Per region: status, achieved gamma (6 significant digits), decay [1/s], |K| [N m/rad], solve time [s].

    Parameters
    ----------
    rows : list of dict
        :attr:`workbench.designer_model.Outcome.rows`.

    Returns
    -------
    str
        An HTML table (class ``certificates``; the gamma cells of class ``gamma``).
    """
    head = ("<tr><th>region</th><th>status</th><th>achieved gamma</th><th>decay [1/s]</th>"
            "<th>|K| [N m/rad]</th><th>solve [s]</th></tr>")
    body = []
    for k, r in enumerate(rows):
        css = "" if r["certified"] else " class='failed'"
        body.append(f"<tr{css} data-region='{k + 1}'><td>{html.escape(r['region'])}</td>"
                    f"<td class='status'>{html.escape(r['status'])}</td>"
                    f"<td class='gamma'>{_num(r['gamma'], '.6g')}</td><td>{_num(r['decay'], '.4f')}</td>"
                    f"<td>{_num(r['gain_norm'])}</td><td>{_num(r['solve_time_s'], '.3f')}</td></tr>")
    return f"{_STYLE}<table class='hmv certificates'>{head}{''.join(body)}</table>"


def diagnosis_html(lines: list[str]) -> str:
    """The structured diagnosis of a refused or failed design, one item per line.

    Parameters
    ----------
    lines : list of str

    Returns
    -------
    str
        HTML (empty without lines), every line escaped.
    """
    if not lines:
        return ""
    items = "".join(f"<li>{html.escape(line)}</li>" for line in lines)
    return f"<div class='diagnosis' style='color:#a00;font:13px sans-serif'><b>Diagnosis</b><ul>{items}</ul></div>"


def _figure(rows: int, height: float = 3.2) -> tuple[Figure, np.ndarray]:
    fig = Figure(figsize=(5.8, height * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0])
    return fig, axes


def pole_figure(sweeps: np.ndarray, poles: np.ndarray, design_range: tuple[float, float]) -> Figure:
    """Closed-loop poles (actuators in) against sweep: decay rates, and the complex plane coloured by sweep.

    Parameters
    ----------
    sweeps : ndarray, shape (n,)
        [deg]
    poles : ndarray, shape (n, m), complex
        [rad/s]
    design_range : (float, float)
        The designed sweep range [deg] (for the title).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(6.4, 6.0), layout="constrained")
    top, bottom = fig.subplots(2, 1)
    decay = -poles.real
    stable = decay > 0
    top.semilogy(np.repeat(sweeps[:, None], poles.shape[1], axis=1)[stable], decay[stable], ".", color="tab:blue",
                 ms=3, label="stable")
    if not stable.all():    # an unstable pole is drawn at its growth rate, in red
        top.semilogy(np.repeat(sweeps[:, None], poles.shape[1], axis=1)[~stable], -decay[~stable] + 1e-12, "x",
                     color="tab:red", label="UNSTABLE (growth rate)")
        top.legend(fontsize=8)
    top.set_xlabel("sweep [deg]")
    top.set_ylabel("-Re(pole), decay of each mode [1/s]")
    top.set_title(f"closed-loop poles with the 25 Hz actuators, {design_range[0]:g}..{design_range[1]:g} deg")
    top.grid(True, alpha=0.3)
    colour = np.repeat(sweeps[:, None], poles.shape[1], axis=1)
    points = bottom.scatter(poles.real.ravel(), poles.imag.ravel(), c=colour.ravel(), s=8, cmap="viridis")
    bottom.set_xscale("symlog", linthresh=1.0)
    bottom.set_xlabel("Re [1/s]")
    bottom.set_ylabel("Im [rad/s]")
    bottom.grid(True, alpha=0.3)
    fig.colorbar(points, ax=bottom, label="sweep [deg]")
    return fig


def loop_figure(view: dict, sweep_deg: float) -> Figure:
    """|S| and |T| of each channel (loop broken at the plant input) with the actuator bandwidth marked.

    Parameters
    ----------
    view : dict
        :func:`workbench.designer_model.loop_views`.
    sweep_deg : float
        The frozen sweep [deg] (for the title).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, (s_ax, t_ax) = _figure(2, 2.8)
    for i, name in enumerate(CHANNELS):
        s_ax.semilogx(view["omega"], 20 * np.log10(view["S"][i]), color=_COLOURS[i], ls=_LINES[i], label=name)
        t_ax.semilogx(view["omega"], 20 * np.log10(view["T"][i]), color=_COLOURS[i], ls=_LINES[i], label=name)
    for ax, label in ((s_ax, "|S| [dB]"), (t_ax, "|T| [dB]")):
        ax.axvline(view["actuator_bandwidth_rad_s"], color="k", ls="--", lw=1,
                   label=f"actuator bandwidth {view['actuator_bandwidth_rad_s']:.4g} rad/s")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    s_ax.set_title(f"input sensitivity at sweep {sweep_deg:g} deg "
                   f"({'stable' if view['stable'] else 'UNSTABLE'} closed loop)")
    s_ax.legend(fontsize=8)
    t_ax.set_xlabel("frequency [rad/s]")
    return fig


def response_figure(view: dict, sweep_deg: float) -> Figure:
    """Linear responses at the frozen sweep: a 100 N m disturbance step and a unit command step per axis.

    Parameters
    ----------
    view : dict
        :func:`workbench.designer_model.loop_views`.
    sweep_deg : float
        The frozen sweep [deg] (for the title).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, (d_ax, c_ax) = _figure(2, 2.8)
    for i, name in enumerate(_AXES):
        d_ax.plot(view["t"], view["disturbance"][i], color=_COLOURS[i], ls=_LINES[i], label=f"e_{name}")
        c_ax.plot(view["t"], view["command"][i], color=_COLOURS[i], ls=_LINES[i], label=name)
    d_ax.set_title(f"linear responses at sweep {sweep_deg:g} deg")
    d_ax.set_ylabel("error per 100 N m step [deg]")
    c_ax.set_ylabel("attitude per unit command [-]")
    c_ax.set_xlabel("time [s]")
    for ax in (d_ax, c_ax):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    return fig


def nonlinear_figure(result) -> Figure:
    """The paper-scenario run: attitudes and commands [deg], errors [deg], moment commands [N m].

    Parameters
    ----------
    result : nonlinear.result.SimResult

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, (a_ax, e_ax, m_ax) = _figure(3, 2.4)
    t = result.t
    for i, name in enumerate(_AXES):
        a_ax.plot(t, np.degrees(result[name]), color=_COLOURS[i], label=name)
        a_ax.plot(t, np.degrees(result[f"{name}_c"]), color=_COLOURS[i], ls=":", lw=1)
        e_ax.plot(t, np.degrees(result[f"e_{name}"]), color=_COLOURS[i], label=f"e_{name}")
        m_ax.plot(t, result[_MOMENTS[i]], color=_COLOURS[i], label=_MOMENTS[i])
    a_ax.set_title("paper scenario, nonlinear plant (dotted: commands)")
    a_ax.set_ylabel("attitude [deg]")
    e_ax.set_ylabel("error [deg]")
    m_ax.set_ylabel("moment command [N m]")
    m_ax.set_xlabel("time [s]")
    for ax in (a_ax, e_ax, m_ax):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    return fig


def metrics_table(metrics: dict, wall_time_s: float) -> str:
    """Per channel: settling times to 0.1 and 0.01 deg [s], steady accuracy [deg], peak moment [N m], energy.

    Parameters
    ----------
    metrics : dict
        :func:`analysis.metrics.method_metrics` of the run.
    wall_time_s : float
        Wall time of the run [s].

    Returns
    -------
    str
        An HTML table.
    """
    head = ("<tr><th>channel</th><th>t_s 0.1 deg [s]</th><th>t_s 0.01 deg [s]</th><th>steady [deg]</th>"
            "<th>peak [N m]</th><th>energy [N^2 m^2 s]</th><th>saturated</th></tr>")
    body = []
    for name, m in metrics["channels"].items():
        ts = m["settling_time_s"]
        body.append(f"<tr><td>{name}</td><td>{_num(ts.get('0.1'), '.3f') if ts.get('0.1') is not None else 'never'}"
                    f"</td><td>{_num(ts.get('0.01'), '.3f') if ts.get('0.01') is not None else 'never'}</td>"
                    f"<td>{_num(m['steady_accuracy_deg'])}</td><td>{_num(m['peak_moment_Nm'])}</td>"
                    f"<td>{_num(m['energy_N2m2s'])}</td><td>{100 * m['saturation_fraction']:.1f} %</td></tr>")
    note = f"<p style='font:12px sans-serif'>simulated in {wall_time_s:.2f} s</p>"
    return f"{_STYLE}<table class='hmv metrics'>{head}{''.join(body)}</table>{note}"


def margins_table(margins) -> str:
    """Per channel (loop broken at that channel's command): gain, phase and delay margins, crossover.

    Parameters
    ----------
    margins : sequence of lpv.margins.ChannelMargins

    Returns
    -------
    str
        An HTML table.
    """
    head = ("<tr><th>channel</th><th>GM [dB]</th><th>PM [deg]</th><th>delay margin [ms]</th>"
            "<th>crossover [rad/s]</th></tr>")
    body = "".join(f"<tr><td>{m.channel}</td><td>{_num(m.gain_margin_db, '.3g')}</td>"
                   f"<td>{_num(m.phase_margin_deg, '.3g')}</td>"
                   f"<td>{_num(None if m.delay_margin_s is None else 1e3 * m.delay_margin_s, '.4g')}</td>"
                   f"<td>{_num(m.crossover_rad_s, '.4g')}</td></tr>" for m in margins)
    return f"{_STYLE}<table class='hmv margins'>{head}{body}</table>"
