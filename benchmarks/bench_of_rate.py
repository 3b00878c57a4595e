"""CPU of one lpv_of output-feedback design and of the sweep-rate study's rate-bounded analyses.

Usage::

    python benchmarks/bench_of_rate.py [--rounds 3]
    git archive <commit> | tar -x -C /tmp/base          # a "before" tree, to compare against
    python benchmarks/bench_of_rate.py --base /tmp/base [--rounds 3]

Every measurement runs in a new Python process (``PYTHONPATH`` and the working directory set to
the tree, ``HMV_LPV_CACHE=0``), after a warm-up that loads what every task needs but solves
nothing of its size (the vehicle's compiled functions, one linearisation, cvxpy and Clarabel
through a one-state analysis). It times, as CPU (``time.process_time``) of that process:

* ``lpv_of``: one ``lpv_of`` design at its defaults (:func:`lpv.synthesis.vehicle_of.design_lpv_of`:
  the generalised plant on 3 sweeps, the two-stage synthesis and the controller matrices);
* ``one``: one rate-bounded analysis, the process's first (:func:`lpv.analysis.rate_bounded.
  analyze_rate_bounded` on the ``lqr`` schedule's closed loop, 9 sweeps, basis ``1, s, s^2``, the
  peak rate of the 1 s sweep);
* ``rows``: the 8 analyses of the sweep-rate study's ``lqr`` rows (4 sweeps, each with basis
  ``1, s, s^2`` and with a constant X), in one process, as the study makes them.

The figures each task solved (gamma and status) are printed too. With ``--base`` the same
measurement is taken on both trees, one after the other, the order alternating between rounds; the
ratio new / base of each pair is printed with its median and range (two measurements seconds apart
see nearly the same load), and the largest relative difference of the two trees' gammas. The load
average is printed before and after.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

if not __package__:  # run as a script: the repository root on the path, for benchmarks.*
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks.paired_trees import (
    base_tree_problem,
    load_average,
    paired_rounds,
    run_in_tree,
    trees_of,
)

_CHILD = """
import json, sys, time
import numpy as np
from hmv.registry import make_controller
from lpv.analysis.rate_bounded import analyze_rate_bounded
from lpv.analysis.switching import sweep_switches
from lpv.analysis.sweep_rate_study import SWEEP_DURATIONS_S
from lpv.gridded import GriddedLPV, constant_basis
from lpv.gridded_build import controller_schedule, schedule_system
from lpv.linearize import design_point
from nonlinear.vehicle import VehicleModel

task = sys.argv[1]
vehicle = VehicleModel()
design_point(vehicle, 12.0)
tiny = GriddedLPV(np.array([0.0, 1.0]), -np.ones((2, 1, 1)), np.ones((2, 1, 1)),
                  np.ones((2, 1, 1)), np.zeros((2, 1, 1)), constant_basis(2), 0.0)
analyze_rate_bounded(tiny)
out = {}
if task == "lpv_of":
    from lpv.synthesis.vehicle_of import LpvOfParams, design_lpv_of

    start = time.process_time()
    result = design_lpv_of(vehicle, LpvOfParams()).result
    out["cpu"] = time.process_time() - start
    out["gammas"] = [result.gamma, result.gamma_certified]
    out["statuses"] = [result.status]
else:
    table, sweep_range, attitude, weights = controller_schedule(
        make_controller("lqr", vehicle), "lqr")
    grid = np.linspace(*sweep_range, 9)
    durations = (1.0,) if task == "one" else SWEEP_DURATIONS_S
    systems = []
    for duration in durations:
        nu = sweep_switches((), nominal=vehicle, start_deg=10.0, end_deg=20.0,
                            duration_s=duration).peak_rate_deg_s
        system = schedule_system(vehicle, table, grid, weights=weights, attitude_deg=attitude,
                                 rate_bound_deg_s=nu, basis="1,s,s2", label="lqr")
        systems.append(system)
        if task == "rows":
            systems.append(system.with_basis(constant_basis(grid.size)))
    start = time.process_time()
    results = [analyze_rate_bounded(system) for system in systems]
    out["cpu"] = time.process_time() - start
    out["gammas"] = [r.gamma_certified for r in results]
    out["statuses"] = [r.status for r in results]
print(json.dumps(out))
"""


def measure(tree: Path, task: str) -> dict:
    """The CPU [s] and the figures of ``task`` in a new process on ``tree``."""
    return run_in_tree(tree, _CHILD, task)


def _largest_difference(a: list, b: list) -> float:
    """Largest relative difference of two lists of gammas (None where one is missing)."""
    pairs = [(x, y) for x, y in zip(a, b) if x is not None and y is not None]
    if len(pairs) != len(a) or len(a) != len(b):
        return float("nan")
    return max(abs(x - y) / max(abs(y), 1e-300) for x, y in pairs)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--base", type=Path, help="a 'before' source tree to compare against")
    parser.add_argument("--rounds", type=int, default=3, help="measurements of each task")
    parser.add_argument("--tasks", default="lpv_of,one,rows")
    args = parser.parse_args(argv)
    problem = base_tree_problem(args.base)
    if problem is not None:
        print(problem, file=sys.stderr)
        return 2
    if not 1 <= args.rounds <= 50:
        print("--rounds: must be in [1, 50]", file=sys.stderr)
        return 2
    tasks = args.tasks.split(",")
    if not tasks or not set(tasks) <= {"lpv_of", "one", "rows"}:
        print("--tasks: must be a comma-separated subset of lpv_of, one, rows", file=sys.stderr)
        return 2
    trees = trees_of(args.base)
    print(f"load average before: {load_average()}", flush=True)
    for task in tasks:
        rows = paired_rounds(trees, args.rounds, lambda tree, task=task: measure(tree, task))
        for side in trees:
            values = [row[side]["cpu"] for row in rows]
            print(
                f"{task:7s} {side:4s} CPU best {min(values):7.2f} s, median "
                f"{statistics.median(values):7.2f} s ({len(values)} processes); statuses "
                f"{sorted(set(rows[0][side]['statuses']))}",
                flush=True,
            )
        if "base" in trees:
            ratios = [row["new"]["cpu"] / row["base"]["cpu"] for row in rows]
            differ = _largest_difference(rows[0]["new"]["gammas"], rows[0]["base"]["gammas"])
            print(
                f"{task:7s} new / base median {statistics.median(ratios):.3f} (range "
                f"{min(ratios):.3f}-{max(ratios):.3f}, {len(ratios)} pairs); gammas differ by at "
                f"most {differ:.2g} (relative)",
                flush=True,
            )
    print(f"load average after: {load_average()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
