"""Controller parameters as they cross into compiled code: a named tuple of the ``Params`` fields.

A controller's compiled functions take its parameters as one named tuple, built by the
controller's ``pack()`` from its validated ``Params``. Each parameter keeps its name
(``params.k_p`` in compiled code, ``controller.k_p`` outside), and the values a controller
derives from its parameters (a resolved gain, a law's code) follow under their own names::

    PdParams = params_record("PdParams", PD.Params, __name__)
    ...
    def pack(self):
        return record_from(PdParams, self.params)

numba passes a named tuple of floats, bools and tuples of floats by value: reading a field is a
member known at compile time, without an array index or a reference count.

For the C export a record is laid out flat (:func:`record_packing`, :func:`flat_values`): one
block per field in field order, a scalar one entry, a tuple or an array its entries row by row
(a named tuple of arrays, a gain schedule, is laid out the same way).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from nonlinear.packing import Block, Packing


def params_record(
    typename: str, params, module: str, derived: dict | None = None, exclude=(), title: str = ""
) -> type:
    """The named-tuple type of a controller's parameters in compiled code.

    Parameters
    ----------
    typename : str
        The type's name (a module-level name of ``module``, so that compiled code that takes
        it can be cached).
    params : type of pydantic.BaseModel
        The controller's ``Params``: its field names, in order, are the record's first fields.
    module : str
        The module that defines the type (``__name__``).
    derived : dict of str to str, optional
        The values derived from the parameters, after them: name -> one line "what [unit]".
    exclude : sequence of str, optional
        ``Params`` fields that do not cross (a choice given by name, which crosses as a derived
        code instead).
    title : str, optional
        The first line of the type's docstring.

    Returns
    -------
    type
        A :func:`collections.namedtuple` type; its docstring lists every field with the
        description of its declaration; its attributes ``derived`` (the derived names) and
        ``descriptions`` (name -> description) say the same to code.
    """
    derived = dict(derived or {})
    unknown = [name for name in exclude if name not in params.model_fields]
    if unknown:
        raise ValueError(f"{typename}: exclude names no field of Params: {unknown}")
    fields = {
        name: info.description or ""
        for name, info in params.model_fields.items()
        if name not in exclude
    }
    fields.update(derived)
    record = namedtuple(typename, list(fields), module=module)
    lines = [title or f"The parameters in compiled code ({typename}).", "", "Attributes", "-" * 10]
    for name, description in fields.items():
        lines += [f"{name} : float, bool or tuple of float", f"    {description}"]
    record.__doc__ = "\n".join(lines) + "\n"
    record.derived = tuple(derived)
    record.descriptions = fields
    return record


def _crossing(value, name: str):
    """``value`` as it crosses: a float, a bool, or (nested) tuples of floats."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, float, np.integer, np.floating)):
        return float(value)
    if isinstance(value, (tuple, list, np.ndarray)):
        return tuple(_crossing(v, name) for v in value)
    raise TypeError(f"{name}: {type(value).__name__} does not cross into compiled code")


def record_from(record: type, params, **derived):
    """The record of ``params`` with the derived values (a derived value replaces its field's).

    Parameters
    ----------
    record : type
        From :func:`params_record`.
    params : pydantic.BaseModel
        The validated parameters.
    **derived
        The record's other fields (floats, bools or tuples of floats).

    Returns
    -------
    tuple
        The record: every number a float (bools kept), every sequence a tuple.
    """
    fields = type(params).model_fields
    unknown = [name for name in derived if name not in record._fields]
    missing = [name for name in record._fields if name not in derived and name not in fields]
    if unknown or missing:
        raise ValueError(f"{record.__name__}: no field {unknown}, not given {missing}")
    values = {}
    for name in record._fields:
        value = derived[name] if name in derived else getattr(params, name)
        values[name] = _crossing(value, name)
    return record(**values)


def is_record(packed) -> bool:
    """Whether a controller's ``pack()`` is a record rather than a flat array.

    Parameters
    ----------
    packed : object
        What ``pack()`` returned.

    Returns
    -------
    bool
        True for a named tuple.
    """
    return isinstance(packed, tuple) and hasattr(packed, "_fields")


def _entries(value) -> list[float]:
    if isinstance(value, (tuple, np.ndarray)):
        return [entry for v in value for entry in _entries(v)]
    return [float(value)]


def _entry_names(name: str, value) -> tuple[str, ...]:
    if not isinstance(value, (tuple, np.ndarray)):
        return (name,)
    return tuple(n for i, v in enumerate(value) for n in _entry_names(f"{name}[{i}]", v))


def record_packing(record) -> Packing:
    """The flat layout of a record: block ``<FIELD>`` (upper case) at ``C_<FIELD>``, size ``NC``.

    Parameters
    ----------
    record : tuple
        A record from :func:`record_from`, or a named tuple of floats and arrays (its tuples and
        arrays give the blocks' sizes).

    Returns
    -------
    nonlinear.packing.Packing
        Entries named ``field`` or ``field[i]`` (``Q[0][2]``), in the order of
        :func:`flat_values`.
    """
    blocks = [
        Block(name.upper(), _entry_names(name, value))
        for name, value in zip(record._fields, record)
    ]
    return Packing("C_", "NC", blocks)


def flat_values(record) -> np.ndarray:
    """The record's values in the order of :func:`record_packing` (bools as 1.0 and 0.0).

    Parameters
    ----------
    record : tuple
        A record from :func:`record_from`, or a named tuple of floats and arrays.

    Returns
    -------
    numpy.ndarray
        float64, one entry per entry of the layout.
    """
    return np.array([entry for value in record for entry in _entries(value)], dtype=float)


def compiled_form(packed):
    """A controller's ``pack()`` as its compiled functions take it.

    Parameters
    ----------
    packed : tuple or array_like
        A record (returned as is) or a flat parameter array.

    Returns
    -------
    tuple or numpy.ndarray
        The record, or the array as float64.
    """
    return packed if is_record(packed) else np.asarray(packed, dtype=float)
