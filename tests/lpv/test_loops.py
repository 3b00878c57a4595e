"""lpv.analysis.loops: L, S, T and the closed-loop maps at a frozen sweep against the project's own
closed-loop matrices (lpv.analysis.margins, lpv.analysis.verify) and the margin study."""

from __future__ import annotations

import control
import numpy as np
import pytest

from hmv import make_controller
from lpv.linearize import design_point
from lpv.analysis.loops import loops
from lpv.analysis.margins import _command_response, _loop_response, linear_margins, loop_matrices
from lpv.controllers.schedule import scheduled_gain
from lpv.analysis.verify import closed_loop_with_actuators
from nonlinear.vehicle import DEG
from safeio.errors import ConfigError
from tests.lpv.lti_examples import lqr_gains

OMEGA = np.logspace(-2, 3, 120)   # [rad/s]
#: 12.5 and 22 deg inside a region, 15 deg the middle of a band (a 1:1 blend), 15.5 deg a 1:3 blend
SWEEPS_DEG = (12.5, 15.0, 15.5, 22.0)


def response(sys, omega=OMEGA) -> np.ndarray:
    """Frequency response, shape (outputs, inputs, frequencies)."""
    return np.asarray(sys(1j * omega)).reshape(sys.noutputs, sys.ninputs, -1)


def relative_gap(a, b) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def test_the_comparison_finds_a_known_difference():
    """The gap measure is trusted on a case with a known answer: two first-order lags whose
    gains differ by 1e-6 differ by 1e-6 relative, and a system against itself by 0."""
    a, b = control.ss(-2.0, 1.0, 1.0, 0.0), control.ss(-2.0, 1.0, 1.0 + 1e-6, 0.0)
    assert relative_gap(response(b), response(a)) == pytest.approx(1e-6, rel=1e-6)
    assert relative_gap(response(a), response(a)) == 0.0


@pytest.mark.parametrize("name", ["lqr", "lpv_ref9"])
def test_loops_match_the_projects_closed_loop_matrices(name, controllers):
    controller = controllers[name]
    att = np.asarray(controller.params.attitude_deg)
    for sweep in SWEEPS_DEG:
        lp = loops(controller, sweep)
        A, B, C, Bd = loop_matrices(controller.nominal, sweep, att)
        K = scheduled_gain(sweep * DEG, controller.pack())
        A_cl = closed_loop_with_actuators(controller.nominal, design_point(controller.nominal, sweep,
                                                                          attitude_deg=att), K)
        T_verify = control.ss(A_cl, B, -K @ C, 0)
        gaps = {"T vs verify": relative_gap(response(lp.T_command), response(T_verify)),
                "T vs margins": relative_gap(response(lp.T_command), response(_loop_response(A, B, C, B, K))),
                "d->-u vs margins": relative_gap(response(lp.disturbance_to_command),
                                                 response(_loop_response(A, B, C, Bd, K))),
                "d->e vs verify": relative_gap(response(lp.disturbance_to_error),
                                               response(control.ss(A_cl, Bd, C[:6], 0))),
                "command vs margins": relative_gap(response(lp.command_response),
                                                   response(_command_response(A, B, C, K)))}
        assert max(gaps.values()) <= 1e-8, (sweep, gaps)
        eye = np.eye(3)[:, :, None]
        assert np.max(np.abs(response(lp.S_command) + response(lp.T_command) - eye)) <= 1e-8
        # S = (I + L)^-1 frequency by frequency, from 0.1 rad/s: below it |L| > 1e4 (integral action
        # on a double integrator) and the evaluation of L itself loses more than 1e-8
        S, L = response(lp.S_command, OMEGA[OMEGA >= 0.1]), response(lp.L, OMEGA[OMEGA >= 0.1])
        inverse = np.linalg.inv(np.moveaxis(eye + L, -1, 0))
        gap = np.linalg.norm(np.moveaxis(S, -1, 0) - inverse, axis=(1, 2)) / np.linalg.norm(inverse, axis=(1, 2))
        assert np.max(gap) <= 1e-8
        assert lp.stable and lp.L.ninputs == 3 and lp.L.input_labels == ["u_in_x", "u_in_y", "u_in_z"]


