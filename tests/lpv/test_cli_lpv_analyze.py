"""Tests of ``python -m workbench lpv analyze`` (in-process through workbench.cli.main).

The JSON must let anyone re-check the certificate without the package: from the file's matrices
and the printed X_i every bounded-real LMI is recomputed here with NumPy.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from workbench.cli import main
from tests.lpv.lpv_examples import LPVTOOLS_RATE_BOUNDED, lpvtools_worst_case


def _run(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


@pytest.fixture()
def demo_file(tmp_path):
    path = tmp_path / "demo.npz"
    lpvtools_worst_case().save_npz(path)
    return path


def test_system_file_json_is_checkable_without_the_package(capsys, demo_file):
    status, out, err = _run(capsys, "lpv", "analyze", "--system", str(demo_file), "--rate-bound", "0.1",
                            "--no-trajectory", "--json")
    assert status == 0, err
    report = json.loads(out)
    r = report["rate_bounded"]
    assert r["status"] == "optimal" and r["certified"]
    assert r["gamma_certified"] == pytest.approx(LPVTOOLS_RATE_BOUNDED, rel=0.01)
    assert r["compile_time_s"] > 0 and r["solve_time_s"] > 0
    assert report["constant_X"]["gamma_certified"] > r["gamma_certified"] > report["frozen_lower_bound"]["gamma"]
    assert report["fine_grid"]["points"] == 21 and report["trajectory_lower_bound"] is None
    data = np.load(demo_file)
    X = [np.array(x) for x in r["X"]]
    g, nu = r["gamma_certified"] * (1 + 1e-6), 0.1
    for k in range(data["grid"].size):
        A, B, C, D = (data[m][k] for m in "ABCD")
        Xk = sum(f * Xi for f, Xi in zip(data["basis"][k], X))
        dXk = sum(f * Xi for f, Xi in zip(data["basis_derivative"][k], X))
        assert np.linalg.eigvalsh(Xk)[0] > 0
        for s in (1.0, -1.0):
            M = np.block([[A.T @ Xk + Xk @ A + s * nu * dXk, Xk @ B, C.T], [B.T @ Xk, -g * np.eye(1), D.T],
                          [C, D, -g * np.eye(1)]])
            assert np.linalg.eigvalsh(0.5 * (M + M.T))[-1] < 0


def test_controller_analysis_with_switching(capsys):
    status, out, err = _run(capsys, "lpv", "analyze", "--controller", "lpv_ref9", "--rate-bound", "10",
                            "--sweep-grid", "3", "--no-trajectory", "--json")
    assert status == 0, err
    report = json.loads(out)
    assert report["system"]["basis"] == ["1", "s", "s2"] and report["system"]["states"] == 9
    assert report["rate_bounded"]["certified"] and report["fine_grid"]["points"] == 9
    assert any("Jdot" in n for n in report["notes"])
    sweeps = report["switching"]["sweeps"]
    assert [s["duration_s"] for s in sweeps] == [10.0, 2.0, 1.0, 1e-3]
    assert all(s["dwell_met"] for s in sweeps)
    status, out, _ = _run(capsys, "lpv", "analyze", "--controller", "lpv_ref9", "--rate-bound", "10",
                          "--sweep-grid", "3", "--no-trajectory")
    assert status == 0 and "rate-bounded gamma" in out and "dwell time" in out


@pytest.mark.parametrize("change, message", [
    ({"B": lambda a: a[:4]}, "B: must have shape"),
    ({"basis_derivative": lambda a: a[:, :3]}, "basis_derivative"),
    ({"A": lambda a: a * np.nan}, "finite"),
])
def test_bad_files_exit_2_with_one_line(capsys, demo_file, tmp_path, change, message):
    data = dict(np.load(demo_file))
    for key, edit in change.items():
        data[key] = edit(data[key])
    bad = tmp_path / "bad.npz"
    np.savez(bad, **data)
    status, out, err = _run(capsys, "lpv", "analyze", "--system", str(bad), "--rate-bound", "0.1")
    assert status == 2 and out == "" and len(err.strip().splitlines()) == 1 and message in err


@pytest.mark.parametrize("argv, message", [
    (["--rate-bound", "0"], "--rate-bound"),
    (["--rate-bound", "-3"], "--rate-bound"),
    (["--rate-bound", "1", "--basis", "1,s"], "--basis"),
])
def test_bad_arguments_exit_2_with_one_line(capsys, demo_file, argv, message):
    status, out, err = _run(capsys, "lpv", "analyze", "--system", str(demo_file), *argv)
    assert status == 2 and len(err.strip().splitlines()) == 1 and message in err
    status, _, err = _run(capsys, "lpv", "analyze", "--system", str(demo_file.with_name("missing.npz")),
                          "--rate-bound", "1")
    assert status == 2 and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("argv, message", [
    (["--rate-bound", "-1"], "--rate-bound"),
    (["--basis", ""], "--basis"),
    (["--basis", "1,s,q"], "--basis"),
    (["--regions", "2"], "--regions"),
])
def test_pdlf_design_bad_input_exits_2_with_one_line(capsys, argv, message):
    status, out, err = _run(capsys, "lpv", "design", "--method", "pdlf", *argv)
    assert status == 2 and out == "" and len(err.strip().splitlines()) == 1 and message in err


def test_pdlf_options_are_refused_for_the_regional_method(capsys):
    status, _, err = _run(capsys, "lpv", "design", "--rate-bound", "5")
    assert status == 2 and "--method pdlf" in err


@pytest.mark.slow
def test_pdlf_design_json(capsys, tmp_path):
    out_file = tmp_path / "pdlf.json"
    status, out, err = _run(capsys, "lpv", "design", "--method", "pdlf", "--rate-bound", "10", "--basis", "1,s,s2",
                            "--json", "--out", str(out_file))
    assert status == 0, err
    report = json.loads(out)
    assert json.loads(out_file.read_text()) == report
    assert report["certified"] and report["verification"]["agrees"] and report["analysis"]["certified"]
    assert report["analysis"]["gamma_certified"] <= report["synthesis"]["gamma"]
    for point in report["grid_points"]:
        A, B, K = (np.array(point[k]) for k in ("A", "B", "K"))
        assert -np.max(np.linalg.eigvals(A + B @ K).real) >= 0.5


def test_an_unstable_point_gives_status_1_and_strict_json(capsys, tmp_path):
    demo = lpvtools_worst_case()
    A = demo.A.copy()
    A[2] = -A[2]                                  # one frozen point unstable: no bound exists
    path = tmp_path / "unstable.npz"
    demo.replace(A=A).save_npz(path)
    status, out, err = _run(capsys, "lpv", "analyze", "--system", str(path), "--rate-bound", "0.1", "--json")
    assert status == 1, err
    report = json.loads(out)                      # strict JSON: no Infinity, no NaN
    assert not report["rate_bounded"]["certified"] and report["rate_bounded"]["gamma_certified"] is None
    assert report["frozen_lower_bound"]["gamma"] is None and report["trajectory_lower_bound"]["gamma_lower"] is None
    assert report["frozen_lower_bound"]["unstable_at"] == [4.0]


def test_the_static_adapter_fed_lqr_schedule_has_lqr_bound(vehicle, controllers):
    # lti_gains flying lqr's gains and trim table is lqr's loop: the same analysis, the same gamma
    from lpv.gridded_build import controller_schedule, schedule_system
    from lpv.analysis.rate_bounded import analyze_rate_bounded
    from tests.lpv.lti_examples import lqr_gains

    adapter, lqr = lqr_gains(controllers["lqr"]), controllers["lqr"]
    gammas = []
    for controller in (adapter, lqr):
        table, _, attitude, weights = controller_schedule(controller, sweep_range_deg=(10.0, 20.0))
        system = schedule_system(vehicle, table, [10.0, 15.0, 20.0], weights=weights, attitude_deg=attitude,
                                 rate_bound_deg_s=10.0)
        gammas.append(analyze_rate_bounded(system).gamma_certified)
    assert gammas[0] == pytest.approx(gammas[1], rel=1e-6)
