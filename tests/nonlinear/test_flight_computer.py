"""The flight-computer model of the simulator (nonlinear.scenario.FlightComputer).

Sampling and state update against today's continuous loop, the interpolated delay and the sensor
model on known inputs, the noise's statistics and seeding, and bad values on the command line.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hmv.registry import make_controller
from nonlinear import layout as L
from nonlinear.scenario import (FC_DELAY_STEPS, FlightComputer, SensorNoise, build_scenario, paper,
                                paper_realistic)
from nonlinear.simulator import read_sensors, simulate
from nonlinear.vehicle import DEG
from safeio.errors import ConfigError
from workbench.cli import main

METHODS = ("pd", "ptadp", "esoft", "lpv_ref9", "lqr")
#: stated bound of the discrete (forward-Euler) update against the continuous one at T_s = dt on
#: the paper runs: largest attitude-error difference [deg]
DISCRETE_BOUND_DEG = 0.005
ERRORS = ("e_gamma", "e_phi", "e_psi")


@pytest.fixture(scope="module")
def scenario():
    return paper()


@pytest.fixture(scope="module")
def controllers(scenario):
    return {name: make_controller(name, scenario.vehicle) for name in METHODS}


@pytest.fixture(scope="module")
def default_runs(scenario, controllers):
    return {name: simulate(scenario, c) for name, c in controllers.items()}


def test_sample_time_equal_to_the_step_reproduces_the_paper_runs(scenario, controllers, default_runs):
    explicit = scenario.replace(flight_computer={"sample_time_s": scenario.dt_s, "update": "continuous",
                                                 "delay_s": 0.0})
    for name, controller in controllers.items():
        again = simulate(explicit, controller)
        for signal in default_runs[name].names:
            np.testing.assert_array_equal(again[signal], default_runs[name][signal], err_msg=f"{name} {signal}")


def test_discrete_update_at_the_step_stays_within_the_stated_bound(scenario, controllers, default_runs):
    discrete = scenario.replace(flight_computer={"update": "discrete"})
    for name, controller in controllers.items():
        run = simulate(discrete, controller)
        diff = np.degrees(np.abs(run.vector(*ERRORS) - default_runs[name].vector(*ERRORS))).max()
        assert diff <= DISCRETE_BOUND_DEG, name
        if controller.n_states == 0:   # nothing to update: the same run
            assert diff == 0.0


def test_discrete_update_converges_to_the_continuous_one_at_first_order():
    """Forward Euler's global error is O(T_s): halving the step halves the difference."""
    diffs = []
    for dt in (1e-3, 5e-4):
        base = build_scenario("paper", duration_s=3.0, dt_s=dt)
        lqr = make_controller("lqr", base.vehicle)
        cont = simulate(base, lqr)
        disc = simulate(base.replace(flight_computer={"update": "discrete"}), lqr)
        diffs.append(np.abs(disc["xc.xi_phi"] - cont["xc.xi_phi"]).max())
    assert diffs[0] / diffs[1] == pytest.approx(2.0, rel=0.1)


def test_sampled_command_is_held_between_samples():
    base = build_scenario("paper", duration_s=0.5, flight_computer={"sample_time_s": 5e-3, "update": "discrete"})
    run = simulate(base, make_controller("lqr", base.vehicle))
    u = run["u_y"][:-1].reshape(-1, 5)               # 500 steps, 100 samples of 5 steps
    assert np.all(u == u[:, :1])                    # constant over each sample
    assert np.all(np.diff(u[:, 0]) != 0.0)           # and new at each sample
    xi = run["xc.xi_phi"][:-1].reshape(-1, 5)
    assert np.all(xi == xi[:, :1])                   # discrete states change only at samples


def _history(values, rows):
    """A ring buffer holding ``values[j]`` (one row per step) for the last ``rows`` steps."""
    history = np.zeros((rows, L.Y_OMC))
    for j, v in enumerate(values):
        history[j % rows] = v
    return history


