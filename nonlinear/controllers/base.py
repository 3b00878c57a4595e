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
* ``pc``  the controller's parameters (from :meth:`pack`): a named tuple with the fields of
  ``Params`` (:mod:`nonlinear.compiled_params`), or ``float64[:]`` for a table;
* ``pn``  the controller's *nominal* vehicle model, packed like the plant's
  (:meth:`nonlinear.vehicle.VehicleModel.pack`), never the plant's true one;
* ``sig`` ``float64[n_signals]`` to fill with internal signals (logged);
* ``u``   in ``derivative``: the moment command actually held over the step.

``u`` is the commanded total aerodynamic moment ``M_b + g(delta_1c, delta_2c)``
(:ref:`controller-error-system`); the simulator turns it into surface commands with the
nominal model's exact inverse ``g^-1`` (:func:`nonlinear.plant.allocate`),
clips them at the deflection limit and records the clipping.

Both functions must be compiled with :func:`nonlinear._jit.jit` at module level
and exposed as class attributes ``output`` and ``derivative`` (plain functions
in the class body, wrapped with ``staticmethod``). Optionally a third,
``output_and_derivative(t, y, xc, pc, pn, sig) -> (u, dxc)``, returns both from one
evaluation where they share work (PT-ADP's surface and actor-critic), or without the
simulator's default wrapper (PD); the simulator calls it at each sample and must get exactly
what ``output`` then ``derivative`` give.

These functions run several times per RK4 step. Arrays that a compiled function holds across a
branch, a loop or a call that can raise (a division) cost an atomic reference-count pair per
call, and a small array an allocation: the built-in controllers read their arrays into scalars
and tuples first and write the results at the end (``benchmarks/README.md``).

The parameters are declared once, as a :class:`Parameters` model in the class attribute
``Params``: one ``Field(default, bounds, description="one line [unit]")`` per keyword
parameter. Validation (a :class:`~safeio.errors.ConfigError` on ``<name>.<param>`` stating
the allowed range), :meth:`Controller.options`, the configuration schema and the study's
parameter bounds all read it (:func:`safeio.description.field_table`). They cross into
compiled code under the same names, as a record made from ``Params``
(:func:`nonlinear.compiled_params.params_record`); the arrays ``xc`` and ``sig`` are declared
once with :class:`nonlinear.packing.Packing`.
A new method is one file with one such class and one line in :mod:`hmv.registry`.

Capabilities. A class also says what it is, and every tool asks the class
(:func:`hmv.registry.linear_controllers`, :func:`hmv.registry.tunable_controllers`):

* ``linear = True``: linear at a frozen sweep. The class implements
  :meth:`Controller.frozen_controller` (its state-space matrices at a sweep),
  :meth:`Controller.scheduled_range_deg` and :meth:`Controller.loop_attitude_deg`; the linear
  margins, the loops, and the linear references of the simulated bandwidth and margins then
  accept it.
* ``tuning``: its aggressiveness knob, a :class:`TuningKnob` (the family of a fair comparison).
* ``peaks`` and ``state_norms``: the internal signals whose peak magnitude, and the groups of
  states whose Euclidean norm, the run's metrics report under the controller's name.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Annotated, ClassVar

import numpy as np
from pydantic import BeforeValidator

from safeio.description import Description, FieldRow, range_text
from safeio.errors import ConfigError


@dataclass(frozen=True)
class EntryBounds:
    """Bounds on every entry of a vector parameter.

    Read by :func:`~safeio.description.field_table`.

    Attributes
    ----------
    ge, gt, le, lt : float or None
        Every entry >=, >, <=, < this bound (None: no bound).
    """

    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None

    def row(self) -> FieldRow:
        lower, upper = (
            (self.ge if self.gt is None else self.gt),
            (self.le if self.lt is None else self.lt),
        )
        return FieldRow("", None, lower, upper, self.gt is None, self.lt is None, "", "")

    def violated(self, entries: np.ndarray) -> bool:
        return bool(
            (self.ge is not None and np.any(entries < self.ge))
            or (self.gt is not None and np.any(entries <= self.gt))
            or (self.le is not None and np.any(entries > self.le))
            or (self.lt is not None and np.any(entries >= self.lt))
        )


def _is_real(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    )


def _floats(value, what: str) -> np.ndarray:
    """``value`` (a number, or nested lists of numbers) as a float64 array.

    Anything else is an error.
    """
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "fiu":
            raise ValueError(f"must be {what}")
        return value.astype(float)
    if isinstance(value, (list, tuple)):
        leaves = list(value)
        while any(isinstance(v, (list, tuple)) for v in leaves):
            leaves = [w for v in leaves for w in (v if isinstance(v, (list, tuple)) else (v,))]
        if not all(map(_is_real, leaves)):
            raise ValueError(f"must be {what}")
    elif not _is_real(value):
        raise ValueError(f"must be {what}")
    try:
        return np.asarray(value, dtype=float)
    except ValueError:
        raise ValueError(f"must be {what}") from None


def vector(
    size: int,
    *,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
):
    """Annotation of a parameter of ``size`` numbers; one number given sets every entry.

    The bounds apply to every entry. Use as ``c: vector(3, ge=0.0) = Field(...)``.

    Parameters
    ----------
    size : int
        The number of entries.
    ge, gt, le, lt : float, optional
        Bounds of every entry: >=, >, <=, < (None: no bound).

    Returns
    -------
    type
        The annotation: a tuple of ``size`` floats, validated and broadcast before storing.
    """
    bounds = EntryBounds(ge, gt, le, lt)
    what = f"a number or a list of {size} numbers"

    def broadcast(value):
        entries = _floats(value, what)
        if entries.ndim == 0:
            entries = np.full(size, float(entries))
        if entries.shape != (size,):
            raise ValueError(f"must be {what}")
        if not np.all(np.isfinite(entries)):
            raise ValueError("every entry must be finite")
        if bounds.violated(entries):
            raise ValueError(f"every entry must be {range_text(bounds.row())}")
        return tuple(entries.tolist())

    return Annotated[tuple[(float,) * size], BeforeValidator(broadcast), bounds]


def matrix3(*, diagonal_only: bool = False, reason: str = "", bound: float = 1e6):
    """Annotation of a symmetric positive definite 3x3 weight, given as a number ``s`` (``s I``),
    3 numbers (the diagonal) or a 3x3 matrix; stored as 3 rows.

    Parameters
    ----------
    diagonal_only : bool, optional
        Reject off-diagonal entries.
    reason : str, optional
        Why, for the error message.
    bound : float, optional
        Largest magnitude of an entry (a weight's ratio to the others is what counts; 1e6 leaves
        six decades between the smallest and the largest).

    Returns
    -------
    type
        The annotation: 3 tuples of 3 floats, validated before storing.
    """
    what = "a number, 3 numbers (diagonal) or a 3x3 matrix"

    def square(value):
        a = _floats(value, what)
        if a.ndim == 0 or a.shape == (3,):
            a = np.diag(np.broadcast_to(a, (3,)))
        if a.shape != (3, 3):
            raise ValueError(f"must be {what}")
        if not np.all(np.isfinite(a)):
            raise ValueError("must be finite")
        if np.any(np.abs(a) > bound):
            raise ValueError(f"every entry must be in [{-bound:g}, {bound:g}]")
        if diagonal_only and np.any(a != np.diag(np.diag(a))):
            raise ValueError(f"must be diagonal{f' ({reason})' if reason else ''}")
        if not np.allclose(a, a.T, rtol=0.0, atol=1e-12 * np.abs(a).max()):
            raise ValueError("must be symmetric")
        if np.linalg.eigvalsh(a).min() <= 0.0:
            raise ValueError("must be positive definite (every eigenvalue > 0)")
        return tuple(tuple(row) for row in a.tolist())

    return Annotated[
        tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]],
        BeforeValidator(square),
        EntryBounds(ge=-bound, le=bound),
    ]


