"""PT-ADP's two compiled paths: the printed law's and the variants'.

The printed law (``switching`` sign or the fixed boundary layer, no prediction, no low-pass, 33
states) runs :func:`nonlinear.controllers.ptadp._printed_terms`, which carries none of the
variants' branches; every other instance runs ``_variant_terms``. The variant path at a
printed-law instance is the one law with every variant setting off, so the two must agree to the
last bit there, and the dispatch must send each instance to its path.
"""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from nonlinear import layout as L
from nonlinear.controllers import ptadp
from nonlinear.controllers.ptadp import PTADP
from nonlinear.plant import gravity_moment_terms
from nonlinear.reference import measure
from nonlinear.scenario import build_scenario

SCENARIO = build_scenario("paper")
VEHICLE = SCENARIO.vehicle
PN = VEHICLE.pack()

#: every instance that runs the variants' path, with the settings that make it one
VARIANTS = (
    {"switching": "boundary_layer_sampled"},
    {"switching": "implicit"},
    {"switching": "super_twisting"},
    {"delay_compensation_s": 0.004},
    {"moment_lowpass_hz": 20.0},
)


def _measurement(rng, t, scale=1.0):
    """A measurement at a random plant state near the command (errors up to 5 deg and rates up
    to 10 deg/s, times ``scale``)."""
    r = SCENARIO.reference.pack()
    x, y = np.zeros(L.NX), np.empty(L.NY)
    measure(t, x, r, y)
    x[L.OM:L.OM + 3] = y[L.Y_OMC:L.Y_OMC + 3] + scale * np.radians(rng.uniform(-5, 5, 3))
    x[L.W:L.W + 3] = scale * np.radians(rng.uniform(-10, 10, 3))
    x[L.D1] = y[L.Y_D1C]
    x[L.D1D] = np.radians(rng.uniform(-3, 3))
    measure(t, x, r, y)
    return y


def _states(rng, controller):
    """The controller's initial states with lambda and the weights moved (the ADP then acts)."""
    xc = controller.initial_state()
    xc[:3] = rng.uniform(0.0, 0.5, 3)
    xc[3:33] += rng.normal(0.0, 0.5, 30)
    return xc


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), switching=st.sampled_from(["sign", "boundary_layer"]),
       adp=st.booleans(), scaling=st.sampled_from(["none", "degrees", "normalized"]))
def test_the_printed_law_is_the_variant_path_with_every_setting_off_to_the_last_bit(
        seed, switching, adp, scaling):
    rng = np.random.default_rng(seed)
    controller = PTADP(VEHICLE, switching=switching, adp=adp, adp_scaling=scaling,
                       boundary_width=0.02)
    pc, xc = controller.pack(), _states(rng, controller)
    y = _measurement(rng, rng.uniform(0.0, 20.0))
    _, _, _, extended = ptadp._read_all(y, xc, PN)
    assert ptadp._on_printed_path(pc, extended)
    u, sig, rates = ptadp._evaluate(y, xc, pc, PN)
    u_v, sig_v, rates_v = ptadp._evaluate_variant(y, xc, pc, PN)
    assert u == u_v and sig == sig_v
    assert rates == rates_v[:3] and rates_v[3:] == ((0.0,) * 3, (0.0,) * 3)
    out = np.zeros(controller.n_signals)
    np.testing.assert_array_equal(controller.output(0.0, y, xc, pc, PN, out), u)
    np.testing.assert_array_equal(out, sig)
    dxc = controller.derivative(0.0, y, xc, np.zeros(3), pc, PN)
    np.testing.assert_array_equal(dxc, np.concatenate(rates))


def test_every_variant_runs_the_variant_path():
    """Each variant's output and derivative are those of ``_evaluate_variant``, and differ from
    the printed law's at the same measurement (its setting acts: near the sliding set, where the
    boundary layer and the implicit law are not yet the sign)."""
    rng = np.random.default_rng(3)
    y = _measurement(rng, 2.0, scale=1e-5)
    for params in VARIANTS:
        controller = PTADP(VEHICLE, **params)
        pc, xc = controller.pack(), _states(rng, controller)
        xc[33:] = rng.normal(0.0, 1.0, xc.size - 33)   # z and M_f, where the variant has them
        _, _, _, extended = ptadp._read_all(y, xc, PN)
        assert not ptadp._on_printed_path(pc, extended), params
        u, sig, rates = ptadp._evaluate_variant(y, xc, pc, PN)
        out = np.zeros(controller.n_signals)
        np.testing.assert_array_equal(controller.output(0.0, y, xc, pc, PN, out), u)
        np.testing.assert_array_equal(out, sig)
        dxc = controller.derivative(0.0, y, xc, np.zeros(3), pc, PN)
        np.testing.assert_array_equal(dxc, np.concatenate(rates)[:xc.size])
        printed_u = ptadp._evaluate(y, xc[:33], pc, PN)[0]
        assert u != printed_u, params


@settings(max_examples=60, deadline=None)
@given(roll=st.floats(-1.5, 1.5), pitch=st.floats(-1.5, 1.5), sweep=st.floats(0.0, 1.05))
def test_the_predicted_attitudes_gravity_moment_is_the_plants_to_the_last_bit(roll, pitch, sweep):
    """The variant path computes M_SG at a predicted attitude from the mass moments read with the
    arrays (:func:`ptadp._gravity`); it is :func:`nonlinear.plant.gravity_moment_terms`."""
    y = np.zeros(L.NY)
    y[L.Y_D1] = sweep
    controller = PTADP(VEHICLE)
    mass = ptadp._read_all(y, controller.initial_state(), PN)[2]
    assert ptadp._gravity(roll, pitch, mass) == gravity_moment_terms(roll, pitch, sweep, PN)
