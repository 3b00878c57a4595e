"""Storage format of a design-cache entry (:mod:`lpv.cache`), and its bounded reading.

One compressed ``.npz`` (loaded with ``allow_pickle=False``) holding a JSON description
``meta`` of the object tree - whitelisted dataclasses and specs (:class:`lpv.specs.Spec`) by
name, tuples, scalars - whose arrays and NumPy scalars are the members ``a0, a1, ...``, with the
entry's key, the format number and the schedule table the design rebuilds (laid out flat,
``numpy.asarray`` of it).

An entry is read only if it is a regular file (:func:`safeio.files.read_regular_bytes`: a named
pipe or device is refused without blocking) of at most
:data:`MAX_ENTRY_BYTES`, and only if the arrays its members declare (their ``.npy`` headers,
read before any array is) add up to at most :data:`MAX_UNPACKED_BYTES`.
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import zipfile
from pathlib import Path

import numpy as np
from numpy.lib import format as npy_format

from lpv.analysis.verify import Verification
from lpv.linearize import DesignPoint, Trim
from lpv.specs import LmiSpec, Weights
from lpv.synthesis.lmi import Attempt, PointResult, Synthesis
from lpv.synthesis.lqr import LqrDesign, LqrRegion, LqrSpec
from lpv.synthesis.pdlf_design import PdlfDesign, PdlfSpec
from lpv.synthesis.pdlf_entry import StoredPdlfDesign
from lpv.synthesis.pdlf_synthesis import PdlfOptions
from lpv.synthesis.regional import RegionalDesign, RegionalSpec, RegionDesign
from lpv.synthesis.relax import Relaxation
from lpv.synthesis.vehicle_of import FlownCheck, LpvOfParams, VehicleOfDesign
from lpv.synthesis.vehicle_of_entry import StoredOfDesign
from safeio.description import Description
from safeio.errors import ConfigError
from safeio.files import atomic_open, read_regular_bytes

__all__ = ["FORMAT", "MAX_ENTRY_BYTES", "MAX_UNPACKED_BYTES", "encode", "read_entry", "write_entry"]

#: Bumped when the storage format changes.
FORMAT = 2
#: Largest entry file read [bytes]; a larger one is a miss (the default design's is about 0.2 MiB).
MAX_ENTRY_BYTES = 16 * 2**20
#: Largest total size the arrays of an entry may declare [bytes].
MAX_UNPACKED_BYTES = 64 * 2**20
_CLASSES = {
    cls.__name__: cls
    for cls in (
        RegionalSpec,
        LmiSpec,
        Weights,
        RegionalDesign,
        RegionDesign,
        DesignPoint,
        Trim,
        Synthesis,
        PointResult,
        Attempt,
        Verification,
        LqrSpec,
        LqrRegion,
        LqrDesign,
        Relaxation,
        LpvOfParams,
        StoredOfDesign,
        FlownCheck,
        PdlfSpec,
        PdlfOptions,
        StoredPdlfDesign,
    )
}


def encode(obj, arrays: list | None):
    """JSON form of an object tree of the whitelisted classes.

    Parameters
    ----------
    obj : object
        A design, verification, spec, array, tuple, list or scalar.
    arrays : list or None
        Where its arrays and NumPy scalars go (replaced by their index); None writes them inline
        (for keys).

    Returns
    -------
    object
        Plain JSON values.

    Raises
    ------
    TypeError
        For an object of a class that is not whitelisted.
    """
    if obj is None or isinstance(obj, (bool, int, float, str)) and not isinstance(obj, np.generic):
        return obj
    if isinstance(obj, (np.ndarray, np.generic)):
        a = np.asarray(obj)
        if arrays is None:
            return {"__inline__": [a.dtype.str, list(a.shape), a.ravel().tolist()]}
        arrays.append(a)
        return {"__array__": len(arrays) - 1}
    if isinstance(obj, tuple):
        return {"__tuple__": [encode(v, arrays) for v in obj]}
    if isinstance(obj, list):
        return [encode(v, arrays) for v in obj]
    if _CLASSES.get(type(obj).__name__) is type(obj):
        names = (
            type(obj).model_fields
            if isinstance(obj, Description)
            else [f.name for f in dataclasses.fields(obj)]
        )
        return {
            "__class__": type(obj).__name__,
            "fields": {name: encode(getattr(obj, name), arrays) for name in names},
        }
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


def write_entry(path: Path, key: str, design, verification) -> None:
    """Write the entry of ``key`` atomically (a temporary file renamed into place).

    Parameters
    ----------
    path : pathlib.Path
        The entry's file.
    key : str
        Its cache key.
    design : RegionalDesign, LqrDesign, VehicleOfDesign or PdlfDesign
        The design (an ``lpv_of`` design is stored as its :class:`StoredOfDesign`, a ``pdlf``
        one as its :class:`~lpv.synthesis.pdlf_entry.StoredPdlfDesign`).
    verification : Verification, FlownCheck or None
        Its default fine-grid verification.
    """
    if isinstance(design, VehicleOfDesign):
        design = StoredOfDesign.of(design)
    elif isinstance(design, PdlfDesign):
        design = StoredPdlfDesign.of(design)
    arrays: list = []
    meta = json.dumps(
        {
            "format": FORMAT,
            "key": key,
            "design": encode(design, arrays),
            "verification": encode(verification, arrays),
            "table": encode(np.asarray(design.schedule_table(), dtype=float), arrays),
        }
    )
    with atomic_open(path, fsync=True) as fh:
        np.savez_compressed(fh, meta=np.array(meta), **{f"a{i}": a for i, a in enumerate(arrays)})


def _entry_bytes(path: Path) -> tuple[bytes | None, str]:
    """The bytes of the entry ``path`` if it is a regular file of at most MAX_ENTRY_BYTES, else
    ``(None, why)`` (:func:`safeio.files.read_regular_bytes`: a named pipe is never opened for a
    blocking read)."""
    if not os.path.lexists(path):
        return None, "no entry"
    try:
        return read_regular_bytes(path, MAX_ENTRY_BYTES, "entry"), ""
    except ConfigError as err:
        return None, f"{err}; ignored"


def _declared_bytes(data: bytes) -> int:
    """Total size of the arrays the ``.npy`` members of an archive declare, from their headers."""
    total = 0
    with zipfile.ZipFile(io.BytesIO(data)) as archive:
        for member in archive.infolist():
            with archive.open(member) as fh:
                version = npy_format.read_magic(fh)
                shape, _, dtype = (
                    npy_format.read_array_header_1_0(fh)
                    if version == (1, 0)
                    else npy_format.read_array_header_2_0(fh)
                )
            if dtype.hasobject:
                raise ValueError(f"member {member.filename} holds Python objects")
            total += int(np.prod(shape, dtype=object)) * dtype.itemsize
    return total


def read_entry(path: Path, key: str, expected: type, verification_type: type = Verification):
    """The design and verification of a readable entry of ``key`` holding an ``expected`` design.

    Parameters
    ----------
    path : pathlib.Path
        The entry's file.
    key : str
        The cache key it must be stored under.
    expected : type
        The design class it must hold (``RegionalDesign``, ``LqrDesign``, ``StoredOfDesign``,
        ``StoredPdlfDesign``).
    verification_type : type, optional
        The class its verification must be, when it holds one.

    Returns
    -------
    entry : tuple or None
        ``(design, verification)`` (the design with ``from_cache=True``), or None.
    why : str
        ``""``, ``"no entry"``, or why the entry is ignored (never raises on a bad file).
    """
    data, why = _entry_bytes(path)
    if data is None:
        return None, why
    try:
        unpacked = _declared_bytes(data)
        if unpacked > MAX_UNPACKED_BYTES:
            return None, (
                f"entry declares {unpacked} bytes unpacked, more than {MAX_UNPACKED_BYTES}; ignored"
            )
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            arrays = {name: npz[name] for name in npz.files}
        meta = json.loads(str(arrays["meta"]))
        if meta.get("format") != FORMAT or meta.get("key") != key:
            return None, "entry of another key or format ignored"
        design = _decode(meta["design"], arrays)
        if type(design) is not expected:
            return None, (
                f"entry holds a {type(design).__name__}, not a {expected.__name__}; ignored"
            )
        design = dataclasses.replace(design, from_cache=True)
        verification = _decode(meta["verification"], arrays)
        if verification is not None and type(verification) is not verification_type:
            return None, f"entry holds a {type(verification).__name__} as its verification; ignored"
        if not np.array_equal(design.schedule_table(), _decode(meta["table"], arrays)):
            return None, "entry rebuilds a different schedule table; ignored"
    except Exception as err:  # noqa: BLE001 - any unreadable file is a miss, never a failure
        return None, f"unreadable entry ignored ({type(err).__name__}: {err})"
    return (design, verification), ""
