"""The streamed metrics' ring buffer of the steady window: each step's errors in row k % length.

:func:`nonlinear.stream.stream_sample` keeps the row it writes in ``total[T_SLOT]``, advanced by
one a call, instead of dividing the step by the ring's length. The known answer is the placement
by the modulo itself, written here in Python: after any number of steps, for any ring length,
every row holds the errors of the last step that the modulo sends there, and the kept row is the
next step's.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from nonlinear import layout as L
from nonlinear._offsets import T_COUNT, T_SLOT
from nonlinear.stream import RAD_TO_DEG, Stream, StreamSpec, stream_sample


def _stream(steps: int, window_steps: int) -> Stream:
    """A stream whose ring holds ``window_steps + 2`` rows (fewer when the run is shorter)."""
    dt = 1e-3
    return Stream(StreamSpec(window_s=window_steps * dt), dt, steps, ("a", "b", "c"), 2)


@settings(max_examples=40, deadline=None)
@given(
    steps=st.integers(min_value=1, max_value=60),
    window_steps=st.integers(min_value=1, max_value=12),
    seed=st.integers(min_value=0, max_value=2**32 - 1),
)
def test_each_step_lands_in_the_row_the_modulo_gives(steps, window_steps, seed):
    rng = np.random.default_rng(seed)
    stream = _stream(steps, window_steps)
    n = stream.ring.shape[0]
    expected = np.zeros_like(stream.ring)
    outputs, sig, xc = np.zeros(6), np.zeros(2), np.zeros(3)
    for k in range(steps + 1):  # a run of `steps` steps has steps + 1 samples
        x, y, u = rng.normal(0, 0.01, L.NX), rng.normal(0, 0.01, L.NY), rng.normal(0, 1, 3)
        stream_sample(k, k * 1e-3, x, y, u, outputs, sig, xc, stream.thresholds, *stream.arrays)
        for i in range(3):
            expected[k % n, i] = abs((x[L.OM + i] - y[L.Y_OMC + i]) * RAD_TO_DEG)
        assert stream.total[T_SLOT] == (k + 1) % n
    assert stream.total[T_COUNT] == steps + 1
    assert np.array_equal(stream.ring, expected)


def test_a_ring_of_one_row_keeps_the_last_step():
    """A ring of one row, which no run builds (a run of one step already has two samples): the
    row wraps at every step, so it holds the last step's errors."""
    stream = _stream(1, 1)
    stream.ring = np.zeros((1, 3))
    outputs, sig, xc = np.zeros(6), np.zeros(2), np.zeros(3)
    for k, error in enumerate((0.1, 0.2, 0.3)):
        x, y = np.zeros(L.NX), np.zeros(L.NY)
        x[L.OM] = error
        stream_sample(k, k * 1e-3, x, y, np.zeros(3), outputs, sig, xc, stream.thresholds,
                      stream.acc, stream.total, stream.ring, stream.sig_peak, stream.norm_group,
                      stream.norm_max, stream.norm_final)
        assert stream.total[T_SLOT] == 0.0
    assert stream.ring[0, 0] == 0.3 * RAD_TO_DEG
