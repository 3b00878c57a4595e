"""The one compile decorator of the workbench's compute layer.

Every compiled function is decorated with :func:`jit`: ``numba.njit(cache=True)``.
Numba's on-disk cache does not notice when a function that a cached function
*calls* changes in another file, so a stale simulator could silently run old
plant equations. The cache therefore lives in a directory keyed by a digest of
compiled sources (:func:`_compiled_sources`): any edit to them gives a
fresh cache, and caches unused for a day are pruned.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import time
from pathlib import Path

import numba

_ROOT = Path(__file__).resolve().parent.parent
_COMPILED_PACKAGES = ("nonlinear", "lpv")
_PRUNE_AFTER_S = 86_400.0


def _compiled_sources():
    """Files whose edits can change compiled code: every module of ``nonlinear/`` (its
    layout constants are baked into compiled functions), and the modules of other
    packages that define compiled functions."""
    for package in _COMPILED_PACKAGES:
        for path in sorted((_ROOT / package).rglob("*.py")):
            if package == "nonlinear" or "from nonlinear._jit import jit" in path.read_text(encoding="utf-8"):
                yield path


def source_digest() -> str:
    """Digest of the compiled sources and the numba version (16 hex digits)."""
    digest = hashlib.sha256(numba.__version__.encode())
    for path in _compiled_sources():
        digest.update(str(path.relative_to(_ROOT)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_base() -> Path:
    """The workbench's cache folder: ``$HMV_CACHE_DIR``, default ``~/.cache/hmv-workbench``."""
    return Path(os.environ.get("HMV_CACHE_DIR", Path.home() / ".cache" / "hmv-workbench"))


def _cache_dir() -> Path:
    base = cache_base()
    here = base / "numba" / source_digest()
    if base.joinpath("numba").is_dir():
        # other digests may belong to a process still running on other sources: prune only
        # caches unused for a day
        for old in base.joinpath("numba").iterdir():
            if old != here and old.is_dir() and time.time() - old.stat().st_mtime > _PRUNE_AFTER_S:
                shutil.rmtree(old, ignore_errors=True)
    here.mkdir(parents=True, exist_ok=True)
    return here


numba.config.CACHE_DIR = str(_cache_dir())


def jit(function=None, **options):
    """Compile ``function`` with ``numba.njit(cache=True, **options)``.

    Usable bare (``@jit``) or with options (``@jit(inline="always")``).
    """
    options.setdefault("cache", True)
    if function is None:
        return lambda f: numba.njit(**options)(f)
    return numba.njit(**options)(function)
