"""Response times of the browser designer in headless Chromium, from the change to the updated view.

The designer is served (``python -m workbench designer``, which designs the default settings
while it warms up) and driven by Playwright in Debian's Chromium. Two kinds of wait are timed:

* **page open**: from ``page.goto`` to the first design's certificate table, its pole map and its
  linear time responses in the browser;
* **a changed setting**: gamma is changed (alternately to two values not designed before in the
  run, so that each change is a fresh LMI design with the design cache off) and *Design* pressed;
  the times are from the click to the new certificate table, the new pole map, the new time
  responses, the verification verdict and every view (the nonlinear run included).

A view counts as updated when the browser holds the new content, never after a sleep: the
certificate table carries the design's number (``data-design``), and every figure's title starts
with ``design N:`` once its Bokeh data sources hold design N (the page sets the title with the
data, in the same document change). The page is polled every 25 ms (the times' resolution).

Run ``python benchmarks/bench_designer_browser.py [--opens 3] [--changes 2] [--regions 4]``.
It prints each time, the median of each, and the load average before and after (the server and
Chromium share the machine's cores with whatever else runs).
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run"]
#: how often the page is asked whether a view has changed [ms] (the times' resolution)
POLL_MS = 25

#: true once figure ``name``'s title names design ``n`` in the page's Bokeh documents
_TITLE_IS = (
    "([name, prefix]) => { if (typeof Bokeh === 'undefined') return false; "
    "for (const doc of Bokeh.documents) { const m = doc.get_model_by_name(name); "
    "if (m && m.text.startsWith(prefix)) return true; } return false; }"
)
#: every element matching a selector, in the document and in every shadow root (Panel's panes
#: render in shadow roots, which ``document.querySelectorAll`` does not enter)
_DEEP = (
    "(sel) => { const out = []; const walk = root => { out.push(...root.querySelectorAll(sel)); "
    "for (const el of root.querySelectorAll('*')) if (el.shadowRoot) walk(el.shadowRoot); }; "
    "walk(document); return out; }"
)
#: true once the certificate table shows design ``n``
_TABLE_IS = f"n => ({_DEEP})(`table.certificates[data-design='${{n}}']`).length > 0"
#: true once the status line says design ``n`` has been verified (or answered)
_STATUS_HAS = (
    f"([n, word]) => ({_DEEP})('p')"
    ".some(p => p.textContent.trim().startsWith(`Design ${n}:`) && p.textContent.includes(word))"
)


def _wait(page, script: str, arg, start: float, timeout_s: float = 180.0) -> float:
    """Seconds from ``start`` until ``script(arg)`` holds in the page (polled every 25 ms)."""
    page.wait_for_function(script, arg=arg, polling=POLL_MS, timeout=timeout_s * 1e3)
    return time.perf_counter() - start


def _views(page, n: int, start: float) -> dict[str, float]:
    """The times to design ``n``'s certificates, poles and time responses [s], in that order."""
    return {
        "certificates": _wait(page, _TABLE_IS, n, start),
        "poles": _wait(page, _TITLE_IS, ["hmv-poles-decay-title", f"design {n}: "], start),
        "time responses": _wait(
            page, _TITLE_IS, ["hmv-responses-disturbance-title", f"design {n}: "], start
        ),
    }


def _serve() -> tuple[subprocess.Popen, str]:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    server = subprocess.Popen(
        [sys.executable, "-m", "workbench", "designer", "--port", str(port)],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    url = f"http://127.0.0.1:{port}/"
    deadline = time.monotonic() + 300
    while True:
        try:
            urllib.request.urlopen(url, timeout=120).close()  # builds one page: may take seconds
            return server, url
        except OSError:
            if server.poll() is not None or time.monotonic() > deadline:
                server.kill()
                raise SystemExit(f"the designer did not serve {url}") from None
            time.sleep(0.2)


def measure(opens: int, changes: int, regions: int) -> tuple[list[dict], list[dict]]:
    """Open the page ``opens`` times and change gamma ``changes`` times on each.

    Parameters
    ----------
    opens : int
        Page openings, each in a new browser page.
    changes : int
        Fresh designs per opened page.
    regions : int
        Regions of the changed designs.

    Returns
    -------
    opened : list of dict
        Per opening, the seconds from ``goto`` to the certificates, poles and time responses.
    changed : list of dict
        Per change, the seconds from the click on *Design* to the certificates, poles, time
        responses, the verification verdict and every view.
    """
    from playwright.sync_api import sync_playwright

    server, url = _serve()
    opened, changed = [], []
    gammas = iter(f"{3.6 + 0.05 * k:.2f}" for k in range(opens * changes + 1))
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(
                executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True
            )
            try:
                for _ in range(opens):
                    page = browser.new_page(viewport={"width": 1400, "height": 1000})
                    start = time.perf_counter()
                    page.goto(url)
                    opened.append(_views(page, 1, start))
                    _wait(page, _STATUS_HAS, [1, "answered"], start)
                    page.locator(".hmv-regions input").fill(str(regions))
                    page.locator(".hmv-regions input").press("Tab")
                    page.locator(".hmv-cache input").uncheck()
                    for n in range(2, changes + 2):
                        page.locator(".hmv-gamma input").fill(next(gammas))
                        page.locator(".hmv-gamma input").press("Tab")
                        start = time.perf_counter()
                        page.locator(".hmv-design button").click()
                        row = _views(page, n, start)
                        row["verified"] = _wait(page, _STATUS_HAS, [n, "verified"], start)
                        row["every view"] = _wait(page, _STATUS_HAS, [n, "answered"], start)
                        changed.append(row)
                    page.close()
            finally:
                browser.close()
    finally:
        server.terminate()
        server.wait(timeout=30)
    return opened, changed


def _print(title: str, rows: list[dict]) -> None:
    print(title)
    for name in rows[0]:
        values = [r[name] for r in rows]
        listed = " ".join(f"{v:.2f}" for v in values)
        print(f"  {name:16s} median {statistics.median(values):5.2f} s   ({listed})")


def main(argv=None) -> int:
    """Run the benchmark and print its figures.

    Parameters
    ----------
    argv : list of str, optional
        The command line (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--opens", type=int, default=3, help="page openings (default 3)")
    parser.add_argument("--changes", type=int, default=2, help="changes per opening (default 2)")
    parser.add_argument("--regions", type=int, default=4, help="regions of the design (default 4)")
    args = parser.parse_args(argv)
    print(
        f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())} "
        f"({os.cpu_count()} cores)"
    )
    opened, changed = measure(args.opens, args.changes, args.regions)
    _print("page open -> the first design's view:", opened)
    _print(
        f"gamma changed, Design pressed ({args.regions} regions, fresh designs) -> view:", changed
    )
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
