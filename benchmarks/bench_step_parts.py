"""Where the time of one RK4 step goes: the parts of the PT-ADP and PD steps, timed alone.

Usage::

    python benchmarks/bench_step_parts.py [--calls 200000] [--repeats 5]

Each part is called ``--calls`` times inside one compiled loop, on the measurements and states
of a logged paper run (2001 samples cycled, so the compiler cannot hoist the work out of the
loop), and timed in CPU time (``time.process_time``, best of ``--repeats``). Printed per call in
ns, and per step as each part's count per step times its cost, against the measured step of
``simulate(..., log_every=None)``. Parts: the plant's right-hand side (aerodynamics, gravity,
the 3x3 solve, actuators), the reference and measurement, the allocation, PT-ADP's sliding
surface (kinematics, nominal model, the surface's transcendental functions), its actor-critic
(basis, weight laws) on top of it, and each controller's ``output`` and ``derivative``.
"""

from __future__ import annotations

import argparse
import math
import time

import numba
import numpy as np

from hmv.registry import make_controller
from nonlinear import layout as L
from nonlinear._jit import jit
from nonlinear.controllers.ptadp import _adp, _read, _sliding_mode
from nonlinear.plant import allocate, plant_rhs
from nonlinear.reference import measure
from nonlinear.scenario import build_scenario
from nonlinear.simulator import simulate
from nonlinear.stream import Stream, StreamSpec, stream_sample


@jit
def _rhs_calls(xs, d2cs, ys, p, n):
    total = 0.0
    for j in range(n):
        i = j % xs.shape[0]
        total += plant_rhs(0.001 * i, xs[i], d2cs[i], ys[i, L.Y_D1C], p)[3]
    return total


@jit
def _measure_calls(xs, r, n):
    y = np.empty(L.NY)
    total = 0.0
    for j in range(n):
        i = j % xs.shape[0]
        measure(0.001 * i, xs[i], r, y)
        total += y[L.Y_OMC]
    return total


@jit
def _allocate_calls(ys, us, pn, n):
    total = 0.0
    for j in range(n):
        i = j % ys.shape[0]
        total += allocate(ys[i], us[i], pn)[0]
    return total


@jit
def _sliding_calls(ys, xcs, pc, pn, n):
    total = 0.0
    for j in range(n):
        i = j % ys.shape[0]
        measurement, states = _read(ys[i], xcs[i], pn)
        total += _sliding_mode(measurement, states, pc).U_s[0]
    return total


@jit
def _sliding_adp_calls(ys, xcs, pc, pn, n):
    total = 0.0
    for j in range(n):
        i = j % ys.shape[0]
        measurement, states = _read(ys[i], xcs[i], pn)
        evaluation = _adp(_sliding_mode(measurement, states, pc), states, pc)
        total += evaluation[1] + evaluation[2][3]
    return total


@jit
def _stream_calls(xs, ys, us, outputs, sig, xcs, thresholds, acc, total, ring, sig_peak,
                  norm_group, norm_max, norm_final, n):
    for j in range(n):
        i = j % xs.shape[0]
        stream_sample(j, 0.001 * j, xs[i], ys[i], us[i], outputs[i], sig, xcs[i], thresholds,
                      acc, total, ring, sig_peak, norm_group, norm_max, norm_final)
    return acc[0, 0] + total[0]


def _controller_calls(controller):
    output, derivative = type(controller).output, type(controller).derivative

    @numba.njit   # a closure over this controller's functions: compiled, not cached
    def output_calls(ys, xcs, pc, pn, sig, n):
        total = 0.0
        for j in range(n):
            i = j % ys.shape[0]
            total += output(0.001 * i, ys[i], xcs[i], pc, pn, sig)[0]
        return total

    @numba.njit
    def derivative_calls(ys, xcs, us, pc, pn, n):
        total = 0.0
        for j in range(n):
            i = j % ys.shape[0]
            total += derivative(0.001 * i, ys[i], xcs[i], us[i], pc, pn)[0]
        return total
    return output_calls, derivative_calls


