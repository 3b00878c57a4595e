"""Command-line input that used to be ignored, accepted or answered with a traceback: each row
exits with status 2 and one line naming the field and what is allowed, before any long work.

Every row runs :func:`workbench.cli.main` in this process, as the console script does.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

# imported before any row patches their entry points, so that no module binds a patched one
import analysis.bandwidth
import analysis.simulated_margins
import analysis.study
import nonlinear.simulator
from workbench import cli

#: a Monte Carlo study of two short runs, quick enough to build a folder to damage
STUDY = ["study", "montecarlo", "--runs", "2", "--controllers", "pd", "--duration", "0.05",
         "--backend", "serial", "--chunk-size", "1", "--no-figures", "--no-progress"]


def one_error_line(capsys, argv) -> str:
    """Run ``argv``; assert status 2 and a single ``error:`` line on stderr; return that line."""
    status = cli.main(argv)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert status == 2, (argv, err)
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    return lines[0]


@pytest.fixture()
def files(tmp_path):
    (tmp_path / "unknown.toml").write_text("[scenario]\nbogus = 1\n")
    (tmp_path / "duration.toml").write_text("[scenario]\nduration_s = 5.0\n")
    (tmp_path / "mismatch.toml").write_text("[scenario.mismatch]\ninertia = 1.1\n")
    (tmp_path / "a-file").write_text("not a folder")
    return tmp_path


BAD = [
    # [scenario] keys a linear command cannot use, and unknown keys, are refused by name
    (["lpv", "loop", "--controller", "lqr", "--sweep-deg", "15", "--config", "{d}/unknown.toml"],
     "scenario.bogus", "unknown key"),
    (["lpv", "loop", "--controller", "lqr", "--sweep-deg", "15", "--config", "{d}/duration.toml"],
     "scenario.duration_s", "only base, vehicle apply"),
    (["lpv", "margins", "--controller", "lqr", "--sweep-grid", "1", "--config", "{d}/unknown.toml"],
     "scenario.bogus", "unknown key"),
    (["lpv", "margins", "--controller", "lqr", "--sweep-grid", "1", "--config", "{d}/mismatch.toml"],
     "scenario.mismatch", "only base, vehicle apply"),
    # a name given twice
    (["study", "sweep", "--param", "ptadp.T_c=0.5:3:3", "--param", "ptadp.T_c=1:2:2", "--out", "{d}/s"],
     "--param", "ptadp.T_c is given twice"),
    (["study", "montecarlo", "--dist", "mismatch.inertia=uniform:0.9:1.1",
      "--dist", "mismatch.inertia=uniform:0.8:1.2", "--out", "{d}/s"], "--dist", "given twice"),
    # every --workers, with its range
    (["study", "bandwidth", "--controller", "pd", "--workers", "0"], "--workers", "must be an integer in [1, "),
    (["study", "margins", "--controller", "pd", "--workers", "0"], "--workers", "must be an integer in [1, "),
    (["study", "montecarlo", "--backend", "serial", "--workers", "0", "--out", "{d}/s"], "--workers",
     "must be an integer in [1, "),
    (["study", "sweep", "--param", "ptadp.T_c=1:2:2", "--workers", "-3", "--out", "{d}/s"], "--workers",
     "must be an integer in [1, "),
    # a sweep the model does not fly
    (["study", "bandwidth", "--controller", "pd", "--sweep-deg", "70"], "--sweep-deg", "must be in [0, 60] deg"),
    (["study", "bandwidth", "--controller", "pd", "--sweep-deg", "nan"], "--sweep-deg", "must be in [0, 60] deg"),
    (["study", "margins", "--controller", "pd", "--sweep-deg", "-1"], "--sweep-deg", "must be in [0, 60] deg"),
    # an --out that cannot be written, refused before the run
    (["simulate", "--controller", "pd", "--out", "{d}/a-file/run.npz"], "--out", "is a file, not a folder"),
    (["simulate", "--controller", "pd", "--out", "{d}/a-file/deeper/run.npz"], "--out", "is a file, not a folder"),
]


@pytest.mark.parametrize("argv, field, allowed", BAD, ids=[f"{row[0][0]}-{row[0][1]}-{row[1]}-{i}"
                                                          for i, row in enumerate(BAD)])
def test_bad_input_exits_2_with_one_line(files, capsys, monkeypatch, argv, field, allowed):
    def never(*args, **kwargs):
        raise AssertionError("the work started before the input was checked")

    for module, name in ((nonlinear.simulator, "simulate"), (analysis.bandwidth, "measure_bandwidth"),
                         (analysis.simulated_margins, "simulated_margins"), (analysis.study, "run_study")):
        monkeypatch.setattr(module, name, never)
    line = one_error_line(capsys, [a.format(d=files) for a in argv])
    assert line.startswith(f"error: {field}: ") and allowed in line, line


def loop_json(capsys, *extra) -> dict:
    assert cli.main(["lpv", "loop", "--controller", "lqr", "--sweep-deg", "15", "--json", *extra]) == 0
    return json.loads(capsys.readouterr().out)


def test_the_scenario_vehicle_table_is_the_model_the_loop_linearises(tmp_path, capsys):
    """The [scenario] vehicle applies (another sweep reference moves the loop); a [scenario] that
    only names the default base leaves every number as without the file."""
    (tmp_path / "base.toml").write_text('[scenario]\nbase = "paper"\n')
    (tmp_path / "vehicle.toml").write_text("[scenario.vehicle]\nsweep0_deg = 12.0\n")
    plain = loop_json(capsys)
    assert loop_json(capsys, "--config", str(tmp_path / "base.toml")) == plain
    moved = loop_json(capsys, "--config", str(tmp_path / "vehicle.toml"))
    assert moved["margins"] != plain["margins"]


# --- a damaged study folder on resume ------------------------------------------------------------

def _garbage(path: Path) -> None:
    path.write_bytes(b"\x80\x04 not what the workbench wrote")


def _folder(path: Path) -> None:
    path.unlink()
    path.mkdir()


def _part(path: Path) -> None:
    """An interrupted study: its merged table gone, one part file damaged."""
    (path.parent / "results.parquet").unlink()
    _garbage(path.parent / "parts" / "part-000001.parquet")


DAMAGE = [("study.json", _garbage, "study.json is damaged"),
          ("study.json", lambda p: p.write_text('{"digest": '), "study.json is damaged"),
          ("study.json", _folder, "study.json is not a regular file"),
          ("results.parquet", _garbage, "results.parquet is damaged"),
          ("results.parquet", _part, "part-000001.parquet is damaged")]


@pytest.fixture(scope="module")
def finished_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study") / "done"
    assert cli.main([*STUDY, "--out", str(out)]) == 0
    return out


@pytest.mark.parametrize("name, damage, said", DAMAGE, ids=[d[2] + f"-{i}" for i, d in enumerate(DAMAGE)])
def test_a_damaged_study_folder_is_named_and_force_starts_again(finished_study, tmp_path, capsys, name,
                                                                damage, said):
    out = tmp_path / "study"
    shutil.copytree(finished_study, out)
    (out / "notes.txt").write_text("the user's own file")
    damage(out / name)
    capsys.readouterr()
    line = one_error_line(capsys, [*STUDY, "--out", str(out)])
    assert line.startswith("error: out: ") and said in line and "--force" in line, line
    assert (out / "notes.txt").read_text() == "the user's own file"   # nothing deleted
    assert cli.main([*STUDY, "--out", str(out), "--force"]) == 0
    assert (out / "notes.txt").read_text() == "the user's own file"
    assert cli.main([*STUDY, "--out", str(out)]) == 0   # the new folder resumes cleanly
    assert "2 runs read back" in capsys.readouterr().out
