"""The certified side of the sweep-rate study (lpv.analysis.sweep_rate_study)."""

from __future__ import annotations

import pytest

from lpv.analysis.sweep_rate_study import certified_sweep_study
from safeio.errors import ConfigError


def test_faster_sweeps_need_larger_certified_bounds(vehicle, controllers):
    rows = certified_sweep_study(vehicle, {"lpv_ref9": controllers["lpv_ref9"]}, durations=(10.0, 1.0),
                                 grid_points=5)
    slow, fast = rows
    assert fast["peak_rate_deg_s"] > 5 * slow["peak_rate_deg_s"]
    assert slow["frozen_lower_bound"] <= slow["gamma"] * (1 + 1e-6)
    assert slow["gamma"] <= fast["gamma"] * (1 + 1e-6) <= fast["gamma_constant_X"] * (1 + 2e-6)
    assert slow["dwell_met"] and fast["dwell_met"]
    assert fast["min_switch_interval_s"] < slow["min_switch_interval_s"]


def test_only_scheduled_controllers(vehicle):
    from hmv.registry import make_controller
    with pytest.raises(ConfigError, match="packed gain schedule"):
        certified_sweep_study(vehicle, {"pd": make_controller("pd", vehicle)})


def test_a_rate_bounded_design_pickles_with_its_basis(vehicle):
    """The report sends pdlf (whose design holds a polynomial basis) to worker processes."""
    import pickle

    import numpy as np

    from lpv.gridded import constant_basis, polynomial_basis

    basis = polynomial_basis(np.linspace(5.0, 25.0, 5), "1,s,s2")
    copy = pickle.loads(pickle.dumps(basis))
    x = np.array([6.0, 17.5])
    assert all(np.array_equal(a, b) for a, b in zip(copy.functions(x), basis.functions(x)))
    values, derivatives = pickle.loads(pickle.dumps(constant_basis(3))).functions(x)
    assert np.array_equal(values, np.ones((2, 1))) and np.array_equal(derivatives, np.zeros((2, 1)))


def test_rows_do_not_depend_on_the_mapper(vehicle, controllers):
    """Each analysis is independent: run in two forked processes (controllers pickled to them),
    the rows equal the serial ones, in the same order."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    chosen = {"lqr": controllers["lqr"], "lpv_ref9": controllers["lpv_ref9"]}
    serial = certified_sweep_study(vehicle, chosen, durations=(10.0, 1.0), grid_points=3)
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("fork")) as pool:
        parallel = certified_sweep_study(vehicle, chosen, durations=(10.0, 1.0), grid_points=3,
                                         mapper=lambda f, items: list(pool.map(f, items)))
    assert [(r["controller"], r["duration_s"]) for r in serial] == [("lqr", 10.0), ("lqr", 1.0),
                                                                    ("lpv_ref9", 10.0), ("lpv_ref9", 1.0)]
    assert parallel == serial
