"""Bounds of the bisection loops (safeio.bisection) and of the loops that use them.

A tolerance below the spacing of the floats in the bracket can never be met: the loop would halve
for ever. Each such tolerance is refused before the first evaluation, and every accepted one ends
within the stated number of halvings. Known answers: the number of halvings of [0, 1] to 1e-3 is
ceil(log2(1000)) = 10, and the boundary found is within half the tolerance of the true one.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings, strategies as st

from analysis.simulated_margins import MarginSpec, bisect
from lpv.analysis.hinf import state_feedback_level
from safeio.bisection import (MIN_RELATIVE_TOLERANCE, bisection_steps, geometric_bisection_steps,
                              least_tolerance)
from safeio.errors import ConfigError


def test_steps_of_a_known_bracket():
    assert bisection_steps("t", 0.0, 1.0, 1e-3) == 10 + 1     # ceil(log2(1000)) plus the spare halving
    assert bisection_steps("t", 0.0, 1.0, 2.0) == 0            # already narrow enough
    assert geometric_bisection_steps("t", 1.0, 4.0, 1e-6) == math.ceil(math.log2(math.log(4) / 1e-6)) + 1


@given(st.floats(-1e6, 1e6), st.floats(1e-9, 1e3), st.floats(1e-12, 1.0))
@settings(max_examples=200, deadline=None)
def test_a_bisection_ends_within_its_bound_with_the_boundary_inside(lo, width, fraction):
    """On any bracket and any accepted tolerance, the bisection ends inside its bound and its
    final bracket holds the boundary and is no wider than the tolerance."""
    hi = lo + width
    tolerance = max(fraction * width, least_tolerance(lo, hi))
    boundary = lo + 0.37 * width
    evaluations = []

    def converged(x):
        evaluations.append(x)
        return x < boundary

    out = bisect(converged, lo, hi, tolerance)
    stable, unstable = out["bracket"]
    assert unstable - stable <= tolerance
    assert stable < boundary <= unstable
    assert len(evaluations) <= 2 + bisection_steps("t", lo, hi, tolerance)


@pytest.mark.parametrize("call, field", [
    (lambda: bisect(lambda x: x < 0.3, 0.0, 0.5, 1e-20), "tolerance"),     # below the float spacing
    (lambda: bisect(lambda x: x < 0.3, 0.0, 0.5, math.nan), "tolerance"),
    (lambda: bisect(lambda x: x < 3e5, 0.0, 1e6, 1e-12), "tolerance"),     # spacing at 1e6 is 1.2e-10
    (lambda: MarginSpec(delay_tolerance_s=1e-20), "margins.delay_tolerance_s"),
    (lambda: MarginSpec(gain_tolerance_db=1e-16), "margins.gain_tolerance_db"),
    (lambda: geometric_bisection_steps("rtol", 1.0, 2.0, 1e-17), "rtol"),
    (lambda: state_feedback_level([[-1.0]], [[1.0]], [[1.0]], [[1.0], [0.0]], [[0.0], [1.0]], rtol=1e-17),
     "rtol"),
    (lambda: state_feedback_level([[-1.0]], [[1.0]], [[1.0]], [[1.0], [0.0]], [[0.0], [1.0]],
                                  gamma_max=math.inf), "gamma_max"),
])
def test_an_impossible_tolerance_is_refused_before_any_work(call, field):
    """Each of these looped for ever (or until the float overflowed) before the bound."""
    with pytest.raises(ConfigError) as err:
        call()
    assert err.value.field == field
    assert "must be" in err.value.message and "\n" not in str(err.value)


def test_the_least_tolerances_are_accepted():
    assert bisect(lambda x: x < 0.3, 0.0, 0.5, least_tolerance(0.0, 0.5))["margin"] == pytest.approx(0.3)
    assert geometric_bisection_steps("rtol", 1.0, 2.0, MIN_RELATIVE_TOLERANCE) > 0
