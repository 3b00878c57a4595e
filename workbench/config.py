"""Configuration: named scenarios, TOML files, and readable validation errors.

A configuration file (TOML) has at most these tables::

    [scenario]             # base = a named scenario, then any Scenario field
    base = "paper"
    duration_s = 20.0
    [scenario.reference]   # nested models as sub-tables: vehicle, mismatch, reference, guards
    attitude_deg = [5.0, 8.15, -4.0]
    [scenario.guards]      # physical limits: "off", "warn" (default for alpha) or "stop"
    alpha = "stop"         # alpha outside the aerodynamic fits' range
    rates = "warn"         # |p|, |q| or |r| above rates_limit_deg_s
    rates_limit_deg_s = 100.0

    [controllers.ptadp]    # keyword parameters of each controller, by registry name
    T_c = 1.5

    [report]               # report settings (workbench.report)

Every rejected value raises :class:`~safeio.errors.ConfigError` naming the
field (dotted path), the value and the allowed range; unknown keys get a
close-match suggestion.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from nonlinear.scenario import Scenario, build_scenario
from safeio.errors import ConfigError, unknown_name
from safeio.files import read_regular_bytes

TOP_LEVEL_TABLES = ("scenario", "controllers", "report", "study")


#: largest configuration file read [bytes], and deepest nesting of its tables and lists
MAX_CONFIG_BYTES = 1_000_000
MAX_CONFIG_DEPTH = 8


def _depth(value, level: int = 0) -> int:
    if isinstance(value, dict):
        return max((_depth(v, level + 1) for v in value.values()), default=level + 1)
    if isinstance(value, list):
        return max((_depth(v, level + 1) for v in value), default=level + 1)
    return level


def read_toml(path, tables=TOP_LEVEL_TABLES, field: str = "config") -> dict:
    """Read a TOML configuration file; malformed, empty or oversized files are ConfigErrors.

    Parameters
    ----------
    path : path-like
        The TOML file.
    tables : sequence of str
        The top-level tables the file may hold (default: a run or study configuration).
    field : str
        The name errors are reported under (``config``, ``--config``).

    Returns
    -------
    dict
        The file's tables, as ``tomllib`` reads them.
    """
    path = Path(path)
    if not path.exists():
        raise ConfigError(field, "file not found", str(path))
    if path.is_dir():
        raise ConfigError(field, "must be a TOML file, not a directory", str(path))
    # a regular file only (a pipe or a device is refused before a byte is read), size-bounded
    text = read_regular_bytes(path, MAX_CONFIG_BYTES, field).decode("utf-8", errors="replace")
    if not text.strip():
        raise ConfigError(field, f"file {path} is empty; expected TOML tables such as [scenario]")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(field, f"file {path} is not valid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(
            field, f"file {path} nests its values too deeply for a configuration"
        ) from None
    except ValueError as exc:  # an integer longer than Python converts (sys.get_int_max_str_digits)
        raise ConfigError(field, f"file {path} holds a value that cannot be read: {exc}") from None
    depth = _depth(data)
    if depth > MAX_CONFIG_DEPTH:
        raise ConfigError(
            field,
            f"file {path} nests tables or lists {depth} deep; at most "
            f"{MAX_CONFIG_DEPTH} are meaningful",
        )
    for key in data:
        if key not in tables:
            raise unknown_name(f"{field} table", key, tables)
        if not isinstance(data[key], dict):
            raise ConfigError(key, "must be a TOML table ([" + key + "])", data[key])
    return data


def scenario_from_config(
    data: dict, default: str = "paper", *, base: str | None = None
) -> Scenario:
    """The scenario of a configuration dict (``[scenario]`` table, ``base`` key).

    Parameters
    ----------
    data : dict
        The configuration (:func:`read_toml`).
    default : str
        The base scenario when neither ``base`` nor the file names one.
    base : str, optional
        A base given on the command line: it wins over the file's ``base`` (the file's other
        ``[scenario]`` fields still apply on top of it).

    Returns
    -------
    nonlinear.scenario.Scenario
        The validated scenario.
    """
    table = dict(data.get("scenario", {}))
    from_file = table.pop("base", default)
    base = from_file if base is None else base
    if not isinstance(base, str):
        raise ConfigError("scenario.base", "must be a scenario name", base)
    return build_scenario(base, **table)


def controller_params(data: dict, name: str) -> dict:
    """Keyword parameters of controller ``name`` from ``[controllers.<name>]``.

    The schema of each ``[controllers.<name>]`` table is that controller's parameter
    declaration (:func:`hmv.registry.parameter_table`). Every ``[controllers.*]`` table is
    checked, not only ``name``'s: an unknown controller or parameter anywhere in the file
    (with a close-match suggestion) or a value outside its declared range
    (``<controller>.<param>``) is an error, so a typo is never silently ignored.

    Parameters
    ----------
    data : dict
        The configuration (:func:`read_toml`).
    name : str
        The registered controller whose parameters are wanted.

    Returns
    -------
    dict
        Its keyword parameters (empty when the file has no table for it).
    """
    from hmv.registry import REGISTRY, controller_class, controller_parameters

    tables = data.get("controllers", {})
    for key, table in tables.items():
        if key not in REGISTRY:
            raise unknown_name("controllers", key, REGISTRY)
        if not isinstance(table, dict):
            raise ConfigError(f"controllers.{key}", "must be a table of parameters", table)
        known = controller_parameters(key)
        for param in table:
            if param not in known:
                error = unknown_name(f"controllers.{key}", param, known)
                raise ConfigError(f"controllers.{key}.{param}", str(error).split(": ", 1)[1])
        controller_class(key).Params.validate_under(key, table)
    return dict(tables.get(name, {}))
