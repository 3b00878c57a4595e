"""Fixed-step RK4 simulation of plant plus controller (compiled).

One loop is written once (:func:`_loop`); :func:`compiled_loop` instantiates it
for a controller class with that class's compiled ``output`` and
``derivative`` bound as globals, so numba inlines them and caches each
instance on disk (a loop that takes the functions as arguments cannot be
cached). Classes that fly the same compiled law (:func:`loop_key`: ``lpv_ref9``,
``lqr`` and ``pdlf``; ``lpv_of`` and the LTI adapters) share one instance, so it is
compiled once for all of them.

Each step: measure ``y(t_k)``. At a sample of the flight computer
(:class:`~nonlinear.scenario.FlightComputer`: every step by default, else every
``T_s / dt`` steps) the controller reads its sensors (delayed, noisy,
quantised; ideal by default) and computes the moment command ``u`` once, which
is held to the next sample (zero-order hold) - or, with ``hold=False`` and the
default flight computer, re-evaluated at every RK stage (a purely continuous
closed loop, for convergence checks); ``u`` is allocated to surface commands by
the nominal model's ``g^-1``. The plant advances by one RK4 step, the
controller states with it (``continuous``) or once per sample (``discrete``).
Every step is checked: non-finite values or ``|phi|`` beyond the gimbal-lock
guard stop the run with a :class:`~safeio.errors.DivergenceError`; the
scenario's physical-limit guards (:class:`~nonlinear.scenario.Guards`: angle
of attack outside the aerodynamic fits, body rates, attitude) are checked on
the state at every step and warn (:class:`~safeio.errors.GuardWarning`,
recorded in ``result.meta["guards"]``) or stop as configured.
"""

from __future__ import annotations

import hashlib
import inspect
import math
import sys
import time
import types
import warnings

import numba
import numpy as np

from nonlinear import layout as L
from nonlinear._jit import jit
from nonlinear._offsets import (
    FC_ATT_QUANTUM,
    FC_CMD_DELAY_STEPS,
    FC_CMD_REFERENCE,
    FC_DELAY_STEPS,
    FC_DISCRETE,
    FC_GAIN,
    FC_PERTURBED,
    FC_RATE_QUANTUM,
    FC_SAMPLE_STEPS,
    FC_SENSED,
    G_ALPHA,
    G_ATTITUDE,
    G_RATES,
    GL_FIRST_VALUE,
    NGL,
)
from nonlinear.compiled_params import compiled_form
from nonlinear.controllers.base import Controller
from nonlinear.guards import (
    GUARD_NAMES,
    GUARD_UNITS,
    guard_limit,
    guard_message,
    guard_report,
)
from nonlinear.plant import _aero_angles, allocate, plant_aux, plant_rhs_terms, store_state
from nonlinear.reference import measure
from nonlinear.result import SimResult
from nonlinear.scenario import FlightComputer, Scenario
from nonlinear.stream import Stream, StreamSpec, check_guards, metric_output_terms, stream_sample
from nonlinear.vehicle import VehicleModel
from safeio.errors import ConfigError, DivergenceError, GuardWarning

OK, NONFINITE_STATE, GIMBAL_LOCK, NONFINITE_COMMAND, GUARD_STOP, NONFINITE_SIGNAL = 0, 1, 2, 3, 4, 5
# the controller's compiled functions, bound by compiled_loop
ctrl_output = ctrl_derivative = ctrl_output_and_derivative = None


def _output_and_derivative(t, y, xc, pc, pn, sig):
    """The command and the controller-state derivative (for a controller without its own)."""
    u = ctrl_output(t, y, xc, pc, pn, sig)
    return u, ctrl_derivative(t, y, xc, u, pc, pn)


@jit
def _axpy(x, h, k, out):
    """out = x + h k (in place)."""
    for i in range(x.size):
        out[i] = x[i] + h * k[i]


@jit
def _accumulate(acc, weight, k):
    """acc += weight k (in place)."""
    for i in range(acc.size):
        acc[i] += weight * k[i]


