"""Fly your own linear controllers: static gains and python-control state-space systems, scheduled
on the measured sweep, run compiled by the simulator with no compiled code of your own.

Both adapters see what the scheduled controllers of :mod:`lpv.controllers.scheduled` see, the input
vector ``v = [e1; e2; xi]`` (9 entries: ``e1 = Omega - Omega_c`` [rad],
``e2 = R(Omega) omega - dOmega_c`` [rad/s], ``xi`` the integral of ``e1`` [rad s], a state the
adapter keeps), and command the moment ``u = u_trim(sigma) + du`` [N m], ``u_trim`` linear in a trim
table, ``sigma`` the measured sweep.

* :class:`LtiGains` (``lti_gains``): ``du = sign K(sigma) v`` with one 3 x 9 gain per region (or per
  grid point), blended in the overlap bands exactly as :mod:`lpv.controllers.schedule` does (it
  packs the same schedule fields with the signed gains, so
  :func:`lpv.controllers.schedule.scheduled_gain` on ``controller.pack()`` is the gain ``sign K``
  that flies).
* :class:`LtiSystems` (``lti_systems``): one continuous-time system per region or grid point,
  ``x_j' = A_j x_j + B_j v``, ``y_j = C_j x_j + D_j v``. Every point's system runs at every sweep,
  in parallel, and the schedule blends their *outputs*, ``du = sign sum_j w_j(sigma) y_j`` (the
  weights of :mod:`lpv.controllers.schedule`: 1 inside a region, linear across an overlap band,
  summing to 1). Blending outputs, not matrix entries, makes the result independent of each system's
  realisation; it also means that a system whose weight is zero still runs, so every ``A_j`` must be
  stable.

Sign convention. ``sign = -1`` (the default) is python-control's: ``u = -K x``, the ``K`` that
``control.lqr`` returns, and a controller ``C`` closed by ``control.feedback(P, C)`` (its default
``sign=-1``) flies as it is given. ``sign = +1`` is ``du = +K v``, the convention of the workbench's
own schedules (``lqr`` and ``lpv_ref9``: ``controller.design.gains``, ``A + B K`` stable).

Frozen-loop check. When an adapter is built, its loop is closed at each sweep of its grid (the trim
table's sweeps, the boundaries and the middles between them,
:func:`lpv.analysis.frozen_stability.grid_sweeps_deg`) on the linearisation with the 25 Hz
actuators; a pole with a real part >= 0 gives one
:class:`lpv.analysis.frozen_stability.UnstableLoopWarning` line before anything flies (a gain in the
other sign convention is the usual cause). The controller is still built: the warning does not
refuse it.

Regions. ``boundaries_deg`` are the interior boundaries (one fewer than the gains or systems),
``overlap_deg`` the half-width of each blending band; for one gain per grid point, put the
boundaries half-way between the points (:func:`midpoints`). Beyond the end boundaries the end
gains hold.

Initial state. The integral starts at 0; each system of :class:`LtiSystems` starts at its
equilibrium for the first measured input (:meth:`LtiSystems.initial_state_at`).

Sample time. The systems are continuous-time (python-control ``dt = 0``; a discrete-time system is
refused). The simulator integrates their states with the plant; a sampled flight computer
(``scenario.flight_computer``) holds the command over each sample and, with
``update = "discrete"``, advances the states by forward Euler over the sample.

Parameters in compiled code: one :class:`SystemsTable`, the fields of
:class:`lpv.controllers.schedule.ScheduleTable` (with ``D_j`` as the region gains), then
``orders`` (the order ``n_j`` of each of the ``m`` systems) and ``matrices`` (per system
``A_j, B_j, C_j`` row-major, one after the other). The static adapter packs ``m`` systems of
order 0.
"""

from __future__ import annotations

from collections import namedtuple
from typing import Annotated, ClassVar

import numpy as np
from pydantic import BeforeValidator, Field, model_validator

