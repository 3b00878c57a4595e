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
    with atomic_open(path, "w", encoding="utf-8") as fh:
        fh.write(json.dumps(_clean(data), indent=2, allow_nan=False) + "\n")


def write_csv(path: Path, data) -> None:
    """Every leaf number of ``data`` as a row ``key, value, unit``."""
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
    """TOML of a configuration (None values, which TOML cannot hold, are left out)."""
    with atomic_open(path, "w", encoding="utf-8") as fh:
        fh.write(tomli_w.dumps(_drop_none(_clean(data))))


def check_target(target, *, force: bool = False) -> Path:
    """``target`` as a Path if a report may be written there, else a ConfigError on ``--out``.

    Allowed: a missing path, an empty folder, a report folder (holds
    :data:`MARKER`), or anything but a file with ``force``. A symbolic link is followed: the
    folder it points to is the report folder, and the link stays.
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
