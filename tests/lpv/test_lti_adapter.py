"""The LTI adapters: static gains reproduce the lqr run; an LQG designed with python-control flies
the paper scenario, and its simulated small-signal response is the linear loop's."""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest

from analysis.metrics import method_metrics
from hmv import Mismatch, make_controller, paper, simulate
from lpv.analysis.frozen_stability import UnstableLoopWarning
from lpv.analysis.loops import loops
from lpv.controllers.lti_adapter import LtiGains, LtiSystems, midpoints, point_weights
from lpv.controllers.schedule import ScheduleTable, scheduled_gain
from nonlinear.scenario import paper_realistic
from nonlinear.vehicle import DEG
from safeio.errors import ConfigError
from tests.lpv.lti_examples import lqg_system, lqg_systems, lqr_gains, schedule_of


@pytest.fixture(scope="module")
def lqg(controllers):
    return lqg_systems(controllers["lqr"])


@pytest.fixture(scope="module")
def paper_runs(controllers, lqg):
    scenario = paper()
    return {"lqr": simulate(scenario, controllers["lqr"]),
            "lti_gains": simulate(scenario, lqr_gains(controllers["lqr"])), "lti_systems": simulate(scenario, lqg)}


def _numbers(tree, path=""):
    """Every number of a nested metrics dict, by its path."""
    if isinstance(tree, dict):
        return {k: v for key, sub in tree.items() for k, v in _numbers(sub, f"{path}.{key}").items()}
    return {path: tree} if isinstance(tree, (int, float)) else {}


def test_the_static_adapter_fed_the_lqr_schedule_reproduces_the_lqr_paper_run(controllers, paper_runs):
    lqr, adapter = paper_runs["lqr"], paper_runs["lti_gains"]
    flown, schedule = lqr_gains(controllers["lqr"]).pack(), controllers["lqr"].pack()
    for field in ScheduleTable._fields:     # the adapter flies the lqr schedule, field by field
        assert np.array_equal(getattr(flown, field), getattr(schedule, field)), field
    for name in ("gamma", "phi", "psi", "e_gamma", "e_phi", "e_psi", "p", "q", "r"):
        assert np.max(np.abs(adapter[name] - lqr[name])) <= 1e-9, name
    for axis in "xyz":
        scale = np.max(np.abs(lqr[f"u_{axis}"]))
        assert np.max(np.abs(adapter[f"u_{axis}"] - lqr[f"u_{axis}"])) <= 1e-9 * scale
    ours, theirs = _numbers(method_metrics(adapter)), _numbers(method_metrics(lqr))
    assert ours.keys() == theirs.keys() and len(ours) > 20
    for key, value in theirs.items():
        assert ours[key] == pytest.approx(value, rel=1e-9, abs=1e-300), key


def test_the_lqg_flies_the_paper_scenario_about_as_well_as_the_lqr(paper_runs):
    """Measured: the last 2 s errors of the LQG are 1.2 times those of the LQR it estimates for
    (0.19, 0.37, 0.25 deg against 0.15, 0.31, 0.21 deg), its peak moment 310 N m."""
    lqg, lqr = paper_runs["lti_systems"], paper_runs["lqr"]
    tail = lqg.t >= lqg.t[-1] - 2.0
    for name in ("e_gamma", "e_phi", "e_psi"):
        assert np.all(np.isfinite(lqg[name]))
        ours, theirs = np.max(np.abs(lqg[name][tail])), np.max(np.abs(lqr[name][tail]))
        assert ours <= 1.5 * theirs and ours < 0.5 * DEG, name


def test_the_lqg_flies_a_sampled_flight_computer(lqg):
    """The systems are continuous-time; the realistic flight computer samples them at 500 Hz with
    forward-Euler state updates, a 4 ms delay and sensor noise. Measured: last-2 s errors 0.21, 0.35,
    0.23 deg (lqr: 0.17, 0.29, 0.18 deg)."""
    run = simulate(paper_realistic(), lqg)
    assert run.meta["steps_per_sample"] == 2 and lqg.sample_time_s == 0.0
    tail = run.t >= run.t[-1] - 2.0
    for name in ("e_gamma", "e_phi", "e_psi"):
        assert np.all(np.isfinite(run[name])) and np.max(np.abs(run[name][tail])) < 0.5 * DEG, name


def _frozen(sweep_deg, amplitude_Nm, frequency_rad_s):
    """The nominal plant at rest at a frozen sweep, with a sine moment on the pitch axis."""
    return paper().replace(
        mismatch=Mismatch().model_dump(), duration_s=3.0, initial_sweep_deg=sweep_deg,
        reference={"attitude_deg": (0.0, 10.15, 0.0), "sweep_start_deg": sweep_deg, "sweep_end_deg": sweep_deg},
        vehicle={"d_amplitude": (0.0, amplitude_Nm, 0.0), "d_freq": (0.0, frequency_rad_s, 0.0),
                 "d_phase": (0.0, 0.0, 0.0)})


