"""Writing output files atomically: a temporary file beside the target, then a rename.

An interrupted write leaves the previous file (or none), never a partial one. The workbench
writes only regular files: a target that exists and is a device, a folder or a socket is
refused, with or without ``--force``; a target that is a symbolic link is written through (the
file it points to is replaced, the link stays).

Temporary names carry the writer's process id (``.NAME.<pid>-<token>.tmp``), so that the
leftovers of a killed writer can be told from the files of one still running:
:func:`remove_stale_temporaries` deletes those whose process is gone.
"""

from __future__ import annotations

import os
import re
import secrets
import shutil
import stat
from contextlib import contextmanager
from pathlib import Path

from safeio.errors import ConfigError

_TEMPORARY = re.compile(r"^\..+\.(?P<pid>\d+)-[0-9a-f]+\.tmp$")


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
    except PermissionError:   # another user's process
        return True
    return True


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
            raise ConfigError(field, "is a symbolic link to a folder that does not exist", str(path))
        path = resolved
    if path.exists() and not stat.S_ISREG(path.stat().st_mode):
        kind = "a folder" if path.is_dir() else "not a regular file (a device, a socket or a pipe)"
        raise ConfigError(field, f"is {kind}; the workbench writes only regular files", str(path))
    return path


@contextmanager
def atomic_open(path, mode: str = "wb", *, encoding: str | None = None, newline: str | None = None,
                fsync: bool = False, field: str = "out"):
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
