"""
C99 export and software in the loop
===================================

PT-ADP, the paper's controller, is exported as C99 code (:ref:`export-c`), compiled with the
strict flags, replayed against the Python law on the logged inputs of a run, and flown in the
loop of the paper scenario with the realistic flight computer; the figure shows the run and how
far the C run parts from the Python run.
"""

import os
import tempfile
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from hmv import build_scenario, make_controller, simulate
from nonlinear.scenario import with_realistic_flight_computer
from workbench.export_c.build import CompiledController, compile_library
from workbench.export_c.export import export_controller
from workbench.export_c.replay import logged_inputs, replay
from workbench.export_c.sil import simulate_sil

# HMV_DOCS_QUICK=1: a 4 s scenario; otherwise the full 20 s
QUICK = os.environ.get("HMV_DOCS_QUICK", "0") not in ("", "0")
scenario = with_realistic_flight_computer(
    build_scenario("paper", duration_s=4.0 if QUICK else 20.0)
)
controller = make_controller("ptadp", scenario.vehicle)

# %%
# Export and compile
# ------------------
# Three files: the law, its header and the parameter header with every value of the design.
with tempfile.TemporaryDirectory() as folder:
    start = time.perf_counter()
    files = export_controller(controller, Path(folder) / "ptadp_c")
    compile_library(Path(folder) / "ptadp_c", "ptadp", Path(folder) / "ptadp.so")
    print(f"exported {files} and compiled in {time.perf_counter() - start:.2f} s")
    print((Path(folder) / "ptadp_c" / "ptadp.h").read_text())

# %%
# Replay: the C fed what the Python law saw
# -----------------------------------------
report = replay(logged_inputs(scenario, controller), controller, CompiledController(controller))
print(
    f"{report.samples} samples; the Python law reproduced its logged commands: "
    f"{report.python_reproduced}"
)
print({key: f"{value:.2g}" for key, value in report.worst.items()})

# %%
# Software in the loop
# --------------------
python = simulate(scenario, controller)
sil = simulate_sil(scenario, controller)
fig, axes = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
worst = 0.0
for name in ("gamma", "phi", "psi"):
    difference = sil[name] - python[name]
    worst = max(worst, float(np.max(np.abs(difference))))
    axes[0].plot(python.t, np.degrees(python[f"e_{name}"]), label=name)
    axes[1].plot(python.t, np.degrees(difference), label=name)
print(f"largest attitude difference between the C and the Python run: {worst:.3g} rad")
axes[0].set_ylabel("tracking error [deg]")
axes[1].set_ylabel("C run - Python run [deg]")
axes[1].set_xlabel("t [s]")
axes[0].legend()
fig.suptitle(
    f"PT-ADP: exported C in the loop, realistic flight computer (largest difference "
    f"{worst:.2g} rad)"
)
fig.tight_layout()

# %%
# An implementation variant
# -------------------------
# The variants of :ref:`implementation` are exported as well; the super-twisting law carries its
# integral ``z`` as three more states, and its C flies the run of its Python law.
variant = make_controller("ptadp", scenario.vehicle, switching="super_twisting")
python_variant, sil_variant = simulate(scenario, variant), simulate_sil(scenario, variant)
gap = max(
    float(np.max(np.abs(sil_variant[name] - python_variant[name])))
    for name in ("gamma", "phi", "psi")
)
print(f"super-twisting ({variant.n_states} states): largest attitude difference {gap:.3g} rad")
