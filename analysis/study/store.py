"""The output folder of a study: incremental part files, merge, resume.

Layout of a folder::

    study.json          the study (analysis.study.Study.to_dict) and its digest
    parts/part-NNNNNN.parquet
                        one file per finished chunk of runs, written as it arrives
    results.parquet     the merged table, when the study has finished
    results.csv         the same table as CSV

Every file is written to a temporary name and renamed, so an interruption at
any moment leaves only complete files: a later run of the same study reads
them back and runs only what is missing. One study writes to a folder at a
time: a second one started into the same folder is refused while the first
holds the folder's lock (``.lock``, an advisory ``flock``). A folder holds the
rows of one study made by one version of the code: ``study.json`` records the
code that made them (:func:`analysis.study.definition.code_identity`), and a
resume by other code is refused, as is a folder holding results that no study
wrote (a ``results.csv`` without ``study.json``), unless ``--force``.

A forced run (``force=True``) into a folder holding a study builds the new
one in ``.force/`` inside the folder and swaps its files in only at
:meth:`StudyStore.finish`: an interrupted forced run leaves the previous
study and its results as they were (and removes ``.force/``).
"""

from __future__ import annotations

import fcntl
import json
import os
import re
import shutil
from pathlib import Path

import pandas as pd

from analysis.study.definition import code_identity
from safeio.errors import ConfigError
from safeio.files import atomic_open, is_temporary_name, remove_stale_temporaries

#: the name of a part file the store wrote (other names in ``parts/`` are left alone)
_PART = re.compile(r"^part-(\d{6,})\.parquet$")
#: the columns every row of a study has (:func:`analysis.study.runner.run_rows`)
_ROW_KEYS = ("run", "controller")


def _damaged(path: Path, what: str) -> ConfigError:
    """The one-line refusal of a damaged file of the folder: which file, and how to start again."""
    return ConfigError(
        "out",
        f"{path} {what}; use --force to start the study again (it replaces the study's "
        "files in the folder) or choose another folder",
    )


def _atomic(path: Path, write) -> None:
    """Call ``write(handle)`` on a temporary file, then rename it to ``path``."""
    with atomic_open(path, "wb") as handle:
        write(handle)


