"""The one rule for every output folder: the workbench replaces only the files it made.

The workbench writes into a folder only if the folder is missing or empty, or if every entry in
it is listed in the folder's manifest (:data:`MANIFEST`), which the workbench writes beside the
files it makes: its version, each folder it made and each file's relative path, size and
SHA-256. Such a folder is the workbench's own, and its files are replaced. Anything else in the
folder is foreign: a file or folder the manifest does not list, a listed file whose content has
changed since (its size or hash differs), a symbolic link, a pipe or a device. A folder holding
foreign entries is refused unless ``force``; with ``force`` the workbench writes its files beside
them and never replaces, moves or deletes one, and a foreign entry standing where the workbench
would write a file (the same name) is refused even then.

Two ways of writing follow the rule: :meth:`OutputFolder.replace_with` swaps in a folder built
elsewhere (a report), and :meth:`OutputFolder.write_bytes`, :meth:`OutputFolder.move` and
:meth:`OutputFolder.remove` change one file at a time (a study's incremental parts). Before a
file is written its new entry is added to the manifest, and the old one is dropped only after the
write, so an interruption at any moment leaves every file of the workbench listed.
"""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

from safeio.errors import ConfigError
from safeio.files import atomic_open, temporary_name
from safeio.manifest import MANIFEST, Entry, Survey, survey, tree_of, write_manifest

__all__ = ["MANIFEST", "OutputFolder", "Survey", "survey"]

_SHOWN = 5


def _shown(paths: list[str]) -> str:
    head = ", ".join(paths[:_SHOWN])
    return head + (f" and {len(paths) - _SHOWN} more" if len(paths) > _SHOWN else "")


