"""Guidance commands: attitude command Omega_c(t) and sweep command delta_1c(t).

Per attitude channel ``Omega_c,i(t) = c0_i + A_i sin(w_i t + phi_i)`` (constant
and sinusoidal tracking are the same code path), and a smooth sweep manoeuvre
from ``start`` to ``end`` over ``[t0, t0 + T]``::

    delta_1c = d0 + (d1 - d0) (s - sin(2 pi s) / (2 pi)),   s = (t - t0) / T in [0, 1]

(the paper scenario, :ref:`model-scenario`: 10 deg to 20 deg over 0-10 s), whose rate and
acceleration are zero at both ends.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from nonlinear import layout as L
from nonlinear._jit import jit
from safeio.description import Description, entries
from safeio.errors import ConfigError

TWO_PI = 2.0 * math.pi

DEG = math.pi / 180.0
#: the sweep angles the vehicle model accepts [deg]: the range of the sweep commands
SWEEP_LIMITS_DEG = (0.0, 60.0)


def check_sweep_deg(sweep_deg, field: str = "sweep_deg") -> float:
    """A sweep angle [deg], checked: a real number inside :data:`SWEEP_LIMITS_DEG`.

    The range is the model's.

    The one check of a sweep given to a public function (a frozen sweep of the linear tools, the
    operating sweep of a study).

    Parameters
    ----------
    sweep_deg : float
        The sweep angle [deg].
    field : str, optional
        The name the error gives it (a command-line option, a spec field).

    Returns
    -------
    float
        The sweep [deg].

    Raises
    ------
    ConfigError
        For anything but a finite number in the range, naming ``field`` and the range.
    """
    real = isinstance(sweep_deg, (int, float, np.integer, np.floating))
    if isinstance(sweep_deg, (bool, np.bool_)) or not real:
        raise ConfigError(
            field, "must be a sweep angle in degrees (a number)", type(sweep_deg).__name__
        )
    lo, hi = SWEEP_LIMITS_DEG
    if not lo - 1e-9 <= float(sweep_deg) <= hi + 1e-9:  # NaN fails too
        raise ConfigError(field, f"must be in [{lo:g}, {hi:g}] deg (the model's range)", sweep_deg)
    return float(sweep_deg)


class Reference(Description):
    """Attitude and sweep commands (angles in deg, times in s, frequencies in rad/s)."""

    attitude_deg: entries(3, ge=-180.0, le=180.0) = Field(
        (5.0, 8.15, -4.0), description="constant part of Omega_c [deg]"
    )
    amplitude_deg: entries(3, ge=0.0, le=90.0) = Field(
        (0.0, 0.0, 0.0), description="sinusoid amplitudes [deg]"
    )
    frequency_rad_s: entries(3, ge=0.0, le=1000.0) = Field(
        (0.0, 0.0, 0.0), description="sinusoid frequencies [rad/s]"
    )
    phase_rad: entries(3, ge=-TWO_PI, le=TWO_PI) = Field(
        (0.0, 0.0, 0.0), description="sinusoid phases [rad]"
    )
    sweep_start_deg: float = Field(
        10.0,
        ge=SWEEP_LIMITS_DEG[0],
        le=SWEEP_LIMITS_DEG[1],
        description="sweep command before the manoeuvre [deg]",
    )
    sweep_end_deg: float = Field(
        20.0,
        ge=SWEEP_LIMITS_DEG[0],
        le=SWEEP_LIMITS_DEG[1],
        description="sweep command after the manoeuvre [deg]",
    )
    sweep_t0_s: float = Field(
        0.0,
        ge=0.0,
        le=3600.0,
        description="start of the sweep manoeuvre (at most the "
        "longest run, scenario.duration_s <= 3600 s) [s]",
    )
    sweep_duration_s: float = Field(
        10.0,
        ge=1e-3,
        le=3600.0,
        description="duration of the sweep manoeuvre (from 1 ms, a step, to the longest run) [s]",
    )

    def pack(self) -> np.ndarray:
        """Flat reference parameters (layout.R_*)."""
        r = np.zeros(L.NR)
        r[L.R_C0 : L.R_C0 + 3] = np.asarray(self.attitude_deg) * DEG
        r[L.R_AMP : L.R_AMP + 3] = np.asarray(self.amplitude_deg) * DEG
        r[L.R_FREQ : L.R_FREQ + 3] = self.frequency_rad_s
        r[L.R_PHASE : L.R_PHASE + 3] = self.phase_rad
        r[L.R_SW_START], r[L.R_SW_END] = self.sweep_start_deg * DEG, self.sweep_end_deg * DEG
        r[L.R_SW_T0], r[L.R_SW_DUR] = self.sweep_t0_s, self.sweep_duration_s
        return r


@jit(error_model="numpy")
def _sweep(t, d0, d1, t0, dur):
    """(delta_1c, d delta_1c/dt) at time t [rad, rad/s] from the sweep's start and end [rad],
    start time and duration [s] (``dur`` > 0, as :class:`Reference` validates: its divisions
    need no zero check, so a caller holding arrays across this call keeps no reference count)."""
    s = (t - t0) / dur
    if s <= 0.0:
        return d0, 0.0
    if s >= 1.0:
        return d1, 0.0
    two_pi = 2.0 * math.pi
    return d0 + (d1 - d0) * (s - math.sin(two_pi * s) / two_pi), (d1 - d0) * (
        1.0 - math.cos(two_pi * s)
    ) / dur


@jit
def sweep_command(t, r):
    """(delta_1c, d delta_1c/dt) at time t [rad, rad/s]."""
    return _sweep(t, r[L.R_SW_START], r[L.R_SW_END], r[L.R_SW_T0], r[L.R_SW_DUR])


@jit
def measure(t, x, r, y):
    """Fill the measurement vector y (layout.Y_*) from the plant state and the commands."""
    # x and r are read into tuples, and y written, with no branch and no call that can raise
    # in between (none allocates): numba then keeps no reference count for them. This runs four
    # times per step.
    measured = (x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8], x[9], x[10])
    c0 = (r[L.R_C0], r[L.R_C0 + 1], r[L.R_C0 + 2])
    a = (r[L.R_AMP], r[L.R_AMP + 1], r[L.R_AMP + 2])
    w = (r[L.R_FREQ], r[L.R_FREQ + 1], r[L.R_FREQ + 2])
    ph = (r[L.R_PHASE], r[L.R_PHASE + 1], r[L.R_PHASE + 2])
    d1c, d1c_dot = _sweep(t, r[L.R_SW_START], r[L.R_SW_END], r[L.R_SW_T0], r[L.R_SW_DUR])
    s0, s1, s2 = math.sin(w[0] * t + ph[0]), math.sin(w[1] * t + ph[1]), math.sin(w[2] * t + ph[2])
    k0, k1, k2 = math.cos(w[0] * t + ph[0]), math.cos(w[1] * t + ph[1]), math.cos(w[2] * t + ph[2])
    for i in range(L.Y_OMC):
        y[i] = measured[i]
    y[L.Y_OMC], y[L.Y_OMC + 1], y[L.Y_OMC + 2] = (
        c0[0] + a[0] * s0,
        c0[1] + a[1] * s1,
        c0[2] + a[2] * s2,
    )
    y[L.Y_DOMC], y[L.Y_DOMC + 1], y[L.Y_DOMC + 2] = (
        a[0] * w[0] * k0,
        a[1] * w[1] * k1,
        a[2] * w[2] * k2,
    )
    y[L.Y_DDOMC], y[L.Y_DDOMC + 1], y[L.Y_DDOMC + 2] = (
        -a[0] * w[0] * w[0] * s0,
        -a[1] * w[1] * w[1] * s1,
        -a[2] * w[2] * w[2] * s2,
    )
    y[L.Y_D1C], y[L.Y_D1CD] = d1c, d1c_dot
