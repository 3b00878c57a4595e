"""safeio.files readers: only regular files are read, up to a stated size, and nothing blocks."""

from __future__ import annotations

import os
import socket

import pytest

from safeio.errors import ConfigError
from safeio.files import (open_regular_file, read_regular_bytes, read_regular_text,
                          require_regular_file)
from tests.hang_guard import no_hang


def _fifo(folder):
    path = folder / "pipe"
    os.mkfifo(path)
    return path


def _socket(folder):
    path = folder / "sock"
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    server.bind(str(path))
    server.close()  # the socket file stays
    return path


def _folder(folder):
    return folder


def _missing(folder):
    return folder / "nothing.npz"


def _link_to_zero(folder):
    link = folder / "zero.npz"
    link.symlink_to("/dev/zero")
    return link


NOT_REGULAR = [
    ("fifo", _fifo, "is a named pipe"),
    ("dev-zero", lambda folder: "/dev/zero", "is a device"),
    ("dev-urandom", lambda folder: "/dev/urandom", "is a device"),
    ("link-to-device", _link_to_zero, "is a device"),
    ("folder", _folder, "is a folder"),
    ("socket", _socket, "is a socket"),
    ("missing", _missing, "does not exist"),
]

READERS = [
    ("require", lambda path: require_regular_file(path, "--system")),
    ("open", lambda path: open_regular_file(path, "--system", max_bytes=10).close()),
    ("bytes", lambda path: read_regular_bytes(path, 10, "--system")),
    ("text", lambda path: read_regular_text(path, 10, "--system")),
]


@pytest.mark.parametrize("reader", [r for _, r in READERS], ids=[n for n, _ in READERS])
@pytest.mark.parametrize("make, message", [(m, msg) for _, m, msg in NOT_REGULAR],
                         ids=[n for n, _, _ in NOT_REGULAR])
def test_anything_but_a_regular_file_is_one_line_naming_the_field(tmp_path, make, message,
                                                                  reader):
    path = make(tmp_path)
    with no_hang(), pytest.raises(ConfigError) as caught:
        reader(path)
    text = str(caught.value)
    assert text.startswith("--system: ") and message in text and "\n" not in text


def test_a_regular_file_is_read_whole_and_its_handle_reads_in_blocking_mode(tmp_path):
    path = tmp_path / "a.txt"
    path.write_bytes("héllo".encode())
    assert read_regular_bytes(path, 6, "f") == "héllo".encode()
    assert read_regular_text(path, 6, "f") == "héllo"
    with open_regular_file(path, "f") as handle:
        assert os.get_blocking(handle.fileno())
        assert handle.read() == "héllo".encode()


@pytest.mark.parametrize("limit, accepted", [(5, False), (6, True), (7, True)])
def test_the_size_limit_is_inclusive(tmp_path, limit, accepted):
    path = tmp_path / "six.bin"
    path.write_bytes(b"x" * 6)
    if accepted:
        assert read_regular_bytes(path, limit, "f") == b"x" * 6
    else:
        with pytest.raises(ConfigError, match=f"f: is 6 bytes, more than the {limit} bytes"):
            read_regular_bytes(path, limit, "f")


def test_text_that_does_not_decode_is_one_line(tmp_path):
    path = tmp_path / "bin.toml"
    path.write_bytes(b"a = 1\n\xff\xfe")
    with pytest.raises(ConfigError, match=r"config: is not utf-8 text \(byte 6"):
        read_regular_text(path, 100, "config")

