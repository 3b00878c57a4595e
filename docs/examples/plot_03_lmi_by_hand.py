"""
An LMI design by hand: change gamma and the weights, read the certificate
=========================================================================

One region of the ref [9] design, built piece by piece: the design models at three frozen
sweeps (:func:`lpv.linearize.design_point`), one common certificate for them
(:func:`lpv.synthesis.lmi.synthesize`), and what the returned :class:`~lpv.synthesis.lmi.Synthesis` says. The
LMIs are those of :ref:`lmi-families`; what a certificate proves is in :ref:`lmi-guarantees`.
"""

import os

import matplotlib.pyplot as plt
import numpy as np

from hmv import VehicleModel
from lpv.linearize import Weights, design_point
from lpv.synthesis.lmi import LinearPlant, LmiSpec, synthesize

# HMV_DOCS_QUICK=1: three levels and two weights instead of six and four
QUICK = os.environ.get("HMV_DOCS_QUICK", "0") not in ("", "0")
gammas = (2.0, 3.5, 8.0) if QUICK else (1.5, 2.0, 3.5, 5.0, 8.0, 15.0)
weights_e = (1000.0, 4000.0) if QUICK else (500.0, 1000.0, 2000.0, 4000.0)

vehicle = VehicleModel()
region_deg = (10.0, 12.5, 15.0)  # the region [10, 15] deg: its ends and its middle


def plants(W_e: float) -> list[LinearPlant]:
    """The design models of the region with attitude-error weight W_e [N m/rad]."""
    out = []
    for s in region_deg:
        dp = design_point(vehicle, s, weights=Weights(W_e=(W_e,) * 3))
        out.append(LinearPlant(dp.A, dp.B, dp.Bw, dp.C, dp.D, label=f"sigma={s:g}deg"))
    return out


def spec(gamma):
    # the printed decay rate and strictness margin; the numerical scaling of the LMIs is
    # chosen from the plants
    return LmiSpec(decay=0.5, gamma=gamma, epsilon=1e-4)


# %%
# One synthesis, read in full
# ---------------------------
# With gamma fixed, the synthesis minimises a bound on the gain (the least aggressive gain that
# meets the specification). Only the status ``optimal`` with a passing numerical re-check
# certifies the design; infeasibility is a result, not an exception.
result = synthesize([plants(2000.0)], spec(3.5), names=["region [10, 15] deg"])[0]
print(f"status: {result.status}, certified: {result.certified}")
print(f"certified level gamma = {result.gamma}, decay rate = {result.decay} 1/s")
print(f"largest LMI eigenvalue, re-checked with NumPy (<= 0 up to the solver's tolerance): {result.residual:.2e}")
print(f"condition number of the certificate X: {np.linalg.cond(result.X):.3g}")
for point in result.points:
    print(f"  {point.label}: closed-loop decay {point.decay:.3f} 1/s, ||T_zd||_inf = {point.hinf:.3f}")
print(f"gain K [N m per state unit], largest entry {np.abs(result.K).max():.3g}; solve {result.solve_time_s:.3f} s")

# %%
# The level gamma and the error weight W_e
# ----------------------------------------
# A smaller gamma or a larger W_e asks for a tighter attitude against the moment disturbance:
# the gain grows, and below some level the LMIs become infeasible (reported with the constraint
# family that binds).
table = {}
for W_e in weights_e:
    group = plants(W_e)
    for gamma in gammas:
        r = synthesize([group], spec(gamma))[0]
        table[W_e, gamma] = r
        worst = min(p.decay for p in r.points) if r.points else float("nan")
        print(f"W_e = {W_e:6.0f}  gamma = {gamma:5.1f}: {r.status:12s} certified={r.certified!s:5s} "
              f"|K|max = {np.abs(r.K).max() if r.K is not None else float('nan'):9.3g}  "
              f"worst decay = {worst:.3f} 1/s" + (f"\n    not certified: {r.message}" if not r.certified else ""))

fig, ax = plt.subplots(figsize=(7, 4))
for W_e in weights_e:
    ok = [(g, np.linalg.norm(table[W_e, g].K, 2)) for g in gammas if table[W_e, g].certified]
    if ok:
        g, k = zip(*ok)
        ax.loglog(g, k, "o-", label=f"W_e = {W_e:g} N m/rad")
ax.set_xlabel("H-infinity level gamma")
ax.set_ylabel("||K||_2 (physical units)")
ax.set_title("certified designs of one region")
ax.grid(alpha=0.3, which="both")
ax.legend()
fig.tight_layout()

# %%
# Minimising gamma needs a gain bound
# -----------------------------------
# With ``gamma=None`` the level is minimised; without a bound on the gain the optimum drives the
# gain towards values no actuator could follow, so a bound kappa on the scaled gain is given.
# With the moment weight W_u = 1 the moment that cancels a disturbance d is about d itself, so
# the level cannot fall much below 1.
for kappa in (1.0, 10.0):
    r = synthesize([plants(2000.0)], LmiSpec(decay=0.5, gamma=None, epsilon=1e-4, gain_bound=kappa))[0]
    if r.certified:
        print(f"gain bound {kappa:4.1f}: minimised gamma = {r.gamma:.4g}, scaled gain norm {r.gain_norm_scaled:.3g}")
    else:
        print(f"gain bound {kappa:4.1f}: {r.status}, not certified: {r.message}")