def cpu_per_call(fn, args, calls, repeats) -> float:
    """Best CPU time of one call [ns]."""
    fn(*args, 10)
    best = math.inf
    for _ in range(repeats):
        start = time.process_time()
        fn(*args, calls)
        best = min(best, time.process_time() - start)
    return best / calls * 1e9


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--calls", type=int, default=200_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    scenario = build_scenario("paper")
    p, pn, r = scenario.plant.pack(), scenario.vehicle.pack(), scenario.reference.pack()
    c, n = args.calls, args.repeats
    steps = {}
    parts = {}
    for name in ("pd", "ptadp"):
        controller = make_controller(name, scenario.vehicle)
        run = simulate(scenario, controller)
        simulate(scenario, controller, log_every=None)
        best = math.inf
        for _ in range(n):
            start = time.process_time()
            simulate(scenario, controller, log_every=None)
            best = min(best, time.process_time() - start)
        steps[name] = best / scenario.n_steps * 1e9
        xs = np.ascontiguousarray(run.vector(*L.STATE_NAMES)[::10])
        ys = np.empty((xs.shape[0], L.NY))
        for i, x in enumerate(xs):
            measure(run.t[10 * i], x, r, ys[i])
        xcs = (np.ascontiguousarray(run.vector(*(f"xc.{s}" for s in controller.state_names))[::10])
               if controller.state_names else np.zeros((xs.shape[0], 0)))
        us = np.ascontiguousarray(run.vector("u_x", "u_y", "u_z")[::10])
        d2cs = np.ascontiguousarray(run.vector("delta2c_a", "delta2c_e", "delta2c_r")[::10]) \
            if "delta2c_a" in run else np.zeros_like(us)
        pc = controller.pack()  # a record, or a flat array
        pc = pc if hasattr(pc, "_fields") else np.asarray(pc, dtype=float)
        # the streamed metrics of one step, on the run's states, commands as produced moments
        stream = Stream(StreamSpec(), scenario.dt_s, scenario.n_steps, controller.state_names,
                        controller.n_signals)
        outputs = np.hstack([us, np.zeros_like(us)])
        parts[name, "stream"] = cpu_per_call(
            _stream_calls, (xs, ys, us, outputs, np.zeros(controller.n_signals), xcs,
                            stream.thresholds, *stream.arrays), c, n)
        output_calls, derivative_calls = _controller_calls(controller)
        parts[name, "output"] = cpu_per_call(output_calls, (ys, xcs, pc, pn, np.zeros(controller.n_signals)), c, n)
        parts[name, "derivative"] = cpu_per_call(derivative_calls, (ys, xcs, us, pc, pn), c, n)
        if name == "ptadp":
            parts["plant_rhs"] = cpu_per_call(_rhs_calls, (xs, d2cs, ys, p), c, n)
            parts["measure"] = cpu_per_call(_measure_calls, (xs, r), c, n)
            parts["allocate"] = cpu_per_call(_allocate_calls, (ys, us, pn), c, n)
            parts["sliding surface"] = cpu_per_call(_sliding_calls, (ys, xcs, pc, pn), c, n)
            parts["surface + actor-critic"] = cpu_per_call(_sliding_adp_calls, (ys, xcs, pc, pn), c, n)
    print("CPU time per call [ns], best of", n)
    for key, ns in parts.items():
        print(f"  {' '.join(key) if isinstance(key, tuple) else key:28s} {ns:8.1f}")
    common = 4 * parts["plant_rhs"] + 4 * parts["measure"] + parts["allocate"]
    for name, evaluations in (("pd", (1, 4)), ("ptadp", (1, 3))):
        # per step: the sample's output (with the stage-1 derivative for ptadp), three more stages' derivatives
        outputs, derivatives = evaluations
        ctrl = outputs * parts[name, "output"] + derivatives * parts[name, "derivative"]
        streamed = parts[name, "stream"]
        print(f"{name:5s} step {steps[name]:7.1f} ns: plant + measure + allocate {common:6.1f}, controller "
              f"{ctrl:6.1f}, stream {streamed:6.1f}, rest (loop, checks) "
              f"{steps[name] - common - ctrl - streamed:6.1f}")
    adp = parts["surface + actor-critic"] - parts["sliding surface"]
    print(f"ptadp evaluation: surface {parts['sliding surface']:.1f} ns + actor-critic {adp:.1f} ns; "
          f"PT-ADP step / PD step {steps['ptadp'] / steps['pd']:.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
