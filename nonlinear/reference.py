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

TWO_PI = 2.0 * math.pi

DEG = math.pi / 180.0


class Reference(Description):
    """Attitude and sweep commands (angles in deg, times in s, frequencies in rad/s)."""

    attitude_deg: entries(3, ge=-180.0, le=180.0) = Field((5.0, 8.15, -4.0), description="constant part of Omega_c [deg]")
    amplitude_deg: entries(3, ge=0.0, le=90.0) = Field((0.0, 0.0, 0.0), description="sinusoid amplitudes [deg]")
    frequency_rad_s: entries(3, ge=0.0, le=1000.0) = Field((0.0, 0.0, 0.0), description="sinusoid frequencies [rad/s]")
    phase_rad: entries(3, ge=-TWO_PI, le=TWO_PI) = Field((0.0, 0.0, 0.0), description="sinusoid phases [rad]")
    sweep_start_deg: float = Field(10.0, ge=0.0, le=60.0, description="sweep command before the manoeuvre [deg]")
    sweep_end_deg: float = Field(20.0, ge=0.0, le=60.0, description="sweep command after the manoeuvre [deg]")
    sweep_t0_s: float = Field(0.0, ge=0.0, description="start of the sweep manoeuvre [s]")
    sweep_duration_s: float = Field(10.0, gt=0.0, description="duration of the sweep manoeuvre [s]")

    def pack(self) -> np.ndarray:
        """Flat reference parameters (layout.R_*)."""
        r = np.zeros(L.NR)
        r[L.R_C0:L.R_C0 + 3] = np.asarray(self.attitude_deg) * DEG
        r[L.R_AMP:L.R_AMP + 3] = np.asarray(self.amplitude_deg) * DEG
        r[L.R_FREQ:L.R_FREQ + 3] = self.frequency_rad_s
        r[L.R_PHASE:L.R_PHASE + 3] = self.phase_rad
        r[L.R_SW_START], r[L.R_SW_END] = self.sweep_start_deg * DEG, self.sweep_end_deg * DEG
        r[L.R_SW_T0], r[L.R_SW_DUR] = self.sweep_t0_s, self.sweep_duration_s
        return r


@jit
def sweep_command(t, r):
    """(delta_1c, d delta_1c/dt) at time t [rad, rad/s]."""
    d0, d1, t0, dur = r[L.R_SW_START], r[L.R_SW_END], r[L.R_SW_T0], r[L.R_SW_DUR]
    s = (t - t0) / dur
    if s <= 0.0:
        return d0, 0.0
    if s >= 1.0:
        return d1, 0.0
    two_pi = 2.0 * math.pi
    return d0 + (d1 - d0) * (s - math.sin(two_pi * s) / two_pi), (d1 - d0) * (1.0 - math.cos(two_pi * s)) / dur


@jit
def measure(t, x, r, y):
    """Fill the measurement vector y (layout.Y_*) from the plant state and the commands."""
    y[:L.Y_OMC] = x[:L.Y_OMC]
    for i in range(3):
        a, w, ph = r[L.R_AMP + i], r[L.R_FREQ + i], r[L.R_PHASE + i]
        arg = w * t + ph
        y[L.Y_OMC + i] = r[L.R_C0 + i] + a * math.sin(arg)
        y[L.Y_DOMC + i] = a * w * math.cos(arg)
        y[L.Y_DDOMC + i] = -a * w * w * math.sin(arg)
    y[L.Y_D1C], y[L.Y_D1CD] = sweep_command(t, r)
