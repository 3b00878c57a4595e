"""The controller registry: every method of the workbench, nonlinear and linear, by name.

It sits above both :mod:`nonlinear.controllers` and :mod:`lpv.controllers`, so neither knows of
the other. A new method is one file with a :class:`~nonlinear.controllers.base.Controller`
subclass and one line in :data:`BUILT_IN` (or, from outside the package, one call of
:func:`register`). A controller's keyword parameters are its ``Params`` declaration
(:class:`~nonlinear.controllers.base.Parameters`): :func:`controller_parameters` lists them and
:func:`parameter_table` gives each one's default, bounds, unit and description.
"""

from __future__ import annotations

from lpv.controllers import LpvRef9, Lqr
from lpv.lti_adapter import LtiGains, LtiSystems
from lpv.pdlf_controller import Pdlf
from nonlinear.controllers.base import Controller, Parameters
from nonlinear.controllers.esoft import ESOFT
from nonlinear.controllers.pd import PD
from nonlinear.controllers.ptadp import PTADP
from safeio.description import FieldRow, field_table
from safeio.errors import ConfigError, unknown_name

#: the workbench's own methods, in the order the command line and the report list them
BUILT_IN = (PD, ESOFT, PTADP, LpvRef9, Lqr, Pdlf, LtiGains, LtiSystems)

#: registry name -> controller class
REGISTRY: dict[str, type[Controller]] = {cls.name: cls for cls in BUILT_IN}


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
        raise ConfigError("controller", "must be a subclass of nonlinear.controllers.base.Controller", cls)
    if not (isinstance(cls.Params, type) and issubclass(cls.Params, Parameters)):
        raise ConfigError(f"{cls.__name__}.Params", "must be a subclass of nonlinear.controllers.base.Parameters",
                          cls.Params)
    if not isinstance(cls.name, str) or not cls.name.isidentifier():
        raise ConfigError(f"{cls.__name__}.name", "must be a non-empty identifier", cls.name)
    if REGISTRY.get(cls.name, cls) is not cls:
        raise ConfigError(f"{cls.__name__}.name", "is already registered", cls.name)
    REGISTRY[cls.name] = cls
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
    return controller_class(name)(nominal, **params)
