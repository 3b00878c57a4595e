"""An LMI solved in a forked worker after one was solved in the parent returns.

Clarabel's default thread pool does not survive a fork: a solve in the child then waits forever
(seen in the report's process pool). Every LMI solve of the workbench runs Clarabel on one
thread (lpv.synthesis.lmi_problem.solver_options). The check runs in a subprocess with a time limit, so
that a regression fails instead of hanging the suite; it is first shown to hang with the
default threads.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = """
import sys
import cvxpy as cp
import numpy as np
from analysis.backends import parallel_map
from lpv.synthesis.lmi_problem import solver_options

def solve(seed):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((12, 12)) - 3.0 * np.eye(12)
    X = cp.Variable((12, 12), symmetric=True)
    problem = cp.Problem(cp.Minimize(cp.trace(X)), [X >> np.eye(12), A.T @ X + X @ A << -np.eye(12)])
    options = solver_options("CLARABEL") if sys.argv[1] == "workbench" else {}
    problem.solve(solver="CLARABEL", **options)
    return problem.status

print(solve(0), parallel_map(solve, [1, 2], workers=2), flush=True)
"""


def run(options: str, timeout_s: float) -> subprocess.CompletedProcess | None:
    try:
        return subprocess.run([sys.executable, "-c", SCRIPT, options], cwd=ROOT, capture_output=True, text=True,
                              timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return None


@pytest.fixture(scope="module")
def fixed_run():
    """The run with the workbench's solver options, and its wall time [s] on this machine now."""
    start = time.perf_counter()
    result = run("workbench", 60.0)
    return result, time.perf_counter() - start


def test_an_lmi_solve_in_a_forked_worker_returns(fixed_run):
    result, _ = fixed_run
    assert result is not None, "a forked worker's LMI solve hung"
    assert result.returncode == 0, result.stderr
    assert len(result.stdout.split()) == 3   # the parent's status and both workers' statuses


def test_with_clarabels_default_threads_the_forked_solve_hangs(fixed_run):
    # the known failure this guards against; it must still be reproducible on this stack, or the
    # first test would prove nothing. The same script with the default threads is still running
    # at 3 times the time the fixed run took just now (about 2 s idle), at least 5 s: it hangs
    _, fixed_s = fixed_run
    assert run("default", max(5.0, 3.0 * fixed_s)) is None