class OutputFolder:
    """An output folder the workbench may write into (module docstring).

    Parameters
    ----------
    root : str or path-like
        The folder; created (with its parents) by the first write.
    field : str, optional
        The option the errors name (``"--out"``).
    force : bool, optional
        Accept a folder holding foreign entries; they are left as they are.

    Raises
    ------
    ConfigError
        On ``field``: ``root`` is not a folder, or holds foreign entries and not ``force``.
    """

    def __init__(self, root, field: str = "out", *, force: bool = False):
        self.root = Path(root)
        self.field = field
        self.force = force
        self.survey = self._checked()

    def _checked(self) -> Survey:
        found = survey(self.root, self.field)
        if found.foreign and not self.force:
            count = len(found.foreign)
            raise ConfigError(
                self.field,
                f"{self.root} holds {count} "
                f"{'entry' if count == 1 else 'entries'} the "
                f"workbench did not write ({_shown(found.foreign)}); "
                "use --force to write beside them (they are kept) or "
                "choose another folder",
            )
        return found

    def _refuse_blocked(self, paths) -> None:
        blocked = sorted(p for p in paths if self.survey.blocks(p))
        if blocked or MANIFEST in self.survey.foreign:
            names = blocked or [MANIFEST]
            raise ConfigError(
                self.field,
                f"{self.root} holds {_shown(names)}, not written by the "
                "workbench, where it would write its own; it is never "
                "replaced, even with --force: move it or choose "
                "another folder",
            )

    def _save(self, extra: list[Entry] = ()) -> None:
        files = list(self.survey.files.values()) + list(extra)
        write_manifest(self.root, files, self.survey.folders)

    def check_writable(self, paths) -> None:
        """Refuse, before any work, when a foreign entry stands where a file would be written.

        Parameters
        ----------
        paths : iterable of str
            Relative paths of the files to be written.

        Raises
        ------
        ConfigError
            On the folder's field, naming the foreign entries in the way.
        """
        self._refuse_blocked(list(paths))

    def replace_with(self, built) -> None:
        """Make the folder hold what ``built`` holds, replacing only the workbench's own files.

        Parameters
        ----------
        built : path-like
            A complete folder built beside ``root`` (same file system); it is consumed.

        Raises
        ------
        ConfigError
            When the folder, surveyed again, holds foreign entries and not ``force``, or one
            where a built file goes (then nothing is changed).

        Notes
        -----
        A folder holding only the workbench's entries is swapped whole (two renames, so a reader
        sees the old folder or the new one). Beside foreign entries, the built files are moved
        in one by one, then the workbench's files that the new build lacks are deleted; the
        manifest lists old and new versions while this happens.
        """
        built = Path(built)
        files, folders = tree_of(built)
        self.survey = self._checked()
        self._refuse_blocked([e.path for e in files] + sorted(folders))
        write_manifest(built, files, folders)
        if not self.survey.foreign:
            self._swap(built)
            return
        self.root.mkdir(parents=True, exist_ok=True)
        self.survey.folders |= folders
        self._save(extra=files)
        for rel in sorted(folders):
            (self.root / rel).mkdir(exist_ok=True)
        for entry in files:
            os.replace(built / entry.path, self.root / entry.path)
        kept = {e.path for e in files}
        for rel in self.survey.files:
            if rel not in kept:
                (self.root / rel).unlink(missing_ok=True)
        for rel in sorted(self.survey.folders - folders, reverse=True):
            try:
                (self.root / rel).rmdir()
            except OSError:  # holds entries that are not the workbench's
                folders.add(rel)
        self.survey.files = {e.path: e for e in files}
        self.survey.folders = folders
        self._save()
        shutil.rmtree(built, ignore_errors=True)

    def _swap(self, built: Path) -> None:
        old = self.root.parent / temporary_name(f"{self.root.name}.old")
        moved = False
        try:
            if self.root.exists():
                os.replace(self.root, old)
                moved = True
            os.replace(built, self.root)
        except BaseException:  # interrupted between the two renames: put the old folder back
            if moved and not self.root.exists():
                os.replace(old, self.root)
            shutil.rmtree(built, ignore_errors=True)
            raise
        shutil.rmtree(old, ignore_errors=True)
        self.survey = survey(self.root, self.field)

    def write_bytes(self, path: str, data: bytes) -> None:
        """Write (or replace) the workbench's file ``path`` with ``data``, atomically.

        Parameters
        ----------
        path : str
            Relative path inside the folder, ``/``-separated; its folders are created.
        data : bytes
            The content.

        Raises
        ------
        ConfigError
            When a foreign entry stands at ``path`` or on its way (even with ``force``).
        """
        self._refuse_blocked([path])
        entry = Entry(path, len(data), hashlib.sha256(data).hexdigest())
        self._make_folders(path.rsplit("/", 1)[0] if "/" in path else "")
        self._save(extra=[entry])
        with atomic_open(self.root / path, "wb") as handle:
            handle.write(data)
        self.survey.files[path] = entry
        self._save()

    def _make_folders(self, rel: str) -> None:
        if not rel:
            self.root.mkdir(parents=True, exist_ok=True)
            return
        parts = rel.split("/")
        new = {"/".join(parts[:i]) for i in range(1, len(parts) + 1)} - self.survey.folders
        if new:
            self.survey.folders |= new
            self.root.mkdir(parents=True, exist_ok=True)
            self._save()
        (self.root / rel).mkdir(parents=True, exist_ok=True)

    def make_folder(self, path: str) -> Path:
        """Create the workbench's folder ``path`` (and those on its way), listed in the manifest.

        Parameters
        ----------
        path : str
            Relative path inside the folder.

        Returns
        -------
        Path
            The folder.

        Raises
        ------
        ConfigError
            When a foreign entry stands at ``path`` or on its way (even with ``force``).
        """
        self._refuse_blocked([path])
        self._make_folders(path)
        return self.root / path

    def owns(self, path: str) -> bool:
        """Whether ``path`` is a file or folder of the workbench in this folder.

        Parameters
        ----------
        path : str
            Relative path.

        Returns
        -------
        bool
            True for a listed file that is unchanged, or a listed folder.
        """
        return path in self.survey.files or path in self.survey.folders

    def move(self, source: str, target: str) -> None:
        """Rename the workbench's file or folder ``source`` to ``target`` (replacing its own).

        Parameters
        ----------
        source, target : str
            Relative paths inside the folder.

        Raises
        ------
        ConfigError
            When ``source`` is not the workbench's, or a foreign entry stands at ``target``.
        """
        if not self.owns(source):
            raise ConfigError(self.field, f"{source} in {self.root} is not the workbench's to move")
        self._refuse_blocked([target])
        if self.owns(target):
            self.remove(target)
        if (self.root / target).exists() or (self.root / target).is_symlink():
            raise ConfigError(
                self.field,
                f"{target} in {self.root} holds entries the workbench "
                "did not write; move them or choose another folder",
            )
        below = {
            p: e for p, e in self.survey.files.items() if p == source or p.startswith(source + "/")
        }
        renamed = [Entry(target + p[len(source) :], e.size, e.sha256) for p, e in below.items()]
        moved = {f for f in self.survey.folders if f == source or f.startswith(source + "/")}
        self._make_folders(target.rsplit("/", 1)[0] if "/" in target else "")
        self.survey.folders |= {target + f[len(source) :] for f in moved}
        self._save(extra=renamed)
        os.replace(self.root / source, self.root / target)
        for p in below:
            del self.survey.files[p]
        self.survey.files.update({e.path: e for e in renamed})
        self.survey.folders -= moved
        self._save()

    def remove(self, path: str) -> None:
        """Delete the workbench's file or folder ``path``; foreign entries inside it stay.

        Parameters
        ----------
        path : str
            Relative path inside the folder; nothing happens when it is not the workbench's.
        """
        files = [p for p in self.survey.files if p == path or p.startswith(path + "/")]
        for p in files:
            (self.root / p).unlink(missing_ok=True)
            del self.survey.files[p]
        folders = sorted(
            (f for f in self.survey.folders if f == path or f.startswith(path + "/")), reverse=True
        )
        for f in folders:
            try:
                (self.root / f).rmdir()
                self.survey.folders.discard(f)
            except FileNotFoundError:
                self.survey.folders.discard(f)
            except OSError:  # holds entries that are not the workbench's
                pass
        self._save()
