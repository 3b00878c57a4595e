"""
Linearise at several sweeps: Bode plots and margins
===================================================

:func:`lpv.linearize.trim` finds the moment that holds the vehicle at rest at a frozen sweep,
and :func:`lpv.linearize.plant_ss` returns the Jacobians of the simulator's own equations there
as a python-control :class:`~control.StateSpace`. This example compares the pitch channel
(moment command ``u_y`` to pitch angle) across the sweep range, with and without the 25 Hz
surface actuators, then closes a pitch loop with a PD law and reads its margins
(:ref:`model-equations`, :ref:`lmi-design-model`).
"""

import os

import control
import matplotlib.pyplot as plt
import numpy as np

from hmv import VehicleModel
from lpv.linearize import plant_ss, trim

# HMV_DOCS_QUICK=1: three sweeps and a coarse frequency grid
QUICK = os.environ.get("HMV_DOCS_QUICK", "0") not in ("", "0")
sweeps_deg = (5.0, 15.0, 25.0) if QUICK else (5.0, 10.0, 15.0, 20.0, 25.0)
omega = np.logspace(-1, 3, 200 if QUICK else 1000)  # [rad/s]

vehicle = VehicleModel()

# %%
# Trim and linearisation
# ----------------------
# The trim moment grows with the sweep (the moved centre of mass and the sweep-dependent
# pitching moment); the rigid-body plant has the states [Omega, omega].
plants = {}
for s in sweeps_deg:
    tr = trim(vehicle, s)                          # sweep [deg]; the attitude defaults to the trim's
    rigid = plant_ss(vehicle, tr)                  # or plant_ss(vehicle, s): trimmed, then linearised
    full = plant_ss(vehicle, tr, actuators=True)
    plants[s] = (rigid, full)
    poles = np.linalg.eigvals(rigid.A)
    print(f"sigma = {s:4.1f} deg: u_trim = {np.array2string(tr.u, precision=1)} N m, "
          f"rigid-body poles (max Re) = {poles.real.max():+.3f} 1/s, full plant: {full.nstates} states")

# %%
# Bode plot of the pitch channel
# ------------------------------
# Inputs 0-2 are the moment command, outputs 0-2 the attitude; the pitch channel is
# input 1, output 1. The actuators add the phase lag that limits any loop's bandwidth.
# Every phase is drawn on one branch, (-360, 0] deg, which holds this channel's whole range
# (the rigid body's -180 deg and up to -180 deg more from the actuators): where a lightly damped
# mode turns the phase by almost 180 deg between two grid frequencies, unwrapping alone cannot
# tell a lag from a lead, and curves of neighbouring sweeps landed 360 deg apart.


def phase_deg(response):
    """The phase of a frequency response on the branch (-360, 0] deg."""
    return -np.mod(-np.degrees(np.ravel(response.phase)), 360.0)


fig, (ax_mag, ax_ph) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
for s, (rigid, full) in plants.items():
    for sys, style, tag in ((rigid, "--", "rigid"), (full, "-", "with actuators")):
        resp = control.frequency_response(sys[1, 1], omega)
        ax_mag.loglog(omega, resp.magnitude, style, label=f"{s:g} deg, {tag}")
        ax_ph.semilogx(omega, phase_deg(resp), style)
ax_mag.set_ylabel("|phi / u_y| [rad/(N m)]")
ax_ph.set_ylabel("phase [deg]")
ax_ph.set_xlabel("frequency [rad/s]")
ax_mag.legend(fontsize=7, ncol=2)
for ax in (ax_mag, ax_ph):
    ax.grid(alpha=0.3, which="both")
fig.tight_layout()

# %%
# A pitch loop and its margins
# ----------------------------
# A PD law ``u_y = -J_yy (k_p phi + k_d q)`` with a 4 rad/s natural frequency, on the plant
# with actuators; python-control's ``stability_margins`` gives the gain margin, the phase margin
# and their crossover frequencies of the loop broken at the plant input.
J_yy = 200.0  # pitch inertia at the initial sweep [kg m^2]
w_n, zeta = 4.0, 0.8
pd = control.tf([J_yy * 2 * zeta * w_n, J_yy * w_n**2], [1.0 / 400.0, 1.0])  # roll-off at 400 rad/s
for s, (_, full) in plants.items():
    loop = pd * control.ss2tf(full[1, 1])
    gm, pm, wg, wp = control.margin(loop)
    print(f"sigma = {s:4.1f} deg: gain margin = {20 * np.log10(gm):5.1f} dB at {wg:6.1f} rad/s, "
          f"phase margin = {pm:5.1f} deg at {wp:5.2f} rad/s")
