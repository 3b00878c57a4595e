"""The controller registry: every method of the workbench, nonlinear and linear, by name.

It sits above both :mod:`nonlinear.controllers` and :mod:`lpv.controllers.scheduled`, so neither
knows of the other. A new method is one file with a :class:`~nonlinear.controllers.base.Controller`
subclass and one line in :data:`BUILT_IN` (or, from outside the package, one call of
:func:`register`). A controller's keyword parameters are its ``Params`` declaration
(:class:`~nonlinear.controllers.base.Parameters`): :func:`controller_parameters` lists them and
:func:`parameter_table` gives each one's default, bounds, unit and description.

What a controller is, its capabilities, is declared on its class and read here by every tool:
:func:`linear_controllers` (linear at a frozen sweep: ``lpv margins``, ``lpv loop``, the linear
references of ``study bandwidth`` and ``study margins``), :func:`scheduled_gain_controllers`
(a static gain ``K(sigma)`` from a packed schedule: the sweep-rate certificate) and
:func:`tunable_controllers` (a tuning family for the fair comparison). :func:`register` checks the
declarations.
"""

from __future__ import annotations

import time

from lpv.controllers.lpv_of import LpvOf
from lpv.controllers.lti_adapter import LtiGains, LtiSystems
from lpv.controllers.pdlf import Pdlf
from lpv.controllers.scheduled import LpvRef9, Lqr, ScheduledGainLaw
from nonlinear.controllers.base import Controller, Parameters, TuningKnob
from nonlinear.controllers.esoft import ESOFT
from nonlinear.controllers.pd import PD
from nonlinear.controllers.ptadp import PTADP
from safeio import audit
from safeio.description import FieldRow, field_table
from safeio.errors import ConfigError, unknown_name

#: the workbench's own methods, in the order the command line and the report list them
BUILT_IN = (PD, ESOFT, PTADP, LpvRef9, Lqr, Pdlf, LpvOf, LtiGains, LtiSystems)

#: registry name -> controller class
REGISTRY: dict[str, type[Controller]] = {}


def _check_capabilities(cls: type[Controller]) -> None:
    """The capability declarations of ``cls`` are usable (module docstring), else a ConfigError."""
    where = cls.__name__
    if not isinstance(cls.linear, bool):
        raise ConfigError(f"{where}.linear", "must be True or False", cls.linear)
    if cls.linear:
        missing = [
            m
            for m in ("frozen_controller", "scheduled_range_deg", "loop_attitude_deg")
            if getattr(cls, m) is getattr(Controller, m)
        ]
        if missing:
            raise ConfigError(
                f"{where}.linear", f"a linear controller must implement {', '.join(missing)}"
            )
    if cls.tuning is not None:
        knob = cls.tuning
        if not isinstance(knob, TuningKnob):
            raise ConfigError(
                f"{where}.tuning",
                "must be a nonlinear.controllers.base.TuningKnob or None",
                type(knob).__name__,
            )
        if not 0.0 < knob.low < knob.high < float("inf"):
            raise ConfigError(
                f"{where}.tuning", "needs 0 < low < high < inf", (knob.low, knob.high)
            )
        unknown = [t[0] for t in knob.targets if t[0] not in cls.Params.model_fields]
        if not knob.targets or unknown:
            raise ConfigError(
                f"{where}.tuning.targets", f"must name parameters of {where}.Params", unknown
            )
    signals = set(cls.signal_names)
    for key, names in dict(cls.peaks).items():
        if not names or not set(names) <= signals:
            raise ConfigError(
                f"{where}.peaks.{key}", "must name logged signals (signal_names)", names
            )


def register(cls: type[Controller]) -> type[Controller]:
    """Add a controller class under its ``name``; usable as a class decorator.

    Parameters
    ----------
    cls : type
        A :class:`~nonlinear.controllers.base.Controller` subclass with a class attribute ``name``.

    Returns
    -------
    type
        ``cls`` itself, now in :data:`REGISTRY`.

    Raises
    ------
    ConfigError
        When ``cls`` is not a Controller subclass with a new, non-empty ``name``.
    """
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise ConfigError(
            "controller", "must be a subclass of nonlinear.controllers.base.Controller", cls
        )
    if not (isinstance(cls.Params, type) and issubclass(cls.Params, Parameters)):
        raise ConfigError(
            f"{cls.__name__}.Params",
            "must be a subclass of nonlinear.controllers.base.Parameters",
            cls.Params,
        )
    if not isinstance(cls.name, str) or not cls.name.isidentifier():
        raise ConfigError(f"{cls.__name__}.name", "must be a non-empty identifier", cls.name)
    if REGISTRY.get(cls.name, cls) is not cls:
        raise ConfigError(f"{cls.__name__}.name", "is already registered", cls.name)
    _check_capabilities(cls)
    REGISTRY[cls.name] = cls
    return cls


