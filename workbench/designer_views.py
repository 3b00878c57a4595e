"""The designer's figures and tables: matplotlib figures (no pyplot state) and small HTML tables.

Each function takes the data of :mod:`workbench.designer_model` and returns an HTML string;
each figure is a :class:`FigureView` that a page keeps and redraws with the data of every new
design (its ``update`` returns the PNG). None of them computes a design.
"""

from __future__ import annotations

import html
import io
import threading

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.ticker import NullLocator

from lpv.margins import CHANNELS

__all__ = [
    "DPI",
    "FigureView",
    "FlightView",
    "LoopView",
    "PoleView",
    "ResponseView",
    "certificate_table",
    "diagnosis_html",
    "margins_table",
    "metrics_table",
]

#: Resolution of every figure [dots per inch].
DPI = 80
#: matplotlib does not promise thread safety: the figures of all pages (sessions) draw one at a time
_DRAWING = threading.Lock()
#: zlib level of the PNGs: 1 encodes about 30 % faster than the default 6, for files about 5 % larger
PNG_COMPRESSION = 1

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


class FigureView:
    """A figure built once and redrawn with new data: its artists are updated, never rebuilt.

    Every update ends in :meth:`png`, one draw on the Agg canvas. The axes sit at fixed
    margins (no layout engine, which measures every label again in each draw, and no tight
    crop, which draws the figure twice) and rescale to each new data set, so a redraw shows
    exactly what a new figure drawn from the same data shows.

    Parameters
    ----------
    width_in, height_in : float
        Figure size [in].
    rows : int
        Axes stacked in one column.
    margins_in : (float, float, float, float)
        Left, right, top and bottom margins [in] around the axes.
    gap_in : float
        Height between two axes [in].
    sharex : bool
        Whether the axes share their x axis.
    """

    def __init__(self, width_in: float, height_in: float, rows: int, margins_in=(0.95, 0.2, 0.4, 0.55),
                 gap_in: float = 0.35, sharex: bool = True):
        self.figure = Figure(figsize=(width_in, height_in), dpi=DPI)
        FigureCanvasAgg(self.figure)
        left, right, top, bottom = margins_in
        self.axes = tuple(self.figure.subplots(rows, 1, sharex=sharex, squeeze=False)[:, 0])
        self.figure.subplots_adjust(left=left / width_in, right=1.0 - right / width_in, top=1.0 - top / height_in,
                                    bottom=bottom / height_in,
                                    hspace=gap_in * rows / (height_in - top - bottom - gap_in * (rows - 1)))

    def png(self) -> bytes:
        """The figure drawn once with the Agg canvas.

        Returns
        -------
        bytes
            A PNG image of :data:`DPI` dots per inch.
        """
        buffer = io.BytesIO()
        with _DRAWING:
            self.figure.canvas.print_png(buffer, pil_kwargs={"compress_level": PNG_COMPRESSION})
        return buffer.getvalue()

    def _rescale(self) -> None:
        for ax in self.axes:
            ax.relim()
            ax.autoscale_view()