class StudyStore:
    """The output folder of one study.

    Parameters
    ----------
    out : path-like
        Folder (created if missing).
    study : analysis.study.Study
    force : bool
        Replace whatever study the folder holds, once this one has finished;
        otherwise a folder holding another study (different digest) is a
        ConfigError.
    """

    #: The files of a study in its folder (other files are left alone).
    FILES = ("study.json", "results.parquet", "results.csv", "parts")
    #: Where a forced run builds the new study (module docstring).
    STAGE = ".force"

    def __init__(self, out, study, *, force: bool = False):
        self.check(out, study, force=force)
        self.root = Path(out)
        self.root.mkdir(parents=True, exist_ok=True)
        self._lock = self._take_lock()
        self._staged = force and any((self.root / name).exists() for name in self.FILES)
        self._swapping = False
        self.folder = self.root / self.STAGE if self._staged else self.root
        if self._staged:
            shutil.rmtree(self.folder, ignore_errors=True)  # left by a killed forced run
        self.parts = self.folder / "parts"
        self.parts.mkdir(parents=True, exist_ok=True)
        for folder in (self.root, self.folder, self.parts):
            remove_stale_temporaries(folder)  # left by a writer that was killed
        text = json.dumps(
            {"digest": study.digest, "code": code_identity(), "study": study.to_dict()},
            indent=2,
            sort_keys=True,
            default=repr,
        )
        _atomic(self.folder / "study.json", lambda fh: fh.write((text + "\n").encode()))
        numbers = [int(_PART.match(p.name)[1]) for p in self._part_files()]
        self._next = max(numbers, default=0) + 1

    def _part_files(self) -> list[Path]:
        """The part files this store's writers made, in order (by the number in their name)."""
        return sorted(p for p in self.parts.iterdir() if _PART.match(p.name))

    def _take_lock(self):
        handle = open(self.root / ".lock", "a+")  # noqa: SIM115  (held until close)
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            raise ConfigError(
                "out",
                f"another study is writing into {self.root} now; wait for it to finish "
                "or choose another folder",
            ) from None
        return handle

    def close(self) -> None:
        """Release the folder's lock (after :meth:`finish` or :meth:`abandon`)."""
        if self._lock is not None:
            self._lock.close()
            self._lock = None

    @staticmethod
    def check(out, study, *, force: bool = False) -> None:
        """Raise the ConfigError :class:`StudyStore` would raise for ``out``, writing nothing."""
        if not isinstance(out, (str, os.PathLike)):
            raise ConfigError("out", "must be a folder path", out)
        root = Path(out)
        if root.exists() and not root.is_dir():
            raise ConfigError("out", "must be a folder", str(root))
        meta = root / "study.json"
        damaged_meta = (meta.exists() or meta.is_symlink()) and not meta.is_file()
        if damaged_meta and not force:
            raise _damaged(meta, "is not a regular file")
        if not (meta.is_file() or damaged_meta):
            # without study.json, files of the study's names are the user's: never replaced
            theirs = [
                name
                for name in StudyStore.FILES
                if (root / name).exists() or (root / name).is_symlink()
            ]
            if theirs:
                raise ConfigError(
                    "out",
                    f"{root} holds {', '.join(theirs)} but no study.json: no study of "
                    "the workbench wrote them, and it never replaces them (not even with "
                    "--force); move them or choose another folder",
                )
            others = StudyStore._foreign_entries(root)
            if others and not force:
                raise ConfigError(
                    "out",
                    f"{root} holds files the workbench did not write "
                    f"({', '.join(others[:5])}{' ...' if len(others) > 5 else ''}); use "
                    "--force to write the study beside them (they are left as they are) "
                    "or choose another folder",
                )
            return
        parts = root / "parts"
        strays = (
            sorted(
                p.name
                for p in parts.iterdir()
                if not _PART.match(p.name) and not is_temporary_name(p.name)
            )
            if parts.is_dir()
            else []
        )
        if strays:
            # a forced run replaces parts/ whole: a file of the user's in it would go with it
            raise ConfigError(
                "out",
                f"{parts} holds files the workbench did not write ({', '.join(strays[:5])}); "
                "move them out of it or choose another folder",
            )
        if force:
            return
        try:
            saved = json.loads(meta.read_bytes().decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError):
            saved = None
        if not isinstance(saved, dict) or not isinstance(saved.get("digest"), str):
            raise _damaged(
                meta, "is damaged (not the JSON table of a study that the workbench writes)"
            )
        if saved.get("digest") != study.digest:
            raise ConfigError(
                "out",
                f"{root} holds results of a different study (digest {saved.get('digest')}, "
                f"this one {study.digest}); use --force to replace them or "
                f"choose another folder",
            )
        code, now = saved.get("code"), code_identity()
        if code != now:
            made = (
                "unrecorded code"
                if not isinstance(code, dict)
                else f"hmv-workbench {code.get('version')} with sources {code.get('sources')}"
            )
            raise ConfigError(
                "out",
                f"{root} holds runs made by {made}, this is hmv-workbench {now['version']} "
                f"with sources {now['sources']}: resuming would mix their rows; use "
                "--force to replace them or choose another folder",
            )

    @staticmethod
    def _foreign_entries(root: Path) -> list[str]:
        """Names in ``root`` that no study store writes (its files, lock, stage and temporaries)."""
        if not root.is_dir():
            return []
        own = set(StudyStore.FILES) | {".lock", StudyStore.STAGE}
        return sorted(
            p.name for p in root.iterdir() if p.name not in own and not is_temporary_name(p.name)
        )

    def read(self) -> pd.DataFrame:
        """Every row saved so far (merged table and parts; duplicates possible).

        Raises
        ------
        ConfigError
            On ``out`` when a saved file is not a regular file, cannot be read as a table, or
            lacks the columns of a study's rows: the message names the file (nothing is deleted).
        """
        files = self._part_files()
        merged = self.folder / "results.parquet"
        if merged.exists() or merged.is_symlink():
            files.insert(0, merged)
        frames = [f for f in map(self._read_table, files) if len(f)]
        if not frames:
            return pd.DataFrame({"run": pd.Series(dtype="int64")})
        return pd.concat(frames, ignore_index=True)

    @staticmethod
    def _read_table(path: Path) -> pd.DataFrame:
        """One saved table, or the ConfigError naming it when it is damaged."""
        if not path.is_file():
            raise _damaged(path, "is not a regular file")
        try:
            frame = pd.read_parquet(path)
        except (OSError, ValueError):  # pyarrow's ArrowInvalid is a ValueError
            raise _damaged(path, "is damaged (not a readable Parquet table)") from None
        missing = [key for key in _ROW_KEYS if key not in frame.columns]
        if missing:
            raise _damaged(
                path, f"is not a table of a study's rows (no column {', '.join(missing)})"
            )
        if not pd.api.types.is_integer_dtype(frame["run"]):
            raise _damaged(
                path, "is not a table of a study's rows (its run numbers are not integers)"
            )
        return frame

    def write_part(self, frame: pd.DataFrame) -> Path:
        """Save one finished chunk's rows as the next part file."""
        path = self.parts / f"part-{self._next:06d}.parquet"
        self._next += 1
        _atomic(path, lambda fh: frame.to_parquet(fh, index=False))
        return path

    def finish(self, table: pd.DataFrame) -> None:
        """Write the merged table (Parquet and CSV), drop the parts it holds, and (forced
        run) swap the new study in for the previous one."""
        _atomic(self.folder / "results.parquet", lambda fh: table.to_parquet(fh, index=False))
        _atomic(self.folder / "results.csv", lambda fh: table.to_csv(fh, index=False))
        for part in self._part_files():
            part.unlink()
        if self._staged:
            self._swap()

    def _swap(self) -> None:
        """Move the previous study's files into the stage, then the new ones out of it.

        The previous ``study.json`` goes last and the new one first, so a folder whose
        ``study.json`` names a study never holds another study's rows.
        """
        self._swapping = True
        old = self.folder / "previous"
        old.mkdir()
        for name in reversed(self.FILES):
            if (self.root / name).exists():
                os.replace(self.root / name, old / name)
        for name in self.FILES:
            os.replace(self.folder / name, self.root / name)
        shutil.rmtree(self.folder)

    def abandon(self) -> None:
        """After an interruption: drop a forced run's stage (the previous study stays);
        an ordinary run keeps its parts, to resume. A swap already begun is left as it
        is (its stage holds whatever files have not moved yet)."""
        if self._staged and not self._swapping:
            shutil.rmtree(self.folder, ignore_errors=True)
