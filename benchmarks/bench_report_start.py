"""The paper report's start, paired against a base tree: from the process's start to its pool.

Usage::

    python benchmarks/bench_report_start.py --base DIR [--rounds 6] [--cold]

Before the report's shared pool starts, one process designs the paper runs' controllers, the
simulation loops are compiled (loaded, with the cache warm) and the paper runs are flown; the
design of ``lpv_of``, which only the studies fly, runs in a worker of its own meanwhile. This
times that phase: the wall time from starting ``python -m workbench.report paper`` to its
progress line for the last paper run, after which the report is stopped. Each run has a scratch
``HMV_CACHE_DIR`` holding a link to this user's compiled-code cache and no designs (the warm
report: compiled code cached, nothing designed); with ``--cold`` it holds nothing, so that every
loop is compiled (a new user's first report). Rounds alternate the order of this
tree and ``--base`` (another checkout of the workbench), so that each pair sees nearly the same
load. Printed: each pair's times and ratio, the median ratio and its range, and the load average
before and after.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

if not __package__:  # run as a script: the repository root on the path, for benchmarks.*
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks.paired_trees import base_tree_problem, load_average, paired_rounds, trees_of

#: the progress line of the last paper run (the report's progress goes to stderr, one line each)
LAST_PAPER_RUN = "paper run lqr"


def start_phase_s(tree: Path, cold: bool = False) -> dict:
    """Wall time [s] from starting the report on ``tree`` to the end of its paper runs (``cold``:
    with no compiled code cached)."""
    from nonlinear._jit import cache_base

    scratch = Path(tempfile.mkdtemp(prefix="hmv-bench-start-"))
    try:
        (scratch / "cache").mkdir()
        compiled = cache_base() / "numba"
        if compiled.is_dir() and not cold:
            (scratch / "cache" / "numba").symlink_to(compiled, target_is_directory=True)
        env = dict(
            os.environ,
            PYTHONPATH=str(tree),
            HMV_CACHE_DIR=str(scratch / "cache"),
            MPLBACKEND="Agg",
        )
        command = [sys.executable, "-m", "workbench.report", "paper", "--out", str(scratch / "out")]
        start = time.perf_counter()
        child = subprocess.Popen(
            command,
            cwd=tree,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        seconds = None
        for line in child.stderr:
            if LAST_PAPER_RUN in line:
                seconds = time.perf_counter() - start
                break
        os.killpg(child.pid, signal.SIGKILL)
        child.wait()
        if seconds is None:
            raise SystemExit(f"the report on {tree} ended before its paper runs")
        return {"start_s": seconds}
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def main(argv=None) -> int:
    """Run the benchmark (module docstring); returns the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", type=Path, required=True, help="the tree compared against")
    parser.add_argument("--rounds", type=int, default=6, help="alternated pairs, at least 1")
    parser.add_argument(
        "--cold", action="store_true", help="no compiled code cached: every loop is compiled"
    )
    args = parser.parse_args(argv)
    problem = base_tree_problem(args.base)
    if problem is None and args.rounds < 1:
        problem = f"--rounds: must be an integer >= 1, not {args.rounds}"
    if problem is not None:
        print(problem, file=sys.stderr)
        return 2
    print(f"load average before: {load_average()}")
    rows = paired_rounds(trees_of(args.base), args.rounds, partial(start_phase_s, cold=args.cold))
    ratios = []
    for k, row in enumerate(rows, 1):
        base, new = row["base"]["start_s"], row["new"]["start_s"]
        ratios.append(new / base)
        print(f"pair {k}: base {base:5.1f} s, this tree {new:5.1f} s, ratio {new / base:4.2f}")
    phase = "cold start phase" if args.cold else "start phase"
    print(
        f"{phase}, this tree / base: median {statistics.median(ratios):.2f}x "
        f"(range {min(ratios):.2f}-{max(ratios):.2f}, {len(ratios)} pairs)"
    )
    print(f"load average after: {load_average()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
