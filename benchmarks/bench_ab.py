"""Paired A/B timing of two source trees of the workbench on one shared machine.

Usage::

    git archive <commit> | tar -x -C /tmp/base          # the "before" tree
    python benchmarks/bench_ab.py --base /tmp/base [--rounds 7] [--repeats 3] [--tasks pd,ptadp,scalar]

Two worker processes are started, one on each tree (``PYTHONPATH`` set to the tree, so each
imports its own ``nonlinear`` and compiles into its own cache), and warmed up. Then, round by
round, the same task is timed in one worker and then in the other (the order alternating
between rounds), each time as the best CPU time (``time.process_time``) of ``--repeats`` calls.
A round's ratio new / base compares two measurements taken seconds apart, so a change of the
machine's load between rounds moves both; the median and the range of the ratios are printed,
with the load average before and after.

Tasks: ``pd`` and ``ptadp`` (the paper run with streamed metrics, no log), ``lpv_ref9``, ``lqr``,
``lpv_of``, ``pdlf`` and ``esoft`` (the same run of the scheduled linear controllers and of
ref [13]'s, and their ``<name>_output`` and ``<name>_derivative`` per call; built only when asked
for, the linear designs read from the design cache or solved at start-up), ``scalar`` (the fully
compiled scalar loop of ``bench_simulator.py``, the same code in both trees: its ratio shows
the noise of the pairing), ``ptadp_scalar`` (the scalar PT-ADP loop of ``scalar_ptadp.py``, in
a tree that has it), and per call, in ns: ``pd_output``, ``allocate``, ``ptadp_output``,
``ptadp_derivative``, ``measure``, ``plant_rhs`` (the parts of ``bench_step_parts.py``);
``lqr_sensed`` and ``lqr_perturbed``: ``lqr``'s run on the realistic flight computer (delayed,
sampled, noisy sensors) and with a fractional command delay and a gain in its command path, as
the margin studies perturb it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


# --- worker (runs inside one tree) ---------------------------------------------------------------
def _worker() -> int:
    import numpy as np

    from analysis.metrics import stream_spec
    from benchmarks.bench_simulator import scalar_loop
    from benchmarks.bench_step_parts import _allocate_calls, _controller_calls, _measure_calls, _rhs_calls
    from hmv.registry import make_controller
    from nonlinear import layout as L
    from nonlinear.reference import measure
    from nonlinear.scenario import build_scenario
    from nonlinear.simulator import simulate

    scenario = build_scenario("paper")
    spec = stream_spec()
    n = scenario.n_steps
    pn, r = scenario.vehicle.pack(), scenario.reference.pack()
    tasks = {}
    asked = os.environ.get("HMV_AB_TASKS", "").split(",")
    extra = [c for c in ("lpv_ref9", "lqr", "lpv_of", "esoft", "pdlf")
             if any(t == c or t.startswith(c + "_") for t in asked)]
    for name in ("pd", "ptadp", *extra):
        controller = make_controller(name, scenario.vehicle)
        tasks[name] = (lambda c=controller: simulate(scenario, c, log_every=None, stream=spec), 1)
        run = simulate(scenario, controller)
        xs = np.ascontiguousarray(run.vector(*L.STATE_NAMES)[::10])
        ys = np.empty((xs.shape[0], L.NY))
        for i, x in enumerate(xs):
            measure(run.t[10 * i], x, r, ys[i])
        xcs = (np.ascontiguousarray(run.vector(*(f"xc.{s}" for s in controller.state_names))[::10])
               if controller.state_names else np.zeros((xs.shape[0], 0)))
        us = np.ascontiguousarray(run.vector("u_x", "u_y", "u_z")[::10])
        pc = controller.pack()  # a record, or a flat array
        pc = pc if hasattr(pc, "_fields") else np.asarray(pc, dtype=float)
        output_calls, derivative_calls = _controller_calls(controller)
        calls = 100_000
        sig = np.zeros(controller.n_signals)
        tasks[f"{name}_output"] = (lambda f=output_calls, a=(ys, xcs, pc, pn, sig): f(*a, calls), calls)
        tasks[f"{name}_derivative"] = (lambda f=derivative_calls, a=(ys, xcs, us, pc, pn): f(*a, calls), calls)
        if name == "pd":
            tasks["allocate"] = (lambda a=(ys, us, pn): _allocate_calls(*a, calls), calls)
            d2cs = np.ascontiguousarray(run.vector("delta2c_a", "delta2c_e", "delta2c_r")[::10])
            p = scenario.plant.pack()
            tasks["measure"] = (lambda a=(xs, r): _measure_calls(*a, calls), calls)
            tasks["plant_rhs"] = (lambda a=(xs, d2cs, ys, p): _rhs_calls(*a, calls), calls)
    pd = make_controller("pd", scenario.vehicle)
    x0, p = scenario.initial_state(), scenario.plant.pack()
    log_x, log_u = np.empty((n + 1, L.NX)), np.empty((n + 1, 3))
    tasks["scalar"] = (lambda: scalar_loop(x0, p, pn, r, pd.k_p, pd.k_d, scenario.dt_s, n, log_x, log_u), 1)
    try:
        from benchmarks.scalar_ptadp import loop_arguments, ptadp_scalar_loop
    except ImportError:   # a tree from before the scalar PT-ADP loop
        pass
    else:
        args = loop_arguments(scenario, make_controller("ptadp", scenario.vehicle))
        tasks["ptadp_scalar"] = (lambda: ptadp_scalar_loop(*args), 1)
    if any(t in ("lqr_sensed", "lqr_perturbed") for t in asked):
        # the flight computer's ring buffers: the realistic computer's delayed, sampled sensors,
        # and a command path with a fractional delay and a gain (the runs of the margin studies)
        lqr = make_controller("lqr", scenario.vehicle)
        sensed = build_scenario("paper_realistic")
        perturbed = scenario.replace(
            flight_computer=scenario.flight_computer.model_copy(
                update={"command_delay_s": (0.0013, 0.0013, 0.0013), "command_gain": (1.2, 1.0, 1.0)}
            )
        )
        tasks["lqr_sensed"] = (lambda: simulate(sensed, lqr, log_every=None, stream=spec), 1)
        tasks["lqr_perturbed"] = (lambda: simulate(perturbed, lqr, log_every=None, stream=spec), 1)
    for fn, _ in tasks.values():   # load or compile everything before the first timing
        fn()
    # a task timed once per call is a whole run (printed in ms), else a kernel per call (ns)
    runs = sorted(name for name, (_, per) in tasks.items() if per == 1)
    print(json.dumps({"ready": sorted(tasks), "runs": runs}), flush=True)
    for line in sys.stdin:
        request = json.loads(line)
        fn, per = tasks[request["task"]]
        best = math.inf
        for _ in range(request["repeats"]):
            start = time.process_time()
            fn()
            best = min(best, time.process_time() - start)
        print(json.dumps({"seconds": best / per}), flush=True)
    return 0


# --- driver ---------------------------------------------------------------------------------
class Worker:
    """One worker process on one source tree."""

    def __init__(self, tree: Path, tasks: str = ""):
        env = dict(os.environ, PYTHONPATH=str(tree), MPLBACKEND="Agg", HMV_AB_TASKS=tasks)
        self.proc = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--worker"],
                                     cwd=tree, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        ready = json.loads(self.proc.stdout.readline())
        self.tasks, self.runs = ready["ready"], set(ready["runs"])

    def time(self, task: str, repeats: int) -> float:
        self.proc.stdin.write(json.dumps({"task": task, "repeats": repeats}) + "\n")
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())["seconds"]

    def close(self):
        self.proc.stdin.close()
        self.proc.wait()


def load_average() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def main(argv=None) -> int:
    if (sys.argv[1:] if argv is None else argv) == ["--worker"]:
        return _worker()
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--base", type=Path, required=True, help="the 'before' source tree")
    parser.add_argument("--new", type=Path, default=ROOT, help="the 'after' source tree (default: this one)")
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--repeats", type=int, default=3, help="timed calls per measurement (best kept)")
    parser.add_argument("--tasks", default="pd,ptadp,scalar,pd_output,allocate,ptadp_output,ptadp_derivative,"
                                           "measure,plant_rhs")
    args = parser.parse_args(argv)
    if not (args.base / "nonlinear").is_dir():
        print(f"--base: must be a source tree of the workbench (no nonlinear/ in {args.base})", file=sys.stderr)
        return 2
    print(f"load average before: {load_average()}", flush=True)
    base, new = Worker(args.base.resolve(), args.tasks), Worker(args.new.resolve(), args.tasks)
    try:
        results = {}
        for task in args.tasks.split(","):
            pairs = []
            for round_ in range(args.rounds):
                order = (base, new) if round_ % 2 == 0 else (new, base)
                times = {id(w): w.time(task, args.repeats) for w in order}
                pairs.append((times[id(base)], times[id(new)]))
            ratios = [n / b for b, n in pairs]
            results[task] = pairs
            unit, scale = ("ms", 1e3) if task in new.runs else ("ns", 1e9)
            print(f"{task:18s} base {min(b for b, _ in pairs) * scale:8.1f} {unit}, new "
                  f"{min(n for _, n in pairs) * scale:8.1f} {unit} (best); new / base median "
                  f"{statistics.median(ratios):.3f} (range {min(ratios):.3f}-{max(ratios):.3f}, {len(ratios)} pairs)",
                  flush=True)
        if "pd" in results and "scalar" in results:
            for label, side in (("base", 0), ("new", 1)):
                ratio = [pd[side] / sc[side] for pd, sc in zip(results["pd"], results["scalar"])]
                print(f"{label}: PD streamed / scalar loop median {statistics.median(ratio):.2f}x "
                      f"(range {min(ratio):.2f}-{max(ratio):.2f})")
        if "ptadp" in results and "ptadp_scalar" in results:
            for label, side in (("base", 0), ("new", 1)):
                ratio = [run[side] / sc[side]
                         for run, sc in zip(results["ptadp"], results["ptadp_scalar"])]
                print(f"{label}: PT-ADP streamed / scalar PT-ADP loop median "
                      f"{statistics.median(ratio):.2f}x "
                      f"(range {min(ratio):.2f}-{max(ratio):.2f})")
    finally:
        base.close()
        new.close()
    print(f"load average after: {load_average()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
