"""The designer's worker processes (workbench.designer.pool): the same designs, or none needed.

A fresh regional design made by the page's model (:func:`workbench.designer.model.run_design`,
design cache off) while the pool runs must be the design made without it, bit for bit, and its
regions must have been solved in the workers (their process ids are not this one's). A pool
that cannot start, or whose worker dies, leaves the designs to this process without an error.
The server's warm-up has every worker build the LMI problems of the default sizes, so that a
fresh design of those sizes builds none in any worker.
"""

from __future__ import annotations

import dataclasses
import os
import signal

import numpy as np
import pytest

from workbench.designer import model, pool
from workbench.designer.model import Settings, run_design

#: a small fresh design: 2 regions, the design cache off
SETTINGS = Settings(n_regions=2, sweep_range_deg=(10.0, 20.0), cache=False)


def _gains(outcome) -> list[bytes]:
    """Every region's gain, certificate and level as exact bits."""
    out = []
    for region in outcome.design.regions:
        syn = region.synthesis
        out += [syn.K.tobytes(), syn.X.tobytes(), np.float64(syn.gamma).tobytes(), syn.message]
    return out


def _pid(_item) -> int:
    return os.getpid()


def _problems_built(_item) -> int:
    """How many LMI problems this process has built [-]."""
    from lpv.synthesis.lmi_problem import COMPILED

    return COMPILED.misses


@pytest.fixture
def running_pool():
    """The pool with 2 workers, stopped after the test."""
    assert pool.start(2) == 2
    try:
        yield
    finally:
        pool.stop()


def test_a_design_on_the_workers_is_the_design_without_them(running_pool, monkeypatch):
    from lpv.synthesis import regional

    solved_in = []
    design = regional.design_regional

    def recording(nominal, spec, **kwargs):
        mapper = kwargs["mapper"]
        assert mapper is not None
        solved_in.extend(mapper(_pid, range(spec.n_regions)))
        return design(nominal, spec, **kwargs)

    monkeypatch.setattr(regional, "design_regional", recording)
    pooled = run_design(SETTINGS)
    monkeypatch.undo()
    pool.stop()
    assert pool.workers() == 0 and pool.mapper() is None
    serial = run_design(SETTINGS)
    assert pooled.usable and serial.usable
    assert solved_in and os.getpid() not in solved_in
    assert _gains(pooled) == _gains(serial)
    assert pooled.rows[0]["gamma"] == serial.rows[0]["gamma"]


def test_a_pool_that_cannot_start_leaves_the_design_to_this_process(monkeypatch):
    def no_processes():
        raise OSError("no processes may be started here")

    monkeypatch.setattr(pool, "_context", no_processes)
    assert pool.start(2) == 0
    assert pool.workers() == 0 and pool.mapper() is None
    assert run_design(SETTINGS).usable


def test_a_dead_worker_leaves_the_items_to_this_process(running_pool):
    mapper = pool.mapper()
    for pid in list(pool._pool._processes):
        os.kill(pid, signal.SIGKILL)
    assert mapper(abs, [-1.0, -2.5, 3.0]) == [1.0, 2.5, 3.0]
    assert pool.workers() == 0 and pool.mapper() is None


def test_one_core_starts_no_workers():
    assert pool.start(1) == 0 and pool.workers() == 0


def test_on_every_worker_runs_the_whole_list_on_each_worker(running_pool):
    runs = pool.on_every_worker(_pid, range(3))
    assert len(runs) == 2
    assert all(len(run) == 3 and len(set(run)) == 1 for run in runs)
    workers = {run[0] for run in runs}
    assert len(workers) == 2 and os.getpid() not in workers


def test_after_the_warm_up_a_fresh_design_builds_no_problem_in_a_worker(running_pool):
    model._warm_workers(SETTINGS)
    built = [run[0] for run in pool.on_every_worker(_problems_built, [None])]
    assert all(count > 0 for count in built)
    changed = dataclasses.replace(SETTINGS, gamma="3.7")
    assert run_design(changed).usable
    assert [run[0] for run in pool.on_every_worker(_problems_built, [None])] == built
    # the same check fails on another size: a design of 3 regions builds new problems
    assert run_design(dataclasses.replace(changed, n_regions=3)).usable
    assert [run[0] for run in pool.on_every_worker(_problems_built, [None])] != built


def test_on_every_worker_without_workers_runs_the_list_here():
    assert pool.workers() == 0
    assert pool.on_every_worker(abs, [-1.0, 2.0]) == [[1.0, 2.0]]
