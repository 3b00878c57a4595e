"""Speed of the ref [9] LMI design: cvxpy compilation against solver time, Clarabel against SCS.

Measured in one process (after a warm-up that loads the compiled plant functions):

1. the default four-region design with its fine-grid verification, end to end
   (:func:`lpv.synthesis.regional.design_regional` + :func:`lpv.analysis.verify.verify_design`), best and median of
   ``--repeats``; the issue's goal is under 10 s;
2. per region, the same LMI problem (the design's grid, the printed parameters) built and solved
   with Clarabel and with SCS: Python expression building, cvxpy compilation
   (``problem.compilation_time``), the solver's own time (``solver_stats.solve_time``), status,
   objective, and whether the solution passes the numerical re-check that certifies a design
   (:mod:`lpv.synthesis.lmi`: LMI residuals and recomputed decay rate and H-infinity norm of ``K = Y X^-1``);
3. the strict (shared-certificate) design as one joint problem, with both solvers;
4. the design cache (:mod:`lpv.cache`): ``make_controller(name, VehicleModel())`` for ``lpv_ref9``
   and ``lqr`` with ``cache=False`` (design + verification, every time) against a cache hit in the
   same process, and a fresh Python process that imports the package and builds the controller
   from the cache (what a CLI call or a Monte Carlo worker pays).

Run ``python benchmarks/bench_lmi.py [--repeats 3] [--json FILE]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time

import numpy as np

from lpv.synthesis.lmi import synthesize
from lpv.synthesis.lmi_problem import LmiProblem, scale_plant
from lpv.synthesis.lmi_scaling import automatic_scaling
from lpv.synthesis.regional import RegionalSpec, _plant, design_regional
from lpv.analysis.verify import verify_design
from hmv.registry import make_controller
from nonlinear.vehicle import VehicleModel

_CHILD = """
import time
start = time.perf_counter()
from hmv.registry import make_controller
from nonlinear.vehicle import VehicleModel
imported = time.perf_counter()
c = make_controller({name!r}, VehicleModel())
print(imported - start, time.perf_counter() - imported, int(c.cache_info.hit))
"""


def _solver_run(groups, spec, solver, shared):
    spec = spec.replace(solver=solver)
    t0 = time.perf_counter()
    tx, tu = automatic_scaling([pl for g in groups for pl in g], spec).arrays()
    scaled = [[scale_plant(pl, tx, tu) for pl in g] for g in groups]
    families = ["decay", "bounded_real"] + (["pole_disk"] if spec.pole_disk is not None else [])
    prob = LmiProblem(scaled, spec, families, shared, tu)
    build = time.perf_counter() - t0
    t1 = time.perf_counter()
    status, solve_time, compile_time = prob.solve()
    wall = time.perf_counter() - t1
    objective = float(prob.problem.value) if prob.problem.value is not None else None
    # the certification verdict of the library on the same problem
    results = synthesize(groups, spec, shared_certificate=shared)
    return {"solver": solver, "status": status, "objective": objective, "build_s": build,
            "compile_s": compile_time, "solve_s": solve_time, "wall_s": wall,
            "iterations": getattr(prob.problem.solver_stats, "num_iters", None),
            "certified": all(r.certified for r in results),
            "gains": [None if r.K is None else r.K.tolist() for r in results]}


def _gain_gap(a, b):
    if a is None or b is None:
        return None
    a, b = np.asarray(a), np.asarray(b)
    return float(np.linalg.norm(a - b, 2) / np.linalg.norm(a, 2))


def _cache_runs(name, repeats):
    """Construction times of ``name``: fresh (cache=False), cache hits in-process, a fresh process."""
    vehicle = VehicleModel()
    fresh = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        c = make_controller(name, vehicle, cache=False)
        fresh.append({"total_s": time.perf_counter() - t0, "design_s": c.design.design_time_s,
                      "verify_s": c.verification.time_s})
    make_controller(name, vehicle)   # store (or find) the entry
    hits = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        c = make_controller(name, vehicle)
        hits.append(time.perf_counter() - t0)
        assert c.cache_info.hit
    out = subprocess.run([sys.executable, "-c", _CHILD.format(name=name)], capture_output=True, text=True,
                         check=True).stdout.split()
    return {"fresh": fresh, "hit_s": hits, "process_import_s": float(out[0]), "process_build_s": float(out[1]),
            "process_hit": bool(int(out[2])), "entry_bytes": os.path.getsize(c.cache_info.path)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3, help="end-to-end repeats (default 3)")
    parser.add_argument("--json", help="write the numbers to this JSON file")
    args = parser.parse_args(argv)
    vehicle = VehicleModel()
    spec = RegionalSpec()

    start = time.perf_counter()
    design = design_regional(vehicle, spec)
    verify_design(vehicle, design)
    cold = time.perf_counter() - start
    runs = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        design = design_regional(vehicle, spec)
        ver = verify_design(vehicle, design)
        runs.append({"total_s": time.perf_counter() - t0, "design_s": design.design_time_s,
                     "verify_s": ver.time_s,
                     "compile_s": sum(r.synthesis.compile_time_s for r in design.regions),
                     "solve_s": sum(r.synthesis.solve_time_s for r in design.regions)})
    totals = [r["total_s"] for r in runs]
    print(f"default ref [9] design + verification ({len(design.regions)} regions, {ver.sigma_deg.size} "
          f"verification sweeps): cold {cold:.2f} s, warm best {min(totals):.2f} s, median "
          f"{statistics.median(totals):.2f} s (goal < 10 s); certified {design.certified}, verification "
          f"agrees {ver.agrees}")
    best = runs[int(np.argmin(totals))]
    print(f"  of the best run: linearisation + synthesis {best['design_s']:.2f} s (cvxpy compile "
          f"{best['compile_s']:.2f} s, Clarabel {best['solve_s']:.2f} s), verification {best['verify_s']:.2f} s")

    groups = [[_plant(dp) for dp in r.points] for r in design.regions]
    per_region = []
    print("per region, same LMIs (build = Python expressions, compile = cvxpy, solve = solver):")
    for j, group in enumerate(groups):
        row = {"region": j + 1, "points": len(group)}
        for solver in ("CLARABEL", "SCS"):
            row[solver] = _solver_run([group], spec.lmi, solver, False)
        row["gain_gap_scs_vs_clarabel"] = _gain_gap(row["CLARABEL"]["gains"][0], row["SCS"]["gains"][0])
        per_region.append(row)
        for solver in ("CLARABEL", "SCS"):
            r = row[solver]
            print(f"  region {j + 1} ({len(group)} points) {solver:8s}: {r['status']:18s} build {r['build_s']:.3f} s "
                  f"compile {r['compile_s']:.3f} s solve {r['solve_s']:.3f} s ({r['iterations']} it) "
                  f"rho {r['objective'] if r['objective'] is None else format(r['objective'], '.4e')} "
                  f"certified {r['certified']}")
        gap = row["gain_gap_scs_vs_clarabel"]
        print(f"    |K_scs - K_clarabel| / |K_clarabel| = {'n/a' if gap is None else format(gap, '.2e')}")
    strict = {}
    strict_spec = spec.replace(strict=True)
    for solver in ("CLARABEL", "SCS"):
        strict[solver] = _solver_run(groups, strict_spec.lmi, solver, True)
        r = strict[solver]
        print(f"strict (one X, {sum(len(g) for g in groups)} points) {solver:8s}: {r['status']:18s} "
              f"build {r['build_s']:.3f} s compile {r['compile_s']:.3f} s solve {r['solve_s']:.3f} s "
              f"({r['iterations']} it) certified {r['certified']}")
    cache = {}
    print("design cache (make_controller(name, VehicleModel())):")
    for name in ("lpv_ref9", "lqr"):
        r = cache[name] = _cache_runs(name, args.repeats)
        best = min(r["fresh"], key=lambda x: x["total_s"])
        print(f"  {name:8s}: cache=False best {best['total_s']:.3f} s (design {best['design_s']:.3f} s, verification "
              f"{best['verify_s']:.3f} s), median {statistics.median(x['total_s'] for x in r['fresh']):.3f} s; "
              f"cache hit best {min(r['hit_s']) * 1e3:.1f} ms, median {statistics.median(r['hit_s']) * 1e3:.1f} ms; "
              f"fresh process: import {r['process_import_s']:.2f} s + build {r['process_build_s'] * 1e3:.0f} ms "
              f"(hit {r['process_hit']}); entry {r['entry_bytes'] / 1024:.0f} KiB")
    if args.json:
        import clarabel
        import cvxpy
        import scs
        out = {"machine": platform.platform(), "python": platform.python_version(), "cvxpy": cvxpy.__version__,
               "clarabel": clarabel.__version__, "scs": scs.__version__, "cold_s": cold, "runs": runs,
               "per_region": per_region, "strict": strict, "cache": cache}
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1, default=float)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
