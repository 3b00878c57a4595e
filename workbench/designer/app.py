"""The designer page (Panel): the controls, the Design button, the views and the exports.

One :class:`DesignerPage` per browser session. Pressing *Design* reads the controls into a
:class:`workbench.designer.model.Settings`, designs and verifies in a worker thread (the page
stays live and says it is designing), then fills the certificate table, the pole map, the loops
and linear responses at the chosen sweep and the nonlinear paper-scenario run, each as soon as
its data are ready, in that order (the cheap views first). Moving the "loops at sweep" slider
redraws only the loops, while it moves. A refused setting or a failed design fills the
diagnosis instead, with the solver statuses and messages; nothing raises into the page.

The page keeps its four Bokeh figures (:mod:`workbench.designer.views`) and gives them each
design's data; the browser draws them. The data are computed in worker threads, and every
change of a pane or a figure is made on the session's event loop (:meth:`DesignerPage._publish`),
where the Bokeh document may be changed, so the views of a design and of the slider never
change at the same time.
"""

from __future__ import annotations

import asyncio
import io
import json
import math
import threading
import time
from typing import ClassVar

import panel as pn

from safeio.errors import ConfigError, WorkbenchError
from workbench.designer import views
from workbench.designer.model import (
    METHODS,
    Settings,
    command_line,
    config_toml,
    loop_views,
    nonlinear_run,
    pole_map,
    run_design,
    warm,
)

__all__ = ["DesignerPage", "page"]

_WIDTH = 150


def _optional(field: str, text: str) -> float | None:
    """An optional positive number typed in a text box: empty (or 'none') is None."""
    text = (text or "").strip().lower()
    if text in ("", "none", "off"):
        return None
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(field, "must be a number > 0, or empty for none", text) from None
    if not (math.isfinite(value) and value > 0):
        raise ConfigError(field, "must be a number > 0, or empty for none", text)
    return value


def _command_html(settings: Settings) -> str:
    """The command line that makes the same design (HTML), or nothing if it cannot be written."""
    try:
        return (
            "<p style='font:12px monospace'>python -m workbench "
            + " ".join(command_line(settings))
            + "</p>"
        )
    except WorkbenchError:
        return ""


def _number(field: str, value) -> float:
    if value is None or not math.isfinite(float(value)):
        raise ConfigError(field, "must be a finite number", value)
    return float(value)


#: the position of the nonlinear run's tab among the page's tabs
NONLINEAR_TAB = 2


