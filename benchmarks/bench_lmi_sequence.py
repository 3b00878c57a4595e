"""CPU of the ref [9] state-feedback LMI designs as the report's search makes them, no design cache.

Usage::

    python benchmarks/bench_lmi_sequence.py [--designs 10] [--rounds 3]
    git archive <commit> | tar -x -C /tmp/base          # a "before" tree, to compare against
    python benchmarks/bench_lmi_sequence.py --base /tmp/base [--rounds 3]

Every measurement runs in a new Python process (``PYTHONPATH`` and the working directory set to
the tree, ``HMV_LPV_CACHE=0``), after a warm-up that loads what every design needs but solves
nothing of the designs' size (the vehicle's compiled functions, one linearisation, cvxpy and
Clarabel through a one-state LMI). It times, as CPU (``time.process_time``) of that process:

* ``first``: one ``lpv_ref9`` design (``make_controller``, W_e = 3e4, 4 regions, the design and
  its verification), the process's first;
* ``sequence``: ``--designs`` designs in one process, W_e log-spaced from 1e3 to 1e5 N m/rad as
  the report's tuning search sweeps them (``--designs`` members, like its coarse grid);
* ``small``: the one-plant LMI of :func:`lpv.synthesis.lmi.synthesize`'s example and a
  one-region, two-point design (the sizes of the tests), each the process's first.

With ``--base`` the same measurement is taken on both trees, one after the other, the order
alternating between rounds, and the ratio new / base of each pair is printed with its median and
range: two measurements seconds apart see nearly the same load. The load average is printed
before and after.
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
from lpv.linearize import design_point
from lpv.synthesis.lmi import LinearPlant, LmiSpec, synthesize
from nonlinear.vehicle import VehicleModel

task, designs = sys.argv[1], int(sys.argv[2])
vehicle = VehicleModel()
design_point(vehicle, 12.0)
tiny = LinearPlant([[-1.0]], [[1.0]], [[1.0]], [[1.0]], [[0.0]])
synthesize([[tiny]], LmiSpec(decay=0.0, gamma=None, epsilon=1e-8))
out = {}
if task == "first":
    start = time.process_time()
    make_controller("lpv_ref9", vehicle, W_e=3e4)
    out["first"] = time.process_time() - start
elif task == "sequence":
    start = time.process_time()
    for W_e in np.geomspace(1e3, 1e5, designs):
        make_controller("lpv_ref9", vehicle, W_e=float(W_e))
    out["sequence"] = time.process_time() - start
else:
    from lpv.specs import Weights
    from lpv.synthesis.regional import RegionalSpec, design_regional

    plant = LinearPlant([[-2.0]], [[3.0]], [[1.0]], [[1.0], [0.0]], [[0.0], [1.0]])
    start = time.process_time()
    synthesize([[plant]], LmiSpec(decay=0.0, gamma=None, epsilon=1e-8))
    out["one_plant"] = time.process_time() - start
    spec = RegionalSpec(sweep_range_deg=(10.0, 15.0), n_regions=1, points_per_region=2,
                        weights=Weights(W_e=2e5))
    start = time.process_time()
    design_regional(vehicle, spec)
    out["one_region"] = time.process_time() - start
print(json.dumps(out))
"""


def measure(tree: Path, task: str, designs: int) -> dict:
    """The CPU figures [s] of ``task`` in a new process on ``tree``."""
    return run_in_tree(tree, _CHILD, task, str(designs))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--base", type=Path, help="a 'before' source tree to compare against")
    parser.add_argument("--designs", type=int, default=10, help="designs of the sequence")
    parser.add_argument("--rounds", type=int, default=3, help="measurements of each task")
    parser.add_argument("--tasks", default="first,sequence,small")
    args = parser.parse_args(argv)
    problem = base_tree_problem(args.base)
    if problem is not None:
        print(problem, file=sys.stderr)
        return 2
    if not 1 <= args.designs <= 100 or not 1 <= args.rounds <= 50:
        print("--designs: must be in [1, 100]; --rounds: must be in [1, 50]", file=sys.stderr)
        return 2
    trees = trees_of(args.base)
    print(f"load average before: {load_average()}", flush=True)
    for task in args.tasks.split(","):
        rows = paired_rounds(
            trees, args.rounds, lambda tree, task=task: measure(tree, task, args.designs)
        )
        for figure in rows[0]["new"]:
            for side in trees:
                values = [row[side][figure] for row in rows]
                print(
                    f"{figure:10s} {side:4s} CPU best {min(values):7.2f} s, median "
                    f"{statistics.median(values):7.2f} s ({len(values)} processes)",
                    flush=True,
                )
            if "base" in trees:
                ratios = [row["new"][figure] / row["base"][figure] for row in rows]
                print(
                    f"{figure:10s} new / base median {statistics.median(ratios):.3f} (range "
                    f"{min(ratios):.3f}-{max(ratios):.3f}, {len(ratios)} pairs)",
                    flush=True,
                )
    print(f"load average after: {load_average()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
