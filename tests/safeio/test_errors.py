"""Every project exception round-trips through pickle as itself (it crosses process boundaries)."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from safeio.errors import ConfigError, DivergenceError, GuardWarning, unknown_name

CASES = [
    ConfigError("ptadp.T_c", "must be > 0", -1.0),
    ConfigError("scenario", "file is empty"),                       # no value
    ConfigError("vehicle.J0", "must be finite", np.array([1.0, np.inf])),
    ConfigError("x", "an unpicklable value travels as its repr", lambda: 0),
    unknown_name("controller", "pdd", ["pd", "ptadp"]),
    DivergenceError(1.25, "phi", "is not finite", {"phi": 0.1, "q": -3.0}),
    GuardWarning("alpha", "alpha left the fits' range 0-12 deg at t = 0.4 s"),
]


@pytest.mark.parametrize("error", CASES, ids=lambda e: type(e).__name__)
def test_round_trip_keeps_type_message_and_fields(error):
    copy = pickle.loads(pickle.dumps(error))
    assert type(copy) is type(error)
    assert str(copy) == str(error)
    for attr in ("field", "message", "time_s", "signal", "reason", "last_state", "guard"):
        if hasattr(error, attr):
            assert getattr(copy, attr) == getattr(error, attr)
