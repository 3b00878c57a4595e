"""Tests of the scheduled controllers lpv_ref9 and lqr in the nonlinear simulator.

* The compiled output is the documented law u = u_trim(sigma) + K(sigma) [e1; e2; xi]
  (recomputed in NumPy from the design's gains and trims), and the controller
  state integrates e1.
* The LQR gains are python-control's (A + B K has the returned poles).
* Paper scenario: both controllers stabilise it and the attitude errors settle
  into the band that the linear closed loop predicts for the external
  disturbance: in steady state |e1_i| <= sum_k |T_(e1_i, d_k)(j w_k)| A_k.
  On the nominal plant at frozen sweep the simulated peak must meet that bound
  to 5 %; in the paper scenario (20 % C_m_alpha, -10 % effectiveness, +5 % J
  mismatch, sweep 10 -> 20 deg) within 50 %.
"""

from __future__ import annotations

import numpy as np
import pytest

from lpv.linearize import CONSTANT_DISTURBANCE, design_point, jacobians, linearised_model, trim
from lpv.controllers.schedule import scheduled_gain
from nonlinear import layout as L
from hmv.registry import make_controller, parameter_table
from lpv.synthesis.lqr import LqrSpec
from lpv.synthesis.regional import RegionalSpec
from lpv.specs import LmiSpec
from safeio.description import field_table
from nonlinear.plant import R_matrix
from nonlinear.scenario import paper
from nonlinear.simulator import simulate
from nonlinear.vehicle import DEG, Mismatch
from safeio.errors import ConfigError


def _documented_gain(controller, sigma_deg):
    """K(sigma) from the region gains: the region's own, blended linearly in the bands (lpv.controllers.schedule)."""
    lay = controller.spec if controller.name == "lpv_ref9" else controller.spec.layout
    K, ov = controller.design.gains, lay.overlap_deg
    for k, b in enumerate(lay.boundaries_deg):
        if abs(sigma_deg - b) < ov:
            w = (b + ov - sigma_deg) / (2 * ov)
            return w * K[k] + (1 - w) * K[k + 1]
    return K[int(np.searchsorted(lay.boundaries_deg, sigma_deg, side="right"))]


@pytest.mark.parametrize("name", ["lpv_ref9", "lqr"])
def test_output_is_the_documented_law(controllers, name):
    c = controllers[name]
    rng = np.random.default_rng(3)
    for sigma_deg in (7.0, 10.4, 19.5):
        y = np.zeros(L.NY)
        y[L.Y_OM:L.Y_OM + 3] = np.array([0.02, 0.18, -0.05]) + rng.normal(size=3) * 0.01
        y[L.Y_W:L.Y_W + 3] = rng.normal(size=3) * 0.05
        y[L.Y_D1] = sigma_deg * DEG
        y[L.Y_OMC:L.Y_OMC + 3] = [0.05, 0.15, -0.07]
        y[L.Y_DOMC:L.Y_DOMC + 3] = rng.normal(size=3) * 0.01
        xc = rng.normal(size=3) * 0.01
        sig = np.zeros(c.n_signals)
        u = c.output(0.0, y, xc, c.pack(), c.nominal.pack(), sig)
        e1 = y[L.Y_OM:L.Y_OM + 3] - y[L.Y_OMC:L.Y_OMC + 3]
        e2 = R_matrix(y[L.Y_OM:L.Y_OM + 3]) @ y[L.Y_W:L.Y_W + 3] - y[L.Y_DOMC:L.Y_DOMC + 3]
        u_trim = np.array([np.interp(sigma_deg, c.design.trim_sigma_deg, c.design.trim_u[:, i]) for i in range(3)])
        K = _documented_gain(c, sigma_deg)
        assert np.allclose(scheduled_gain(sigma_deg * DEG, c.pack()), K, rtol=1e-12, atol=1e-12)
        assert np.allclose(u, u_trim + K @ np.concatenate([e1, e2, xc]), rtol=1e-12, atol=1e-9)
        assert np.allclose(c.derivative(0.0, y, xc, u, c.pack(), c.nominal.pack()), e1)


def test_lqr_gains_are_python_controls(controllers):
    for r in controllers["lqr"].design.regions:
        ev = np.linalg.eigvals(r.point.A + r.point.B @ r.K)
        # python-control returns the poles in single precision (complex64)
        assert np.allclose(np.sort_complex(ev), np.sort_complex(r.poles), rtol=1e-6, atol=1e-6)


def test_construction_rejects_bad_or_unknown_parameters(vehicle):
    with pytest.raises(ConfigError) as err:
        make_controller("lpv_ref9", vehicle, decay=-0.5, verify=False)
    assert err.value.field == "lpv_ref9.decay"
    with pytest.raises(ConfigError, match="gama"):
        make_controller("lpv_ref9", vehicle, gama=3.0)
    with pytest.raises(ConfigError) as err:
        make_controller("lqr", vehicle, e1_max_deg=0.0)
    assert err.value.field == "lqr.e1_max_deg"
    with pytest.raises(ConfigError, match="not certified"):
        make_controller("lpv_ref9", vehicle, gamma=0.9, n_regions=1, sweep_range_deg=(10, 15),
                        points_per_region=2)


