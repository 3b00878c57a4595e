"""LMI problems compiled once per structure and re-solved (lpv.synthesis.lmi_problem).

A state-feedback problem is compiled once per :class:`LmiStructure` in a process, its plants as
cvxpy parameters, and solved again with new data. What is checked:

* the compiled problem is parametrised (DPP) and a re-solve re-uses the compiled map (the store
  counts a hit and cvxpy's compilation of the re-solve is far shorter than the first);
* the answer is the known one (gamma = 1 / sqrt(a^2 + b^2) of x' = -a x + b u + d) on a first
  solve and on a re-solve after other data of the same structure;
* a design is the same bits whatever was solved before it in the process: solved first, after
  another design of the same structure (other plants, or other spec values), on a private entry
  while the kept one is lent out, and after the store was emptied (the comparison of bits is
  shown to tell one ulp apart in test_regional_parallel.py);
* a runner that returns a status without solving does not see an earlier solve's values;
* the store: least recently used evicted, one user at a time, bad capacities refused, entries
  lent out at a fork dropped in the child (and a forked and a forkserver worker designing the
  same bits as the parent).
"""

from __future__ import annotations

import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from lpv.synthesis.lmi import LinearPlant, LmiSpec, synthesize
from lpv.synthesis.lmi_problem import COMPILED, LmiProblem, LmiStructure, run_solver
from lpv.synthesis.problem_store import ProblemStore
from safeio.errors import ConfigError
from tests.lpv.test_regional_parallel import fingerprint

ROOT = Path(__file__).resolve().parents[2]
SPEC = LmiSpec(decay=0.3, gamma=2.0, epsilon=1e-5)


def scalar(a: float, b: float) -> LinearPlant:
    """x' = -a x + b u + d, z = (x, u): the least level is 1 / sqrt(a^2 + b^2) (decay 0)."""
    return LinearPlant([[-a]], [[b]], [[1.0]], [[1.0], [0.0]], [[0.0], [1.0]], label=f"a={a:g}")


def msd(k: float) -> LinearPlant:
    """A mass-spring-damper of stiffness ``k`` (2 states, 1 input)."""
    return LinearPlant(
        [[0, 1], [-k, -0.5]], [[0], [1]], [[0], [1]], [[1, 0], [0, 0]], [[0], [1]], label=f"k={k:g}"
    )


#: two designs of one structure (2 groups of 2 plants), different data
GROUPS_A = [[msd(2.0), msd(3.0)], [msd(4.0), msd(5.0)]]
GROUPS_B = [[msd(1.0), msd(1.5)], [msd(6.0), msd(8.0)]]


def test_the_problem_is_parametrised_and_a_resolve_reuses_its_compilation():
    groups = [[msd(2.0), msd(3.0)]]
    structure = LmiStructure.of(groups, SPEC, ["decay", "bounded_real"], False)
    first = LmiProblem(groups, SPEC, ["decay", "bounded_real"], False, [1.0])
    COMPILED.clear()
    hits = COMPILED.hits
    status, _, first_compile = first.solve()
    assert status == "optimal" and first.problem.is_dpp() and structure in COMPILED
    again = LmiProblem([[msd(7.0), msd(9.0)]], SPEC, ["bounded_real", "decay"], False, [1.0])
    assert again.structure == structure  # the families' order does not make another structure
    status, _, again_compile = again.solve()
    assert status == "optimal" and COMPILED.hits == hits + 1 and again.problem is first.problem
    assert again_compile < 0.2 * first_compile
    # each problem keeps its own solution although they share the cvxpy objects
    assert not np.allclose(first.solution(0)[1], again.solution(0)[1])


@pytest.mark.parametrize("a, b", [(2.0, 3.0), (1.0, 0.5), (5.0, 12.0)])
def test_the_known_level_on_a_first_solve_and_on_a_resolve(a, b):
    spec = LmiSpec(decay=0.0, gamma=None, epsilon=1e-8)
    COMPILED.clear()
    fresh = synthesize([[scalar(a, b)]], spec)[0]
    synthesize([[scalar(b + 1.0, a)]], spec)  # other data, same structure
    again = synthesize([[scalar(a, b)]], spec)[0]
    for res in (fresh, again):
        assert res.certified and res.gamma == pytest.approx(1.0 / np.hypot(a, b), rel=1e-6)


