"""
The regional ref [9] design and its verification
================================================

The full ref [9] baseline: the sweep range [5, 25] deg cut into 4 regions, one LMI gain per
region (:func:`lpv.synthesis.regional.design_regional`), the gains blended across 1 deg overlap bands,
then checked on a fine sweep grid without LMIs (:func:`lpv.analysis.verify.verify_design`) and flown
on the paper scenario. The reading of the printed parameters is :ref:`baselines-ref9`.
"""

import os

import matplotlib.pyplot as plt
import numpy as np

from hmv import build_scenario, make_controller, simulate
from lpv.synthesis.regional import RegionalSpec, design_regional
from lpv.controllers.schedule import blend_weight
from lpv.analysis.verify import verify_design
from nonlinear.vehicle import DEG, VehicleModel

# HMV_DOCS_QUICK=1: a 1 deg verification grid and a 12 s run (the sweep still crosses two
# boundaries); otherwise 0.25 deg and the full 20 s
QUICK = os.environ.get("HMV_DOCS_QUICK", "0") not in ("", "0")
vehicle = VehicleModel()

# %%
# Design: the printed parameters
# ------------------------------
spec = RegionalSpec()  # gamma 3.5, lambda 0.5, eps 1e-4, 4 regions over [5, 25] deg, overlap 1 deg
design = design_regional(vehicle, spec)
print(f"certified: {design.certified}, design time {design.design_time_s:.2f} s")
for region in design.regions:
    s = region.synthesis
    print(f"region {region.number}: [{region.limits_deg[0]:g}, {region.limits_deg[1]:g}] deg, "
          f"grid {np.array2string(np.asarray(region.grid_deg), precision=2)}, status {s.status}, "
          f"worst decay {min(p.decay for p in s.points):.3f} 1/s, worst norm {max(p.hinf for p in s.points):.3f}")

# %%
# Verification on a fine grid
# ---------------------------
# At every frozen sweep: the closed-loop decay rate and H-infinity norm of the *blended* gain,
# and the decay rate once the 25 Hz actuators are in the loop (which the LMIs do not model).
check = verify_design(vehicle, design, step_deg=1.0 if QUICK else 0.25)
print(f"agrees with the certificates: {check.agrees}; violations at {list(check.violations)} deg")
print(f"min decay {check.min_decay:.3f} 1/s, max norm {check.max_hinf:.3f}, "
      f"stable with actuators: {check.stable_with_actuators}")

fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
ax1.plot(check.sigma_deg, check.decay, label="rigid-body design model")
ax1.plot(check.sigma_deg, check.decay_with_actuators, "--", label="with 25 Hz actuators")
ax1.axhline(spec.lmi.decay, color="k", lw=0.8, ls=":", label="required decay lambda")
ax1.set_ylabel("decay rate [1/s]")
ax1.legend(fontsize=8)
ax2.plot(check.sigma_deg, check.hinf)
ax2.axhline(spec.lmi.gamma, color="k", lw=0.8, ls=":", label="level gamma")
ax2.set_ylabel("||T_zd||_inf")
ax2.set_xlabel("frozen sweep sigma [deg]")
ax2.legend(fontsize=8)
for ax in (ax1, ax2):
    for b in spec.boundaries_deg:
        ax.axvspan(b - spec.overlap_deg, b + spec.overlap_deg, color="grey", alpha=0.15)
    ax.grid(alpha=0.3)
fig.tight_layout()

# %%
# The blend across one band
# -------------------------
# Inside a band of half-width delta_o around a boundary b the gain is w K_j + (1 - w) K_(j+1),
# with w going linearly from 1 to 0 across the band.
b = spec.boundaries_deg[1]
sig = np.linspace(b - 2, b + 2, 81)
w = [blend_weight(s * DEG, b * DEG, spec.overlap_deg * DEG) for s in sig]
fig, ax = plt.subplots(figsize=(6, 2.8))
ax.plot(sig, w)
ax.set_xlabel("measured sweep [deg]")
ax.set_ylabel("weight w of region j")
ax.grid(alpha=0.3)
fig.tight_layout()

# %%
# Flying the sweep manoeuvre
# --------------------------
# The registered controller ``lpv_ref9`` builds (or reads from the design cache) the same design.
scenario = build_scenario("paper", duration_s=12.0 if QUICK else 20.0)
result = simulate(scenario, make_controller("lpv_ref9", scenario.vehicle))
fig, ax = plt.subplots(figsize=(8, 3.5))
for ch in ("gamma", "phi", "psi"):
    ax.plot(result.t, np.degrees(result[f"e_{ch}"]), label=f"e_{ch}")
ax2 = ax.twinx()
ax2.plot(result.t, np.degrees(result["delta1"]), "k:", label="sweep")
ax.set_xlabel("t [s]")
ax.set_ylabel("attitude error [deg]")
ax2.set_ylabel("sweep [deg]")
ax.legend(loc="upper right", fontsize=8)
ax.grid(alpha=0.3)
fig.tight_layout()
