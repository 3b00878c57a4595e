"""Reading only regular files, and writing output files atomically.

Every reader of the workbench opens its input through :func:`open_regular_file` (or
:func:`read_regular_bytes`, :func:`read_regular_text`): a named pipe, a device such as
``/dev/zero``, a folder or a socket is refused with one line, before a byte is read, and a
file larger than the reader's stated limit is refused by its size. The open itself cannot
block on a pipe (``O_NONBLOCK``), and the opened descriptor is checked again (``fstat``), so a
file swapped for a pipe between the check and the open is refused too.

Writes go to a temporary file beside the target, then a rename.

An interrupted write leaves the previous file (or none), never a partial one. The workbench
writes only regular files: a target that exists and is a device, a folder or a socket is
refused, with or without ``--force``; a target that is a symbolic link is written through (the
file it points to is replaced, the link stays).

Temporary names carry the writer's process id (``.NAME.<pid>-<token>.tmp``), so that the
leftovers of a killed writer can be told from the files of one still running:
:func:`remove_stale_temporaries` deletes those whose process is gone.
"""

from __future__ import annotations

import fcntl
import os
import re
import secrets
import shutil
import stat
from contextlib import contextmanager
from pathlib import Path

from safeio.errors import ConfigError

_TEMPORARY = re.compile(r"^\..+\.(?P<pid>\d+)-[0-9a-f]+\.tmp$")


def _kind_of(mode: int) -> str:
    """What a file that is not a regular file is, in words."""
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a named pipe (FIFO)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _not_regular(what: str, mode: int, path) -> ConfigError:
    return ConfigError(
        what, f"is {_kind_of(mode)}; the workbench reads only regular files", str(path)
    )


def _os_error(what: str, error: OSError, path) -> ConfigError:
    if isinstance(error, FileNotFoundError):
        return ConfigError(what, "does not exist", str(path))
    if isinstance(error, PermissionError):
        return ConfigError(what, "cannot be read (permission denied)", str(path))
    return ConfigError(what, f"cannot be read ({error.strerror or error})", str(path))


def require_regular_file(path, what: str) -> Path:
    """``path`` as a Path if it names a regular file (through a symbolic link), else one line.

    Parameters
    ----------
    path : str or path-like
        The file to be read.
    what : str
        The option or field the error names (``"--system"``, ``"config"``).

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    ConfigError
        On ``what`` when ``path`` does not exist, cannot be looked at, or is a folder, a named
        pipe, a device or a socket.
    """
    path = Path(path)
    try:
        mode = os.stat(path).st_mode
    except OSError as error:
        raise _os_error(what, error, path) from None
    if not stat.S_ISREG(mode):
        raise _not_regular(what, mode, path)
    return path


def _too_large(what: str, size: int, max_bytes: int, path) -> ConfigError:
    return ConfigError(
        what,
        f"is {size} bytes, more than the {max_bytes} bytes (at most) this file may hold",
        str(path),
    )


def open_regular_file(path, what: str, *, max_bytes: int | None = None):
    """Open ``path`` for binary reading only if it is a regular file of at most ``max_bytes``.

    Parameters
    ----------
    path : str or path-like
        The file to read.
    what : str
        The option or field the error names.
    max_bytes : int, optional
        The largest size accepted [bytes]; None for no limit on the size.

    Returns
    -------
    io.BufferedReader
        The open file (blocking reads), positioned at its start; the caller closes it.

    Raises
    ------
    ConfigError
        On ``what``: as :func:`require_regular_file`, or the file holds more than ``max_bytes``.

    Notes
    -----
    The path is looked at first (``stat``), then opened with ``O_NONBLOCK`` (an open of a named
    pipe with no writer would otherwise wait for one), then the open descriptor is looked at
    again (``fstat``): what is read is what was checked.
    """
    path = require_regular_file(path, what)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as error:
        raise _os_error(what, error, path) from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise _not_regular(what, info.st_mode, path)
        if max_bytes is not None and info.st_size > max_bytes:
            raise _too_large(what, info.st_size, max_bytes, path)
        flags = fcntl.fcntl(fd, fcntl.F_GETFL)
        fcntl.fcntl(fd, fcntl.F_SETFL, flags & ~os.O_NONBLOCK)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_regular_bytes(path, max_bytes: int, what: str) -> bytes:
    """The content of ``path`` if it is a regular file of at most ``max_bytes``.

    Parameters
    ----------
    path : str or path-like
        The file to read.
    max_bytes : int
        The largest size accepted [bytes]; a file that grows past it while read is refused too.
    what : str
        The option or field the error names.

    Returns
    -------
    bytes
        The whole file.

    Raises
    ------
    ConfigError
        On ``what``: as :func:`open_regular_file`.
    """
    with open_regular_file(path, what, max_bytes=max_bytes) as handle:
        try:
            data = handle.read(max_bytes + 1)
        except OSError as error:
            raise _os_error(what, error, path) from None
    if len(data) > max_bytes:
        raise _too_large(what, len(data), max_bytes, path)
    return data


