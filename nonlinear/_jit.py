"""The one compile decorator of the workbench's compute layer, and its on-disk cache.

Every compiled function is decorated with :func:`jit`: ``numba.njit(cache=True)``.
Numba's on-disk cache does not notice when a function that a cached function
*calls* changes in another file, so a stale simulator could silently run old
plant equations. The cache therefore lives in a directory keyed by a digest of
compiled sources (:func:`_compiled_sources`): any edit to them gives a
fresh cache, and caches unused for a day are pruned.

Inside that folder an entry of one of those sources is found by the file's path within the
source tree, and it is fresh when the digest is the same (:class:`_SourceTreeLocator`). numba's
own locator keys an entry by the file's absolute path and modification time, so a second clone,
a copy or a fresh checkout of the same code would compile everything again. Compiled functions
in other files (tests, scripts) keep numba's own rule.

The cache is code: numba loads it with pickle. Never restore it from a source you do not
trust. Two failures are handled rather than shown as tracebacks, each with one
:class:`~safeio.errors.CacheWarning`:

* an entry that cannot be loaded (a truncated or garbage ``.nbi``/``.nbc`` file, or one saved by a
  process that imported the function's module under another name, as a script run directly
  does) is deleted and the function compiled again;
* a cache folder that cannot be written (read-only, full, or not a folder) means running
  without the cache: every process compiles, and nothing is written anywhere else (numba's own
  fallback would write into the source tree). A save that fails (a disk that fills up during
  the run) is skipped, with one warning per process however many functions it hits;
* an index or data file that is not a regular file (a pipe, a device, a folder) is a miss and
  is never opened (reading a pipe would block), with one warning per process.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import shutil
import stat
import time
import warnings
from pathlib import Path

import numba
from numba.core import caching

from safeio.errors import CacheWarning

_ROOT = Path(__file__).resolve().parent.parent
_COMPILED_PACKAGES = ("nonlinear", "lpv")
_PRUNE_AFTER_S = 86_400.0
#: what unpickling a damaged cache file raises
_CORRUPT = (
    EOFError,
    pickle.UnpicklingError,
    ValueError,
    TypeError,
    AttributeError,
    IndexError,
    KeyError,
    ImportError,
    MemoryError,
)


def _compiled_sources():
    """Files whose edits can change compiled code: every module of ``nonlinear/`` (its
    layout constants are baked into compiled functions), and the modules of other
    packages that define compiled functions."""
    for package in _COMPILED_PACKAGES:
        for path in sorted((_ROOT / package).rglob("*.py")):
            if package == "nonlinear" or "from nonlinear._jit import jit" in path.read_text(
                encoding="utf-8"
            ):
                yield path


def source_digest() -> str:
    """Digest of the compiled sources and the numba version.

    Returns
    -------
    str
        16 hex digits; the compiled-code cache is kept under it.
    """
    digest = hashlib.sha256(numba.__version__.encode())
    for path in _compiled_sources():
        digest.update(str(path.relative_to(_ROOT)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_base() -> Path:
    """The workbench's cache folder.

    Returns
    -------
    pathlib.Path
        ``$HMV_CACHE_DIR`` when set and not empty, else ``~/.cache/hmv-workbench``.
    """
    chosen = os.environ.get("HMV_CACHE_DIR", "").strip()
    return Path(chosen) if chosen else Path.home() / ".cache" / "hmv-workbench"


def _cache_dir() -> Path | None:
    """This source digest's numba cache folder, ready for writing; None when it cannot be."""
    base = cache_base()
    here = base / "numba" / source_digest()
    try:
        if base.joinpath("numba").is_dir():
            # other digests may belong to a process still running on other sources: prune only
            # caches unused for a day
            for old in base.joinpath("numba").iterdir():
                if (
                    old != here
                    and old.is_dir()
                    and time.time() - old.stat().st_mtime > _PRUNE_AFTER_S
                ):
                    shutil.rmtree(old, ignore_errors=True)
        here.mkdir(parents=True, exist_ok=True)
        probe = here / f".probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        warnings.warn(
            CacheWarning(
                f"the compiled-code cache {here} cannot be written "
                f"({exc.strerror or exc}); running without it (each process compiles)"
            ),
            stacklevel=2,
        )
        return None
    return here


#: the one-per-process warnings already shown (by kind)
_WARNED: set[str] = set()


def _warn_once(kind: str, message: str) -> None:
    if kind not in _WARNED:
        _WARNED.add(kind)
        warnings.warn(CacheWarning(message), stacklevel=3)


def _not_regular(path) -> bool:
    """Whether ``path`` exists and is not a regular file (a pipe, a device, a folder)."""
    try:
        return not stat.S_ISREG(os.stat(path).st_mode)
    except FileNotFoundError:
        return False


