"""Determinism: the same configuration gives bitwise-identical results and metrics.

Every signal of two runs is compared with ``np.array_equal`` (no tolerance):
runs of the same controller instance (no state left behind in the object or
its packed parameters), of a fresh instance, in another process (the
command line, loading the compiled loop from the disk cache), and after a
save/load round trip. The seeded studies' tables are checked in
tests/analysis/test_study.py (every backend, replay, resume); the report's
metrics.json is compared across two builds in a slow test.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from analysis.metrics import method_metrics
from hmv.registry import make_controller
from nonlinear.compiled_params import flat_values, is_record
from nonlinear.result import SimResult
from nonlinear.simulator import simulate
from nonlinear.scenario import build_scenario

ROOT = Path(__file__).resolve().parents[2]
#: a run long enough for every controller's transient, the sweep and the disturbances to act
SCENARIO = build_scenario("paper", duration_s=2.0)
RUN_META = ("wall_time_s",)  # the only metadata allowed to differ between identical runs


def assert_identical(a: SimResult, b: SimResult) -> None:
    assert np.array_equal(a.t, b.t)
    assert a.names == b.names and a.units == b.units
    for name in a.names:
        assert a[name].dtype == b[name].dtype
        assert np.array_equal(a[name], b[name], equal_nan=True), name
    strip = lambda meta: {k: v for k, v in meta.items() if k not in RUN_META}  # noqa: E731
    assert json.dumps(strip(a.meta), sort_keys=True) == json.dumps(strip(b.meta), sort_keys=True)


def _flat(packed):
    """A copy of a controller's parameters as one flat array (a record laid out flat)."""
    return flat_values(packed) if is_record(packed) else np.array(packed, copy=True)


@pytest.mark.parametrize("name", ["pd", "esoft", "ptadp", "lqr"])
def test_repeated_runs_are_bitwise_identical(name):
    controller = make_controller(name, SCENARIO.vehicle)
    packed = _flat(controller.pack())
    first = simulate(SCENARIO, controller)
    again = simulate(SCENARIO, controller)        # the same instance: nothing left behind
    fresh = simulate(SCENARIO, make_controller(name, SCENARIO.vehicle))
    assert np.array_equal(_flat(controller.pack()), packed)  # the compiled code left pc alone
    assert_identical(first, again)
    assert_identical(first, fresh)
    metrics = [json.dumps(method_metrics(r, steady_window_s=1.0), default=float) for r in (first, fresh)]
    assert metrics[0] == metrics[1]


def test_sparse_logging_is_the_same_run_subsampled():
    controller = make_controller("pd", SCENARIO.vehicle)
    full = simulate(SCENARIO, controller)
    sparse = simulate(SCENARIO, controller, log_every=10)
    for name in full.names:
        assert np.array_equal(full[name][::10], sparse[name]), name


def test_save_load_round_trip_is_bitwise(tmp_path):
    result = simulate(SCENARIO, make_controller("esoft", SCENARIO.vehicle))
    loaded = SimResult.load(result.save(tmp_path / "run.npz"))
    assert_identical(result, loaded)
    assert loaded.meta == json.loads(json.dumps(result.meta))


def test_another_process_gives_the_same_bits(tmp_path):
    config = tmp_path / "run.toml"
    config.write_text('[scenario]\nduration_s = 2.0\n[controllers.ptadp]\nT_c = 1.5\n')
    out = tmp_path / "run.npz"
    proc = subprocess.run([sys.executable, "-m", "workbench", "simulate", "--controller", "ptadp",
                           "--config", str(config), "--out", str(out), "--json"],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    here = simulate(SCENARIO, make_controller("ptadp", SCENARIO.vehicle, T_c=1.5))
    assert_identical(SimResult.load(out), here)
    printed = json.loads(proc.stdout)["metrics"]
    assert printed == json.loads(json.dumps(method_metrics(here, steady_window_s=2.0), default=float))


@pytest.mark.slow
def test_lpv_ref9_runs_are_bitwise_identical():
    controller = make_controller("lpv_ref9", SCENARIO.vehicle)
    assert_identical(simulate(SCENARIO, controller), simulate(SCENARIO, make_controller("lpv_ref9", SCENARIO.vehicle)))


#: metrics.json entries that record the build (versions, git revision, compute times), not its results
BUILD_KEYS = ("wall_time_s", "versions", "workbench_version", "timings_s", "time_s")


def _results_only(value):
    if isinstance(value, dict):
        return {k: _results_only(v) for k, v in value.items() if k not in BUILD_KEYS}
    if isinstance(value, list):
        return [_results_only(v) for v in value]
    return value


@pytest.mark.slow
def test_two_quick_reports_have_identical_metrics(tmp_path):
    from workbench.report.build import build_paper_report
    first = build_paper_report(tmp_path / "a", {}, quick=True, progress=False)
    second = build_paper_report(tmp_path / "b", {}, quick=True, progress=False)
    assert _results_only(first) == _results_only(second)
    a = json.loads((tmp_path / "a" / "metrics.json").read_text())
    b = json.loads((tmp_path / "b" / "metrics.json").read_text())
    assert _results_only(a) == _results_only(b)
    for png in sorted((tmp_path / "a").rglob("*.png")):
        assert png.read_bytes() == (tmp_path / "b" / png.relative_to(tmp_path / "a")).read_bytes(), png.name
