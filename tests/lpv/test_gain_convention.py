"""The adapters read gains in python-control's convention, u = -K x, and warn before flying a gain
whose frozen loop is unstable.

Known answer: a gain from ``control.lqr`` on the vehicle's design model, passed in as it is
returned, flies the closed loop that python-control's own ``feedback`` closes (the same poles,
with the actuators in), and on the design model the poles ``control.lqr`` returned.
"""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from hmv import make_controller
from lpv.analysis.frozen_stability import UnstableLoopWarning, grid_sweeps_deg
from lpv.linearize import design_point
from lpv.analysis.loops import loops
from lpv.synthesis.lqr import LqrSpec
from lpv.analysis.margins import loop_matrices
from lpv.controllers.schedule import scheduled_gain
from nonlinear.vehicle import DEG
from safeio.errors import ConfigError
from tests.lpv.lti_examples import lqg_system, schedule_of

SWEEP_DEG = 15.0
ATTITUDE_DEG = (0.0, 10.15, 0.0)


def _matched_gap(ours, theirs) -> float:
    """Largest distance between two pole sets paired one to one (the pairing that minimises it)
    relative to the largest pole magnitude."""
    ours, theirs = np.asarray(ours), np.asarray(theirs)
    assert ours.shape == theirs.shape
    gap = np.abs(ours[:, None] - theirs[None, :])
    rows, cols = linear_sum_assignment(gap)
    return float(np.max(gap[rows, cols]) / np.max(np.abs(theirs)))


@pytest.fixture(scope="module")
def lqr_point(vehicle):
    """The design model at 15 deg and python-control's LQR gain on it (Bryson weights of lqr)."""
    dp = design_point(vehicle, SWEEP_DEG, attitude_deg=ATTITUDE_DEG)
    Q, R = LqrSpec().weights()
    K, _, poles = control.lqr(dp.A, dp.B, Q, R)
    return dp, np.asarray(K), np.asarray(poles)


def _gains_adapter(vehicle, dp, K, **params):
    return make_controller("lti_gains", vehicle, gains=[K], trim_sweep_deg=(SWEEP_DEG,),
                           trim_u_Nm=[dp.trim.u], attitude_deg=ATTITUDE_DEG, **params)


def test_a_control_lqr_gain_passed_as_returned_gives_python_controls_closed_loop(vehicle, lqr_point):
    dp, K, lqr_poles = lqr_point
    with warnings.catch_warnings():
        warnings.simplefilter("error", UnstableLoopWarning)
        adapter = _gains_adapter(vehicle, dp, K)
    flown = scheduled_gain(SWEEP_DEG * DEG, adapter.pack())
    np.testing.assert_array_equal(flown, -K)                        # du = -K v
    # control.lqr returns its poles in single precision (complex64): agreement to ~1e-7
    assert _matched_gap(np.linalg.eigvals(dp.A + dp.B @ flown), lqr_poles) < 1e-6
    lp = loops(adapter, SWEEP_DEG)
    assert lp.stable
    A, B, C, _ = loop_matrices(vehicle, SWEEP_DEG, np.asarray(ATTITUDE_DEG))
    theirs = control.feedback(control.ss(A, B, C, 0), K).poles()    # u = r - K v
    assert np.max(theirs.real) < 0.0
    assert _matched_gap(lp.S_command.poles(), theirs) < 1e-9
    # the loop python-control would form, K P, is lpv.analysis.loops' L
    w = np.logspace(-1, 3, 40)
    ours_L = lp.L(1j * w)
    theirs_L = np.einsum("ij,jkw->ikw", K, control.ss(A, B, C, 0)(1j * w))
    assert np.max(np.abs(ours_L - theirs_L)) <= 1e-9 * np.max(np.abs(theirs_L))


def test_the_opposite_sign_warns_in_one_line_naming_the_convention(vehicle, lqr_point):
    dp, K, _ = lqr_point
    with pytest.warns(UnstableLoopWarning) as record:
        adapter = _gains_adapter(vehicle, dp, -K)
    message = str(record[0].message)
    assert "\n" not in message and "15 deg" in message and "sign = -1" in message, message
    assert "sign = +1 reads them the other way" in message
    assert not loops(adapter, SWEEP_DEG).stable       # the warning told the truth


