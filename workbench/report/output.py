"""Writing a report folder atomically, and the files in it besides figures."""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
from contextlib import contextmanager
from pathlib import Path

import tomli_w

from safeio.errors import ConfigError
from safeio.files import atomic_open, remove_stale_temporaries, temporary_name, umask_mode
from workbench.report.document import flatten, unit_of

#: a folder holding this file is a report folder and may be regenerated in place
MARKER = "metrics.json"


def _clean(value):
    """JSON/TOML-safe value: inf and NaN become None (null), numpy scalars plain floats."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json(path: Path, data) -> None:
    """Write ``data`` as indented JSON, atomically (inf and NaN as null, numpy scalars as numbers).

    Parameters
    ----------
    path : Path
        The file written (replaced whole, never left half-written).
    data : object
        Nested dicts, lists and tuples of str, numbers, bool and None (``metrics.json``).

    Raises
    ------
    ConfigError
        When ``path`` exists and is not a regular file (:func:`safeio.files.atomic_open`).
    """
    with atomic_open(path, "w", encoding="utf-8") as fh:
        fh.write(json.dumps(_clean(data), indent=2, allow_nan=False) + "\n")


def write_csv(path: Path, data) -> None:
    """Every leaf number of ``data`` as a row ``key, value, unit``.

    Parameters
    ----------
    path : Path
        The CSV file written, atomically.
    data : object
        Nested dicts and lists (``metrics.json``'s content); its leaves by
        :func:`~workbench.report.document.flatten`, inf and NaN as None.

    Raises
    ------
    ConfigError
        When ``path`` exists and is not a regular file (:func:`safeio.files.atomic_open`).

    Notes
    -----
    A header row ``key, value, unit``, then one row per leaf that is a number, a bool or None
    (None as an empty value; text and lists of numbers are left out), the unit by
    :func:`~workbench.report.document.unit_of`.
    """
    with atomic_open(path, "w", encoding="utf-8", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["key", "value", "unit"])
        for key, value in flatten(_clean(data)):
            if isinstance(value, bool) or value is None or isinstance(value, (int, float)):
                w.writerow([key, "" if value is None else value, unit_of(key)])


def _drop_none(value):
    if isinstance(value, dict):
        return {k: _drop_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        return [_drop_none(v) for v in value if v is not None]
    return value


def write_toml(path: Path, data: dict) -> None:
    """TOML of a configuration (None values, which TOML cannot hold, are left out).

    Parameters
    ----------
    path : Path
        The TOML file written, atomically (``config.toml``).
    data : dict
        The configuration's tables (``scenario``, ``controllers``, ``report``); inf and NaN are
        left out as None.

    Raises
    ------
    ConfigError
        When ``path`` exists and is not a regular file (:func:`safeio.files.atomic_open`).
    """
    with atomic_open(path, "w", encoding="utf-8") as fh:
        fh.write(tomli_w.dumps(_drop_none(_clean(data))))


def check_target(target, *, force: bool = False) -> Path:
    """``target`` as a Path if a report may be written there, else a ConfigError on ``--out``.

    Allowed: a missing path, an empty folder, a report folder (holds
    :data:`MARKER`), or anything but a file with ``force``. A symbolic link is followed: the
    folder it points to is the report folder, and the link stays.

    Parameters
    ----------
    target : str or Path
        The report folder asked for (``--out``).
    force : bool
        Allow replacing a folder that is not a report folder (``--force``).

    Returns
    -------
    Path
        ``target``, or the folder its symbolic link points to.

    Raises
    ------
    ConfigError
        On ``--out``: a file, a symbolic link into a folder that does not exist, or (without
        ``force``) a non-empty folder that is not a report folder.
    """
    target = Path(target)
    if target.is_symlink():
        resolved = Path(os.path.realpath(target))
        if not resolved.parent.is_dir():
            raise ConfigError("--out", "is a symbolic link into a folder that does not exist", str(target))
        target = resolved
    if target.is_file() or (target.exists() and not target.is_dir()):
        raise ConfigError("--out", "is a file; a report is a folder", str(target))
    if target.is_dir() and not (target / MARKER).is_file() and not force and any(target.iterdir()):
        raise ConfigError("--out", "exists and is not a report folder; use --force to replace it", str(target))
    return target


@contextmanager
def atomic_folder(target: Path, *, force: bool = False):
    """Build a folder under a temporary name, then swap it in place of ``target``.

    An interrupted build leaves ``target`` untouched. An existing ``target`` is
    replaced only if it is a report folder (holds :data:`MARKER`) or ``force``. The new folder
    has the permissions the umask gives a new folder; the temporary folders of builds that were
    killed are removed first.

    Parameters
    ----------
    target : Path
        The report folder (:func:`check_target`); its parent is created if missing.
    force : bool
        Replace ``target`` even if it is not a report folder.

    Yields
    ------
    Path
        The temporary folder to fill, beside ``target``; swapped in place of it when the block ends
        without an exception, removed when it raises.

    Raises
    ------
    ConfigError
        When ``target`` may not be written (:func:`check_target`).
    """
    target = check_target(target, force=force)
    target.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(target.parent)
    tmp = target.parent / temporary_name(target.name)
    tmp.mkdir(mode=0o700)
    os.chmod(tmp, umask_mode("dir"))
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = target.parent / temporary_name(f"{target.name}.old")
    try:
        if target.exists():
            os.replace(target, old)
        os.replace(tmp, target)
    except BaseException:  # interrupted between the two renames: put the previous folder back
        if old.exists() and not target.exists():
            os.replace(old, target)
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    shutil.rmtree(old, ignore_errors=True)