class PoleView(FigureView):
    """Closed-loop poles (actuators in) against sweep: decay rates, and the complex plane coloured by sweep."""

    def __init__(self):
        super().__init__(6.4, 6.0, 2, margins_in=(0.95, 1.2, 0.4, 0.55), gap_in=0.75, sharex=False)
        self.top, self.bottom = self.axes
        self._stable, = self.top.semilogy([], [], ".", color="tab:blue", ms=3, label="stable")
        self._unstable, = self.top.semilogy([], [], "x", color="tab:red", label="UNSTABLE (growth rate)")
        self.top.set_xlabel("sweep [deg]")
        self.top.set_ylabel("-Re(pole), decay of each mode [1/s]")
        self.top.grid(True, alpha=0.3)
        self._points = self.bottom.scatter([], [], c=[], s=8, cmap="viridis")
        self.bottom.set_xscale("symlog", linthresh=1.0)
        self.bottom.set_xlabel("Re [1/s]")
        self.bottom.set_ylabel("Im [rad/s]")
        self.bottom.grid(True, alpha=0.3)
        box = self.bottom.get_position()
        colour_axes = self.figure.add_axes((box.x1 + 0.2 / 6.4, box.y0, 0.15 / 6.4, box.height))
        self.figure.colorbar(self._points, cax=colour_axes, label="sweep [deg]")
        top = self.top.get_position()            # the decay rates span the colour bar's column too
        self.top.set_position((top.x0, top.y0, colour_axes.get_position().x1 - top.x0, top.height))

    def update(self, sweeps: np.ndarray, poles: np.ndarray, design_range: tuple[float, float]) -> bytes:
        """Draw a new pole map.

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
        bytes
            The PNG (:meth:`FigureView.png`).
        """
        decay = -poles.real
        stable = decay > 0
        at = np.repeat(sweeps[:, None], poles.shape[1], axis=1)
        self._stable.set_data(at[stable], decay[stable])
        self._unstable.set_data(at[~stable], -decay[~stable] + 1e-12)     # an unstable pole at its growth rate
        if stable.all():
            if self.top.get_legend() is not None:
                self.top.get_legend().remove()
        else:
            self.top.legend(fontsize=8)
        self.top.set_title(f"closed-loop poles with the 25 Hz actuators, {design_range[0]:g}..{design_range[1]:g} deg")
        self._points.set_offsets(np.column_stack([poles.real.ravel(), poles.imag.ravel()]))
        self._points.set_array(at.ravel())
        self._points.set_clim(float(at.min()), float(at.max()))
        self._rescale()
        self.bottom.update_datalim(self._points.get_offsets())      # relim does not see collections
        self.bottom.autoscale_view()
        return self.png()


class LoopView(FigureView):
    """|S| and |T| of each channel (loop broken at the plant input) with the actuator bandwidth marked."""

    def __init__(self):
        super().__init__(5.8, 5.6, 2)
        self.s_ax, self.t_ax = self.axes
        self._lines = []
        for ax, label in ((self.s_ax, "|S| [dB]"), (self.t_ax, "|T| [dB]")):
            self._lines.append([ax.semilogx([1.0], [1.0], color=_COLOURS[i], ls=_LINES[i], label=name)[0]
                                for i, name in enumerate(CHANNELS)])
            ax.set_ylabel(label)
            ax.grid(True, which="major", alpha=0.3)
            # the minor grid as one collection (a grid line per minor tick is an artist each, drawn each time)
            ax.xaxis.set_minor_locator(NullLocator())
        self._minor_grid = [ax.add_collection(LineCollection([], transform=ax.get_xaxis_transform(), colors="0.5",
                                                            linewidths=0.5, alpha=0.3), autolim=False)
                            for ax in self.axes]
        self._bandwidth = [ax.axvline(1.0, color="k", ls="--", lw=1) for ax in self.axes]
        self.t_ax.set_xlabel("frequency [rad/s]")

    def update(self, view: dict, sweep_deg: float) -> bytes:
        """Draw the loops of a new design or sweep.

        Parameters
        ----------
        view : dict
            :func:`workbench.designer_model.loop_views`.
        sweep_deg : float
            The frozen sweep [deg] (for the title).

        Returns
        -------
        bytes
            The PNG (:meth:`FigureView.png`).
        """
        for lines, key in zip(self._lines, ("S", "T")):
            for i, line in enumerate(lines):
                line.set_data(view["omega"], 20 * np.log10(view[key][i]))
        bandwidth = view["actuator_bandwidth_rad_s"]
        for line in self._bandwidth:
            line.set_xdata([bandwidth, bandwidth])
            line.set_label(f"actuator bandwidth {bandwidth:.4g} rad/s")
        self.s_ax.set_title(f"input sensitivity at sweep {sweep_deg:g} deg "
                            f"({'stable' if view['stable'] else 'UNSTABLE'} closed loop)")
        self.s_ax.legend(fontsize=8)
        self._rescale()
        lo, hi = np.log10(self.s_ax.get_xlim())
        minor = [k * 10.0 ** d for d in range(int(np.floor(lo)), int(np.ceil(hi))) for k in range(2, 10)]
        for grid in self._minor_grid:
            grid.set_segments([((x, 0.0), (x, 1.0)) for x in minor])
        return self.png()


