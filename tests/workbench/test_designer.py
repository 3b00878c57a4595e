"""The browser designer (``python -m workbench designer``) driven by a real headless Chromium.

The page's figures are checked against the command line, which is the known answer: the achieved
gamma per region must equal what ``lpv design --json`` prints for the same settings, and the
TOML file the page exports must make ``lpv design --config FILE`` print the same design.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.parse
import urllib.request
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
#: The settings the test moves away from the defaults (gamma minimised needs a gain bound).
REGIONS, GAIN_BOUND = 5, 5.0


def _chromium() -> str | None:
    for candidate in (
        "/usr/bin/chromium",
        shutil.which("chromium"),
        shutil.which("chromium-browser"),
    ):
        if candidate and os.access(candidate, os.X_OK):
            return candidate
    return None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _workbench(*argv, timeout=120):
    return subprocess.run(
        [sys.executable, "-m", "workbench", *argv],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )


def _workbench_json(proc: subprocess.Popen) -> dict:
    """The JSON a started ``workbench`` process prints, once it has exited with status 0."""
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    return json.loads(out)


def _start_workbench(*argv) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "workbench", *argv],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )


@pytest.fixture
def server():
    """The designer on a free local port; stopped (Ctrl-C) after the test."""
    port = _free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "workbench", "designer", "--port", str(port)],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    url = f"http://127.0.0.1:{port}/"
    # wait for the server to answer; the deadline only stops a hang (at load 6-8 it took 21 s to
    # serve).
    # Each request builds a page: a request given up early would leave the server building pages
    # for requests nobody reads, so one request may take as long as the deadline leaves.
    deadline = time.monotonic() + 300
    while True:
        try:
            with urllib.request.urlopen(
                url, timeout=max(2.0, deadline - time.monotonic())
            ) as reply:
                assert reply.status == 200
            break
        except OSError:
            if proc.poll() is not None or time.monotonic() > deadline:
                proc.kill()
                pytest.fail(f"the designer did not serve {url}: {proc.stdout.read()}")
            time.sleep(0.2)
    yield url
    proc.send_signal(signal.SIGINT)
    try:
        status = proc.wait(timeout=120)
        # Ctrl-C stops the server: 0 when the server's loop takes it, 130 when it lands in the command line
        assert status in (0, 130), f"status {status}: {proc.stdout.read()}"
    finally:
        if proc.poll() is None:
            proc.kill()


#: counts the changes of any model's stylesheets that reach the page's Bokeh documents
_COUNT_STYLESHEET_CHANGES = (
    "() => { window.hmvStylesheetChanges = 0; for (const doc of Bokeh.documents) "
    "doc.on_change(ev => { if (ev.attr === 'stylesheets') window.hmvStylesheetChanges += 1; }); }"
)


def _host(url: str) -> str | None:
    """The host (and port) a request of the page goes to; None for one that goes to none (a data:
    or blob: URL)."""
    parts = urllib.parse.urlsplit(url)
    return parts.netloc if parts.scheme in ("http", "https", "ws", "wss") else None


def _status(page, n: int, timeout_ms: int = 90_000) -> str:
    """The status line once design ``n`` has answered with every view drawn."""
    line = page.locator(".hmv-status p").get_by_text(re.compile(rf"Design {n}: .*answered"))
    line.wait_for(timeout=timeout_ms)
    return line.inner_text()


def _set(page, css: str, text: str) -> None:
    box = page.locator(f".{css} input")
    box.fill(text)
    box.press("Tab")  # the widget takes its value on change


def _regions(report: dict) -> list[tuple[str, float | None]]:
    return [(r["synthesis"]["status"], r["synthesis"]["gamma"]) for r in report["regions"]]


def _same_design(a: dict, b: dict) -> None:
    """Two ``lpv design --json`` documents of one design (times and cache notes aside)."""
    assert a["spec"] == b["spec"]
    assert a["certified"] == b["certified"]
    for ra, rb in zip(a["regions"], b["regions"], strict=True):
        assert ra["synthesis"]["status"] == rb["synthesis"]["status"]
        assert ra["synthesis"]["gamma"] == pytest.approx(rb["synthesis"]["gamma"], rel=1e-6)
        np.testing.assert_allclose(ra["synthesis"]["K"], rb["synthesis"]["K"], rtol=1e-5, atol=1e-6)
    assert a["verification"]["agrees"] == b["verification"]["agrees"]


@pytest.fixture
def chromium():
    """The Chromium executable; skips (with the reason) when no browser can be had."""
    path = _chromium()
    if path is None:
        pytest.skip(
            "no Chromium found (/usr/bin/chromium or chromium on PATH): apt-get install chromium"
        )
    return path


#: Finds a model of the page's Bokeh documents by its name (``hmv-<view>-<part>``).
_FIND = ("name => { for (const doc of Bokeh.documents) { "
         "const m = doc.get_model_by_name(name); if (m) return m; } }")


def _title_of(page, view: str, n: int, timeout_ms: int = 90_000) -> float:
    """Wait until a figure's title names design ``n``; the time it took [s]."""
    start = time.perf_counter()
    page.wait_for_function(
        f"([name, prefix]) => {{ const m = ({_FIND})(name); "
        "return m !== undefined && m.text.startsWith(prefix); }",
        arg=[f"hmv-{view}-title", f"design {n}: "],
        timeout=timeout_ms,
    )
    return time.perf_counter() - start


