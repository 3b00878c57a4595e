"""The tuple forms the scheduled laws fly (:func:`lpv.controllers.schedule.design_state_terms`,
:func:`~lpv.controllers.schedule.scheduled_trim_terms`,
:func:`~lpv.controllers.schedule.scheduled_feedback_terms`) give the bits of the array forms they
replace in the RK4 stages: ``numpy.interp`` per trim column (NumPy's and numba's), the product of
the blended gain with the design state, and ``R(Omega) omega`` by ``matvec``.

The known answers are the array forms themselves, compiled as the laws used them, and for the
schedule's pass over its boundaries the full pass written here in Python; the schedules are
drawn by hypothesis, with sweeps on the table's points, the band edges, beyond the ends and NaN.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lpv.controllers.schedule import (
    design_state_terms,
    schedule_table,
    scheduled_feedback_terms,
    scheduled_gain,
    scheduled_trim,
    scheduled_trim_terms,
)
from nonlinear import layout as L
from nonlinear._jit import jit
from nonlinear.plant import R_matrix, matvec, small_matvec


@jit
def _interp_columns(sigma, ts, tu):
    u = np.empty(3)
    for i in range(3):
        u[i] = np.interp(sigma, ts, tu[:, i])
    return u


@jit
def _array_feedback(sigma, table, v):
    return small_matvec(scheduled_gain(sigma, table), v)


@jit
def _array_design_state(y, xi):
    Om = y[L.Y_OM : L.Y_OM + 3]
    x = np.empty(9)
    x[0:3] = Om - y[L.Y_OMC : L.Y_OMC + 3]
    x[3:6] = matvec(R_matrix(Om), y[L.Y_W : L.Y_W + 3]) - y[L.Y_DOMC : L.Y_DOMC + 3]
    x[6:9] = xi
    return x


@st.composite
def schedules(draw):
    """A schedule of 1-5 regions with random gains and a trim table of 1-12 points, and a list of
    sweeps that includes its special points [rad]."""
    n = draw(st.integers(1, 5))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    boundaries = np.sort(rng.uniform(0.1, 0.9, n - 1))
    while n > 2 and np.min(np.diff(boundaries)) < 0.02:
        boundaries = np.sort(rng.uniform(0.1, 0.9, n - 1))
    gap = np.min(np.diff(boundaries)) if n > 2 else 0.5
    overlap = draw(st.sampled_from([0.0, 0.2, 0.45])) * gap
    gains = rng.normal(scale=draw(st.sampled_from([1.0, 1e3, 1e6])), size=(n, 3, 9))
    if draw(st.booleans()):
        gains[rng.random(gains.shape) < 0.3] = 0.0
    m = draw(st.integers(1, 12))
    ts = np.cumsum(rng.uniform(0.01, 0.2, m))
    tu = rng.normal(scale=50.0, size=(m, 3))
    if m > 1 and draw(st.booleans()):
        tu[1] = tu[0]  # a flat stretch
    table = schedule_table(boundaries, overlap, gains, ts, tu)
    special = [*ts, ts[0] - 0.01, ts[-1] + 0.01, *boundaries]
    special += [b + s * overlap for b in boundaries for s in (-1.0, 1.0)]
    special += list(rng.uniform(-0.1, 1.1, 20)) + [np.nan, -0.0]
    return table, np.asarray(special, dtype=float), rng.normal(size=(len(special), 9))


@settings(max_examples=200, deadline=None)
@given(schedules())
def test_the_trim_terms_are_numpy_interp_to_the_bit(drawn):
    table, sweeps, _ = drawn
    ts, tu = table.trim_sweep_rad, table.trim_u_Nm
    for sigma in sweeps:
        got = np.array(scheduled_trim_terms(sigma, table))
        np.testing.assert_array_equal(got, _interp_columns(sigma, ts, tu))
        np.testing.assert_array_equal(got, [np.interp(sigma, ts, tu[:, i]) for i in range(3)])
        np.testing.assert_array_equal(scheduled_trim(sigma, table), got)


def _full_pass_gain(sigma, table):
    """K(sigma) by a pass over every boundary (no early exit), in Python."""
    dov, gains = table.overlap_rad, table.gains
    j = 0
    for k, b in enumerate(table.boundaries_rad):
        if abs(sigma - b) < dov:
            w = min(1.0, max(0.0, (b + dov - sigma) / (2.0 * dov)))
            return w * gains[k] + (1.0 - w) * gains[k + 1]
        if sigma >= b:
            j = k + 1
    return gains[j].copy()


@settings(max_examples=200, deadline=None)
@given(schedules())
def test_the_scheduled_gain_is_the_full_pass_over_the_boundaries(drawn):
    table, sweeps, _ = drawn
    for sigma in sweeps:
        np.testing.assert_array_equal(scheduled_gain(sigma, table), _full_pass_gain(sigma, table))


@settings(max_examples=200, deadline=None)
@given(schedules())
def test_the_feedback_terms_are_the_blended_gain_times_the_state_to_the_bit(drawn):
    table, sweeps, states = drawn
    for sigma, v in zip(sweeps, states, strict=True):
        got = np.array(scheduled_feedback_terms(sigma, table, v))
        np.testing.assert_array_equal(got, _array_feedback(sigma, table, v))
        np.testing.assert_array_equal(
            got, np.array(scheduled_feedback_terms(sigma, table, tuple(v)))
        )


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_design_state_terms_are_the_array_form_to_the_bit(seed):
    rng = np.random.default_rng(seed)
    y = rng.normal(scale=0.5, size=L.NY)
    xi = rng.normal(size=3)
    np.testing.assert_array_equal(np.array(design_state_terms(y, xi)), _array_design_state(y, xi))
