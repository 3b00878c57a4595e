"""The one controller interface every method implements.

A controller is a small Python class (description layer) that owns two
compiled functions (compute layer)::

    output(t, y, xc, pc, pn, sig) -> u          # float64[3], commanded total moment [N m]
    derivative(t, y, xc, u, pc, pn) -> dxc      # float64[n_states]

* ``t``   time [s];
* ``y``   measurement vector (layout in :mod:`nonlinear.layout`: measured
  states and the guidance commands, nothing else of the plant);
* ``xc``  the controller's own continuous states (integrated with the plant by
  the same RK4 step); a stateless controller has ``n_states = 0``;
* ``pc``  the controller's packed parameters (``float64[:]``, from :meth:`pack`);
* ``pn``  the controller's *nominal* vehicle model, packed like the plant's
  (:meth:`nonlinear.vehicle.VehicleModel.pack`), never the plant's true one;
* ``sig`` ``float64[n_signals]`` to fill with internal signals (logged);
* ``u``   in ``derivative``: the moment command actually held over the step.

``u`` is the commanded total aerodynamic moment ``M_b + g(delta_1c, delta_2c)``
(CONTROLLER.md); the simulator turns it into surface commands with the
nominal model's exact inverse ``g^-1`` (:func:`nonlinear.plant.allocate`),
clips them at the deflection limit and records the clipping.

Both functions must be compiled with :func:`nonlinear._jit.jit` at module level
and exposed as class attributes ``output`` and ``derivative`` (plain functions
in the class body, wrapped with ``staticmethod``). A new method is one file
with one such class and one line in :mod:`hmv.registry`.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from safeio.errors import ConfigError


class Controller:
    """Base class of every controller.

    Subclasses set the class attributes below and implement :meth:`pack` and
    :meth:`initial_state`. Parameters are validated in ``__init__``
    (raise :class:`safeio.errors.ConfigError` naming the parameter and the
    rule it breaks).

    Attributes
    ----------
    name : str
        Registry name (``"ptadp"``, ``"pd"``...).
    state_names, state_units : tuple of str
        Names and units of the controller states ``xc``.
    signal_names, signal_units : tuple of str
        Names and units of the logged internal signals ``sig``.
    nominal : nonlinear.vehicle.VehicleModel
        The controller's own model of the vehicle.
    """

    name: ClassVar[str] = ""
    state_names: tuple[str, ...] = ()
    state_units: tuple[str, ...] = ()
    signal_names: tuple[str, ...] = ()
    signal_units: tuple[str, ...] = ()

    def __init__(self, nominal):
        from nonlinear.vehicle import VehicleModel

        if not isinstance(nominal, VehicleModel):
            raise ConfigError(f"{self.name or type(self).__name__}.nominal",
                              "must be a nonlinear.vehicle.VehicleModel (the controller's nominal model)",
                              type(nominal).__name__)
        self.nominal = nominal

    # --- to implement -----------------------------------------------------
    def pack(self) -> np.ndarray:
        """Flat float64 parameter array ``pc`` read by the compiled functions."""
        raise NotImplementedError

    def initial_state(self) -> np.ndarray:
        """Initial controller states ``xc(0)`` (float64, ``len(state_names)``)."""
        return np.zeros(len(self.state_names))

    def initial_state_at(self, y0: np.ndarray) -> np.ndarray:
        """Initial controller states given the first measurement ``y0`` (float64[NY]).

        The simulator calls this. The default ignores ``y0`` and returns
        :meth:`initial_state`; observers override it to start at the measurement.
        """
        return self.initial_state()

    def options(self) -> dict:
        """The option values of this instance, for results and reports."""
        return {}

    # --- shared -------------------------------------------------------------
    @property
    def n_states(self) -> int:
        return len(self.state_names)

    @property
    def n_signals(self) -> int:
        return len(self.signal_names)

    def __repr__(self) -> str:
        opts = ", ".join(f"{k}={v!r}" for k, v in self.options().items())
        return f"{type(self).__name__}({opts})"
