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
import urllib.request
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]
#: The settings the test moves away from the defaults (gamma minimised needs a gain bound).
REGIONS, GAIN_BOUND = 5, 5.0


def _chromium() -> str | None:
    for candidate in ("/usr/bin/chromium", shutil.which("chromium"), shutil.which("chromium-browser")):
        if candidate and os.access(candidate, os.X_OK):
            return candidate
    return None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _workbench(*argv, timeout=120):
    return subprocess.run([sys.executable, "-m", "workbench", *argv], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, "MPLBACKEND": "Agg"})


def _workbench_json(proc: subprocess.Popen) -> dict:
    """The JSON a started ``workbench`` process prints, once it has exited with status 0."""
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    return json.loads(out)


def _start_workbench(*argv) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "workbench", *argv], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, "MPLBACKEND": "Agg"})


@pytest.fixture
def server():
    """The designer on a free local port; stopped (Ctrl-C) after the test."""
    port = _free_port()
    proc = subprocess.Popen([sys.executable, "-m", "workbench", "designer", "--port", str(port)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, "MPLBACKEND": "Agg"})
    url = f"http://127.0.0.1:{port}/"
    # wait for the server to answer; the deadline only stops a hang (at load 6-8 it took 21 s to serve)
    deadline = time.monotonic() + 300
    while True:
        try:
            with urllib.request.urlopen(url, timeout=2) as reply:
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


def _status(page, n: int, timeout_ms: int = 90_000) -> str:
    """The status line once design ``n`` has answered with every view drawn."""
    line = page.locator(".hmv-status p").get_by_text(re.compile(rf"Design {n}: .*answered"))
    line.wait_for(timeout=timeout_ms)
    return line.inner_text()


def _set(page, css: str, text: str) -> None:
    box = page.locator(f".{css} input")
    box.fill(text)
    box.press("Tab")                              # the widget takes its value on change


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
        pytest.skip("no Chromium found (/usr/bin/chromium or chromium on PATH): apt-get install chromium")
    return path


def test_designer_page_matches_the_command_line(chromium, server, tmp_path, request):
    sync_api = pytest.importorskip("playwright.sync_api", reason="the Playwright package is not installed")
    # the command line's answer for the page's settings, solved meanwhile in its own process
    cli = _start_workbench("lpv", "design", "--regions", str(REGIONS), "--gamma", "min", "--gain-bound",
                           str(GAIN_BOUND), "--no-cache", "--json")
    request.addfinalizer(lambda: cli.poll() is None and cli.kill())
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS, headless=True)
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 1000}, accept_downloads=True)
            page.goto(server)
            first = _status(page, 1)
            assert "certified and verified" in first
            # the default settings fix gamma = 3.5: every region's achieved level is the spec's
            assert page.locator("table.certificates td.gamma").all_inner_texts() == ["3.5"] * 4

            _set(page, "hmv-gamma", "minimise")
            _set(page, "hmv-regions", str(REGIONS))
            _set(page, "hmv-gain-bound", str(GAIN_BOUND))
            page.locator(".hmv-cache input").uncheck()      # solve afresh, as the command line below does
            clicked = time.perf_counter()
            page.locator(".hmv-design button").click()
            second = _status(page, 2)
            answered_s = time.perf_counter() - clicked
            shown = page.locator("table.certificates td.gamma").all_inner_texts()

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

            # a design refused at once: its status line, not the "designing" one before it, is what stays
            _set(page, "hmv-gamma", "fast")
            page.locator(".hmv-design button").click()
            assert "NOT usable" in _status(page, 3, timeout_ms=20_000)
            assert "gamma" in page.locator(".hmv-diagnosis li").first.inner_text()
        finally:
            browser.close()
    print(f"designer: design 2 answered in {answered_s:.2f} s from the click; {second}")

    expected = _workbench_json(cli)
    assert len(shown) == REGIONS
    assert shown == [format(r["synthesis"]["gamma"], ".6g") for r in expected["regions"]]
    assert len(set(shown)) > 1                 # minimised per region: not one number copied everywhere
    page_json = json.loads(json_file.read_text())
    _same_design(page_json, expected)

    from_file = _workbench_json(_start_workbench("lpv", "design", "--config", str(toml_file), "--no-cache", "--json"))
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
    from workbench.designer_model import Settings, run_design

    # gamma = 0.05 is below every frozen plant's own bound (the LMI layer reports bounded_real)
    outcome = run_design(Settings(gamma="0.05", n_regions=1, cache=False))
    assert not outcome.usable and outcome.controller is None
    assert outcome.rows[0]["family"] == "bounded_real"
    assert len(outcome.diagnosis) == 1 and "region 1" in outcome.diagnosis[0]
    assert outcome.rows[0]["status"] in outcome.diagnosis[0] and "(bounded_real)" in outcome.diagnosis[0]


