"""Persistent cache of certified designs.

A controller is designed once per machine, not once per process.

A design (:func:`lpv.synthesis.regional.design_regional`, :func:`lpv.synthesis.lqr.design_lqr`,
the output-feedback :func:`lpv.synthesis.vehicle_of.design_lpv_of`, stored as its solution and
re-checked by :func:`lpv.synthesis.vehicle_of_entry.recompute_lpv_of`, or the rate-bounded
:func:`lpv.synthesis.pdlf_design.design_pdlf`, stored as its solution and re-checked by
:func:`lpv.synthesis.pdlf_entry.recompute_pdlf`) and its default fine-grid verification are
stored in
``$HMV_CACHE_DIR/lpv/<key>.npz`` (default ``~/.cache/hmv-workbench``, the
base directory of :mod:`nonlinear._jit`). The key is a SHA-256 of everything
the result depends on: the design kind, the nominal model
(``model_dump_json()``, less the fields no design sees: :data:`DESIGN_BLIND_FIELDS`), every
field of the design specification, the
versions of Python and of the numerical packages (numpy, scipy, cvxpy,
clarabel, scs, control, numba), the machine type, and the digest of every
source file of ``safeio/``, ``nonlinear/`` and ``lpv/``
(:func:`design_sources_digest`), so that an edit to the code never serves a
stale design.

On a hit the stored objects are rebuilt exactly (every array bit for bit,
certificates, statuses, the original solve, compile and verification times)
without calling cvxpy; the design says ``from_cache=True``.

An entry is data anyone who can write the folder may have edited, and a digest stored beside it
would be rewritten by the same hand. So no entry is trusted; it is used only when all of these
hold, and is otherwise a miss (designed again and stored anew) with one
:class:`~safeio.errors.CacheWarning` naming what failed:

* it is a regular file (a named pipe, device or folder is never opened for a blocking read) of
  at most :data:`MAX_ENTRY_BYTES`, whose members declare at most :data:`MAX_UNPACKED_BYTES`, that
  reads as an entry of the key holding a design of the requested kind (``RegionalDesign`` for
  ``"regional"``, ``LqrDesign`` for ``"lqr"``, ``StoredOfDesign`` for ``"lpv_of"``,
  ``StoredPdlfDesign`` for ``"pdlf"``) and rebuilds its own schedule table;
* its own specification equals the requested one field by field (the key alone is a file name);
* it is a design the caller would have stored (``keep``: certified);
* every figure recomputed from its stored gains on plants linearised afresh from the current model
  (:mod:`lpv.analysis.recompute`: the stored plants and trims must be those, each certified region's
  certificate must hold for its gain, its decay, H-infinity level and pole disk must be met, and the
  stored figures must be those of the gain; for ``"lpv_of"`` and ``"pdlf"``, the stored solution
  judged on them by the synthesis' own NumPy code, :mod:`lpv.synthesis.vehicle_of_entry` and
  :mod:`lpv.synthesis.pdlf_entry`); the design served carries the recomputed figures, so
  what is printed of it is true of the gain it flies;
* its fine-grid verification, computed afresh on the current model (about 0.1 s; no LMI solve),
  agrees with the certificate and equals the stored one; the fresh one is served.

No integrity key is kept anywhere. Writes go to a temporary file renamed into
place (readers see a whole old or a whole new file); a path that is not a regular file is never
replaced. On POSIX one process designs a given key while the others wait on a lock file and then
read its result (a lock path that is not a regular file is not waited on). Entries unused for
:data:`PRUNE_AFTER_DAYS` days are removed, and the least recently used beyond :data:`MAX_BYTES`.

Disable with ``cache=False`` on the controllers, ``--no-cache`` on the CLI,
or the environment variable ``HMV_LPV_CACHE=0``.

The storage format of an entry, and the bounded reading of one, are :mod:`lpv.cache_entry`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import platform
import stat
import sys
import time
import warnings
from dataclasses import dataclass
from functools import lru_cache
from importlib import metadata
from pathlib import Path

import numpy as np

from lpv.analysis.recompute import recompute_lqr, recompute_regional
from lpv.analysis.verify import Verification
from lpv.cache_entry import FORMAT, encode, read_entry, write_entry
from lpv.specs import Spec
from lpv.synthesis.lqr import LqrDesign
from lpv.synthesis.pdlf_entry import StoredPdlfDesign, recompute_pdlf
from lpv.synthesis.regional import RegionalDesign
from lpv.synthesis.vehicle_of import FlownCheck
from lpv.synthesis.vehicle_of_entry import StoredOfDesign, recompute_lpv_of
from nonlinear._jit import cache_base, source_digest
from safeio import audit
from safeio.errors import CacheWarning, ConfigError

__all__ = [
    "ENV_SWITCH",
    "MAX_BYTES",
    "PRUNE_AFTER_DAYS",
    "Built",
    "CacheInfo",
    "cache_dir",
    "cached_build",
    "design_key",
    "design_sources_digest",
    "enabled",
]

#: Environment variable that turns the cache off when set to 0, off, false or no.
ENV_SWITCH = "HMV_LPV_CACHE"
#: Entries (and lock files) not used for this many days are removed when a new entry is written.
PRUNE_AFTER_DAYS = 30.0
#: Beyond this many bytes of entries the least recently used go (a study drawing nominal models
#: or design parameters per run writes one entry, about 60 KiB for lpv_ref9, per run).
MAX_BYTES = 100 * 2**20
#: Packages whose every source file is part of the key (a design depends on all of them).
_SOURCE_PACKAGES = ("safeio", "nonlinear", "lpv")
_PACKAGES = ("numpy", "scipy", "cvxpy", "clarabel", "scs", "control", "numba")
_OFF = ("0", "off", "false", "no")
#: The stored design type of each kind, the check that recomputes its figures
#: (:mod:`lpv.analysis.recompute`, :mod:`lpv.synthesis.vehicle_of_entry`,
#: :mod:`lpv.synthesis.pdlf_entry`) and the type of its verification.
_KINDS = {
    "regional": (RegionalDesign, recompute_regional, Verification),
    "lqr": (LqrDesign, recompute_lqr, Verification),
    "lpv_of": (StoredOfDesign, recompute_lpv_of, FlownCheck),
    "pdlf": (StoredPdlfDesign, recompute_pdlf, Verification),
}


@dataclass(frozen=True)
class CacheInfo:
    """Where a design came from.

    Attributes
    ----------
    hit : bool
        Served from the cache (no LMI solved; the entry re-checked, module docstring).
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
    return {
        "python": sys.version,
        "machine": platform.machine(),
        "packages": versions,
        "sources": design_sources_digest(),
        "compiled": source_digest(),
    }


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


