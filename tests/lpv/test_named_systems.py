"""The python-control systems of plant_ss and loops answer to the aliases of their signal names:
theta and pitch for the paper's phi, roll/pitch/yaw for the letters and body axes; phi is never
roll, and an unknown name lists the aliases."""

from __future__ import annotations

import numpy as np
import pytest

from lpv.linearize import plant_ss
from lpv.analysis.loops import loops
from safeio.errors import ConfigError


@pytest.fixture(scope="module")
def plant(vehicle):
    return plant_ss(vehicle, 15.0)


@pytest.mark.parametrize("asked, named", [
    (("theta", "u_y"), ("phi", "u_y")),
    (("pitch", "u_pitch"), ("phi", "u_y")),
    (("roll", "u_roll"), ("gamma", "u_x")),
    (("yaw", "d_yaw"), ("psi", "d_z")),
    ((["roll", "theta"], "u_y"), (["gamma", "phi"], "u_y")),
    (("q", "u_pitch"), ("q", "u_y")),
])
def test_plant_signals_answer_to_their_aliases(plant, asked, named):
    ours, theirs = plant[asked], plant[named]
    assert ours.output_labels == theirs.output_labels and ours.input_labels == theirs.input_labels
    for m in ("A", "B", "C", "D"):
        np.testing.assert_array_equal(getattr(ours, m), getattr(theirs, m))


def test_phi_is_pitch_the_row_of_the_pitch_angle(plant):
    """phi indexes the pitch attitude (state 1 of [gamma, phi, psi]), never roll."""
    np.testing.assert_array_equal(plant["phi", "u_y"].C, np.eye(6)[[1]])
    np.testing.assert_array_equal(plant["theta", "u_y"].C, np.eye(6)[[1]])
    np.testing.assert_array_equal(plant["roll", "u_y"].C, np.eye(6)[[0]])


@pytest.mark.parametrize("key", [("thta", "u_y"), ("phi", "u_theta_x"), ("bank", "u_x")])
def test_an_unknown_name_is_one_line_listing_the_aliases(plant, key):
    with pytest.raises(ConfigError) as info:
        plant[key]
    message = str(info.value)
    assert "\n" not in message and "theta for pitch" in message and "never roll" in message, message


def test_the_loops_systems_answer_to_aliases(controllers):
    lp = loops(controllers["lqr"], 15.0)
    for asked, named, system in ((("theta", "theta_c"), ("phi", "phi_c"), lp.command_response),
                                 (("minus_du_pitch", "u_in_pitch"), ("minus_du_y", "u_in_y"), lp.L),
                                 (("e1_theta", "d_pitch"), ("e1_phi", "d_y"), lp.disturbance_to_error)):
        w = np.logspace(-1, 2, 7)
        np.testing.assert_array_equal(system[asked](1j * w), system[named](1j * w))
