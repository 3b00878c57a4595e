"""Capabilities are declared on the controller classes, and every tool asks the class.

A new linear controller, registered by one line (:mod:`tests.hmv.frozen_lqr`: the ``lqr`` gain of
one sweep held at every sweep), appears in ``lpv margins``, ``lpv loop``, the bandwidth study's
linear reference and the tuning families. The known answer: at its design sweep its frozen loop is
``lqr``'s, so every linear figure there equals ``lqr``'s; at another sweep it is not.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from pydantic import Field

from analysis.tuning import families, family
from hmv import REGISTRY, register
from hmv.registry import (linear_controller_class, linear_controllers, scheduled_gain_controllers,
                          tunable_controllers)
from lpv.controllers.scheduled import Lqr, ScheduledGainLaw
from nonlinear.controllers.base import Controller, Parameters, TuningKnob
from safeio.errors import ConfigError
from tests.hmv.frozen_lqr import FrozenLqr
from workbench.cli import main


@pytest.fixture
def frozen_lqr():
    register(FrozenLqr)
    yield FrozenLqr.name
    REGISTRY.pop(FrozenLqr.name)


def _run(capsys, *argv):
    status = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return status, out, err


def test_the_built_in_classes_declare_their_capabilities():
    assert linear_controllers() == ("lpv_ref9", "lqr", "pdlf", "lpv_of", "lti_gains",
                                    "lti_systems")
    assert tunable_controllers() == ("esoft", "ptadp", "lpv_ref9", "lqr", "pdlf", "lpv_of")
    assert scheduled_gain_controllers() == ("lpv_ref9", "lqr", "pdlf")
    assert set(families()) == set(tunable_controllers())
    assert family("lqr").params(4.0) == {"e1_max_deg": 2.5, "e2_max_deg_s": 5.0, "xi_max_deg_s": 2.5}
    assert REGISTRY["ptadp"].peaks["peak_M_RL_Nm"] == ("M_RL_x", "M_RL_y", "M_RL_z")
    assert all(not REGISTRY[n].peaks for n in REGISTRY if n != "ptadp")
    with pytest.raises(ConfigError, match="linear at a frozen sweep, one of lpv_ref9, lqr, pdlf"):
        linear_controller_class("ptadp", "--controller")
    with pytest.raises(ConfigError, match="no tuning family"):
        family("pd")


class _Linear(ScheduledGainLaw):
    class Params(Parameters):
        k: float = Field(1.0, gt=0.0, description="a knob [-]")


def _declared(name: str, base=Controller, **attributes):
    return type(f"Bad_{name}", (base,), {"name": name, "Params": _Linear.Params, **attributes})


@pytest.mark.parametrize("cls, field, message", [
    (_declared("no_frozen", linear=True), "Bad_no_frozen.linear", "must implement frozen_controller"),
    (_declared("not_a_knob", tuning=("k", "-", 1.0, 2.0)), "Bad_not_a_knob.tuning", "TuningKnob"),
    (_declared("bad_range", tuning=TuningKnob("k", "-", 2.0, 1.0, True, (("k", 1.0, 1.0),))),
     "Bad_bad_range.tuning", "0 < low < high"),
    (_declared("bad_target", tuning=TuningKnob("k", "-", 1.0, 2.0, True, (("q", 1.0, 1.0),))),
     "Bad_bad_target.tuning.targets", "must name parameters"),
    (_declared("bad_peak", peaks={"peak_x": ("nope",)}), "Bad_bad_peak.peaks.peak_x", "logged signals"),
    (_declared("bad_linear", base=_Linear, linear="yes"), "Bad_bad_linear.linear", "True or False"),
])
def test_registration_refuses_a_capability_it_cannot_use(cls, field, message):
    with pytest.raises(ConfigError, match=message) as info:
        register(cls)
    assert info.value.field == field and cls.name not in REGISTRY


def _margins(capsys, controller, *extra):
    status, out, err = _run(capsys, "lpv", "margins", "--controller", controller, "--json", *extra)
    assert status == 0, err
    return json.loads(out)["linear"]


def test_a_registered_linear_controller_has_linear_margins_and_loops(frozen_lqr, capsys):
    assert frozen_lqr in linear_controllers()
    at_15 = ("--sweep-range", 15, 15, "--sweep-grid", 1)
    ours, lqr = _margins(capsys, frozen_lqr, *at_15), _margins(capsys, "lqr", *at_15)
    assert ours["controller"] == frozen_lqr and ours["points"][0]["sigma_deg"] == 15.0
    assert ours["points"] == lqr["points"]   # the same gain at its design sweep
    status, out, err = _run(capsys, "lpv", "loop", "--controller", frozen_lqr, "--sweep-deg", 15, "--json")
    assert status == 0, err
    status, lqr_out, err = _run(capsys, "lpv", "loop", "--controller", "lqr", "--sweep-deg", 15, "--json")
    mine, theirs = json.loads(out), json.loads(lqr_out)
    assert mine["L"]["C"] == theirs["L"]["C"] and mine["margins"] == theirs["margins"]
    grid = _margins(capsys, frozen_lqr, "--sweep-grid", 3)   # over lqr's range, 5..25 deg
    assert [p["sigma_deg"] for p in grid["points"]] == [5.0, 15.0, 25.0]
    lqr_grid = _margins(capsys, "lqr", "--sweep-grid", 3)
    assert grid["points"][0]["channels"] != lqr_grid["points"][0]["channels"]   # unscheduled at 5


def test_a_registered_linear_controller_gets_the_bandwidth_studys_linear_reference(frozen_lqr, capsys):
    from analysis.bandwidth import BandwidthSpec, linear_reference
    from nonlinear.vehicle import VehicleModel

    status, out, err = _run(capsys, "study", "bandwidth", "--controller", frozen_lqr, "--sweep-deg", 15,
                            "--amplitude-nm", 5, "--points", 3, "--frequency-range", 20, 200,
                            "--settle-s", 0.5, "--min-window-s", 0, "--workers", 1, "--json")
    assert status == 0, err
    report = json.loads(out)
    assert "linear" in report
    nominal = VehicleModel()
    spec = BandwidthSpec(sweep_deg=15.0, amplitudes_Nm=(5.0,), points=3, frequency_min_rad_s=20.0,
                         frequency_max_rad_s=200.0, settle_s=0.5, min_window_s=0.0)
    lqr = linear_reference(nominal, Lqr(nominal), spec)
    for channel, reference in report["linear"]["reference"].items():
        np.testing.assert_allclose(reference["S_gain"], lqr[channel]["S_gain"], rtol=1e-12)
    for block in report["linear"]["errors"]:   # the measurement agrees with its linear loop
        for channel in block["channels"].values():
            assert channel["points"] > 0 and channel["max_gain_error"] < 0.05


def test_a_registered_tunable_controller_is_a_tuning_family(frozen_lqr):
    assert frozen_lqr in tunable_controllers()
    found = families()[frozen_lqr]
    assert (found.method, found.knob, found.low, found.high) == (frozen_lqr, "gain scale", 0.5, 2.0)
    assert family(frozen_lqr).params(2.0) == {"gain_scale": 2.0}
    assert np.all(found.sweep_values(3) == np.geomspace(0.5, 2.0, 3))


def test_a_registered_scheduled_gain_controller_gets_the_sweep_rate_certificate(frozen_lqr):
    """The report certifies the members that fly a static gain schedule, asked of their classes;
    the certificate analyses the table the controller flies and bounds its frozen loops."""
    from lpv.analysis.sweep_rate_study import certified_sweep_study
    from lpv.gridded_build import controller_schedule
    from nonlinear.vehicle import VehicleModel
    from analysis.paper_studies import certified_members

    assert scheduled_gain_controllers() == ("lpv_ref9", "lqr", "pdlf", frozen_lqr)
    members = {m: (m, {}) for m in ("ptadp", "lqr", "lpv_of", "esoft", frozen_lqr, "lti_systems")}
    members["pdlf (matched)"] = ("pdlf", {"W_e": 3000.0})
    assert list(certified_members(members)) == ["lqr", frozen_lqr, "pdlf (matched)"]
    assert certified_members(members)["pdlf (matched)"] == ("pdlf", {"W_e": 3000.0})

    nominal = VehicleModel()
    ours, lqr = FrozenLqr(nominal), Lqr(nominal)
    table, sweep_range, attitude, _ = controller_schedule(ours)
    assert table is ours.pack()   # it has no design: the table it packs is the one analysed
    assert sweep_range == lqr.scheduled_range_deg() and attitude == lqr.loop_attitude_deg()
    (row,) = certified_sweep_study(nominal, {frozen_lqr: ours}, durations=(10.0,), grid_points=3)
    assert row["controller"] == frozen_lqr and row["gamma"] is not None, row   # certified
    # an induced-L2 bound over the sweep bounds every frozen loop, and a constant X is no better
    assert row["frozen_lower_bound"] <= row["gamma"] <= row["gamma_constant_X"] * (1 + 1e-6)


def test_a_registered_tunable_controller_is_a_baseline_of_the_implementation_study(frozen_lqr):
    """The implementation study's baselines are the fair comparison's families, asked of the
    classes: every tunable controller but the reference, whose variants are the members."""
    from analysis.implementation_study import baseline_methods, baselines

    assert baseline_methods() == ("esoft", "lpv_ref9", "lqr", "pdlf", "lpv_of", frozen_lqr)
    entry = baselines({frozen_lqr: {"gain_scale": 2.0}})[-1]
    assert entry == {"controller": frozen_lqr, "params": {"gain_scale": 2.0}, "baseline": True}


def test_pdlf_and_the_static_adapter_have_linear_margins(capsys, tmp_path):
    pdlf = _margins(capsys, "pdlf", "--sweep-grid", 3)
    assert [p["sigma_deg"] for p in pdlf["points"]] == [5.0, 15.0, 25.0]
    assert all(p["stable"] for p in pdlf["points"])
    gain = np.full((3, 9), 10.0)
    config = tmp_path / "gains.toml"
    config.write_text(f"[controllers.lti_gains]\ngains = [{gain.tolist()}]\n")
    adapter = _margins(capsys, "lti_gains", "--config", config, "--sweep-range", 10, 20,
                       "--sweep-grid", 2)
    assert [p["sigma_deg"] for p in adapter["points"]] == [10.0, 20.0]
    assert all(len(p["channels"]) == 3 for p in adapter["points"])


def test_the_docs_show_the_registered_controller_as_it_is():
    """docs/adding_controller.rst prints the class of tests/hmv/frozen_lqr.py, line for line."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    source = (root / "tests" / "hmv" / "frozen_lqr.py").read_text()
    shown = source[source.index("class FrozenLqr"):].rstrip("\n").splitlines()
    page = (root / "docs" / "adding_controller.rst").read_text()
    assert "\n".join(("   " + line) if line else "" for line in shown) in page
