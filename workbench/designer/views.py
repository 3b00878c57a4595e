"""The designer's figures and tables: Bokeh figures, which the browser draws, and small HTML tables.

Each table function takes the data of :mod:`workbench.designer.model` and returns an HTML
string; each figure is a :class:`FigureView` that a page keeps and updates with the data of
every new design: ``update`` replaces the data of its column data sources and its titles, and
the page sends only those new arrays to the browser, which draws them. None of them computes a
design, and none draws an image on the server.
"""

from __future__ import annotations

import html

import numpy as np
from bokeh.layouts import column
from bokeh.models import ColorBar, ColumnDataSource, LinearColorMapper, Span
from bokeh.palettes import Viridis256
from bokeh.plotting import figure

from lpv.analysis.margins import CHANNELS

__all__ = [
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

#: Width of every figure [px].
WIDTH_PX = 470
#: Points of a nonlinear-run curve sent to the browser at most (every k-th sample beyond).
FLIGHT_POINTS = 1500
_AXES = ("gamma", "phi", "psi")
_MOMENTS = ("u_x", "u_y", "u_z")
_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c")
#: line styles per axis, so that two curves on top of each other both show
_DASHES = ("solid", "dashed", "dashdot")
_STYLE = (
    "<style>table.hmv{border-collapse:collapse;font:13px sans-serif}"
    "table.hmv td,table.hmv th{border-bottom:1px solid #ddd;padding:3px 8px;text-align:right}"
    "table.hmv td:first-child,table.hmv th:first-child{text-align:left}"
    "table.hmv tr.failed td{color:#a00}</style>"
)


def _num(value, spec: str = ".4g") -> str:
    return "-" if value is None or not np.isfinite(value) else format(value, spec)


def certificate_table(rows: list[dict], design: int | None = None) -> str:
    """Per region: status, achieved gamma, decay [1/s], |K| [N m/rad], solve time [s].

    gamma is shown to 6 significant digits.

    Parameters
    ----------
    rows : list of dict
        :attr:`workbench.designer.model.Outcome.rows`.
    design : int, optional
        The page's design number, kept in the table's ``data-design`` attribute.

    Returns
    -------
    str
        An HTML table (class ``certificates``; the gamma cells of class ``gamma``).
    """
    head = (
        "<tr><th>region</th><th>status</th><th>achieved gamma</th><th>decay [1/s]</th>"
        "<th>|K| [N m/rad]</th><th>solve [s]</th></tr>"
    )
    body = []
    for k, r in enumerate(rows):
        css = "" if r["certified"] else " class='failed'"
        body.append(
            f"<tr{css} data-region='{k + 1}'><td>{html.escape(r['region'])}</td>"
            f"<td class='status'>{html.escape(r['status'])}</td>"
            f"<td class='gamma'>{_num(r['gamma'], '.6g')}</td><td>{_num(r['decay'], '.4f')}</td>"
            f"<td>{_num(r['gain_norm'])}</td><td>{_num(r['solve_time_s'], '.3f')}</td></tr>"
        )
    mark = "" if design is None else f" data-design='{design}'"
    return f"{_STYLE}<table class='hmv certificates'{mark}>{head}{''.join(body)}</table>"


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
    return (
        "<div class='diagnosis' style='color:#a00;font:13px "
        f"sans-serif'><b>Diagnosis</b><ul>{items}</ul></div>"
    )


class FigureView:
    """Figures built once and updated with new data: their sources and titles change, no more.

    Each figure's ranges follow its data, so an update shows what a new figure of the same data
    shows. :attr:`layout` is the Bokeh layout a page shows; every source and title carries a
    ``name``: ``hmv-<view>-<part>`` for a source, with ``-figure`` or ``-title`` for a figure
    and its title, by which the page's own document finds it.

    Parameters
    ----------
    name : str
        The view's name in its models' names.
    """

    def __init__(self, name: str):
        self.name = name
        self.figures: list = []
        self._sources: dict[str, ColumnDataSource] = {}

    def _figure(self, part: str, height_px: int, **options):
        fig = figure(
            width=WIDTH_PX,
            height=height_px,
            tools="pan,wheel_zoom,box_zoom,reset,save",
            toolbar_location="right",
            name=f"hmv-{self.name}-{part}-figure",
            **options,
        )
        fig.title.name = f"hmv-{self.name}-{part}-title"
        fig.title.text_font_size = "11px"
        self.figures.append(fig)
        return fig

    def _source(self, part: str, columns) -> ColumnDataSource:
        source = ColumnDataSource({c: [] for c in columns}, name=f"hmv-{self.name}-{part}")
        self._sources[part] = source
        return source

    @property
    def layout(self):
        """The figures stacked in one column (a Bokeh layout)."""
        if not hasattr(self, "_layout"):
            self._layout = column(*self.figures)
        return self._layout

    def sources(self) -> list[ColumnDataSource]:
        """The view's column data sources (what an update sends to the browser).

        Returns
        -------
        list of bokeh.models.ColumnDataSource
        """
        return list(self._sources.values())

    def data(self, part: str) -> dict:
        """The columns the view shows in one of its sources.

        Parameters
        ----------
        part : str
            The source's part name (``hmv-<view>-<part>``).

        Returns
        -------
        dict
            Column name to array.
        """
        return self._sources[part].data

    def _lines(self, fig, source, x: str, names, labels, width: float = 1.5) -> None:
        for i, (column_name, label) in enumerate(zip(names, labels)):
            fig.line(
                x,
                column_name,
                source=source,
                color=_COLOURS[i],
                line_dash=_DASHES[i],
                line_width=width,
                legend_label=label,
            )
        fig.legend.label_text_font_size = "10px"
        fig.legend.click_policy = "hide"


class PoleView(FigureView):
    """Closed-loop poles (actuators in) against sweep.

    The decay rates, and the complex plane coloured by sweep.
    """

    def __init__(self):
        super().__init__("poles")
        self.top = self._figure(
            "decay",
            300,
            y_axis_type="log",
            x_axis_label="sweep [deg]",
            y_axis_label="-Re(pole), decay of each mode [1/s]",
        )
        stable, unstable = (
            self._source("stable", ("sweep", "decay")),
            self._source("unstable", ("sweep", "growth")),
        )
        self.top.scatter(
            "sweep", "decay", source=stable, size=4, color=_COLOURS[0], legend_label="stable"
        )
        self.top.scatter(
            "sweep",
            "growth",
            source=unstable,
            size=8,
            marker="x",
            color="#d62728",
            legend_label="UNSTABLE (growth rate)",
        )
        self.top.legend.label_text_font_size = "10px"
        self.bottom = self._figure("plane", 320, x_axis_label="Re [1/s]", y_axis_label="Im [rad/s]")
        self._colours = LinearColorMapper(palette=Viridis256, low=0.0, high=1.0)
        plane = self._source("plane", ("re", "im", "sweep"))
        self.bottom.scatter(
            "re", "im", source=plane, size=5, color={"field": "sweep", "transform": self._colours}
        )
        self.bottom.add_layout(
            ColorBar(color_mapper=self._colours, title="sweep [deg]", width=10), "right"
        )

    def update(
        self,
        sweeps: np.ndarray,
        poles: np.ndarray,
        design_range: tuple[float, float],
        design: int | None = None,
    ) -> None:
        """Show a new pole map.

        Parameters
        ----------
        sweeps : ndarray, shape (n,)
            [deg]
        poles : ndarray, shape (n, m), complex
            [rad/s]
        design_range : (float, float)
            The designed sweep range [deg] (for the title).
        design : int, optional
            The page's design number (for the title).
        """
        decay = -poles.real
        stable = decay > 0
        at = np.repeat(sweeps[:, None], poles.shape[1], axis=1)
        self._sources["stable"].data = {"sweep": at[stable], "decay": decay[stable]}
        self._sources["unstable"].data = {"sweep": at[~stable], "growth": -decay[~stable] + 1e-12}
        self._sources["plane"].data = {
            "re": poles.real.ravel(),
            "im": poles.imag.ravel(),
            "sweep": at.ravel(),
        }
        self._colours.update(low=float(at.min()), high=float(at.max()))
        self.top.title.text = (
            f"{_design(design)}closed-loop poles with the 25 Hz actuators, "
            f"{design_range[0]:g}..{design_range[1]:g} deg"
        )


class LoopView(FigureView):
    """|S| and |T| of each channel with the actuator bandwidth marked.

    The loop is broken at the plant input.
    """

    def __init__(self):
        super().__init__("loops")
        source = self._source(
            "gains", ("omega", *(f"S_{c}" for c in CHANNELS), *(f"T_{c}" for c in CHANNELS))
        )
        self.s_fig = self._figure("S", 280, x_axis_type="log", y_axis_label="|S| [dB]")
        self.t_fig = self._figure(
            "T",
            280,
            x_axis_type="log",
            x_range=self.s_fig.x_range,
            x_axis_label="frequency [rad/s]",
            y_axis_label="|T| [dB]",
        )
        self._bandwidth = []
        for fig, key in ((self.s_fig, "S"), (self.t_fig, "T")):
            self._lines(fig, source, "omega", [f"{key}_{c}" for c in CHANNELS], CHANNELS)
            span = Span(
                location=1.0,
                dimension="height",
                line_color="black",
                line_dash="dashed",
                line_width=1,
            )
            fig.add_layout(span)
            self._bandwidth.append(span)

    def update(self, view: dict, sweep_deg: float, design: int | None = None) -> None:
        """Show the loops of a new design or sweep.

        Parameters
        ----------
        view : dict
            :func:`workbench.designer.model.loop_views`.
        sweep_deg : float
            The frozen sweep [deg] (for the title).
        design : int, optional
            The page's design number (for the title).
        """
        data = {"omega": view["omega"]}
        for key in ("S", "T"):
            data.update({f"{key}_{c}": 20 * np.log10(view[key][i]) for i, c in enumerate(CHANNELS)})
        self._sources["gains"].data = data
        bandwidth = view["actuator_bandwidth_rad_s"]
        for span in self._bandwidth:
            span.location = float(bandwidth)
        self.s_fig.title.text = (
            f"{_design(design)}input sensitivity at sweep {sweep_deg:g} deg "
            f"({'stable' if view['stable'] else 'UNSTABLE'} closed loop); dashed: "
            f"actuator bandwidth {bandwidth:.4g} rad/s"
        )


class ResponseView(FigureView):
    """Linear responses at the frozen sweep.

    A 100 N m disturbance step and a unit command step per axis.
    """

    def __init__(self):
        super().__init__("responses")
        source = self._source("steps", ("t", *(f"e_{a}" for a in _AXES), *_AXES))
        self.d_fig = self._figure("disturbance", 280, y_axis_label="error per 100 N m step [deg]")
        self.c_fig = self._figure(
            "command",
            280,
            x_range=self.d_fig.x_range,
            x_axis_label="time [s]",
            y_axis_label="attitude per unit command [-]",
        )
        self._lines(self.d_fig, source, "t", [f"e_{a}" for a in _AXES], [f"e_{a}" for a in _AXES])
        self._lines(self.c_fig, source, "t", _AXES, _AXES)

    def update(self, view: dict, sweep_deg: float, design: int | None = None) -> None:
        """Show the responses of a new design or sweep.

        Parameters
        ----------
        view : dict
            :func:`workbench.designer.model.loop_views`.
        sweep_deg : float
            The frozen sweep [deg] (for the title).
        design : int, optional
            The page's design number (for the title).
        """
        data = {"t": view["t"]}
        data.update({f"e_{a}": view["disturbance"][i] for i, a in enumerate(_AXES)})
        data.update({a: view["command"][i] for i, a in enumerate(_AXES)})
        self._sources["steps"].data = data
        self.d_fig.title.text = f"{_design(design)}linear responses at sweep {sweep_deg:g} deg"


class FlightView(FigureView):
    """The paper-scenario run: attitudes and commands [deg], errors [deg], moment commands [N m]."""

    def __init__(self):
        super().__init__("flight")
        names = (*_AXES, *(f"{a}_c" for a in _AXES), *(f"e_{a}" for a in _AXES), *_MOMENTS)
        source = self._source("run", ("t", *names))
        self.a_fig = self._figure("attitude", 260, y_axis_label="attitude [deg]")
        self.e_fig = self._figure(
            "error", 230, x_range=self.a_fig.x_range, y_axis_label="error [deg]"
        )
        self.m_fig = self._figure(
            "moment",
            250,
            x_range=self.a_fig.x_range,
            x_axis_label="time [s]",
            y_axis_label="moment command [N m]",
        )
        self._lines(self.a_fig, source, "t", _AXES, _AXES)
        for i, a in enumerate(_AXES):
            self.a_fig.line(
                "t", f"{a}_c", source=source, color=_COLOURS[i], line_dash="dotted", line_width=1
            )
        self._lines(self.e_fig, source, "t", [f"e_{a}" for a in _AXES], [f"e_{a}" for a in _AXES])
        self._lines(self.m_fig, source, "t", _MOMENTS, _MOMENTS)

    def update(self, result, design: int | None = None) -> None:
        """Show a new run, every k-th sample, so that at most :data:`FLIGHT_POINTS` are sent.

        Parameters
        ----------
        result : nonlinear.result.SimResult
        design : int, optional
            The page's design number (for the title).
        """
        step = max(1, -(-len(result.t) // FLIGHT_POINTS))
        picked = slice(None, None, step)
        data = {"t": np.asarray(result.t)[picked]}
        for a in _AXES:
            data[a] = np.degrees(result[a][picked])
            data[f"{a}_c"] = np.degrees(result[f"{a}_c"][picked])
            data[f"e_{a}"] = np.degrees(result[f"e_{a}"][picked])
        data.update({m: np.asarray(result[m][picked]) for m in _MOMENTS})
        self._sources["run"].data = data
        self.a_fig.title.text = (
            f"{_design(design)}paper scenario, nonlinear plant (dotted: commands)"
        )


def _design(number: int | None) -> str:
    return "" if number is None else f"design {number}: "


def metrics_table(metrics: dict, wall_time_s: float) -> str:
    """Per channel: settling times [s], steady accuracy [deg], peak moment [N m], energy.

    The settling times are to 0.1 and 0.01 deg.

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
    head = (
        "<tr><th>channel</th><th>t_s 0.1 deg [s]</th><th>t_s 0.01 deg [s]</th><th>steady [deg]</th>"
        "<th>peak [N m]</th><th>energy [N^2 m^2 s]</th><th>saturated</th></tr>"
    )
    body = []
    for name, m in metrics["channels"].items():
        ts = m["settling_time_s"]
        t01, t001 = (
            _num(ts.get(key), ".3f") if ts.get(key) is not None else "never"
            for key in ("0.1", "0.01")
        )
        body.append(
            f"<tr><td>{name}</td><td>{t01}</td><td>{t001}</td>"
            f"<td>{_num(m['steady_accuracy_deg'])}</td><td>{_num(m['peak_moment_Nm'])}</td>"
            f"<td>{_num(m['energy_N2m2s'])}</td>"
            f"<td>{100 * m['saturation_fraction']:.1f} %</td></tr>"
        )
    note = f"<p style='font:12px sans-serif'>simulated in {wall_time_s:.2f} s</p>"
    return f"{_STYLE}<table class='hmv metrics'>{head}{''.join(body)}</table>{note}"


def margins_table(margins) -> str:
    """Per channel: gain, phase and delay margins, crossover.

    Each with the loop broken at that channel's command.

    Parameters
    ----------
    margins : sequence of lpv.analysis.margins.ChannelMargins

    Returns
    -------
    str
        An HTML table.
    """
    head = (
        "<tr><th>channel</th><th>GM [dB]</th><th>PM [deg]</th><th>delay margin [ms]</th>"
        "<th>crossover [rad/s]</th></tr>"
    )
    body = "".join(
        f"<tr><td>{m.channel}</td><td>{_num(m.gain_margin_db, '.3g')}</td>"
        f"<td>{_num(m.phase_margin_deg, '.3g')}</td>"
        f"<td>{_num(None if m.delay_margin_s is None else 1e3 * m.delay_margin_s, '.4g')}</td>"
        f"<td>{_num(m.crossover_rad_s, '.4g')}</td></tr>"
        for m in margins
    )
    return f"{_STYLE}<table class='hmv margins'>{head}{body}</table>"
