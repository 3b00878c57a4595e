"""Gain scheduling on the measured sweep angle (compiled; ref [9], step 3).

The sweep range is cut into regions at the boundaries ``b_1 < ... < b_(n-1)``.
Around each boundary lies an overlap band of half-width ``delta_o``; inside it
the gain is the weighted blend ``K = w K_j + (1 - w) K_(j+1)``, ``w`` going
linearly from 1 at ``b - delta_o`` to 0 at ``b + delta_o``; elsewhere it is the
region's own ``K_j`` (the end regions' gains hold beyond the range). The trim
moment ``u_trim(sigma)`` is interpolated linearly in a table.

The same compiled functions serve the controllers and the Python-side
verification, so what is verified is what flies. The laws, evaluated several times per RK4
step, call the tuple forms (:func:`design_state_terms`, :func:`scheduled_trim_terms`,
:func:`scheduled_feedback_terms`): the same arithmetic as the array forms, with no array built.
They and their helpers are inlined into the laws (``inline="always"``): compiled as functions of
their own, each call kept reference-count pairs for the table's arrays, and the laws' outputs
took 1.5 times as long (``benchmarks/README.md``).

A schedule crosses into compiled code as one :class:`ScheduleTable`, a named tuple of arrays
built (and checked) by :func:`schedule_table`; the compiled functions read it by field name::

    table.overlap_rad         delta_o [rad]
    table.boundaries_rad      the n - 1 interior boundaries [rad], increasing
    table.gains               K_j, shape (n, 3, 9) [N m per design-state unit]
    table.trim_sweep_rad      the n_t trim-table sweeps [rad], increasing
    table.trim_u_Nm           u_trim, shape (n_t, 3) [N m]

The number of regions is ``gains.shape[0]``, the trim-table size ``trim_sweep_rad.size``.
``numpy.asarray(table)`` lays it out flat, field by field
(:func:`nonlinear.compiled_params.flat_values`), as the C export writes it.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from nonlinear import layout as L
from nonlinear._jit import jit
from nonlinear.compiled_params import flat_values
from nonlinear.plant import euler_rate_terms, row_dot
from safeio.errors import ConfigError

__all__ = [
    "SCHEDULE_FIELDS",
    "FlatLayout",
    "ScheduleTable",
    "blend_weight",
    "checked_schedule",
    "design_state_terms",
    "feedback_at",
    "gain_position",
    "schedule_table",
    "scheduled_feedback_terms",
    "scheduled_gain",
    "scheduled_trim",
    "scheduled_trim_terms",
]

NU, NXD = 3, 9

#: the fields of a schedule, in order: name -> "what [unit]"
SCHEDULE_FIELDS = {
    "overlap_rad": "half-width delta_o of each blending band [rad]",
    "boundaries_rad": "interior region boundaries, increasing [rad]",
    "gains": "region gains K_j, n x 3 x 9, flown as du = +K v [N m per design-state unit]",
    "trim_sweep_rad": "trim-table sweeps, increasing [rad]",
    "trim_u_Nm": "trim moments u_trim, n_t x 3 [N m]",
}


class FlatLayout:
    """A named tuple that ``numpy.asarray`` lays out flat, field by field, in the order of the
    C export (:func:`nonlinear.compiled_params.flat_values`)."""

    __slots__ = ()

    def __array__(self, dtype=None, copy=None):
        """The record's values, one float64 entry each (cast to ``dtype`` when given)."""
        flat = flat_values(self)
        return flat if dtype is None else flat.astype(dtype)


class ScheduleTable(FlatLayout, namedtuple("ScheduleTable", list(SCHEDULE_FIELDS))):
    """A gain schedule as the compiled code reads it (module docstring).

    Built by :func:`schedule_table`.

    Attributes
    ----------
    overlap_rad : float
        Half-width delta_o of each blending band [rad].
    boundaries_rad : numpy.ndarray
        The ``n - 1`` interior region boundaries, increasing [rad].
    gains : numpy.ndarray
        The region gains, shape ``(n, 3, 9)``, flown as ``du = +K v``
        [N m per design-state unit].
    trim_sweep_rad : numpy.ndarray
        The ``n_t`` trim-table sweeps, increasing [rad].
    trim_u_Nm : numpy.ndarray
        The trim moments, shape ``(n_t, 3)`` [N m].
    """

    __slots__ = ()
    #: field name -> "what [unit]" (the C export's labels)
    descriptions = SCHEDULE_FIELDS


def _column(values) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(values, dtype=float).ravel())


