"""
A small Pareto comparison
=========================

A comparison at one tuning says little: a controller that uses more moment settles faster.
This example sweeps one gain knob of each of two controllers, the prescribed time ``T_c`` of
``ptadp`` and the Bryson error scale ``e1_max_deg`` of ``lqr``, and plots each family's
settling time against its moment energy (:ref:`report-fair`). Each sweep is a parameter study
(:func:`analysis.study.make_study` with a ``grid``).
"""

import os

import matplotlib.pyplot as plt
import numpy as np

from analysis.study import make_study, run_study
from hmv import build_scenario

# HMV_DOCS_QUICK=1: 3 tunings per controller on a 4 s run; otherwise 7 on the full 20 s
QUICK = os.environ.get("HMV_DOCS_QUICK", "0") not in ("", "0")
n, duration = (3, 4.0) if QUICK else (7, 20.0)
scenario = build_scenario("paper", duration_s=duration)

knobs = {"ptadp": ("T_c", np.linspace(0.8, 3.0, n)), "lqr": ("e1_max_deg", np.geomspace(1.0, 10.0, n))}
channels = ("roll", "pitch", "yaw")

# %%
# Two sweeps
# ----------
fronts = {}
for controller, (param, values) in knobs.items():
    study = make_study(scenario, controllers=(controller,), grid={f"{controller}.{param}": list(values)},
                       runs=1, seed=0)
    table = run_study(study, backend="serial")
    settle = table[[f"{ch}.settling_time_s.0.1" for ch in channels]].max(axis=1)  # worst channel
    energy = table[[f"{ch}.energy_N2m2s" for ch in channels]].sum(axis=1)  # all axes
    fronts[controller] = (table[f"param.{controller}.{param}"].to_numpy(), settle.to_numpy(), energy.to_numpy())
    for v, t_s, e in zip(*fronts[controller]):
        print(f"{controller:6s} {param} = {v:6.3g}: worst t_s(0.1 deg) = {t_s:6.3f} s, energy = {e:9.4g} N^2 m^2 s")

# %%
# Settling time against moment energy
# -----------------------------------
# A settling time that is never reached is infinite and is left off the plot.
fig, ax = plt.subplots(figsize=(7, 4.5))
for controller, (values, settle, energy) in fronts.items():
    ok = np.isfinite(settle)
    ax.plot(energy[ok], settle[ok], "o-", label=f"{controller} ({knobs[controller][0]})")
    for v, e, t_s in zip(values[ok], energy[ok], settle[ok]):
        ax.annotate(f"{v:.3g}", (e, t_s), textcoords="offset points", xytext=(4, 4), fontsize=7)
ax.set_xscale("log")
ax.set_xlabel("moment energy, sum of the three axes [N^2 m^2 s]")
ax.set_ylabel("worst-channel settling time t_s(0.1 deg) [s]")
ax.grid(alpha=0.3, which="both")
ax.legend()
fig.tight_layout()