def test_a_refused_control_is_one_line_on_the_page():
    from workbench.designer_app import DesignerPage

    page = DesignerPage()
    page.gamma.value = "fast"
    page._design_now()
    assert "gamma: must be a number &gt; 0 or &#x27;minimise&#x27;" in page.diagnosis.object
    page.gamma.value, page.overlap.value = "3.5", 3.0       # 3 deg bands do not fit 5 deg regions
    page._design_now()
    assert "lpv.overlap_deg" in page.diagnosis.object and page.outcome.controller is None
    assert "Traceback" not in page.diagnosis.object


@pytest.mark.parametrize("field, value, shown", [
    ("W_e", 1e300, "weights.W_e: every entry must be in (0, 1e+07]"),
    ("W_e", float("inf"), "W_e: must be a finite number"),
    ("W_u", 1e300, "weights.W_u: every entry must be in (0, 10000]"),
])
def test_a_huge_or_infinite_weight_is_refused_on_the_page(field, value, shown):
    import asyncio

    from workbench.designer_app import DesignerPage

    page = DesignerPage()
    getattr(page, field).value = value
    asyncio.run(page._on_design())
    assert "answered" in page.status.object or "refused" in page.status.object
    assert "designing" not in page.status.object
    assert shown in page.diagnosis.object.replace("&#x27;", "'")


def test_an_unexpected_failure_of_a_design_is_shown_not_left_designing(monkeypatch):
    import asyncio

    from workbench.designer_app import DesignerPage

    page = DesignerPage()

    def broken(show_status=True):
        raise RuntimeError("solver crashed\nsecond line")

    monkeypatch.setattr(page, "_design_now", broken)
    asyncio.run(page._on_design())
    assert page.status.object == "<p>Design 1: failed (see the diagnosis).</p>"
    assert "the design failed: RuntimeError: solver crashed" in page.diagnosis.object
    assert "second line" not in page.diagnosis.object and not page.button.disabled


def test_the_flown_schedule_is_the_designed_one():
    from lpv.schedule import scheduled_gain
    from nonlinear.vehicle import DEG
    from workbench.designer_model import Settings, run_design

    outcome = run_design(Settings())
    assert outcome.usable
    for region in outcome.report["regions"]:
        centre = 0.5 * sum(region["limits_deg"])
        np.testing.assert_allclose(scheduled_gain(centre * DEG, outcome.controller.pack()),
                                   region["synthesis"]["K"], rtol=1e-12)


def test_the_design_file_is_the_same_specification():
    import tomllib

    from lpv.design_config import design_spec
    from workbench.designer_model import Settings, _overrides, config_toml

    settings = Settings(gamma="minimise", n_regions=5, gain_bound=5.0, pole_disk=40.0, strict=True, W_e=3000.0)
    from_file = design_spec(tomllib.loads(config_toml(settings)))
    assert from_file == design_spec({}, _overrides(settings))
    assert from_file.lmi.gamma is None and from_file.n_regions == 5 and from_file.lmi.pole_disk == 40.0


def test_the_page_flies_the_schedule_as_lpv_ref9_does():
    """The static adapter with the design's gains, bands and trims flies ref [9]'s controller exactly."""
    from analysis.runs import simulate_quietly
    from hmv import make_controller, paper
    from workbench.designer_model import Settings, nonlinear_run, run_design

    outcome = run_design(Settings())
    page_run = nonlinear_run(outcome.controller)["result"]
    ref9_run = simulate_quietly(paper(), make_controller("lpv_ref9", outcome.controller.nominal)).result
    for signal in ("e_gamma", "e_phi", "e_psi", "u_x", "u_y", "u_z"):
        np.testing.assert_array_equal(page_run[signal], ref9_run[signal])


