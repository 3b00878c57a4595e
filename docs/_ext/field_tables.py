"""The ``field-table`` directive: a description model's or a controller's fields as a table.

``.. field-table:: nonlinear.scenario.FlightComputer`` (a description model of :data:`MODELS`)
or ``.. field-table:: controller:ptadp`` (a registered controller's ``Params``) renders one row
per field: its name, default, allowed range (as the error messages state it), unit and
description. The rows come from :func:`safeio.description.field_table`, the same declarations the
validation, the error messages and the command-line help read, so the table cannot drift from
the code.
"""

from __future__ import annotations

import math
import typing

from docutils import nodes
from docutils.parsers.rst import Directive
from docutils.statemachine import StringList
from sphinx.util.nodes import nested_parse_with_titles

from analysis.simulated_margins import MarginSpec
from hmv.registry import controller_class
from lpv.synthesis.pdlf_design import PdlfSpec
from lpv.synthesis.pdlf_synthesis import PdlfOptions
from nonlinear.reference import Reference
from nonlinear.scenario import FlightComputer, Guards, Scenario, SensorNoise
from nonlinear.stream import StreamSpec
from nonlinear.vehicle import Mismatch, VehicleModel
from safeio.description import field_table

_SPECIAL = "\\*|_`"


def _escape(text: str) -> str:
    """``text`` with the characters reStructuredText reads as markup escaped."""
    return "".join("\\" + c if c in _SPECIAL else c for c in text)


def _shown(model, row) -> str:
    """The default of ``row`` as the table shows it."""
    if model.model_fields[row.name].default_factory is not None:
        return "(its own defaults)"
    value = row.default
    if isinstance(value, float) and math.isinf(value):
        return "inf"
    if isinstance(value, tuple) and value and all(isinstance(v, tuple) for v in value):
        return f"{len(value)} x {len(value[0])} matrix"
    if type(value).__name__ == "PydanticUndefinedType":
        return "(required)"
    if hasattr(value, "model_dump"):
        return "(table)"
    return repr(value) if not isinstance(value, tuple) else ", ".join(f"{v:g}" for v in value)


def _allowed(model, row) -> str:
    """The allowed range of ``row``; for a field without bounds, what it takes instead."""
    if row.lower is not None or row.upper is not None:
        return row.bounds_text()
    annotation = model.model_fields[row.name].annotation
    if annotation is bool:
        return "true or false"
    if typing.get_origin(annotation) is typing.Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(annotation))
    if isinstance(annotation, type) and hasattr(annotation, "model_fields"):
        return "a table of its own fields"
    return "any"


#: the description models a page may show, by their dotted path
_SHOWN = (VehicleModel, Mismatch, Reference, Scenario, Guards, FlightComputer, SensorNoise, StreamSpec,
          MarginSpec, PdlfSpec, PdlfOptions)
MODELS = {f"{m.__module__}.{m.__name__}": m for m in _SHOWN}


def _model(target: str):
    """The model the directive names: a key of :data:`MODELS`, or ``controller:NAME``."""
    if target.startswith("controller:"):
        return controller_class(target.split(":", 1)[1]).Params
    if target not in MODELS:
        raise ValueError(f"field-table: unknown model {target!r}; expected one of {sorted(MODELS)} "
                         "or controller:NAME")
    return MODELS[target]


class FieldTable(Directive):
    """``.. field-table:: <dotted model path | controller:NAME>``"""

    required_arguments = 1

    def run(self):
        model = _model(self.arguments[0])
        rows = field_table(model)
        lines = [".. list-table::", "   :header-rows: 1", "   :widths: 18 14 16 10 42", "",
                 "   * - field", "     - default", "     - allowed", "     - unit",
                 "     - meaning"]
        for row in rows:
            lines += [f"   * - ``{row.name}``", f"     - {_escape(_shown(model, row))}",
                      f"     - {_escape(_allowed(model, row))}",
                      f"     - {_escape(row.unit) or '-'}",
                      f"     - {_escape(row.description)}"]
        node = nodes.container()
        source = f"field-table {self.arguments[0]}"
        nested_parse_with_titles(self.state, StringList(lines, source=source), node)
        return node.children


def setup(app):
    """Register the directive (a Sphinx extension entry point)."""
    app.add_directive("field-table", FieldTable)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