@pytest.mark.parametrize("which", ["lqr", "lqg"])
def test_the_simulated_small_signal_response_is_the_linear_loops(which, controllers, lqg):
    """A 2 N m sine at 6 rad/s on the pitch axis, at 14.5 deg (inside the 14-16 deg blending band,
    so the LQG's output is the 3:1 blend of two regions' systems running in parallel). The
    small-signal response is the difference of runs with and without the sine; the linear one is
    python-control's forced_response of the loops' disturbance maps. The comparison is first shown
    on lqr, whose loops match the project's closed-loop matrices (test_loops.py); measured relative
    error 3.6e-6 for both, the O(amplitude) of the nonlinearity."""
    controller = controllers["lqr"] if which == "lqr" else lqg
    sweep, amplitude, frequency = 14.5, 2.0, 6.0
    quiet = simulate(_frozen(sweep, 0.0, frequency), controller, hold=False)
    loud = simulate(_frozen(sweep, amplitude, frequency), controller, hold=False)
    t = quiet.t
    d = np.zeros((3, t.size))
    d[1] = amplitude * np.sin(frequency * t)
    lp = loops(controller, sweep)
    error = control.forced_response(lp.disturbance_to_error, T=t, U=d).outputs
    command = control.forced_response(lp.disturbance_to_command, T=t, U=d).outputs
    for simulated, linear in ((loud["e_phi"] - quiet["e_phi"], error[1]),
                              (-(loud["u_y"] - quiet["u_y"]), command[1])):
        assert np.max(np.abs(simulated)) > 0.0
        assert np.max(np.abs(simulated - linear)) <= 1e-4 * np.max(np.abs(linear))


def test_outputs_are_blended_not_matrices_so_the_realisation_does_not_matter(controllers, lqg):
    """Each system replaced by a similar realisation (T A T^-1, T B, C T^-1): the loop at a
    blended sweep is the same (a blend of matrix entries would not be)."""
    rng = np.random.default_rng(3)
    systems = []
    for r in controllers["lqr"].design.regions:
        s = lqg_system(r.point, r.K)
        T = np.eye(s.nstates) + 0.3 * rng.standard_normal((s.nstates, s.nstates))
        Ti = np.linalg.inv(T)
        systems.append(control.ss(T @ s.A @ Ti, T @ s.B, s.C @ Ti, s.D))
    other = LtiSystems(controllers["lqr"].nominal, systems=systems, **schedule_of(controllers["lqr"]))
    w = np.logspace(-1, 3, 60)
    for sweep in (12.5, 14.5, 15.0):
        a, b = loops(lqg, sweep).L(1j * w), loops(other, sweep).L(1j * w)
        assert np.max(np.abs(a - b)) <= 1e-8 * np.max(np.abs(a)), sweep


def test_the_point_weights_are_the_schedules_blend(vehicle):
    """Sum_j w_j D_j equals lpv.controllers.schedule.scheduled_gain of the packed D_j at every sweep, bands
    included, and the weights sum to 1."""
    rng = np.random.default_rng(1)
    gains = [rng.standard_normal((3, 9)) for _ in range(4)]
    with warnings.catch_warnings():      # random gains: their loop's stability is not the point here
        warnings.simplefilter("ignore", UnstableLoopWarning)
        adapter = LtiGains(vehicle, gains=gains, boundaries_deg=(10.0, 15.0, 20.0), overlap_deg=1.0, sign=1)
    table = adapter.pack()
    for sweep in np.linspace(3.0, 27.0, 97):
        w = point_weights(sweep * DEG, table)
        assert w.sum() == pytest.approx(1.0, abs=1e-15) and np.all(w >= 0.0)
        np.testing.assert_allclose(sum(wj * g for wj, g in zip(w, gains)), scheduled_gain(sweep * DEG, table),
                                   rtol=0, atol=1e-13)
    assert np.count_nonzero(point_weights(14.5 * DEG, table)) == 2
    assert midpoints((5.0, 10.0, 20.0)) == (7.5, 15.0)


def test_tables_and_statespace_objects_give_the_same_controller(lqg):
    tables = [{"A": s.A, "B": s.B, "C": s.C, "D": s.D} for s in lqg.params.systems]
    params = {k: v for k, v in lqg.params.model_dump().items() if k != "systems"}
    again = make_controller("lti_systems", lqg.nominal, systems=tables, **params)
    assert np.array_equal(again.pack(), lqg.pack())
    assert again.state_names == lqg.state_names and len(lqg.state_names) == 3 + 4 * 6


def test_bad_adapters_are_refused_with_the_field_and_the_reason(controllers, vehicle):
    lqr = controllers["lqr"]
    good = lqg_system(lqr.design.regions[0].point, lqr.design.regions[0].K)
    cases = [
        ("lti_systems", {"systems": [control.ss(np.eye(2), np.zeros((2, 9)), np.zeros((3, 2)), np.zeros((3, 9)))]},
         "lti_systems.systems.0.A", "must be stable"),
        ("lti_systems", {"systems": [control.c2d(good, 0.002)]}, "lti_systems.systems.0.A", "continuous-time"),
        ("lti_systems", {"systems": [{"A": good.A, "B": good.B[:, :6], "C": good.C, "D": good.D}]},
         "lti_systems.systems.0.B", "n x 9"),
        ("lti_gains", {"gains": [np.zeros((3, 9))] * 2}, "lti_gains.boundaries_deg", "needs 1 boundaries"),
        ("lti_gains", {"gains": [np.zeros((3, 9))] * 3, "boundaries_deg": (15.0, 10.0)}, "lti_gains.boundaries_deg",
         "increasing"),
        ("lti_gains", {"gains": [np.zeros((3, 9))], "trim_sweep_deg": (5.0, 25.0)}, "lti_gains.trim_u_Nm",
         "one row per trim sweep"),
        ("lti_gains", {"gains": [np.zeros((3, 9))] * 3, "boundaries_deg": (10.0, 15.0), "overlap_deg": 3.0},
         "lti_gains.overlap_deg", "half"),
        ("lti_gains", {"gains": [[["a"] * 9] * 3]}, "lti_gains.gains.0", "matrix of numbers"),
        ("lti_gains", {}, "lti_gains.gains", "required"),
    ]
    for name, params, field, text in cases:
        with pytest.raises(ConfigError) as info:
            make_controller(name, vehicle, **params)
        assert info.value.field == field and text in str(info.value), (field, str(info.value))
