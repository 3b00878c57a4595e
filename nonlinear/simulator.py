"""Fixed-step RK4 simulation of plant plus controller (compiled).

One loop is written once (:func:`_loop`); :func:`compiled_loop` instantiates it
for a controller class with that class's compiled ``output`` and
``derivative`` bound as globals, so numba inlines them and caches each
instance on disk (a loop that takes the functions as arguments cannot be
cached).

Each step: measure ``y(t_k)``; the controller computes the moment command
``u`` once and it is held over the step (zero-order hold, as on a flight
computer) - or, with ``hold=False``, re-evaluated at every RK stage (a purely
continuous closed loop, for convergence checks); ``u`` is allocated to surface
commands by the nominal model's ``g^-1``; plant and controller states advance
together by one RK4 step. Every step is checked: non-finite values or
``|phi|`` beyond the gimbal-lock guard stop the run with a
:class:`~workbench.errors.DivergenceError`.
"""

from __future__ import annotations

import math
import time
import types

import numpy as np

from nonlinear import layout as L
from nonlinear._jit import jit
from nonlinear.controllers.base import Controller
from nonlinear.plant import allocate, plant_aux, plant_rhs
from nonlinear.reference import measure
from nonlinear.result import SimResult
from nonlinear.scenario import Scenario
from nonlinear.vehicle import VehicleModel
from workbench.errors import ConfigError, DivergenceError

OK, NONFINITE_STATE, GIMBAL_LOCK, NONFINITE_COMMAND = 0, 1, 2, 3


@jit
def _axpy(x, h, k, out):
    """out = x + h k (in place)."""
    for i in range(x.size):
        out[i] = x[i] + h * k[i]


