"""hmv: the public entry points of the hypersonic morphing-vehicle workbench, in one place.

Example
-------
>>> from hmv import make_controller, paper, simulate
>>> scenario = paper()
>>> result = simulate(scenario, make_controller("pd", scenario.vehicle, k_p=4.0, k_d=4.0))
>>> result.units["e_phi"]
'rad'

What lives where: :mod:`nonlinear` (the vehicle model, the simulator, the nonlinear controllers),
:mod:`lpv` (linearisation, LMI synthesis, the scheduled linear controllers), :mod:`hmv.registry`
(every controller by name), :mod:`analysis` (metrics, studies, figures) and :mod:`workbench`
(the command line and the report).
"""

from hmv.registry import (
    REGISTRY,
    controller_class,
    controller_parameters,
    linear_controllers,
    make_controller,
    parameter_table,
    register,
    tunable_controllers,
)
from nonlinear.result import SimResult
from nonlinear.scenario import (
    SCENARIOS,
    Scenario,
    build_scenario,
    large_error,
    paper,
    reverse_sweep,
    sinusoid,
)
from nonlinear.simulator import simulate
from nonlinear.vehicle import Mismatch, VehicleModel

__all__ = [
    "REGISTRY",
    "SCENARIOS",
    "Mismatch",
    "Scenario",
    "SimResult",
    "VehicleModel",
    "build_scenario",
    "controller_class",
    "controller_parameters",
    "large_error",
    "linear_controllers",
    "make_controller",
    "paper",
    "parameter_table",
    "register",
    "reverse_sweep",
    "simulate",
    "sinusoid",
    "tunable_controllers",
]
