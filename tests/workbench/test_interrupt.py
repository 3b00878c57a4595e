"""Interruptions leave previous outputs intact: reports, saved runs, studies.

A report is built in a temporary folder and swapped in at the end; here the
build is interrupted (KeyboardInterrupt from a study function, or from the
writing of the last files) and the previous report folder must be
byte-for-byte what it was, with no temporary folder left behind. The rule
for which folders a report may replace is tested on the folder writer
itself. Studies resume after an interruption (tests/analysis/test_study.py);
here a forced re-run into a folder holding finished results is interrupted.
"""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd
import pandas.testing as pdt
import pytest

from workbench import cli
from safeio.errors import ConfigError
from workbench.report import __main__ as report_cli
from workbench.report import build, stages
from safeio.output_folder import MANIFEST
from workbench.report.output import MARKER, atomic_folder

#: the cheapest report that runs every step: one 6 s PT-ADP run, coarse study grids, no Monte Carlo
CHEAP = {"scenario": {"duration_s": 6.0},
         "report": {"methods": ["ptadp"], "study_methods": ["ptadp"], "montecarlo_runs": 0}}
CHEAP_TOML = ('[scenario]\nduration_s = 6.0\n[report]\nmethods = ["ptadp"]\nstudy_methods = ["ptadp"]\n'
              'montecarlo_runs = 0\n')


def snapshot(folder: Path) -> dict:
    """Every file under ``folder`` (relative path -> bytes)."""
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def files_of(folder: Path) -> dict:
    """:func:`snapshot` without the folder's manifest."""
    return {k: v for k, v in snapshot(folder).items() if k != Path(MANIFEST)}


@pytest.fixture
def previous_report(tmp_path) -> Path:
    """A report folder written by the workbench (it holds a manifest of its files)."""
    out = tmp_path / "reports" / "paper"
    with atomic_folder(out) as tmp:
        (tmp / MARKER).write_text('{"previous": true}\n')
        (tmp / "report.md").write_text("# the previous report\n")
        (tmp / "figures").mkdir()
        (tmp / "figures" / "fig03.png").write_bytes(b"\x89PNG previous")
    return out


def interrupt(*args, **kwargs):
    raise KeyboardInterrupt


def assert_untouched(out: Path, before: dict) -> None:
    assert snapshot(out) == before
    assert sorted(p.name for p in out.parent.iterdir()) == [out.name]  # no temporary folder left


