"""Tests of ``python -m workbench lpv simulate`` (in-process through workbench.cli.main).

The known answers: on a frozen trajectory the simulation is python-control's
``forced_response`` of the frozen system (exact at a grid point, and between grid points of the
linearly interpolated matrices the simulation states), and the sweep profile is the one the
nonlinear reference commands.
"""

from __future__ import annotations

import json

import control
import numpy as np
import pytest

from lpv.gridded import GriddedLPV, constant_basis
from tests.lpv.of_examples import lti_plant
from workbench.cli import main
from workbench.cli.lpv_simulate import time_grid, trajectory


def _run(capsys, *argv):
    status = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return status, out, err


def _loop_file(path):
    """A closed loop ``w -> z`` that moves with sigma, with a rate term, on the grid 0, 1, 2."""
    grid = np.array([0.0, 1.0, 2.0])
    A = np.array([[[-1.0 - s, 0.5 * s], [-0.3, -2.0]] for s in grid])
    B = np.array([[[1.0, 0.0], [0.2 * s, 1.0]] for s in grid])
    C = np.array([[[1.0, s], [0.0, 1.0]] for s in grid])
    D = np.array([[[0.1 * s, 0.0], [0.0, 0.0]] for s in grid])
    A_rate = np.array([[[0.0, 0.3], [-0.2 * s, 0.1]] for s in grid])
    system = GriddedLPV(grid, A, B, C, D, constant_basis(3), 1.0, A_rate)
    np.savez(path, grid=grid, A=A, B=B, C=C, D=D, A_rate=A_rate, rate_bound=1.0,
             basis=system.basis.values, basis_derivative=system.basis.derivatives)
    return system


@pytest.fixture()
def loop_file(tmp_path):
    path = tmp_path / "loop.npz"
    return path, _loop_file(path)


@pytest.fixture()
def synthesised(tmp_path, capsys):
    """The LTI example plant's file and the JSON ``lpv synthesize --json`` printed for it."""
    plant_path, json_path = tmp_path / "plant.npz", tmp_path / "synthesis.json"
    lti_plant()[0].save_npz(plant_path)
    status, out, err = _run(capsys, "lpv", "synthesize", "--system", plant_path, "--meas", 1,
                            "--ctrl", 1, "--basis", "1", "--rate-bound", "inf", "--json")
    assert status == 0, err
    json_path.write_text(out)
    return plant_path, json_path


@pytest.mark.parametrize("sigma, sigma_dot", [(1.0, 0.0), (0.5, 0.0), (1.5, 0.7)])
def test_frozen_loop_matches_forced_response(capsys, loop_file, sigma, sigma_dot):
    path, system = loop_file
    status, out, err = _run(capsys, "lpv", "simulate", "--system", path, "--trajectory", "frozen",
                            "--at", sigma, "--rate", sigma_dot, "--input", 2,
                            "--amplitude", 0.5, "--duration", 5, "--dt", 0.01, "--json")
    assert status == 0, err
    report = json.loads(out)
    # the frozen system: the matrices interpolated linearly at sigma, the rate term at sigma_dot
    j, w = int(min(sigma, 1.0)), sigma - int(min(sigma, 1.0))
    A, B, C, D, Ar = ((1 - w) * m[j] + w * m[j + 1] for m in
                      (system.A, system.B, system.C, system.D, system.A_rate))
    t = np.asarray(report["t"])
    u = np.zeros((2, t.size))
    u[1] = 0.5
    ref = control.forced_response(control.ss(A + sigma_dot * Ar, B, C, D), t, u)
    np.testing.assert_allclose(report["outputs"], ref.outputs, rtol=0, atol=1e-9)
    assert report["sigma"] == [sigma] * t.size and report["sigma_dot"] == [sigma_dot] * t.size


def test_synthesised_controller_closed_through_the_cli(capsys, synthesised):
    """The plant file with the controller of ``lpv synthesize``, against python-control's
    interconnection of the same plant and controller at a grid point, frozen."""
    plant_path, json_path = synthesised
    status, out, err = _run(capsys, "lpv", "simulate", "--system", plant_path, "--controller",
                            json_path, "--trajectory", "frozen", "--at", 1.0, "--duration", 4,
                            "--dt", 0.005, "--json")
    assert status == 0, err
    report = json.loads(out)
    K = json.loads(json_path.read_text())["synthesis"]["controller"]
    plant = lti_plant()[0]
    P = plant.system
    k = 1
    G = control.ss(P.A[k], P.B[k], P.C[k], P.D[k], inputs=["w1", "w2", "u"], outputs=["z1", "z2", "y"])
    Kk = control.ss(np.array(K["A"][k]), np.array(K["B"][k]), np.array(K["C"][k]),
                    np.array(K["D"][k]), inputs=["y"], outputs=["u"])
    loop = control.interconnect([G, Kk], inplist=["w1", "w2"], outlist=["z1", "z2"])
    t = np.asarray(report["t"])
    steps = np.zeros((2, t.size))
    steps[0] = 1.0
    ref = control.forced_response(loop, t, steps)
    np.testing.assert_allclose(report["outputs"], ref.outputs, rtol=0, atol=1e-9)
    assert np.max(np.abs(ref.outputs)) > 0.1       # a response that is not trivially zero


