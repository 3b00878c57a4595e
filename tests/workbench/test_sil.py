"""Software in the loop: the exported C flown in the simulator gives the Python run's results.

One compiled loop serves every export (it calls the C at addresses it reads from its arguments),
compiled once, kept in the compiled-code cache and shared in memory by every export's class.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from analysis.claims import accuracy_claim, convergence_claim
from analysis.metrics import method_metrics
from hmv.registry import make_controller
from nonlinear.scenario import SCENARIOS
from nonlinear.simulator import compiled_loop, simulate
from workbench import cli
from workbench.export_c.build import find_compiler
from workbench.export_c.sil import sil_controller, simulate_sil

pytestmark = pytest.mark.skipif(
    find_compiler() is None, reason="no C compiler on this machine (set CC)"
)


def _leaves(value, path=""):
    """The numeric leaves of nested dicts and lists by path (None kept: a settling time unmet)."""
    if isinstance(value, dict):
        return {
            k: v for key, item in value.items() for k, v in _leaves(item, f"{path}/{key}").items()
        }
    if isinstance(value, (list, tuple)):
        return {
            k: v for i, item in enumerate(value) for k, v in _leaves(item, f"{path}/{i}").items()
        }
    return {path: value}


def _assert_same_run(python, sil, dt_sample):
    assert python.t.shape == sil.t.shape and set(python.signals) == set(sil.signals)
    assert python.units == sil.units
    a, b = _leaves(method_metrics(python)), _leaves(method_metrics(sil))
    assert a.keys() == b.keys()
    for key in a:
        if "settling_time" in key:
            assert (a[key] is None) == (b[key] is None), key
            if a[key] is not None:
                assert abs(a[key] - b[key]) <= dt_sample, key
        elif isinstance(a[key], float):
            assert b[key] == pytest.approx(a[key], rel=1e-6, abs=0.0), key
        else:
            assert a[key] == b[key], key


@pytest.mark.parametrize(
    ("name", "scenario"), [("pd", "paper_realistic"), ("lqr", "paper"), ("ptadp", "paper")]
)
def test_the_sil_run_gives_the_python_runs_metrics(name, scenario):
    sc = SCENARIOS[scenario]()
    controller = make_controller(name, sc.vehicle)
    python = simulate(sc, controller)
    sil = simulate_sil(sc, controller)
    assert sil.meta["sil"] == "float64" and sil.meta["controller"] == name
    dt_sample = sc.dt_s * python.meta["steps_per_sample"]
    _assert_same_run(python, sil, dt_sample)
    if name == "ptadp":  # the paper's claims on the run: the same verdicts
        T_c = controller.T_c
        for judge in (lambda m: convergence_claim(m, T_c), accuracy_claim):
            verdicts = [judge({"ptadp": method_metrics(run)})["holds"] for run in (python, sil)]
            assert verdicts[0] == verdicts[1]
    # the runs themselves are bit-identical: the Python and the C sum every product in index
    # order, without fused multiply-adds (docs/export_c.rst)
    worst = max(
        float(np.max(np.abs(python.signals[k] - sil.signals[k]))) for k in ("gamma", "phi", "psi")
    )
    assert worst == 0.0


def test_simulate_sil_prints_the_python_runs_json(capsys):
    argv = ["simulate", "--scenario", "paper_realistic", "--controller", "pd", "--json"]
    assert cli.main(argv) == 0
    python = json.loads(capsys.readouterr().out)
    assert cli.main([*argv, "--sil"]) == 0
    sil = json.loads(capsys.readouterr().out)
    python.pop("wall_time_s")
    sil.pop("wall_time_s")
    assert sil == python


def test_the_single_precision_build_flies_the_paper_scenario_near_the_double_one():
    sc = SCENARIOS["paper"]()
    controller = make_controller("ptadp", sc.vehicle)
    double, single = simulate_sil(sc, controller), simulate_sil(sc, controller, single=True)
    assert single.meta["sil"] == "float32"
    deviation = max(
        float(np.max(np.abs(double.signals[k] - single.signals[k])))
        for k in ("gamma", "phi", "psi")
    )
    # a float law: the runs part (so the build is not the double one), by far less than the
    # 0.01 deg of the accuracy claim (measured 5.4e-9 rad; docs/export_c.rst)
    assert 0.0 < deviation < 1e-6
    judged = [
        convergence_claim({"ptadp": method_metrics(run)}, controller.T_c)
        for run in (double, single)
    ]
    assert judged[0]["holds"] == judged[1]["holds"]


def test_float32_without_sil_is_one_line(capsys):
    assert cli.main(["simulate", "--controller", "pd", "--float32"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: --float32: needs --sil (the single-precision build of the exported C)"]


def test_one_cached_loop_flies_every_export():
    # every SIL class flies the same compiled functions, so a second controller's export flies
    # the first one's loop, with no new specialisation; no C address is a compile-time constant:
    # the loop is in the compiled-code cache (a loop holding one cannot be cached at all), and
    # the second export's run is its own C's, its Python controller's run
    sc = SCENARIOS["paper"]()
    pd_sil = sil_controller(make_controller("pd", sc.vehicle))
    simulate(sc, pd_sil, log_every=None)
    python = make_controller("esoft", sc.vehicle)
    sil = sil_controller(python)
    loop = compiled_loop(type(sil))
    assert loop is compiled_loop(type(pd_sil)) and len(loop.signatures) == 1
    assert loop._cache.load_overload(loop.signatures[0], loop.targetctx) is not None
    flown = simulate(sc, sil)
    assert len(loop.signatures) == 1
    _assert_same_run(simulate(sc, python), flown, sc.dt_s)


def test_a_ptadp_variant_flies_its_python_run_bit_for_bit():
    # the three implementation options together (39 states) on the realistic computer
    sc = SCENARIOS["paper_realistic"]()
    options = {"switching": "super_twisting", "delay_compensation_s": 0.004}
    controller = make_controller("ptadp", sc.vehicle, moment_lowpass_hz=20.0, **options)
    python, sil = simulate(sc, controller), simulate_sil(sc, controller)
    _assert_same_run(python, sil, sc.dt_s * python.meta["steps_per_sample"])
    for name in ("gamma", "phi", "psi", "xc.st_z_phi", "xc.M_f_y"):
        assert np.array_equal(python.signals[name], sil.signals[name]), name
