"""Persistent cache of certified designs, so a controller is designed once per machine, not per process.

A design (:func:`lpv.regional.design_regional` or :func:`lpv.lqr.design_lqr`)
and its default fine-grid verification are stored in
``$HMV_CACHE_DIR/lpv/<key>.npz`` (default ``~/.cache/hmv-workbench``, the
base directory of :mod:`nonlinear._jit`). The key is a SHA-256 of everything
the result depends on: the design kind, the nominal model
(``model_dump_json()``), every field of the design specification, the
versions of Python and of the numerical packages (numpy, scipy, cvxpy,
clarabel, scs, control, numba), the machine type, and the digest of every
source file of ``safeio/``, ``nonlinear/`` and ``lpv/``
(:func:`design_sources_digest`), so that an edit to the code never serves a
stale design.

On a hit the stored objects are rebuilt exactly (every array bit for bit,
certificates, statuses, the original solve, compile and verification times)
without calling cvxpy; the design says ``from_cache=True``. A file that
cannot be read, belongs to another key or rebuilds a different schedule
table is ignored and replaced.

An entry is data anyone who can write the folder may have edited, and a digest stored beside it
would be rewritten by the same hand. So no entry is trusted: on every hit the design's gains are
verified afresh on plants linearised from the *current* model (the fine-grid verification, about
0.1 s; no LMI solve), and the entry is used only when that fresh verification equals the stored
one and agrees with the certificate. An edited gain, schedule or verification array is found and
the design is solved again (and stored anew). No integrity key is kept anywhere. Writes go to a temporary file renamed into
place (readers see a whole old or a whole new file); on POSIX one process
designs a given key while the others wait on a lock file and then read its
result. Entries unused for :data:`PRUNE_AFTER_DAYS` days are removed, and the
least recently used beyond :data:`MAX_BYTES`.

Disable with ``cache=False`` on the controllers, ``--no-cache`` on the CLI,
or the environment variable ``HMV_LPV_CACHE=0``.

Storage format: one compressed ``.npz`` (loaded with ``allow_pickle=False``) holding a
JSON description ``meta`` of the object tree - whitelisted dataclasses and
specs (:class:`lpv.specs.Spec`) by name, tuples, scalars - whose arrays and NumPy scalars are the members
``a0, a1, ...``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import platform
import sys
import time
from dataclasses import dataclass
from functools import lru_cache
from importlib import metadata
from pathlib import Path

import numpy as np

from lpv.linearize import DesignPoint, Trim
from lpv.lmi import Attempt, PointResult, Synthesis
from lpv.lqr import LqrDesign, LqrRegion, LqrSpec
from lpv.regional import RegionalDesign, RegionalSpec, RegionDesign
from lpv.specs import LmiSpec, Spec, Weights
from lpv.verify import Verification
from nonlinear._jit import cache_base, source_digest
from safeio.files import atomic_open

__all__ = ["CacheInfo", "Built", "cached_build", "cache_dir", "design_key", "design_sources_digest", "enabled",
           "ENV_SWITCH",
           "PRUNE_AFTER_DAYS", "MAX_BYTES"]

#: Environment variable that turns the cache off when set to 0, off, false or no.
ENV_SWITCH = "HMV_LPV_CACHE"
#: Entries (and lock files) not used for this many days are removed when a new entry is written.
PRUNE_AFTER_DAYS = 30.0
#: Beyond this many bytes of entries the least recently used go (a study drawing nominal models
#: or design parameters per run writes one entry, about 60 KiB for lpv_ref9, per run).
MAX_BYTES = 100 * 2**20
#: Bumped when the storage format changes.
FORMAT = 2
#: Packages whose every source file is part of the key (a design depends on all of them).
_SOURCE_PACKAGES = ("safeio", "nonlinear", "lpv")
_PACKAGES = ("numpy", "scipy", "cvxpy", "clarabel", "scs", "control", "numba")
_CLASSES = {cls.__name__: cls for cls in (RegionalSpec, LmiSpec, Weights, RegionalDesign, RegionDesign, DesignPoint,
                                          Trim, Synthesis, PointResult, Attempt, Verification, LqrSpec,
                                          LqrRegion, LqrDesign)}
_OFF = ("0", "off", "false", "no")


@dataclass(frozen=True)
class CacheInfo:
    """Where a design came from.

    Attributes
    ----------
    hit : bool
        Served from the cache (no LMI solved, nothing re-verified).
    key : str or None
        Cache key (None when the cache is off).
    path : str or None
        The entry read or written.
    stored : bool
        An entry was written by this construction.
    reason : str
        One sentence: hit, why it missed, why it is off, why nothing was stored.
    time_s : float
        Wall time of this construction's design step [s] (the load on a hit).
    design_time_s, verify_time_s, solve_time_s, compile_time_s : float or None
        The original figures of the stored design [s]: linearisation plus synthesis,
        fine-grid verification, solver and cvxpy compilation (summed over regions).
    """

    hit: bool
    key: str | None
    path: str | None
    stored: bool
    reason: str
    time_s: float
    design_time_s: float | None = None
    verify_time_s: float | None = None
    solve_time_s: float | None = None
    compile_time_s: float | None = None

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class Built:
    """A design, its verification (or None) and where they came from.

    Attributes
    ----------
    design : RegionalDesign or LqrDesign
        The design.
    verification : Verification or None
        Its default fine-grid verification, if one was asked for.
    info : CacheInfo
        Whether it was read from the cache, its key and its original times.
    """

    design: RegionalDesign | LqrDesign
    verification: Verification | None
    info: CacheInfo


def cache_dir() -> Path:
    """``$HMV_CACHE_DIR/lpv`` (default ``~/.cache/hmv-workbench/lpv``).

    Returns
    -------
    pathlib.Path
        The folder of the design cache.
    """
    return cache_base() / "lpv"


@lru_cache(maxsize=1)
def _environment() -> dict:
    versions = {}
    for name in _PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return {"python": sys.version, "machine": platform.machine(), "packages": versions,
            "sources": design_sources_digest(), "compiled": source_digest()}


def design_sources_digest() -> str:
    """SHA-256 (16 hex digits) of every ``.py`` file of ``safeio/``, ``nonlinear/`` and ``lpv/``.

    Returns
    -------
    str
        16 hex digits.
    """
    root = Path(__file__).resolve().parent.parent
    digest = hashlib.sha256()
    for package in _SOURCE_PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            digest.update(str(path.relative_to(root)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def design_key(kind: str, nominal, spec) -> str | None:
    """Cache key of a design, or None when the nominal model cannot be described (no caching).

    Parameters
    ----------
    kind : str
        Name of the design function, ``"regional"`` or ``"lqr"``.
    nominal : VehicleModel
        The nominal model the design is made for.
    spec : RegionalSpec or LqrSpec
        The design specification.

    Returns
    -------
    str or None
        32 hex digits of SHA-256 over the model, the spec and the environment.
    """
    dump = getattr(nominal, "model_dump_json", None)
    if dump is None:
        return None
    payload = {"format": FORMAT, "kind": kind, "nominal_type": type(nominal).__qualname__,
               "nominal": json.loads(dump()), "spec": _encode(spec, None), "environment": _environment()}
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:32]


# --- object tree <-> (JSON, arrays) ----------------------------------------------
def _encode(obj, arrays: list | None):
    """JSON form of ``obj``; arrays and NumPy scalars go to ``arrays`` (None: inline, for keys)."""
    if obj is None or isinstance(obj, (bool, int, float, str)) and not isinstance(obj, np.generic):
        return obj
    if isinstance(obj, (np.ndarray, np.generic)):
        a = np.asarray(obj)
        if arrays is None:
            return {"__inline__": [a.dtype.str, list(a.shape), a.ravel().tolist()]}
        arrays.append(a)
        return {"__array__": len(arrays) - 1}
    if isinstance(obj, tuple):
        return {"__tuple__": [_encode(v, arrays) for v in obj]}
    if isinstance(obj, list):
        return [_encode(v, arrays) for v in obj]
    if _CLASSES.get(type(obj).__name__) is type(obj):
        names = type(obj).model_fields if isinstance(obj, Spec) else [f.name for f in dataclasses.fields(obj)]
        return {"__class__": type(obj).__name__, "fields": {name: _encode(getattr(obj, name), arrays)
                                                            for name in names}}
    raise TypeError(f"cannot store a {type(obj).__name__}")


def _decode(obj, arrays):
    if isinstance(obj, list):
        return [_decode(v, arrays) for v in obj]
    if not isinstance(obj, dict):
        return obj
    if "__array__" in obj:
        a = arrays[f"a{obj['__array__']}"]
        return a[()] if a.ndim == 0 else a
    if "__tuple__" in obj:
        return tuple(_decode(v, arrays) for v in obj["__tuple__"])
    cls = _CLASSES[obj["__class__"]]
    return cls(**{k: _decode(v, arrays) for k, v in obj["fields"].items()})


def _write(path: Path, key: str, design, verification) -> None:
    arrays: list = []
    meta = json.dumps({"format": FORMAT, "key": key, "design": _encode(design, arrays),
                       "verification": _encode(verification, arrays),
                       "table": _encode(design.schedule_table(), arrays)})
    with atomic_open(path, fsync=True) as fh:
        np.savez_compressed(fh, meta=np.array(meta), **{f"a{i}": a for i, a in enumerate(arrays)})


def _read(path: Path, key: str):
    """``((design, verification), "")`` from a valid entry, else ``(None, why)``."""
    if not path.exists():
        return None, "no entry"
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
        meta = json.loads(str(arrays["meta"]))
        if meta.get("format") != FORMAT or meta.get("key") != key:
            return None, "entry of another key or format ignored"
        design = dataclasses.replace(_decode(meta["design"], arrays), from_cache=True)
        verification = _decode(meta["verification"], arrays)
        if not np.array_equal(design.schedule_table(), _decode(meta["table"], arrays)):
            return None, "entry rebuilds a different schedule table; ignored"
    except Exception as err:  # noqa: BLE001 - any unreadable file is a miss, never a failure
        return None, f"unreadable entry ignored ({type(err).__name__}: {err})"
    return (design, verification), ""


def _prune(directory: Path) -> None:
    """Remove entries unused for PRUNE_AFTER_DAYS, stale temporary files, and the least recently used
    entries beyond MAX_BYTES (down to 80 % of it)."""
    now = time.time()
    kept = []
    for entry in directory.iterdir():
        with contextlib.suppress(OSError):
            st = entry.stat()
            age = now - st.st_mtime
            if (entry.suffix in (".npz", ".lock") and age > PRUNE_AFTER_DAYS * 86_400.0) or \
                    (entry.suffix == ".tmp" and age > 3600.0):
                entry.unlink()
            elif entry.suffix == ".npz":
                kept.append((st.st_mtime, st.st_size, entry))
    total = sum(size for _, size, _ in kept)
    if total > MAX_BYTES:
        for _, size, entry in sorted(kept):
            if total <= 0.8 * MAX_BYTES:
                break
            with contextlib.suppress(OSError):
                entry.unlink()
                entry.with_suffix(".lock").unlink()
            total -= size


@contextlib.contextmanager
def _lock(path: Path):
    """Exclusive lock on ``path`` where the platform has ``fcntl`` (else none: a duplicate solve at worst)."""
    try:
        import fcntl
    except ImportError:
        yield
        return
    try:
        fh = open(path, "a")  # noqa: SIM115 - closed by the with below; no lock if it cannot be opened
    except OSError:
        yield
        return
    with fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _times(design, verification):
    syn = [r.synthesis for r in design.regions if hasattr(r, "synthesis")]
    return {"design_time_s": design.design_time_s,
            "verify_time_s": None if verification is None else verification.time_s,
            "solve_time_s": sum(s.solve_time_s for s in syn) if syn else None,
            "compile_time_s": sum(s.compile_time_s for s in syn) if syn else None}


def enabled(option: bool = True) -> tuple[bool, str]:
    """Whether to use the cache, and if not, why (``cache=False`` or :data:`ENV_SWITCH`).

    Parameters
    ----------
    option : bool, optional
        The caller's own switch (``cache=False`` turns the cache off).

    Returns
    -------
    use : bool
        Whether to read and write the cache.
    reason : str
        Why not, or ``""``.
    """
    if not option:
        return False, "cache off (cache=False)"
    if os.environ.get(ENV_SWITCH, "1").strip().lower() in _OFF:
        return False, f"cache off ({ENV_SWITCH}={os.environ[ENV_SWITCH]})"
    return True, ""


def cached_build(kind: str, nominal, spec, *, design, verify=None, keep=lambda d: True,
                 cache: bool = True, recheck=None) -> Built:
    """The design of ``spec`` on ``nominal``, from the cache or built (and then stored).

    Parameters
    ----------
    kind : str
        Name of the design function (part of the key), ``"regional"`` or ``"lqr"``.
    nominal : VehicleModel
        The nominal model the design is made for.
    spec : RegionalSpec or LqrSpec
        The design specification (every field is part of the key).
    design : callable
        ``design() -> design``: the fresh design.
    verify : callable, optional
        ``verify(design) -> Verification or None``, the *default* fine-grid verification
        (stored with the design); None: no verification wanted.
    keep : callable, optional
        ``keep(design) -> bool``: whether a fresh design may be stored (certified ones only).
    cache : bool, optional
        False: build, do not read or write the cache.
    recheck : callable, optional
        ``recheck(design) -> Verification or None``: the verification that re-checks a loaded
        entry (module docstring); default ``verify``. Give it even when no verification is
        wanted, so that no entry is used unchecked.

    Returns
    -------
    Built
        The design, its verification and where they came from.
    """
    start = time.perf_counter()
    on, why_off = enabled(cache)
    key = design_key(kind, nominal, spec) if on else None
    if key is None:
        d = design()
        v = verify(d) if verify is not None else None
        reason = why_off or "cache off (the nominal model has no model_dump_json)"
        return Built(d, v, CacheInfo(False, None, None, False, reason, time.perf_counter() - start, **_times(d, v)))
    directory = cache_dir()
    path = directory / f"{key}.npz"
    entry, why = _read(path, key)
    if entry is None or (verify is not None and entry[1] is None):
        with contextlib.suppress(OSError):
            directory.mkdir(parents=True, exist_ok=True)
        with _lock(directory / f"{key}.lock"):
            if entry is None:  # another process may have stored it while we waited
                entry, _ = _read(path, key)
            if entry is None or (verify is not None and entry[1] is None):
                return _build_and_store(path, key, entry, design, verify, keep, why, start)
    d, v = entry
    rejected = _recheck(d, v, verify if recheck is None else recheck)
    if rejected:
        with _lock(directory / f"{key}.lock"):
            return _build_and_store(path, key, None, design, verify, keep, f"entry {rejected}; designed again",
                                    start)
    with contextlib.suppress(OSError):
        os.utime(path)
    checked = verify is not None or recheck is not None
    info = CacheInfo(True, key, str(path), False, "hit (re-verified)" if checked else "hit",
                     time.perf_counter() - start, **_times(d, v))
    return Built(d, v if verify is not None else None, info)


def _recheck(design, stored, recheck) -> str:
    """Why a loaded entry cannot be used ('' when it can): its fresh verification contradicts the
    design's certificate, or differs from the stored one (module docstring)."""
    if recheck is None:
        return ""
    fresh = recheck(design)
    if fresh is None:
        return ""
    if not fresh.agrees:
        return "failed its re-verification: the certificate does not hold on the current model's plants"
    if stored is None:   # stored without a verification: the certificate check above is the check
        return ""
    for name in ("sigma_deg", "decay", "hinf", "decay_with_actuators", "covered"):
        a, b = np.asarray(getattr(fresh, name)), np.asarray(getattr(stored, name))
        if a.shape != b.shape or not np.allclose(a, b, rtol=1e-9, atol=1e-12, equal_nan=True):
            return f"failed its re-verification: the stored {name} differs from the fresh one"
    return ""


def _build_and_store(path, key, entry, design, verify, keep, why, start) -> Built:
    if entry is None:
        d, reason = design(), f"miss: {why}"
    else:
        d, reason = entry[0], "stored design without verification: verified now"
    v = verify(d) if verify is not None else None
    stored = False
    if keep(d):
        try:
            _write(path, key, d, v)
            _prune(path.parent)
            stored = True
        except (OSError, TypeError, ValueError) as err:
            reason += f"; not stored ({type(err).__name__}: {err})"
    else:
        reason += "; not stored (design not certified)"
    info = CacheInfo(False, key, str(path), stored, reason, time.perf_counter() - start, **_times(d, v))
    return Built(d, v, info)