def test_delayed_measurement_interpolates_between_steps():
    """On a ramp, linear interpolation is exact: a 2.5-step delay reads the ramp 2.5 steps back."""
    fc = FlightComputer(delay_s=2.5e-3).pack(1e-3)
    assert fc[FC_DELAY_STEPS] == 2.5
    k = 10
    ramp = np.outer(np.arange(k + 1, dtype=float), np.arange(1, L.Y_OMC + 1))
    history = _history(ramp, int(fc[FC_DELAY_STEPS]) + 2)
    y = np.zeros(L.NY)
    y[:L.Y_OMC] = ramp[k]
    y_read, error = np.empty(L.NY), np.empty(L.Y_OMC)
    read_sensors(k, y, history, fc, np.zeros(6), y_read, error)
    np.testing.assert_allclose(y_read[:L.Y_OMC], (k - 2.5) * np.arange(1, L.Y_OMC + 1), rtol=1e-14)
    np.testing.assert_allclose(error, y_read[:L.Y_OMC] - y[:L.Y_OMC])
    # before the start the state at t = 0 is read
    read_sensors(1, y, _history(ramp[:2], 4), fc, np.zeros(6), y_read, error)
    np.testing.assert_allclose(y_read[:L.Y_OMC], ramp[0])


def test_noise_bias_and_quantisation_of_the_sensor_reading():
    noise = SensorNoise(attitude_quantum_deg=0.01, rate_quantum_deg_s=0.1)
    fc = FlightComputer(noise=noise).pack(1e-3)
    y = np.zeros(L.NY)
    y[L.Y_OM:L.Y_OM + 3] = np.array([1.004, -2.006, 0.0]) * DEG
    y[L.Y_W:L.Y_W + 3] = np.array([0.26, 0.0, -0.04]) * DEG
    y[L.Y_D1] = 0.3
    history = _history([y[:L.Y_OMC]], 2)
    extra = np.array([0.0, 0.0, 0.012, 0.0, 0.17, 0.0]) * DEG   # noise plus bias of this sample
    y_read, error = np.empty(L.NY), np.empty(L.Y_OMC)
    read_sensors(0, y, history, fc, extra, y_read, error)
    np.testing.assert_allclose(y_read[L.Y_OM:L.Y_OM + 3] / DEG, [1.00, -2.01, 0.01], atol=1e-12)
    np.testing.assert_allclose(y_read[L.Y_W:L.Y_W + 3] / DEG, [0.3, 0.2, 0.0], atol=1e-12)
    assert y_read[L.Y_D1] == 0.3                     # the sweep is read without noise


def test_noise_is_reproducible_from_its_seed_and_independent_across_channels_and_runs():
    n, T_s = 20_000, 1e-3
    spec = SensorNoise(seed=3, attitude_std_deg=0.02, rate_std_deg_s=0.1, rate_bias_deg_s=(0.5, 0.0, 0.0))
    a = spec.samples(n, T_s)
    np.testing.assert_array_equal(a, spec.samples(n, T_s))
    b = SensorNoise(**{**spec.model_dump(), "seed": 4}).samples(n, T_s)
    bound = 4.0 / math.sqrt(n)   # 4 standard errors of a correlation of independent samples
    centred = a - a.mean(axis=0)
    corr = np.corrcoef(centred.T)
    assert np.max(np.abs(corr - np.eye(6))) < bound            # channels independent
    for i in range(6):
        assert abs(np.corrcoef(a[:, i], b[:, i])[0, 1]) < bound   # runs (seeds) independent
    np.testing.assert_allclose(a[:, :3].std(axis=0) / DEG, 0.02, rtol=0.05)
    np.testing.assert_allclose(a[:, 3:].std(axis=0) / DEG, 0.1, rtol=0.05)
    assert a[:, 3].mean() / DEG == pytest.approx(0.5, abs=4 * 0.1 / math.sqrt(n))
    # white: no correlation from one sample to the next
    assert abs(np.corrcoef(a[:-1, 4], a[1:, 4])[0, 1]) < bound