def same_as(model: type[Description], name: str):
    """The declaration of field ``name`` of the description ``model`` (default, bounds, unit and
    description), for a parameter that is passed on to that model: declared once, where it is used.

    Use as ``decay: float = same_as(LmiSpec, "decay")``; validators of ``model`` (a broadcast, a
    rule across fields) stay with ``model``.

    Parameters
    ----------
    model : type
        The description that declares the field.
    name : str
        The field's name there.

    Returns
    -------
    pydantic.fields.FieldInfo
        A copy of its declaration.
    """
    return copy.copy(model.model_fields[name])


@dataclass(frozen=True)
class TuningKnob:
    """A controller's aggressiveness knob: one parameter family from gentle to aggressive.

    Attributes
    ----------
    knob : str
        Name of the knob as the report shows it.
    unit : str
        Unit of the knob.
    low, high : float
        The knob's range (both > 0; swept logarithmically).
    aggressive_high : bool
        True when a larger knob is more aggressive.
    targets : tuple of (str, float, float)
        ``(parameter, base, power)``: each member sets ``parameter = base * knob ** power``.
    limits : str
        Which end is a stated limit of the knob rather than a failed member, and why.
    points : int, optional
        Most points of its coarse grid (members slow to build); None: the study's.
    max_evaluations : int, optional
        Most members its search simulates after the grid; None: the study's.
    """

    knob: str
    unit: str
    low: float
    high: float
    aggressive_high: bool
    targets: tuple
    limits: str = ""
    points: int | None = None
    max_evaluations: int | None = None


