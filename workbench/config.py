"""Configuration: named scenarios, TOML files, and readable validation errors.

A configuration file (TOML) has at most these tables::

    [scenario]             # base = a named scenario, then any Scenario field
    base = "paper"
    duration_s = 20.0
    [scenario.reference]   # nested models as sub-tables: vehicle, mismatch, reference
    attitude_deg = [5.0, 8.15, -4.0]

    [controllers.ptadp]    # keyword parameters of each controller, by registry name
    T_c = 1.5

    [report]               # report settings (workbench.report)

Every rejected value raises :class:`~workbench.errors.ConfigError` naming the
field (dotted path), the value and the allowed range; unknown keys get a
close-match suggestion.
"""

from __future__ import annotations

import difflib
import tomllib
from pathlib import Path

from pydantic import BaseModel, ValidationError

from nonlinear.scenario import SCENARIOS, Scenario
from workbench.errors import ConfigError, unknown_name

TOP_LEVEL_TABLES = ("scenario", "controllers", "report", "study")


def _fields_at(model: type[BaseModel], loc: tuple) -> list[str]:
    """Field names of the (nested) model at ``loc``, for suggestions."""
    for key in loc[:-1]:
        field = model.model_fields.get(str(key))
        annotation = getattr(field, "annotation", None)
        if not (isinstance(annotation, type) and issubclass(annotation, BaseModel)):
            return []
        model = annotation
    return list(model.model_fields)


def validation_error(exc: ValidationError, prefix: str, model: type[BaseModel]) -> ConfigError:
    """Turn the first pydantic error into a ConfigError with a dotted field name."""
    err = exc.errors(include_url=False)[0]
    loc = tuple(err["loc"])
    field = ".".join([prefix, *map(str, loc)]) if loc else prefix
    if err["type"] == "extra_forbidden":
        close = difflib.get_close_matches(str(loc[-1]), _fields_at(model, loc), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        return ConfigError(field, f"unknown key{hint}")
    message = err["msg"]
    if message.startswith("Value error, "):
        message = message[len("Value error, "):]
    value = err.get("input", ...)
    if err["type"] == "missing":
        value = ...
    if isinstance(value, dict):
        value = ...
    return ConfigError(field, message.replace("Input should be", "must be"), value)


def build_scenario(base: str | Scenario = "paper", **fields) -> Scenario:
    """A named scenario (or a Scenario) with validated changes.

    Parameters
    ----------
    base : str or Scenario
        One of :data:`nonlinear.scenario.SCENARIOS` or a Scenario.
    **fields
        Scenario fields; nested models as dicts (``reference={"attitude_deg": ...}``).
    """
    if isinstance(base, str):
        if base not in SCENARIOS:
            raise unknown_name("scenario", base, SCENARIOS)
        base = SCENARIOS[base]()
    try:
        return base.replace(**fields)
    except ValidationError as exc:
        raise validation_error(exc, "scenario", Scenario) from None


def read_toml(path) -> dict:
    """Read a TOML configuration file; malformed or empty files are ConfigErrors."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError("config", "file not found", str(path))
    text = path.read_text(encoding="utf-8", errors="replace")
    if not text.strip():
        raise ConfigError("config", f"file {path} is empty; expected TOML tables such as [scenario]")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("config", f"file {path} is not valid TOML: {exc}") from None
    for key in data:
        if key not in TOP_LEVEL_TABLES:
            raise unknown_name("config table", key, TOP_LEVEL_TABLES)
        if not isinstance(data[key], dict):
            raise ConfigError(key, "must be a TOML table ([" + key + "])", data[key])
    return data


def scenario_from_config(data: dict, default: str = "paper") -> Scenario:
    """The scenario of a configuration dict (``[scenario]`` table, ``base`` key)."""
    table = dict(data.get("scenario", {}))
    base = table.pop("base", default)
    if not isinstance(base, str):
        raise ConfigError("scenario.base", "must be a scenario name", base)
    return build_scenario(base, **table)


def controller_params(data: dict, name: str) -> dict:
    """Keyword parameters of controller ``name`` from ``[controllers.<name>]``."""
    tables = data.get("controllers", {})
    from nonlinear.controllers import REGISTRY
    for key in tables:
        if key not in REGISTRY:
            raise unknown_name("controllers", key, REGISTRY)
        if not isinstance(tables[key], dict):
            raise ConfigError(f"controllers.{key}", "must be a table of parameters", tables[key])
    return dict(tables.get(name, {}))