class ResponseView(FigureView):
    """Linear responses at the frozen sweep: a 100 N m disturbance step and a unit command step per axis."""

    def __init__(self):
        super().__init__(5.8, 5.6, 2)
        self.d_ax, self.c_ax = self.axes
        self._disturbance = [self.d_ax.plot([], [], color=_COLOURS[i], ls=_LINES[i], label=f"e_{name}")[0]
                             for i, name in enumerate(_AXES)]
        self._command = [self.c_ax.plot([], [], color=_COLOURS[i], ls=_LINES[i], label=name)[0]
                         for i, name in enumerate(_AXES)]
        self.d_ax.set_ylabel("error per 100 N m step [deg]")
        self.c_ax.set_ylabel("attitude per unit command [-]")
        self.c_ax.set_xlabel("time [s]")
        for ax in self.axes:
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)

    def update(self, view: dict, sweep_deg: float) -> bytes:
        """Draw the responses of a new design or sweep.

        Parameters
        ----------
        view : dict
            :func:`workbench.designer_model.loop_views`.
        sweep_deg : float
            The frozen sweep [deg] (for the title).

        Returns
        -------
        bytes
            The PNG (:meth:`FigureView.png`).
        """
        for i in range(3):
            self._disturbance[i].set_data(view["t"], view["disturbance"][i])
            self._command[i].set_data(view["t"], view["command"][i])
        self.d_ax.set_title(f"linear responses at sweep {sweep_deg:g} deg")
        self._rescale()
        return self.png()


class FlightView(FigureView):
    """The paper-scenario run: attitudes and commands [deg], errors [deg], moment commands [N m]."""

    def __init__(self):
        super().__init__(5.8, 7.2, 3)
        self.a_ax, self.e_ax, self.m_ax = self.axes
        self._attitude, self._command, self._error, self._moment = [], [], [], []
        for i, name in enumerate(_AXES):
            self._attitude.append(self.a_ax.plot([], [], color=_COLOURS[i], label=name)[0])
            self._command.append(self.a_ax.plot([], [], color=_COLOURS[i], ls=":", lw=1)[0])
            self._error.append(self.e_ax.plot([], [], color=_COLOURS[i], label=f"e_{name}")[0])
            self._moment.append(self.m_ax.plot([], [], color=_COLOURS[i], label=_MOMENTS[i])[0])
        self.a_ax.set_title("paper scenario, nonlinear plant (dotted: commands)")
        self.a_ax.set_ylabel("attitude [deg]")
        self.e_ax.set_ylabel("error [deg]")
        self.m_ax.set_ylabel("moment command [N m]")
        self.m_ax.set_xlabel("time [s]")
        for ax in self.axes:
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8, loc="upper right")

    def update(self, result) -> bytes:
        """Draw a new run.

        Parameters
        ----------
        result : nonlinear.result.SimResult

        Returns
        -------
        bytes
            The PNG (:meth:`FigureView.png`).
        """
        t = result.t
        for i, name in enumerate(_AXES):
            self._attitude[i].set_data(t, np.degrees(result[name]))
            self._command[i].set_data(t, np.degrees(result[f"{name}_c"]))
            self._error[i].set_data(t, np.degrees(result[f"e_{name}"]))
            self._moment[i].set_data(t, result[_MOMENTS[i]])
        self._rescale()
        return self.png()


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