#: Fields of the nominal model that no design sees, with the value its key records for each (the
#: JSON dump of the default: ``null`` for an infinite limit, none).
#: The surfaces' rate limit: every design is computed from the model linearised about a trim
#: (:mod:`lpv.linearize`, :mod:`lpv.gridded_build`), where a surface is at its command. The
#: linearisation's largest step of a surface's error, ``eps^(1/3)`` rad, asks for a rate of
#: ``w2 e / (2 z2)``, about 0.04 deg/s for the 25 Hz actuator, and the model admits no limit
#: below 1 deg/s, so the limit's clip is never reached: the linear data, hence the design, are
#: the same bits for every limit (tested), and a model flown with the realistic flight computer's
#: limit finds the design of the ideal one. The entry served is still re-checked on the model
#: asked for (module notes).
DESIGN_BLIND_FIELDS = {"surface_rate_limit_deg_s": None}


def _design_view(dumped: dict) -> dict:
    """The nominal model's JSON dump as the key records it (:data:`DESIGN_BLIND_FIELDS`)."""
    return {**dumped, **{k: v for k, v in DESIGN_BLIND_FIELDS.items() if k in dumped}}


def design_key(kind: str, nominal, spec) -> str | None:
    """Cache key of a design, or None when the nominal model cannot be described (no caching).

    Parameters
    ----------
    kind : str
        Name of the design function: ``"regional"``, ``"lqr"``, ``"lpv_of"`` or ``"pdlf"``.
    nominal : VehicleModel
        The nominal model the design is made for.
    spec : RegionalSpec or LqrSpec
        The design specification.

    Returns
    -------
    str or None
        32 hex digits of SHA-256 over the model (without :data:`DESIGN_BLIND_FIELDS`), the spec
        and the environment.
    """
    dump = getattr(nominal, "model_dump_json", None)
    if dump is None:
        return None
    payload = {
        "format": FORMAT,
        "kind": kind,
        "nominal_type": type(nominal).__qualname__,
        "nominal": _design_view(json.loads(dump())),
        "spec": encode(spec, None),
        "environment": _environment(),
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:32]


