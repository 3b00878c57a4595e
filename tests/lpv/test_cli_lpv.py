"""Tests of ``python -m workbench lpv design|margins`` (run in-process through workbench.cli.main).

The design JSON must let anyone check a design without the package: from the
printed A, B and K of every grid point the closed-loop decay rate is
recomputed here with NumPy and must meet the requested lambda.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from workbench.cli import main


def _run(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_design_json_is_checkable_without_the_package(capsys, tmp_path):
    out_file = tmp_path / "design.json"
    status, out, err = _run(capsys, "lpv", "design", "--regions", "2", "--sweep-range", "10", "20", "--gamma",
                            "3.5", "--decay", "0.5", "--eps", "1e-4", "--overlap", "1", "--json", "--out",
                            str(out_file))
    assert status == 0, err
    report = json.loads(out)
    assert json.loads(out_file.read_text()) == report
    assert report["certified"] and report["verification"]["agrees"]
    assert [r["synthesis"]["status"] for r in report["regions"]] == ["optimal", "optimal"]
    for region in report["regions"]:
        assert region["synthesis"]["solve_time_s"] > 0 and region["synthesis"]["compile_time_s"] > 0
        for point in region["grid_points"]:
            A, B, K = (np.array(point[k]) for k in ("A", "B", "K"))
            assert A.shape == (9, 9) and B.shape == (9, 3) and K.shape == (3, 9)
            assert -np.max(np.linalg.eigvals(A + B @ K).real) >= 0.5


def test_design_text_report_and_uncertified_status(capsys):
    status, out, _ = _run(capsys, "lpv", "design", "--regions", "1", "--sweep-range", "10", "15", "--points", "2")
    assert status == 0 and "region 1 [10, 15] deg" in out and "agrees with the certificates" in out
    status, out, _ = _run(capsys, "lpv", "design", "--regions", "1", "--sweep-range", "55", "65")
    assert status == 1 and "outside_model_range" in out


def test_a_design_unstable_with_the_actuators_is_flagged(capsys):
    # gamma minimised with a loose bound on the scaled gain (the automatic scaling, about 2e-3 rad
    # and 1 N m, lets |K| reach ~1e5 N m/rad), certified on the design model (which neglects the
    # 25 Hz actuators) but unstable with them; the pole disk cures it
    base = ["lpv", "design", "--gamma", "min", "--regions", "1", "--sweep-range", "10", "15", "--json"]
    status, out, _ = _run(capsys, *base, "--gain-bound", "250")
    report = json.loads(out)
    assert status == 1 and report["certified"] and report["verification"]["agrees"]
    assert not report["verification"]["stable_with_actuators"]
    status, out, _ = _run(capsys, *base, "--gain-bound", "250", "--pole-disk", "15.7")
    report = json.loads(out)
    assert status == 0 and report["verification"]["stable_with_actuators"]


@pytest.mark.parametrize("argv, field", [
    (["lpv", "design", "--decay", "-1"], "lmi.decay"),
    (["lpv", "design", "--gamma", "abc"], "--gamma"),
    (["lpv", "design", "--regions", "0"], "lpv.n_regions"),
    (["lpv", "margins", "--controller", "lqrr"], "--controller"),
    (["lpv", "margins", "--sweep-grid", "0"], "--sweep-grid"),
])
def test_bad_arguments_exit_2_with_one_line(capsys, argv, field):
    status, out, err = _run(capsys, *argv)
    assert status == 2 and out == ""
    assert err.startswith(f"error: {field}") and err.count("\n") == 1


def test_design_out_replaces_a_file_only_with_force_and_never_partly(capsys, tmp_path, monkeypatch):
    target = tmp_path / "design.json"
    target.write_text("previous design\n")
    argv = ["lpv", "design", "--regions", "1", "--sweep-range", "10", "15", "--points", "2", "--json",
            "--out", str(target)]
    status, out, err = _run(capsys, *argv)
    assert status == 2 and out == "" and err.count("\n") == 1
    assert err.startswith("error: --out") and "--force" in err
    assert target.read_text() == "previous design\n"
    # interrupted while the new file is put in place: the previous file stays, no temporary is left
    real = os.replace

    def interrupted(src, dst):
        if str(dst) == str(target):
            raise KeyboardInterrupt
        real(src, dst)

    monkeypatch.setattr(os, "replace", interrupted)
    status, _, err = _run(capsys, *argv, "--force")
    monkeypatch.undo()
    assert status == 130 and err == "error: interrupted\n"
    assert target.read_text() == "previous design\n"
    assert [p.name for p in tmp_path.iterdir()] == ["design.json"]
    status, out, err = _run(capsys, *argv, "--force")
    assert status == 0, err
    assert json.loads(target.read_text()) == json.loads(out)
    assert [p.name for p in tmp_path.iterdir()] == ["design.json"]
    plain = tmp_path.parent / f"{tmp_path.name}-plain"
    plain.write_text("x")    # the permissions of a direct write
    assert target.stat().st_mode == plain.stat().st_mode


def test_margins_text_says_not_computed(capsys, monkeypatch):
    import control

    def fail(*args, **kwargs):
        raise ValueError("frequency grid too coarse")

    monkeypatch.setattr(control, "disk_margins", fail)
    status, out, err = _run(capsys, "lpv", "margins", "--controller", "lqr", "--sweep-grid", "1")
    assert status == 0, err
    line = next(x for x in out.splitlines() if "disk margin" in x)
    assert line.endswith("disk margin not computed: ValueError: frequency grid too coarse")
    assert "inf" not in line


def test_margins_json(capsys):
    status, out, err = _run(capsys, "lpv", "margins", "--controller", "lqr", "--sweep-grid", "2", "--json")
    assert status == 0, err
    report = json.loads(out)
    points = report["linear"]["points"]
    assert [p["sigma_deg"] for p in points] == [5.0, 25.0]
    for p in points:
        assert p["stable"] and p["disk_margin"] > 0 and p["disk_margin_note"] is None
        assert [c["channel"] for c in p["channels"]] == ["roll", "pitch", "yaw"]
        assert all(0 < c["loop_bandwidth_ratio"] < 1 and c["phase_margin_deg"] > 30 for c in p["channels"])


@pytest.mark.parametrize("argv", [["--controller", "ptadp"], ["--controller", "lqr", "--simulated"],
                                  ["--controller", "lqr", "--sigma", "15"]])
def test_margins_are_linear_only_and_the_simulated_options_are_gone(capsys, argv):
    """The simulated bandwidth moved to ``study bandwidth``: a nonlinear controller or the removed
    options are bad input (exit 2, one line)."""
    status, out, err = _run(capsys, "lpv", "margins", *argv)
    assert status == 2 and out == ""
    assert len(err.strip().splitlines()) == 1
