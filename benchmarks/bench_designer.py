"""Speed of one full update of the browser designer: the design, its verification and every view.

Measured in one warm process (a first update, not timed, loads the compiled plant functions, the
fonts and the figures), on the page object that the server builds for a session
(:class:`workbench.designer.app.DesignerPage`) with its Bokeh models made, so that every pane is
rendered as it is for a browser (the new data of every figure, the HTML of every table). Each timed
update is the Design button's work, :meth:`DesignerPage._design_now`, with the design cache off
(a fresh design) unless ``--cache``:

* ``design``: :func:`workbench.designer.model.run_design`, the LMI design with its fine-grid
  verification (and the views' data that a fresh design shows before its verification);
* ``view data``: the pole map, the loops and linear responses at the slider's sweep, the
  nonlinear paper-scenario run (:func:`pole_map`, :func:`loop_views`, :func:`nonlinear_run`);
* ``figures``: the rest of the update: the four Bokeh figures' new data (the browser draws
  them; ``bench_designer_views.py`` times each), the tables and the status line;
* ``full update``: all of it, from the button's callback to the last pane set, in wall time and
  in the process's CPU time (on a shared machine the CPU time follows the load less);
* ``workers' CPU``: the CPU time of the designer's worker processes in the update (the regions'
  LMI problems, solved side by side on them, :mod:`workbench.designer.pool`), which the server's
  own CPU time does not count.

The worker processes are started once before the first update, as the server starts them
(``--serial``: none, every region solved in this process, one after the other).

What a user waits for in the browser, from the click to each updated view, is timed by
``bench_designer_browser.py`` (headless Chromium against a served page).

Run ``python benchmarks/bench_designer.py [--repeats 7] [--regions 4] [--cache] [--serial]``.
It prints the median and the range of each part and the load average before and after.
"""

from __future__ import annotations

import argparse
import functools
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: the view-data functions of the model that the page calls
DATA_PARTS = ("pole_map", "loop_views", "nonlinear_run")


def _timed(totals: dict, name: str, function):
    """``function`` adding its wall time to ``totals[name]``, and to ``totals[name + " in design"]``
    when it runs inside the timed design (the views a fresh design shows before its verification)."""
    @functools.wraps(function)
    def wrapper(*args, **kwargs):
        inside = totals.get("designing", False)
        totals["designing"] = inside or name == "design"
        start = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            spent = time.perf_counter() - start
            totals[name] = totals.get(name, 0.0) + spent
            if inside:
                totals[name + " in design"] = totals.get(name + " in design", 0.0) + spent
            totals["designing"] = inside
    return wrapper


def _cpu_of(pids) -> float:
    """The CPU time (user + system) that the processes ``pids`` have used so far [s] (Linux)."""
    total = 0.0
    for pid in pids:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    return total


def _worker_pids() -> list[int]:
    from workbench.designer import pool

    return list(pool._pool._processes) if pool._pool is not None else []


def page_updates(repeats: int, regions: int, cache: bool) -> list[dict]:
    """Time ``repeats`` full updates of one page (after one untimed warm-up update).

    Parameters
    ----------
    repeats : int
        Timed updates.
    regions : int
        Regions of the regional design.
    cache : bool
        Use the design cache (a hit after the warm-up) instead of designing afresh.

    Returns
    -------
    list of dict
        Per update: ``design``, ``view data``, ``figures``, ``full update`` (wall),
        ``full update, CPU`` (the process's CPU time, which the machine's load changes less) and
        ``workers' CPU`` (the worker processes' CPU time) [s].
    """
    from workbench.designer import app as designer_app

    totals: dict = {}
    designer_app.run_design = _timed(totals, "design", designer_app.run_design)
    for name in DATA_PARTS:
        setattr(designer_app, name, _timed(totals, name, getattr(designer_app, name)))
    page = designer_app.DesignerPage()
    page.layout().get_root()             # the Bokeh models: every pane set now renders as for a browser
    page.tabs.active = designer_app.NONLINEAR_TAB   # and the nonlinear run's, as once its tab is open
    page.regions.value = regions
    page.cache.value = cache
    rows = []
    for k in range(repeats + 1):
        page.gamma.value = "3.5" if k % 2 else "3.6"      # alternate designs: no update redraws the same data
        totals.clear()
        pids = _worker_pids()
        start, cpu_start, workers_start = time.perf_counter(), time.process_time(), _cpu_of(pids)
        page._design_now()
        full, cpu = time.perf_counter() - start, time.process_time() - cpu_start
        workers_cpu = _cpu_of(pids) - workers_start
        if page.outcome is None or not page.outcome.usable:
            raise SystemExit(f"the design is not usable: {page.diagnosis.object}")
        data = sum(totals.get(name, 0.0) for name in DATA_PARTS)
        data_after = data - sum(totals.get(name + " in design", 0.0) for name in DATA_PARTS)
        if k:
            rows.append({"design": totals["design"], "view data": data,
                         "figures": full - totals["design"] - data_after, "full update": full,
                         "full update, CPU": cpu, "workers' CPU": workers_cpu})
    return rows


def _summary(rows: list[dict]) -> None:
    for name in rows[0]:
        values = [r[name] for r in rows]
        print(f"  {name:22s} median {statistics.median(values):6.3f} s   range {min(values):.3f}..{max(values):.3f} s")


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
    parser.add_argument("--repeats", type=int, default=7, help="timed updates (default 7)")
    parser.add_argument("--regions", type=int, default=4, help="regions of the design (default 4)")
    parser.add_argument("--cache", action="store_true", help="design cache on (hits) instead of fresh designs")
    parser.add_argument("--serial", action="store_true", help="no worker processes: every region in this process")
    args = parser.parse_args(argv)
    from workbench.designer import pool

    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())} ({os.cpu_count()} cores)")
    workers = 0 if args.serial else pool.start()
    try:
        rows = page_updates(args.repeats, args.regions, args.cache)
    finally:
        pool.stop()
    print(f"page updates, {args.regions} regions, {'cache on' if args.cache else 'fresh designs'}, "
          f"{args.repeats} timed, {workers} worker processes:")
    _summary(rows)
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
