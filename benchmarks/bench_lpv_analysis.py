"""Speed of the rate-bounded LPV analysis: cvxpy compilation against Clarabel's solve time.

The schedule analysed is ``lpv_ref9``'s (the default design, from the design cache) closed loop on
the design model with the plant's sweep-rate term, 9 sweeps over 5..25 deg, basis ``1, s, s^2``,
``|sigma_dot| <= 10 deg/s`` (the issue's case; goal: the analysis under 5 s). Measured in one
process, best and median of ``--repeats``:

1. linearisation of the 9 closed loops with their rate terms (:func:`lpv.gridded_build.schedule_system`);
2. the analysis itself (:func:`lpv.analysis.rate_bounded.analyze_rate_bounded`), end to end, split into
   building the cvxpy expressions, cvxpy's compilation (``compile_time_s``; the first repeat
   compiles the problem, later ones re-use it), Clarabel's own time (``solver_stats.solve_time``),
   and the rest (cvxpy's solution unpacking and the NumPy re-check of the certificate);
3. the constant-X bound, the check on the 4x finer grid (33 sweeps, re-linearised) and the
   simulated worst-trajectory lower bound, once each;
4. with ``--scs``, the same analysis with SCS (tens of seconds);
5. the rate-bounded (pdlf) synthesis on the same 9 sweeps and basis at 10 deg/s, ref [9]'s decay 0.5
   and gamma 3.5 (:func:`lpv.synthesis.pdlf_design.design_pdlf`), with its verification on the 0.25 deg grid
   (:func:`lpv.analysis.verify.verify_schedule`, actuators included): linearisation, cvxpy compilation,
   Clarabel, verification (goal: under 10 s together), then the analysis of its closed loop on the
   4x finer grid.

Run ``python benchmarks/bench_lpv_analysis.py [--repeats 3] [--scs] [--json FILE]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time

import numpy as np

from hmv.registry import make_controller
from lpv.gridded import constant_basis
from lpv.gridded_build import finer_grid, schedule_system
from lpv.synthesis.pdlf_design import PdlfSpec, design_pdlf
from lpv.analysis.rate_bounded import analyze_rate_bounded, check_on_grid
from lpv.analysis.verify import verify_schedule
from lpv.analysis.worst_trajectory import trajectory_lower_bound
from nonlinear.vehicle import VehicleModel

RATE_DEG_S = 10.0


def _summary(values):
    return {"best": min(values), "median": statistics.median(values)}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--scs", action="store_true", help="also time SCS on the same problem")
    parser.add_argument("--json", help="write the figures to this file")
    args = parser.parse_args(argv)
    nominal = VehicleModel()
    controller = make_controller("lpv_ref9", nominal)
    table, spec = controller.pack(), controller.spec
    grid = np.linspace(*spec.sweep_range_deg, 9)
    build = dict(weights=spec.weights, attitude_deg=spec.attitude_deg, rate_bound_deg_s=RATE_DEG_S, basis="1,s,s2")
    schedule_system(nominal, table, grid[:1], **build)          # warm-up: the compiled plant functions
    rows = {"linearise_s": [], "analysis_s": [], "build_s": [], "compile_s": [], "solve_s": [], "other_s": []}
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        system = schedule_system(nominal, table, grid, **build)
        t1 = time.perf_counter()
        result = analyze_rate_bounded(system)
        t2 = time.perf_counter()
        rows["linearise_s"].append(t1 - t0)
        rows["analysis_s"].append(t2 - t1)
        rows["build_s"].append(result.build_time_s)
        rows["compile_s"].append(result.compile_time_s)
        rows["solve_s"].append(result.solve_time_s)
        rows["other_s"].append(t2 - t1 - result.build_time_s - result.compile_time_s - result.solve_time_s)
    out = {"machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
           "case": f"lpv_ref9 design model, 9 sweeps, basis 1,s,s2, nu {RATE_DEG_S:g} deg/s",
           "gamma_certified": result.gamma_certified, "status": result.status,
           "timings": {k: _summary(v) for k, v in rows.items()}}
    t = time.perf_counter()
    constant = analyze_rate_bounded(system.with_basis(constant_basis(grid.size)))
    out["constant_X"] = {"gamma": constant.gamma_certified, "time_s": time.perf_counter() - t}
    t = time.perf_counter()
    fine = schedule_system(nominal, table, finer_grid(grid, 4), **build)
    check = check_on_grid(result, fine)
    out["fine_grid"] = {"points": int(fine.grid.size), "gamma_required": float(np.max(check.gamma_required)),
                        "holds": check.holds, "time_s": time.perf_counter() - t}
    bound = trajectory_lower_bound(system)
    out["trajectory_lower_bound"] = {"gamma": bound.gamma_lower, "trajectory": bound.trajectory,
                                     "time_s": bound.time_s}
    if args.scs:
        t = time.perf_counter()
        scs = analyze_rate_bounded(system, solver="SCS")
        out["scs"] = {"status": scs.status, "gamma": scs.gamma, "gamma_certified": scs.gamma_certified,
                      "compile_s": scs.compile_time_s, "solve_s": scs.solve_time_s, "time_s": time.perf_counter() - t}
    out["pdlf"] = _pdlf(nominal, args.repeats)
    print(json.dumps(out, indent=2, default=float))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump(out, handle, indent=2, default=float)
    return out


def _pdlf(nominal, repeats) -> dict:
    spec = PdlfSpec(rate_bound_deg_s=RATE_DEG_S)
    rows = {"design_s": [], "compile_s": [], "solve_s": [], "verification_s": [], "total_s": []}
    for _ in range(repeats):
        t0 = time.perf_counter()
        design = design_pdlf(nominal, spec)
        t1 = time.perf_counter()
        verification = verify_schedule(nominal, design.schedule_table(), spec.sweep_range_deg, weights=spec.weights,
                                       attitude_deg=spec.attitude_deg, decay=spec.options.decay,
                                       gamma=design.result.gamma, covered_deg=spec.grid_deg)
        t2 = time.perf_counter()
        rows["design_s"].append(t1 - t0)
        rows["compile_s"].append(design.result.compile_time_s)
        rows["solve_s"].append(design.result.solve_time_s)
        rows["verification_s"].append(t2 - t1)
        rows["total_s"].append(t2 - t0)
    t = time.perf_counter()
    analysis = analyze_rate_bounded(design.closed_loop(finer_grid(spec.grid_deg, 4), nominal))
    return {"certified": design.certified, "status": design.result.status, "gamma": design.result.gamma,
            "verification_agrees": verification.agrees, "stable_with_actuators": verification.stable_with_actuators,
            "max_hinf_fine": verification.max_hinf, "timings": {k: _summary(v) for k, v in rows.items()},
            "analysis_fine_grid": {"gamma": analysis.gamma_certified, "time_s": time.perf_counter() - t}}


if __name__ == "__main__":
    main()
