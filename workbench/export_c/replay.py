"""The replay drift test: the exported C fed, sample by sample, what the Python controller saw.

A logged run (:func:`nonlinear.simulator.simulate`, every step logged) holds, at each sample of the
flight computer, the controller states ``xc`` and the command ``u`` it produced, and the plant's
states, from which the true measurement follows (the loop's compiled
:func:`~nonlinear.reference.measure`). The flight computer's reading (delayed, noisy, quantised) is
rebuilt from that log with the simulator's own compiled :func:`~nonlinear.simulator.read_sensors`
and the scenario's noise samples; that it is exactly what the controller read is checked, not
assumed: the Python controller, fed the rebuilt reading, must give the logged command to the last
bit (:attr:`ReplayReport.python_reproduced`). The C functions then get the same inputs, and their
command, signals, state derivative and, with the discrete state update, next states (compared with
the logged ones) are compared with the Python ones at every sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lpv.controllers.lti_adapter import point_weights
from lpv.controllers.schedule import scheduled_gain, scheduled_trim
from nonlinear import layout as L
from nonlinear._offsets import FC_DELAY_STEPS, FC_DISCRETE, FC_SAMPLE_STEPS, FC_SENSED
from nonlinear.compiled_params import compiled_form
from nonlinear.plant import euler_rate_terms
from nonlinear.reference import measure
from nonlinear.simulator import read_sensors, simulate
from workbench.export_c import laws
from workbench.export_c.export import export_spec


@dataclass
class ReplayInputs:
    """What the controller saw at each sample of a logged run, and what it gave.

    Attributes
    ----------
    steps : numpy.ndarray
        The simulation step of each sample.
    t : numpy.ndarray
        The sample times [s].
    y : numpy.ndarray
        The measurement the flight computer read, one row per sample.
    xc, u, sig : numpy.ndarray
        The controller states, command [N m] and logged signals at each sample.
    next_xc : numpy.ndarray or None
        The logged states one sample later (discrete update; None otherwise), for the samples
        whose next one is in the log (all but the last).
    sample_time_s : float
        T_s [s].
    y0 : numpy.ndarray
        The true measurement at t = 0, from which the simulator set the initial states.
    """

    steps: np.ndarray
    t: np.ndarray
    y: np.ndarray
    xc: np.ndarray
    u: np.ndarray
    sig: np.ndarray
    next_xc: np.ndarray | None
    sample_time_s: float
    y0: np.ndarray


def logged_inputs(scenario, controller) -> ReplayInputs:
    """Fly ``scenario`` with ``controller`` (every step logged) and collect its inputs per sample.

    Parameters
    ----------
    scenario : nonlinear.scenario.Scenario
        The scenario (any flight computer without loop perturbations).
    controller : nonlinear.controllers.base.Controller
        The Python controller.

    Returns
    -------
    ReplayInputs
    """
    result = simulate(scenario, controller, log_every=1)
    dt = scenario.dt_s
    computer = scenario.flight_computer
    fc = computer.pack(dt)
    per_sample = int(fc[FC_SAMPLE_STEPS])
    names = [f"xc.{n}" for n in controller.state_names]
    n = result.t.size
    log_x = np.column_stack([result.signals[name] for name in L.STATE_NAMES])
    r = scenario.reference.pack()
    log_y = np.empty((n, L.NY))
    for k in range(n):  # the loop's measurement: the same compiled function at t = k dt
        measure(k * dt, log_x[k], r, log_y[k])
    log_xc = np.column_stack([result.signals[k] for k in names]) if names else np.zeros((n, 0))
    log_u = np.column_stack([result.signals[f"u_{a}"] for a in "xyz"])
    sig_names = [f"sig.{s}" for s in controller.signal_names]
    log_sig = (
        np.column_stack([result.signals[k] for k in sig_names]) if sig_names else np.zeros((n, 0))
    )
    steps = np.arange(0, n, per_sample)
    y_read = log_y[steps].copy()
    if fc[FC_SENSED] != 0.0:
        noise = computer.noise.samples(scenario.n_steps // per_sample + 1, dt * fc[FC_SAMPLE_STEPS])
        history = np.empty((int(fc[FC_DELAY_STEPS]) + 2, L.Y_OMC))
        error = np.zeros(L.Y_OMC)
        for j, k in enumerate(steps):
            for i in range(max(0, k - history.shape[0] + 1), k + 1):  # the ring as the loop left it
                history[i % history.shape[0]] = log_y[i, : L.Y_OMC]
            read_sensors(int(k), log_y[k], history, fc, noise[k // per_sample], y_read[j], error)
    next_xc = None
    if fc[FC_DISCRETE] != 0.0:
        following = steps + per_sample
        next_xc = log_xc[following[following < n]]
    return ReplayInputs(
        steps,
        steps * dt,
        y_read,
        log_xc[steps],
        log_u[steps],
        log_sig[steps],
        next_xc,
        per_sample * dt,
        log_y[0].copy(),
    )


@dataclass
class ReplayReport:
    """The comparison of the C with the Python at every sample of a logged run.

    Attributes
    ----------
    samples : int
        The number of samples compared.
    python_reproduced : bool
        Whether the Python controller, fed the rebuilt inputs, gave the logged command and
        signals bit for bit (the inputs are then exactly those it saw).
    worst : dict of str to float
        The largest relative difference ``|c - p| / max(|c|, |p|, m)`` (0 where both are equal;
        ``m`` the magnitude of the terms of a sum, :data:`MAGNITUDES`) of each compared
        quantity: ``u``, ``sig``, ``dxc``, ``init`` (the C ``init`` at the first measurement
        against the run's initial states) and, with the discrete update, ``next_xc``.
    first : dict of str to int or None
        The first sample at which each quantity differs at all (None: never).
    """

    samples: int
    python_reproduced: bool
    worst: dict
    first: dict


def relative_difference(a, b, magnitude=0.0) -> np.ndarray:
    """``|a - b| / max(|a|, |b|, magnitude)`` entry by entry; 0 where a == b (both zero included).

    Parameters
    ----------
    a, b : array_like
        Values of the same shape.
    magnitude : array_like, optional
        The magnitude of the terms each value is a sum of (0: the values' own).

    Returns
    -------
    numpy.ndarray
        The relative differences (inf where one is finite and the other is not).
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    out = np.zeros(np.broadcast(a, b).shape)
    differ = ~((a == b) | (np.isnan(a) & np.isnan(b)))
    scale = np.maximum(np.maximum(np.abs(a), np.abs(b)), magnitude)
    with np.errstate(invalid="ignore"):
        out[differ] = np.abs(a - b)[differ] / scale[differ]
    out[differ & ~np.isfinite(out)] = np.inf
    return out


def _design_state_magnitude(y, xi) -> np.ndarray:
    """The magnitudes of the design state's terms: ``|e1|``, ``|R| |omega| + |dOmega_c|``, |xi|."""
    roll, pitch = y[L.Y_OM], y[L.Y_OM + 1]
    R = np.abs(np.array(euler_rate_terms(roll, pitch))).reshape(3, 3)
    return np.concatenate(
        [
            np.abs(y[L.Y_OM : L.Y_OM + 3] - y[L.Y_OMC : L.Y_OMC + 3]),
            R @ np.abs(y[L.Y_W : L.Y_W + 3]) + np.abs(y[L.Y_DOMC : L.Y_DOMC + 3]),
            np.abs(xi),
        ]
    )


def scheduled_magnitudes(y, xc, pc) -> dict[str, np.ndarray]:
    """The magnitudes of the terms of ``u`` and ``sig`` of a scheduled law.

    Its Python products ``R omega`` and ``K x`` go through BLAS (numba's ``@``), whose summation
    order and fused multiply-adds depend on the processor's kernel; the C sums in row order. Two
    orders of one sum part by a few units of the last place of the sum of the terms'
    magnitudes, ``|u_trim| + |K| (|e1|, |R| |omega| + |dOmega_c|, |xi|)``, which is the scale
    they are compared on.

    Parameters
    ----------
    y : numpy.ndarray
        The measurement.
    xc : numpy.ndarray
        The states (xi first).
    pc : lpv.controllers.schedule.ScheduleTable
        The schedule (a controller's ``pack()``).

    Returns
    -------
    dict of str to numpy.ndarray
        The magnitudes of ``u`` (3) and of ``sig`` (sigma, u_trim, u_fb).
    """
    x = _design_state_magnitude(y, xc[:3])
    sigma = y[L.Y_D1]
    u_fb = np.abs(scheduled_gain(sigma, pc)) @ x
    u_ff = np.abs(scheduled_trim(sigma, pc))
    return {"u": u_ff + u_fb, "sig": np.concatenate([[abs(sigma)], u_ff, u_fb])}


def _point_systems(pc):
    """``(A_j, B_j, C_j, start of x_j in xc)`` of the point systems of an LTI adapter's
    :class:`~lpv.controllers.lti_adapter.SystemsTable`."""
    matrices, k, s = pc.matrices, 0, 3
    for order in (int(n) for n in pc.orders):
        sizes = (order * order, order * 9, 3 * order)
        A = matrices[k : k + sizes[0]].reshape(order, order)
        B = matrices[k + sizes[0] : k + sizes[0] + sizes[1]].reshape(order, 9)
        C = matrices[k + sizes[0] + sizes[1] : k + sum(sizes)].reshape(3, order)
        yield A, B, C, s
        k, s = k + sum(sizes), s + order


def systems_magnitudes(y, xc, pc) -> dict[str, np.ndarray]:
    """:func:`scheduled_magnitudes` of ``lti_systems``, with its systems' terms, and ``dxc``'s.

    ``u`` adds ``w_j |C_j| |x_j|`` of every system with a weight; ``dxc`` of system j is
    ``|A_j| |x_j| + |B_j| |v|`` (its Python products go through BLAS too).

    Parameters
    ----------
    y : numpy.ndarray
        The measurement.
    xc : numpy.ndarray
        The states: xi, then every system's.
    pc : lpv.controllers.lti_adapter.SystemsTable
        The adapter's parameters (its ``pack()``).

    Returns
    -------
    dict of str to numpy.ndarray
        The magnitudes of ``u``, ``sig`` and ``dxc``.
    """
    scale = scheduled_magnitudes(y, xc, pc)
    v = _design_state_magnitude(y, xc[:3])
    weights = point_weights(y[L.Y_D1], pc)
    dxc = np.zeros(xc.size)
    dxc[:3] = v[:3]
    for (A, B, C, s), w in zip(_point_systems(pc), weights):
        x = np.abs(xc[s : s + A.shape[0]])
        if w != 0.0:
            scale["u"] = scale["u"] + w * (np.abs(C) @ x)
        dxc[s : s + A.shape[0]] = np.abs(A) @ x + np.abs(B) @ v
    scale["sig"][4:7] = scale["u"] - scale["sig"][1:4]
    scale["dxc"] = dxc
    return scale


def systems_init_magnitude(pc, y0) -> np.ndarray:
    """The magnitudes of the terms of ``lti_systems``' initial states, ``|A_j^-1 B_j| |v(0)|``.

    The Python solves ``A_j x = B_j v(0)``; the C multiplies by the exported ``A_j^-1 B_j``.

    Parameters
    ----------
    pc : lpv.controllers.lti_adapter.SystemsTable
        The adapter's parameters (its ``pack()``).
    y0 : numpy.ndarray
        The first measurement.

    Returns
    -------
    numpy.ndarray
        One magnitude per state (0 for xi, which both set to 0).
    """
    v = _design_state_magnitude(y0, np.zeros(3))
    out = [np.zeros(3)]
    for A, B, _, _ in _point_systems(pc):
        out.append(np.abs(np.linalg.solve(A, B)) @ v)
    return np.concatenate(out)


def term_magnitudes(name: str):
    """The magnitudes of the terms of the sums of the C law that controller ``name`` is exported
    by, as ``(sums, initial states)``: :func:`scheduled_magnitudes` for the scheduled law,
    :func:`systems_magnitudes` and :func:`systems_init_magnitude` for the systems' law, None where
    the law's sums are the Python's operation for operation (compared on their values).

    Parameters
    ----------
    name : str
        A registered controller with a C export.

    Returns
    -------
    tuple
        ``(magnitudes(y, xc, pc) or None, init_magnitude(pc, y0) or None)``.
    """
    law = export_spec(name).law
    if law is laws.SYSTEMS:
        return systems_magnitudes, systems_init_magnitude
    if law is laws.SCHEDULED:
        return scheduled_magnitudes, None
    return None, None


def replay(inputs: ReplayInputs, controller, compiled) -> ReplayReport:
    """Feed the Python ``controller`` and the C ``compiled`` the inputs of every sample.

    Parameters
    ----------
    inputs : ReplayInputs
        From :func:`logged_inputs`.
    controller : nonlinear.controllers.base.Controller
        The Python controller (the one whose run was logged, or one whose law is to be checked).
    compiled : workbench.export_c.build.CompiledController
        The exported C.

    Returns
    -------
    ReplayReport
    """
    pc = compiled_form(controller.pack())
    pn = controller.nominal.pack()
    n, n_next = inputs.t.size, 0 if inputs.next_xc is None else inputs.next_xc.shape[0]
    python = {
        "u": np.empty((n, 3)),
        "sig": np.empty((n, controller.n_signals)),
        "dxc": np.empty((n, controller.n_states)),
    }
    c = {key: np.empty_like(value) for key, value in python.items()}
    scale = {"u": np.zeros((n, 3)), "sig": np.zeros((n, controller.n_signals))}
    scale["dxc"] = np.zeros((n, controller.n_states))
    next_c = np.empty((n_next, controller.n_states))
    magnitudes, init_magnitude = term_magnitudes(controller.name)
    for j in range(n):
        t, y, xc = float(inputs.t[j]), inputs.y[j], np.ascontiguousarray(inputs.xc[j])
        u = python["u"][j] = controller.output(t, y, xc, pc, pn, python["sig"][j])
        python["dxc"][j] = controller.derivative(t, y, xc, u, pc, pn)
        c["u"][j], c["sig"][j] = compiled.output(t, y, xc)
        c["dxc"][j] = compiled.derivative(t, y, xc, u)
        if j < n_next:
            next_c[j] = compiled.step(t, y, inputs.sample_time_s, xc)[1]
        for key, value in (magnitudes(y, xc, pc) if magnitudes else {}).items():
            scale[key][j] = value
    reproduced = bool(
        np.array_equal(python["u"], inputs.u) and np.array_equal(python["sig"], inputs.sig)
    )
    pairs = {key: (c[key], python[key]) for key in python}
    pairs["init"] = (compiled.init(inputs.y0)[None, :], inputs.xc[:1])
    if init_magnitude is not None:
        scale["init"] = init_magnitude(pc, inputs.y0)[None, :]
    if inputs.next_xc is not None:
        pairs["next_xc"] = (next_c, inputs.next_xc)
        # next = xc + T_s dxc: the terms of the update, on the scale of the terms of dxc
        scale["next_xc"] = np.abs(inputs.xc[:n_next]) + inputs.sample_time_s * scale["dxc"][:n_next]
    worst, first = {}, {}
    for key, (c_values, python_values) in pairs.items():
        diff = relative_difference(c_values, python_values, scale.get(key, 0.0)).reshape(
            len(c_values), -1
        )
        per_sample = diff.max(axis=1) if diff.shape[1] else np.zeros(len(diff))
        worst[key] = float(per_sample.max()) if per_sample.size else 0.0
        differs = np.flatnonzero(per_sample > 0.0)
        first[key] = int(differs[0]) if differs.size else None
    return ReplayReport(int(inputs.t.size), reproduced, worst, first)
