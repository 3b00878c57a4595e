"""The controller registry: every method of the workbench, nonlinear and linear, by name.

It sits above both :mod:`nonlinear.controllers` and :mod:`lpv.controllers`, so neither knows of
the other. A new method is one file with a :class:`~nonlinear.controllers.base.Controller`
subclass and one line in :data:`BUILT_IN` (or, from outside the package, one call of
:func:`register`).
"""

from __future__ import annotations

import inspect

from lpv.controllers import Lqr, LpvRef9
from nonlinear.controllers.base import Controller
from nonlinear.controllers.esoft import ESOFT
from nonlinear.controllers.pd import PD
from nonlinear.controllers.ptadp import PTADP
from safeio.errors import ConfigError, unknown_name

#: the workbench's own methods, in the order the command line and the report list them
BUILT_IN = (PD, ESOFT, PTADP, LpvRef9, Lqr)

#: registry name -> controller class
REGISTRY: dict[str, type[Controller]] = {cls.name: cls for cls in BUILT_IN}


def register(cls: type[Controller]) -> type[Controller]:
    """Add a controller class under its ``name``; usable as a class decorator.

    Raises
    ------
    ConfigError
        When ``cls`` is not a Controller subclass with a new, non-empty ``name``.
    """
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise ConfigError("controller", "must be a subclass of nonlinear.controllers.base.Controller", cls)
    if not cls.name or not cls.name.isidentifier():
        raise ConfigError(f"{cls.__name__}.name", "must be a non-empty identifier", cls.name)
    if REGISTRY.get(cls.name, cls) is not cls:
        raise ConfigError(f"{cls.__name__}.name", "is already registered", cls.name)
    REGISTRY[cls.name] = cls
    return cls


def controller_class(name: str) -> type[Controller]:
    """The controller class registered as ``name``.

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
    """The keyword parameters that controller ``name`` accepts."""
    init = inspect.signature(controller_class(name).__init__)
    return [p for p, v in init.parameters.items() if v.kind is inspect.Parameter.KEYWORD_ONLY]


def make_controller(name: str, nominal, **params) -> Controller:
    """Build the controller ``name`` on its nominal vehicle model.

    Parameters
    ----------
    name : str
        Registry name (:data:`REGISTRY`).
    nominal : nonlinear.vehicle.VehicleModel
        The controller's own model of the vehicle.
    **params
        The controller's keyword parameters.

    Raises
    ------
    ConfigError
        For an unknown name or parameter (naming it, with a close-match suggestion) or a rejected
        value.
    """
    cls = controller_class(name)
    accepted = controller_parameters(name)
    for key in params:
        if key not in accepted:
            error = unknown_name(f"{name} parameter", key, accepted)
            raise ConfigError(f"{name}.{key}", str(error).split(": ", 1)[1])
    return cls(nominal, **params)