def test_the_design_models_disturbance_is_a_constant_moment_input(vehicle):
    """With ideal surfaces the commanded moment u is realised exactly, so a constant disturbance
    moment d enters the rigid body as u does: the columns of B_u and B_d are equal (to the
    central-difference error, ~1e-9 relative), the known answer the described model must give.
    The packed model (lpv.analysis.margins packs once) gets the same values at their packed offsets."""
    model = linearised_model(vehicle, actuators=False)
    assert model.d_freq == (0.0, 0.0, 0.0) and model.K_us == 0.0 and model.disturbance and not model.actuators
    assert {k: getattr(model, k) for k in CONSTANT_DISTURBANCE} == CONSTANT_DISTURBANCE
    tr = trim(vehicle, 15.0)
    A, Bv = jacobians(vehicle, tr)
    np.testing.assert_allclose(Bv[:, 3:], Bv[:, :3], rtol=1e-7, atol=1e-9 * np.abs(Bv).max())
    assert np.abs(Bv[3:, :3]).min() < np.abs(Bv[3:, :3]).max()  # a real matrix, not 0 == 0
    # the model is the description: its packed array is refused, naming the argument
    with pytest.raises(ConfigError, match="nominal.*VehicleModel"):
        jacobians(vehicle.pack(), tr)


def test_parameters_are_declared_by_the_specs_they_build(vehicle):
    """A parameter passed on to a spec has that spec's declaration (default, bounds, unit, text),
    so a value outside it is refused before any design, naming the controller's parameter."""
    specs = {"lpv_ref9": {**{r.name: r for r in field_table(LmiSpec)}, **{r.name: r for r in field_table(RegionalSpec)}},
             "lqr": {**{r.name: r for r in field_table(LqrSpec)}, **{r.name: r for r in field_table(RegionalSpec)}}}
    for name in ("lpv_ref9", "lqr"):
        shared = {k: row for k, row in parameter_table(name).items() if k in specs[name]}
        assert len(shared) >= 9
        for key, row in shared.items():
            assert row == specs[name][key], (name, key)
    for params, field, rule in (({"decay": 2e4}, "lpv_ref9.decay", "must be in [0, 10000]"),
                                ({"strict": "false"}, "lpv_ref9.strict", "true or false"),
                                ({"n_regions": 2.5}, "lpv_ref9.n_regions", "integer"),
                                ({"W_e": [1.0, 0.0, 1.0]}, "lpv_ref9.W_e", "every entry must be in (0, 1e+07]"),
                                ({"u_max": True}, "lqr.u_max", "not a bool")):
        with pytest.raises(ConfigError) as err:
            make_controller(field.split(".")[0], vehicle, verify=False, cache=False, **params)
        assert err.value.field.startswith(field) and rule in str(err.value), str(err.value)


@pytest.mark.parametrize("name", ["lpv_ref9", "lqr"])
def test_sweeps_outside_the_design_range_are_rejected_before_the_run(controllers, name):
    sc = paper().replace(reference={"sweep_end_deg": 30.0})
    with pytest.raises(ConfigError) as err:
        simulate(sc, controllers[name])
    assert err.value.field == "scenario.reference.sweep_end_deg" and "[5, 25]" in str(err.value)
    with pytest.raises(ConfigError, match="initial_sweep_deg"):
        simulate(paper().replace(initial_sweep_deg=2.0), controllers[name])


def _predicted_band(controller, vehicle, sigma_deg):
    """sum_k |T_(e1, d_k)(j w_k)| A_k per channel [deg] (design model, steady state)."""
    dp = design_point(vehicle, sigma_deg)
    Acl = dp.A + dp.B @ scheduled_gain(sigma_deg * DEG, controller.pack())
    band = np.zeros(3)
    for k in range(3):
        w, a = vehicle.d_freq[k], vehicle.d_amplitude[k]
        band += np.abs(np.linalg.solve(1j * w * np.eye(9) - Acl, dp.Bw[:, k])[:3]) * a
    return band / DEG


def _late_peak(result, t0):
    e = np.column_stack([result[f"e_{c}"] for c in ("gamma", "phi", "psi")]) / DEG
    return np.abs(e[result.t >= t0]).max(axis=0)


@pytest.mark.parametrize("name", ["lpv_ref9", "lqr"])
def test_paper_scenario_converges_into_the_predicted_band(controllers, name):
    c = controllers[name]
    sc = paper()
    band = _predicted_band(c, sc.vehicle, 20.0)
    frozen = sc.replace(mismatch=Mismatch(), initial_sweep_deg=20.0,
                        reference={"sweep_start_deg": 20.0, "sweep_end_deg": 20.0})
    peak = _late_peak(simulate(frozen, c), 12.0)
    assert np.all(peak <= 1.05 * band) and np.all(peak >= 0.8 * band)
    res = simulate(sc, c)
    peak = _late_peak(res, 12.0)
    initial = np.abs([res[f"e_{ch}"][0] for ch in ("gamma", "phi", "psi")]) / DEG
    # the late error is the designed forced response (the predicted band), well below the initial error
    assert np.all(peak <= 1.5 * band)
    assert np.max(peak) < 0.5 * np.max(initial)
    assert np.all(np.isfinite(res["xc.xi_phi"])) and np.max(np.abs(res["sig.u_fb_y"])) < 250.0


def test_lqr_design_to_pandas_is_its_regions(controllers):
    design = controllers["lqr"].design
    frame = design.to_pandas()
    assert list(frame["region"]) == [r.index + 1 for r in design.regions] == [1, 2, 3, 4]
    assert (frame["decay"] > 0).all()   # every region's design model is stabilised
    assert frame["gain_norm"].tolist() == pytest.approx([np.linalg.norm(r.K, 2) for r in design.regions])