@jit
def _rk4_combine(x, dt, k1, k2, k3, k4, out):
    """out = x + dt/6 (k1 + 2 k2 + 2 k3 + k4) (in place)."""
    for i in range(x.size):
        out[i] = x[i] + (dt / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


def _loop(x0, xc0, p, pn, pc, r, dt, n_steps, log_every, hold, n_sig,
          log_x, log_xc, log_u, log_sig, log_aux, log_y):
    x = x0.copy()
    xc = xc0.copy()
    nx, nxc = x.size, xc.size
    y = np.empty(L.NY)
    ys = np.empty(L.NY)
    sig = np.zeros(n_sig)
    scratch = np.zeros(n_sig)
    xs, x_new = np.empty(nx), np.empty(nx)
    xcs, xc_new = np.empty(nxc), np.empty(nxc)
    h2 = 0.5 * dt
    n_log = 0
    for k in range(n_steps + 1):
        t = k * dt
        measure(t, x, r, y)
        u = ctrl_output(t, y, xc, pc, pn, sig)
        for i in range(3):
            if not math.isfinite(u[i]):
                return NONFINITE_COMMAND, k, i, n_log, x, xc
        d2c = allocate(y, u, pn)
        if k % log_every == 0:
            log_x[n_log] = x
            log_xc[n_log] = xc
            log_u[n_log] = u
            log_sig[n_log] = sig
            plant_aux(t, x, d2c, p, log_aux[n_log])
            log_y[n_log] = y
            n_log += 1
        if k == n_steps:
            break
        # RK4 stage 1
        k1x = plant_rhs(t, x, d2c, y[L.Y_D1C], p)
        k1c = ctrl_derivative(t, y, xc, u, pc, pn)
        # stage 2
        _axpy(x, h2, k1x, xs)
        _axpy(xc, h2, k1c, xcs)
        measure(t + h2, xs, r, ys)
        us, d2cs = u, d2c
        if not hold:
            us = ctrl_output(t + h2, ys, xcs, pc, pn, scratch)
            d2cs = allocate(ys, us, pn)
        k2x = plant_rhs(t + h2, xs, d2cs, ys[L.Y_D1C], p)
        k2c = ctrl_derivative(t + h2, ys, xcs, us, pc, pn)
        # stage 3
        _axpy(x, h2, k2x, xs)
        _axpy(xc, h2, k2c, xcs)
        measure(t + h2, xs, r, ys)
        if not hold:
            us = ctrl_output(t + h2, ys, xcs, pc, pn, scratch)
            d2cs = allocate(ys, us, pn)
        k3x = plant_rhs(t + h2, xs, d2cs, ys[L.Y_D1C], p)
        k3c = ctrl_derivative(t + h2, ys, xcs, us, pc, pn)
        # stage 4
        _axpy(x, dt, k3x, xs)
        _axpy(xc, dt, k3c, xcs)
        measure(t + dt, xs, r, ys)
        if not hold:
            us = ctrl_output(t + dt, ys, xcs, pc, pn, scratch)
            d2cs = allocate(ys, us, pn)
        k4x = plant_rhs(t + dt, xs, d2cs, ys[L.Y_D1C], p)
        k4c = ctrl_derivative(t + dt, ys, xcs, us, pc, pn)
        _rk4_combine(x, dt, k1x, k2x, k3x, k4x, x_new)
        _rk4_combine(xc, dt, k1c, k2c, k3c, k4c, xc_new)
        for i in range(nx):
            if not math.isfinite(x_new[i]):
                return NONFINITE_STATE, k + 1, i, n_log, x, xc
        for i in range(nxc):
            if not math.isfinite(xc_new[i]):
                return NONFINITE_STATE, k + 1, nx + i, n_log, x, xc
        if abs(x_new[L.OM + 1]) > p[L.P_PHI_MAX]:
            return GIMBAL_LOCK, k + 1, L.OM + 1, n_log, x, xc
        x, x_new = x_new, x
        xc, xc_new = xc_new, xc
    return OK, n_steps, -1, n_log, x, xc


_LOOPS: dict[type, object] = {}


def compiled_loop(controller_class):
    """The compiled simulation loop specialised for ``controller_class`` (cached)."""
    loop = _LOOPS.get(controller_class)
    if loop is None:
        name = f"_loop_{controller_class.__module__.replace('.', '_')}_{controller_class.__name__}"
        env = dict(_loop.__globals__)
        env["ctrl_output"] = controller_class.output
        env["ctrl_derivative"] = controller_class.derivative
        fn = types.FunctionType(_loop.__code__, env, name)
        fn.__qualname__ = name
        fn.__module__ = __name__
        loop = _LOOPS[controller_class] = jit(fn)
    return loop


def simulate(scenario, controller, *, log_every: int = 1, hold: bool = True) -> SimResult:
    """Simulate one scenario with one controller.

    Parameters
    ----------
    scenario : nonlinear.scenario.Scenario
        Plant, nominal model, commands, initial state, duration and step.
    controller : nonlinear.controllers.base.Controller
        Built on ``scenario.vehicle`` (its nominal model).
    log_every : int, optional
        Log every n-th step (1: every step).
    hold : bool, optional
        Zero-order hold of the moment command over each step (default); False
        re-evaluates the controller at every RK stage.

    Returns
    -------
    SimResult

    Raises
    ------
    ConfigError
        For arguments of the wrong kind (not a Scenario, not a Controller, ...).
    DivergenceError
        On non-finite states or commands, or when |phi| exceeds the guard.
    """
    _check_arguments(scenario, controller, log_every, hold)
    n_steps = scenario.n_steps
    n_log = n_steps // log_every + 1
    x0 = scenario.initial_state()
    p = scenario.plant.pack()
    pn = controller.nominal.pack()
    pc = np.asarray(controller.pack(), dtype=float)
    r = scenario.reference.pack()
    y0 = np.empty(L.NY)
    measure(0.0, x0, r, y0)
    xc0 = np.asarray(controller.initial_state_at(y0), dtype=float)
    nxc, nsig = xc0.size, controller.n_signals
    logs = (np.empty((n_log, L.NX)), np.empty((n_log, nxc)), np.empty((n_log, 3)),
            np.empty((n_log, nsig)), np.empty((n_log, L.NAUX)), np.empty((n_log, L.NY)))
    loop = compiled_loop(type(controller))
    start = time.perf_counter()
    status, k, index, count, x_last, xc_last = loop(
        x0, xc0, p, pn, pc, r, float(scenario.dt_s), n_steps, int(log_every), bool(hold), nsig, *logs)
    wall = time.perf_counter() - start
    if status != OK:
        _raise_divergence(status, k * scenario.dt_s, index, x_last, xc_last, controller)
    meta = {"scenario": scenario.model_dump(mode="json"), "controller": controller.name,
            "controller_options": controller.options(), "dt_s": scenario.dt_s,
            "hold": bool(hold), "log_every": int(log_every), "wall_time_s": wall}
    return _build_result(scenario, controller, logs, count, log_every, meta)


def _check_arguments(scenario, controller, log_every, hold) -> None:
    """ConfigErrors for arguments of the wrong kind (before anything is compiled or run)."""
    if not isinstance(scenario, Scenario):
        raise ConfigError("scenario", "must be a nonlinear.scenario.Scenario (see workbench.config.build_scenario)",
                          type(scenario).__name__)
    if not isinstance(controller, Controller):
        raise ConfigError("controller", "must be a Controller (see nonlinear.controllers.make_controller)",
                          type(controller).__name__)
    if not isinstance(controller.nominal, VehicleModel):
        raise ConfigError(f"{controller.name}.nominal", "must be a nonlinear.vehicle.VehicleModel",
                          type(controller.nominal).__name__)
    if isinstance(log_every, bool) or not isinstance(log_every, (int, np.integer)) or log_every < 1:
        raise ConfigError("log_every", "must be an integer >= 1", log_every)
    if not isinstance(hold, (bool, np.bool_)):
        raise ConfigError("hold", "must be True (zero-order hold) or False", hold)


def _raise_divergence(status, t, index, x, xc, controller):
    names = L.STATE_NAMES + tuple(f"xc.{n}" for n in controller.state_names)
    if status == NONFINITE_COMMAND:
        signal, reason = ("u_x", "u_y", "u_z")[index], "is not finite (controller output)"
    elif status == GIMBAL_LOCK:
        signal, reason = "phi", "exceeds the gimbal-lock guard (vehicle.pitch_limit_deg)"
    else:
        signal, reason = names[index], "became non-finite"
    last = {n: float(v) for n, v in zip(L.STATE_NAMES, x)}
    raise DivergenceError(t, signal, reason, last)


def _build_result(scenario, controller, logs, count, log_every, meta) -> SimResult:
    log_x, log_xc, log_u, log_sig, log_aux, log_y = (a[:count] for a in logs)
    t = np.arange(count) * scenario.dt_s * log_every
    signals, units = {}, {}

    def add(name, values, unit):
        signals[name] = values
        units[name] = unit

    for i, (n, unit) in enumerate(zip(L.STATE_NAMES, L.STATE_UNITS)):
        add(n, log_x[:, i], unit)
    for i, n in enumerate(("gamma", "phi", "psi")):
        add(f"{n}_c", log_y[:, L.Y_OMC + i], "rad")
        add(f"{n}_c_dot", log_y[:, L.Y_DOMC + i], "rad/s")
        add(f"e_{n}", log_x[:, L.OM + i] - log_y[:, L.Y_OMC + i], "rad")
    add("delta1_c", log_y[:, L.Y_D1C], "rad")
    for i, axis in enumerate("xyz"):
        add(f"u_{axis}", log_u[:, i], "N m")
    for i, (n, unit) in enumerate(zip(L.AUX_NAMES, L.AUX_UNITS)):
        add(n, log_aux[:, i], unit)
    for i, (n, unit) in enumerate(zip(controller.state_names, controller.state_units)):
        add(f"xc.{n}", log_xc[:, i], unit)
    for i, (n, unit) in enumerate(zip(controller.signal_names, controller.signal_units)):
        add(f"sig.{n}", log_sig[:, i], unit)
    return SimResult(t, signals, units, meta)
