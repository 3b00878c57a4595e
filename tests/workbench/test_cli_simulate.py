"""``python -m workbench simulate`` as a user runs it (subprocess): JSON metrics, saved runs,
and one-line errors with exit status 2 for bad input.

Each test's first command runs as a subprocess; the commands after it, and the rows of the
bad-input table but one, call :func:`workbench.cli.main` in this process (what the subprocess
runs: ``python -m workbench`` is ``sys.exit(main())``) and spare a new interpreter's 3-4 s of CPU
spent importing NumPy and loading the compiled code.
"""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from analysis.metrics import method_metrics
from hmv.registry import make_controller
from nonlinear.result import SimResult
from nonlinear.simulator import simulate
from nonlinear.scenario import build_scenario
from workbench.cli import main

ROOT = Path(__file__).resolve().parents[2]


def cli(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "workbench", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


@pytest.fixture
def in_process(capsys, monkeypatch):
    """``cli`` run by :func:`workbench.cli.main` in this process: the same completed-process
    fields (returncode, stdout, stderr), the working folder ``cwd`` during the call."""

    def run(*args, cwd=ROOT):
        monkeypatch.chdir(cwd)
        capsys.readouterr()
        status = main([str(a) for a in args])
        out, err = capsys.readouterr()
        return subprocess.CompletedProcess(["workbench", *map(str, args)], status, out, err)

    return run


@pytest.fixture(scope="module")
def paper_json():
    proc = cli("simulate", "--scenario", "paper", "--controller", "pd", "--json")
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_json_summary_holds_the_runs_metrics(paper_json):
    assert paper_json["scenario"] == "paper" and paper_json["controller"] == "pd"
    assert paper_json["options"] == {"k_p": 4.0, "k_d": 4.0, "feedback_linearisation": True}
    assert paper_json["wall_time_s"] > 0.0
    channels = paper_json["metrics"]["channels"]
    assert set(channels) == {"roll", "pitch", "yaw"}
    for values in channels.values():
        assert set(values["settling_time_s"]) == {"0.1", "0.01"}
        assert values["peak_moment_Nm"] >= values["rms_moment_Nm"] > 0.0
        assert 0.0 <= values["saturation_fraction"] <= 1.0


def test_json_metrics_equal_the_library_run(paper_json):
    scenario = build_scenario("paper")
    expected = method_metrics(simulate(scenario, make_controller("pd", scenario.vehicle)))
    assert paper_json["metrics"] == json.loads(json.dumps(expected, default=float))


def test_config_file_and_out_file(tmp_path, in_process):
    config = tmp_path / "short.toml"
    config.write_text('[scenario]\nbase = "sinusoid"\nduration_s = 6.0\n[scenario.guards]\nalpha = "off"\n'
                      '[controllers.pd]\nk_p = 9.0\nk_d = 6.0\n')
    out = tmp_path / "run.npz"
    proc = cli("simulate", "--config", config, "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "sinusoid / pd" in proc.stdout and f"saved {out}" in proc.stdout
    assert proc.stderr == ""  # guards.alpha = "off" from the file: no warning line
    res = SimResult.load(out)
    assert res.t[-1] == pytest.approx(6.0) and res.meta["scenario"]["name"] == "sinusoid"
    assert res.meta["controller_options"]["k_p"] == 9.0
    scenario = build_scenario("sinusoid", duration_s=6.0, guards={"alpha": "off"})
    again = simulate(scenario, make_controller("pd", scenario.vehicle, k_p=9.0, k_d=6.0))
    np.testing.assert_array_equal(res["phi"], again["phi"])
    # an existing --out is not overwritten without --force
    refused = in_process("simulate", "--config", config, "--out", out)
    assert refused.returncode == 2 and "--force" in refused.stderr
    assert in_process("simulate", "--config", config, "--out", out, "--force").returncode == 0


def test_run_shorter_than_the_steady_accuracy_window_still_reports_metrics(tmp_path, in_process):
    # the report's steady accuracy (docs/report.rst) is over the last 5 s; a valid 2 s scenario must not make
    # the command fail on a metric option ("window") the user never set
    config = tmp_path / "short.toml"
    config.write_text("[scenario]\nduration_s = 2.0\n")
    proc = in_process("simulate", "--config", config, "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["metrics"]["channels"]["pitch"]["steady_accuracy_deg"] >= 0.0


#: bad input: the arguments after ``simulate``, the TOML file {cfg} (if any), the error's text
BAD_INPUT = [
    (["--scenario", "papr"], None, "did you mean 'paper'"),
    (["--controller", "pdd"], None, "did you mean 'pd'"),
    (["--config", "missing.toml"], None, "file not found"),
    (["--config", "{cfg}"], "[scenario]\ndt_s = 0.0\n", "scenario.dt_s: must be in (0, 0.01]"),
    (["--config", "{cfg}"], "[scenario]\ndt_s = 1e-3\nduraton_s = 3\n", "did you mean 'duration_s'"),
    (["--config", "{cfg}"], "[scenario.vehicle]\nmach = nan\n", "scenario.vehicle.mach"),
    (["--config", "{cfg}"], "[controllers.pd]\nk_p = -4.0\n", "pd.k_p: must be in [0, 10000]"),
    (["--config", "{cfg}"], "[scenario\n", "not valid TOML"),
    (["--bogus"], None, "unrecognized arguments: --bogus"),
]


@pytest.mark.parametrize("args, config, expected", BAD_INPUT)
def test_bad_input_exits_2_with_one_line_and_no_traceback(
    tmp_path, in_process, args, config, expected
):
    _assert_one_error_line(in_process, tmp_path, args, config, expected)


def test_bad_input_exits_the_process_with_2_and_one_line(tmp_path):
    """The table's range error as a user meets it: the process's status and stderr."""
    _assert_one_error_line(cli, tmp_path, *BAD_INPUT[3])


def _assert_one_error_line(run, tmp_path, args, config, expected):
    if config is not None:
        (tmp_path / "bad.toml").write_text(config)
    args = [a.replace("{cfg}", str(tmp_path / "bad.toml")) for a in args]
    proc = run("simulate", *args, cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ")
    assert expected in lines[0]
    assert "Traceback" not in proc.stderr


def test_the_command_line_scenario_wins_over_the_config_base(tmp_path, in_process):
    config = tmp_path / "base_paper.toml"
    config.write_text('[scenario]\nbase = "paper"\nduration_s = 0.2\n')
    proc = cli("simulate", "--scenario", "sinusoid", "--config", config, "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["scenario"] == "sinusoid"
    proc = in_process("simulate", "--config", config, "--json")   # no --scenario: the file's base
    assert json.loads(proc.stdout)["scenario"] == "paper"


@pytest.mark.parametrize("device", ["/dev/null", "/dev/full"])
def test_a_device_is_never_an_output_even_with_force(device, tmp_path, in_process):
    config = tmp_path / "short.toml"
    config.write_text("[scenario]\nduration_s = 0.05\n")
    proc = in_process("simulate", "--config", config, "--out", device, "--force")
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == f"error: --out: is not a regular file (a device, a socket or a pipe); the workbench " \
                          f"writes only regular files (got '{device}')\n"
    assert Path(device).is_char_device()


def test_summary_is_readable(tmp_path, in_process):
    """The text summary: settling times in seconds or 'not settled', never None nor a 15-digit float."""
    config = tmp_path / "short.toml"
    config.write_text("[scenario]\nduration_s = 2.0\n")   # too short for 0.01 deg: some channel never settles
    proc = cli("simulate", "--config", config, "--controller", "pd")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("paper / pd: 2 s simulated in ")
    assert "None" not in proc.stdout and not re.search(r"\d\.\d{5,}", proc.stdout)
    rows = [line.split() for line in lines[1:]]
    assert [row[0] for row in rows] == ["roll", "pitch", "yaw"]
    assert all(re.search(r"t_s\(0\.1 deg\) = (\d\S* s|not settled) ", line) for line in lines[1:])
    assert "not settled" in proc.stdout
    # the printed figures are the JSON's, rounded to 3 significant digits
    # a failed run prints nothing on stdout: its status and error line, not a JSONDecodeError
    as_json = in_process("simulate", "--config", config, "--controller", "pd", "--json")
    assert as_json.returncode == 0, as_json.stderr
    data = json.loads(as_json.stdout)
    for line, (channel, values) in zip(lines[1:], data["metrics"]["channels"].items()):
        settled = values["settling_time_s"]["0.1"]
        assert (f"{settled:.3g} s" if settled is not None else "not settled") in line
        assert f"steady = {values['steady_accuracy_deg']:.3g} deg" in line
