"""safeio.files.atomic_open: all or nothing, permissions of a direct write."""

import os

import pytest

from safeio.files import atomic_open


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
