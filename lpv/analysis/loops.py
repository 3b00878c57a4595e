"""The loops of a scheduled linear controller at a frozen sweep, as named python-control systems.

At a frozen sweep the plant is the full linearisation of :func:`lpv.analysis.margins.loop_matrices`
(25 Hz surface actuators in, the integral ``xi`` of ``e1`` appended): ``x' = A x + B u + B_d d``,
``v = [e1; e2; xi] = C x``, with ``u`` the moment command [N m] and ``d`` a moment disturbance at
the rigid body [N m] (it bypasses the actuators). The controller is linear at that sweep,
``x_k' = A_k x_k + B_k v``, ``du = C_k x_k + D_k v`` (for ``lqr``, ``lpv_ref9`` and
:class:`lpv.controllers.lti_adapter.LtiGains` the scheduled, possibly blended gain
``D_k = K(sigma)`` with no states; for :class:`lpv.controllers.lti_adapter.LtiSystems` the blend of
the points' systems that flies). These are the flown signs, ``du = +K v``: an adapter given
python-control's gain ``K`` for ``u = -K x`` (its default ``sign = -1``) flies ``D_k = -K``.

With the loop broken at the plant input's *command side* (the moment command, between the
controller and the actuators), in python-control's negative-feedback convention:

* ``L = -K P``, from the injected command ``u_in`` to the returned ``-du`` (3 x 3), ``K`` the
  flown gain: for python-control's gain ``K_pc = -K`` it is ``L = K_pc P``, the loop that
  ``control.feedback(P, K_pc)`` closes;
* ``S_command = (I + L)^-1``, the *command-input sensitivity*: ``u_in`` -> the command the
  actuators receive, ``u_in + du``;
* ``T_command = L (I + L)^-1 = I - S_command``, ``u_in`` -> ``-du``;
* the disturbance-to-error map ``d -> [e1; e2]`` and ``d -> -du``, all loops closed;
* the command response ``Omega_c -> Omega`` (the command enters e1, e2 as ``s Omega_c``, and xi).

The margins (:class:`lpv.analysis.margins.ChannelMargins`) are those of
:func:`lpv.analysis.margins.linear_margins`: per channel, the loop broken at that channel's command
with the other two closed.

The command-input sensitivity is not the *moment-input sensitivity* of
:func:`lpv.analysis.margins.moment_input_sensitivities` and :mod:`analysis.bandwidth`, whose loop is
broken after the actuators, at the rigid body's moment input (a moment injected there bypasses the
actuators). The 25 Hz actuators sit between the two breaking points, and the loop is multivariable,
so the two differ (tests/lpv/test_loops.py measures by how much). ``S`` and ``T`` remain as other
names of ``S_command`` and ``T_command`` (attributes of :class:`Loops`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import control
import numpy as np

from lpv.analysis.margins import (
    CHANNELS,
    ChannelMargins,
    MarginStudy,
    PointMargins,
    channel_margins,
    disk_margins,
    loop_matrices,
)
from lpv.controllers.lti_adapter import INPUT_NAMES
from lpv.named_systems import aliased
from nonlinear import layout as L
from nonlinear.controllers.base import Controller
from nonlinear.reference import check_sweep_deg
from safeio.errors import ConfigError

__all__ = ["Loops", "frozen_controller", "frozen_margins", "loops"]

_AXES = ("x", "y", "z")
PLANT_STATES = L.STATE_NAMES[:6] + L.STATE_NAMES[8:14] + INPUT_NAMES[6:]


@dataclass(frozen=True)
class Loops:
    """The loops of one controller at one frozen sweep (python-control ``StateSpace`` objects).

    Attributes
    ----------
    controller : str
    sweep_deg : float
    L, S_command, T_command : control.StateSpace
        Loop broken at the moment command (the actuators' input), ``L = -K P`` for the flown gain
        ``du = +K v`` (``K_pc P`` for python-control's ``K_pc = -K``), the command-input
        sensitivity and its complementary sensitivity (3 x 3). Each is indexed by signal name or
        alias (:mod:`lpv.named_systems`).
    disturbance_to_error : control.StateSpace
        ``d`` [N m] -> ``[e1; e2]`` [rad, rad/s], all loops closed (3 inputs, 6 outputs).
    disturbance_to_command : control.StateSpace
        ``d`` [N m] -> ``-du`` [N m], all loops closed.
    command_response : control.StateSpace
        ``Omega_c`` -> ``Omega`` [rad/rad], all loops closed.
    channel_loops : tuple of control.StateSpace
        Per channel, the SISO loop broken at that channel's command, the other two closed.
    margins : tuple of lpv.analysis.margins.ChannelMargins
        Per channel, as :func:`lpv.analysis.margins.linear_margins` computes them.
    disk_margin, disk_gain_margin_db, disk_phase_margin_deg : float or None
        Balanced MIMO disk margin of ``L`` (None: infinite, or not computed, then
        ``disk_margin_note``).
    disk_margin_note : str or None
    stable : bool
        Every closed-loop pole in the open left half-plane.
    actuator_bandwidth_rad_s : float
    """

    controller: str
    sweep_deg: float
    L: control.StateSpace
    S_command: control.StateSpace
    T_command: control.StateSpace
    disturbance_to_error: control.StateSpace
    disturbance_to_command: control.StateSpace
    command_response: control.StateSpace
    channel_loops: tuple
    margins: tuple[ChannelMargins, ...]
    disk_margin: float | None
    disk_gain_margin_db: float | None
    disk_phase_margin_deg: float | None
    disk_margin_note: str | None
    stable: bool
    actuator_bandwidth_rad_s: float

    @property
    def S(self) -> control.StateSpace:
        """The command-input sensitivity :attr:`S_command` (its earlier name)."""
        return self.S_command

    @property
    def T(self) -> control.StateSpace:
        """The command-input complementary sensitivity :attr:`T_command` (its earlier name)."""
        return self.T_command

    @property
    def crossover_rad_s(self) -> tuple[float | None, ...]:
        """Per channel the highest gain-crossover frequency of its loop [rad/s] (None: none)."""
        return tuple(m.crossover_rad_s for m in self.margins)

    def as_dict(self) -> dict:
        """JSON-ready: A, B, C, D and signal names of ``L``, ``S_command`` and ``T_command``, the
        margins and the crossovers."""

        def system(sys):
            return {
                "A": sys.A.tolist(),
                "B": sys.B.tolist(),
                "C": sys.C.tolist(),
                "D": sys.D.tolist(),
                "states": list(sys.state_labels),
                "inputs": list(sys.input_labels),
                "outputs": list(sys.output_labels),
            }

        return {
            "controller": self.controller,
            "sweep_deg": self.sweep_deg,
            "stable": self.stable,
            "L": system(self.L),
            "S_command": system(self.S_command),
            "T_command": system(self.T_command),
            "margins": [m.__dict__ for m in self.margins],
            "crossover_rad_s": dict(zip(CHANNELS, self.crossover_rad_s)),
            "disk_margin": self.disk_margin,
            "disk_gain_margin_db": self.disk_gain_margin_db,
            "disk_phase_margin_deg": self.disk_phase_margin_deg,
            "disk_margin_note": self.disk_margin_note,
            "actuator_bandwidth_rad_s": self.actuator_bandwidth_rad_s,
        }


def frozen_controller(controller, sweep_deg: float):
    """``(A_k, B_k, C_k, D_k)`` of a linear controller at a frozen sweep [deg].

    Parameters
    ----------
    controller : Controller
        A built controller that is linear at a frozen sweep (its class declares ``linear``).
    sweep_deg : float
        Frozen sweep [deg].

    Returns
    -------
    A_k, B_k, C_k, D_k : ndarray
        The controller's state-space matrices (empty A_k for a static gain),
        :meth:`~nonlinear.controllers.base.Controller.frozen_controller`, with the flown signs
        ``du = C_k x_k + D_k v`` (python-control's controller is their negative).

    Raises
    ------
    ConfigError
        For a controller that is not linear at a frozen sweep.
    """
    if isinstance(controller, Controller) and type(controller).linear:
        return controller.frozen_controller(sweep_deg)
    raise ConfigError(
        "controller",
        "must be linear at a frozen sweep (a Controller whose class declares linear = True)",
        getattr(controller, "name", type(controller).__name__),
    )


def _named(A, B, C, D, states, inputs, outputs, name):
    return aliased(
        control.ss(
            A, B, C, D, states=list(states), inputs=list(inputs), outputs=list(outputs), name=name
        )
    )


def loops(controller, sweep_deg: float, *, attitude_deg=None, omega=None) -> Loops:
    """L, S_command, T_command and the closed-loop maps of ``controller`` at the frozen sweep
    ``sweep_deg`` [deg].

    Parameters
    ----------
    controller : Controller
        Linear at a frozen sweep (``lqr``, ``lpv_ref9``, ``pdlf``, an adapter of
        :mod:`lpv.controllers.lti_adapter`, any class declaring ``linear``); linearised on its
        nominal model.
    sweep_deg : float
        Frozen sweep [deg], inside the model's range.
    attitude_deg : sequence of 3, optional
        Operating attitude [deg]; default the controller's
        :meth:`~nonlinear.controllers.base.Controller.loop_attitude_deg`.
    omega : array_like, optional
        Frequency grid of the disk margin [rad/s] (default that of
        :func:`lpv.analysis.margins.linear_margins`).

    Returns
    -------
    Loops
        The loop, the command-input sensitivities, the closed-loop maps and their margins.
    """
    sweep = check_sweep_deg(sweep_deg)
    Ak, Bk, Ck, Dk = frozen_controller(controller, sweep)
    att = np.asarray(
        controller.loop_attitude_deg() if attitude_deg is None else attitude_deg, dtype=float
    )
    A, B, C, Bd = loop_matrices(controller.nominal, sweep, att)
    n, nk = A.shape[0], Ak.shape[0]
    # the open loop broken at all three commands: states [x; x_k], output -du
    A_L = np.block([[A, np.zeros((n, nk))], [Bk @ C, Ak]])
    B_L = np.vstack([B, np.zeros((nk, 3))])
    C_L = -np.hstack([Dk @ C, Ck])
    A_cl = A_L - B_L @ C_L
    states = PLANT_STATES + tuple(f"k_{i}" for i in range(nk))
    tag = f"{controller.name}_{sweep:.4g}deg".replace(".", "p")
    u_in, ret = [f"u_in_{a}" for a in _AXES], [f"minus_du_{a}" for a in _AXES]
    d_in = [f"d_{a}" for a in _AXES]
    Bd_L = np.vstack([Bd, np.zeros((nk, 3))])
    loop = _named(A_L, B_L, C_L, np.zeros((3, 3)), states, u_in, ret, f"L_{tag}")
    S = _named(A_cl, B_L, -C_L, np.eye(3), states, u_in, [f"u_{a}" for a in _AXES], f"S_{tag}")
    T = _named(A_cl, B_L, C_L, np.zeros((3, 3)), states, u_in, ret, f"T_{tag}")
    C_e = np.hstack([C[:6], np.zeros((6, nk))])
    to_error = _named(
        A_cl, Bd_L, C_e, np.zeros((6, 3)), states, d_in, INPUT_NAMES[:6], f"d_to_e_{tag}"
    )
    to_command = _named(
        A_cl, Bd_L, C_L, np.zeros((3, 3)), states, d_in, ret, f"d_to_minus_du_{tag}"
    )
    command = _command_response(A_cl, B, Bk, Dk, tag)
    actuator_bw = 2.0 * np.pi * float(controller.nominal.actuator_freq_hz)  # [rad/s]
    channel_loops, margins = [], []
    for i in range(3):
        others = [j for j in range(3) if j != i]
        A_i = A_L - B_L[:, others] @ C_L[others, :]
        li = _named(
            A_i,
            B_L[:, [i]],
            C_L[[i], :],
            np.zeros((1, 1)),
            states,
            u_in[i : i + 1],
            ret[i : i + 1],
            f"L_{CHANNELS[i]}_{tag}",
        )
        channel_loops.append(li)
        margins.append(
            channel_margins(CHANNELS[i], li, command[i, i], to_command[i, i], actuator_bw)
        )
    omega = np.logspace(-2, 3, 600) if omega is None else np.asarray(omega, dtype=float)
    dm, dgm, dpm, note = disk_margins(A_L, B_L, np.eye(A_L.shape[0]), -C_L, omega)
    stable = bool(np.max(np.linalg.eigvals(A_cl).real) < 0)
    return Loops(
        controller.name,
        sweep,
        loop,
        S,
        T,
        to_error,
        to_command,
        command,
        tuple(channel_loops),
        tuple(margins),
        dm,
        dgm,
        dpm,
        note,
        stable,
        actuator_bw,
    )


def _command_response(A_cl, B, Bk, Dk, tag) -> control.StateSpace:
    """Closed loop Omega_c -> Omega.

    The command enters v as ``-[Omega_c; s Omega_c]`` and xi' as ``-Omega_c``.

    ``s Cq (sI - A)^-1 B1 = Cq A (sI - A)^-1 B1 + Cq B1`` realises the derivative part.
    """
    nt = A_cl.shape[0]
    entry = np.vstack([B @ Dk, Bk])  # how v reaches [x; x_k]
    B0 = -entry[:, :3]
    B0[12:15] -= np.eye(3)  # xi' = e1
    B1 = -entry[:, 3:6]
    Cq = np.zeros((3, nt))
    Cq[:, :3] = np.eye(3)
    command = control.parallel(
        control.ss(A_cl, B0, Cq, 0), control.ss(A_cl, B1, Cq @ A_cl, Cq @ B1)
    )
    return aliased(
        control.ss(
            command.A,
            command.B,
            command.C,
            command.D,
            inputs=[f"{c}_c" for c in ("gamma", "phi", "psi")],
            outputs=["gamma", "phi", "psi"],
            name=f"command_{tag}",
        )
    )


def frozen_margins(controller, sweeps_deg, *, attitude_deg=None, omega=None) -> MarginStudy:
    """The margins of a linear controller on a sweep grid: :func:`loops` at each frozen sweep.

    For a static gain these are the margins of :func:`lpv.analysis.margins.linear_margins` on the
    table the controller packs; a controller with states
    (:class:`lpv.controllers.lti_adapter.LtiSystems`) is in the loop with its dynamics.

    Parameters
    ----------
    controller : Controller
        A built controller that is linear at a frozen sweep.
    sweeps_deg : sequence of float
        Frozen sweeps [deg], inside the model's range.
    attitude_deg : sequence of 3, optional
        Operating attitude [deg]; default the controller's.
    omega : array_like, optional
        Frequency grid of the disk margins [rad/s] (default that of :func:`loops`).

    Returns
    -------
    lpv.analysis.margins.MarginStudy
        The margins at every sweep, the actuator bandwidth and notes.
    """
    start = time.perf_counter()
    sweeps = [check_sweep_deg(s) for s in np.atleast_1d(np.asarray(sweeps_deg, dtype=object))]
    if not sweeps:
        raise ConfigError("sweeps_deg", "needs at least one sweep [deg]", sweeps_deg)
    points, notes, actuator_bw = [], [], 0.0
    for s in sweeps:
        lp = loops(controller, s, attitude_deg=attitude_deg, omega=omega)
        actuator_bw = lp.actuator_bandwidth_rad_s
        if lp.disk_margin_note is not None:
            notes.append(f"disk margin at {s:g} deg {lp.disk_margin_note}")
        points.append(
            PointMargins(
                s,
                lp.stable,
                lp.margins,
                lp.disk_margin,
                lp.disk_gain_margin_db,
                lp.disk_phase_margin_deg,
                lp.disk_margin_note,
            )
        )
    return MarginStudy(
        controller.name, tuple(points), actuator_bw, tuple(notes), time.perf_counter() - start
    )