def read_regular_text(path, max_bytes: int, what: str, encoding: str = "utf-8") -> str:
    """The text of ``path`` if it is a regular file of at most ``max_bytes`` in ``encoding``.

    Parameters
    ----------
    path : str or path-like
        The file to read.
    max_bytes : int
        The largest size accepted [bytes].
    what : str
        The option or field the error names.
    encoding : str, optional
        The text's encoding.

    Returns
    -------
    str
        The whole file, decoded.

    Raises
    ------
    ConfigError
        On ``what``: as :func:`read_regular_bytes`, or the bytes are not text in ``encoding``.
    """
    data = read_regular_bytes(path, max_bytes, what)
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as error:
        raise ConfigError(
            what, f"is not {encoding} text (byte {error.start} cannot be decoded)", str(path)
        ) from None


def temporary_name(name: str) -> str:
    """The name of a temporary file or folder for ``name``: ``.NAME.<pid>-<token>.tmp``.

    Parameters
    ----------
    name : str
        The final file or folder name.

    Returns
    -------
    str
        A hidden name carrying this process's id (so that a later run can tell it is stale).
    """
    return f".{name}.{os.getpid()}-{secrets.token_hex(6)}.tmp"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def is_temporary_name(name: str) -> bool:
    """Whether ``name`` is the name of a writer's temporary file (:func:`temporary_name`).

    Parameters
    ----------
    name : str
        A file name (no folder).

    Returns
    -------
    bool
    """
    return _TEMPORARY.match(name) is not None


def remove_stale_temporaries(folder) -> list[Path]:
    """Delete the temporary files and folders in ``folder`` whose writer process is gone.

    Parameters
    ----------
    folder : str or path-like
        The folder to clean (a missing folder holds nothing).

    Returns
    -------
    list of Path
        What was removed.
    """
    folder = Path(folder)
    removed = []
    if not folder.is_dir():
        return removed
    for entry in folder.iterdir():
        match = _TEMPORARY.match(entry.name)
        if match is None or _alive(int(match["pid"])):
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry, ignore_errors=True)
        else:
            entry.unlink(missing_ok=True)
        removed.append(entry)
    return removed


def writable_target(path, field: str = "out") -> Path:
    """The file a write to ``path`` replaces: ``path``, or the file its symbolic link points to.

    Parameters
    ----------
    path : str or path-like
        The file to be written.
    field : str, optional
        The option or field the error names.

    Returns
    -------
    pathlib.Path
        The path that will be replaced.

    Raises
    ------
    ConfigError
        On ``field`` when the target exists and is not a regular file (a device such as
        ``/dev/null``, a folder, a socket), or is a link to nothing.
    """
    path = Path(path)
    if path.is_symlink():
        resolved = Path(os.path.realpath(path))
        if not resolved.exists() and not resolved.parent.is_dir():
            raise ConfigError(
                field, "is a symbolic link to a folder that does not exist", str(path)
            )
        path = resolved
    if path.exists() and not stat.S_ISREG(path.stat().st_mode):
        kind = "a folder" if path.is_dir() else "not a regular file (a device, a socket or a pipe)"
        raise ConfigError(field, f"is {kind}; the workbench writes only regular files", str(path))
    return path


@contextmanager
def atomic_open(
    path,
    mode: str = "wb",
    *,
    encoding: str | None = None,
    newline: str | None = None,
    fsync: bool = False,
    field: str = "out",
):
    """Open a temporary file beside ``path``; on a clean exit rename it to ``path``.

    Parameters
    ----------
    path : path-like
        Target; parent folders are created. Through a symbolic link, the file it points to.
    mode : {"wb", "w"}
        Binary or text.
    encoding, newline : str, optional
        As for :func:`open` (text mode).
    fsync : bool
        Flush to disk before the rename (for caches read by other processes).
    field : str
        The name a refused target is reported under.

    Raises
    ------
    ConfigError
        When ``path`` exists and is not a regular file (:func:`writable_target`).

    Notes
    -----
    The temporary file is a new file (mode ``x``) with the umask's permissions,
    those of a direct write, and it is created before the ``try``: a failed
    creation never removes another writer's file.
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"mode must be 'wb' or 'w' (got {mode!r})")
    path = writable_target(path, field)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(temporary_name(path.name))
    handle = open(tmp, mode.replace("w", "x"), encoding=encoding, newline=newline)  # noqa: SIM115
    try:
        with handle:
            yield handle
            if fsync:
                handle.flush()
                os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def umask_mode(kind: str = "dir") -> int:
    """The permissions the umask gives a new folder (``"dir"``) or file (``"file"``).

    Parameters
    ----------
    kind : {"dir", "file"}, optional
        A folder (0o777 before the umask) or a file (0o666).

    Returns
    -------
    int
        The mode bits.
    """
    mask = os.umask(0)
    os.umask(mask)
    return (0o777 if kind == "dir" else 0o666) & ~mask
