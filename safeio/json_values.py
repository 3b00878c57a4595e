"""Strict JSON values: every non-finite float (an unstable point's norm) becomes null."""

from __future__ import annotations

import numpy as np

__all__ = ["strict_json"]


def strict_json(value):
    """``value`` with every non-finite float as None (an unstable point's norm): strict JSON.

    Parameters
    ----------
    value : object
        A JSON-ready value: dicts, lists and tuples are walked.

    Returns
    -------
    object
        The same structure, tuples as lists, every inf or NaN float replaced by None.
    """
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value
