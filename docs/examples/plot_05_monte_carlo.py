"""
A Monte Carlo study
===================

A seeded robustness study (:ref:`report-studies`): the plant's inertia, pitching-moment slope
and surface effectiveness are drawn from the default uncertainty laws, and every run is flown
by two controllers on the same plant (common random numbers). The study runs here in this
process (``backend="serial"``); on a workstation the default backend uses every core, and the
command line runs the same study (``python -m workbench study montecarlo``).
"""

import os

import matplotlib.pyplot as plt

from analysis.study import DEFAULT_UNCERTAINTY, make_study, run_study, summary
from hmv import build_scenario

# HMV_DOCS_QUICK=1: 4 runs of 3 s; otherwise 24 runs of the full 20 s scenario
QUICK = os.environ.get("HMV_DOCS_QUICK", "0") not in ("", "0")
runs, duration = (4, 3.0) if QUICK else (24, 20.0)

for name, law in DEFAULT_UNCERTAINTY.items():
    print(f"{name:28s} {law}")

# %%
# Define and run
# --------------
# ``make_study`` checks everything that needs no run (names, laws, ranges); the seed makes the
# draws reproducible, run by run.
study = make_study(build_scenario("paper", duration_s=duration), controllers=("ptadp", "lqr"),
                   distributions=DEFAULT_UNCERTAINTY, runs=runs, seed=1)
table = run_study(study, backend="serial")
drawn = [c for c in table.columns if c.startswith("param.")]
print(f"{len(table)} rows (runs x controllers), {len(drawn)} drawn parameters per run, e.g. {drawn[:3]}")
print(table.groupby("controller")["status"].value_counts().to_string())

# %%
# The summary table
# -----------------
# Per controller: the distribution of the worst channel's settling time, steady accuracy and
# peak moment over the runs. (The steady accuracy is taken over the last 5 s, or over the whole
# run when it is shorter, as in the quick version, where it then includes the transient.)
print(summary(table).to_string())

# %%
# Distributions
# -------------
metric = "pitch.settling_time_s.0.1"
fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
for name, rows in table.groupby("controller"):
    axes[0].plot(rows["param.mismatch.inertia"], rows[metric], "o", label=name)
    axes[1].hist(rows["pitch.peak_moment_Nm"], bins=8, alpha=0.6, label=name)
axes[0].set_xlabel("plant inertia / nominal")
axes[0].set_ylabel("pitch t_s(0.1 deg) [s]")
axes[1].set_xlabel("pitch peak moment [N m]")
axes[1].set_ylabel("runs")
for ax in axes:
    ax.grid(alpha=0.3)
    ax.legend()
fig.tight_layout()