from lpv.analysis.frozen_stability import grid_sweeps_deg, warn_if_unstable
from lpv.controllers.schedule import (
    NU,
    NXD,
    SCHEDULE_FIELDS,
    FlatLayout,
    checked_schedule,
    design_state_terms,
    feedback_at,
    gain_position,
    scheduled_gain,
    scheduled_trim_terms,
)
from lpv.linearize import DESIGN_STATES
from nonlinear import layout as L
from nonlinear._jit import jit
from nonlinear.controllers.base import Controller, EntryBounds, Parameters, vector
from nonlinear.reference import SWEEP_LIMITS_DEG, check_sweep_deg
from nonlinear.vehicle import DEG
from safeio.description import Description
from safeio.errors import ConfigError

__all__ = [
    "SAMPLE_TIME_S",
    "LtiGains",
    "LtiSystems",
    "PointSystem",
    "SystemsTable",
    "midpoints",
    "point_weights",
]

#: sample time of the adapted systems [s]: continuous time (python-control ``dt = 0``)
SAMPLE_TIME_S = 0.0
#: largest number of gains or systems, and largest order of all systems together
MAX_POINTS, MAX_TOTAL_ORDER = 50, 200

#: largest magnitude of a gain entry [N m per rad, rad/s, rad s]: 1e7 N m/rad saturates the largest
#: surface capability (1e5 N m, vehicle.surface_moment_max) at 0.0006 deg of attitude error
MAX_GAIN = 1e7
#: largest magnitude of a trim moment [N m]: the largest surface capability
MAX_TRIM_NM = 1e5
#: largest magnitude of an entry of a point system's A, B, C or D [their units]
MAX_SYSTEM_ENTRY = 1e9
#: largest |pitch| of the operating attitude [deg]: the gimbal-lock guard, vehicle.pitch_limit_deg
MAX_PITCH_DEG = 85.0

#: the adapters' input vector v = [e1; e2; xi] (the design state of lpv.linearize)
INPUT_NAMES = DESIGN_STATES


def _as_matrix(value, rows: int | None, cols: int | None, bound: float) -> tuple:
    """``value`` as a finite float matrix of the given shape (None: any size >= 1) with every entry
    in ``[-bound, bound]``, stored as rows."""
    shape = f"{rows or 'n'} x {cols or 'n'}"
    try:
        a = np.asarray(value)
        if a.dtype.kind not in "fiu":
            raise ValueError
        a = a.astype(float)
    except (TypeError, ValueError):
        raise ValueError(f"must be a {shape} matrix of numbers") from None
    if (
        a.ndim != 2
        or 0 in a.shape
        or (rows is not None and a.shape[0] != rows)
        or (cols is not None and a.shape[1] != cols)
    ):
        raise ValueError(f"must be a {shape} matrix (got shape {a.shape})")
    if not np.all(np.isfinite(a)):
        raise ValueError("every entry must be finite")
    if np.any(np.abs(a) > bound):
        raise ValueError(f"every entry must be in [{-bound:g}, {bound:g}]")
    return tuple(tuple(row) for row in a.tolist())


def matrix(rows: int | None = None, cols: int | None = None, *, bound: float = MAX_SYSTEM_ENTRY):
    """Annotation of a finite matrix parameter given as nested lists or an array (stored as rows),
    every entry in ``[-bound, bound]``."""
    return Annotated[
        tuple[tuple[float, ...], ...],
        BeforeValidator(lambda v: _as_matrix(v, rows, cols, bound)),
        EntryBounds(ge=-bound, le=bound),
    ]


#: a sweep of the schedule's tables: the vehicle's sweep range [deg]
SweepDeg = Annotated[float, Field(ge=0.0, le=60.0)]


def midpoints(points_deg) -> tuple[float, ...]:
    """Boundaries half-way between increasing grid points [deg]: one region (one gain) per point.

    Parameters
    ----------
    points_deg : sequence of float
        Increasing grid points [deg].

    Returns
    -------
    tuple of float
        The ``len(points_deg) - 1`` boundaries [deg].
    """
    p = np.asarray(points_deg, dtype=float).ravel()
    if p.size < 1 or not np.all(np.isfinite(p)) or np.any(np.diff(p) <= 0):
        raise ConfigError(
            "points_deg", "must be one or more increasing finite sweeps [deg]", points_deg
        )
    return tuple((0.5 * (p[1:] + p[:-1])).tolist())


