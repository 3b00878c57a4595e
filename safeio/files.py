"""Writing output files atomically: a temporary file beside the target, then a rename.

An interrupted write leaves the previous file (or none), never a partial one.
"""

from __future__ import annotations

import os
import secrets
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_open(path, mode: str = "wb", *, encoding: str | None = None, newline: str | None = None,
                fsync: bool = False):
    """Open a temporary file beside ``path``; on a clean exit rename it to ``path``.

    Parameters
    ----------
    path : path-like
        Target; parent folders are created.
    mode : {"wb", "w"}
        Binary or text.
    encoding, newline : str, optional
        As for :func:`open` (text mode).
    fsync : bool
        Flush to disk before the rename (for caches read by other processes).

    Notes
    -----
    The temporary file is a new file (mode ``x``) with the umask's permissions,
    those of a direct write, and it is created before the ``try``: a failed
    creation never removes another writer's file.
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"mode must be 'wb' or 'w' (got {mode!r})")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(6)}.tmp")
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
