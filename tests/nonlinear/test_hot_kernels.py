"""The simulator's per-stage kernels written on scalars give what their equations say."""

import math

import numpy as np
import pytest

from nonlinear import layout as L
from nonlinear.reference import Reference, measure, sweep_command
from nonlinear.scenario import build_scenario

DEG = math.pi / 180.0


def _expected_measurement(t, x, ref):
    """The measurement from the Reference's fields, written out in Python floats."""
    y = np.empty(L.NY)
    y[:L.Y_OMC] = x[:L.Y_OMC]
    for i in range(3):
        a, w, ph = ref.amplitude_deg[i] * DEG, ref.frequency_rad_s[i], ref.phase_rad[i]
        y[L.Y_OMC + i] = ref.attitude_deg[i] * DEG + a * math.sin(w * t + ph)
        y[L.Y_DOMC + i] = a * w * math.cos(w * t + ph)
        y[L.Y_DDOMC + i] = -a * w * w * math.sin(w * t + ph)
    d0, d1 = ref.sweep_start_deg * DEG, ref.sweep_end_deg * DEG
    s = min(max((t - ref.sweep_t0_s) / ref.sweep_duration_s, 0.0), 1.0)
    y[L.Y_D1C] = d0 + (d1 - d0) * (s - math.sin(2.0 * math.pi * s) / (2.0 * math.pi))
    y[L.Y_D1CD] = (d1 - d0) * (1.0 - math.cos(2.0 * math.pi * s)) / ref.sweep_duration_s
    return y


@pytest.mark.parametrize("t", [0.0, 0.37, 2.5, 6.0, 9.999, 12.0])
def test_measure_fills_every_entry_with_the_commands_and_the_measured_states(t):
    ref = Reference(amplitude_deg=(1.0, 2.0, 0.5), frequency_rad_s=(0.5, 1.5, 3.0), phase_rad=(0.1, -0.4, 1.0),
                    sweep_t0_s=1.0, sweep_duration_s=8.0)
    x = np.random.default_rng(7).normal(size=L.NX)
    y = np.full(L.NY, np.nan)
    measure(t, x, ref.pack(), y)
    np.testing.assert_allclose(y, _expected_measurement(t, x, ref), rtol=1e-14, atol=1e-15)
    assert np.isfinite(y).all()


def test_sweep_rate_is_the_derivative_of_the_sweep_command():
    r = Reference(sweep_t0_s=1.0, sweep_duration_s=8.0).pack()
    h = 1e-6
    for t in (0.5, 1.5, 4.0, 8.7, 9.5):
        numeric = (sweep_command(t + h, r)[0] - sweep_command(t - h, r)[0]) / (2 * h)
        assert sweep_command(t, r)[1] == pytest.approx(numeric, rel=1e-6, abs=1e-9)


def test_measure_on_the_paper_reference_holds_the_commands_constant_before_the_sweep_ends():
    scenario = build_scenario("paper")
    r, x = scenario.reference.pack(), scenario.initial_state()
    y = np.empty(L.NY)
    measure(0.0, x, r, y)
    np.testing.assert_array_equal(y[:L.Y_OMC], x[:L.Y_OMC])
    np.testing.assert_allclose(y[L.Y_OMC:L.Y_OMC + 3], np.radians(scenario.reference.attitude_deg), rtol=1e-15)
    assert y[L.Y_D1C] == pytest.approx(math.radians(scenario.reference.sweep_start_deg))


def test_plant_rhs_terms_are_plant_rhs_and_store_state_writes_every_entry():
    from nonlinear.plant import plant_rhs, plant_rhs_terms, store_state

    scenario = build_scenario("paper")
    p = scenario.plant.pack()
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = scenario.initial_state() + 0.05 * rng.normal(size=L.NX)
        d2c = 0.3 * rng.normal(size=3)      # beyond the 20 deg limit at times: the clip is in play
        terms = plant_rhs_terms(0.4, x, d2c, 0.2, p)
        out = np.full(L.NX, np.nan)
        store_state(out, terms)
        np.testing.assert_array_equal(out, plant_rhs(0.4, x, d2c, 0.2, p))
        assert len(terms) == L.NX and np.isfinite(out).all()
        assert out[L.D1] == x[L.D1D] and out[L.D2] == x[L.D2D]


@pytest.mark.parametrize("on_act", [1.0, 0.0])
def test_metric_output_terms_are_the_moments_and_flags_plant_aux_logs(on_act):
    from nonlinear.plant import plant_aux
    from nonlinear.stream import metric_output_terms, metric_outputs

    scenario = build_scenario("paper")
    p = scenario.plant.pack()
    p[L.P_ON_ACT] = on_act
    rng = np.random.default_rng(11)
    flagged = 0
    for _ in range(40):
        x = scenario.initial_state() + 0.3 * rng.normal(size=L.NX)   # deflections and commands beyond the limit
        d2c = 0.4 * rng.normal(size=3)
        aux = np.empty(L.NAUX)
        plant_aux(0.0, x, d2c, p, aux)
        expected = np.concatenate((aux[L.A_MG:L.A_MG + 3], aux[L.A_SAT:L.A_SAT + 3]))
        np.testing.assert_array_equal(np.array(metric_output_terms(x, d2c, p)), expected)
        out = np.full(6, np.nan)
        metric_outputs(x, d2c, p, out)
        np.testing.assert_array_equal(out, expected)
        flagged += int(expected[3:].sum())
    assert flagged > 0 if on_act else flagged == 0