def test_sweep_profile_is_the_references(capsys):
    """The paper's sweep (10 -> 20 deg over 0..10 s) is the nonlinear reference's command."""
    from nonlinear.reference import Reference, sweep_command
    from nonlinear.vehicle import DEG

    t = time_grid(20.0, 0.05)
    sigma, rate = trajectory("sweep", t, np.array([5.0, 25.0]), sigma_from=10.0, sigma_to=20.0,
                             start=0.0, ramp_time=10.0)
    r = Reference().pack()
    expected = np.array([sweep_command(ti, r) for ti in t]) / DEG
    np.testing.assert_allclose(sigma, expected[:, 0], atol=1e-12)
    np.testing.assert_allclose(rate, expected[:, 1], atol=1e-12)
    assert rate.max() == pytest.approx(2.0, rel=1e-3)      # 2 |b - a| / D


def test_ramp_rate_is_the_slope(loop_file):
    t = time_grid(10.0, 0.01)
    sigma, rate = trajectory("ramp", t, loop_file[1].grid, sigma_from=2.0, sigma_to=0.0,
                             start=1.0, ramp_time=4.0)
    moving = (t > 1.0) & (t < 5.0)
    np.testing.assert_allclose(np.gradient(sigma, t)[moving][1:-1], -0.5, atol=1e-9)
    assert np.all(rate[moving] == -0.5) and np.all(rate[~moving] == 0.0)
    assert sigma[0] == 2.0 and sigma[-1] == 0.0


def test_text_summary_notes_the_rate_bound_and_draws(capsys, loop_file, tmp_path):
    path, _ = loop_file
    png = tmp_path / "r.png"
    status, out, err = _run(capsys, "lpv", "simulate", "--system", path, "--trajectory", "ramp",
                            "--ramp-time", 1.0, "--duration", 4, "--plot", png)
    assert status == 0, err
    assert "z1: peak" in out and "beyond the system's rate bound 1" in out   # rate 2 > 1
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


BAD = [
    (["--dt", "0"], "--dt"),
    (["--dt", "30"], "--dt"),
    (["--dt", "1e-6"], "--dt"),
    (["--duration", "-1"], "--duration"),
    (["--duration", "nan"], "--duration"),
    (["--trajectory", "frozen", "--at", "3"], "--at"),
    (["--trajectory", "frozen", "--rate", "inf"], "--rate"),
    (["--from", "-0.5"], "--from"),
    (["--to", "2.5"], "--to"),
    (["--start", "25"], "--start"),
    (["--ramp-time", "0"], "--ramp-time"),
    (["--input", "0"], "--input"),
    (["--input", "3"], "--input"),
    (["--amplitude", "inf"], "--amplitude"),
    (["--meas", "1"], "--meas"),
    (["--plot", "out.txt"], "--plot"),
]


@pytest.mark.parametrize("argv, field", BAD)
def test_bad_options_exit_2_with_one_line(capsys, loop_file, argv, field):
    status, _out, err = _run(capsys, "lpv", "simulate", "--system", loop_file[0], *argv)
    assert status == 2
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and field in lines[0] and "Traceback" not in err


def _controller_files(tmp_path, json_path):
    good = json.loads(json_path.read_text())
    not_json = tmp_path / "bad.json"
    not_json.write_text("{not json")
    no_controller = tmp_path / "none.json"
    no_controller.write_text(json.dumps({"synthesis": {"certified": False}}))
    other_grid = tmp_path / "grid.json"
    moved = json.loads(json.dumps(good))
    moved["synthesis"]["controller"]["grid"] = [0.0, 0.4, 1.0]
    other_grid.write_text(json.dumps(moved))
    nan_gain = tmp_path / "nan.json"
    broken = json.loads(json.dumps(good))
    broken["synthesis"]["controller"]["D"] = "x"
    nan_gain.write_text(json.dumps(broken))
    return [(not_json, "--controller"), (no_controller, "synthesis.controller"),
            (other_grid, "synthesis.controller.grid"), (nan_gain, "synthesis.controller.D"),
            (tmp_path / "missing.json", "--controller")]


def test_bad_controller_files_exit_2_with_one_line(capsys, synthesised, tmp_path):
    plant_path, json_path = synthesised
    for path, field in _controller_files(tmp_path, json_path):
        status, _out, err = _run(capsys, "lpv", "simulate", "--system", plant_path,
                                 "--controller", path)
        lines = [line for line in err.splitlines() if line.strip()]
        assert status == 2 and len(lines) == 1 and field in lines[0], (path, err)


def test_existing_plot_file_is_not_replaced(capsys, loop_file, tmp_path):
    png = tmp_path / "mine.png"
    png.write_bytes(b"the user's")
    status, _out, err = _run(capsys, "lpv", "simulate", "--system", loop_file[0], "--plot", png)
    assert status == 2 and "--plot" in err and png.read_bytes() == b"the user's"
