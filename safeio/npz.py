"""Reading a user's ``.npz`` file within stated bounds, checked before any array is unpacked.

An ``.npz`` file is a zip archive of ``.npy`` members, each a short header (dtype, shape) and
the data. :func:`read_npz_headers` reads only the zip's directory and each member's header, so
the sizes an array would take are known before a byte of its data is decompressed: a member
whose header declares more than the stated bytes, a zip member declaring a larger uncompressed
size than the limit (a highly compressible "zip bomb"), an object or unknown dtype, or a
damaged header is refused with one line. :func:`read_npz` then unpacks the members that passed,
and a file whose data stops early (truncated) or does not match its checksum is refused too.
"""

from __future__ import annotations

import math
import zipfile
import zlib
from dataclasses import dataclass

import numpy as np
from numpy.lib import format as npy_format

from safeio.errors import ConfigError
from safeio.files import open_regular_file

#: the longest ``.npy`` header read [bytes] (numpy's own default bound)
MAX_HEADER_BYTES = 10_000
#: the most members an ``.npz`` file may hold, unless the reader states its own bound
MAX_MEMBERS = 64
#: the dtype kinds of numbers: bool, signed and unsigned integers, floats
NUMBER_KINDS = "biuf"


@dataclass(frozen=True)
class ArrayHeader:
    """What an ``.npy`` member declares, before its data is read.

    Parameters
    ----------
    name : str
        The array's key (the member's name without ``.npy``).
    shape : tuple of int
        The declared shape.
    dtype : numpy.dtype
        The declared element type.
    nbytes : int
        The declared data size, ``prod(shape) * itemsize`` [bytes].
    """

    name: str
    shape: tuple
    dtype: np.dtype
    nbytes: int


def _header_of(member, name: str, what: str) -> tuple[tuple, np.dtype]:
    try:
        version = npy_format.read_magic(member)
        readers = {
            (1, 0): npy_format.read_array_header_1_0,
            (2, 0): npy_format.read_array_header_2_0,
        }
        if version not in readers:
            raise ValueError(f"format version {version}")
        shape, _, dtype = readers[version](member, max_header_size=MAX_HEADER_BYTES)
    except (
        ValueError,
        EOFError,
        OSError,
        SyntaxError,
        TypeError,
        zipfile.BadZipFile,
        zlib.error,
    ) as error:
        detail = str(error).splitlines()[0][:80] if str(error) else type(error).__name__
        raise ConfigError(what, f"array {name!r} has a damaged .npy header ({detail})") from None
    return shape, dtype


def read_npz_headers(
    path,
    what: str,
    *,
    max_file_bytes: int,
    max_array_bytes: int,
    kinds: str = NUMBER_KINDS + "U",
    max_members: int = MAX_MEMBERS,
) -> dict[str, ArrayHeader]:
    """The declared shape and dtype of every array of an ``.npz`` file, without unpacking them.

    Parameters
    ----------
    path : str or path-like
        The file (a regular file only: :func:`safeio.files.open_regular_file`).
    what : str
        The option or field the errors name (``"--system"``).
    max_file_bytes : int
        The largest file accepted [bytes].
    max_array_bytes : int
        The largest declared size of one array, and of all together [bytes]; the zip's declared
        uncompressed sizes are held to it too.
    kinds : str, optional
        The dtype kinds accepted (numpy ``dtype.kind`` letters).
    max_members : int, optional
        The most arrays the file may hold (default :data:`MAX_MEMBERS`).

    Returns
    -------
    dict
        Array key -> :class:`ArrayHeader`, in the file's order.

    Raises
    ------
    ConfigError
        On ``what``: not a regular file, too large, not a zip archive, too many members, a member
        that is not ``.npy``, a damaged header, a dtype outside ``kinds`` or a declared size over
        the limits; the message states the limit.
    """
    with open_regular_file(path, what, max_bytes=max_file_bytes) as handle:
        return _headers(handle, what, max_array_bytes, kinds, max_members)


def _archive(handle, what: str) -> zipfile.ZipFile:
    try:
        return zipfile.ZipFile(handle)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError, ValueError):
        raise ConfigError(
            what, "is not an .npz file (a zip archive of .npy arrays), or it is truncated"
        ) from None


