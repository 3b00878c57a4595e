"""Solver statuses reported as themselves (lpv.synthesis.lmi), with the solver's outcomes injected.

A stub ``runner`` (the seam :func:`lpv.synthesis.lmi.synthesize` calls instead of cvxpy's
``solve``) returns each status in turn without solving: every status must come
back as itself with its own meaning in the message, a solver error must never be
called infeasible, and after a solver error the retry with the other scaling
must be made and recorded. Stubs that fail only the first solve (a solver
error; an ``optimal_inaccurate`` on a real solution) and then solve for real
show the retries certifying and recorded.
"""

from __future__ import annotations

import numpy as np
import pytest

from lpv.synthesis.lmi import FAMILIES, STATUS_MEANING, LinearPlant, LmiSpec, synthesize
from lpv.synthesis.lmi_problem import run_solver

PLANT = LinearPlant([[0, 1], [-2, -0.5]], [[0], [1]], [[0], [1]], [[1, 0], [0, 0]], [[0], [1]], label="msd")
SPEC = LmiSpec(decay=0.3, gamma=2.0, epsilon=1e-5)


class Stub:
    """Returns ``statuses`` in turn (the last one repeated).

    ``None`` means: solve for real and report the solver's status; ``"solved:<status>"``:
    solve for real (so the variables hold a solution) and report ``<status>``.
    """

    def __init__(self, *statuses):
        self.statuses = list(statuses)
        self.calls = 0

    def __call__(self, problem, solver):
        status = self.statuses[min(self.calls, len(self.statuses) - 1)]
        self.calls += 1
        if status is None:
            return run_solver(problem, solver)
        if status.startswith("solved:"):
            run_solver(problem, solver)
            return status.split(":", 1)[1]
        return status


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


def test_an_inaccurate_solution_is_retried_in_its_own_scaling():
    stub = Stub("solved:optimal_inaccurate", None)
    res = synthesize([[PLANT]], SPEC, runner=stub)[0]
    assert [(a.scaling, a.status) for a in res.attempts] == [("balanced", "optimal_inaccurate"),
                                                            ("refined", "optimal")]
    assert res.certified and "attempt 1 (balanced scaling): optimal_inaccurate" in res.message
    # the refined scaling is the inaccurate solution's size: sqrt(diag X) of the final X, nearly
    assert np.allclose(res.attempts[1].state_scale, np.sqrt(np.diag(res.X)), rtol=1e-3)
    # the same design as a plain solve (this toy plant's optimum is flat in the e1 gain: 8e-5 measured)
    plain = synthesize([[PLANT]], SPEC)[0]
    assert res.effort == pytest.approx(plain.effort, rel=1e-6)
    assert np.linalg.norm(res.K - plain.K) <= 1e-3 * np.linalg.norm(plain.K)
    # reported as itself when the retry is inaccurate too; never more than one retry
    stub = Stub("solved:optimal_inaccurate")
    res = synthesize([[PLANT]], SPEC, runner=stub)[0]
    assert res.status == "optimal_inaccurate" and not res.certified and stub.calls == 2


def test_a_heavy_attitude_weight_certifies_after_a_retry(vehicle):
    # W_e = 2e5 N m/rad: poles near 26 rad/s, gains near 1e5 N m/rad; Clarabel stops inaccurate in
    # the plants' scaling and solves in the scaling of its own inaccurate answer
    from lpv.synthesis.regional import RegionalSpec, design_regional
    from lpv.specs import Weights

    d = design_regional(vehicle, RegionalSpec(sweep_range_deg=(10.0, 15.0), n_regions=1, points_per_region=2,
                                              weights=Weights(W_e=2e5)))
    s = d.regions[0].synthesis
    assert s.certified, s.message
    assert all(a.status != "optimal" for a in s.attempts[:-1]) and s.attempts[-1].status == "optimal"
    assert max(p.hinf for p in s.points) <= 3.5 and min(p.decay for p in s.points) >= 0.5


def test_the_json_of_a_synthesis_records_every_attempt():
    d = synthesize([[PLANT]], SPEC, runner=Stub("solver_error", None))[0].as_dict()
    assert [a["status"] for a in d["attempts"]] == ["solver_error", "optimal"]
    assert all(set(a) >= {"state_scale", "input_scale", "scaling", "solver", "solve_time_s", "compile_time_s"}
               for a in d["attempts"])