@pytest.mark.parametrize("name", ["lqr", "lpv_ref9"])
def test_margins_and_crossovers_are_the_margin_studys(name, controllers):
    controller = controllers[name]
    study = linear_margins(controller.nominal, controller.pack(), SWEEPS_DEG,
                           attitude_deg=controller.params.attitude_deg)
    for sweep, point in zip(SWEEPS_DEG, study.points):
        lp = loops(controller, sweep)
        assert lp.crossover_rad_s == pytest.approx([c.crossover_rad_s for c in point.channels], rel=1e-6)
        for ours, theirs in zip(lp.margins, point.channels):
            for field, value in theirs.__dict__.items():
                if isinstance(value, float):
                    assert getattr(ours, field) == pytest.approx(value, rel=1e-6), (sweep, field)
                else:
                    assert getattr(ours, field) == value, (sweep, field)
        assert lp.disk_margin == pytest.approx(point.disk_margin, rel=1e-6)


def test_the_static_adapter_has_the_loops_of_the_controller_it_copies(controllers):
    lqr = controllers["lqr"]
    adapter = lqr_gains(lqr)
    for sweep in SWEEPS_DEG:
        a, b = loops(adapter, sweep), loops(lqr, sweep)
        assert relative_gap(response(a.L), response(b.L)) == 0.0 and a.margins == b.margins


def test_the_json_form_holds_the_matrices_and_the_margins(controllers):
    data = loops(controllers["lqr"], 12.5).as_dict()
    for key in ("L", "S_command", "T_command"):
        assert np.array(data[key]["A"]).shape == (15, 15) and np.array(data[key]["D"]).shape == (3, 3)
    assert set(data["crossover_rad_s"]) == {"roll", "pitch", "yaw"} and len(data["margins"]) == 3


def test_controllers_without_a_linear_schedule_and_bad_sweeps_are_refused(vehicle, controllers):
    with pytest.raises(ConfigError, match="linear at a frozen sweep"):
        loops(make_controller("pd", vehicle), 15.0)
    for bad in ("15", float("nan"), True):
        with pytest.raises(ConfigError) as info:
            loops(controllers["lqr"], bad)
        assert info.value.field == "sweep_deg"
    with pytest.raises(ConfigError, match="model's range"):
        loops(controllers["lqr"], 90.0)


def test_command_and_moment_input_sensitivities_are_two_maps(controllers):
    """The command-input S_command (loop broken at the moment command, before the actuators) and
    the moment-input S_i of lpv.analysis.margins (broken at the rigid body's moment input, after them) are
    different maps: on LQR at 15 deg their pitch gains differ by 1.2 % at the moment-input omega_B
    (7.05 rad/s) and by 7.2 % at 3 rad/s. Known answer for each: S_command + T_command = I, and
    S_i + T_i = 1. ``S`` and ``T`` are the command-input ones under their earlier names."""
    from analysis.line_fit import first_upward_crossing
    from lpv.analysis.margins import input_sensitivities, moment_input_sensitivities

    lqr = controllers["lqr"]
    lp = loops(lqr, 15.0, attitude_deg=(0.0, 10.15, 0.0))
    w = np.geomspace(0.5, 500.0, 2000)
    S_m, T_m = moment_input_sensitivities(lqr.nominal, lqr.pack(), 15.0, w, attitude_deg=(0.0, 10.15, 0.0))
    np.testing.assert_allclose(S_m + T_m, 1.0, atol=1e-12)
    S_c = response(lp.S_command, w)
    np.testing.assert_allclose(S_c + response(lp.T_command, w), np.broadcast_to(np.eye(3)[:, :, None], S_c.shape),
                               atol=1e-9)
    pitch_c, pitch_m = np.abs(S_c[1, 1]), np.abs(S_m[1])
    w_B = first_upward_crossing(w, pitch_m, [True] * w.size)[0]
    assert w_B == pytest.approx(7.045, rel=1e-3)
    at = [int(np.argmin(np.abs(w - x))) for x in (w_B, 3.0)]
    assert pitch_c[at[0]] / pitch_m[at[0]] - 1.0 == pytest.approx(0.012, abs=0.002)
    assert pitch_c[at[1]] / pitch_m[at[1]] - 1.0 == pytest.approx(0.072, abs=0.003)
    assert lp.S is lp.S_command and lp.T is lp.T_command and input_sensitivities is moment_input_sensitivities