def test_a_design_is_the_same_bits_whatever_was_solved_before():
    COMPILED.clear()
    first = synthesize(GROUPS_A, SPEC)
    hits = COMPILED.hits
    synthesize(GROUPS_B, SPEC)
    after_other = synthesize(GROUPS_A, SPEC)
    assert COMPILED.hits > hits  # the kept entry was used, so this compares something
    assert all(s.certified for s in first)
    assert fingerprint(after_other) == fingerprint(first)
    # on a private entry, built while the kept one is lent out
    structure = LmiStructure.of(GROUPS_A[:1], SPEC, ["decay", "bounded_real"], False)
    with COMPILED.borrowed(structure, lambda: pytest.fail("the kept entry was built again")):
        misses = COMPILED.misses
        private = synthesize(GROUPS_A, SPEC)
        assert COMPILED.misses == misses + 2  # each group's solve built its own entry
    assert fingerprint(private) == fingerprint(first)
    COMPILED.clear()
    assert fingerprint(synthesize(GROUPS_A, SPEC)) == fingerprint(first)


@pytest.mark.parametrize(
    "change",
    [{"decay": 0.1}, {"gamma": 3.0}, {"epsilon": 1e-4}, {"pole_disk": 20.0}, {"gain_bound": 50.0}],
)
def test_new_spec_values_are_solved_by_the_compiled_problem_to_a_fresh_ones_bits(change):
    base = SPEC.replace(pole_disk=30.0, gain_bound=100.0)
    spec = base.replace(**change)
    COMPILED.clear()
    fresh = synthesize(GROUPS_A, spec)
    COMPILED.clear()
    synthesize(GROUPS_A, base)
    hits = COMPILED.hits
    after = synthesize(GROUPS_A, spec)
    assert COMPILED.hits == hits + 2 and len(COMPILED) == 1  # no new compilation
    assert fingerprint(after) == fingerprint(fresh) and all(s.certified for s in fresh)
    assert fingerprint(after) != fingerprint(synthesize(GROUPS_A, base))  # the change mattered


def test_the_solver_sees_the_matrix_of_the_same_lmis_written_with_constants(monkeypatch):
    # x' = A x + B u with zeros in A and B: the parametrised problem stores an entry wherever a
    # parameter can reach; the solver must get the pattern of the LMIs built from the numbers
    import cvxpy as cp
    from cvxpy.reductions.solvers.conic_solvers.clarabel_conif import CLARABEL

    plant, spec = msd(2.0), LmiSpec(decay=0.3, gamma=None, epsilon=1e-5)
    seen = []
    real = CLARABEL.solve_via_data

    def recording(self, data, *args, **kwargs):
        seen.append(data["A"].tocsc())
        return real(self, data, *args, **kwargs)

    monkeypatch.setattr(CLARABEL, "solve_via_data", recording)
    problem = LmiProblem([[plant]], spec, ["decay"], False, [1.0])
    assert problem.solve()[0] == "optimal"
    X, Y = cp.Variable((2, 2), symmetric=True), cp.Variable((1, 2))
    M = plant.A @ X + plant.B @ Y
    shift = 2.0 * spec.decay + spec.epsilon
    constant = cp.Problem(
        cp.Minimize(0), [X >> np.eye(2), (M + M.T + shift * X + (M + M.T + shift * X).T) / 2 << 0]
    )
    expected = constant.get_problem_data("CLARABEL")[0]["A"].tocsc()
    matrix = seen[0]
    assert np.all(matrix.data != 0) and matrix.nnz == expected.nnz
    assert np.allclose(matrix.toarray(), expected.toarray(), rtol=1e-15, atol=0)
    assert problem.problem.get_problem_data("CLARABEL")[0]["A"].nnz > matrix.nnz  # zeros stored


