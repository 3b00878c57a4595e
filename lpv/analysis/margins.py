"""Stability margins, closed-loop bandwidths and input sensitivities of the scheduled linear
controllers.

Linear study (:func:`linear_margins`), at each frozen sweep of a grid, on the
*full* linearisation (25 Hz surface actuators included, :mod:`lpv.linearize`)
with the scheduled gain ``u = u_trim + K(sigma) [e1; e2; xi]`` (the workbench's sign,
``du = +K v``; python-control's gain for ``u = -K x`` is ``-K``):

* per channel, the loop broken at the plant input (the moment command of that
  axis) with the other two loops closed: ``L_i(s) = -K_i (sI - A_i)^-1 b_i``;
  python-control ``stability_margins`` (all crossings) gives the gain margins
  upwards and downwards, the phase margin at the gain crossover ``w_c`` and
  the delay margin ``PM / w_c``;
* MIMO disk margin (balanced, skew 0) of the loop broken at all three inputs at
  once, python-control ``disk_margins`` (slycot); a point where it cannot be
  evaluated says "not computed" and why, never a number;
* two closed-loop bandwidths (-3 dB, python-control ``bandwidth``), each with
  its ratio to the actuator bandwidth (25 Hz = 157 rad/s):
  the *loop* bandwidth of ``d_i -> -u_i`` (a moment disturbance at the plant
  input against the moment command), and the *command* bandwidth of
  ``Omega_c,i -> Omega_i`` (the command enters as the controller sees it:
  through e1, through e2 as ``dOmega_c = s Omega_c``, and through xi).

Moment-input sensitivities (:func:`moment_input_sensitivities`): the loop broken at
the rigid body's moment input, after the actuators. With ``d`` a moment injected
there (it bypasses the actuators) and ``M`` the moment the surfaces produce, all
loops closed, per channel ``S_i = (d_i + M_i) / d_i`` and ``T_i = -M_i / d_i``
(``S_i + T_i = 1``). These are the linear references of the simulated measurement
in :mod:`analysis.bandwidth`, which applies to any controller. They are not the
*command-input* sensitivity ``S_command`` of :func:`lpv.analysis.loops.loops`, broken at
the moment command before the actuators. ``input_sensitivities`` is the earlier
name of :func:`moment_input_sensitivities`, kept.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import control
import numpy as np

from lpv.controllers.schedule import ScheduleTable, scheduled_gain
from lpv.linearize import jacobians, trim
from nonlinear import layout as L
from nonlinear.controllers.base import Controller
from nonlinear.plant import R_matrix
from nonlinear.vehicle import DEG
from safeio.errors import ConfigError

__all__ = [
    "CHANNELS",
    "ChannelMargins",
    "MarginStudy",
    "PointMargins",
    "channel_margins",
    "input_sensitivities",
    "linear_margins",
    "loop_matrices",
    "moment_input_sensitivities",
    "python_control_gain_margin_db",
    "surface_moment_output",
]

CHANNELS = L.CHANNELS


def _finite(v) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


@dataclass(frozen=True)
class ChannelMargins:
    """Margins of one loop broken at the plant input.

    None: no such crossover, the margin is infinite.

    Attributes
    ----------
    channel : str
    gain_margin_db : float or None
        Smallest gain increase that destabilises [dB] (> 0): the upward gain margin.
    gain_reduction_margin_db : float or None
        Largest gain decrease that destabilises [dB] (< 0): the downward gain margin (the
        integral action and the double-integrator plant make the loop conditionally stable).
        python-control's ``stability_margins`` reports only the one of the two nearer 0 dB
        (:attr:`python_control_gain_margin_db`).
    phase_margin_deg : float or None
        Smallest phase margin over the gain crossovers [deg].
    delay_margin_s : float or None
        Smallest phase margin / crossover frequency [s].
    crossover_rad_s : float or None
        Highest gain crossover frequency [rad/s].
    phase_crossover_rad_s : float or None
        Frequency of the gain margin [rad/s].
    loop_bandwidth_rad_s, loop_bandwidth_ratio : float or None
        -3 dB bandwidth of d_i -> -u_i [rad/s], and its ratio to the actuator bandwidth.
    command_bandwidth_rad_s, command_bandwidth_ratio : float or None
        -3 dB bandwidth of Omega_c,i -> Omega_i [rad/s], and its ratio to the actuator bandwidth.
    """

    channel: str
    gain_margin_db: float | None
    gain_reduction_margin_db: float | None
    phase_margin_deg: float | None
    delay_margin_s: float | None
    crossover_rad_s: float | None
    phase_crossover_rad_s: float | None
    loop_bandwidth_rad_s: float | None
    loop_bandwidth_ratio: float | None
    command_bandwidth_rad_s: float | None
    command_bandwidth_ratio: float | None

    @property
    def python_control_gain_margin_db(self) -> float | None:
        """The one gain margin python-control's ``stability_margins(loop)`` reports [dB].

        python-control returns the crossing whose ``|log gm|`` is smallest, upward or downward:
        of :attr:`gain_margin_db` (up, > 0) and :attr:`gain_reduction_margin_db` (down, < 0) the
        one nearer 0 dB, so it may be a reduction margin such as -23.5 dB. None: neither exists.
        """
        return python_control_gain_margin_db(self.gain_margin_db, self.gain_reduction_margin_db)


def python_control_gain_margin_db(up_db: float | None, down_db: float | None) -> float | None:
    """Of an upward and a downward gain margin, the one python-control's ``stability_margins``
    reports: the nearer 0 dB (None: neither exists).

    Parameters
    ----------
    up_db, down_db : float or None
        The upward (> 0) and downward (< 0) gain margins [dB]; None where there is none.

    Returns
    -------
    float or None
        The margin python-control reports [dB].
    """
    found = [g for g in (up_db, down_db) if g is not None]
    return min(found, key=abs) if found else None


@dataclass(frozen=True)
class PointMargins:
    """All margins at one frozen sweep.

    ``disk_margin`` is the balanced disk margin alpha of the loop broken at
    all inputs at once; ``disk_gain_margin_db`` = 20 log10((1 + alpha/2) / (1 - alpha/2))
    (python-control returns it in dB) and ``disk_phase_margin_deg`` = 2 atan(alpha/2):
    simultaneous gain and phase changes in all three channels that the loop tolerates.
    ``disk_margin_note`` is None when the disk margin was computed, and otherwise
    ``"not computed: <reason>"``; the three disk fields are then None.

    Attributes
    ----------
    sigma_deg : float
        The frozen sweep [deg].
    stable : bool
        Whether the closed loop is stable.
    channels : tuple of ChannelMargins
        Per-channel margins (roll, pitch, yaw).
    disk_margin : float or None
        Balanced disk margin alpha [-].
    disk_gain_margin_db : float or None
        Its gain margin [dB].
    disk_phase_margin_deg : float or None
        Its phase margin [deg].
    disk_margin_note : str or None
        Why the disk margin was not computed.
    """

    sigma_deg: float
    stable: bool
    channels: tuple[ChannelMargins, ...]
    disk_margin: float | None
    disk_gain_margin_db: float | None
    disk_phase_margin_deg: float | None
    disk_margin_note: str | None = None


@dataclass(frozen=True)
class MarginStudy:
    """Margins of one controller over a sweep grid.

    Attributes
    ----------
    controller : str
    points : tuple of PointMargins
    actuator_bandwidth_rad_s : float
    notes : tuple of str
        What could not be computed, and why (for example a disk margin that python-control
        could not evaluate).
    time_s : float
    """

    controller: str
    points: tuple[PointMargins, ...]
    actuator_bandwidth_rad_s: float
    notes: tuple[str, ...] = ()
    time_s: float = 0.0

    def worst(self) -> dict:
        """Per channel the smallest margins and the largest bandwidth ratio over the grid."""
        out = {}
        for i, ch in enumerate(CHANNELS):
            rows = [p.channels[i] for p in self.points]

            def lo(attr, rows=rows):
                vals = [getattr(r, attr) for r in rows if getattr(r, attr) is not None]
                return min(vals) if vals else None

            def hi(attr, rows=rows):
                vals = [getattr(r, attr) for r in rows if getattr(r, attr) is not None]
                return max(vals) if vals else None

            out[ch] = {
                "gain_margin_db": lo("gain_margin_db"),
                "gain_reduction_margin_db": hi("gain_reduction_margin_db"),
                "phase_margin_deg": lo("phase_margin_deg"),
                "delay_margin_s": lo("delay_margin_s"),
                "crossover_rad_s": hi("crossover_rad_s"),
                "loop_bandwidth_rad_s": hi("loop_bandwidth_rad_s"),
                "loop_bandwidth_ratio": hi("loop_bandwidth_ratio"),
                "command_bandwidth_rad_s": hi("command_bandwidth_rad_s"),
                "command_bandwidth_ratio": hi("command_bandwidth_ratio"),
            }
        dms = [p.disk_margin for p in self.points if p.disk_margin is not None]
        out["disk_margin"] = min(dms) if dms else None
        return out

    def to_pandas(self):
        """One row per sweep and channel: the loop-at-a-time margins, stability and the disk margin.

        Returns
        -------
        pandas.DataFrame
            Columns ``sigma_deg``, ``channel``, ``stable``, the :class:`ChannelMargins` fields
            (dB, deg, s, rad/s; NaN where a margin is infinite), ``disk_margin`` and
            ``disk_margin_note``.
        """
        import pandas as pd

        rows = [
            {
                "sigma_deg": p.sigma_deg,
                "stable": p.stable,
                **c.__dict__,
                "disk_margin": p.disk_margin,
                "disk_margin_note": p.disk_margin_note,
            }
            for p in self.points
            for c in p.channels
        ]
        return pd.DataFrame(rows).astype(
            {k: float for k in ChannelMargins.__dataclass_fields__ if k != "channel"}
        )

    def as_dict(self) -> dict:
        return {
            "controller": self.controller,
            "actuator_bandwidth_rad_s": self.actuator_bandwidth_rad_s,
            "notes": list(self.notes),
            "time_s": self.time_s,
            "worst": self.worst(),
            "points": [
                {
                    "sigma_deg": p.sigma_deg,
                    "stable": p.stable,
                    "disk_margin": p.disk_margin,
                    "disk_gain_margin_db": p.disk_gain_margin_db,
                    "disk_phase_margin_deg": p.disk_phase_margin_deg,
                    "disk_margin_note": p.disk_margin_note,
                    "channels": [c.__dict__ for c in p.channels],
                }
                for p in self.points
            ],
        }


def loop_matrices(nominal, sweep_deg: float, attitude_deg=None):
    """Open-loop plant from the moment command to the design state, actuators included.

    Parameters
    ----------
    nominal : VehicleModel
        The model linearised (a controller's nominal one).
    sweep_deg : float
        Frozen sweep [deg].
    attitude_deg : array_like, optional
        Operating attitude [deg] (default that of the design).

    Returns
    -------
    A, B, C, Bd : ndarray
        States ``[Omega, omega, delta_2, d delta_2/dt, xi]`` (15), input u (3),
        output ``[e1; e2; xi]`` (9) about the trim (constant command), and the
        input matrix of the moment disturbance d (which, unlike u, bypasses the actuators).
    """
    tr = trim(nominal, sweep_deg, attitude_deg)
    Ap, Bv = jacobians(nominal, tr, actuators=True)
    A = np.zeros((15, 15))
    A[:12, :12] = Ap
    A[12:, :3] = np.eye(3)
    B = np.zeros((15, 3))
    B[:12] = Bv[:, :3]
    C = np.zeros((9, 15))
    C[:3, :3] = np.eye(3)
    C[3:6, 3:6] = R_matrix(tr.attitude)
    C[6:, 12:] = np.eye(3)
    Bd = np.zeros((15, 3))
    Bd[:12] = Bv[:, 3:]
    return A, B, C, Bd


def _loop_response(A, B, C, Bd, K) -> control.StateSpace:
    """Closed loop d -> -u (input complementary sensitivity, all loops closed)."""
    Acl = A + B @ K @ C
    return control.ss(Acl, Bd, -K @ C, 0)


def _command_response(A, B, C, K) -> control.StateSpace:
    """Closed loop Omega_c -> Omega: the command enters e1 (-I), e2 (-s I) and xi (-I)."""
    Acl = A + B @ K @ C
    B0 = -B @ K[:, :3]
    B0[12:] -= np.eye(3)
    B1 = -B @ K[:, 3:6]
    Cq = np.zeros((3, 15))
    Cq[:, :3] = np.eye(3)
    # s * Cq (sI - Acl)^-1 B1 = Cq Acl (sI - Acl)^-1 B1 + Cq B1
    return control.parallel(control.ss(Acl, B0, Cq, 0), control.ss(Acl, B1, Cq @ Acl, Cq @ B1))


def _channel(A, B, C, K, i, T, Tu, actuator_bw) -> ChannelMargins:
    others = [j for j in range(3) if j != i]
    Ai = A + B[:, others] @ K[others, :] @ C
    return channel_margins(
        CHANNELS[i], control.ss(Ai, B[:, [i]], -K[[i], :] @ C, 0), T[i, i], Tu[i, i], actuator_bw
    )


def _bandwidth(system) -> float | None:
    """python-control's -3 dB bandwidth [rad/s]; None where it has none it can find (its root
    search brackets no crossing: a response that never falls 3 dB below its DC gain, or an
    unstable loop's)."""
    try:
        return _finite(np.squeeze(control.bandwidth(system)))
    except ValueError:
        return None


def channel_margins(channel: str, loop, command, to_command, actuator_bw: float) -> ChannelMargins:
    """The margins and bandwidths of one SISO loop broken at one plant input.

    Parameters
    ----------
    channel : str
        ``"roll"``, ``"pitch"`` or ``"yaw"``.
    loop : control.StateSpace
        The loop at that input, the other two channels closed.
    command, to_command : control.StateSpace
        The closed-loop command response and the disturbance-to-moment-command map of the channel
        (their -3 dB frequencies are the command and loop bandwidths).
    actuator_bw : float
        Actuator bandwidth [rad/s] the bandwidths are divided by.

    Returns
    -------
    ChannelMargins
        Every crossing considered: the smallest upward and downward gain margins, the phase margin
        at the crossover that gives the smallest, the smallest delay margin, the highest crossover.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _, wpc, wgc, _ = (
            np.atleast_1d(np.asarray(v, dtype=float))
            for v in control.stability_margins(loop, returnall=True)
        )
        bw, bw_loop = _bandwidth(command), _bandwidth(to_command)
    up = [(g, w) for g, w in zip(gm, wpc) if np.isfinite(g) and g > 1.0]
    down = [(g, w) for g, w in zip(gm, wpc) if np.isfinite(g) and 0.0 < g < 1.0]
    g_up = min(up) if up else None
    g_down = max(down) if down else None
    crossings = [(p, w) for p, w in zip(pm, wgc) if np.isfinite(p) and np.isfinite(w) and w > 0]
    pm_min = min(crossings) if crossings else None
    delays = [p * DEG / w for p, w in crossings if p > 0]
    return ChannelMargins(
        channel,
        gain_margin_db=20 * math.log10(g_up[0]) if g_up else None,
        gain_reduction_margin_db=20 * math.log10(g_down[0]) if g_down else None,
        phase_margin_deg=float(pm_min[0]) if pm_min else None,
        delay_margin_s=float(min(delays)) if delays else None,
        crossover_rad_s=float(max(w for _, w in crossings)) if crossings else None,
        phase_crossover_rad_s=float(g_up[1]) if g_up else None,
        loop_bandwidth_rad_s=bw_loop,
        loop_bandwidth_ratio=bw_loop / actuator_bw if bw_loop is not None else None,
        command_bandwidth_rad_s=bw,
        command_bandwidth_ratio=bw / actuator_bw if bw is not None else None,
    )


def disk_margins(A, B, C, K, omega) -> tuple[float | None, float | None, float | None, str | None]:
    """Balanced MIMO disk margin of the loop ``-K C (sI - A)^-1 B`` broken at all inputs at once.

    ``K`` is the flown gain, ``du = +K C x`` (the workbench's sign; python-control's gain for
    ``u = -K x`` is ``-K``).

    Returns
    -------
    alpha, gain_db, phase_deg : float or None
        python-control ``disk_margins`` (skew 0) over ``omega`` [rad/s]; None where the margin is
        infinite or was not computed.
    note : str or None
        ``None`` when computed; otherwise ``"not computed: <reason>"`` (the error python-control or
        slycot raised). A margin that was not computed is never reported as a number.
    """
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            dm, dgm, dpm = control.disk_margins(control.ss(A, B, -K @ C, 0), omega, skew=0.0)
    except (
        ImportError,
        ValueError,
        np.linalg.LinAlgError,
    ) as exc:  # ControlSlycot is an ImportError
        return None, None, None, f"not computed: {type(exc).__name__}: {exc}"
    alpha, gain_db, phase_deg = (_finite(np.squeeze(v)) for v in (dm, dgm, dpm))
    return alpha, gain_db, phase_deg, None


def linear_margins(
    nominal,
    table: ScheduleTable,
    sweeps_deg,
    *,
    attitude_deg=(0.0, 10.15, 0.0),
    controller: str = "",
    omega=None,
) -> MarginStudy:
    """Margins and bandwidth of a scheduled gain table on a sweep grid (actuators in the loop).

    Parameters
    ----------
    nominal : VehicleModel
        The model linearised (the controller's nominal one).
    table : lpv.controllers.schedule.ScheduleTable
        The schedule (a scheduled controller's ``pack()``), its gains flown as ``du = +K v``
        (python-control's gain is ``-K``).
    sweeps_deg : sequence of float
        Frozen sweeps [deg].
    attitude_deg : sequence of 3
        Operating attitude [deg].
    controller : str
        Name for the report.
    omega : array_like, optional
        Frequency grid of the disk margins [rad/s] (default 1e-2..1e3, 600 points).

    Returns
    -------
    MarginStudy
        The margins at every sweep, the actuator bandwidth and notes.
    """
    start = time.perf_counter()
    sig = np.atleast_1d(np.asarray(sweeps_deg, dtype=float))
    if sig.size == 0 or not np.all(np.isfinite(sig)):
        raise ConfigError("sweeps_deg", "needs at least one finite sweep [deg]", sweeps_deg)
    actuator_bw = 2.0 * np.pi * float(nominal.actuator_freq_hz)  # [rad/s]
    omega = np.logspace(-2, 3, 600) if omega is None else np.asarray(omega, dtype=float)
    notes = []
    att = np.asarray(attitude_deg, dtype=float)
    points = []
    for s in sig:
        A, B, C, Bd = loop_matrices(nominal, s, att)
        K = scheduled_gain(s * DEG, table)
        stable = bool(np.max(np.linalg.eigvals(A + B @ K @ C).real) < 0)
        T, Tu = _command_response(A, B, C, K), _loop_response(A, B, C, Bd, K)
        chans = tuple(_channel(A, B, C, K, i, T, Tu, actuator_bw) for i in range(3))
        dm, dgm, dpm, disk_note = disk_margins(A, B, C, K, omega)
        if disk_note is not None:
            notes.append(f"disk margin at {s:g} deg {disk_note}")
        points.append(PointMargins(float(s), stable, chans, dm, dgm, dpm, disk_note))
    return MarginStudy(
        controller, tuple(points), actuator_bw, tuple(notes), time.perf_counter() - start
    )


def surface_moment_output(A, Bd) -> np.ndarray:
    """Output matrix of the surface moment ``M = g delta_2`` [N m].

    On the states of :func:`loop_matrices`.

    In the body-rate rows the surfaces enter as ``J^-1 g delta_2`` and a plant-input moment as
    ``J^-1 d``; so ``M = (J^-1)^-1 (J^-1 g) delta_2``, both factors read from the linearisation.

    Parameters
    ----------
    A : ndarray
        State matrix of :func:`loop_matrices`.
    Bd : ndarray
        Its disturbance input matrix.

    Returns
    -------
    numpy.ndarray
        Shape (3, 15): the surface moment [N m] from the states.
    """
    C_M = np.zeros((3, A.shape[0]))
    C_M[:, 6:9] = np.linalg.solve(Bd[3:6], A[3:6, 6:9])
    return C_M


def moment_input_sensitivities(
    nominal,
    controller,
    sweep_deg: float,
    omega,
    *,
    attitude_deg=(0.0, 10.15, 0.0),
    delay_s: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Linear moment-input sensitivity ``S_i`` and complementary sensitivity ``T_i`` per channel:
    the loop broken at the rigid body's moment input, after the actuators.

    Parameters
    ----------
    nominal : VehicleModel
        The model linearised (actuators included).
    controller : Controller or lpv.controllers.schedule.ScheduleTable
        A controller linear at a frozen sweep (its
        :meth:`~nonlinear.controllers.base.Controller.frozen_controller`, states included), or a
        schedule (its static gain).
    sweep_deg : float
        Frozen sweep [deg].
    omega : array_like
        Frequencies [rad/s], shape (n,) or (3, n) (one row per channel).
    attitude_deg : sequence of 3
        Operating attitude [deg].
    delay_s : float, optional
        Sensor-to-command delay ``tau`` [s], in [0, 1]: the controller reads the states ``tau``
        earlier, ``u = K(s) C x(t - tau)``. Exact (no Pade approximation): the loop is evaluated
        as ``Cm (j w I - A - e^(-j w tau) B K(j w) C)^-1 Bd`` at each frequency.

    Returns
    -------
    S, T : ndarray of complex, shape (3, n)
        ``S_i(j w) = 1 + G_ii(j w)``, ``T_i(j w) = -G_ii(j w)`` with ``G`` the closed loop from the
        plant-input moment ``d`` to the surface moment ``M`` (python-control frequency response
        without delay).

    Raises
    ------
    ConfigError
        For a frequency that is not positive and finite, or a delay outside [0, 1] s.
    """
    w = np.asarray(omega, dtype=float)
    rows = np.broadcast_to(w, (3, w.shape[-1]))
    if rows.size == 0 or np.any(rows <= 0) or not np.all(np.isfinite(rows)):
        raise ConfigError("omega", "must be positive finite frequencies [rad/s]", omega)
    if not (isinstance(delay_s, (int, float)) and math.isfinite(delay_s) and 0.0 <= delay_s <= 1.0):
        raise ConfigError("delay_s", "must be in [0, 1] s", delay_s)
    A, B, C, Bd = loop_matrices(nominal, float(sweep_deg), np.asarray(attitude_deg, dtype=float))
    if isinstance(controller, Controller):
        Ak, Bk, Ck, K = controller.frozen_controller(sweep_deg)
    else:
        K = scheduled_gain(float(sweep_deg) * DEG, controller)
        Ak, Bk, Ck = np.zeros((0, 0)), np.zeros((0, K.shape[1])), np.zeros((K.shape[0], 0))
    Cm = surface_moment_output(A, Bd)
    G = np.empty((3, rows.shape[1]), dtype=complex)
    nk = Ak.shape[0]
    if delay_s == 0.0:
        if nk == 0:
            closed = control.ss(A + B @ K @ C, Bd, Cm, 0)
        else:  # states [x; x_k]: u = C_k x_k + D_k C x, x_k' = A_k x_k + B_k C x
            closed = control.ss(
                np.block([[A + B @ K @ C, B @ Ck], [Bk @ C, Ak]]),
                np.vstack([Bd, np.zeros((nk, 3))]),
                np.hstack([Cm, np.zeros((3, nk))]),
                0,
            )
        for i in range(3):
            G[i] = np.reshape(
                closed[i, i](1j * rows[i]), -1
            )  # evaluated at exactly these frequencies
        return 1.0 + G, -G
    eye, eye_k = np.eye(A.shape[0]), np.eye(nk)
    for i in range(3):
        for k, w in enumerate(rows[i]):
            Kw = K if nk == 0 else K + Ck @ np.linalg.solve(1j * w * eye_k - Ak, Bk)
            x = np.linalg.solve(
                1j * w * eye - A - np.exp(-1j * w * delay_s) * (B @ Kw @ C), Bd[:, i]
            )
            G[i, k] = Cm[i] @ x
    return 1.0 + G, -G


#: the earlier name of :func:`moment_input_sensitivities`
input_sensitivities = moment_input_sensitivities