def checked_schedule(boundaries, overlap, gains, trim_sigma, trim_u) -> dict:
    """The fields of a :class:`ScheduleTable` from its parts, checked; see :func:`schedule_table`.

    Parameters
    ----------
    boundaries, overlap, gains, trim_sigma, trim_u
        As :func:`schedule_table` takes them.

    Returns
    -------
    dict
        Field name -> value: contiguous float64 arrays and the float overlap.
    """
    gains = [np.asarray(k, dtype=float) for k in gains]
    b = _column(boundaries)
    n = len(gains)
    if n < 1 or any(k.shape != (NU, NXD) for k in gains):
        raise ConfigError("gains", f"must be one or more {NU} x {NXD} matrices")
    if b.size != n - 1 or np.any(np.diff(b) <= 0):
        raise ConfigError("boundaries", f"must be {n - 1} increasing values", boundaries)
    if not (overlap >= 0.0) or (b.size > 1 and 2.0 * overlap >= np.min(np.diff(b))):
        raise ConfigError("overlap", "must be >= 0 and less than half the region width", overlap)
    ts = _column(trim_sigma)
    tu = np.ascontiguousarray(np.asarray(trim_u, dtype=float).reshape(-1, NU))
    if ts.size < 1 or tu.shape[0] != ts.size or np.any(np.diff(ts) <= 0):
        raise ConfigError("trim table", "needs increasing sweeps and one u_trim row each")
    return {
        "overlap_rad": float(overlap),
        "boundaries_rad": b,
        "gains": np.ascontiguousarray(np.stack(gains)),
        "trim_sweep_rad": ts,
        "trim_u_Nm": tu,
    }


def schedule_table(boundaries, overlap, gains, trim_sigma, trim_u) -> ScheduleTable:
    """The schedule :func:`scheduled_gain` and :func:`scheduled_trim` read, checked.

    Parameters
    ----------
    boundaries : sequence of float
        Interior region boundaries [rad], increasing (``len(gains) - 1`` of them).
    overlap : float
        Half-width delta_o of each overlap band [rad]; bands must not meet.
    gains : sequence of ndarray
        One 3 x 9 gain per region, flown as ``du = +K v`` (python-control's gain is ``-K``)
        [N m per design-state unit].
    trim_sigma, trim_u : array_like
        Trim table: sweeps [rad] (increasing) and u_trim [N m], shape (n_t, 3).

    Returns
    -------
    ScheduleTable
        The schedule.
    """
    return ScheduleTable(**checked_schedule(boundaries, overlap, gains, trim_sigma, trim_u))


@jit
def blend_weight(sigma, boundary, overlap):
    """Weight w of the lower region's gain in the band around ``boundary`` (1 below, 0 above)."""
    if overlap <= 0.0:
        return 1.0 if sigma < boundary else 0.0
    w = (boundary + overlap - sigma) / (2.0 * overlap)
    return min(1.0, max(0.0, w))


@jit(inline="always")
def design_state_terms(y, xi):
    """The design state ``v = [e1; e2; xi]`` of the measurement ``y`` as a 9-tuple.

    ``e1 = Omega - Omega_c`` [rad], ``e2 = R(Omega) omega - dOmega_c`` [rad/s] (the products of
    ``matvec(R_matrix(Omega), omega)``, in its order), ``xi`` the first three entries of the
    controller state ``xi`` (the integral of ``e1``) [rad s].
    """
    R = euler_rate_terms(y[L.Y_OM], y[L.Y_OM + 1])
    w0, w1, w2 = y[L.Y_W], y[L.Y_W + 1], y[L.Y_W + 2]
    return (
        y[L.Y_OM] - y[L.Y_OMC],
        y[L.Y_OM + 1] - y[L.Y_OMC + 1],
        y[L.Y_OM + 2] - y[L.Y_OMC + 2],
        row_dot(R, 0, w0, w1, w2) - y[L.Y_DOMC],
        row_dot(R, 1, w0, w1, w2) - y[L.Y_DOMC + 1],
        row_dot(R, 2, w0, w1, w2) - y[L.Y_DOMC + 2],
        xi[0],
        xi[1],
        xi[2],
    )


@jit(inline="always")
def gain_position(sigma, table):
    """Where ``sigma`` [rad] lies in the schedule: ``(k, w, blended)``, inside the band around
    boundary ``k`` (``blended``) the weight ``w`` of region ``k``'s gain (``1 - w`` goes to region
    ``k + 1``), else region ``k`` alone (``w`` unused)."""
    dov = table.overlap_rad
    boundaries = table.boundaries_rad
    j = 0
    for k in range(boundaries.size):
        b = boundaries[k]
        if abs(sigma - b) < dov:
            return k, blend_weight(sigma, b, dov), True
        if sigma >= b:
            j = k + 1
        else:  # below b and outside its band: the later boundaries and bands lie further above
            break
    return j, 1.0, False


