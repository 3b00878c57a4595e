"""Study parameters: where a parameter name points, and the scenario a set of values gives.

A study parameter name (``mismatch.inertia``, ``plant.d_amplitude[1]``, ``ptadp.T_c`` ...; the
full list is in :mod:`analysis.study`) resolves to a :class:`Target`; :func:`scenario_for` applies
a run's values to the base scenario and :func:`controller_kwargs` to the controllers'
parameters. :data:`DEFAULT_UNCERTAINTY` is the Monte Carlo default.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from pydantic import ValidationError

from hmv.registry import REGISTRY, parameter_table
from nonlinear.reference import Reference
from nonlinear.scenario import Guards, Scenario
from nonlinear.vehicle import Mismatch, VehicleModel
from safeio.description import field_table, range_text, validation_error
from safeio.errors import ConfigError, unknown_name

#: The default uncertainty of ``study montecarlo`` (no ``--dist``): the plant spread around the
#: nominal model (mismatch factors), disturbances from zero to twice the paper scenario's amplitudes
#: (:ref:`model-disturbance`) with random phases, initial errors up to 5 deg, and the sweep
#: manoeuvre's end and duration around the paper's 20 deg over 10 s.
DEFAULT_UNCERTAINTY = {
    "mismatch.inertia": "uniform:0.9:1.2",
    "mismatch.Cm_alpha": "uniform:0.8:1.4",
    "mismatch.effectiveness": "uniform:0.8:1.0",
    **{
        f"mismatch.{c}": "uniform:0.8:1.2"
        for c in ("Cl_beta", "Cl_p", "Cl_r", "Cm_q", "Cn_beta", "Cn_p", "Cn_r")
    },
    **{f"plant.d_amplitude[{i}]": f"uniform:0:{2 * a:g}" for i, a in enumerate((10.0, 20.0, 15.0))},
    **{f"plant.d_phase[{i}]": f"uniform:0:{2 * math.pi!r}" for i in range(3)},
    **{f"initial_error_deg[{i}]": "uniform:-5:5" for i in range(3)},
    "reference.sweep_end_deg": "uniform:15:25",
    "reference.sweep_duration_s": "uniform:5:15",
}
_PATH = re.compile(r"^(?P<path>[A-Za-z_][A-Za-z0-9_.]*?)(?:\[(?P<index>\d+)\])?$")
#: Nested models of a scenario a parameter can address (``plant`` and ``vehicle``: module
#: docstring).
_SCENARIO_SECTIONS = {
    "mismatch": Mismatch,
    "reference": Reference,
    "guards": Guards,
    "plant": VehicleModel,
    "vehicle": VehicleModel,
}


# --- parameters ------------------------------------------------------------------------
@dataclass(frozen=True)
class Target:
    """Where a study parameter goes.

    Attributes
    ----------
    section : str
        ``"mismatch"``, ``"plant"``, ``"vehicle"``, ``"reference"``,
        ``"scenario"``, ``"initial_error"`` or ``"controller"``.
    field : str
        Field (or controller parameter) name.
    index : int or None
        Component of a tuple field.
    controller : str or None
        Registry name, for a controller parameter.
    """

    section: str
    field: str
    index: int | None = None
    controller: str | None = None


#: the targets resolved in this process: name -> (target, whether its head named a controller)
_TARGETS: dict[str, tuple[Target, bool]] = {}
#: most names kept (a study has a few dozen parameters)
_TARGETS_SIZE = 4096


def parse_target(name: str) -> Target:
    """Resolve a study parameter name (module docstring) to its :class:`Target`.

    A name resolved before is served from this process's cache while its head still is (or
    still is not) a registered controller, the one thing besides the name that the resolution
    reads that can change; a name that does not resolve raises every time.

    Parameters
    ----------
    name : str
        ``"<controller>.<param>"`` or a scenario field path (``"mismatch.inertia"``).

    Returns
    -------
    Target
        What the name sets and how.
    """
    if not isinstance(name, str):
        return _resolve(name)
    kept = _TARGETS.get(name)
    head = name.partition(".")[0].partition("[")[0]
    if kept is not None and kept[1] == (head in REGISTRY):
        return kept[0]
    target = _resolve(name)
    if len(_TARGETS) >= _TARGETS_SIZE:
        _TARGETS.clear()
    _TARGETS[name] = (target, head in REGISTRY)
    return target


def _resolve(name) -> Target:
    """:func:`parse_target` without the cache."""
    match = _PATH.match(name) if isinstance(name, str) else None
    if match is None:
        raise ConfigError(
            name, "is not a parameter name such as 'mismatch.inertia' or 'plant.d_amplitude[1]'"
        )
    path, index = match["path"], match["index"]
    index = None if index is None else int(index)
    head, _, rest = path.partition(".")
    if head in REGISTRY:
        if not rest or "." in rest or index is not None:
            raise ConfigError(name, f"a controller parameter is '{head}.<param>'")
        return Target("controller", rest, None, head)
    if head == "initial_error_deg" and not rest:
        return _checked_index(name, Target("initial_error", head, index), 3)
    if head in _SCENARIO_SECTIONS:
        model = _SCENARIO_SECTIONS[head]
        if not rest or "." in rest:
            raise ConfigError(name, f"must be '{head}.<field>' with a field of {model.__name__}")
        if rest not in model.model_fields or rest == "mismatch":
            raise unknown_name(f"{head} field", rest, set(model.model_fields) - {"mismatch"})
        return _checked_index(name, Target(head, rest, index), _length(model, rest))
    if rest or head not in Scenario.model_fields or head in ("name", *_SCENARIO_SECTIONS):
        known = [
            *(f"{s}.<field>" for s in _SCENARIO_SECTIONS),
            "initial_error_deg[i]",
            "<controller>.<param>",
            *(f for f in Scenario.model_fields if f not in ("name", *_SCENARIO_SECTIONS)),
        ]
        raise unknown_name("study parameter", name, known)
    return _checked_index(name, Target("scenario", head, index), _length(Scenario, head))


def _length(model, name: str) -> int | None:
    """Length of a fixed-length tuple field, None for a scalar one."""
    default = model.model_fields[name].get_default(call_default_factory=True)
    return len(default) if isinstance(default, tuple) else None


def _checked_index(name: str, target: Target, length: int | None) -> Target:
    if length is None and target.index is not None:
        raise ConfigError(name, f"{target.field} is a scalar: no [index]")
    if length is not None and (target.index is None or target.index >= length):
        raise ConfigError(
            name, f"{target.field} has {length} components: give one as [0]..[{length - 1}]"
        )
    return target


def _assign(data: dict, key: str, index: int | None, value: float) -> None:
    if isinstance(data.get(key), bool):  # a switch drawn as 0/1 (bernoulli)
        value = bool(value != 0.0)
    if index is None:
        data[key] = value
    else:
        items = list(data[key])
        items[index] = value
        data[key] = items


def declared_bounds(target: Target) -> str:
    """The range a field or controller parameter declares, as text (``"in (0, 10]"``); '' if none.

    Read from the one declaration of each (:func:`safeio.description.field_table`,
    :func:`hmv.registry.parameter_table`).

    Parameters
    ----------
    target : Target
        The parameter.

    Returns
    -------
    str
        The declared range.
    """
    if target.section == "controller":
        row = parameter_table(target.controller).get(target.field)
    elif target.section in _SCENARIO_SECTIONS or target.section == "scenario":
        model = _SCENARIO_SECTIONS.get(target.section, Scenario)
        row = {r.name: r for r in field_table(model)}.get(target.field)
    else:
        row = None
    if row is None or (row.lower is None and row.upper is None):
        return ""
    return range_text(row)


def scenario_for(base: Scenario, values: dict) -> tuple[Scenario, VehicleModel]:
    """The scenario of parameter ``values`` on ``base`` (its vehicle is the plant's), and the
    controllers' nominal model.

    Parameters
    ----------
    base : Scenario
        The study's base scenario.
    values : dict
        The run's parameter values by name.

    Returns
    -------
    scenario : Scenario
        The run's scenario.
    nominal : VehicleModel
        The controllers' nominal model.
    """
    data = base.model_dump()
    by_section = {}
    for name, value in values.items():
        t = parse_target(name)
        by_section.setdefault(t.section, []).append((t, value))
    for section in ("mismatch", "reference", "guards"):
        for t, value in by_section.get(section, []):
            _assign(data[section], t.field, t.index, value)
    for t, value in by_section.get("scenario", []):
        _assign(data, t.field, t.index, value)
    nominal = data["vehicle"]
    for t, value in by_section.get("vehicle", []):
        _assign(nominal, t.field, t.index, value)
    plant = dict(nominal)
    for t, value in by_section.get("plant", []):
        _assign(plant, t.field, t.index, value)
    data["vehicle"] = plant
    if "vehicle" in by_section:
        try:
            nominal_model = VehicleModel.model_validate(nominal)
        except ValidationError as exc:
            raise validation_error(exc, "vehicle", VehicleModel) from None
    else:
        nominal_model = base.vehicle
    try:
        if "initial_error" in by_section:
            reference = Reference.model_validate(data["reference"])
            for t, error in by_section["initial_error"]:
                i = t.index
                command0 = reference.attitude_deg[i] + reference.amplitude_deg[i] * math.sin(
                    reference.phase_rad[i]
                )
                _assign(data, "initial_attitude_deg", i, command0 + error)
        return Scenario.model_validate(data), nominal_model
    except ValidationError as exc:
        raise validation_error(exc, "scenario", Scenario) from None


def controller_kwargs(controllers, fixed: dict, values: dict) -> dict:
    """Keyword parameters per controller: the ``fixed`` ones, then the study parameters' ``values``.

    Parameters
    ----------
    controllers : sequence of str
        The study's controllers.
    fixed : dict of str to dict
        Fixed parameters per controller.
    values : dict
        The run's parameter values by name.

    Returns
    -------
    dict of str to dict
        Keyword parameters per controller.
    """
    kwargs = {c: dict(fixed.get(c, {})) for c in controllers}
    for name, value in values.items():
        t = parse_target(name)
        if t.section == "controller":
            kwargs[t.controller][t.field] = value
    return kwargs