class DesignerPage:
    """The widgets, panes and callbacks of one page."""

    def __init__(self):
        w = pn.widgets
        d = Settings()
        self.method = w.Select(
            label="method",
            options=list(METHODS),
            value=d.method,
            width=_WIDTH,
            css_classes=["hmv-method"],
        )
        self.sweep_lo = w.FloatInput(
            label="sweep from [deg]",
            value=d.sweep_range_deg[0],
            step=0.5,
            width=_WIDTH,
            css_classes=["hmv-sweep-lo"],
        )
        self.sweep_hi = w.FloatInput(
            label="sweep to [deg]",
            value=d.sweep_range_deg[1],
            step=0.5,
            width=_WIDTH,
            css_classes=["hmv-sweep-hi"],
        )
        self.regions = w.IntInput(
            label="regions",
            value=d.n_regions,
            start=1,
            end=50,
            width=_WIDTH,
            css_classes=["hmv-regions"],
        )
        self.overlap = w.FloatInput(
            label="overlap [deg]",
            value=d.overlap_deg,
            step=0.25,
            width=_WIDTH,
            css_classes=["hmv-overlap"],
        )
        self.gamma = w.TextInput(
            label="gamma, or 'minimise'", value=d.gamma, width=_WIDTH, css_classes=["hmv-gamma"]
        )
        self.decay = w.FloatInput(
            label="lambda, decay [1/s]",
            value=d.decay,
            step=0.1,
            width=_WIDTH,
            css_classes=["hmv-decay"],
        )
        self.epsilon = w.FloatInput(
            label="eps [1/s]", value=d.epsilon, width=_WIDTH, css_classes=["hmv-eps"]
        )
        self.W_e = w.FloatInput(
            label="W_e [N m/rad]", value=d.W_e, step=100.0, width=_WIDTH, css_classes=["hmv-we"]
        )
        self.W_u = w.FloatInput(
            label="W_u [-]", value=d.W_u, step=0.1, width=_WIDTH, css_classes=["hmv-wu"]
        )
        self.pole_disk = w.TextInput(
            label="pole disk R [rad/s]",
            value="",
            placeholder="none",
            width=_WIDTH,
            css_classes=["hmv-pole-disk"],
        )
        self.gain_bound = w.TextInput(
            label="gain bound (scaled)",
            value="",
            placeholder="none",
            width=_WIDTH,
            css_classes=["hmv-gain-bound"],
        )
        self.rate_bound = w.FloatInput(
            label="pdlf |sigma_dot| [deg/s]",
            value=d.rate_bound_deg_s,
            width=_WIDTH,
            css_classes=["hmv-rate-bound"],
        )
        self.strict = w.Checkbox(
            label="strict (one shared certificate)", value=d.strict, css_classes=["hmv-strict"]
        )
        self.cache = w.Checkbox(
            label="use the design cache", value=d.cache, css_classes=["hmv-cache"]
        )
        self.button = w.Button(
            label="Design", color="primary", width=_WIDTH, css_classes=["hmv-design"]
        )
        self.button.on_click(self._on_design)
        self.sweep = w.FloatSlider(
            label="loops at sweep [deg]",
            start=d.sweep_range_deg[0],
            end=d.sweep_range_deg[1],
            value=15.0,
            step=0.5,
            width=300,
            css_classes=["hmv-loop-sweep"],
        )
        self.sweep.param.watch(self._on_sweep, "value")
        self.status = pn.pane.HTML("", css_classes=["hmv-status"], sizing_mode="stretch_width")
        self.diagnosis = pn.pane.HTML(
            "", css_classes=["hmv-diagnosis"], sizing_mode="stretch_width"
        )
        self.table = pn.pane.HTML("", css_classes=["hmv-certificates"], sizing_mode="stretch_width")
        # each figure is kept and updated with every new design; the browser draws it (Bokeh)
        self.pole_view, self.loop_view = views.PoleView(), views.LoopView()
        self.response_view, self.flight_view = views.ResponseView(), views.FlightView()
        self.poles = pn.pane.Bokeh(self.pole_view.layout, css_classes=["hmv-poles"])
        self.loops = pn.pane.Bokeh(self.loop_view.layout, css_classes=["hmv-loops"])
        self.responses = pn.pane.Bokeh(self.response_view.layout, css_classes=["hmv-responses"])
        self.margins = pn.pane.HTML("", css_classes=["hmv-margins"])
        self.flight = pn.pane.Bokeh(self.flight_view.layout, css_classes=["hmv-flight"])
        self.metrics = pn.pane.HTML("", css_classes=["hmv-metrics"])
        # the nonlinear run's figures join the page's document when their tab is first opened
        # (_attach_nonlinear_run): drawn with the page, they delayed the first view's
        # certificates by 0.35-0.54 s and its time responses by 0.66-0.86 s (Chromium, medians
        # of 4 rounds of 4 openings)
        self.tabs = pn.Tabs(
            ("Poles against sweep", self.poles),
            (
                "Loops and responses",
                pn.Column(self.sweep, pn.Row(self.loops, self.responses), self.margins),
            ),
            ("Nonlinear paper scenario", pn.Column()),
            dynamic=False,
        )
        self.tabs.param.watch(self._attach_nonlinear_run, "active")
        self.command = pn.pane.HTML("", css_classes=["hmv-command"], sizing_mode="stretch_width")
        self.json_download = w.FileDownload(
            callback=self._json_file,
            filename="design.json",
            label="design JSON",
            color="success",
            width=_WIDTH,
            css_classes=["hmv-json"],
        )
        self.toml_download = w.FileDownload(
            callback=self._toml_file,
            filename="design.toml",
            label="design TOML",
            color="success",
            width=_WIDTH,
            css_classes=["hmv-toml"],
        )
        self.outcome = None
        self.count = 0
        self._busy = threading.Lock()
        #: the session's Bokeh document (None without a browser: the views are then set at once)
        self.document = None
        self._sweeping, self._wanted_sweep = False, None

    # ------------------------------------------------------------------ reading the controls
    def settings(self) -> Settings:
        """The controls as :class:`Settings` (a ConfigError names a bad control)."""
        return Settings(
            method=self.method.value,
            sweep_range_deg=(
                _number("sweep from", self.sweep_lo.value),
                _number("sweep to", self.sweep_hi.value),
            ),
            n_regions=int(_number("regions", self.regions.value)),
            overlap_deg=_number("overlap", self.overlap.value),
            gamma=self.gamma.value,
            decay=_number("lambda", self.decay.value),
            epsilon=_number("eps", self.epsilon.value),
            W_e=_number("W_e", self.W_e.value),
            W_u=_number("W_u", self.W_u.value),
            pole_disk=_optional("pole disk", self.pole_disk.value),
            gain_bound=_optional("gain bound", self.gain_bound.value),
            strict=self.strict.value,
            rate_bound_deg_s=_number("rate bound", self.rate_bound.value),
            cache=self.cache.value,
        )

    # ------------------------------------------------------------------ callbacks
    async def _on_design(self, _event=None) -> None:
        if not self._busy.acquire(blocking=False):
            return
        try:
            self.count += 1
            self.button.disabled = True
            self.status.object = f"<p>Design {self.count}: designing and verifying...</p>"
            # the final status line is set here, after the worker: set by the worker, the line of a
            # design that fails at once could reach the browser before "designing" and stay hidden
            try:
                line = await asyncio.get_running_loop().run_in_executor(
                    None, self._design_now, False
                )
            except Exception as exc:  # noqa: BLE001  (the page must answer whatever went wrong)
                line = self._show_failed(exc)
            # after every view the worker handed to the event loop
            self._publish(lambda: setattr(self.status, "object", line))
        finally:
            self.button.disabled = False
            self._busy.release()

    def _design_now(self, show_status: bool = True) -> str:
        """Design, then every view; a failure anywhere becomes a diagnosis line, never a traceback.

        Parameters
        ----------
        show_status : bool
            Also show the status line (the Design button's callback shows it itself).

        Returns
        -------
        str
            The status line (HTML).
        """
        line = self._design_and_draw()
        if show_status:
            self.status.object = line
        return line

    def _design_and_draw(self) -> str:
        """Design, then show each view as soon as its data are ready, the cheap ones first.

        The order is the certificate table, the pole map, the loops and linear responses at the
        slider's sweep, and last the nonlinear run. A fresh regional design shows the first
        three while it is being verified (:func:`run_design`'s ``on_designed``); the verdict
        follows. Each view is shown through :meth:`_publish`.
        """
        begun = time.perf_counter()
        count = self.count
        try:
            settings = self.settings()
        except WorkbenchError as err:
            return self._show_refused(str(err))
        command = _command_html(settings)
        shown: dict = {}

        def on_designed(rows, controller):
            state = "certified" if all(r["certified"] for r in rows) else "NOT certified"
            self._show_certificates(rows, [], command, count, f"{state}; verifying", begun)
            if controller is not None:
                try:
                    shown.update(self._show_linear_views(controller, settings, count, begun))
                except WorkbenchError:
                    shown.clear()  # drawn again after the verification, which shows the error

        outcome = run_design(settings, on_designed)
        self.outcome = outcome
        verdict = "certified and verified" if outcome.usable else "NOT usable (see the diagnosis)"
        cached = outcome.report is not None and outcome.report.get("cache", {}).get("hit")
        timing = (
            f"design and verification {outcome.time_s:.2f} "
            f"s{' (from the design cache)' if cached else ''}"
        )
        if outcome.controller is None:
            self._show_certificates(outcome.rows, outcome.diagnosis, command, count, None, begun)
            self._publish(self._clear_views)
            return f"<p>Design {count}: {verdict}; answered: {timing}.</p>"
        self._show_certificates(
            outcome.rows, outcome.diagnosis, command, count, verdict, begun, verified=bool(shown)
        )
        try:
            if not shown:
                shown.update(self._show_linear_views(outcome.controller, settings, count, begun))
            run = nonlinear_run(outcome.controller)

            def flight():
                if run["result"] is None:
                    self.metrics.object = views.diagnosis_html([f"nonlinear run: {run['message']}"])
                else:
                    self.flight_view.update(run["result"], count)
                    self.metrics.object = views.metrics_table(run["metrics"], run["wall_time_s"])

            self._publish(flight)
            timing += (
                f"; poles {shown['poles_s']:.2f} s, time responses {shown['responses_s']:.2f} s, "
                f"nonlinear run {run['wall_time_s']:.2f} s; every view drawn "
                f"{time.perf_counter() - begun:.2f} s after the button"
            )
        except WorkbenchError as err:
            lines = views.diagnosis_html(outcome.diagnosis + [str(err)])
            self._publish(lambda: setattr(self.diagnosis, "object", lines))
        return f"<p>Design {count}: {verdict}; answered: {timing}.</p>"

    def _show_certificates(
        self, rows, diagnosis, command, count, state, begun, verified=False
    ) -> None:
        """Show the certificate table, the diagnosis and the command line of design ``count``.

        Parameters
        ----------
        rows : list of dict
            :attr:`Outcome.rows`.
        diagnosis : list of str
            :attr:`Outcome.diagnosis`.
        command : str
            The equivalent command line (HTML).
        count : int
            The page's design number.
        state : str or None
            The design's state for the status line (None: the status line is left as it is).
        begun : float
            ``time.perf_counter()`` at the button [s].
        verified : bool
            The certificates are shown already: the status line gives the verification's time.
        """
        table, lines = views.certificate_table(rows, count), views.diagnosis_html(diagnosis)

        def show():
            after = f"{time.perf_counter() - begun:.2f} s after the button"
            self.table.object, self.diagnosis.object = table, lines
            self.command.object = command
            if state is not None and verified:
                self.status.object = (
                    f"<p>Design {count}: {state} {after}; drawing the nonlinear run...</p>"
                )
            elif state is not None:
                self.status.object = (
                    f"<p>Design {count}: {state}; certificates shown {after}; "
                    "drawing the views...</p>"
                )

        self._publish(show)

    def _show_linear_views(self, controller, settings, count, begun) -> dict:
        """Show the pole map, then the loops and linear responses at the slider's sweep.

        Returns
        -------
        dict
            ``poles_s`` and ``responses_s``: when each was handed to the page, from the button [s].
        """
        lo, hi = settings.sweep_range_deg
        sweeps, poles = pole_map(controller, (lo, hi))

        def pole_views():
            self.pole_view.update(sweeps, poles, (lo, hi), count)
            self.sweep.param.update(start=lo, end=hi, value=min(max(self.sweep.value, lo), hi))

        self._publish(pole_views)
        poles_s = time.perf_counter() - begun
        sweep = min(max(float(self.sweep.value), lo), hi)
        view = loop_views(controller, sweep)
        self._publish(lambda: self._show_loops(view, sweep, count))
        return {"poles_s": poles_s, "responses_s": time.perf_counter() - begun}

    def show_kept(self) -> bool:
        """Show the default design that the server made as it warmed up, as design 1.

        A new page then opens with its views drawn, without designing (:func:`model.warm`).

        Returns
        -------
        bool
            Whether the page's controls are the kept design's settings, which are now shown.
        """
        kept = warm(self.settings())
        if kept is None or kept["sweep_deg"] != self.sweep.value:
            return False
        self.count = 1
        outcome = self.outcome = kept["outcome"]
        lo, hi = outcome.settings.sweep_range_deg
        self.table.object = views.certificate_table(outcome.rows, self.count)
        self.diagnosis.object = views.diagnosis_html(outcome.diagnosis)
        self.command.object = _command_html(outcome.settings)
        self.pole_view.update(*kept["poles"], (lo, hi), self.count)
        self._show_loops(kept["loops"], kept["sweep_deg"], self.count)
        self.flight_view.update(kept["run"]["result"], self.count)
        self.metrics.object = views.metrics_table(
            kept["run"]["metrics"], kept["run"]["wall_time_s"]
        )
        self.status.object = (
            f"<p>Design 1: certified and verified; answered: design and verification "
            f"{outcome.time_s:.2f} s as the server started; every view drawn with the page.</p>"
        )
        return True

    def _publish(self, show) -> None:
        """Show a view's new data: at once without a browser, else on the session's event loop.

        A Bokeh document may be changed only under its lock, on the server's event loop; the
        session's next-tick callback runs ``show`` there, and each callback's changes reach the
        browser on their own, so a view shows as soon as its data are ready.

        Parameters
        ----------
        show : callable
            Sets the panes' and figures' new data (no argument).
        """
        doc = self.document
        if doc is None or doc.session_context is None:
            show()
        else:
            doc.add_next_tick_callback(show)

    def settle(self) -> None:
        """Send each HTML pane again, unchanged, before the browser has the page's document.

        Panel sends an HTML pane the template's full stylesheets only at the pane's first
        update; the page is built with fewer. The browser then restyles the pane and lays the
        page out again. Done at the first design after the page opened, that design's
        certificates came 2.18 s after the button against 0.89-0.97 s with the panes settled
        (medians of 5 openings, twice); done once the page had loaded, the second tab's time
        responses came 2.3-3.7 s after the certificates in 6 of 8 openings. Done here, on the
        server's next tick after the page is built, the document the browser fetches already
        holds them, and a design's updates change only the panes' text.
        """
        for pane in (
            self.status,
            self.diagnosis,
            self.table,
            self.margins,
            self.metrics,
            self.command,
        ):
            pane.param.trigger("object")

    def _attach_nonlinear_run(self, event) -> None:
        """Put the nonlinear run's view into its tab the first time the tab is opened.

        Its figures (and their data, the latest design's run) then join the page's document, and
        its metrics pane is settled as :meth:`settle` does for the others.
        """
        nonlinear = self.tabs[NONLINEAR_TAB]
        if event.new != NONLINEAR_TAB or len(nonlinear):
            return
        nonlinear.extend([self.flight, self.metrics])
        self.metrics.param.trigger("object")

    def _clear_views(self) -> None:
        for view in (self.pole_view, self.loop_view, self.response_view, self.flight_view):
            for source in view.sources():
                source.data = {name: [] for name in source.data}
        self.margins.object = self.metrics.object = ""

    def _show_failed(self, exc: Exception) -> str:
        """The page after a design that raised an unexpected error: the error in the diagnosis."""
        text = str(exc).strip().splitlines()
        self.outcome = None
        self.table.object = ""
        self.diagnosis.object = views.diagnosis_html(
            [f"the design failed: {type(exc).__name__}: {text[0] if text else 'no message'}"]
        )
        return f"<p>Design {self.count}: failed (see the diagnosis).</p>"

    def _show_refused(self, line: str) -> str:
        self.outcome = None
        self.table.object = ""
        self.diagnosis.object = views.diagnosis_html([line])
        return f"<p>Design {self.count}: refused.</p>"

    def _show_loops(self, view: dict, sweep: float, count: int | None = None) -> None:
        self.loop_view.update(view, sweep, count)
        self.response_view.update(view, sweep, count)
        self.margins.object = views.margins_table(view["margins"])

    async def _on_sweep(self, event) -> None:
        """Redraw the loops at the slider's sweep while it moves, the latest position first.

        The loops are computed in a worker thread; a position reached meanwhile is computed
        next, and the positions passed over in between are skipped.
        """
        self._wanted_sweep = float(event.new)
        if self._sweeping:
            return
        self._sweeping = True
        try:
            while True:
                outcome, sweep = self.outcome, self._wanted_sweep
                if outcome is None or outcome.controller is None:
                    return
                try:
                    view = await asyncio.get_running_loop().run_in_executor(
                        None, loop_views, outcome.controller, sweep
                    )
                except WorkbenchError as err:
                    message = views.diagnosis_html([str(err)])
                    self._publish(lambda message=message: setattr(self.margins, "object", message))
                    return
                self._publish(
                    lambda view=view, sweep=sweep: self._show_loops(view, sweep, self.count)
                )
                if self._wanted_sweep == sweep:
                    return
        finally:
            self._sweeping = False

    # ------------------------------------------------------------------ exports
    def _json_file(self) -> io.StringIO:
        """The ``lpv design --json`` document of the last design."""
        if self.outcome is None or self.outcome.report is None:
            return io.StringIO(json.dumps({"error": "no design yet"}))
        return io.StringIO(json.dumps(self.outcome.report, default=float) + "\n")

    def _toml_file(self) -> io.StringIO:
        """The design file of the last design (``lpv design --config FILE`` reproduces it)."""
        if self.outcome is None:
            return io.StringIO("# no design yet\n")
        try:
            return io.StringIO(config_toml(self.outcome.settings))
        except ConfigError as err:
            return io.StringIO(
                f"# {err}\n# the same design: python -m workbench "
                + " ".join(command_line(self.outcome.settings))
                + "\n"
            )

    # ------------------------------------------------------------------ layout
    def layout(self):
        controls = pn.Column(
            "### Design",
            self.method,
            pn.Row(self.sweep_lo, self.sweep_hi),
            pn.Row(self.regions, self.overlap),
            pn.Row(self.gamma, self.decay),
            pn.Row(self.epsilon, self.pole_disk),
            pn.Row(self.W_e, self.W_u),
            pn.Row(self.gain_bound, self.rate_bound),
            self.strict,
            self.cache,
            self.button,
            "### Export",
            pn.Row(self.json_download, self.toml_download),
            width=340,
        )
        results = pn.Column(
            self.status,
            self.diagnosis,
            "### Certificates per region",
            self.table,
            self.command,
            self.tabs,
            sizing_mode="stretch_width",
        )
        return pn.Row(controls, results, sizing_mode="stretch_width")