def _refuse_irregular(path) -> bool:
    """True (after one warning per process) when ``path`` is there but is not a regular file."""
    if not _not_regular(path):
        return False
    _warn_once(
        "irregular",
        f"the compiled-code cache entry {path} is not a regular file; not reading "
        "it: compiling without the cache",
    )
    return True


def _warn_corrupt(path, exc) -> None:
    warnings.warn(
        CacheWarning(
            f"unloadable compiled-code cache entry {path} ({type(exc).__name__}: damaged, or "
            "saved by a process that imported its module under another name); deleted, "
            "compiling again"
        ),
        stacklevel=3,
    )


def _guard_cache_files() -> None:
    """Make numba's index/data cache files treat a damaged entry as a missing one.

    A load that fails to unpickle deletes the function's index (and the entry's data file) and
    returns nothing, so numba compiles and saves afresh; a save that fails for lack of space or
    permission is skipped. Each is reported once as a CacheWarning.
    """
    cache_file = caching.IndexDataCacheFile
    if getattr(cache_file.load, "guarded", False):
        return
    load, save, load_data = cache_file.load, cache_file.save, cache_file._load_data

    def guarded_load_data(self, name):
        if _refuse_irregular(self._data_path(name)):
            raise FileNotFoundError(self._data_path(name))  # numba's load: a missing entry
        return load_data(self, name)

    def guarded_load(self, key):
        if _refuse_irregular(self._index_path):
            return None
        try:
            return load(self, key)
        except _CORRUPT as exc:
            try:
                name = self._load_index().get(key)
            except _CORRUPT:
                name = None
            if name is not None:
                Path(self._data_path(name)).unlink(missing_ok=True)
            Path(self._index_path).unlink(missing_ok=True)
            _warn_corrupt(self._index_path, exc)
            return None

    def guarded_save(self, key, data):
        if _refuse_irregular(self._index_path):
            return
        try:
            save(self, key, data)
        except _CORRUPT as exc:  # the index was damaged between load and save
            Path(self._index_path).unlink(missing_ok=True)
            _warn_corrupt(self._index_path, exc)
        except OSError as exc:
            _warn_once(
                "write",
                f"cannot write the compiled-code cache ({exc.strerror or exc}); the "
                "functions not saved will compile again next time",
            )

    guarded_load.guarded = True
    cache_file.load, cache_file.save, cache_file._load_data = (
        guarded_load,
        guarded_save,
        guarded_load_data,
    )


class _SourceTreeLocator(caching._CacheLocator):
    """numba's cache locator for the compiled sources (:func:`_compiled_sources`).

    An entry's folder is the source file's folder relative to the source tree, inside this
    digest's cache folder, and its freshness stamp is the digest itself: the digest changes with
    any edit to any compiled source, so a stamp from the file's modification time (numba's) adds
    nothing but a miss in every new checkout.
    """

    def __init__(self, py_func, py_file):
        self._lineno = py_func.__code__.co_firstlineno
        relative = Path(py_file).resolve().parent.relative_to(_ROOT)
        self._cache_path = str(_CACHE_DIR.joinpath("tree", *relative.parts))

    def get_cache_path(self):
        return self._cache_path

    def get_source_stamp(self):
        return _DIGEST

    def get_disambiguator(self):
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func, py_file):
        """This locator for a function of a compiled source, else None (numba's next one).

        Parameters
        ----------
        py_func : function
            The Python function compiled.
        py_file : str
            Its source file.

        Returns
        -------
        _SourceTreeLocator or None
            None for another file, or when the folder cannot be written.
        """
        try:
            if Path(py_file).resolve() not in _COMPILED_FILES:
                return None
        except OSError:
            return None
        locator = cls(py_func, py_file)
        try:
            locator.ensure_cache_path()
        except OSError:
            return None
        return locator


_CACHE_DIR = _cache_dir()
if _CACHE_DIR is not None:
    numba.config.CACHE_DIR = str(_CACHE_DIR)
    _guard_cache_files()
    _COMPILED_FILES = frozenset(path.resolve() for path in _compiled_sources())
    _DIGEST = _CACHE_DIR.name
    if _SourceTreeLocator not in caching.CacheImpl._locator_classes:
        caching.CacheImpl._locator_classes.insert(0, _SourceTreeLocator)


def jit(function=None, **options):
    """Compile ``function`` with ``numba.njit(cache=True, **options)``.

    Usable bare (``@jit``) or with options (``@jit(inline="always")``). Without a writable cache
    folder the function is compiled uncached.

    Parameters
    ----------
    function : callable, optional
        The function to compile; None when used with options.
    **options
        Options of ``numba.njit``.

    Returns
    -------
    callable
        The compiled function, or a decorator when ``function`` is None.
    """
    options.setdefault("cache", _CACHE_DIR is not None)
    if function is None:
        return lambda f: numba.njit(**options)(f)
    return numba.njit(**options)(function)