@jit
def _delayed(history, k, whole, frac, i):
    """Entry i of a per-step history at step k minus ``whole + frac`` steps (linear interpolation;
    steps before 0 read step 0). ``history`` is a ring buffer of ``whole + 2`` rows."""
    n = history.shape[0]
    newer = history[max(k - whole, 0) % n, i]
    if frac == 0.0:
        return newer
    return (1.0 - frac) * newer + frac * history[max(k - whole - 1, 0) % n, i]


@jit
def _quantised(value, quantum):
    return value if quantum == 0.0 else quantum * round(value / quantum)


@jit
def read_sensors(k, y, history, fc, noise_j, y_read, error):
    """The flight computer's measurement at step k: ``y_read`` = ``y`` with the plant's measured
    states delayed (``FC_DELAY_STEPS``), and attitude and rates noisy and quantised;
    ``error`` = the sensor error ``y_read - y`` on the measured states (``L.Y_OMC`` entries)."""
    whole = int(fc[FC_DELAY_STEPS])
    frac = fc[FC_DELAY_STEPS] - whole
    y_read[:] = y
    for i in range(L.Y_OMC):
        value = _delayed(history, k, whole, frac, i)
        if i < L.Y_OM + 3:
            value = _quantised(value + noise_j[i - L.Y_OM], fc[FC_ATT_QUANTUM])
        elif i < L.Y_W + 3:
            value = _quantised(value + noise_j[3 + i - L.Y_W], fc[FC_RATE_QUANTUM])
        y_read[i] = value
        error[i] = value - y[i]


@jit
def _with_error(y, error, out):
    """out = y plus the held sensor error on the measured states."""
    out[:] = y
    for i in range(L.Y_OMC):
        out[i] += error[i]


@jit
def perturbed_command(k, u, history, fc, out):
    """The moment command the vehicle receives at step k under the loop perturbations:
    ``u*_i + k_i (u_i(t - tau_i) - u*_i)`` (``FC_CMD_REFERENCE``, ``FC_GAIN``,
    ``FC_CMD_DELAY_STEPS``); ``u`` is this step's command."""
    history[k % history.shape[0]] = u
    for i in range(3):
        delay = fc[FC_CMD_DELAY_STEPS + i]
        whole = int(delay)
        reference = fc[FC_CMD_REFERENCE + i]
        out[i] = reference + fc[FC_GAIN + i] * (
            _delayed(history, k, whole, delay - whole, i) - reference
        )