def _statespace_table(value):
    """A python-control ``StateSpace`` as the table ``{A, B, C, D}``; anything else unchanged."""
    if isinstance(value, dict) or not all(hasattr(value, k) for k in ("A", "B", "C", "D", "dt")):
        return value
    if (
        value.dt != 0
    ):  # None (unspecified) and True (unspecified discrete) are not continuous either
        raise ValueError(f"A: must be a continuous-time system (dt = 0); got dt = {value.dt!r}")
    return {k: np.asarray(getattr(value, k)) for k in ("A", "B", "C", "D")}


class PointSystem(Description):
    """One grid point's continuous-time controller ``x' = A x + B v``, ``y = C x + D v``.

    ``v = [e1; e2; xi]`` (9 inputs, :data:`INPUT_NAMES`), ``y`` (3 outputs) [N m] flies as the
    moment about trim ``du = sign y``: with the default ``sign = -1``, python-control's negative
    feedback (``control.feedback(P, C)``). Give the four matrices, or a python-control
    ``StateSpace`` with ``dt = 0``.
    """

    A: matrix() = Field(description="state matrix, n x n, stable [1/s]")
    B: matrix(None, NXD) = Field(
        description="input matrix, n x 9 [state unit per input unit and s]"
    )
    C: matrix(NU, None) = Field(description="output matrix, 3 x n [N m per state unit]")
    D: matrix(NU, NXD) = Field(description="feedthrough, 3 x 9 [N m per input unit]")

    @model_validator(mode="before")
    @classmethod
    def _from_statespace(cls, value):
        return _statespace_table(value)

    @model_validator(mode="after")
    def _consistent(self):
        n = len(self.A)
        if len(self.A[0]) != n:
            raise ValueError(f"A: must be square (got {n} x {len(self.A[0])})")
        if len(self.B) != n or len(self.C[0]) != n:
            raise ValueError(f"B: B must have {n} rows and C {n} columns, the order of A")
        worst = float(np.max(np.linalg.eigvals(np.asarray(self.A)).real))
        if not worst < 0.0:
            raise ValueError(
                f"A: must be stable (max Re eig = {worst:.6g} 1/s): every point's system runs "
                "at every sweep, also where its weight is zero"
            )
        return self

    @property
    def order(self) -> int:
        return len(self.A)


def _negated(rows) -> tuple:
    """A matrix stored as rows, negated (the flown output of ``sign = -1``)."""
    return tuple(tuple(-v for v in row) for row in rows)


def _point_system(field: str, value) -> PointSystem:
    if isinstance(value, PointSystem):
        return value
    try:
        table = _statespace_table(value)
    except ValueError as exc:
        raise ConfigError(f"{field}.A", str(exc).split(": ", 1)[1]) from None
    return PointSystem.validate_under(field, table)