@pytest.mark.slow        # the pdlf design with its rate-bounded analysis: 10 s idle, 30 s under load
def test_a_pdlf_design_flies_its_own_gain_at_the_design_sweeps():
    """K(sigma) rebuilt from the report's X_i, Y_i and basis is the report's K at every design sweep."""
    from lpv.schedule import scheduled_gain
    from nonlinear.vehicle import DEG
    from safeio.errors import ConfigError
    from workbench.designer_model import Settings, command_line, config_toml, run_design

    settings = Settings(method="pdlf")
    outcome = run_design(settings)
    assert outcome.usable and len(outcome.rows) == 1
    for point in outcome.report["grid_points"]:       # every 5th sample of the flown table is a design sweep
        np.testing.assert_allclose(scheduled_gain(point["sigma_deg"] * DEG, outcome.controller.pack()), point["K"],
                                   rtol=1e-9, atol=1e-9 * np.max(np.abs(point["K"])))
    assert command_line(settings)[-5:] == ["--method", "pdlf", "--rate-bound", "10.0", "--json"]
    with pytest.raises(ConfigError, match="method"):
        config_toml(settings)


#: the page's figure panes and the figure view that draws each
FIGURE_VIEWS = {"poles": "pole_view", "loops": "loop_view", "responses": "response_view", "flight": "flight_view"}


def test_a_redraw_after_a_new_gamma_shows_the_new_design_not_the_old_one():
    """The kept figures, redrawn for a second design, are what new figures of that design show.

    Each view's PNG after the second design must be byte for byte that of a figure built afresh
    from the second design's own data, and differ from the first design's PNG; the figures
    themselves are the ones the page already had.
    """
    from workbench import designer_views as views
    from workbench.designer_app import DesignerPage
    from workbench.designer_model import loop_views, nonlinear_run, pole_map

    page = DesignerPage()
    page._design_now()
    first = {pane: getattr(page, pane).object for pane in FIGURE_VIEWS}
    figures = [getattr(page, view).figure for view in FIGURE_VIEWS.values()]
    first_gain = page.outcome.controller.pack()
    page.gamma.value = "6"
    page._design_now()
    outcome = page.outcome
    assert outcome.usable and page.table.object.count("<td class='gamma'>6</td>") == 4
    assert not np.array_equal(outcome.controller.pack(), first_gain)
    assert [getattr(page, view).figure for view in FIGURE_VIEWS.values()] == figures

    sweep = float(page.sweep.value)
    view = loop_views(outcome.controller, sweep)
    fresh = {"poles": views.PoleView().update(*pole_map(outcome.controller, outcome.settings.sweep_range_deg),
                                               outcome.settings.sweep_range_deg),
             "loops": views.LoopView().update(view, sweep), "responses": views.ResponseView().update(view, sweep),
             "flight": views.FlightView().update(nonlinear_run(outcome.controller)["result"])}
    for name, png in fresh.items():
        shown = getattr(page, name).object
        assert shown[:8] == b"\x89PNG\r\n\x1a\n"
        assert shown == png, f"{name}: the redrawn figure is not that of the new design"
        assert shown != first[name], f"{name}: still the first design's figure"
        _every_curve_inside_its_axes(getattr(page, FIGURE_VIEWS[name]))
    # the loop figure's curves are the new design's |S|, not the first one's
    s_roll = page.loop_view._lines[0][0].get_ydata()
    np.testing.assert_array_equal(s_roll, 20 * np.log10(view["S"][0]))


def _every_curve_inside_its_axes(view) -> None:
    """Every plotted point of a figure view lies within the limits its axes show (they rescaled)."""
    for ax in view.axes:
        points = [np.column_stack(line.get_data()) for line in ax.get_lines() if line.get_transform() is ax.transData]
        points += [c.get_offsets() for c in ax.collections if c.get_offset_transform() is ax.transData]
        points = np.vstack([p for p in points if len(p)]).astype(float)
        points = points[np.isfinite(points).all(axis=1)]
        (x0, x1), (y0, y1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
        assert points.size and (x0 <= points[:, 0].min() and points[:, 0].max() <= x1), ax.get_xlim()
        assert y0 <= points[:, 1].min() and points[:, 1].max() <= y1, (ax.get_ylim(), points[:, 1].min())