def _loop(
    x0,
    xc0,
    p,
    pn,
    pc,
    r,
    g,
    fc,
    noise,
    dt,
    n_steps,
    log_every,
    hold,
    n_sig,
    log_x,
    log_xc,
    log_u,
    log_sig,
    log_aux,
    log_y,
    guard_log,
    thresholds,
    acc,
    total,
    ring,
    sig_peak,
    norm_group,
    norm_max,
    norm_final,
):
    x = x0.copy()
    xc = xc0.copy()
    nx, nxc = x.size, xc.size
    y = np.empty(L.NY)
    ys = np.empty(L.NY)
    y_read = np.empty(L.NY)  # the sample's measurement, as the flight computer read it
    y_stage = np.empty(L.NY)  # a stage's measurement plus the held sensor error
    error = np.zeros(L.Y_OMC)  # the sample's sensor error, held over the sample
    sig = np.zeros(n_sig)
    scratch = np.zeros(n_sig)
    xs, x_new = np.empty(nx), np.empty(nx)
    xcs, xc_new = np.empty(nxc), np.empty(nxc)
    acc_x, acc_c, kx = np.empty(nx), np.empty(nxc), np.empty(nx)  # kx: a stage's plant derivative
    h2 = 0.5 * dt
    n_log = 0
    guarded = g[G_ALPHA] != 0.0 or g[G_RATES] != 0.0 or g[G_ATTITUDE] != 0.0
    per_sample = int(fc[FC_SAMPLE_STEPS])
    discrete = fc[FC_DISCRETE] != 0.0
    sensed = fc[FC_SENSED] != 0.0
    perturbed = fc[FC_PERTURBED] != 0.0
    state_history = np.empty((int(fc[FC_DELAY_STEPS]) + 2, L.Y_OMC))
    command_history = np.empty((int(fc[FC_CMD_DELAY_STEPS : FC_CMD_DELAY_STEPS + 3].max()) + 2, 3))
    u_applied = np.empty(3)
    outputs = np.empty(6)  # the step's produced moments and saturation flags, for the stream
    for k in range(n_steps + 1):
        t = k * dt
        measure(t, x, r, y)
        sample = k % per_sample == 0
        if sensed:
            state_history[k % state_history.shape[0]] = y[: L.Y_OMC]
        # at a sample the flight computer reads its sensors and computes the command (held to the
        # next sample)
        if sample:
            if sensed:
                read_sensors(k, y, state_history, fc, noise[k // per_sample], y_read, error)
            else:
                y_read[:] = y
            if discrete or not sensed:  # the derivative at this measurement is needed too
                u, kc_sample = ctrl_output_and_derivative(t, y_read, xc, pc, pn, sig)
            else:
                u = ctrl_output(t, y_read, xc, pc, pn, sig)
            for i in range(3):
                if not math.isfinite(u[i]):
                    return NONFINITE_COMMAND, k, i, n_log, x, xc
            for i in range(sig.shape[0]):  # a logged signal is never silently inf or NaN
                if not math.isfinite(sig[i]):
                    return NONFINITE_SIGNAL, k, i, n_log, x, xc
            if not perturbed:
                d2c = allocate(y_read, u, pn)
        if perturbed:
            perturbed_command(k, u, command_history, fc, u_applied)
            d2c = allocate(y_read, u_applied, pn)
        logged = log_every > 0 and k % log_every == 0
        if logged:
            log_x[n_log] = x
            log_xc[n_log] = xc
            log_u[n_log] = u
            log_sig[n_log] = sig
            plant_aux(t, x, d2c, p, log_aux[n_log])
            log_y[n_log] = y
            n_log += 1
            outputs[:3] = log_aux[n_log - 1, L.A_MG : L.A_MG + 3]
            outputs[3:] = log_aux[n_log - 1, L.A_SAT : L.A_SAT + 3]
        else:
            outputs[0], outputs[1], outputs[2], outputs[3], outputs[4], outputs[5] = (
                metric_output_terms(x, d2c, p)
            )
        stream_sample(
            k,
            t,
            x,
            y,
            u,
            outputs,
            sig,
            xc,
            thresholds,
            acc,
            total,
            ring,
            sig_peak,
            norm_group,
            norm_max,
            norm_final,
        )
        if guarded:
            if logged:
                alpha = log_aux[n_log - 1, L.A_ALPHA]
            elif g[G_ALPHA] != 0.0:
                alpha = _aero_angles(x[L.OM], x[L.OM + 1], x[L.OM + 2], p)[0]
            else:
                alpha = 0.0
            stop = check_guards(k, x, alpha, p, g, guard_log)
            if stop >= 0:
                return GUARD_STOP, k, stop, n_log, x, xc
        if k == n_steps:
            break
        # RK4: stage 1 at (t, x) with the step's measurement and command, then stages 2-4;
        # acc = k1 + 2 k2 + 2 k3 + k4, summed in that order. The controller states ride along
        # (continuous update) or stay put until the sample's end (discrete update).
        store_state(kx, plant_rhs_terms(t, x, d2c, y[L.Y_D1C], p))
        acc_x[:] = kx
        if not discrete:
            if sensed:
                _with_error(y, error, y_stage)
                kc = ctrl_derivative(t, y_stage, xc, u, pc, pn)
            elif sample:  # y_read is y: the sample's derivative
                kc = kc_sample
            else:
                kc = ctrl_derivative(t, y, xc, u, pc, pn)
            acc_c[:] = kc
        for stage in range(3):
            h, weight = (dt, 1.0) if stage == 2 else (h2, 2.0)
            _axpy(x, h, kx, xs)
            measure(t + h, xs, r, ys)
            us, d2cs = u, d2c
            if not hold:
                _axpy(xc, h, kc, xcs)
                us = ctrl_output(t + h, ys, xcs, pc, pn, scratch)
                d2cs = allocate(ys, us, pn)
            store_state(kx, plant_rhs_terms(t + h, xs, d2cs, ys[L.Y_D1C], p))
            _accumulate(acc_x, weight, kx)
            if not discrete:
                if hold:
                    _axpy(xc, h, kc, xcs)
                if sensed:
                    _with_error(ys, error, y_stage)
                    kc = ctrl_derivative(t + h, y_stage, xcs, us, pc, pn)
                else:
                    kc = ctrl_derivative(t + h, ys, xcs, us, pc, pn)
                _accumulate(acc_c, weight, kc)
        _axpy(x, dt / 6.0, acc_x, x_new)
        if discrete:
            if (k + 1) % per_sample == 0:  # the sample ends: xc_(j+1) = xc_j + T_s f_j
                _axpy(xc, per_sample * dt, kc_sample, xc_new)
            else:
                xc_new[:] = xc
        else:
            _axpy(xc, dt / 6.0, acc_c, xc_new)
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


_LOOPS: dict[tuple, object] = {}


def loop_key(controller_class) -> tuple:
    """What the compiled loop of ``controller_class`` is made of: its compiled ``output``,
    ``derivative`` and ``output_and_derivative`` (None when it has none).

    Classes with the same key fly the same compiled code and share one loop (:func:`compiled_loop`).

    Parameters
    ----------
    controller_class : type
        A :class:`~nonlinear.controllers.base.Controller` subclass.

    Returns
    -------
    tuple of 3
        The three compiled functions (the third may be None).
    """
    return (
        controller_class.output,
        controller_class.derivative,
        getattr(controller_class, "output_and_derivative", None),
    )


def _loop_name(key: tuple) -> str:
    """The loop's name, from its law's module and function and a digest of the sources of the
    modules that define the three functions (so that an edited law outside nonlinear/ and lpv/ is
    never served stale from the disk cache, whose entries are stamped with this file only)."""
    functions = [getattr(f, "py_func", f) for f in key if f is not None]
    digest = hashlib.sha256()
    for module in sorted({f.__module__ for f in functions}):
        digest.update(inspect.getsource(sys.modules[module]).encode())
    for f in functions:
        digest.update(f"{f.__module__}.{f.__qualname__}".encode())
    output = functions[0]
    module = output.__module__.replace(".", "_")
    return f"_loop_{module}_{output.__name__}_{digest.hexdigest()[:12]}"


def compiled_loop(controller_class):
    """The compiled simulation loop of ``controller_class``'s law (cached, shared by the classes
    with the same :func:`loop_key`).

    Parameters
    ----------
    controller_class : type
        A :class:`~nonlinear.controllers.base.Controller` subclass (its compiled ``output`` and
        ``derivative``).

    Returns
    -------
    callable
        The compiled fixed-step loop of that controller.
    """
    key = loop_key(controller_class)
    loop = _LOOPS.get(key)
    if loop is None:
        name = _loop_name(key)
        output, derivative, both = key
        env = dict(_loop.__globals__)
        env["ctrl_output"] = output
        env["ctrl_derivative"] = derivative
        if both is None:
            both = types.FunctionType(_output_and_derivative.__code__, env, f"{name}_both")
            both.__qualname__, both.__module__ = both.__name__, __name__
            both = jit(both)
        env["ctrl_output_and_derivative"] = both
        fn = types.FunctionType(_loop.__code__, env, name)
        fn.__qualname__ = name
        fn.__module__ = __name__
        loop = _LOOPS[key] = jit(fn)
    return loop


def simulate(
    scenario,
    controller,
    *,
    log_every: int | None = 1,
    hold: bool = True,
    stream: StreamSpec | None = None,
) -> SimResult:
    """Simulate one scenario with one controller.

    Parameters
    ----------
    scenario : nonlinear.scenario.Scenario
        Plant, nominal model, commands, initial state, duration and step, and the flight
        computer (sampling, state update, delay, sensor noise; the sensor noise is drawn here,
        from its seed, before the run).
    controller : nonlinear.controllers.base.Controller
        Built on ``scenario.vehicle`` (its nominal model).
    log_every : int or None, optional
        Log every n-th step: 1 (default) the full log, n > 1 a decimated one, None no log at
        all (the result's signals are empty and memory does not grow with the run's length).
        The run's metrics are streamed at every step whatever the log (``result.stream``).
    hold : bool, optional
        Zero-order hold of the moment command over each sample (default); False
        re-evaluates the controller at every RK stage (only with the default flight computer).
    stream : nonlinear.stream.StreamSpec, optional
        Settling thresholds, steady window and state groups of the streamed metrics (default:
        the report's).

    Returns
    -------
    SimResult
        With ``stream``, the run's :class:`~nonlinear.stream.StreamSummary`.

    Raises
    ------
    ConfigError
        For arguments of the wrong kind (not a Scenario, not a Controller, ...),
        or a scenario the controller's ``check_scenario(scenario)`` (optional
        method: a controller designed for a range of sweeps or attitudes
        rejects commands outside it) refuses.
    DivergenceError
        On non-finite states or commands, when |phi| exceeds the gimbal-lock
        guard, or when a guard of ``scenario.guards`` set to ``"stop"`` is crossed. Its
        attribute ``partial_result`` holds the run up to the stop (log and stream).

    Warns
    -----
    GuardWarning
        Once per guard set to ``"warn"`` that was crossed (first time, first and
        worst value); the same information is in ``result.meta["guards"]``.
    """
    _check_arguments(scenario, controller, log_every, hold, stream)
    n_steps = scenario.n_steps
    n_log = 0 if log_every is None else n_steps // log_every + 1
    x0 = scenario.initial_state()
    p = scenario.plant.pack()
    pn = controller.nominal.pack()
    pc = compiled_form(controller.pack())
    r = scenario.reference.pack()
    g = scenario.guards.pack()
    computer = scenario.flight_computer
    fc = computer.pack(scenario.dt_s)
    if fc[FC_SENSED] != 0.0:
        noise = computer.noise.samples(
            n_steps // int(fc[FC_SAMPLE_STEPS]) + 1, scenario.dt_s * fc[FC_SAMPLE_STEPS]
        )
    else:
        noise = np.zeros((1, 6))
    y0 = np.empty(L.NY)
    measure(0.0, x0, r, y0)
    xc0 = np.asarray(controller.initial_state_at(y0), dtype=float)
    nxc, nsig = xc0.size, controller.n_signals
    _check_log_size(n_log, L.NX + nxc + 3 + nsig + L.NAUX + L.NY, log_every)
    logs = (
        np.empty((n_log, L.NX)),
        np.empty((n_log, nxc)),
        np.empty((n_log, 3)),
        np.empty((n_log, nsig)),
        np.empty((n_log, L.NAUX)),
        np.empty((n_log, L.NY)),
    )
    guard_log = np.zeros((len(GUARD_NAMES), NGL))
    streamed = Stream(stream or StreamSpec(), scenario.dt_s, n_steps, controller.state_names, nsig)
    loop = compiled_loop(type(controller))
    args = (
        x0,
        xc0,
        p,
        pn,
        pc,
        r,
        g,
        fc,
        noise,
        float(scenario.dt_s),
        n_steps,
        int(log_every or 0),
        bool(hold),
        nsig,
        *logs,
        guard_log,
        streamed.thresholds,
        *streamed.arrays,
    )
    if not loop.signatures:  # compile (or load from the cache) outside the timed run
        loop.compile(tuple(numba.typeof(a) for a in args))
    start = time.perf_counter()
    status, k, index, count, x_last, xc_last = loop(*args)
    wall = time.perf_counter() - start
    crossed = guard_report(scenario, guard_log)
    meta = {
        "scenario": scenario.model_dump(mode="json"),
        "controller": controller.name,
        "controller_options": controller.options(),
        "dt_s": scenario.dt_s,
        "hold": bool(hold),
        "log_every": log_every and int(log_every),
        "wall_time_s": wall,
        "guards": crossed,
        "steps_per_sample": int(fc[FC_SAMPLE_STEPS]),
    }
    summary = streamed.summary(controller.signal_names)
    result = (
        SimResult(np.empty(0), {}, {}, meta, stream=summary)
        if log_every is None
        else _build_result(scenario, controller, logs, count, log_every, meta, summary)
    )
    try:
        if status == GUARD_STOP:
            _raise_guard_stop(
                scenario, GUARD_NAMES[index], guard_log[index], k * scenario.dt_s, x_last
            )
        if status != OK:
            _raise_divergence(status, k * scenario.dt_s, index, x_last, xc_last, controller)
    except DivergenceError as exc:
        exc.partial_result = result
        raise
    for name, info in crossed.items():
        warnings.warn(GuardWarning(name, guard_message(scenario, name, info)), stacklevel=2)
    return result


def _check_arguments(scenario, controller, log_every, hold, stream) -> None:
    """ConfigErrors for arguments of the wrong kind (before anything is compiled or run)."""
    if not isinstance(scenario, Scenario):
        raise ConfigError(
            "scenario",
            "must be a nonlinear.scenario.Scenario (see workbench.config.build_scenario)",
            type(scenario).__name__,
        )
    if not isinstance(controller, Controller):
        raise ConfigError(
            "controller",
            "must be a Controller (see hmv.make_controller)",
            type(controller).__name__,
        )
    if not isinstance(controller.nominal, VehicleModel):
        raise ConfigError(
            f"{controller.name}.nominal",
            "must be a nonlinear.vehicle.VehicleModel",
            type(controller.nominal).__name__,
        )
    if log_every is not None and (
        isinstance(log_every, bool) or not isinstance(log_every, (int, np.integer)) or log_every < 1
    ):
        raise ConfigError("log_every", "must be an integer >= 1, or None (no log)", log_every)
    if stream is not None and not isinstance(stream, StreamSpec):
        raise ConfigError("stream", "must be a nonlinear.stream.StreamSpec", type(stream).__name__)
    if not isinstance(hold, (bool, np.bool_)):
        raise ConfigError("hold", "must be True (zero-order hold) or False", hold)
    if not hold and scenario.flight_computer != FlightComputer():
        raise ConfigError(
            "hold",
            "False (the controller at every RK stage) needs the default, idealised "
            "scenario.flight_computer",
            hold,
        )
    check = getattr(controller, "check_scenario", None)
    if (
        check is not None
    ):  # a controller designed for a range (sweep, attitude) rejects what lies outside
        check(scenario)


#: largest log a run may allocate [bytes]
MAX_LOG_BYTES = 4 * 2**30


def _check_log_size(n_log: int, row: int, log_every: int) -> None:
    """A ConfigError, before allocating, for a log that would not fit (a tiny dt_s, a long run)."""
    size = 8.0 * n_log * row
    if size > MAX_LOG_BYTES:
        raise ConfigError(
            "log_every",
            f"the log of {n_log:.4g} samples would take {size / 2**30:.4g} GiB "
            f"(limit {MAX_LOG_BYTES / 2**30:g} GiB): log every n-th step, a larger dt_s or a "
            "shorter duration_s",
            log_every,
        )


def _raise_guard_stop(scenario, name, row, t, x):
    unit, scale = GUARD_UNITS[name]
    signal = name
    if name != "alpha":  # name the state component that crossed the limit
        first = L.W if name == "rates" else L.OM
        signal = L.STATE_NAMES[first + int(np.argmax(np.abs(x[first : first + 3])))]
    reason = (
        f"= {row[GL_FIRST_VALUE] * scale:.6g} {unit} {guard_limit(scenario, name)} "
        f"(scenario.guards.{name} = 'stop')"
    )
    raise DivergenceError(t, signal, reason, {n: float(v) for n, v in zip(L.STATE_NAMES, x)})


def _raise_divergence(status, t, index, x, xc, controller):
    names = L.STATE_NAMES + tuple(f"xc.{n}" for n in controller.state_names)
    if status == NONFINITE_COMMAND:
        signal, reason = ("u_x", "u_y", "u_z")[index], "is not finite (controller output)"
    elif status == NONFINITE_SIGNAL:
        signal, reason = (
            f"sig.{controller.signal_names[index]}",
            "is not finite (a logged signal of the controller)",
        )
    elif status == GIMBAL_LOCK:
        signal, reason = "phi", "exceeds the gimbal-lock guard (vehicle.pitch_limit_deg)"
    else:
        signal, reason = names[index], "became non-finite"
    last = {n: float(v) for n, v in zip(L.STATE_NAMES, x)}
    raise DivergenceError(t, signal, reason, last)


def _build_result(scenario, controller, logs, count, log_every, meta, summary) -> SimResult:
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
    return SimResult(t, signals, units, meta, stream=summary)
