"""Checks of single parameter values, for code that validates outside a description model.

Each returns the value converted (``float``, ``ndarray`` or ``bool``) or raises
:class:`~safeio.errors.ConfigError` naming the field and the rule it breaks.
"""

from __future__ import annotations

import numpy as np

from safeio.errors import ConfigError


def check_positive(field: str, value: float, *, allow_zero: bool = False) -> float:
    """Validate a finite positive (or non-negative) scalar; return it as float.

    Parameters
    ----------
    field : str
        The name the error gives (``"controller.k_p"``).
    value : float
        The value to check.
    allow_zero : bool, optional
        Accept 0 as well.

    Returns
    -------
    float
        ``value`` as a float.

    Raises
    ------
    safeio.errors.ConfigError
        For a value that is not a real number, not finite, or not > 0 (>= 0 with ``allow_zero``).
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(field, "must be a real number", value) from None
    if not np.isfinite(v):
        raise ConfigError(field, "must be finite", value)
    if v < 0 or (v == 0 and not allow_zero):
        raise ConfigError(field, "must be >= 0" if allow_zero else "must be > 0", value)
    return v


def check_vector(field: str, value, size: int, *, positive: bool = False,
                 allow_zero: bool = True) -> np.ndarray:
    """Validate a finite vector of ``size`` entries (scalars are broadcast).

    Parameters
    ----------
    field : str
        The name the error gives (``"controller.k_p"``).
    value : float or array_like
        A number (used for every entry) or ``size`` numbers.
    size : int
        The number of entries.
    positive : bool, optional
        Every entry must be >= 0 (> 0 unless ``allow_zero``).
    allow_zero : bool, optional
        With ``positive``, accept entries equal to 0.

    Returns
    -------
    numpy.ndarray
        A new float array of shape ``(size,)``.

    Raises
    ------
    safeio.errors.ConfigError
        For a wrong length, a non-number, a non-finite entry or a negative one when ``positive``.
    """
    try:
        v = np.broadcast_to(np.asarray(value, dtype=float), (size,)).copy()
    except (TypeError, ValueError):
        raise ConfigError(field, f"must be a number or a list of {size} numbers", value) from None
    if not np.all(np.isfinite(v)):
        raise ConfigError(field, "must be finite", value)
    if positive and (np.any(v < 0) or (not allow_zero and np.any(v == 0))):
        raise ConfigError(field, "every entry must be > 0" if not allow_zero else "every entry must be >= 0", value)
    return v


def check_bool(field: str, value) -> bool:
    """Validate a switch: only True or False (a string such as ``"no"`` is not read as True).

    Parameters
    ----------
    field : str
        The name the error gives (``"controller.k_p"``).
    value : bool
        The value to check (a NumPy boolean is accepted).

    Returns
    -------
    bool
        ``value`` as a Python bool.

    Raises
    ------
    safeio.errors.ConfigError
        For anything but True or False.
    """
    if not isinstance(value, (bool, np.bool_)):
        raise ConfigError(field, "must be a boolean: True or False in Python, true or false in TOML", value)
    return bool(value)
