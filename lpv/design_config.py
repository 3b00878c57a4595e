"""A regional design specification from a configuration table and command-line options.

It is validated once.

A design file (TOML) has up to three tables, each the fields of one
description model, so the error of a bad value names its key::

    [lpv]                      # lpv.synthesis.regional.RegionalSpec (without lmi and weights)
    n_regions = 4
    sweep_range_deg = [5.0, 25.0]
    overlap_deg = 1.0
    [lmi]                      # lpv.specs.LmiSpec; gamma = "min" minimises the level
    gamma = 3.5
    decay = 0.5
    [weights]                  # lpv.specs.Weights
    W_e = 2000.0

Options override the file key by key (:func:`design_spec`); both go through
the same models, so a value is accepted or refused the same way from either.
"""

from __future__ import annotations

from lpv.specs import LmiSpec, Weights
from lpv.synthesis.regional import RegionalSpec
from safeio.errors import ConfigError

__all__ = ["MINIMISE", "TABLES", "design_spec"]

TABLES = ("lpv", "lmi", "weights")
#: Spellings of "minimise gamma" (TOML has no null).
MINIMISE = ("min", "none", "minimise", "minimize")


def _gamma(value):
    if isinstance(value, str) and value.strip().lower() in MINIMISE:
        return None
    return value


def design_spec(data: dict | None = None, overrides: dict | None = None) -> RegionalSpec:
    """The :class:`RegionalSpec` of a configuration ``data`` with ``overrides`` applied.

    Parameters
    ----------
    data : dict, optional
        Tables ``lpv``, ``lmi``, ``weights`` (a parsed design file).
    overrides : dict, optional
        ``{"lpv": {...}, "lmi": {...}, "weights": {...}}``: values that replace the file's.

    Returns
    -------
    lpv.specs.RegionalSpec
        The validated design specification.

    Raises
    ------
    ConfigError
        On ``<table>.<field>`` for a bad or unknown value, on ``config`` for an unknown table.
    """
    data = {} if data is None else data
    unknown = sorted(set(data) - set(TABLES))
    if unknown:
        raise ConfigError(
            "config", f"unknown table {unknown[0]!r}; a design file has the tables {list(TABLES)}"
        )
    tables = {}
    for name in TABLES:
        table = data.get(name, {})
        if not isinstance(table, dict):
            raise ConfigError(name, "must be a table of fields", table)
        tables[name] = {**table, **((overrides or {}).get(name) or {})}
    for name in ("lmi", "weights"):
        if name in tables["lpv"]:
            raise ConfigError(f"lpv.{name}", f"belongs in its own table [{name}]")
    if "gamma" in tables["lmi"]:
        tables["lmi"]["gamma"] = _gamma(tables["lmi"]["gamma"])
    lmi = LmiSpec.validate_under("lmi", tables["lmi"])
    weights = Weights.validate_under("weights", tables["weights"])
    return RegionalSpec.validate_under("lpv", {**tables["lpv"], "lmi": lmi, "weights": weights})
