"""CPU time of one redraw of each view of the browser designer, and of the data behind it.

The figures are the page's own (:mod:`workbench.designer.views`), each kept and updated with
the data of two designs in turn (gamma 3.5 and 3.6, 4 regions, from the design cache), as the
page does after every change. A redraw is the view's ``update`` and what the page then sends to
the browser: a view that returns an image has made it already; a Bokeh view's new data are
serialised as the server serialises them for the websocket. The data are timed apart:
:func:`workbench.designer.model.pole_map`, :func:`loop_views` and :func:`nonlinear_run`.

CPU time (``time.process_time``) follows the machine's load much less than wall time; both are
printed, with the load average before and after. The browser's own drawing is not in these
figures (``benchmarks/bench_designer_browser.py`` times a click to the drawn page).

Run ``python benchmarks/bench_designer_views.py [--repeats 7]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time


def _sent(view, returned) -> None:
    """What the page sends after an update: nothing more for an image, the new data for Bokeh."""
    if isinstance(returned, bytes):
        return
    from bokeh.core.serialization import Serializer

    for source in view.sources():
        Serializer().serialize(dict(source.data))


def _clock(function, *args) -> tuple[float, float, object]:
    wall, cpu = time.perf_counter(), time.process_time()
    value = function(*args)
    return time.process_time() - cpu, time.perf_counter() - wall, value


def measure(repeats: int) -> dict[str, list[tuple[float, float]]]:
    """Time ``repeats`` redraws of every view and the computation of its data.

    Parameters
    ----------
    repeats : int
        Timed redraws per view (after one untimed redraw of each design).

    Returns
    -------
    dict
        Per part, a list of (CPU time, wall time) [s].
    """
    from workbench.designer import views
    from workbench.designer.model import Settings, loop_views, nonlinear_run, pole_map, run_design

    sweep = 15.0
    designs = []
    for gamma in ("3.5", "3.6"):
        outcome = run_design(Settings(gamma=gamma))
        if not outcome.usable:
            raise SystemExit(f"the design gamma={gamma} is not usable: {outcome.diagnosis}")
        designs.append(outcome)
    times: dict[str, list[tuple[float, float]]] = {}
    data = []
    for k in range(repeats + 1):
        outcome = designs[k % 2]
        c = outcome.controller
        parts = {
            "data: pole map": (pole_map, c, outcome.settings.sweep_range_deg),
            "data: loops and responses": (loop_views, c, sweep),
            "data: nonlinear run": (nonlinear_run, c),
        }
        values = {}
        for name, (function, *args) in parts.items():
            cpu, wall, values[name] = _clock(function, *args)
            if k:
                times.setdefault(name, []).append((cpu, wall))
        if k < 2:
            data.append(values)
    pole, loop, response, flight = (
        views.PoleView(),
        views.LoopView(),
        views.ResponseView(),
        views.FlightView(),
    )
    for k in range(repeats + 2):
        values, outcome = data[k % 2], designs[k % 2]
        redraws = {
            "redraw: poles": (pole, (*values["data: pole map"], outcome.settings.sweep_range_deg)),
            "redraw: loops": (loop, (values["data: loops and responses"], sweep)),
            "redraw: time responses": (response, (values["data: loops and responses"], sweep)),
            "redraw: nonlinear run": (flight, (values["data: nonlinear run"]["result"],)),
        }
        for name, (view, args) in redraws.items():

            def redraw(view=view, args=args):
                _sent(view, view.update(*args))

            cpu, wall, _ = _clock(redraw)
            if k >= 2:
                times.setdefault(name, []).append((cpu, wall))
    return times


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
    parser.add_argument("--repeats", type=int, default=7, help="timed redraws per view (default 7)")
    args = parser.parse_args(argv)
    print(
        f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())} "
        f"({os.cpu_count()} cores)"
    )
    times = measure(args.repeats)
    total_cpu = 0.0
    for name, pairs in times.items():
        cpu = statistics.median(p[0] for p in pairs)
        wall = statistics.median(p[1] for p in pairs)
        total_cpu += cpu if name.startswith("redraw") else 0.0
        print(f"  {name:28s} CPU median {1e3 * cpu:8.1f} ms   wall median {1e3 * wall:8.1f} ms")
    print(f"  {'every redraw (CPU)':28s} {1e3 * total_cpu:8.1f} ms")
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
