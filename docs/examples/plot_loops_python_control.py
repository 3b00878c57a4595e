"""
python-control in and out: the loops of a schedule, and your own controller in flight
=====================================================================================

:func:`lpv.analysis.loops.loops` returns the loops of a scheduled linear controller at a frozen sweep as
python-control :class:`~control.StateSpace` objects: the loop ``L`` broken at the plant input (the
moment command, 25 Hz actuators in the loop), the input sensitivities ``S`` and ``T``, and the
closed-loop maps from a moment disturbance. Everything python-control offers (``bode_plot``,
``stability_margins``, ``forced_response``) then works on them.

The other way round, :class:`lpv.controllers.lti_adapter.LtiSystems` flies a python-control controller per
grid point, compiled by the simulator, with no compiled code of your own: here an observer-based
LQG designed with ``control.lqe`` on the workbench's linearised plants. The points' controllers
run in parallel and the sweep schedule blends their outputs.
"""

import os

import control
import matplotlib.pyplot as plt
import numpy as np

from hmv import make_controller, paper, simulate
from lpv.analysis.loops import loops
from nonlinear.vehicle import DEG, VehicleModel

# HMV_DOCS_QUICK=1: two sweeps, a coarse frequency grid and a 4 s flight instead of 20 s
QUICK = os.environ.get("HMV_DOCS_QUICK", "0") not in ("", "0")
sweeps_deg = (10.0, 20.0) if QUICK else (7.5, 12.5, 15.0, 17.5, 22.5)
omega = np.logspace(-1, 3, 150 if QUICK else 600)  # [rad/s]
vehicle = VehicleModel()

# %%
# The loops of the gain-scheduled LQR
# -----------------------------------
# ``lqr`` has one gain per region over [5, 25] deg, blended across 1 deg bands (15 deg is the
# middle of a band: the two regions' gains, half and half). The margins are those of
# ``lpv margins``: per channel, the loop broken at that channel with the other two closed. The loop
# is conditionally stable, so it has an upward and a downward gain margin; python-control's
# ``stability_margins`` reports only the one nearer 0 dB (here the downward one).
lqr = make_controller("lqr", vehicle)
fig, (ax_l, ax_s) = plt.subplots(1, 2, figsize=(10, 4))
for sweep in sweeps_deg:
    lp = loops(lqr, sweep)
    pitch = lp.margins[1]
    print(f"{sweep:4.1f} deg: pitch crossover {pitch.crossover_rad_s:5.2f} rad/s, phase margin "
          f"{pitch.phase_margin_deg:4.1f} deg, gain margin up {pitch.gain_margin_db:4.1f} dB and "
          f"down {pitch.gain_reduction_margin_db:5.1f} dB (python-control's stability_margins: "
          f"{pitch.python_control_gain_margin_db:5.1f} dB), disk margin {lp.disk_margin:.3f}")
    ax_l.loglog(omega, np.abs(lp.L[1, 1](1j * omega)), label=f"{sweep:g} deg")
    ax_s.loglog(omega, np.abs(lp.S[1, 1](1j * omega)), label=f"S, {sweep:g} deg")
    ax_s.loglog(omega, np.abs(lp.T[1, 1](1j * omega)), "--")
ax_l.axhline(1.0, color="k", lw=0.8)
ax_l.set(title="|L| pitch (u_y broken)", xlabel="frequency [rad/s]")
ax_s.set(title="|S| (solid) and |T| (dashed), pitch", xlabel="frequency [rad/s]")
ax_l.legend(fontsize=8)
for ax in (ax_l, ax_s):
    ax.grid(alpha=0.3, which="both")
fig.tight_layout()

# %%
# An observer-based LQG per region, designed with python-control
# --------------------------------------------------------------
# At each region's design point the rigid-body model in the error coordinates ``[e1; e2]`` is
# ``point.A[:6, :6]``, ``point.B[:6]`` (moment command) and ``point.Bw[:6]`` (moment disturbance).
# ``control.lqr`` gives the state feedback (with the ``lqr`` controller's Bryson weights), a Kalman
# filter estimates ``e2`` from ``e1`` alone (no rate gyro), the gain acts on the estimate, and the
# integral ``xi`` (kept by the adapter) is fed through. The adapter's input is always
# ``v = [e1; e2; xi]``: the ``e2`` columns are zero.
#
# The adapters take python-control's sign convention (``sign = -1``, the default): ``K`` as
# ``control.lqr`` returns it, for ``u = -K x``, and each system as ``control.feedback(P, C)``
# would close it, its output ``y`` flown as ``du = -y``. (The workbench's own gains,
# ``lqr.design.gains``, are for ``du = +K v``; fly them with ``sign=1``.) An adapter whose frozen
# loop is unstable anywhere on its grid warns when it is built, before it flies.
Q, R = lqr.design.spec.weights()
systems = []
for region in lqr.design.regions:
    point = region.point
    K, _, _ = control.lqr(point.A, point.B, Q, R)          # u = -K [e1; e2; xi]
    A6, B6, G6 = point.A[:6, :6], point.B[:6], point.Bw[:6]
    C1 = np.hstack([np.eye(3), np.zeros((3, 3))])
    gain, _, _ = control.lqe(A6, G6, C1, np.eye(3) * 100.0**2, np.eye(3) * 1e-4**2)
    A = A6 - B6 @ K[:, :6] - gain @ C1
    B = np.hstack([gain, np.zeros((6, 3)), -B6 @ K[:, 6:]])
    D = np.hstack([np.zeros((3, 6)), K[:, 6:]])
    systems.append(control.ss(A, B, K[:, :6], D))           # y = K [x_hat; xi], du = -y

layout = lqr.design.spec.layout
lqg = make_controller("lti_systems", vehicle, systems=systems, boundaries_deg=layout.boundaries_deg,
                      overlap_deg=layout.overlap_deg, trim_sweep_deg=lqr.design.trim_sigma_deg,
                      trim_u_Nm=lqr.design.trim_u)
for sweep in sweeps_deg:
    lp = loops(lqg, sweep)
    print(f"LQG at {sweep:4.1f} deg: {lp.L.nstates} states in the loop, pitch phase margin "
          f"{lp.margins[1].phase_margin_deg:4.1f} deg at {lp.margins[1].crossover_rad_s:5.2f} rad/s")

# %%
# Both flown on the paper scenario
# --------------------------------
# The LQG's states start at their equilibrium for the first measurement, so the estimate does not
# start from zero against the 5 deg initial error.
scenario = paper().replace(duration_s=4.0) if QUICK else paper()
runs = {"lqr": simulate(scenario, lqr), "LQG (lti_systems)": simulate(scenario, lqg)}
fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
for label, run in runs.items():
    axes[0].plot(run.t, run["e_phi"] / DEG, label=label)
    axes[1].plot(run.t, run["u_y"], label=label)
    tail = run.t >= run.t[-1] - 2.0
    print(f"{label}: last 2 s |e_phi| <= {np.max(np.abs(run['e_phi'][tail])) / DEG:.3f} deg, "
          f"peak |u_y| {np.max(np.abs(run['u_y'])):.0f} N m")
axes[0].set_ylabel("pitch error e_phi [deg]")
axes[1].set_ylabel("pitch moment command u_y [N m]")
axes[1].set_xlabel("time [s]")
axes[0].legend(fontsize=8)
for ax in axes:
    ax.grid(alpha=0.3)
fig.tight_layout()
plt.show()
