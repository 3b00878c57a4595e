"""Progress off a terminal: a study or the report writes one line per stage to stderr, with its
wall time, instead of a bar that a log file cannot show; on a terminal the bar stays."""

from __future__ import annotations

import io
import re
import subprocess
import sys

import pytest

from analysis import progress
from workbench.report.build import _Progress

#: ``<name>: <stage> (<stage s> s; <elapsed s> s in all)``
LINE = re.compile(r"^(?P<name>[\w -]+?): (?P<stage>.+) \((?P<stage_s>\d+\.\d) s; (?P<all_s>\d+\.\d) s in all\)$")


class _Stream(io.StringIO):
    def __init__(self, tty: bool):
        super().__init__()
        self.tty = tty

    def isatty(self):
        return self.tty


@pytest.mark.parametrize("stdout_tty, stderr_tty, option, mode", [
    (True, True, None, "bar"), (False, True, None, "lines"), (True, False, None, "lines"),
    (False, False, None, "lines"), (False, False, True, "bar"), (True, True, False, "off"),
])
def test_the_mode_follows_the_streams_unless_the_caller_chooses(monkeypatch, stdout_tty, stderr_tty, option, mode):
    monkeypatch.setattr(sys, "stdout", _Stream(stdout_tty))
    monkeypatch.setattr(sys, "stderr", _Stream(stderr_tty))
    assert progress.progress_mode(option) == mode


def test_a_study_redirected_prints_one_line_per_chunk_on_stderr(tmp_path):
    """Four runs in chunks of one, stdout a pipe: four lines counting 1/4 .. 4/4, times growing."""
    proc = subprocess.run([sys.executable, "-m", "workbench", "study", "montecarlo", "--runs", "4",
                           "--controllers", "pd", "--duration", "0.2", "--backend", "serial",
                           "--chunk-size", "1", "--no-figures", "--out", str(tmp_path / "mc")],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    lines = [LINE.match(line) for line in proc.stderr.splitlines() if line.startswith("montecarlo-")]
    assert all(lines) and [m["stage"] for m in lines] == [f"{k}/4 runs" for k in range(1, 5)]
    totals = [float(m["all_s"]) for m in lines]
    assert totals == sorted(totals) and all(float(m["stage_s"]) <= float(m["all_s"]) for m in lines)
    assert "montecarlo-paper: 4 runs x 1 controllers" in proc.stdout   # the summary is on stdout
    assert "4/4 runs" not in proc.stdout


@pytest.mark.parametrize("no_progress", [True, False])
def test_the_same_study_with_no_progress_prints_no_line(tmp_path, capsys, no_progress):
    """In this process (workbench.cli.main, which ``python -m workbench`` runs): its stderr is no
    terminal either, so without ``--no-progress`` the lines are printed (the control case) and
    with it none."""
    from workbench.cli import main

    status = main(["study", "montecarlo", "--runs", "2", "--controllers", "pd", "--duration", "0.2",
                   "--backend", "serial", "--no-figures", "--out", str(tmp_path / "mc")]
                  + ["--no-progress"] * no_progress)
    err = capsys.readouterr().err
    assert status == 0, err
    printed = [line for line in err.splitlines() if LINE.match(line)]
    assert (printed == []) if no_progress else printed, err


def test_the_report_prints_each_stage_with_its_time(capsys):
    bar = _Progress(total=2, mode="lines")
    for stage in ("paper run pd", "Lemma 1"):
        bar(stage)
    bar.close()
    lines = [LINE.match(line) for line in capsys.readouterr().err.splitlines()]
    assert all(lines) and [(m["name"], m["stage"]) for m in lines] == [("report", "paper run pd"),
                                                                       ("report", "Lemma 1")]
    assert list(bar.timings) == ["paper run pd", "Lemma 1"]


def test_study_bandwidth_and_margins_print_their_stages(capsys):
    stage = progress.StageLines("study margins")
    stage("pd bisected")
    stage("linear reference")
    lines = [LINE.match(line) for line in capsys.readouterr().err.splitlines()]
    assert all(lines) and [m["stage"] for m in lines] == ["pd bisected", "linear reference"]