def test_interrupted_report_leaves_the_previous_folder_intact(previous_report, monkeypatch):
    """Interrupted after the runs, with the figures already written into the temporary folder."""
    before = snapshot(previous_report)
    real = stages.paper_figures.paper_figures
    written = []

    def figures_then_interrupt(results, folder, **kwargs):
        written.extend(real(results, folder, **kwargs))
        raise KeyboardInterrupt

    monkeypatch.setattr(stages.paper_figures, "paper_figures", figures_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        build.build_paper_report(previous_report, CHEAP, quick=True, progress=False)
    assert len(written) >= 12 and all(not Path(f).exists() for f in written)  # built, then discarded
    assert_untouched(previous_report, before)


# mid-way through the studies; while writing the last files (the whole report runs first: slow)
@pytest.mark.parametrize("where", ["analysis.paper_studies.exponent_study",
                                   pytest.param("workbench.report.build.write_csv", marks=pytest.mark.slow)])
def test_report_interrupted_later_leaves_the_previous_folder_intact(where, previous_report, monkeypatch):
    before = snapshot(previous_report)
    reached = []

    def stop(*args, **kwargs):
        reached.append(where)
        raise KeyboardInterrupt

    monkeypatch.setattr(where, stop)
    with pytest.raises(KeyboardInterrupt):
        build.build_paper_report(previous_report, CHEAP, quick=True, progress=False)
    assert reached == [where]
    assert_untouched(previous_report, before)


def test_interrupted_report_command_exits_130_with_one_line(previous_report, tmp_path, monkeypatch, capsys):
    config = tmp_path / "cheap.toml"
    config.write_text(CHEAP_TOML)
    before = snapshot(previous_report)
    monkeypatch.setattr("workbench.report.paper.paper_runs", interrupt)
    rc = report_cli.main(["paper", "--quick", "--out", str(previous_report), "--config", str(config)])
    out, err = capsys.readouterr()
    assert rc == 130 and err == "error: interrupted\n" and out == ""
    assert_untouched(previous_report, before)


@pytest.mark.slow
def test_report_command_replaces_a_report_folder(previous_report, tmp_path, capsys):
    config = tmp_path / "cheap.toml"
    config.write_text(CHEAP_TOML)
    before = snapshot(previous_report)
    assert report_cli.main(["paper", "--quick", "--out", str(previous_report), "--config", str(config)]) == 0
    capsys.readouterr()
    after = snapshot(previous_report)
    assert Path("report.md") in after and after[Path(MARKER)] != before[Path(MARKER)]
    assert after.get(Path("figures/fig03.png")) != before[Path("figures/fig03.png")]
    assert sorted(p.name for p in previous_report.parent.iterdir()) == [previous_report.name]


# --- which folders a report may replace -------------------------------------------------------------
def test_a_symlinked_report_folder_is_written_through_the_link(tmp_path):
    real = tmp_path / "real"
    with atomic_folder(real) as tmp:
        (tmp / MARKER).write_text("1")
    link = tmp_path / "link"
    link.symlink_to(real)
    with atomic_folder(link) as tmp:
        (tmp / MARKER).write_text("2")
    assert link.is_symlink() and (link / MARKER).read_text() == "2" and (real / MARKER).read_text() == "2"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"]


def test_a_report_folder_has_the_umask_permissions_and_killed_builds_are_cleaned(tmp_path):
    import stat
    import subprocess

    from safeio.files import umask_mode
    dead = subprocess.Popen(["true"])
    dead.wait()
    leftover = tmp_path / f".paper.{dead.pid}-0a1b2c.tmp"   # a build killed by SIGKILL
    leftover.mkdir()
    (leftover / "fig03.png").write_bytes(b"half")
    with atomic_folder(tmp_path / "paper") as tmp:
        (tmp / MARKER).write_text("1")
    assert stat.S_IMODE((tmp_path / "paper").stat().st_mode) == umask_mode("dir")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["paper"]


def test_report_folder_rule(tmp_path):
    new = tmp_path / "new"
    with atomic_folder(new) as tmp:
        (tmp / MARKER).write_text("1")
    assert (new / MARKER).read_text() == "1"
    with atomic_folder(new) as tmp:  # a report folder is regenerated in place
        (tmp / MARKER).write_text("2")
    assert files_of(new) == {Path(MARKER): b"2"}
    empty = tmp_path / "empty"
    empty.mkdir()
    with atomic_folder(empty) as tmp:  # an empty folder is fine
        (tmp / MARKER).write_text("3")
    other = tmp_path / "other"
    other.mkdir()
    (other / "thesis.tex").write_text("months of work")
    with pytest.raises(ConfigError, match="did not write .*use --force"):
        with atomic_folder(other):
            pytest.fail("entered the build")
    assert snapshot(other) == {Path("thesis.tex"): b"months of work"}
    with atomic_folder(other, force=True) as tmp:  # written beside the user's file
        (tmp / MARKER).write_text("4")
    assert files_of(other) == {Path(MARKER): b"4", Path("thesis.tex"): b"months of work"}
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    with pytest.raises(ConfigError, match="is a file"):
        with atomic_folder(a_file, force=True):
            pytest.fail("entered the build")
    assert a_file.read_text() == "x"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file", "empty", "new", "other"]


def test_an_interruption_between_the_two_renames_puts_the_old_folder_back(previous_report, monkeypatch):
    before = snapshot(previous_report)
    calls = []
    real = os.replace

    def second_rename_interrupted(src, dst):
        if Path(dst) == previous_report:
            calls.append((src, dst))
            if len(calls) == 1:
                raise KeyboardInterrupt
        return real(src, dst)

    monkeypatch.setattr(os, "replace", second_rename_interrupted)
    with pytest.raises(KeyboardInterrupt):
        with atomic_folder(previous_report) as tmp:
            (tmp / MARKER).write_text("new")
    monkeypatch.undo()
    assert len(calls) == 2  # old aside, new in (interrupted), old back
    assert_untouched(previous_report, before)


# --- a saved run ------------------------------------------------------------------------------
def test_interrupted_simulate_keeps_the_previous_out_file(tmp_path, monkeypatch, capsys):
    out = tmp_path / "run.npz"
    out.write_bytes(b"previous run")
    monkeypatch.setattr("nonlinear.simulator.simulate", interrupt)
    rc = cli.main(["simulate", "--out", str(out), "--force"])
    assert rc == 130 and capsys.readouterr().err == "error: interrupted\n"
    assert out.read_bytes() == b"previous run"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.npz"]


# --- a study ------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def finished_study(tmp_path_factory):
    import analysis.study as study_mod
    from nonlinear.scenario import paper
    study = study_mod.make_study(paper().replace(duration_s=1.0), ["pd"], runs=3, seed=5,
                                 distributions={"mismatch.inertia": "uniform:0.9:1.2"})
    out = tmp_path_factory.mktemp("study") / "mc"
    table = study_mod.run_study(study, backend="serial", out=out, chunk_size=1)
    return study_mod, study, out, table


def test_interrupted_study_keeps_its_finished_parts_and_resumes(finished_study, tmp_path, monkeypatch):
    study_mod, study, _, expected = finished_study
    out = tmp_path / "mc"
    import analysis.study.runner as runner
    real = runner.run_rows
    done = []

    def second_chunk_interrupted(st, runs):
        if done:
            raise KeyboardInterrupt
        done.append(runs)
        return real(st, runs)

    monkeypatch.setattr(runner, "run_rows", second_chunk_interrupted)
    with pytest.raises(KeyboardInterrupt):
        study_mod.run_study(study, backend="serial", out=out, chunk_size=1)
    parts = sorted((out / "parts").glob("*.parquet"))
    assert len(parts) == 1 and not (out / "results.parquet").exists()
    monkeypatch.undo()
    pdt.assert_frame_equal(study_mod.run_study(study, backend="serial", out=out, chunk_size=1), expected)


def test_interrupted_forced_study_keeps_the_previous_results(finished_study, tmp_path, monkeypatch):
    study_mod, study, out, expected = finished_study
    before = snapshot(out)
    other = study_mod.make_study(study.base, ["pd"], runs=2, seed=6)
    import analysis.study.runner as runner
    monkeypatch.setattr(runner, "run_rows", interrupt)
    with pytest.raises(KeyboardInterrupt):
        study_mod.run_study(other, backend="serial", out=out, force=True, chunk_size=1)
    assert snapshot(out) == before
    pdt.assert_frame_equal(pd.read_parquet(out / "results.parquet"), expected)
