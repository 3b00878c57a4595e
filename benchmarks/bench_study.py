"""Study throughput: runs per second of the paper scenario per backend and controller.

Usage::

    python benchmarks/bench_study.py [--runs 1000] [--controllers ptadp] \
        [--backends serial,processes,dask] [--serial-runs 50] [--workers W] [--json FILE]

Each measurement is a seeded Monte Carlo over
:data:`analysis.study.DEFAULT_UNCERTAINTY` on the full 20 s paper scenario
(dt = 1 ms, metrics streamed by the simulator, no log), timed from the call of
:func:`analysis.study.run_study` to its table, after a warm-up that loads the
compiled loops (so compile time is excluded, start-up of worker processes
and of the Dask cluster is included). The serial backend runs
``--serial-runs`` runs (it is the per-core reference); the parallel ones
``--runs``. The goal of issue 7 is 1000 ptadp runs in under 60 s on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time

from analysis.backends import default_workers
from analysis.study import DEFAULT_UNCERTAINTY, make_study, run_study, warm_up


def measure(controller: str, backend: str, runs: int, workers: int) -> dict:
    """Time one study; returns runs, wall time and runs per second."""
    study = make_study("paper", [controller], distributions=DEFAULT_UNCERTAINTY, runs=runs, seed=7)
    warm_up(study)
    if backend == "dask":
        import distributed
        cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                           dashboard_address=None)
        start = time.perf_counter()
        try:
            table = run_study(study, backend="dask", scheduler=cluster.scheduler_address)
        finally:
            wall = time.perf_counter() - start
            cluster.close()
    else:
        start = time.perf_counter()
        table = run_study(study, backend=backend, workers=workers)
        wall = time.perf_counter() - start
    return {"controller": controller, "backend": backend, "workers": 1 if backend == "serial" else workers,
            "runs": runs, "diverged": int((table["status"] != "ok").sum()), "wall_s": round(wall, 3),
            "runs_per_s": round(runs / wall, 3), "time_for_1000_runs_s": round(1000 * wall / runs, 1)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=1000, help="runs of the parallel backends")
    parser.add_argument("--serial-runs", type=int, default=50, help="runs of the serial backend")
    parser.add_argument("--controllers", default="ptadp,pd", help="comma-separated controllers")
    parser.add_argument("--backends", default="serial,processes,dask", help="comma-separated backends")
    parser.add_argument("--workers", type=int, default=default_workers(), help="processes (default: all cores)")
    parser.add_argument("--json", help="also write the measurements to this JSON file")
    args = parser.parse_args(argv)
    rows = []
    for controller in args.controllers.split(","):
        for backend in args.backends.split(","):
            runs = args.serial_runs if backend == "serial" else args.runs
            row = measure(controller, backend, runs, args.workers)
            rows.append(row)
            print(json.dumps(row), flush=True)
    if args.json:
        info = {"python": sys.version.split()[0], "machine": platform.machine(), "cores": default_workers()}
        with open(args.json, "w") as fh:
            json.dump({"platform": info, "measurements": rows}, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
