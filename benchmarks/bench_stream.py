"""Speed at study scale: streamed metrics, the PT-ADP step, study throughput, as ratios.

Usage::

    python benchmarks/bench_stream.py [--repeats 7] [--study-runs 1000] [--workers W]

All runs are the paper scenario, 20 s at 1 ms (20 000 RK4 steps). Single runs are timed in CPU
time of this process (``time.process_time``, best of ``--repeats`` warm runs), which a shared,
loaded machine disturbs far less than wall time; the study, spread over worker processes, is
timed in wall time (``uptime`` is printed before and after). Printed ratios:

1. PD, streamed metrics only (``log_every=None``) against the fully compiled scalar loop of
   ``bench_simulator.py`` (the same closed loop, logging x and u) - goal <= 1.3x (issue 35;
   1.5x before it);
2. PD logged every step against PD streamed;
3. the PT-ADP step against the PD step, both streamed - goal <= 1.6x;
4. PT-ADP streamed against its fully compiled scalar analogue (``scalar_ptadp.py``: the same
   closed loop in scalar arithmetic, logging x and u, checked against our logged run first) -
   goal <= 2x;
5. study throughput (``run_study``, ``processes`` backend, PT-ADP, Monte Carlo over
   ``DEFAULT_UNCERTAINTY``, streamed metrics) against its floor: cores / (CPU time of one
   streamed PT-ADP run) - and the time of 1000 such runs (goal < 30 s on 2 cores). The workers'
   CPU time (``os.times`` of the exited children) gives the load-independent cost of a study run.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

if not __package__:   # run as a script: the repository root on the path, for benchmarks.bench_simulator
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from analysis.backends import default_workers  # noqa: E402
from analysis.metrics import stream_spec  # noqa: E402
from analysis.study import DEFAULT_UNCERTAINTY, make_study, run_study, warm_up  # noqa: E402
from benchmarks.bench_simulator import scalar_loop  # noqa: E402
from benchmarks.scalar_ptadp import (  # noqa: E402
    check_against_simulator,
    loop_arguments,
    ptadp_scalar_loop,
)
from hmv.registry import make_controller  # noqa: E402
from nonlinear import layout as L  # noqa: E402
from nonlinear.scenario import build_scenario  # noqa: E402
from nonlinear.simulator import simulate  # noqa: E402


def cpu_best(repeats: int, fn) -> float:
    """Smallest CPU time [s] of this process over ``repeats`` calls of ``fn``."""
    best = math.inf
    for _ in range(repeats):
        start = time.process_time()
        fn()
        best = min(best, time.process_time() - start)
    return best


def load() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=7, help="timed repetitions of a single run (best kept)")
    parser.add_argument("--study-runs", type=int, default=1000, help="runs of the study (0: skip it)")
    parser.add_argument("--workers", type=int, default=default_workers(), help="study processes")
    args = parser.parse_args(argv)
    print(f"load before: {load()}")
    scenario = build_scenario("paper")
    n = scenario.n_steps
    spec = stream_spec()
    runs = {}
    for name in ("pd", "ptadp"):
        controller = make_controller(name, scenario.vehicle)
        for log_every in (None, 1):
            simulate(scenario, controller, log_every=log_every, stream=spec)      # load / compile
            runs[name, log_every] = cpu_best(args.repeats, lambda: simulate(scenario, controller,
                                                                          log_every=log_every, stream=spec))
    pd = make_controller("pd", scenario.vehicle)
    x0, p, pn, r = scenario.initial_state(), scenario.plant.pack(), scenario.vehicle.pack(), scenario.reference.pack()
    log_x, log_u = np.empty((n + 1, L.NX)), np.empty((n + 1, 3))
    scalar_loop(x0, p, pn, r, pd.k_p, pd.k_d, scenario.dt_s, n, log_x, log_u)
    full = simulate(scenario, pd)
    mismatch = np.abs(log_x - np.column_stack([full[s] for s in L.STATE_NAMES])).max()
    scalar = cpu_best(args.repeats, lambda: scalar_loop(x0, p, pn, r, pd.k_p, pd.k_d, scenario.dt_s, n, log_x, log_u))
    ptadp = make_controller("ptadp", scenario.vehicle)
    analogue_args = loop_arguments(scenario, ptadp)
    done, analogue_dx, analogue_du = check_against_simulator(scenario, ptadp, analogue_args)
    if done != n or not analogue_dx < 1e-9:
        print(f"the scalar PT-ADP loop does not fly our run ({done} steps, max |x - x_simulate| = "
              f"{analogue_dx:.1e}): not timed")
        return 1
    analogue = cpu_best(args.repeats, lambda: ptadp_scalar_loop(*analogue_args))

    def per_step(seconds):
        return f"{seconds * 1e3:7.1f} ms CPU ({seconds / n * 1e6:.2f} us/step)"
    print(f"paper scenario, {n} steps; CPU time, best of {args.repeats}")
    print(f"  scalar loop (PD, logs x and u; max |x - x_simulate| = {mismatch:.1e}): {per_step(scalar)}")
    print(f"  scalar PT-ADP loop (logs x and u; max |x - x_simulate| = {analogue_dx:.1e}, "
          f"|u - u_simulate| = {analogue_du:.1e} N m): {per_step(analogue)}")
    for (name, log_every), seconds in runs.items():
        print(f"  {name:5s} {'streamed, no log' if log_every is None else 'logged every step':18s}: {per_step(seconds)}")
    pd_stream, ptadp_stream = runs["pd", None], runs["ptadp", None]
    print(f"ratio PD streamed / scalar loop:    {pd_stream / scalar:5.2f}x  (goal <= 1.3x)")
    print(f"ratio PD logged / PD streamed:      {runs['pd', 1] / pd_stream:5.2f}x")
    print(f"ratio PT-ADP logged / streamed:     {runs['ptadp', 1] / ptadp_stream:5.2f}x")
    print(f"ratio PT-ADP step / PD step:        {ptadp_stream / pd_stream:5.2f}x  (goal <= 1.6x)")
    print(f"ratio PT-ADP streamed / its scalar analogue: {ptadp_stream / analogue:5.2f}x  "
          f"(goal <= 2x)")
    print(f"the scalar analogues: PT-ADP / PD {analogue / scalar:5.2f}x")
    if args.study_runs:
        study = make_study("paper", ["ptadp"], distributions=DEFAULT_UNCERTAINTY, runs=args.study_runs, seed=7)
        warm_up(study)
        before = os.times()
        start = time.perf_counter()
        table = run_study(study, backend="processes", workers=args.workers, progress=False)
        wall = time.perf_counter() - start
        after = os.times()   # the workers have exited: their CPU time is in the children's
        workers_cpu = (after.children_user + after.children_system) - (before.children_user + before.children_system)
        cores = min(args.workers, os.cpu_count() or 1)
        floor = cores / ptadp_stream
        rate = args.study_runs / wall
        print(f"study: {args.study_runs} PT-ADP runs on {args.workers} processes in {wall:.1f} s wall "
              f"({rate:.1f} runs/s, {int((table['status'] != 'ok').sum())} diverged); floor {cores} cores / "
              f"{ptadp_stream * 1e3:.1f} ms = {floor:.1f} runs/s; ratio {rate / floor:.2f} of the floor; "
              f"1000 runs: {1000 / rate:.1f} s (goal < 30 s)")
        print(f"study CPU: {workers_cpu:.1f} s in the workers, {workers_cpu / args.study_runs * 1e3:.1f} ms a run "
              f"({workers_cpu / args.study_runs / ptadp_stream:.2f}x one streamed run); on {cores} idle cores "
              f"1000 runs would take {1000 * workers_cpu / args.study_runs / cores:.1f} s")
    print(f"load after: {load()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
