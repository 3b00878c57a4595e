"""safeio.output_folder: the workbench replaces only the files it made, in every output folder."""

from __future__ import annotations

import json
import os

import pytest

from safeio.errors import ConfigError
from safeio.output_folder import MANIFEST, OutputFolder, survey


def _user_files(folder):
    """A user's own file and folder (with a file inside) in ``folder``; returns their bytes."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "notes.txt").write_bytes(b"my notes\n")
    (folder / "thesis").mkdir()
    (folder / "thesis" / "ch1.tex").write_bytes(b"\\chapter{One}\n")
    return _contents(folder, ["notes.txt", "thesis/ch1.tex"])


def _contents(folder, names):
    return {name: (folder / name).read_bytes() for name in names}


def _built(parent, files):
    built = parent / "built"
    built.mkdir(parents=True)
    for name, data in files.items():
        (built / name).parent.mkdir(parents=True, exist_ok=True)
        (built / name).write_bytes(data)
    return built


def test_a_missing_folder_is_created_and_every_file_is_listed_with_its_hash(tmp_path):
    out = OutputFolder(tmp_path / "new")
    out.write_bytes("parts/a.bin", b"abc")
    manifest = json.loads((tmp_path / "new" / MANIFEST).read_text())
    assert manifest["folders"] == ["parts"]
    # the SHA-256 of b"abc" is a published test vector (FIPS 180-2)
    assert manifest["files"] == [{"path": "parts/a.bin", "size": 3, "sha256":
                                  "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"}]
    assert survey(tmp_path / "new").foreign == []


def test_a_folder_with_foreign_entries_is_refused_in_one_line_without_force(tmp_path):
    _user_files(tmp_path)
    with pytest.raises(ConfigError) as caught:
        OutputFolder(tmp_path, "--out")
    text = str(caught.value)
    assert text.startswith("--out: ") and "notes.txt, thesis/" in text and "--force" in text
    assert "\n" not in text and not (tmp_path / MANIFEST).exists()


def test_with_force_the_workbench_writes_beside_foreign_entries_and_never_touches_them(tmp_path):
    before = _user_files(tmp_path)
    out = OutputFolder(tmp_path, force=True)
    out.write_bytes("result.csv", b"1,2\n")
    out.make_folder("thesis2")
    out.remove("result.csv")
    out.remove("thesis")   # a foreign folder is not the workbench's to remove
    assert _contents(tmp_path, before) == before
    assert not (tmp_path / "result.csv").exists()


@pytest.mark.parametrize("name", ["notes.txt", "thesis/ch1.tex", "thesis", "notes.txt/x"])
def test_a_foreign_entry_where_the_workbench_would_write_is_refused_even_with_force(tmp_path,
                                                                                    name):
    before = _user_files(tmp_path)
    out = OutputFolder(tmp_path, force=True)
    with pytest.raises(ConfigError, match="never replaced, even with --force"):
        out.write_bytes(name, b"ours")
    assert _contents(tmp_path, before) == before


def test_a_listed_file_changed_since_is_foreign(tmp_path):
    out = OutputFolder(tmp_path)
    out.write_bytes("report.md", b"# report\n")
    OutputFolder(tmp_path)                      # unchanged: the workbench's own
    (tmp_path / "report.md").write_bytes(b"# report, with my edits\n")
    with pytest.raises(ConfigError, match=r"holds 1 entry .*\(report\.md\)"):
        OutputFolder(tmp_path)
    with pytest.raises(ConfigError, match="never replaced"):
        OutputFolder(tmp_path, force=True).write_bytes("report.md", b"# new\n")
    assert (tmp_path / "report.md").read_bytes() == b"# report, with my edits\n"


def _forge(folder, change):
    data = json.loads((folder / MANIFEST).read_text())
    change(data)
    (folder / MANIFEST).write_text(json.dumps(data))


FORGED = [
    ("not json", lambda folder: (folder / MANIFEST).write_text("{")),
    ("other format", lambda folder: _forge(folder, lambda d: d.update(format="x"))),
    ("path out of the folder", lambda folder: _forge(
        folder, lambda d: d["files"].append({"path": "../x", "size": 1, "sha256": "0" * 64}))),
    ("absolute path", lambda folder: _forge(
        folder, lambda d: d["files"].append({"path": "/etc/x", "size": 1, "sha256": "0" * 64}))),
    ("negative size", lambda folder: _forge(
        folder, lambda d: d["files"][0].update(size=-1))),
    ("a folder", lambda folder: ((folder / MANIFEST).unlink(), (folder / MANIFEST).mkdir())),
    ("a pipe", lambda folder: ((folder / MANIFEST).unlink(), os.mkfifo(folder / MANIFEST))),
]


@pytest.mark.parametrize("forge", [f for _, f in FORGED], ids=[n for n, _ in FORGED])
def test_a_manifest_the_workbench_did_not_write_makes_the_whole_folder_foreign(tmp_path, forge):
    OutputFolder(tmp_path).write_bytes("a.bin", b"a")
    forge(tmp_path)
    found = survey(tmp_path)
    assert MANIFEST in found.foreign and "a.bin" in found.foreign and not found.files
    with pytest.raises(ConfigError, match=rf"holds {MANIFEST}.*never replaced"):
        OutputFolder(tmp_path, force=True).write_bytes("b.bin", b"b")


def test_a_symbolic_link_is_foreign_even_to_a_listed_file(tmp_path):
    OutputFolder(tmp_path).write_bytes("a.bin", b"a")
    (tmp_path / "b.bin").symlink_to(tmp_path / "a.bin")
    assert survey(tmp_path).foreign == ["b.bin"]


def test_replace_with_swaps_a_folder_of_its_own_whole(tmp_path):
    root = tmp_path / "report"
    OutputFolder(root).replace_with(_built(tmp_path, {"old.png": b"1", "report.md": b"v1"}))
    built = _built(tmp_path, {"report.md": b"v2", "figs/a.png": b"2"})
    OutputFolder(root).replace_with(built)
    assert sorted(p.relative_to(root).as_posix() for p in root.rglob("*")) == \
        [MANIFEST, "figs", "figs/a.png", "report.md"]
    assert (root / "report.md").read_bytes() == b"v2" and not built.exists()
    assert survey(root).foreign == []


def test_replace_with_beside_foreign_entries_replaces_only_its_own_files(tmp_path):
    root = tmp_path / "report"
    OutputFolder(root).replace_with(_built(tmp_path, {"old.png": b"1", "report.md": b"v1"}))
    before = _user_files(root)
    with pytest.raises(ConfigError, match="notes.txt, thesis/"):
        OutputFolder(root).replace_with(_built(tmp_path / "x", {"report.md": b"v2"}))
    out = OutputFolder(root, force=True)
    out.replace_with(_built(tmp_path / "y", {"report.md": b"v2"}))
    assert _contents(root, before) == before
    assert (root / "report.md").read_bytes() == b"v2" and not (root / "old.png").exists()
    found = survey(root)
    assert sorted(found.files) == ["report.md"] and found.foreign == ["notes.txt", "thesis/"]


def test_replace_with_refuses_before_changing_anything_when_a_name_is_taken(tmp_path):
    root = tmp_path / "report"
    before = _user_files(root)
    (root / "metrics.json").write_bytes(b"{\"mine\": 1}")
    with pytest.raises(ConfigError, match="metrics.json, not written by the workbench"):
        OutputFolder(root, force=True).replace_with(
            _built(tmp_path, {"metrics.json": b"{}", "report.md": b"r"}))
    assert _contents(root, [*before, "metrics.json"]) == {**before,
                                                          "metrics.json": b"{\"mine\": 1}"}
    assert sorted(p.name for p in root.iterdir()) == ["metrics.json", "notes.txt", "thesis"]


def test_an_interrupted_write_leaves_every_file_of_the_workbench_listed(tmp_path, monkeypatch):
    out = OutputFolder(tmp_path)
    out.write_bytes("a.bin", b"first")
    calls = []

    def interrupted_save(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:          # after the file is renamed into place, before the tidy-up
            raise KeyboardInterrupt
        return original(*args, **kwargs)

    original = out._save
    monkeypatch.setattr(out, "_save", interrupted_save)
    with pytest.raises(KeyboardInterrupt):
        out.write_bytes("a.bin", b"second")
    assert (tmp_path / "a.bin").read_bytes() == b"second"
    assert survey(tmp_path).foreign == []


def test_move_renames_its_own_entries_and_keeps_them_listed(tmp_path):
    out = OutputFolder(tmp_path)
    out.write_bytes(".stage/parts/p1", b"1")
    out.write_bytes("parts/p0", b"0")
    out.move(".stage/parts", "parts")
    found = survey(tmp_path)
    assert sorted(found.files) == ["parts/p1"] and found.foreign == []
    with pytest.raises(ConfigError, match="not the workbench's to move"):
        out.move("nothing", "x")


def test_a_file_named_like_a_temporary_is_foreign_and_survives_a_replacement(tmp_path):
    root = tmp_path / "report"
    OutputFolder(root).replace_with(_built(tmp_path, {"report.md": b"v1"}))
    lookalike = root / ".notes.1-abcdef.tmp"     # a user's file with a writer's temporary name
    lookalike.write_bytes(b"mine")
    assert survey(root).foreign == [".notes.1-abcdef.tmp"]
    OutputFolder(root, force=True).replace_with(_built(tmp_path / "y", {"report.md": b"v2"}))
    assert lookalike.read_bytes() == b"mine" and (root / "report.md").read_bytes() == b"v2"
