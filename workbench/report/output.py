"""Writing a report folder atomically, and the files in it besides figures.

A report folder follows the rule of every output folder (:mod:`safeio.output_folder`): it is
written only when missing, empty or the workbench's own (its manifest lists every entry,
unchanged); a folder holding anything else needs ``--force``, and even then only the report's
own files are written, beside the others, and no file of the user is replaced or deleted.
"""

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
from safeio.output_folder import OutputFolder
from workbench.report.document import flatten, unit_of

#: the report's file of every number
MARKER = "metrics.json"
#: the files every report writes (its figures besides), checked before the runs start
REPORT_FILES = ("report.md", "report.html", MARKER, "metrics.csv", "config.toml")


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

    Allowed: a missing path, an empty folder, a folder of the workbench's own (every entry
    listed in its manifest, unchanged), or, with ``force``, a folder holding foreign entries,
    as long as none of them has the name of a report file. A symbolic link is followed: the
    folder it points to is the report folder, and the link stays.

    Parameters
    ----------
    target : str or Path
        The report folder asked for (``--out``).
    force : bool
        Write beside foreign entries (they are kept as they are).

    Returns
    -------
    Path
        ``target``, or the folder its symbolic link points to.

    Raises
    ------
    ConfigError
        On ``--out``: a file, a symbolic link into a folder that does not exist, a folder holding
        foreign entries without ``force``, or one holding a foreign entry named as a report file.
    """
    target = Path(target)
    if target.is_symlink():
        resolved = Path(os.path.realpath(target))
        if not resolved.parent.is_dir():
            raise ConfigError(
                "--out", "is a symbolic link into a folder that does not exist", str(target)
            )
        target = resolved
    if target.is_file() or (target.exists() and not target.is_dir()):
        raise ConfigError("--out", "is a file; a report is a folder", str(target))
    OutputFolder(target, "--out", force=force).check_writable(REPORT_FILES)
    return target


@contextmanager
def atomic_folder(target: Path, *, force: bool = False):
    """Build a folder under a temporary name, then put it in place of ``target``'s own files.

    An interrupted build leaves ``target`` untouched. A folder of the workbench's own is
    swapped whole; beside foreign entries (``force``) only the report's files are moved in and
    the workbench's old files deleted (:meth:`safeio.output_folder.OutputFolder.replace_with`).
    The new folder has the permissions the umask gives a new folder; the temporary folders of
    builds that were killed are removed first.

    Parameters
    ----------
    target : Path
        The report folder (:func:`check_target`); its parent is created if missing.
    force : bool
        Write beside foreign entries in ``target`` (they are kept as they are).

    Yields
    ------
    Path
        The temporary folder to fill, beside ``target``; put in place when the block ends
        without an exception, removed when it raises.

    Raises
    ------
    ConfigError
        When ``target`` may not be written (:func:`check_target`), checked again before the new
        folder is put in place (nothing is changed then).
    """
    target = check_target(target, force=force)
    folder = OutputFolder(target, "--out", force=force)
    target.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(target.parent)
    tmp = target.parent / temporary_name(target.name)
    tmp.mkdir(mode=0o700)
    os.chmod(tmp, umask_mode("dir"))
    try:
        yield tmp
        folder.replace_with(tmp)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