class _ScheduleParams(Parameters):
    """Regions, blending bands, trim table and linearisation attitude, shared by both adapters."""

    boundaries_deg: tuple[SweepDeg, ...] = Field(
        (),
        description="interior region boundaries, increasing, "
        "one fewer than the gains or systems (the vehicle's sweeps) [deg]",
    )
    overlap_deg: float = Field(
        0.0,
        ge=0.0,
        le=30.0,
        description="half-width of the blending band at each "
        "boundary, less than half a region (of the 60 deg sweep range) [deg]",
    )
    trim_sweep_deg: tuple[SweepDeg, ...] = Field(
        (15.0,), description="sweeps of the trim table, increasing (the vehicle's sweeps) [deg]"
    )
    trim_u_Nm: matrix(None, NU, bound=MAX_TRIM_NM) = Field(
        ((0.0, 0.0, 0.0),),
        validate_default=True,
        description="trim moment u_trim per trim-table sweep, "
        "n_t x 3, within the largest surface capability [N m]",
    )
    attitude_deg: vector(3, ge=-180.0, le=180.0) = Field(
        (0.0, 10.15, 0.0),
        description="operating attitude of "
        "the loops (lpv.analysis.loops), |pitch| < 85, the gimbal-lock "
        "guard [deg]",
    )
    sign: int = Field(
        -1,
        ge=-1,
        le=1,
        description="feedback sign, -1 or +1: -1 flies du = -K v "
        "(the output negated), python-control's u = -K x (control.lqr's K, "
        "control.feedback's sign = -1); +1 flies du = +K v, the workbench's own "
        "schedules (lqr.design.gains) [-]",
    )
    #: the field without a default, and what it holds (named by the error when it is missing)
    required: ClassVar[tuple[str, str]] = ("", "")

    @model_validator(mode="after")
    def _sign_is_plus_or_minus_one(self):
        if self.sign not in (-1, 1):
            raise ValueError(
                "sign: must be -1 (du = -K v, python-control's u = -K x) or +1 "
                f"(du = +K v); got {self.sign}"
            )
        return self

    @model_validator(mode="after")
    def _pitch_below_the_guard(self):
        if not abs(self.attitude_deg[1]) < MAX_PITCH_DEG:
            raise ValueError(
                f"attitude_deg: the pitch must satisfy |pitch| < {MAX_PITCH_DEG:g} deg, the "
                f"gimbal-lock guard (got {self.attitude_deg[1]:g})"
            )
        return self

    @model_validator(mode="before")
    @classmethod
    def _require(cls, data):
        field, what = cls.required
        if isinstance(data, dict) and field and field not in data:
            raise ValueError(
                f"{field}: required: {what} (the keyword {field}=, or {field} in the "
                "[controllers.<name>] table of a configuration file)"
            )
        return data


#: the fields of the adapters' parameters in compiled code: name -> "what [unit]"
SYSTEMS_FIELDS = {
    **SCHEDULE_FIELDS,
    "orders": "order n_j of each point system [1]",
    "matrices": "A_j, B_j, C_j of each point system, row-major, one system after the other "
    "[1/s; state unit per input unit and s; N m per state unit]",
}


class SystemsTable(FlatLayout, namedtuple("SystemsTable", list(SYSTEMS_FIELDS))):
    """The adapters' parameters as the compiled law reads them (module docstring).

    Attributes
    ----------
    overlap_rad, boundaries_rad, gains, trim_sweep_rad, trim_u_Nm
        The schedule, as in :class:`lpv.controllers.schedule.ScheduleTable` (``gains`` the
        flown ``D_j``, n x 3 x 9 [N m per input unit]).
    orders : numpy.ndarray
        int64, the order ``n_j`` of each of the ``m`` point systems [1].
    matrices : numpy.ndarray
        Per system ``A_j`` (n_j x n_j) [1/s], ``B_j`` (n_j x 9)
        [state unit per input unit and s] and ``C_j`` (3 x n_j) [N m per state unit],
        row-major, one system after the other.
    """

    __slots__ = ()
    #: field name -> "what [unit]" (the C export's labels)
    descriptions = SYSTEMS_FIELDS


def _table(name: str, p: _ScheduleParams, feedthrough, systems) -> SystemsTable:
    """The parameters in compiled code (schedule, then the systems); errors named
    ``<name>.<field>``."""
    what = "systems" if systems else "gains"
    if len(feedthrough) > MAX_POINTS:
        raise ConfigError(f"{name}.{what}", f"at most {MAX_POINTS} points", len(feedthrough))
    if len(p.boundaries_deg) != len(feedthrough) - 1:
        raise ConfigError(
            f"{name}.boundaries_deg",
            f"needs {len(feedthrough) - 1} boundaries, one fewer than "
            f"the {len(feedthrough)} {what}",
            p.boundaries_deg,
        )
    if len(p.trim_u_Nm) != len(p.trim_sweep_deg):
        raise ConfigError(
            f"{name}.trim_u_Nm",
            f"must have one row per trim sweep ({len(p.trim_sweep_deg)})",
            len(p.trim_u_Nm),
        )
    try:
        schedule = checked_schedule(
            np.asarray(p.boundaries_deg) * DEG,
            p.overlap_deg * DEG,
            feedthrough,
            np.asarray(p.trim_sweep_deg) * DEG,
            p.trim_u_Nm,
        )
    except ConfigError as err:  # named and shown as given, in degrees
        field = {"boundaries": "boundaries_deg", "overlap": "overlap_deg"}.get(
            err.field, "trim_sweep_deg"
        )
        raise ConfigError(
            f"{name}.{field}", err.message.replace("values", "values [deg]"), getattr(p, field)
        ) from None
    orders = [s.order for s in systems] if systems else [0] * len(feedthrough)
    if sum(orders) > MAX_TOTAL_ORDER:
        raise ConfigError(
            f"{name}.systems", f"at most {MAX_TOTAL_ORDER} states in all", sum(orders)
        )
    blocks = [np.asarray(m, dtype=float).ravel() for s in systems for m in (s.A, s.B, s.C)]
    return SystemsTable(
        **schedule,
        orders=np.asarray(orders, dtype=np.int64),
        matrices=np.ascontiguousarray(np.concatenate([np.zeros(0), *blocks])),
    )