#: Records, on every animation frame from now on, when each view first shows design ``n`` [s]
#: (in ``window.hmvSeen``): the certificate table (its ``data-design``, in Panel's shadow roots)
#: and the titles the page sets with the figures' data.
_WATCH = (
    "n => { const seen = {}; window.hmvSeen = seen; const t0 = performance.now(); "
    "const deep = sel => { const out = []; const walk = root => { "
    "out.push(...root.querySelectorAll(sel)); for (const el of root.querySelectorAll('*')) "
    "if (el.shadowRoot) walk(el.shadowRoot); }; walk(document); return out; }; "
    f"const title = name => {{ const m = ({_FIND})(name); return m ? m.text : ''; }}; "
    "const marks = { certificates: () => "
    "deep(`table.certificates[data-design='${n}']`).length > 0, "
    "poles: () => title('hmv-poles-decay-title').startsWith(`design ${n}: `), "
    "'time responses': () => title('hmv-responses-disturbance-title')"
    ".startsWith(`design ${n}: `), "
    "'nonlinear run': () => title('hmv-flight-attitude-title').startsWith(`design ${n}: `) }; "
    "const tick = () => { for (const [k, f] of Object.entries(marks)) "
    "if (!(k in seen) && f()) seen[k] = (performance.now() - t0) / 1e3; "
    "if (Object.keys(seen).length < 4) requestAnimationFrame(tick); }; "
    "requestAnimationFrame(tick); }"
)


def _columns(page, source: str) -> dict[str, np.ndarray]:
    """The columns of one of the page's Bokeh sources, as the browser holds them."""
    data = page.evaluate(
        f"name => {{ const m = ({_FIND})(name); const out = {{}}; "
        "for (const [k, v] of m.data.entries ? m.data.entries() : Object.entries(m.data)) "
        "out[k] = Array.from(v); return out; }",
        f"hmv-{source}",
    )
    return {key: np.asarray(values, dtype=float) for key, values in data.items()}


def _check_views_in_the_browser(page, regions: int) -> None:
    """What the browser shows of a usable design: every pole stable, steps that settle."""
    from workbench.designer.model import POLE_SWEEPS

    stable, unstable = _columns(page, "poles-stable"), _columns(page, "poles-unstable")
    plane = _columns(page, "poles-plane")
    assert len(unstable["sweep"]) == 0 and np.all(stable["decay"] > 0)
    assert len(stable["sweep"]) == len(plane["re"]) and len(plane["re"]) % POLE_SWEEPS == 0
    np.testing.assert_allclose(np.unique(plane["sweep"]), np.linspace(5.0, 25.0, POLE_SWEEPS))
    np.testing.assert_array_equal(np.sort(-plane["re"]), np.sort(stable["decay"]))
    steps = _columns(page, "responses-steps")
    assert steps["t"][0] == 0.0 and steps["t"][-1] == pytest.approx(10.0)
    for axis in ("gamma", "phi", "psi"):
        assert steps[axis][-1] == pytest.approx(1.0, abs=0.01), (
            axis
        )  # a unit command step is followed
        error = np.abs(steps[f"e_{axis}"])  # a disturbance step is rejected
        assert error.max() > 0.5 and error[-1] < 0.05 * error.max(), axis
    assert page.locator("table.certificates tr[data-region]").count() == regions