def _headers(
    handle, what: str, max_array_bytes: int, kinds: str, max_members: int = MAX_MEMBERS
) -> dict[str, ArrayHeader]:
    with _archive(handle, what) as archive:
        infos = archive.infolist()
        if len(infos) > max_members:
            raise ConfigError(what, f"holds {len(infos)} arrays; at most {max_members} are read")
        declared = sum(info.file_size for info in infos)
        slack = len(infos) * (MAX_HEADER_BYTES + 16)
        if declared > max_array_bytes + slack:
            raise ConfigError(
                what,
                f"declares {declared} bytes once unpacked, more than the "
                f"{max_array_bytes} bytes (at most) read",
            )
        headers: dict[str, ArrayHeader] = {}
        for info in infos:
            if not info.filename.endswith(".npy") or info.is_dir():
                raise ConfigError(what, f"holds {info.filename!r}, which is not an .npy array")
            name = info.filename[:-4]
            try:
                member = archive.open(info)
            except (zipfile.BadZipFile, NotImplementedError, RuntimeError, OSError) as error:
                raise ConfigError(
                    what, f"array {name!r} cannot be unpacked ({type(error).__name__})"
                ) from None
            with member:
                shape, dtype = _header_of(member, name, what)
            if dtype.hasobject or dtype.kind not in kinds or dtype.fields is not None:
                raise ConfigError(
                    what, f"array {name!r} has dtype {dtype.str}; only numbers (and text) are read"
                )
            nbytes = math.prod(shape) * dtype.itemsize
            if nbytes > max_array_bytes or nbytes > info.file_size:
                rule = (
                    f"more than the {max_array_bytes} bytes (at most) read"
                    if nbytes > max_array_bytes
                    else f"more than the {info.file_size} bytes its file holds (a forged header)"
                )
                raise ConfigError(
                    what, f"array {name!r} declares shape {tuple(shape)} ({nbytes} bytes), {rule}"
                )
            headers[name] = ArrayHeader(name, tuple(shape), dtype, nbytes)
        total = sum(h.nbytes for h in headers.values())
        if total > max_array_bytes:
            raise ConfigError(
                what,
                f"declares {total} bytes of arrays, more than the "
                f"{max_array_bytes} bytes (at most) read",
            )
        return headers


def read_npz(
    path,
    what: str,
    *,
    max_file_bytes: int,
    max_array_bytes: int,
    check=None,
    kinds: str = NUMBER_KINDS + "U",
    max_members: int = MAX_MEMBERS,
) -> dict[str, np.ndarray]:
    """Every array of an ``.npz`` file, after its declared shapes passed the checks.

    Parameters
    ----------
    path : str or path-like
        The file (a regular file only).
    what : str
        The option or field the errors name.
    max_file_bytes, max_array_bytes : int
        As for :func:`read_npz_headers` [bytes].
    check : callable, optional
        ``check(headers)``, called with the :class:`ArrayHeader` of every array before any data
        is unpacked; it raises a ConfigError for shapes the caller refuses.
    kinds : str, optional
        The dtype kinds accepted.
    max_members : int, optional
        The most arrays the file may hold (default :data:`MAX_MEMBERS`).

    Returns
    -------
    dict
        Array key -> array, in the file's order.

    Raises
    ------
    ConfigError
        On ``what``: as :func:`read_npz_headers`, whatever ``check`` raises, or a member whose
        data is truncated or damaged.
    """
    with open_regular_file(path, what, max_bytes=max_file_bytes) as handle:
        headers = _headers(handle, what, max_array_bytes, kinds, max_members)
        if check is not None:
            check(headers)
        handle.seek(0)
        arrays = {}
        with _archive(handle, what) as archive:
            for name in headers:
                try:
                    with archive.open(name + ".npy") as member:
                        arrays[name] = npy_format.read_array(
                            member, allow_pickle=False, max_header_size=MAX_HEADER_BYTES
                        )
                except (ValueError, EOFError, OSError, zipfile.BadZipFile, zlib.error) as error:
                    raise ConfigError(
                        what, f"array {name!r} is truncated or damaged ({type(error).__name__})"
                    ) from None
        return arrays