for _cls in BUILT_IN:
    register(_cls)


def linear_controllers() -> tuple[str, ...]:
    """The registered controllers that are linear at a frozen sweep (``linear = True``).

    Returns
    -------
    tuple of str
        Their registry names, in registry order.
    """
    return tuple(name for name, cls in REGISTRY.items() if cls.linear)


def scheduled_gain_controllers() -> tuple[str, ...]:
    """The registered controllers that fly a static gain schedule (``ScheduledGainLaw``).

    They fly ``u = u_trim(sigma) + K(sigma) v`` from the table they pack (subclasses of
    :class:`lpv.controllers.scheduled.ScheduledGainLaw`).

    Their frozen controller is the gain ``K(sigma)``, so the rate-bounded certificate of the
    sweep-rate study (:func:`lpv.analysis.sweep_rate_study.certified_sweep_study`) covers them.

    Returns
    -------
    tuple of str
        Their registry names, in registry order.
    """
    return tuple(name for name, cls in REGISTRY.items() if issubclass(cls, ScheduledGainLaw))


def tunable_controllers() -> tuple[str, ...]:
    """The registered controllers with a tuning family (a ``tuning`` knob).

    Returns
    -------
    tuple of str
        Their registry names, in registry order.
    """
    return tuple(name for name, cls in REGISTRY.items() if cls.tuning is not None)


def linear_controller_class(name: str, field: str = "controller") -> type[Controller]:
    """The class of controller ``name``, which must be linear at a frozen sweep.

    Parameters
    ----------
    name : str
        Registry name.
    field : str, optional
        The name the error gives the controller (a command-line option).

    Returns
    -------
    type
        The :class:`~nonlinear.controllers.base.Controller` subclass.

    Raises
    ------
    ConfigError
        For an unknown name, or a controller that is not linear (listing those that are).
    """
    if not isinstance(name, str) or name not in REGISTRY:
        raise unknown_name(field, name, REGISTRY)
    cls = REGISTRY[name]
    if not cls.linear:
        raise ConfigError(
            field,
            f"must be a controller linear at a frozen sweep, one of "
            f"{', '.join(linear_controllers())}; the bandwidth and margins of any "
            "controller are 'study bandwidth' and 'study margins'",
            name,
        )
    return cls


def controller_class(name: str) -> type[Controller]:
    """The controller class registered as ``name``.

    Parameters
    ----------
    name : str
        Registry name (:data:`REGISTRY`).

    Returns
    -------
    type
        The :class:`~nonlinear.controllers.base.Controller` subclass.

    Raises
    ------
    ConfigError
        For a name that is not a string or not registered (with a close-match suggestion).
    """
    if not isinstance(name, str):
        raise ConfigError("controller", f"must be a registry name ({', '.join(REGISTRY)})", name)
    if name not in REGISTRY:
        raise unknown_name("controller", name, REGISTRY)
    return REGISTRY[name]


def controller_parameters(name: str) -> list[str]:
    """The keyword parameters that controller ``name`` accepts, in declaration order.

    Parameters
    ----------
    name : str
        Registry name (:data:`REGISTRY`).

    Returns
    -------
    list of str
        The parameter names of the controller's ``Params`` model.
    """
    return list(controller_class(name).Params.model_fields)


def parameter_table(name: str) -> dict[str, FieldRow]:
    """Each keyword parameter of controller ``name`` with its default, bounds, unit and description.

    ``row.lower`` / ``row.upper`` are the declared bounds (None: unbounded; for a vector parameter,
    the bounds of every entry) and ``row.bounds_text()`` states them as the errors do.

    Parameters
    ----------
    name : str
        Registry name (:data:`REGISTRY`).

    Returns
    -------
    dict of str to safeio.description.FieldRow
        One row per parameter, in declaration order.
    """
    return {row.name: row for row in field_table(controller_class(name).Params)}


def make_controller(name: str, nominal, **params) -> Controller:
    """Build the controller ``name`` on its nominal vehicle model.

    Parameters
    ----------
    name : str
        Registry name (:data:`REGISTRY`).
    nominal : nonlinear.vehicle.VehicleModel
        The controller's own model of the vehicle.
    **params
        The controller's keyword parameters (:func:`parameter_table`).

    Returns
    -------
    nonlinear.controllers.base.Controller
        The controller, its parameters validated.

    Raises
    ------
    ConfigError
        For an unknown name or parameter (naming it, with a close-match suggestion) or a rejected
        value (naming ``<name>.<param>`` and the allowed range).
    """
    if not audit.active():
        return controller_class(name)(nominal, **params)
    start = time.process_time()
    controller = controller_class(name)(nominal, **params)
    audit.record(
        "build",
        controller=name,
        params=audit.digest(controller.options()),
        nominal=audit.digest(nominal.model_dump_json()),
        cpu_s=round(time.process_time() - start, 4),
    )
    return controller