def test_designer_page_matches_the_command_line(chromium, server, tmp_path, request):
    """The page against the command line, and its views' content in the browser after a change.

    The times from opening the page, and from the click on *Design*, to each updated view are
    printed (not asserted: they follow the machine's load).
    """
    sync_api = pytest.importorskip(
        "playwright.sync_api", reason="the Playwright package is not installed"
    )
    # the command line's answer for the page's settings, solved meanwhile in its own process
    cli = _start_workbench(
        "lpv",
        "design",
        "--regions",
        str(REGIONS),
        "--gamma",
        "min",
        "--gain-bound",
        str(GAIN_BOUND),
        "--no-cache",
        "--json",
    )
    request.addfinalizer(lambda: cli.poll() is None and cli.kill())
    times = {}
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS, headless=True)
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 1000}, accept_downloads=True)
            hosts = set()  # every host the page asks for something (a stylesheet, a font, ...)
            page.on("request", lambda req: hosts.add(_host(req.url)))
            opened = time.perf_counter()
            page.goto(server)
            times["open: page loaded"] = time.perf_counter() - opened
            page.locator("table.certificates td.gamma").first.wait_for(timeout=90_000)
            times["open: certificates"] = time.perf_counter() - opened
            times["open: poles"] = _title_of(page, "poles-decay", 1) + times["open: certificates"]
            first = _status(page, 1)
            times["open: every view"] = time.perf_counter() - opened
            # the nonlinear run's view joins the page when its tab is first opened
            assert page.evaluate(f"() => ({_FIND})('hmv-flight-attitude-title') === undefined")
            page.locator(".bk-tab", has_text="Nonlinear paper scenario").first.click()
            _title_of(page, "flight-attitude", 1)
            page.locator(".bk-tab", has_text="Poles against sweep").first.click()
            assert "certified and verified" in first
            # nothing from another host: the page must open the same without a network
            assert hosts - {None} == {_host(server)}
            # the default settings fix gamma = 3.5: every region's achieved level is the spec's
            assert page.locator("table.certificates td.gamma").all_inner_texts() == ["3.5"] * 4
            _check_views_in_the_browser(page, 4)
            first_steps = _columns(page, "responses-steps")

            _set(page, "hmv-gamma", "minimise")
            _set(page, "hmv-regions", str(REGIONS))
            _set(page, "hmv-gain-bound", str(GAIN_BOUND))
            page.locator(
                ".hmv-cache input"
            ).uncheck()  # solve afresh, as the command line below does
            page.evaluate(_WATCH, 2)
            page.evaluate(_COUNT_STYLESHEET_CHANGES)
            clicked = time.perf_counter()
            page.locator(".hmv-design button").click()
            page.locator("table.certificates[data-design='2']").wait_for(timeout=90_000)
            shown_early = page.locator("table.certificates td.gamma").all_inner_texts()
            second = _status(page, 2)
            times["change: every view"] = time.perf_counter() - clicked
            # the views showed the new design in the order the page sends them, cheap ones first
            seen = page.evaluate("window.hmvSeen")
            order = ["certificates", "poles", "time responses", "nonlinear run"]
            assert set(seen) == set(order), seen
            assert [seen[k] for k in order] == sorted(seen.values()), seen
            times.update({f"change: {k}": v for k, v in seen.items()})
            # the panes were settled before the browser fetched the page: the first design sends
            # no pane new stylesheets (which the browser would restyle before showing it)
            assert page.evaluate("window.hmvStylesheetChanges") == 0
            shown = page.locator("table.certificates td.gamma").all_inner_texts()
            assert shown_early == shown  # the certificates shown first are the design's
            statuses = page.locator("table.certificates td.status").all_inner_texts()
            _check_views_in_the_browser(page, REGIONS)
            assert not np.array_equal(
                _columns(page, "responses-steps")["e_gamma"], first_steps["e_gamma"]
            )

            with page.expect_download() as download:
                page.locator(".hmv-toml button, .hmv-toml a").first.click()
            toml_file = tmp_path / "design.toml"
            download.value.save_as(toml_file)
            with page.expect_download() as download:
                page.locator(".hmv-json button, .hmv-json a").first.click()
            json_file = tmp_path / "design.json"
            download.value.save_as(json_file)
            page.locator(".bk-tab", has_text="Nonlinear paper scenario").first.click()
            page.wait_for_timeout(500)
            page.screenshot(path=str(tmp_path / "designer.png"), full_page=True)
            assert _title_of(page, "flight-attitude", 2) >= 0.0
            flown = _columns(page, "flight-run")
            assert 100 < len(flown["t"]) and np.all(
                np.isfinite(np.concatenate(list(flown.values())))
            )

            # a design refused at once: its status line, not the "designing" one before it, is what stays
            _set(page, "hmv-gamma", "fast")
            page.locator(".hmv-design button").click()
            assert "NOT usable" in _status(page, 3, timeout_ms=20_000)
            assert "gamma" in page.locator(".hmv-diagnosis li").first.inner_text()
        finally:
            browser.close()
    print(
        f"designer, load {os.getloadavg()[0]:.1f}: "
        + ", ".join(f"{k} {v:.2f} s" for k, v in times.items())
        + f"; {first} {second}"
    )

    expected = _workbench_json(cli)
    assert len(shown) == REGIONS
    assert shown == [format(r["synthesis"]["gamma"], ".6g") for r in expected["regions"]]
    assert statuses == [r["synthesis"]["status"] for r in expected["regions"]]
    assert len(set(shown)) > 1  # minimised per region: not one number copied everywhere
    page_json = json.loads(json_file.read_text())
    _same_design(page_json, expected)

    from_file = _workbench_json(
        _start_workbench("lpv", "design", "--config", str(toml_file), "--no-cache", "--json")
    )
    _same_design(from_file, page_json)
    assert (tmp_path / "designer.png").stat().st_size > 10_000


