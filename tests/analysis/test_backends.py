"""Backends: an error raised in a worker reaches the caller as the same one-line project error."""

from __future__ import annotations

import pytest

from analysis.backends import SerialBackend, make_backend, parallel_map
from safeio.errors import ConfigError, DivergenceError


def _fail(study, chunk):
    if chunk == [1]:
        raise ConfigError("reference.sweep_end_deg", "must lie in the design's sweep range [5, 25] deg", 27.5)
    if chunk == [2]:
        raise DivergenceError(0.5, "phi", "is not finite", {"phi": 1.0})
    return chunk


@pytest.mark.parametrize("backend", ["serial", "processes", "dask"])
def test_a_worker_error_arrives_as_itself(backend):
    engine = make_backend(backend, workers=2)
    with pytest.raises((ConfigError, DivergenceError)) as info:
        with engine:
            list(engine.map_unordered(_fail, None, [[0], [1], [2]]))
    error = info.value
    if isinstance(error, ConfigError):
        assert str(error) == ("reference.sweep_end_deg: must lie in the design's sweep range [5, 25] deg "
                              "(got 27.5)")
    else:
        assert error.time_s == 0.5 and error.signal == "phi"


def _square(x):
    return x * x


def test_parallel_map_keeps_the_order_of_its_items():
    assert parallel_map(_square, range(7), workers=2) == [x * x for x in range(7)]
    assert parallel_map(_square, range(3), workers=1) == [0, 1, 4]


def test_serial_backend_is_the_one_for_one_worker():
    assert isinstance(make_backend("serial"), SerialBackend)
