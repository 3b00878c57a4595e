"""The study output folder refuses what it must not touch: foreign files, a second writer, other code.

Each case is a real folder on disk, checked before and after: nothing the workbench did not
write is replaced, and a refusal is one ConfigError on ``out`` with the ``--force`` hint where
forcing is allowed.
"""

from __future__ import annotations

import json
import math
import subprocess

import pytest

from analysis.study import definition as study_definition
from analysis.study import make_study, run_study
from analysis.study.store import StudyStore
from nonlinear.scenario import build_scenario
from safeio.errors import ConfigError

SHORT = build_scenario("paper", duration_s=0.05)


@pytest.fixture()
def study():
    return make_study(SHORT, ["pd"], runs=2, seed=3, distributions={"mismatch.inertia": "uniform:0.9:1.1"})


@pytest.mark.parametrize("force", [False, True])
def test_a_users_results_csv_is_not_replaced_even_with_force(tmp_path, study, force):
    (tmp_path / "results.csv").write_text("my own table\n")
    with pytest.raises(ConfigError, match="holds results.csv but no study.json.*not even with --force"):
        run_study(study, backend="serial", out=tmp_path, force=force)
    assert (tmp_path / "results.csv").read_text() == "my own table\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.csv"]


def test_a_folder_of_the_users_files_needs_force_and_keeps_them(tmp_path, study):
    (tmp_path / "notes.txt").write_text("mine\n")
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "x.csv").write_text("1\n")
    with pytest.raises(ConfigError, match=r"holds files the workbench did not write \(data, notes.txt\); use "
                                          r"--force to write the study beside them"):
        run_study(study, backend="serial", out=tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data", "notes.txt"]
    run_study(study, backend="serial", out=tmp_path, force=True)
    assert (tmp_path / "notes.txt").read_text() == "mine\n" and (tmp_path / "data" / "x.csv").read_text() == "1\n"
    # the folder now holds a study: resuming it needs no --force, and the user's files stay
    run_study(study, backend="serial", out=tmp_path)
    assert (tmp_path / "notes.txt").read_text() == "mine\n"


@pytest.mark.parametrize("force", [False, True])
def test_a_users_file_inside_parts_is_never_swept_away(tmp_path, study, force):
    run_study(study, backend="serial", out=tmp_path)
    (tmp_path / "parts" / "keep.txt").write_text("mine\n")
    other = make_study(SHORT, ["pd"], runs=2, seed=4, distributions={"mismatch.inertia": "uniform:0.9:1.1"})
    with pytest.raises(ConfigError, match=r"parts holds files the workbench did not write \(keep.txt\)"):
        run_study(other, backend="serial", out=tmp_path, force=force)
    assert (tmp_path / "parts" / "keep.txt").read_text() == "mine\n"


def test_a_second_writer_is_refused_while_the_first_holds_the_folder(tmp_path, study):
    first = StudyStore(tmp_path, study)
    try:
        with pytest.raises(ConfigError, match="another study is writing into"):
            StudyStore(tmp_path, study)
    finally:
        first.close()
    StudyStore(tmp_path, study).close()   # released: the folder can be taken again


def test_resume_by_other_code_is_refused(tmp_path, study, monkeypatch):
    run_study(study, backend="serial", out=tmp_path)
    meta = json.loads((tmp_path / "study.json").read_text())
    assert meta["code"] == study_definition.code_identity()
    changed = {**meta["code"], "sources": "0123456789abcdef"}   # a default edited since
    monkeypatch.setattr(study_definition, "code_identity", lambda: changed)
    monkeypatch.setattr("analysis.study.store.code_identity", lambda: changed)
    with pytest.raises(ConfigError, match=r"holds runs made by hmv-workbench .* with sources .*--force"):
        run_study(study, backend="serial", out=tmp_path)
    run_study(study, backend="serial", out=tmp_path, force=True)   # forced: replaced


def test_temporaries_of_a_killed_writer_are_removed(tmp_path, study):
    dead = subprocess.Popen(["true"])
    dead.wait()
    (tmp_path / "parts").mkdir()
    leftover = tmp_path / "parts" / f".part-000001.parquet.{dead.pid}-abc123.tmp"
    leftover.write_bytes(b"half a part")
    (tmp_path / "study.json").write_text(json.dumps({"digest": study.digest, "code": study_definition.code_identity(),
                                                     "study": study.to_dict()}))
    run_study(study, backend="serial", out=tmp_path)
    assert not leftover.exists()


def test_a_controller_parameter_is_nan_on_other_controllers_rows():
    sweep = make_study(SHORT, ["pd", "lqr"], grid={"pd.k_p": [2.0, 4.0]}, runs=1, seed=1)
    table = run_study(sweep, backend="serial")
    assert table.loc[table["controller"] == "pd", "param.pd.k_p"].tolist() == [2.0, 4.0]
    assert all(math.isnan(v) for v in table.loc[table["controller"] == "lqr", "param.pd.k_p"])


@pytest.mark.parametrize("kwargs, field", [
    ({"controllers": 5}, "controllers"),
    ({"controllers": ["pd", 5]}, "controllers"),
    ({"metrics": 5}, "metrics"),
    ({"distributions": [1]}, "distributions"),
    ({"grid": "pd.k_p=1:2:3"}, "grid"),
    ({"controller_params": 3}, "controller_params"),
])
def test_wrong_types_name_their_field(kwargs, field):
    with pytest.raises(ConfigError) as info:
        make_study(SHORT, **{"controllers": ["pd"], **kwargs})
    assert info.value.field == field


def test_an_output_that_is_not_a_path_names_out(study):
    with pytest.raises(ConfigError, match="out: must be a folder path"):
        run_study(study, backend="serial", out=123)
