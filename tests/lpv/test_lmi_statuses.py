"""Solver statuses reported as themselves (lpv.lmi), with the solver's outcomes injected.

A stub ``runner`` (the seam :func:`lpv.lmi.synthesize` calls instead of cvxpy's
``solve``) returns each status in turn without solving: every status must come
back as itself with its own meaning in the message, a solver error must never be
called infeasible, and after a solver error the retry with the other scaling
must be made and recorded. A second stub fails only the first solve and then
solves for real: the design must then be certified from the retry.
"""

from __future__ import annotations

import numpy as np
import pytest

from lpv.lmi import FAMILIES, STATUS_MEANING, LinearPlant, LmiSpec, synthesize
from lpv.lmi_problem import run_solver

PLANT = LinearPlant([[0, 1], [-2, -0.5]], [[0], [1]], [[0], [1]], [[1, 0], [0, 0]], [[0], [1]], label="msd")
SPEC = LmiSpec(decay=0.3, gamma=2.0, epsilon=1e-5)


class Stub:
    """Returns ``statuses`` in turn (the last one repeated); ``None`` means: solve for real."""

    def __init__(self, *statuses):
        self.statuses = list(statuses)
        self.calls = 0

    def __call__(self, problem, solver):
        status = self.statuses[min(self.calls, len(self.statuses) - 1)]
        self.calls += 1
        return run_solver(problem, solver) if status is None else status


@pytest.mark.parametrize("status", ["optimal_inaccurate", "infeasible", "infeasible_inaccurate", "unbounded",
                                    "unbounded_inaccurate", "user_limit"])
def test_each_status_is_reported_as_itself(status):
    stub = Stub(status)
    res = synthesize([[PLANT]], SPEC, names=["region 3"], runner=stub)[0]
    assert res.status == status and not res.certified and res.K is None
    assert STATUS_MEANING[status] in res.message and res.message.startswith("region 3: ")
    assert [a.status for a in res.attempts] == [status] and res.n_solves == 1   # no retry
    if status.startswith("infeasible"):
        # the diagnosis ran (on the same stub) and names the family added last
        assert res.family in FAMILIES and "adding decay" in res.message and stub.calls > 1
    else:
        assert res.family is None and "infeasible" not in res.message.replace(STATUS_MEANING[status], "")
        assert stub.calls == 1


def test_a_solver_error_is_retried_once_rescaled_and_never_called_infeasible():
    stub = Stub("solver_error")
    res = synthesize([[PLANT]], SPEC, runner=stub)[0]
    assert stub.calls == 2 and res.status == "solver_error" and res.family is None and res.K is None
    assert "infeasible" not in res.message and STATUS_MEANING["solver_error"] in res.message
    first, second = res.attempts
    assert (first.status, second.status) == ("solver_error", "solver_error")
    assert (first.scaling, second.scaling) == ("balanced", "gramian")
    assert not np.allclose(first.state_scale, second.state_scale)   # the retry is a rescaled problem
    assert "attempt 1 (balanced scaling): solver_error; attempt 2 (gramian scaling): solver_error" in res.message


def test_a_retry_that_succeeds_certifies_and_keeps_both_attempts():
    stub = Stub("solver_error", None)
    res = synthesize([[PLANT]], SPEC, runner=stub)[0]
    assert res.status == "optimal" and res.certified, res.message
    assert [a.status for a in res.attempts] == ["solver_error", "optimal"] and res.n_solves == 2
    assert "attempt 1 (balanced scaling): solver_error" in res.message
    assert res.solve_time_s == pytest.approx(sum(a.solve_time_s for a in res.attempts))
    # the same gain as an undisturbed solve: the retry's scaling does not change the answer
    plain = synthesize([[PLANT]], SPEC)[0]
    assert np.linalg.norm(res.K - plain.K) <= 1e-4 * np.linalg.norm(plain.K)


def test_a_given_scaling_is_retried_with_the_automatic_one():
    spec = SPEC.replace(state_scale=(1.0, 1.0), input_scale=(1.0,))
    res = synthesize([[PLANT]], spec, runner=Stub("solver_error", None))[0]
    assert [(a.scaling, a.status) for a in res.attempts] == [("given", "solver_error"), ("balanced", "optimal")]
    assert res.attempts[0].state_scale == (1.0, 1.0) and res.certified


def test_the_json_of_a_synthesis_records_every_attempt():
    d = synthesize([[PLANT]], SPEC, runner=Stub("solver_error", None))[0].as_dict()
    assert [a["status"] for a in d["attempts"]] == ["solver_error", "optimal"]
    assert all(set(a) >= {"state_scale", "input_scale", "scaling", "solver", "solve_time_s", "compile_time_s"}
               for a in d["attempts"])