@pytest.mark.parametrize("gain_sign, sign, warns", [
    (1, -1, False),     # python-control's K, default reading
    (-1, 1, False),     # the workbench's K = -K_pc, read with sign = +1
    (-1, -1, True),     # the workbench's K read as python-control's: flipped
    (1, 1, True),       # python-control's K read as the workbench's: flipped
])
def test_sign_decides_the_flown_gain_and_the_warning(vehicle, lqr_point, gain_sign, sign, warns):
    dp, K, _ = lqr_point
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        adapter = _gains_adapter(vehicle, dp, gain_sign * K, sign=sign)
    caught = [r for r in record if issubclass(r.category, UnstableLoopWarning)]
    assert bool(caught) == warns
    np.testing.assert_array_equal(scheduled_gain(SWEEP_DEG * DEG, adapter.pack()), sign * gain_sign * K)


def test_a_python_control_lqg_flies_as_given_and_flipped_it_warns(controllers):
    """The observer-based LQG of lti_examples (python-control's negative feedback) builds without
    a warning at the default sign; read with sign = +1, its loop is unstable and it warns."""
    lqr = controllers["lqr"]
    systems = [lqg_system(r.point, r.K) for r in lqr.design.regions]
    with warnings.catch_warnings():
        warnings.simplefilter("error", UnstableLoopWarning)
        lqg = make_controller("lti_systems", lqr.nominal, systems=systems, **schedule_of(lqr))
    assert all(loops(lqg, s).stable for s in (7.5, 15.0, 22.5))
    with pytest.warns(UnstableLoopWarning, match="lti_systems: .* sign = \\+1, du = \\+K v"):
        make_controller("lti_systems", lqr.nominal, systems=systems, sign=1, **schedule_of(lqr))


def test_the_grid_visits_the_trim_sweeps_the_boundaries_and_the_middles():
    assert grid_sweeps_deg((5.0, 25.0), (10.0, 20.0)) == (5.0, 7.5, 10.0, 15.0, 20.0, 22.5, 25.0)
    assert grid_sweeps_deg((15.0,), ()) == (15.0,)
    assert grid_sweeps_deg((10.0, 15.0), (15.0,)) == (10.0, 12.5, 15.0)


@pytest.mark.parametrize("sign", [0, 2, -2, 0.5])
def test_a_sign_other_than_plus_or_minus_one_is_refused(vehicle, sign):
    with pytest.raises(ConfigError) as info:
        make_controller("lti_gains", vehicle, gains=[np.zeros((3, 9))], sign=sign)
    assert info.value.field == "lti_gains.sign" and "\n" not in str(info.value), str(info.value)


def test_the_command_line_prints_the_warning_in_one_line_before_the_loop(capsys, tmp_path, vehicle,
                                                                         lqr_point):
    """lpv loop with a flipped gain in a configuration file: one 'warning: ...' line on stderr,
    then the loop reported unstable (status 1); the gain as control.lqr returns it: no warning."""
    from workbench.cli import main

    dp, K, _ = lqr_point
    rows = lambda m: "[" + ", ".join("[" + ", ".join(repr(float(v)) for v in row) + "]" for row in m) + "]"
    for gain, warned, status in ((-K, True, 1), (K, False, 0)):
        config = tmp_path / "gains.toml"
        config.write_text("[controllers.lti_gains]\n"
                          f"gains = [{rows(gain)}]\n"
                          f"trim_sweep_deg = [{SWEEP_DEG!r}]\n"
                          f"trim_u_Nm = {rows([dp.trim.u])}\n")
        assert main(["lpv", "loop", "--controller", "lti_gains", "--config", str(config),
                     "--sweep-deg", str(SWEEP_DEG)]) == status
        out, err = capsys.readouterr()
        lines = [line for line in err.splitlines() if line.startswith("warning: lti_gains:")]
        assert len(lines) == int(warned), err
        if warned:
            assert "unstable at 1 of 1 grid sweeps (15 deg" in lines[0] and "sign = +1" in lines[0]
            assert "UNSTABLE" in out
