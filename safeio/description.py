"""Base of the validated description models (vehicle, mismatch, reference, guards, scenario).

Every description model is frozen, forbids unknown keys and non-finite
numbers, and accepts a number only as a number: ``true`` or ``"20"`` given for
a numeric field is rejected (pydantic would otherwise read them as 1.0 and
20.0). :func:`validation_error` turns a pydantic error into the one-line
:class:`~safeio.errors.ConfigError` every boundary raises.
"""

from __future__ import annotations

import difflib
import re
import types
import typing
from contextvars import ContextVar
from dataclasses import dataclass
from typing import Annotated, ClassVar

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from safeio.errors import ConfigError

_NUMBERS = (int, float)


def _numeric_shape(annotation) -> str | None:
    """``"scalar"`` for int/float fields (optionally None), ``"vector"`` for tuples of numbers,
    ``"switch"`` for bool fields."""
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is tuple:  # entries declared with bounds (entries()) are numbers too
        args = tuple(
            typing.get_args(a)[0] if typing.get_origin(a) is Annotated else a for a in args
        )
    if annotation is bool:
        return "switch"
    if annotation in _NUMBERS:
        return "scalar"
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in args if a is not type(None)]
        return "scalar" if inner and all(a in _NUMBERS for a in inner) else None
    if origin is tuple and args and all(a in _NUMBERS or a is Ellipsis for a in args):
        return "vector"
    return None


#: the :func:`_numeric_shape` of each (description class, field name): a class's fields are fixed
#: once it validates, and the validator below runs for every field of every validation
_SHAPES: dict = {}
_UNSEEN = object()


def _not_a_number(value) -> bool:
    return isinstance(value, (bool, str, bytes))


def _prefix_of(model: type) -> str:
    """The field prefix of a description class: ``VehicleModel`` -> ``vehicle``.

    ``LmiSpec`` -> ``lmi_spec``: the suffix ``Model`` is dropped, the words joined by ``_``.
    """
    name = model.__name__.removesuffix("Model") or model.__name__
    return re.sub(r"(?<!^)(?=[A-Z][a-z])", "_", name).lower()