def _spec_difference(stored, requested, prefix: str) -> str:
    """The first field (dotted) where two specifications differ, with both values, or ''."""
    a, b = stored.model_dump(), requested.model_dump()
    for name in type(requested).model_fields:
        x, y = getattr(stored, name, None), getattr(requested, name)
        if isinstance(y, Spec) and type(x) is type(y):
            inner = _spec_difference(x, y, f"{prefix}.{name}")
            if inner:
                return inner
        elif a.get(name) != b[name]:
            return f"{prefix}.{name}: stored {a.get(name)!r}, requested {b[name]!r}"
    return ""


def _trusted(entry, kind: str, nominal, spec, keep):
    """The entry with every figure recomputed, else ``(None, why)``.

    Recomputed by :mod:`lpv.analysis.recompute` if it is a design of ``spec`` that would have been
    stored.
    """
    design, verification = entry
    if type(design.spec) is not type(spec):
        return None, (
            f"entry of a {type(design.spec).__name__}, not a {type(spec).__name__}; ignored"
        )
    differs = _spec_difference(design.spec, spec, spec.prefix)
    if differs:
        return None, f"entry of another specification ({differs}); ignored"
    try:
        if not keep(design):
            return None, "entry of a design that is never stored (not certified); ignored"
        design, why = _KINDS[kind][1](nominal, design)
    except Exception as err:  # noqa: BLE001 - an entry that cannot be recomputed is a miss
        return None, f"entry cannot be recomputed ({type(err).__name__}: {err}); ignored"
    if design is None:
        return None, f"entry does not hold up: {why}; ignored"
    return (design, verification), ""


def _load(path: Path, key: str, kind: str, nominal, spec, keep):
    entry, why = read_entry(path, key, _KINDS[kind][0], _KINDS[kind][2])
    if entry is None:
        return None, why
    return _trusted(entry, kind, nominal, spec, keep)


def _prune(directory: Path) -> None:
    """Remove old entries, stale temporary files, and the least recently used beyond MAX_BYTES.

    Old entries: unused for PRUNE_AFTER_DAYS. Beyond MAX_BYTES the least recently used go, down to
    80 % of it.
    """
    now = time.time()
    kept = []
    for entry in directory.iterdir():
        with contextlib.suppress(OSError):
            st = entry.lstat()
            if not stat.S_ISREG(st.st_mode):
                continue
            age = now - st.st_mtime
            if (entry.suffix in (".npz", ".lock") and age > PRUNE_AFTER_DAYS * 86_400.0) or (
                entry.suffix == ".tmp" and age > 3600.0
            ):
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
    """Exclusive lock on ``path`` where the platform has ``fcntl``; none (a duplicate solve at
    worst) where it has not, or where ``path`` cannot be opened or is not a regular file (opened
    with ``O_NONBLOCK``, so a named pipe does not block)."""
    try:
        import fcntl
    except ImportError:
        yield
        return
    flags = os.O_WRONLY | os.O_CREAT | os.O_APPEND | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags, 0o644)
    except OSError:  # an unusable folder (the store then says why), or a pipe with no reader
        if os.path.lexists(path) and not stat.S_ISREG(os.lstat(path).st_mode):
            warnings.warn(
                CacheWarning(
                    f"design cache lock {path} is not a regular file; going on without it"
                ),
                stacklevel=4,
            )
        yield
        return
    with os.fdopen(fd, "ab") as fh:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            warnings.warn(
                CacheWarning(
                    f"design cache lock {path} is not a regular file; going on without it"
                ),
                stacklevel=4,
            )
            yield
            return
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _times(design, verification):
    syn = [r.synthesis for r in getattr(design, "regions", ()) if hasattr(r, "synthesis")]
    return {
        "design_time_s": design.design_time_s,
        "verify_time_s": None if verification is None else verification.time_s,
        "solve_time_s": sum(s.solve_time_s for s in syn) if syn else None,
        "compile_time_s": sum(s.compile_time_s for s in syn) if syn else None,
    }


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