@pytest.mark.parametrize("port", ["0", "65536", "http"])
def test_a_port_out_of_range_exits_2_with_one_line(port):
    run = _workbench("designer", "--port", port, timeout=300)
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "--port" in lines[0]


def test_an_occupied_port_exits_2_with_one_line():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        run = _workbench("designer", "--port", str(taken.getsockname()[1]), timeout=300)
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "--port" in lines[0] and "in use" in lines[0]


# --- the page's model, without a browser --------------------------------------------------------


def test_an_infeasible_design_is_a_diagnosis_naming_its_constraint_family():
    from workbench.designer.model import Settings, run_design

    # gamma = 0.05 is below every frozen plant's own bound (the LMI layer reports bounded_real)
    outcome = run_design(Settings(gamma="0.05", n_regions=1, cache=False))
    assert not outcome.usable and outcome.controller is None
    assert outcome.rows[0]["family"] == "bounded_real"
    assert len(outcome.diagnosis) == 1 and "region 1" in outcome.diagnosis[0]
    assert (
        outcome.rows[0]["status"] in outcome.diagnosis[0]
        and "(bounded_real)" in outcome.diagnosis[0]
    )


def test_a_refused_control_is_one_line_on_the_page():
    from workbench.designer.app import DesignerPage

    page = DesignerPage()
    page.gamma.value = "fast"
    page._design_now()
    assert "gamma: must be a number &gt; 0 or &#x27;minimise&#x27;" in page.diagnosis.object
    page.gamma.value, page.overlap.value = "3.5", 3.0  # 3 deg bands do not fit 5 deg regions
    page._design_now()
    assert "lpv.overlap_deg" in page.diagnosis.object and page.outcome.controller is None
    assert "Traceback" not in page.diagnosis.object


