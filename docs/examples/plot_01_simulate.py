"""
Simulate a controller and plot it
=================================

The paper scenario (20 s; sweep from 10 to 20 deg over the first 10 s; attitude command
(5, 8.15, -4) deg from the trim attitude (0, 10.15, 0) deg) flown by the paper's
prescribed-time controller ``ptadp``. See :ref:`model-scenario` for the scenario and
:ref:`controller-law` for the law.
"""

import os

import matplotlib.pyplot as plt
import numpy as np

from analysis.metrics import method_metrics
from hmv import build_scenario, make_controller, simulate

# HMV_DOCS_QUICK=1: a 4 s run instead of the scenario's 20 s
QUICK = os.environ.get("HMV_DOCS_QUICK", "0") not in ("", "0")
scenario = build_scenario("paper", duration_s=4.0 if QUICK else 20.0)

# %%
# A controller is built on its *nominal* vehicle model (``scenario.vehicle``); the plant the
# simulator integrates is that model with the scenario's mismatch applied (``scenario.plant``).
controller = make_controller("ptadp", scenario.vehicle)
result = simulate(scenario, controller)
print(f"T_c = {controller.T_c} s, k = {controller.k:.4f} 1/s, m = {controller.m:.6f}")
print(f"{len(result.t)} samples, {result.meta['wall_time_s']:.2f} s wall")

# %%
# Attitude errors and the moments the surfaces produced
# ------------------------------------------------------
# Every signal of a result is named and carries its unit (``result.units``). The dotted line is
# the prescribed time T_c = 1.5 s.
channels = (("gamma", "x", "roll"), ("phi", "y", "pitch"), ("psi", "z", "yaw"))
fig, axes = plt.subplots(2, 3, figsize=(11, 5.5), sharex=True)
for j, (angle, axis, label) in enumerate(channels):
    axes[0, j].plot(result.t, np.degrees(result[f"e_{angle}"]))
    axes[0, j].set_title(f"{label} error e_{angle} [deg]")
    axes[1, j].plot(result.t, result[f"Mg_{axis}"], lw=0.8)
    axes[1, j].set_title(f"{label} moment Mg_{axis} [{result.units[f'Mg_{axis}']}]")
    axes[1, j].set_xlabel("t [s]")
for ax in axes.flat:
    ax.axvline(1.5, color="grey", ls=":", lw=0.8)
    ax.grid(alpha=0.3)
fig.tight_layout()

# %%
# Inside the controller: the sliding variable and the ADP term
# ------------------------------------------------------------
# The controller's internal signals are logged with the run (``sig.<name>``). In SI units the
# actor-critic's moment M_RL stays near 1e-3 N m, against moments of a hundred N m: the finding
# of :ref:`controller-units`.
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 3.5))
for angle, axis, label in channels:
    ax1.plot(result.t, result[f"sig.S_{angle}"], label=f"S_{angle}")
    ax2.plot(result.t, result[f"sig.M_RL_{axis}"], label=f"M_RL_{axis}")
ax1.set_ylabel(f"S [{result.units['sig.S_gamma']}]")
ax2.set_ylabel(f"M_RL [{result.units['sig.M_RL_x']}]")
for ax in (ax1, ax2):
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
fig.tight_layout()

# %%
# The report's metrics of one run
# -------------------------------
# :func:`analysis.metrics.method_metrics` computes the figures defined in
# :ref:`report-metrics`; a settling time that is never reached is ``None``.
metrics = method_metrics(result, steady_window_s=min(5.0, scenario.duration_s / 2))
for channel, m in metrics["channels"].items():
    ts = m["settling_time_s"]["0.1"]
    ts_text = "never" if ts is None else f"{ts:.3f} s"
    print(f"{channel:5s} t_s(0.1 deg) = {ts_text:>8s}   steady = {m['steady_accuracy_deg']:.4f} deg   "
          f"peak |M| = {m['peak_moment_Nm']:6.1f} N m   energy = {m['energy_N2m2s']:.4g} N^2 m^2 s")
print(f"peak |M_RL| = {metrics['ptadp']['peak_M_RL_Nm']:.2e} N m")
