"""The manifest of an output folder: which of its files and folders the workbench made.

The manifest (:data:`MANIFEST`, in the folder it describes) lists the workbench's version, each
folder it made and each file's relative path, size and SHA-256. :func:`survey` sorts what a
folder holds into the workbench's own entries (listed, unchanged) and foreign ones (the rule
that uses it is in :mod:`safeio.output_folder`).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import stat
from dataclasses import dataclass
from dataclasses import field as dataclass_field
from importlib import metadata
from pathlib import Path, PurePosixPath

from safeio.errors import ConfigError
from safeio.files import atomic_open, open_regular_file, read_regular_text

#: the manifest's file name, in the folder it describes
MANIFEST = ".hmv-manifest.json"
#: the largest manifest read [bytes]
MAX_MANIFEST_BYTES = 16 * 2**20
_FORMAT = "hmv-workbench output folder manifest"


def _version() -> str | None:
    try:
        return metadata.version("hmv-workbench")
    except metadata.PackageNotFoundError:
        return None


def sha256_of(path) -> str:
    """The SHA-256 of a regular file's content, in hexadecimal.

    Parameters
    ----------
    path : str or path-like
        The file.

    Returns
    -------
    str
        64 hexadecimal digits.

    Raises
    ------
    ConfigError
        When ``path`` is not a regular file (:func:`safeio.files.open_regular_file`).
    """
    digest = hashlib.sha256()
    with open_regular_file(path, "file") as handle:
        for block in iter(lambda: handle.read(2**20), b""):
            digest.update(block)
    return digest.hexdigest()


@dataclass(frozen=True)
class Entry:
    """One file of the workbench, as its manifest lists it.

    Parameters
    ----------
    path : str
        Relative path inside the folder, ``/``-separated.
    size : int
        Its size [bytes].
    sha256 : str
        The SHA-256 of its content, hexadecimal.
    """

    path: str
    size: int
    sha256: str


def _relative(path: str) -> str | None:
    """``path`` if it is a clean relative path (no ``..``, not absolute), else None."""
    if not isinstance(path, str) or not path or "\\" in path or "\x00" in path:
        return None
    pure = PurePosixPath(path)
    if pure.is_absolute() or any(part in ("", ".", "..") for part in path.split("/")):
        return None
    return str(pure)


def _parse_manifest(text: str) -> tuple[dict[str, list[Entry]], set[str]] | None:
    """The files and folders a manifest lists, or None when it is not a manifest of ours."""
    try:
        data = json.loads(text)
    except (json.JSONDecodeError, RecursionError):
        return None
    if not isinstance(data, dict) or data.get("format") != _FORMAT:
        return None
    files, folders = data.get("files"), data.get("folders")
    if not isinstance(files, list) or not isinstance(folders, list):
        return None
    listed: dict[str, list[Entry]] = {}
    for item in files:
        if not isinstance(item, dict):
            return None
        path, size, digest = _relative(item.get("path")), item.get("size"), item.get("sha256")
        if (
            path is None
            or type(size) is not int
            or size < 0
            or not isinstance(digest, str)
            or not re.fullmatch(r"[0-9a-f]{64}", digest)
        ):
            return None
        listed.setdefault(path, []).append(Entry(path, size, digest))
    made = {_relative(f) for f in folders}
    if None in made:
        return None
    return listed, made


@dataclass
class Survey:
    """What a folder holds, split into the workbench's entries and foreign ones.

    Attributes
    ----------
    root : Path
        The folder.
    files : dict
        Relative path -> :class:`Entry` of each file on disk that its manifest lists with this
        size and hash.
    folders : set of str
        Relative paths of the folders on disk that the manifest lists.
    foreign : list of str
        Relative paths of everything else (a folder with a trailing ``/``), sorted; the manifest
        itself when it is not one the workbench wrote.
    """

    root: Path
    files: dict[str, Entry] = dataclass_field(default_factory=dict)
    folders: set[str] = dataclass_field(default_factory=set)
    foreign: list[str] = dataclass_field(default_factory=list)

    def blocks(self, path: str) -> bool:
        """Whether a foreign entry stands where the workbench would write file ``path``.

        Parameters
        ----------
        path : str
            Relative path of a file to be written.

        Returns
        -------
        bool
            True when ``path`` itself, or a folder on its way, is foreign.
        """
        parts = path.split("/")
        prefixes = ["/".join(parts[:i]) for i in range(1, len(parts) + 1)]
        taken = set(self.foreign)
        return any(p in taken or p + "/" in taken for p in prefixes)


def survey(root, field: str = "out") -> Survey:
    """Sort what ``root`` holds into the workbench's own entries and foreign ones.

    Parameters
    ----------
    root : str or path-like
        The folder (a missing one holds nothing).
    field : str, optional
        The option the errors name.

    Returns
    -------
    Survey
        The folder's entries (a temporary file of a writer is foreign like any other entry the
        manifest does not list: it is never deleted by a replacement).

    Raises
    ------
    ConfigError
        On ``field`` when ``root`` exists and is not a folder, or cannot be listed.
    """
    root = Path(root)
    found = Survey(root)
    if not root.exists() and not root.is_symlink():
        return found
    if not root.is_dir():
        raise ConfigError(field, "is not a folder", str(root))
    listed: dict[str, list[Entry]] = {}
    made: set[str] = set()
    manifest = root / MANIFEST
    if manifest.exists() or manifest.is_symlink():
        parsed = None
        if manifest.is_file() and not manifest.is_symlink():
            try:
                parsed = _parse_manifest(read_regular_text(manifest, MAX_MANIFEST_BYTES, field))
            except ConfigError:
                parsed = None
        if parsed is None:
            found.foreign.append(MANIFEST)
        else:
            listed, made = parsed

    def visit(folder: Path, prefix: str) -> None:
        try:
            children = sorted(os.scandir(folder), key=lambda e: e.name)
        except OSError as error:
            raise ConfigError(field, f"cannot be listed ({error.strerror})", str(folder)) from None
        for child in children:
            rel = prefix + child.name
            if rel == MANIFEST:
                continue
            mode = child.stat(follow_symlinks=False).st_mode
            if stat.S_ISDIR(mode):
                if rel in made:
                    found.folders.add(rel)
                    visit(Path(child.path), rel + "/")
                else:
                    found.foreign.append(rel + "/")
            elif stat.S_ISREG(mode) and rel in listed:
                size = child.stat(follow_symlinks=False).st_size
                candidates = [e for e in listed[rel] if e.size == size]
                digest = sha256_of(child.path) if candidates else None
                match = next((e for e in candidates if e.sha256 == digest), None)
                if match is None:
                    found.foreign.append(rel)
                else:
                    found.files[rel] = match
            else:
                found.foreign.append(rel)

    visit(root, "")
    found.foreign.sort()
    return found


def write_manifest(folder: Path, files: list[Entry], folders: set[str]) -> None:
    """Write the manifest of ``folder``, atomically.

    Parameters
    ----------
    folder : Path
        The folder it describes (it is written into it).
    files : list of Entry
        The workbench's files; a path listed twice is accepted in either version.
    folders : set of str
        Relative paths of the workbench's folders.
    """
    data = {
        "format": _FORMAT,
        "workbench_version": _version(),
        "folders": sorted(folders),
        "files": [
            {"path": e.path, "size": e.size, "sha256": e.sha256}
            for e in sorted(files, key=lambda e: (e.path, e.sha256))
        ],
    }
    with atomic_open(folder / MANIFEST, "w", encoding="utf-8") as handle:
        handle.write(json.dumps(data, indent=1) + "\n")


def tree_of(folder: Path) -> tuple[list[Entry], set[str]]:
    """Every file (with its size and hash) and folder under ``folder``.

    Parameters
    ----------
    folder : Path
        A folder the workbench built (its manifest, if any, is left out).

    Returns
    -------
    files : list of Entry
        Its files.
    folders : set of str
        Relative paths of its folders.
    """
    files, folders = [], set()
    for path in sorted(folder.rglob("*")):
        rel = path.relative_to(folder).as_posix()
        if rel == MANIFEST:
            continue
        if path.is_dir() and not path.is_symlink():
            folders.add(rel)
        else:
            files.append(Entry(rel, path.stat().st_size, sha256_of(path)))
    return files, folders