@pytest.mark.parametrize(
    "field, value, shown",
    [
        ("W_e", 1e300, "weights.W_e: every entry must be in (0, 1e+07]"),
        ("W_e", float("inf"), "W_e: must be a finite number"),
        ("W_u", 1e300, "weights.W_u: every entry must be in (0, 10000]"),
    ],
)
def test_a_huge_or_infinite_weight_is_refused_on_the_page(field, value, shown):
    import asyncio

    from workbench.designer.app import DesignerPage

    page = DesignerPage()
    getattr(page, field).value = value
    asyncio.run(page._on_design())
    assert "answered" in page.status.object or "refused" in page.status.object
    assert "designing" not in page.status.object
    assert shown in page.diagnosis.object.replace("&#x27;", "'")


def test_an_unexpected_failure_of_a_design_is_shown_not_left_designing(monkeypatch):
    import asyncio

    from workbench.designer.app import DesignerPage

    page = DesignerPage()

    def broken(show_status=True):
        raise RuntimeError("solver crashed\nsecond line")

    monkeypatch.setattr(page, "_design_now", broken)
    asyncio.run(page._on_design())
    assert page.status.object == "<p>Design 1: failed (see the diagnosis).</p>"
    assert "the design failed: RuntimeError: solver crashed" in page.diagnosis.object
    assert "second line" not in page.diagnosis.object and not page.button.disabled


def test_the_flown_schedule_is_the_designed_one():
    from lpv.controllers.schedule import scheduled_gain
    from nonlinear.vehicle import DEG
    from workbench.designer.model import Settings, run_design

    outcome = run_design(Settings())
    assert outcome.usable
    for region in outcome.report["regions"]:
        centre = 0.5 * sum(region["limits_deg"])
        np.testing.assert_allclose(
            scheduled_gain(centre * DEG, outcome.controller.pack()),
            region["synthesis"]["K"],
            rtol=1e-12,
        )


def test_the_design_file_is_the_same_specification():
    import tomllib

    from lpv.design_config import design_spec
    from workbench.designer.model import Settings, _overrides, config_toml

    settings = Settings(
        gamma="minimise", n_regions=5, gain_bound=5.0, pole_disk=40.0, strict=True, W_e=3000.0
    )
    from_file = design_spec(tomllib.loads(config_toml(settings)))
    assert from_file == design_spec({}, _overrides(settings))
    assert (
        from_file.lmi.gamma is None and from_file.n_regions == 5 and from_file.lmi.pole_disk == 40.0
    )


def test_the_page_flies_the_schedule_as_lpv_ref9_does():
    """The static adapter with the design's gains, bands and trims flies ref [9]'s controller exactly."""
    from analysis.runs import simulate_quietly
    from hmv import make_controller, paper
    from workbench.designer.model import Settings, nonlinear_run, run_design

    outcome = run_design(Settings())
    page_run = nonlinear_run(outcome.controller)["result"]
    ref9_run = simulate_quietly(
        paper(), make_controller("lpv_ref9", outcome.controller.nominal)
    ).result
    for signal in ("e_gamma", "e_phi", "e_psi", "u_x", "u_y", "u_z"):
        np.testing.assert_array_equal(page_run[signal], ref9_run[signal])


@pytest.mark.slow  # the pdlf design with its rate-bounded analysis: 10 s idle, 30 s under load
def test_a_pdlf_design_flies_its_own_gain_at_the_design_sweeps():
    """K(sigma) rebuilt from the report's X_i, Y_i and basis is the report's K at every design sweep."""
    from lpv.controllers.schedule import scheduled_gain
    from nonlinear.vehicle import DEG
    from safeio.errors import ConfigError
    from workbench.designer.model import Settings, command_line, config_toml, run_design

    settings = Settings(method="pdlf")
    outcome = run_design(settings)
    assert outcome.usable and len(outcome.rows) == 1
    for point in outcome.report[
        "grid_points"
    ]:  # every 5th sample of the flown table is a design sweep
        np.testing.assert_allclose(
            scheduled_gain(point["sigma_deg"] * DEG, outcome.controller.pack()),
            point["K"],
            rtol=1e-9,
            atol=1e-9 * np.max(np.abs(point["K"])),
        )
    assert command_line(settings)[-5:] == ["--method", "pdlf", "--rate-bound", "10.0", "--json"]
    with pytest.raises(ConfigError, match="method"):
        config_toml(settings)