@jit(inline="always")  # inlined into the laws, as the schedule's tuple forms are
def _weight(j, k, w, blended):
    """The weight of region ``j`` at a position ``(k, w, blended)`` of
    :func:`lpv.controllers.schedule.gain_position`."""
    if blended:
        if j == k:
            return w
        return 1.0 - w if j == k + 1 else 0.0
    return 1.0 if j == k else 0.0


@jit
def point_weights(sigma, table):
    """The weight of each region's gain or system at the sweep ``sigma`` [rad] (they sum to 1).

    The same pass as :func:`lpv.controllers.schedule.scheduled_gain`: inside a band the blend of its
    two regions, else 1 for the region ``sigma`` lies in. ``table`` is a :class:`SystemsTable` or
    a :class:`lpv.controllers.schedule.ScheduleTable`.
    """
    k, lower, blended = gain_position(sigma, table)
    w = np.empty(table.gains.shape[0])
    for j in range(w.size):
        w[j] = _weight(j, k, lower, blended)
    return w


@jit
def _inputs(y, xi):
    """v = [e1; e2; xi] from the measurement and the integral state, as an array."""
    v = np.empty(NXD)
    v[:] = design_state_terms(y, xi)
    return v


@jit(inline="always")
def _system_output(matrices, c, n, xc, s, i):
    """Output ``i`` of a point system, ``C_j[i] x_j`` (``C_j`` at ``matrices[c:]``, row by row;
    ``x_j`` at ``xc[s:]``), summed in index order from 0."""
    y_i = 0.0
    for m in range(n):
        y_i += matrices[c + i * n + m] * xc[s + m]
    return y_i


# The laws read the design state as a tuple and keep the command in scalars (one array, built at
# the end): ``nonlinear.controllers.base`` on the cost of small arrays per RK4 stage.
@jit
def _output(t, y, xc, pc, pn, sig):
    sigma = y[L.Y_D1]
    v = design_state_terms(y, xc)
    ff0, ff1, ff2 = scheduled_trim_terms(sigma, pc)
    k, lower, blended = gain_position(sigma, pc)  # for the gain and the systems' weights
    fb0, fb1, fb2 = feedback_at(pc.gains, k, lower, blended, v)
    if xc.size > 3:
        matrices = pc.matrices
        start = 0  # start of the first system's matrices
        s = 3  # start of its states in xc
        for j in range(pc.orders.size):
            n = pc.orders[j]
            w = _weight(j, k, lower, blended)
            if w != 0.0:
                c = start + n * n + n * NXD  # C_j, NU x n, row by row
                fb0 = fb0 + w * _system_output(matrices, c, n, xc, s, 0)
                fb1 = fb1 + w * _system_output(matrices, c, n, xc, s, 1)
                fb2 = fb2 + w * _system_output(matrices, c, n, xc, s, 2)
            start += n * n + n * NXD + NU * n
            s += n
    sig[0] = sigma
    sig[1], sig[2], sig[3] = ff0, ff1, ff2
    sig[4], sig[5], sig[6] = fb0, fb1, fb2
    u = np.empty(NU)
    u[0], u[1], u[2] = ff0 + fb0, ff1 + fb1, ff2 + fb2
    return u