class Description(BaseModel):
    """A frozen, validated description; unknown keys, NaN, inf and non-numbers are errors."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    @field_validator("*", mode="before")
    @classmethod
    def _numbers_are_numbers(cls, value, info):
        key = (cls, info.field_name)
        shape = _SHAPES.get(key, _UNSEEN)
        if shape is _UNSEEN:
            shape = _SHAPES[key] = _numeric_shape(cls.model_fields[info.field_name].annotation)
        if shape == "scalar" and _not_a_number(value):
            raise ValueError(f"must be a number, not a {type(value).__name__}")
        if (
            shape == "vector"
            and isinstance(value, (list, tuple))
            and any(map(_not_a_number, value))
        ):
            raise ValueError("every entry must be a number")
        if shape == "switch" and not isinstance(value, bool):
            raise ValueError("must be a boolean: True or False in Python, true or false in TOML")
        return value

    def model_copy(self, *, update=None, deep: bool = False):
        """A copy; with ``update``, validated like a new description (pydantic's own copy would
        take any value unchecked).

        Raises
        ------
        ConfigError
            On ``<name>.<field>`` (``scenario.dt_s``) for a rejected value.
        """
        if not update:
            return super().model_copy(deep=deep)
        return self.validate_under(_prefix_of(type(self)), {**self.model_dump(), **update})

    @classmethod
    def validate_under(cls, prefix: str, data: dict):
        """``cls`` validated from ``data``; errors as ConfigError on ``<prefix>.<field>``."""
        if not isinstance(data, dict):
            raise ConfigError(prefix, "must be a table of fields", data)
        try:
            return cls.model_validate(data)
        except ValidationError as exc:
            raise validation_error(exc, prefix, cls) from None

    def _validated(self, data: dict, prefix: str):
        """``type(self)`` validated from ``data``; errors as ConfigError under ``prefix``."""
        try:
            return type(self).model_validate(data)
        except ValidationError as exc:
            raise validation_error(exc, prefix, type(self)) from None


_VALIDATING = ContextVar("_VALIDATING", default=False)


class Spec(Description):
    """A description whose constructor raises ConfigError on ``<prefix>.<field>`` (the user-facing
    specifications: a bad value is one line naming the field and its range).

    Only the outermost construction converts the error: pydantic calls the
    constructors of nested specs, and of ``model_validate``, itself, and they
    must raise its ValidationError for it to name the nested field.
    """

    prefix: ClassVar[str] = "spec"

    def __init__(self, **data):
        if _VALIDATING.get():
            super().__init__(**data)
            return
        token = _VALIDATING.set(True)
        try:
            super().__init__(**data)
        except ValidationError as exc:
            raise validation_error(exc, self.prefix, type(self)) from None
        finally:
            _VALIDATING.reset(token)

    @classmethod
    def validate_under(cls, prefix: str, data: dict):
        token = _VALIDATING.set(True)
        try:
            return super().validate_under(prefix, data)
        finally:
            _VALIDATING.reset(token)

    def _validated(self, data: dict, prefix: str):
        token = _VALIDATING.set(True)
        try:
            return super()._validated(data, prefix)
        finally:
            _VALIDATING.reset(token)

    def replace(self, **changes):
        """A validated copy with some fields changed."""
        return self._validated({**self.model_dump(), **changes}, self.prefix)

    def as_dict(self) -> dict:
        """Plain JSON values of every field (nested specs as tables)."""
        return self.model_dump(mode="json")


def _model_at(model: type[BaseModel], loc: tuple) -> type[BaseModel] | None:
    """The (nested) model class that holds the last key of ``loc``."""
    for key in loc[:-1]:
        field = model.model_fields.get(str(key))
        annotation = getattr(field, "annotation", None)
        if not (isinstance(annotation, type) and issubclass(annotation, BaseModel)):
            return None
        model = annotation
    return model


def _tuple_size(model: type[BaseModel], loc: tuple) -> int | None:
    """Length of the fixed-length tuple field at ``loc``, else None."""
    holder = _model_at(model, loc)
    field = holder.model_fields.get(str(loc[-1])) if holder is not None else None
    if field is None or typing.get_origin(field.annotation) is not tuple:
        return None
    args = typing.get_args(field.annotation)
    return None if Ellipsis in args else len(args)


def validation_error(exc: ValidationError, prefix: str, model: type[BaseModel]) -> ConfigError:
    """The first error of a pydantic ``ValidationError`` as a ConfigError.

    The field is the dotted path under ``prefix`` (``scenario.reference.sweep_end_deg``);
    unknown keys get a close-match suggestion; a model-level rule whose message
    starts with ``"<field>: "`` is reported on that field; a tuple of the wrong
    length says how many entries it needs.

    Parameters
    ----------
    exc : pydantic.ValidationError
        The error pydantic raised while validating ``model``.
    prefix : str
        The dotted path of the model in the configuration (``"scenario"``).
    model : type
        The pydantic model that was validated.

    Returns
    -------
    safeio.errors.ConfigError
        One error naming the field, the allowed range and the value.
    """
    err = exc.errors(include_url=False)[0]
    loc = tuple(err["loc"])
    kind, message, value = err["type"], err["msg"], err.get("input", ...)
    if kind == "extra_forbidden":
        holder = _model_at(model, loc)
        known = list(holder.model_fields) if holder is not None else []
        close = difflib.get_close_matches(str(loc[-1]), known, n=1)
        hint = (
            f"; did you mean {close[0]!r}?"
            if close
            else f"; expected one of {sorted(known)}"
            if known
            else ""
        )
        return ConfigError(".".join([prefix, *map(str, loc)]), f"unknown key{hint}")
    tuple_loc = (
        loc[:-1]
        if kind == "missing" and loc and isinstance(loc[-1], int)
        else loc
        if kind in ("too_long", "tuple_type")
        else ()
    )
    size = _tuple_size(model, tuple_loc) if tuple_loc else None
    if size and kind == "missing":
        return ConfigError(
            ".".join([prefix, *map(str, loc)]),
            f"entry required: must be a list of {size} numbers",
            value,
        )
    if size:
        return ConfigError(
            ".".join([prefix, *map(str, tuple_loc)]), f"must be a list of {size} numbers", value
        )
    if message.startswith("Value error, "):
        message = message[len("Value error, ") :]
        holder = _model_at(model, (*loc, "")) if loc else model
        name, sep, rest = message.partition(": ")  # a dotted name: a field of a nested model
        if sep and holder is not None and name.split(".")[0] in holder.model_fields:
            loc, message, value = (*loc, *name.split(".")), rest, ...
    if (
        kind in _BOUND_ERRORS and len(loc) >= 2 and isinstance(loc[-1], int)
    ):  # an entry of a tuple field
        holder = _model_at(model, loc[:-1])
        row = _entry_row(holder, str(loc[-2])) if holder is not None else None
        if row is not None:
            return ConfigError(
                ".".join([prefix, *map(str, loc[:-1])]),
                f"every entry must be {range_text(row)}",
                value,
            )
    if kind in _BOUND_ERRORS and loc:
        holder = _model_at(model, loc)
        rows = {r.name: r for r in field_table(holder)} if holder is not None else {}
        if str(loc[-1]) in rows:  # the declared range, stated as every other message states it
            return ConfigError(
                ".".join([prefix, *map(str, loc)]),
                f"must be {range_text(rows[str(loc[-1])])}",
                value,
            )
    if kind == "missing" or isinstance(value, dict):
        value = ...
    field = ".".join([prefix, *map(str, loc)]) if loc else prefix
    return ConfigError(field, message.replace("Input should be", "must be"), value)


_BOUND_ERRORS = ("greater_than", "greater_than_equal", "less_than", "less_than_equal")


def entries(
    size: int,
    *,
    ge: float | None = None,
    le: float | None = None,
    gt: float | None = None,
    lt: float | None = None,
):
    """Annotation of a fixed-length tuple of ``size`` numbers, each within the bounds.

    Use as ``initial_rates_deg_s: entries(3, ge=-1000.0, le=1000.0) = Field(...)``; a value
    outside is reported as ``<field>: every entry must be in [-1000, 1000]``.

    Parameters
    ----------
    size : int
        The number of entries.
    ge, le, gt, lt : float, optional
        Bounds of every entry: >=, <=, >, < (None: no bound).

    Returns
    -------
    type
        The annotation ``tuple[Annotated[float, Field(...)], ...]`` of ``size`` entries.
    """
    entry = Annotated[float, Field(ge=ge, le=le, gt=gt, lt=lt)]
    return tuple[(entry,) * size]


def _entry_row(holder: type[BaseModel], name: str) -> FieldRow | None:
    """The bounds of the entries of tuple field ``name`` (declared with :func:`entries`)."""
    field = holder.model_fields.get(name)
    args = typing.get_args(field.annotation) if field is not None else ()
    if not args or typing.get_origin(args[0]) is not Annotated:
        return None
    bounded = type("Entry", (BaseModel,), {"__annotations__": {"x": args[0]}})
    return field_table(bounded)[0]


def range_text(row: FieldRow) -> str:
    """The allowed range of a field as the error messages state it: ``"in (0, 1]"``, ``">= 0"``.

    Parameters
    ----------
    row : FieldRow
        The field's row of :func:`field_table`.

    Returns
    -------
    str
        The range, prefixed by "in" when it has both ends.
    """
    text = row.bounds_text()
    return f"in {text}" if row.lower is not None and row.upper is not None else text


@dataclass(frozen=True)
class FieldRow:
    """One field of a description model, as the docs, the CLI help and the study bounds show it.

    Attributes
    ----------
    name : str
    default : object
    lower, upper : float or None
        Bounds (None: unbounded).
    lower_inclusive, upper_inclusive : bool
    unit : str
        The bracketed unit at the end of the description (``"kg m^2"``), or ``""``.
    description : str
        The description without its unit.
    """

    name: str
    default: object
    lower: float | None
    upper: float | None
    lower_inclusive: bool
    upper_inclusive: bool
    unit: str
    description: str

    def bounds_text(self) -> str:
        """``"[0, 10)"``, ``"> 0"``, ``"any"``: the allowed range as the error messages state it."""
        if self.lower is None and self.upper is None:
            return "any"
        if self.upper is None:
            return f"{'>=' if self.lower_inclusive else '>'} {self.lower:g}"
        if self.lower is None:
            return f"{'<=' if self.upper_inclusive else '<'} {self.upper:g}"
        return (
            f"{'[' if self.lower_inclusive else '('}{self.lower:g}, {self.upper:g}"
            f"{']' if self.upper_inclusive else ')'}"
        )


def field_table(model: type[BaseModel]) -> list[FieldRow]:
    """Every field of ``model`` with its default, bounds, unit and description, in order.

    The one place these are written is the model's ``Field(...)`` declarations: a description
    ends with its unit in brackets (``"fuselage mass [kg]"``).

    Parameters
    ----------
    model : type
        A pydantic model.

    Returns
    -------
    list of FieldRow
        One row per field, in declaration order.
    """
    rows = []
    for name, info in model.model_fields.items():
        lower = upper = None
        lower_inclusive = upper_inclusive = True
        for item in info.metadata:
            for attr, is_lower, inclusive in (
                ("ge", True, True),
                ("gt", True, False),
                ("le", False, True),
                ("lt", False, False),
            ):
                value = getattr(item, attr, None)
                if value is None:
                    continue
                if is_lower:
                    lower, lower_inclusive = float(value), inclusive
                else:
                    upper, upper_inclusive = float(value), inclusive
        if lower is None and upper is None:
            entry = _entry_row(model, name)
            if entry is not None:  # the bounds of every entry of a tuple
                lower, upper = entry.lower, entry.upper
                lower_inclusive, upper_inclusive = entry.lower_inclusive, entry.upper_inclusive
        text = info.description or ""
        unit = ""
        if text.endswith("]") and "[" in text:
            text, _, unit = text[:-1].rpartition("[")
            text = text.rstrip()
        rows.append(
            FieldRow(name, info.default, lower, upper, lower_inclusive, upper_inclusive, unit, text)
        )
    return rows