#: the page's figure panes and the figure view that draws each
FIGURE_VIEWS = {
    "poles": "pole_view",
    "loops": "loop_view",
    "responses": "response_view",
    "flight": "flight_view",
}


def _shown(view) -> dict:
    """Every column of every source of a figure view, as arrays."""
    return {
        (source.name, key): np.asarray(values)
        for source in view.sources()
        for key, values in source.data.items()
    }


def test_a_redraw_after_a_new_gamma_shows_the_new_design_not_the_old_one():
    """The kept figures, updated for a second design, show what new figures of that design show.

    Each view's data after the second design must be those of a view built afresh from the
    second design's own data, and differ from the first design's; the figures and the Bokeh
    panes are the ones the page already had.
    """
    from workbench.designer import views
    from workbench.designer.app import DesignerPage
    from workbench.designer.model import loop_views, nonlinear_run, pole_map

    page = DesignerPage()
    page._design_now()
    first = {name: _shown(getattr(page, view)) for name, view in FIGURE_VIEWS.items()}
    figures = [getattr(page, view).layout for view in FIGURE_VIEWS.values()]
    first_gain = page.outcome.controller.pack()
    page.gamma.value = "6"
    page._design_now()
    outcome = page.outcome
    assert outcome.usable and page.table.object.count("<td class='gamma'>6</td>") == 4
    assert not np.array_equal(outcome.controller.pack(), first_gain)
    assert [getattr(page, view).layout for view in FIGURE_VIEWS.values()] == figures
    assert [getattr(page, pane).object for pane in FIGURE_VIEWS] == figures

    sweep = float(page.sweep.value)
    view = loop_views(outcome.controller, sweep)
    fresh = {
        "poles": views.PoleView(),
        "loops": views.LoopView(),
        "responses": views.ResponseView(),
        "flight": views.FlightView(),
    }
    fresh["poles"].update(
        *pole_map(outcome.controller, outcome.settings.sweep_range_deg),
        outcome.settings.sweep_range_deg,
    )
    fresh["loops"].update(view, sweep)
    fresh["responses"].update(view, sweep)
    fresh["flight"].update(nonlinear_run(outcome.controller)["result"])
    for name, new_view in fresh.items():
        shown, expected = _shown(getattr(page, FIGURE_VIEWS[name])), _shown(new_view)
        assert shown.keys() == expected.keys()
        assert any(len(values) for values in shown.values()), f"{name}: nothing shown"
        for key, values in expected.items():
            np.testing.assert_array_equal(shown[key], values, err_msg=f"{name} {key}")
        assert any(
            not np.array_equal(shown[key], first[name][key]) for key in shown if len(shown[key])
        ), f"{name}: still the first design's data"
    # the loop figure's curves are the new design's |S| in dB, the responses its own steps
    np.testing.assert_array_equal(
        page.loop_view.data("gains")["S_roll"], 20 * np.log10(view["S"][0])
    )
    np.testing.assert_array_equal(page.response_view.data("steps")["gamma"], view["command"][0])
    assert page.pole_view.top.title.text.startswith(f"design {page.count}: ")


def test_a_flight_view_sends_at_most_its_point_budget_and_keeps_the_ends():
    """The nonlinear run's curves are every k-th sample: first sample kept, at most FLIGHT_POINTS."""
    from workbench.designer import views

    for n in (10, views.FLIGHT_POINTS, views.FLIGHT_POINTS + 1, 7 * views.FLIGHT_POINTS + 3):
        t = np.linspace(0.0, 1.0, n)
        signals = {
            name: np.sin(t + k)
            for k, name in enumerate(
                [
                    "gamma",
                    "phi",
                    "psi",
                    "gamma_c",
                    "phi_c",
                    "psi_c",
                    "e_gamma",
                    "e_phi",
                    "e_psi",
                    "u_x",
                    "u_y",
                    "u_z",
                ]
            )
        }
        view = views.FlightView()
        view.update(_Result(t, signals))
        shown = view.data("run")
        assert len(shown["t"]) <= views.FLIGHT_POINTS and shown["t"][0] == 0.0
        step = int(np.ceil(n / views.FLIGHT_POINTS))
        np.testing.assert_array_equal(shown["t"], t[::step])
        np.testing.assert_allclose(shown["e_phi"], np.degrees(signals["e_phi"][::step]))
        np.testing.assert_array_equal(shown["u_z"], signals["u_z"][::step])