class Parameters(Description):
    """Base of a controller's parameter declaration (the class attribute ``Params``).

    A bound that a value breaks is reported with the field's whole range
    (``ptadp.eps: must be > 0``, ``esoft.tau: must be in (0, 1]``), as for every description
    (:func:`safeio.description.validation_error`).
    """


class Controller:
    """Base class of every controller.

    Subclasses set the class attributes below and implement :meth:`pack` (and
    :meth:`initial_state` or :meth:`initial_state_at` when they have states).
    ``Controller(nominal, **params)`` validates the keyword parameters against
    ``Params`` and keeps them in ``self.params``; each is also readable as an
    attribute (``controller.T_c``).

    Parameters
    ----------
    nominal : nonlinear.vehicle.VehicleModel
        The controller's own model of the vehicle.
    **params
        Keyword parameters declared by ``Params`` (:func:`hmv.registry.parameter_table`).

    Attributes
    ----------
    name : str
        Registry name (``"ptadp"``, ``"pd"``...).
    Params : type of Parameters
        The declaration of the keyword parameters.
    state_names, state_units : tuple of str
        Names and units of the controller states ``xc``.
    signal_names, signal_units : tuple of str
        Names and units of the logged internal signals ``sig``.
    linear : bool
        Linear at a frozen sweep (:meth:`frozen_controller`).
    tuning : TuningKnob or None
        The aggressiveness knob of its tuning family (None: not tunable).
    peaks : dict of str to tuple of str
        Metric key -> the logged signals whose largest magnitude it reports [their unit].
    state_norms : tuple of (str, str)
        ``(metric key, state prefix)``: the largest and final Euclidean norm of the states whose
        names start with the prefix.
    nominal : nonlinear.vehicle.VehicleModel
        The controller's own model of the vehicle.
    params : Parameters
        This instance's validated parameters.
    """

    name: ClassVar[str] = ""
    Params: ClassVar[type[Parameters]] = Parameters
    state_names: tuple[str, ...] = ()
    state_units: tuple[str, ...] = ()
    signal_names: tuple[str, ...] = ()
    signal_units: tuple[str, ...] = ()
    linear: ClassVar[bool] = False
    tuning: ClassVar[TuningKnob | None] = None
    peaks: ClassVar[dict[str, tuple[str, ...]]] = {}
    state_norms: ClassVar[tuple[tuple[str, str], ...]] = ()

    def __init__(self, nominal, **params):
        from nonlinear.vehicle import VehicleModel

        if not isinstance(nominal, VehicleModel):
            raise ConfigError(
                f"{self.name or type(self).__name__}.nominal",
                "must be a nonlinear.vehicle.VehicleModel (the controller's nominal model)",
                type(nominal).__name__,
            )
        self.nominal = nominal
        self.params = self.Params.validate_under(self.name or type(self).__name__, params)

    def __getattr__(self, name: str):
        params = self.__dict__.get("params")
        if params is not None and name in type(params).model_fields:
            return getattr(params, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    # --- to implement -----------------------------------------------------
    def pack(self):
        """The parameters ``pc`` the compiled functions read: a record of ``Params`` and the
        values derived from them (:mod:`nonlinear.compiled_params`), or a float64 table."""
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
        """The parameter values of this instance (lists for vectors), for results and reports."""
        return _plain(self.params.model_dump())

    # --- the linear capability (``linear = True``) ----------------------------
    def frozen_controller(
        self, sweep_deg: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The linear controller that flies at a frozen sweep: ``(A_k, B_k, C_k, D_k)``.

        Input ``v = [e1; e2; xi]`` (9: [rad, rad/s, rad s]), output ``du`` [N m], the moment
        about trim: ``x_k' = A_k x_k + B_k v``, ``du = C_k x_k + D_k v`` (a static gain has no
        states: ``A_k`` is 0 x 0 and ``D_k = K(sigma)``).

        Parameters
        ----------
        sweep_deg : float
            Frozen sweep [deg].

        Returns
        -------
        A_k, B_k, C_k, D_k : numpy.ndarray
            The state-space matrices.

        Raises
        ------
        ConfigError
            For a controller that is not linear (``linear = False``).
        """
        raise ConfigError("controller", "must be linear at a frozen sweep", self.name)

    def scheduled_range_deg(self) -> tuple[float, float]:
        """The sweeps the linear controller is scheduled over [deg] (its design range)."""
        raise ConfigError("controller", "must be linear at a frozen sweep", self.name)

    def loop_attitude_deg(self) -> tuple[float, float, float]:
        """The operating attitude its loops are linearised at [deg] (roll, pitch, yaw)."""
        raise ConfigError("controller", "must be linear at a frozen sweep", self.name)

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


def _plain(value):
    """Tuples as lists, recursively (JSON- and TOML-ready)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    return value
