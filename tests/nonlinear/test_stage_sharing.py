"""The sample's shared evaluation: ``output_and_derivative`` gives exactly what ``output`` and
``derivative`` give separately (the loop uses it for the sample's command and its stage-1 derivative)."""

import numpy as np
import pytest

from hmv.registry import make_controller
from nonlinear import layout as L
from nonlinear.compiled_params import compiled_form
from nonlinear.reference import measure
from nonlinear.scenario import build_scenario
from nonlinear.simulator import compiled_loop, simulate

SCENARIO = build_scenario("paper", duration_s=1.0)


@pytest.mark.parametrize(
    "name, options",
    [
        ("ptadp", {}),
        ("ptadp", {"adp": False}),
        ("ptadp", {"adp_scaling": "normalized", "switching": "boundary_layer"}),
        ("lqr", {}),
        ("lpv_ref9", {}),
        ("pdlf", {}),
        ("esoft", {}),
    ],
)
def test_a_shared_evaluation_is_bit_identical_to_output_then_derivative(name, options):
    controller = make_controller(name, SCENARIO.vehicle, **options)
    run = simulate(SCENARIO, controller)
    cls = type(controller)
    pc, pn, r = compiled_form(controller.pack()), SCENARIO.vehicle.pack(), SCENARIO.reference.pack()
    states = run.vector(*L.STATE_NAMES)
    weights = run.vector(*(f"xc.{n}" for n in controller.state_names))
    y = np.empty(L.NY)
    for k in range(0, len(run.t), 97):   # transient and steady samples, the weights moving
        measure(run.t[k], states[k], r, y)
        xc = weights[k].copy()
        sig_a, sig_b = np.zeros(controller.n_signals), np.zeros(controller.n_signals)
        u = cls.output(run.t[k], y, xc, pc, pn, sig_a)
        dxc = cls.derivative(run.t[k], y, xc, u, pc, pn)
        u_both, dxc_both = cls.output_and_derivative(run.t[k], y, xc, pc, pn, sig_b)
        np.testing.assert_array_equal(u_both, u)
        np.testing.assert_array_equal(dxc_both, dxc)
        np.testing.assert_array_equal(sig_b, sig_a)
    assert np.abs(weights[-1] - weights[0]).max() > 0.0 or options.get("adp") is False


def test_a_controller_without_its_own_shared_evaluation_gets_the_default():
    controller = make_controller("lpv_of", SCENARIO.vehicle)  # the adapters have none
    cls = type(controller)
    assert not hasattr(cls, "output_and_derivative")
    both = compiled_loop(cls).py_func.__globals__["ctrl_output_and_derivative"]
    run = simulate(SCENARIO, controller)
    pc, pn, r = compiled_form(controller.pack()), SCENARIO.vehicle.pack(), SCENARIO.reference.pack()
    states, y = run.vector(*L.STATE_NAMES), np.empty(L.NY)
    weights = run.vector(*(f"xc.{n}" for n in controller.state_names))
    for k in range(0, len(run.t), 97):
        measure(run.t[k], states[k], r, y)
        xc = weights[k].copy()
        u, dxc = both(run.t[k], y, xc, pc, pn, np.zeros(controller.n_signals))
        np.testing.assert_array_equal(u, run.vector("u_x", "u_y", "u_z")[k])    # the logged command
        np.testing.assert_array_equal(dxc, cls.derivative(run.t[k], y, xc, u, pc, pn))