def test_band_limited_noise_is_gauss_markov_with_its_stated_std():
    n, T_s, f_c = 50_000, 1e-3, 20.0
    x = SensorNoise(seed=1, rate_std_deg_s=0.1, bandwidth_hz=f_c).samples(n, T_s)[:, 3] / DEG
    a = math.exp(-2 * math.pi * f_c * T_s)
    assert x.std() == pytest.approx(0.1, rel=0.05)
    assert np.corrcoef(x[:-1], x[1:])[0, 1] == pytest.approx(a, abs=0.01)


def test_noisy_runs_are_reproducible_and_change_with_the_seed():
    base = build_scenario("paper", duration_s=1.0, flight_computer={"noise": {"seed": 5, "rate_std_deg_s": 0.2}})
    pd = make_controller("pd", base.vehicle)
    one, two = simulate(base, pd), simulate(base, pd)
    np.testing.assert_array_equal(one["u_x"], two["u_x"])
    other = simulate(base.replace(flight_computer={"noise": {"seed": 6, "rate_std_deg_s": 0.2}}), pd)
    assert not np.array_equal(one["u_x"], other["u_x"])


def test_realistic_scenario_runs_and_is_not_the_ideal_one():
    s = paper_realistic()
    assert s.flight_computer.update == "discrete" and s.flight_computer.sample_steps(s.dt_s) == 2
    assert math.isfinite(s.vehicle.surface_rate_limit_deg_s)
    assert not math.isfinite(paper().vehicle.surface_rate_limit_deg_s)   # the paper's idealisation


def test_continuous_closed_loop_needs_the_ideal_flight_computer():
    base = build_scenario("paper", duration_s=0.1, flight_computer={"delay_s": 2e-3})
    with pytest.raises(ConfigError, match="hold"):
        simulate(base, make_controller("pd", base.vehicle), hold=False)


@pytest.mark.parametrize("table, field", [
    ("delay_s = -0.001", "scenario.flight_computer.delay_s"),
    ("sample_time_s = 0.0015", "scenario.flight_computer"),
    ("noise = { rate_std_deg_s = -0.1 }", "scenario.flight_computer.noise.rate_std_deg_s"),
    ("noise = { attitude_quantum_deg = -1.0 }", "scenario.flight_computer.noise.attitude_quantum_deg"),
])
def test_bad_flight_computer_values_exit_2_with_one_line(tmp_path, capsys, table, field):
    """``simulate --config`` by :func:`workbench.cli.main` in this process: ``python -m workbench``
    is ``sys.exit(main())``, and tests/workbench/test_cli_simulate.py runs a bad file as a
    subprocess."""
    config = tmp_path / "bad.toml"
    config.write_text(f"[scenario]\nduration_s = 0.05\n[scenario.flight_computer]\n{table}\n")
    status = main(["simulate", "--config", str(config), "--controller", "pd"])
    out, err = capsys.readouterr()
    assert status == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {field}")
    assert "Traceback" not in err


@pytest.mark.parametrize("update", ["continuous", "discrete"])
def test_integral_action_settles_on_the_measured_attitude_with_a_bias(update):
    """Known answer: with integral action the measured error goes to zero, so a constant attitude
    bias b leaves the true error at -b, whatever the sampling, the update rule or the delay."""
    bias = (0.05, -0.03, 0.02)
    base = build_scenario("paper", mismatch={"inertia": 1.0, "Cm_alpha": 1.0, "effectiveness": 1.0},
                          vehicle={"disturbance": False},
                          flight_computer={"update": update, "sample_time_s": 2e-3, "delay_s": 3.5e-3,
                                           "noise": {"attitude_bias_deg": bias}})
    run = simulate(base, make_controller("lqr", base.vehicle))
    final = np.degrees([run[e][-1] for e in ERRORS])
    np.testing.assert_allclose(final, -np.asarray(bias), atol=1e-6)