def test_a_runner_that_does_not_solve_sees_no_earlier_values():
    assert synthesize([[msd(2.0)]], SPEC)[0].certified  # the structure solved for real

    def inaccurate_without_solving(problem, solver):
        return "optimal_inaccurate"

    res = synthesize([[msd(2.0)]], SPEC, runner=inaccurate_without_solving)[0]
    # no values, hence no refined scaling and no retry (stale values would give one)
    assert res.n_solves == 1 and res.K is None and res.status == "optimal_inaccurate"
    assert res.attempts[0].compile_time_s == 0.0


def test_a_solve_from_a_given_runner_and_a_plain_solve_agree():
    calls = []

    def counting(problem, solver):
        calls.append(solver)
        return run_solver(problem, solver)

    plain = synthesize(GROUPS_A, SPEC)
    assert fingerprint(synthesize(GROUPS_A, SPEC, runner=counting)) == fingerprint(plain)
    assert calls == ["CLARABEL", "CLARABEL"]


# --- the store ---------------------------------------------------------------------------------
@pytest.mark.parametrize("capacity", [0, -1, 1.5, True, "4", None])
def test_a_bad_capacity_is_refused(capacity):
    with pytest.raises(ConfigError, match="capacity"):
        ProblemStore(capacity)


def test_the_least_recently_used_entry_is_evicted():
    store = ProblemStore(2)
    for key in ("a", "b", "a", "c"):
        with store.borrowed(key, lambda key=key: [key]):
            pass
    assert store.keys() == ["a", "c"] and (store.hits, store.misses) == (1, 3)


def test_an_entry_is_lent_to_one_user_at_a_time():
    store = ProblemStore(4)
    with store.borrowed("k", object) as kept, store.borrowed("k", object) as private:
        assert private is not kept
    with store.borrowed("k", object) as again:
        assert again is kept  # the private one was not kept
    assert len(store) == 1


def test_an_entry_lent_out_at_a_fork_is_dropped_in_the_child():
    store = ProblemStore(4)
    with store.borrowed("idle", object) as idle:
        pass
    with store.borrowed("lent", object):
        store._after_fork_in_child()  # what the child runs after a fork
        assert store.keys() == ["idle"]
    with store.borrowed("idle", object) as again:
        assert again is idle


def design(_item=None) -> str:
    """The bits of GROUPS_A's design, as text (a worker's function: picklable by name)."""
    return repr(fingerprint(synthesize(GROUPS_A, SPEC)))


FORK_SCRIPT = """
import multiprocessing, os, threading
from concurrent.futures import ProcessPoolExecutor
from analysis.backends import parallel_map
from lpv.synthesis.lmi_problem import COMPILED, LmiStructure
from tests.lpv.test_lmi_compiled import GROUPS_A, SPEC, design


parent = design(0)   # compiles and keeps the structure, inherited by forked workers
forked = parallel_map(design, [1, 2], workers=2)
with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("forkserver")) as pool:
    served = list(pool.map(design, [1, 2]))
# a fork while a thread holds the kept entry: the child drops it and designs the same bits
structure = LmiStructure.of(GROUPS_A[:1], SPEC, ["decay", "bounded_real"], False)
lent, release = threading.Event(), threading.Event()
def hold():
    with COMPILED.borrowed(structure, object):
        lent.set()
        release.wait(60)
thread = threading.Thread(target=hold)
thread.start()
lent.wait(60)
pid = os.fork()
if pid == 0:
    os._exit(0 if structure not in COMPILED and design(0) == parent else 3)
_, code = os.waitpid(pid, 0)
release.set()
thread.join()
print(all(f == parent for f in forked + served), os.waitstatus_to_exitcode(code))
"""


def test_forked_and_forkserver_workers_design_the_parents_bits():
    done = subprocess.run(
        [sys.executable, "-c", FORK_SCRIPT],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split()[-2:] == ["True", "0"]


def test_lmi_problem_still_gives_its_data_for_a_threaded_caller():
    # two threads solving problems of one structure at once: each gets its own answer
    results = {}

    def solve(k):
        results[k] = synthesize([[msd(k)]], SPEC)[0].K

    threads = [threading.Thread(target=solve, args=(k,)) for k in (2.0, 6.0)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for k in (2.0, 6.0):
        assert np.array_equal(results[k], synthesize([[msd(k)]], SPEC)[0].K)
