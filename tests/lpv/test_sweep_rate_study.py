"""The certified side of the sweep-rate study (lpv.sweep_rate_study)."""

from __future__ import annotations

import pytest

from lpv.sweep_rate_study import certified_sweep_study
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