@jit
def scheduled_gain(sigma, table):
    """The 3 x 9 gain K(sigma) at the measured sweep ``sigma`` [rad] of a schedule ``table``.

    One pass over the boundaries: inside a band (bands do not meet) the blend
    of its two regions, else the gain of the region ``sigma`` lies in. ``table`` is a
    :class:`ScheduleTable`, or a record with its fields.
    """
    gains = table.gains
    k, w, blended = gain_position(sigma, table)
    if blended:
        return w * gains[k] + (1.0 - w) * gains[k + 1]
    return gains[k].copy()


@jit(inline="always")
def _feedback_row(gains, k, w, blended, i, v):
    """Row ``i`` of ``K(sigma) v``, summed in index order from 0 (``small_matvec``'s sums)."""
    s = 0.0
    if blended:
        rest = 1.0 - w
        for j in range(NXD):
            s += (w * gains[k, i, j] + rest * gains[k + 1, i, j]) * v[j]
    else:
        for j in range(NXD):
            s += gains[k, i, j] * v[j]
    return s


@jit(inline="always")
def feedback_at(gains, k, w, blended, v):
    """``K v`` as a 3-tuple [N m] at a position ``(k, w, blended)`` of :func:`gain_position`,
    for a law that needs the position for more than the gain (the adapters' point systems)."""
    return (
        _feedback_row(gains, k, w, blended, 0, v),
        _feedback_row(gains, k, w, blended, 1, v),
        _feedback_row(gains, k, w, blended, 2, v),
    )


@jit(inline="always")
def scheduled_feedback_terms(sigma, table, v):
    """``K(sigma) v`` as a 3-tuple [N m], for the design state ``v`` (a 9-tuple or array).

    The products and sums of ``small_matvec(scheduled_gain(sigma, table), v)``, in the same
    order (tested bit for bit), without building the gain.
    """
    k, w, blended = gain_position(sigma, table)
    return feedback_at(table.gains, k, w, blended, v)


@jit(inline="always")
def _trim_column(sigma, ts, tu, j, i):
    """Column ``i`` of the trim table at ``sigma``, with ``ts[j] <= sigma < ts[j + 1]``: the
    arithmetic of ``numpy.interp`` (numba's), NaN fallbacks included."""
    if ts[j] == sigma:
        return tu[j, i]
    slope = (tu[j + 1, i] - tu[j, i]) / (ts[j + 1] - ts[j])
    value = slope * (sigma - ts[j]) + tu[j, i]
    if np.isnan(value):
        value = slope * (sigma - ts[j + 1]) + tu[j + 1, i]
        if np.isnan(value) and tu[j, i] == tu[j + 1, i]:
            value = tu[j, i]
    return value


@jit(inline="always")
def scheduled_trim_terms(sigma, table):
    """u_trim(sigma) as a 3-tuple [N m], linear in the trim table of ``table`` (held beyond its
    ends).

    Each entry is ``numpy.interp(sigma, trim_sweep_rad, trim_u_Nm[:, i])`` to the bit (tested),
    with the interval found once for the three columns: numba's ``interp`` of a scalar builds
    arrays on every call (0.45 us for the three columns in a micro-loop, against 0.15 us for this
    function compiled on its own and 0.08 us inlined).
    """
    ts, tu = table.trim_sweep_rad, table.trim_u_Nm
    n = ts.size
    if n == 1:
        return tu[0, 0], tu[0, 1], tu[0, 2]
    if np.isnan(sigma):
        return sigma, sigma, sigma
    if sigma < ts[0]:
        return tu[0, 0], tu[0, 1], tu[0, 2]
    if sigma >= ts[n - 1]:
        return tu[n - 1, 0], tu[n - 1, 1], tu[n - 1, 2]
    j = 0
    while sigma >= ts[j + 1]:
        j += 1
    return (
        _trim_column(sigma, ts, tu, j, 0),
        _trim_column(sigma, ts, tu, j, 1),
        _trim_column(sigma, ts, tu, j, 2),
    )


@jit
def scheduled_trim(sigma, table):
    """u_trim(sigma) [N m] as an array (:func:`scheduled_trim_terms`)."""
    u = np.empty(NU)
    u[0], u[1], u[2] = scheduled_trim_terms(sigma, table)
    return u