def cached_build(
    kind: str,
    nominal,
    spec,
    *,
    design,
    verify=None,
    keep=lambda d: True,
    cache: bool = True,
    recheck=None,
) -> Built:
    """The design of ``spec`` on ``nominal``, from the cache or built (and then stored).

    Parameters
    ----------
    kind : str
        Name of the design function (part of the key): ``"regional"``, ``"lqr"``, ``"lpv_of"``
        or ``"pdlf"``.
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
    if kind not in _KINDS:
        raise ConfigError("kind", f"must be one of {sorted(_KINDS)}", kind)
    if not audit.active():
        return _cached_build(kind, nominal, spec, design, verify, keep, cache, recheck)
    cpu = time.process_time()
    built = _cached_build(kind, nominal, spec, design, verify, keep, cache, recheck)
    audit.record(
        "design",
        kind=kind,
        key=built.info.key or design_key(kind, nominal, spec),
        hit=built.info.hit,
        solved=not built.info.hit and not built.info.reason.startswith("stored design"),
        stored=built.info.stored,
        cpu_s=round(time.process_time() - cpu, 4),
    )
    return built


def _cached_build(kind, nominal, spec, design, verify, keep, cache, recheck) -> Built:
    start = time.perf_counter()
    on, why_off = enabled(cache)
    key = design_key(kind, nominal, spec) if on else None
    if key is None:
        d = design()
        v = verify(d) if verify is not None else None
        reason = why_off or "cache off (the nominal model has no model_dump_json)"
        return Built(
            d,
            v,
            CacheInfo(
                False, None, None, False, reason, time.perf_counter() - start, **_times(d, v)
            ),
        )
    directory = cache_dir()
    path = directory / f"{key}.npz"
    entry, why = _load(path, key, kind, nominal, spec, keep)
    if entry is None or (verify is not None and entry[1] is None):
        with contextlib.suppress(OSError):
            directory.mkdir(parents=True, exist_ok=True)
        with _lock(directory / f"{key}.lock"):
            if entry is None:  # another process may have stored it while we waited
                entry, why = _load(path, key, kind, nominal, spec, keep)
            if entry is None or (verify is not None and entry[1] is None):
                _warn_ignored(path, why)
                return _build_and_store(path, key, entry, design, verify, keep, why, start)
    d, v = entry
    fresh, rejected = _recheck(d, v, verify if recheck is None else recheck)
    if rejected:
        why = f"entry {rejected}; designed again"
        _warn_ignored(path, why)
        with _lock(directory / f"{key}.lock"):
            return _build_and_store(path, key, None, design, verify, keep, why, start)
    with contextlib.suppress(OSError):
        os.utime(path)
    checked = verify is not None or recheck is not None
    info = CacheInfo(
        True,
        key,
        str(path),
        False,
        "hit (re-verified)" if checked else "hit",
        time.perf_counter() - start,
        **_times(d, v),
    )
    return Built(d, fresh if verify is not None else None, info)


def _warn_ignored(path: Path, why: str) -> None:
    """One CacheWarning for an entry that exists and is not used (none for a plain miss)."""
    if why and why != "no entry":
        warnings.warn(CacheWarning(f"design cache entry {path.name}: {why}"), stacklevel=4)


def _recheck(design, stored, recheck):
    """``(verification, '')``: the fresh verification of a loaded entry (with the stored one's
    original time), or ``(None, why)`` when it contradicts the design's certificate or differs
    from the stored one (module docstring)."""
    if recheck is None:
        return stored, ""
    fresh = recheck(design)
    if fresh is None:
        return stored, ""
    if not fresh.agrees:
        return None, (
            "failed its re-verification: the certificate does not hold on the current "
            "model's plants"
        )
    if stored is None:  # stored without a verification: the certificate check above is the check
        return fresh, ""
    names = ("sigma_deg", "decay", "hinf", "decay_with_actuators", "covered")
    for name in getattr(fresh, "compared_fields", names):
        a, b = np.asarray(getattr(fresh, name)), np.asarray(getattr(stored, name))
        if a.shape != b.shape or not np.allclose(a, b, rtol=1e-9, atol=1e-12, equal_nan=True):
            return None, f"failed its re-verification: the stored {name} differs from the fresh one"
    return dataclasses.replace(fresh, time_s=stored.time_s), ""


def _build_and_store(path, key, entry, design, verify, keep, why, start) -> Built:
    if entry is None:
        d, reason = design(), f"miss: {why}"
    else:
        d, reason = entry[0], "stored design without verification: verified now"
    v = verify(d) if verify is not None else None
    stored = False
    if not keep(d):
        reason += "; not stored (design not certified)"
    elif os.path.lexists(path) and not stat.S_ISREG(os.lstat(path).st_mode):
        reason += "; not stored (the entry's path is not a regular file the cache wrote)"
    else:
        try:
            write_entry(path, key, d, v)
            _prune(path.parent)
            stored = True
        except (OSError, TypeError, ValueError) as err:
            reason += f"; not stored ({type(err).__name__}: {err})"
    info = CacheInfo(
        False, key, str(path), stored, reason, time.perf_counter() - start, **_times(d, v)
    )
    return Built(d, v, info)