class _Result:
    """A stand-in for a SimResult: ``t`` and the signals by name."""

    def __init__(self, t, signals):
        self.t, self._signals = t, signals

    def __getitem__(self, name):
        return self._signals[name]


def test_moving_the_sweep_slider_redraws_the_loops_at_the_new_sweep():
    """The slider's callback shows the loops and responses that loop_views gives at its sweep."""
    import asyncio
    from types import SimpleNamespace

    from workbench.designer.app import DesignerPage
    from workbench.designer.model import loop_views

    page = DesignerPage()
    page._design_now()
    before = np.array(page.response_view.data("steps")["e_gamma"])
    asyncio.run(page._on_sweep(SimpleNamespace(new=22.5)))
    expected = loop_views(page.outcome.controller, 22.5)
    shown_steps, shown_gains = page.response_view.data("steps"), page.loop_view.data("gains")
    np.testing.assert_array_equal(shown_steps["e_gamma"], expected["disturbance"][0])
    np.testing.assert_array_equal(shown_gains["T_yaw"], 20 * np.log10(expected["T"][2]))
    assert not np.array_equal(before, expected["disturbance"][0])
    assert "at sweep 22.5 deg" in page.response_view.d_fig.title.text and not page._sweeping


def test_a_new_page_shows_the_warm_up_design_as_design_1():
    """A page whose controls are the defaults opens with the server's warm-up design drawn.

    The known answer is the same design made again (from the design cache) and its pole map
    computed afresh: the page must show those certificates and poles, numbered design 1, and a
    page with another setting must not be given the kept design.
    """
    from workbench.designer import model
    from workbench.designer.app import DesignerPage

    model.warm_up()
    page = DesignerPage()
    assert page.show_kept() and page.count == 1 and page.outcome.usable
    again = model.run_design(model.Settings())
    assert [(r["status"], r["gamma"]) for r in page.outcome.rows] == [
        (r["status"], r["gamma"]) for r in again.rows
    ]
    np.testing.assert_array_equal(page.outcome.controller.pack(), again.controller.pack())
    _, poles = model.pole_map(again.controller, again.settings.sweep_range_deg)
    np.testing.assert_allclose(
        np.sort(page.pole_view.data("plane")["re"]), np.sort(poles.real.ravel()), rtol=1e-12
    )
    assert "data-design='1'" in page.table.object and "answered" in page.status.object
    for figure in (page.pole_view.top, page.response_view.d_fig, page.flight_view.a_fig):
        assert figure.title.text.startswith("design 1: ")
    other = DesignerPage()
    other.gamma.value = "3.6"
    assert not other.show_kept() and other.outcome is None and other.count == 0


def test_a_fresh_design_is_handed_over_before_its_verification(monkeypatch):
    """``run_design``'s ``on_designed`` gets the outcome's rows and schedule before verifying."""
    import lpv.analysis.verify as verify_module
    from workbench.designer import model

    events = []
    verify_design = verify_module.verify_design

    def verify(*args, **kwargs):
        events.append("verify")
        return verify_design(*args, **kwargs)

    monkeypatch.setattr(verify_module, "verify_design", verify)
    outcome = model.run_design(
        model.Settings(gamma="3.6", cache=False),
        lambda rows, controller: events.append(("designed", rows, controller)),
    )
    assert outcome.usable and [e if e == "verify" else e[0] for e in events] == [
        "designed",
        "verify",
    ]
    assert events[0][1] == outcome.rows
    np.testing.assert_array_equal(events[0][2].pack(), outcome.controller.pack())
