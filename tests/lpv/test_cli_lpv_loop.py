"""``python -m workbench lpv loop``: the printed matrices are the loops, readable without the package."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lpv.analysis.loops import loops
from lpv.analysis.margins import linear_margins
from workbench.cli import main


def _run(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def _frequency_response(system: dict, omega) -> np.ndarray:
    """C (jw I - A)^-1 B + D with NumPy alone, shape (frequencies, outputs, inputs)."""
    A, B, C, D = (np.array(system[k]) for k in ("A", "B", "C", "D"))
    return np.array([C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B) + D for w in omega])


def test_the_json_matrices_are_the_loops_and_the_margins_the_margin_studys(capsys, controllers):
    status, out, err = _run(capsys, "lpv", "loop", "--controller", "lqr", "--sweep-deg", "15.5", "--json")
    assert status == 0, err
    report = json.loads(out)
    omega = np.logspace(-1, 3, 40)
    L, S, T = (_frequency_response(report[k], omega) for k in ("L", "S_command", "T_command"))
    eye = np.eye(3)
    np.testing.assert_allclose(S, np.linalg.inv(eye + L), rtol=0, atol=1e-9)   # |S| <= 1.4 here
    np.testing.assert_allclose(S + T, np.broadcast_to(eye, S.shape), rtol=0, atol=1e-9)
    ours = loops(controllers["lqr"], 15.5)
    theirs = np.moveaxis(np.asarray(ours.L(1j * omega)), -1, 0)   # python-control's evaluation
    assert np.max(np.abs(L - theirs)) <= 1e-8 * np.max(np.abs(theirs))
    study = linear_margins(controllers["lqr"].nominal, controllers["lqr"].pack(), [15.5])
    for printed, channel in zip(report["margins"], study.points[0].channels):
        assert printed["phase_margin_deg"] == pytest.approx(channel.phase_margin_deg, rel=1e-6)
        assert report["crossover_rad_s"][channel.channel] == pytest.approx(channel.crossover_rad_s, rel=1e-6)
    assert report["L"]["inputs"] == ["u_in_x", "u_in_y", "u_in_z"]


def test_your_own_gains_from_a_configuration_file(capsys, tmp_path, controllers):
    lqr = controllers["lqr"]
    design, layout = lqr.design, lqr.design.spec.layout
    rows = lambda m: "[" + ", ".join("[" + ", ".join(repr(float(v)) for v in row) + "]" for row in m) + "]"
    config = tmp_path / "gains.toml"
    config.write_text("[controllers.lti_gains]\n"
                      f"boundaries_deg = {[float(b) for b in layout.boundaries_deg]}\n"
                      f"overlap_deg = {layout.overlap_deg!r}\n"
                      f"gains = [{', '.join(rows(K) for K in design.gains)}]\n"
                      "sign = 1\n"   # the workbench's own gains fly du = +K v
                      f"trim_sweep_deg = {[float(s) for s in design.trim_sigma_deg]}\n"
                      f"trim_u_Nm = {rows(design.trim_u)}\n")
    status, out, err = _run(capsys, "lpv", "loop", "--controller", "lti_gains", "--config", str(config),
                            "--sweep-deg", "15.5", "--json")
    assert status == 0, err
    theirs = loops(lqr, 15.5).as_dict()
    assert json.loads(out)["L"]["A"] == theirs["L"]["A"] and json.loads(out)["margins"] == theirs["margins"]


@pytest.mark.parametrize("argv, message", [
    (("--controller", "pd", "--sweep-deg", "15"), "error: --controller: must be a controller linear at a frozen sweep, one of lpv_ref9, lqr, pdlf"),
    (("--controller", "lqr", "--sweep-deg", "80"), "error: --sweep-deg: must be in [0, 60] deg (the model's range)"),
    (("--controller", "lqr", "--sweep-deg", "nan"), "error: --sweep-deg: must be in [0, 60] deg (the model's range)"),
    (("--controller", "lti_gains", "--sweep-deg", "15"), "error: lti_gains.gains: required"),
])
def test_bad_arguments_exit_2_with_one_line(capsys, argv, message):
    status, out, err = _run(capsys, "lpv", "loop", *argv)
    assert status == 2 and err.startswith(message) and err.count("\n") == 1, err
