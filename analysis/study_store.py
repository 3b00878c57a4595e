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
time.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import pandas as pd

from workbench.errors import ConfigError


def _atomic(path: Path, write) -> None:
    """Call ``write(tmp_path)`` then rename the temporary file to ``path``."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


class StudyStore:
    """The output folder of one study.

    Parameters
    ----------
    out : path-like
        Folder (created if missing).
    study : analysis.study.Study
    force : bool
        Discard whatever the folder holds; otherwise a folder holding another
        study (different digest) is a ConfigError.
    """

    def __init__(self, out, study, *, force: bool = False):
        self.root = Path(out)
        if self.root.exists() and not self.root.is_dir():
            raise ConfigError("out", "must be a folder", str(self.root))
        self.parts = self.root / "parts"
        meta = self.root / "study.json"
        if meta.is_file() and not force:
            try:
                saved = json.loads(meta.read_text()).get("digest")
            except (json.JSONDecodeError, AttributeError):
                saved = None
            if saved != study.digest:
                raise ConfigError("out", f"{self.root} holds results of a different study (digest {saved}, "
                                         f"this one {study.digest}); use --force to replace them or "
                                         f"choose another folder")
        if force:
            shutil.rmtree(self.parts, ignore_errors=True)
            for name in ("results.parquet", "results.csv"):
                (self.root / name).unlink(missing_ok=True)
        self.parts.mkdir(parents=True, exist_ok=True)
        text = json.dumps({"digest": study.digest, "study": study.to_dict()}, indent=2, sort_keys=True, default=repr)
        _atomic(meta, lambda tmp: Path(tmp).write_text(text + "\n"))
        numbers = [int(p.stem.split("-")[1]) for p in self.parts.glob("part-*.parquet")]
        self._next = max(numbers, default=0) + 1

    def read(self) -> pd.DataFrame:
        """Every row saved so far (merged table and parts; duplicates possible)."""
        files = sorted(self.parts.glob("part-*.parquet"))
        merged = self.root / "results.parquet"
        if merged.is_file():
            files.insert(0, merged)
        frames = [pd.read_parquet(f) for f in files]
        frames = [f for f in frames if len(f)]
        if not frames:
            return pd.DataFrame({"run": pd.Series(dtype="int64")})
        return pd.concat(frames, ignore_index=True)

    def write_part(self, frame: pd.DataFrame) -> Path:
        """Save one finished chunk's rows as the next part file."""
        path = self.parts / f"part-{self._next:06d}.parquet"
        self._next += 1
        _atomic(path, lambda tmp: frame.to_parquet(tmp, index=False))
        return path

    def finish(self, table: pd.DataFrame) -> None:
        """Write the merged table (Parquet and CSV), then drop the parts it holds."""
        _atomic(self.root / "results.parquet", lambda tmp: table.to_parquet(tmp, index=False))
        _atomic(self.root / "results.csv", lambda tmp: table.to_csv(tmp, index=False))
        for part in self.parts.glob("part-*.parquet"):
            part.unlink()
