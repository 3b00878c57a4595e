"""``python -m workbench export c``: the written folder, and bad input as one line with status 2."""

from __future__ import annotations

import json
import os
import re

import pytest

from safeio.manifest import MANIFEST
from workbench import cli
from workbench.export_c.build import find_compiler

EXPORTED = "pd, esoft, ptadp, lpv_ref9, lqr, pdlf, lti_gains, lti_systems, lpv_of"


def one_error_line(capsys, argv) -> str:
    """Run ``argv``; assert status 2 and a single ``error:`` line on stderr; return that line."""
    status = cli.main(argv)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert status == 2, (argv, err)
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    return lines[0]


def test_export_writes_the_three_files_and_lists_them_in_the_manifest(tmp_path, capsys):
    out = tmp_path / "pd_c"
    assert cli.main(["export", "c", "--controller", "pd", "--out", str(out)]) == 0
    assert "wrote pd_params.h, pd.h, pd.c" in capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [MANIFEST, "pd.c", "pd.h", "pd_params.h"]
    )
    listed = {entry["path"] for entry in json.loads((out / MANIFEST).read_text())["files"]}
    assert listed == {"pd.c", "pd.h", "pd_params.h"}
    # the folder is the workbench's own: exported again, its files are replaced
    (out / "pd.c").unlink()
    assert cli.main(["export", "c", "--controller", "pd", "--out", str(out)]) == 0
    assert (out / "pd.c").exists()


@pytest.mark.skipif(find_compiler() is None, reason="no C compiler on this machine (set CC)")
def test_export_check_compiles_the_written_files(tmp_path, capsys):
    assert (
        cli.main(["export", "c", "--controller", "pd", "--out", str(tmp_path / "c"), "--check"])
        == 0
    )
    assert "compiled warning-free" in capsys.readouterr().out


def _foreign_folder(tmp_path):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "notes.txt").write_text("not the workbench's")
    return folder


def _foreign_in_place(tmp_path):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "pd.c").write_text("/* my own pd.c */")
    return folder


def _under_a_file(tmp_path):
    (tmp_path / "file").write_text("")
    return tmp_path / "file" / "sub"


def _read_only(tmp_path):
    folder = tmp_path / "locked"
    folder.mkdir()
    folder.chmod(0o500)
    return folder


@pytest.mark.parametrize(
    ("make_out", "extra", "expected"),
    [
        (
            _foreign_folder,
            [],
            "--out: .* holds 1 entry the workbench did not write \\(notes.txt\\)",
        ),
        (_foreign_in_place, ["--force"], "--out: .* holds pd.c, not written by the workbench"),
        (_under_a_file, [], "--out: .*is not a folder|--out: cannot be written"),
        (_read_only, [], "--out: cannot be written"),
    ],
)
def test_a_folder_the_export_may_not_write_is_one_line(tmp_path, capsys, make_out, extra, expected):
    out = make_out(tmp_path)
    if out.name == "locked" and os.geteuid() == 0:
        pytest.skip("root writes into a read-only folder")
    line = one_error_line(capsys, ["export", "c", "--controller", "pd", "--out", str(out), *extra])
    assert re.search(expected, line), line
    if out.name == "mine":  # the foreign files are untouched
        assert sorted(p.name for p in out.iterdir()) in (["notes.txt"], ["pd.c"])


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (
            ["--controller", "nope"],
            f"error: --controller: has no C export; one of {EXPORTED} (got 'nope')",
        ),
        (
            ["--controller", "lti_gains"],  # exported, but it has no default gains
            (
                "error: lti_gains.gains: required: one 3 x 9 gain per region (the keyword "
                "gains=, or gains in the [controllers.<name>] table of a configuration file)"
            ),
        ),
    ],
)
def test_a_controller_without_an_export_is_one_line(tmp_path, capsys, argv, expected):
    line = one_error_line(capsys, ["export", "c", *argv, "--out", str(tmp_path / "c")])
    assert line == expected
    assert not (tmp_path / "c").exists()


def test_a_ptadp_variant_of_the_config_is_exported_with_its_states(tmp_path, capsys):
    config = tmp_path / "variant.toml"
    config.write_text(
        '[controllers.ptadp]\nswitching = "super_twisting"\nmoment_lowpass_hz = 20.0\n'
    )
    out = tmp_path / "c"
    argv = ["export", "c", "--controller", "ptadp", "--config", str(config), "--out", str(out)]
    assert cli.main(argv) == 0
    header = (out / "ptadp_params.h").read_text()
    assert "#define HMV_PTADP_NXC 39" in header  # with the super-twisting z and the low-pass M_f
    assert "#define HMV_PTADP_X_MF 36" in header
