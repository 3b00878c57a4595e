"""The controller registry: name -> class. A new method is one file and one line here.

Classes are imported on first use, so that listing the registry compiles nothing.
"""

from __future__ import annotations

from importlib import import_module

from workbench.errors import ConfigError, unknown_name

REGISTRY = {
    "pd": "nonlinear.controllers.pd:PD",
    "esoft": "nonlinear.controllers.esoft:ESOFT",
    "ptadp": "nonlinear.controllers.ptadp:PTADP",
    "lpv_ref9": "lpv.controllers:LpvRef9",
    "lqr": "lpv.controllers:Lqr",
}


def controller_class(name: str):
    """The controller class registered as ``name``."""
    if name not in REGISTRY:
        raise unknown_name("controller", name, REGISTRY)
    module, _, cls = REGISTRY[name].partition(":")
    return getattr(import_module(module), cls)


def controller_parameters(name: str) -> list[str]:
    """The keyword parameters controller ``name`` accepts."""
    import inspect

    init = inspect.signature(controller_class(name).__init__)
    return [p for p, v in init.parameters.items() if v.kind is inspect.Parameter.KEYWORD_ONLY]


def make_controller(name: str, nominal, **params):
    """Build the controller ``name`` on its nominal vehicle model.

    Unknown keyword parameters are a :class:`~workbench.errors.ConfigError`
    naming the parameter, with a close-match suggestion.
    """
    cls = controller_class(name)
    accepted = controller_parameters(name)
    for key in params:
        if key not in accepted:
            error = unknown_name(f"{name} parameter", key, accepted)
            raise ConfigError(f"{name}.{key}", str(error).split(": ", 1)[1])
    return cls(nominal, **params)
