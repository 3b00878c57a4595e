"""
A realistic flight computer and a margin by simulation
======================================================

The paper scenario is flown twice: by the idealised computer of the paper (the controller at
every 1 ms step, exact measurements) and by the realistic one of :ref:`flight-computer-realistic`
(500 Hz, a 4 ms delay, inertial-unit noise, rate-limited surfaces). Then LQR's delay margin in
pitch is found by bisection on the nonlinear closed loop and set against its linear value
(:ref:`flight-computer-margins`).
"""

import os

import matplotlib.pyplot as plt
import numpy as np

from analysis.metrics import method_metrics, rate_saturation
from analysis.runs import cached_controller
from analysis.simulated_margins import MarginSpec, linear_reference, simulated_margins
from hmv import build_scenario, simulate
from nonlinear.scenario import with_realistic_flight_computer

# HMV_DOCS_QUICK=1: a 4 s scenario and coarse bisections; otherwise the full 20 s and fine ones
QUICK = os.environ.get("HMV_DOCS_QUICK", "0") not in ("", "0")
ideal = build_scenario("paper", duration_s=4.0 if QUICK else 20.0)
settings = {"ideal": ideal, "realistic": with_realistic_flight_computer(ideal)}
print(settings["realistic"].flight_computer.model_dump())

# %%
# Both settings, two methods
# --------------------------
# The same controller object flies both settings: it sees only the measurements the computer
# gives it. The steady accuracy is the largest attitude error over the last 5 s of the run
# (the last second in the quick version, where it then includes some of the transient).
fig, ax = plt.subplots(figsize=(8, 3.8))
for method, colour in (("ptadp", "C3"), ("lqr", "C1")):
    controller = cached_controller(method, ideal.vehicle, {})
    for setting, style in (("ideal", "-"), ("realistic", "--")):
        result = simulate(settings[setting], controller)
        metrics = method_metrics(result, steady_window_s=1.0 if QUICK else 5.0)
        accuracy = max(c["steady_accuracy_deg"] for c in metrics["channels"].values())
        limited = rate_saturation(result)["any"]
        print(f"{method:6s} {setting:9s} steady accuracy {accuracy:.4f} deg, rate-limited {100 * limited:.1f} % of the time")
        ax.plot(result.t, np.degrees(result["e_pitch"]), style, color=colour, label=f"{method}, {setting}")
ax.set_xlabel("time t [s]")
ax.set_ylabel("pitch error e1 [deg]")
ax.set_ylim(-1.0, 1.0)
ax.grid(alpha=0.3)
ax.legend(ncol=2)
fig.tight_layout()

# %%
# LQR's delay margin, simulated and linear
# ----------------------------------------
# Each margin is a bisection of nonlinear runs (convergence criterion in
# :func:`analysis.simulated_margins.converges`). The simulator holds the command over one step,
# half a step of delay, so the linear reference is the loop with that delay added ("with_hold").
spec = (MarginSpec(delay_tolerance_s=0.01, gain_tolerance_db=6.0, duration_s=4.0, slow_duration_s=8.0)
        if QUICK else MarginSpec())
simulated = simulated_margins("lqr", ideal.vehicle, spec, workers=1)
reference = linear_reference(cached_controller("lqr", ideal.vehicle, {}), ideal.vehicle, spec)
for channel in ("roll", "pitch", "yaw"):
    print(f"{channel:5s} delay margin: simulated {simulated['channels'][channel]['delay_margin_s']:.4f} s, "
          f"linear with the hold {reference[channel]['with_hold']['delay_margin_s']:.4f} s "
          f"(bisection tolerance {spec.delay_tolerance_s:g} s)")