class _Template(pn.template.VanillaTemplate):
    """Panel's Vanilla template without its web font, so that the page loads nothing from
    another host.

    The template links the Lato font's stylesheet on fonts.googleapis.com in the page's head, and
    a browser draws nothing until that request has ended: with the request held 3 s (Chromium,
    a Playwright route), the first design's certificates showed 5.1-5.3 s after the page was
    opened, against 2.1-2.4 s. The text is drawn in the browser's sans-serif font instead.
    """

    _resources: ClassVar[dict] = {"css": {}}


def page():
    """A new page for one browser session, showing the default design.

    The server's warm-up design (:func:`workbench.designer.model.warm`) is drawn with the page;
    without it the page designs the default settings once loaded. Its HTML panes are settled
    (:meth:`DesignerPage.settle`) before the browser fetches the document.

    Returns
    -------
    panel.template.VanillaTemplate
        The page (without the template's web font), served by :func:`workbench.designer.run`.
    """
    designer = DesignerPage()
    designer.document = pn.state.curdoc
    # the Vanilla template, not Bootstrap's: Bootstrap gives every pane that changes its whole
    # stylesheet (bootstrap.min.css) to restyle. A change's certificates then showed in 0.56-0.89 s,
    # against 0.52-0.79 s (Chromium, 12 changes each)
    template = _Template(title="hmv-workbench: LPV/LMI designer", main=[designer.layout()])
    if not designer.show_kept():
        pn.state.onload(designer._on_design)
    # before the browser fetches the document (it does once it has loaded the page's scripts)
    pn.state.curdoc.add_next_tick_callback(designer.settle)
    return template