@jit
def _derivative(t, y, xc, u, pc, pn):
    dx = np.empty(xc.size)
    for i in range(3):
        dx[i] = y[L.Y_OM + i] - y[L.Y_OMC + i]
    if xc.size > 3:
        v = design_state_terms(y, xc)
        matrices = pc.matrices
        k = 0
        s = 3
        for j in range(pc.orders.size):
            n = pc.orders[j]
            b = k + n * n  # A_j (n x n) at k, then B_j (n x NXD), row by row
            for i in range(n):
                ax = 0.0
                for m in range(n):
                    ax += matrices[k + i * n + m] * xc[s + m]
                bv = 0.0
                for m in range(NXD):
                    bv += matrices[b + i * NXD + m] * v[m]
                dx[s + i] = ax + bv
            k += n * n + n * NXD + NU * n
            s += n
    return dx


class _Adapter(Controller):
    """Shared behaviour: the compiled law, its parameters and the frozen linear controller."""

    signal_names = ("sigma_meas", "u_trim_x", "u_trim_y", "u_trim_z", "u_fb_x", "u_fb_y", "u_fb_z")
    signal_units = ("rad",) + ("N m",) * 6
    output = staticmethod(_output)
    derivative = staticmethod(_derivative)
    linear = True
    _systems: tuple[PointSystem, ...] = ()

    def pack(self) -> SystemsTable:
        """The schedule and the point systems, as the compiled law reads them."""
        return self._table

    def _check_frozen_loops(self) -> list[tuple[float, float]]:
        """Warn if the frozen loop is unstable at a grid sweep (module docstring)."""
        p = self.params
        given = "-1, python-control's du = -K v" if p.sign == -1 else "+1, du = +K v"
        other = "+1" if p.sign == -1 else "-1"
        sweeps = grid_sweeps_deg(p.trim_sweep_deg, p.boundaries_deg)
        return warn_if_unstable(
            self,
            sweeps,
            p.attitude_deg,
            f"read with sign = {given}: check the sign of the {p.required[0]} "
            f"(sign = {other} reads them the other way)",
        )

    def frozen_controller(
        self, sweep_deg: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The linear controller that flies at a frozen sweep: ``(A_k, B_k, C_k, D_k)``.

        Input ``v = [e1; e2; xi]``, output ``du = C_k x_k + D_k v`` [N m], the flown signs (the
        parameter ``sign`` applied: python-control's controller is ``-D_k`` for the default
        ``sign = -1``); the states are those of the systems whose weight is not zero (the others run
        too, but do not reach the output), read from the parameters the simulator flies
        (:func:`point_weights`, :func:`lpv.controllers.schedule.scheduled_gain`).
        """
        sigma = check_sweep_deg(sweep_deg) * DEG
        D = scheduled_gain(sigma, self._table)
        w = point_weights(sigma, self._table)
        live = [(wj, s) for wj, s in zip(w, self._systems) if wj != 0.0]
        n = sum(s.order for _, s in live)
        A, B, C = np.zeros((n, n)), np.zeros((n, NXD)), np.zeros((NU, n))
        at = 0
        for wj, s in live:
            k = s.order
            A[at : at + k, at : at + k] = s.A
            B[at : at + k] = s.B
            C[:, at : at + k] = wj * np.asarray(s.C)
            at += k
        return A, B, C, D

    def scheduled_range_deg(self) -> tuple[float, float]:
        """The vehicle's sweep range [deg]: the adapter flies at every sweep (the end gains or
        systems hold beyond the end boundaries)."""
        return SWEEP_LIMITS_DEG

    def loop_attitude_deg(self) -> tuple[float, float, float]:
        """The operating attitude of the loops, ``attitude_deg`` [deg]."""
        return tuple(float(v) for v in self.params.attitude_deg)


class LtiGains(_Adapter):
    """Static gains ``du = sign K(sigma) [e1; e2; xi]``.

    In the :mod:`lpv.controllers.schedule` layout, blended in the overlap bands, with trim
    feed-forward (the law of ``lqr`` and ``lpv_ref9``, any gains).

    ``sign = -1`` by default: python-control's ``u = -K x``, so a gain from ``control.lqr`` is
    given as it is returned; ``sign = +1`` takes the workbench's ``du = +K v``
    (``lqr.design.gains``). Building it checks the frozen loop on its grid and warns if it is
    unstable (module docstring).

    Parameters
    ----------
    nominal : nonlinear.vehicle.VehicleModel
        The controller's own model of the vehicle (the design is made on it).
    **params
        Keyword parameters declared by ``Params`` (:func:`hmv.registry.parameter_table`).
    """

    name = "lti_gains"
    state_names = ("xi_gamma", "xi_phi", "xi_psi")
    state_units = ("rad s",) * 3

    class Params(_ScheduleParams):
        gains: tuple[matrix(NU, NXD, bound=MAX_GAIN), ...] = Field(
            description="one 3 x 9 gain K per region or grid point, on [e1; e2; xi], flown as "
            "du = sign K v (sign -1: python-control's u = -K x), entries within 1e7 "
            "[N m per rad, rad/s, rad s]"
        )
        required = ("gains", "one 3 x 9 gain per region")

    def __init__(self, nominal, **params):
        super().__init__(nominal, **params)
        flown = [self.params.sign * np.asarray(K) for K in self.params.gains]
        self._table = _table(self.name, self.params, flown, ())
        self._check_frozen_loops()


class LtiSystems(_Adapter):
    """One continuous-time system per region or grid point, run in parallel.

    Their outputs are blended by sweep.

    ``systems`` takes python-control ``StateSpace`` objects (9 inputs ``[e1; e2; xi]``, 3 outputs,
    ``dt = 0``) or :class:`PointSystem` tables (``A``, ``B``, ``C``, ``D``, as in a TOML file).
    Their blended output ``y`` flies as ``du = sign y``: ``sign = -1`` by default, python-control's
    negative feedback (the controller ``C`` of ``control.feedback(P, C)`` as it is given).
    Building it checks the frozen loop on its grid and warns if it is unstable (module docstring).

    Parameters
    ----------
    nominal : nonlinear.vehicle.VehicleModel
        The controller's own model of the vehicle (the design is made on it).
    **params
        Keyword parameters declared by ``Params`` (:func:`hmv.registry.parameter_table`).
    """

    name = "lti_systems"
    sample_time_s = SAMPLE_TIME_S

    class Params(_ScheduleParams):
        systems: tuple[PointSystem, ...] = Field(
            description="one controller per region or grid point "
            "(StateSpace, dt = 0, or A, B, C, D), its output "
            "y flown as du = sign y [-]"
        )
        required = ("systems", "one system per region")

    def __init__(self, nominal, **params):
        systems = params.get("systems")
        if isinstance(
            systems, (list, tuple)
        ):  # each checked on its own, errors on systems.<j>.<matrix>
            params["systems"] = tuple(
                _point_system(f"{self.name}.systems.{j}", s) for j, s in enumerate(systems)
            )
        super().__init__(nominal, **params)
        sign = self.params.sign
        self._systems = tuple(
            s if sign == 1 else s.model_copy(update={"C": _negated(s.C), "D": _negated(s.D)})
            for s in self.params.systems
        )
        self._table = _table(self.name, self.params, [s.D for s in self._systems], self._systems)
        self.state_names = ("xi_gamma", "xi_phi", "xi_psi") + tuple(
            f"p{j}_x{i}" for j, s in enumerate(self._systems) for i in range(s.order)
        )
        self.state_units = ("rad s",) * 3 + ("-",) * (len(self.state_names) - 3)
        self._check_frozen_loops()

    def initial_state_at(self, y0: np.ndarray) -> np.ndarray:
        """The integral at 0 and each system at its equilibrium for the first input ``v(0)``.

        ``x_j(0) = -A_j^-1 B_j v(0)``: each system starts as if ``v(0)`` had been applied for ever,
        so ``du(0)`` is the blend of the systems' DC gains times ``v(0)`` (an observer does not
        start from a zero estimate against a large initial error).
        """
        v0 = _inputs(np.asarray(y0, dtype=float), np.zeros(3))
        return np.concatenate(
            [np.zeros(3)]
            + [-np.linalg.solve(np.asarray(s.A), np.asarray(s.B) @ v0) for s in self._systems]
        )
