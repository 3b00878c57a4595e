"""safeio.files.atomic_open: all or nothing, permissions of a direct write."""

import os
import stat
import subprocess

import pytest

from safeio.errors import ConfigError
from safeio.files import atomic_open, remove_stale_temporaries, temporary_name, umask_mode


def test_interrupted_write_keeps_the_previous_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with pytest.raises(KeyboardInterrupt):
        with atomic_open(target, "w") as fh:
            fh.write("new, half")
            raise KeyboardInterrupt
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def test_clean_write_replaces_with_the_permissions_of_a_direct_write(tmp_path):
    direct = tmp_path / "direct.bin"
    direct.write_bytes(b"x")
    target = tmp_path / "sub" / "atomic.bin"
    with atomic_open(target, fsync=True) as fh:
        fh.write(b"\x00\x01")
    assert target.read_bytes() == b"\x00\x01"
    assert os.stat(target).st_mode == os.stat(direct).st_mode


def test_only_write_modes(tmp_path):
    with pytest.raises(ValueError, match="mode"):
        with atomic_open(tmp_path / "f", "a"):
            pass


@pytest.mark.parametrize("device", ["/dev/null", "/dev/full"])
def test_a_device_is_never_replaced(device):
    before = os.stat(device)
    with pytest.raises(ConfigError, match="out: is not a regular file"):
        with atomic_open(device, "w") as fh:
            fh.write("x")
    after = os.stat(device)
    assert stat.S_ISCHR(after.st_mode) and after.st_ino == before.st_ino


def test_a_folder_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="result: is a folder"):
        with atomic_open(tmp_path, "w", field="result"):
            pass


def test_a_symbolic_link_is_written_through(tmp_path):
    real = tmp_path / "real.txt"
    real.write_text("old")
    link = tmp_path / "link.txt"
    link.symlink_to(real)
    with atomic_open(link, "w") as fh:
        fh.write("new")
    assert link.is_symlink() and real.read_text() == "new"


def test_stale_temporaries_of_dead_writers_are_removed(tmp_path):
    child = subprocess.Popen(["true"])   # a writer that has exited: its pid names no process
    child.wait()
    stale_file = tmp_path / f".part-000001.parquet.{child.pid}-abcdef.tmp"
    stale_dir = tmp_path / f".paper.{child.pid}-012345.tmp"
    mine = tmp_path / temporary_name("result.npz")
    user = tmp_path / ".notes.tmp"
    for path in (stale_file, mine, user):
        path.write_text("x")
    stale_dir.mkdir()
    (stale_dir / "fig.png").write_text("x")
    removed = remove_stale_temporaries(tmp_path)
    assert sorted(removed) == sorted([stale_file, stale_dir])
    assert mine.exists() and user.exists()   # a live writer's, and a file the workbench did not name


def test_umask_mode_is_what_a_new_folder_gets(tmp_path):
    (tmp_path / "made").mkdir()
    assert stat.S_IMODE(os.stat(tmp_path / "made").st_mode) == umask_mode("dir")
