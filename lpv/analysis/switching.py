"""Switching certificates of the regional design (ref [9]): dwell time against the sweep's switches.

Hard switching between regions ``i -> j`` with Lyapunov functions ``V_i = x^T P_i x`` that decay
as ``dV_i/dt <= -2 lambda_i V_i`` inside their regions: at a switch ``V_j <= mu V_i`` with
``mu = max over allowed switches of lambda_max(P_j P_i^-1)`` (computed as the largest
eigenvalue of ``L_i^-1 P_j L_i^-T``, ``P_i = L_i L_i^T``), so the switched loop is stable
(``d = 0``) when consecutive switches are at least the dwell time
``tau = ln(mu) / (2 lambda)`` apart, ``lambda = min_i lambda_i`` (``tau = 0`` when
``mu <= 1``). The design gives ``P_i = X_i^-1`` and the certified ``lambda``; here
``lambda_i`` is also recomputed with NumPy at the region's grid points, frozen and with the
plant's sweep-rate term at ``+-nu`` (:mod:`lpv.gridded_build`).

The sweep's own switching: the sweep mechanism (second order, the model's ``W1``, ``Z1``)
driven by the guidance sweep command (:func:`nonlinear.reference.sweep_command`) is integrated
and the times at which the sweep crosses a region boundary are the switches. Blended switching
(the overlap bands) is not covered by the dwell time; the rate-bounded analysis of the blended
schedule (:mod:`lpv.analysis.rate_bounded`) answers that case.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from nonlinear import layout as L
from nonlinear.reference import Reference, sweep_command
from nonlinear.vehicle import DEG, VehicleModel
from safeio.errors import ConfigError

__all__ = [
    "DwellCertificate",
    "SweepSwitches",
    "adjacent_switches",
    "dwell_time",
    "lyapunov_decay",
    "regional_certificate",
    "sweep_switches",
]


@dataclass(frozen=True)
class DwellCertificate:
    """Minimum dwell time of a switched system with one quadratic Lyapunov function per mode.

    Attributes
    ----------
    mu : float
        ``max lambda_max(P_j P_i^-1)`` over the allowed switches.
    worst_switch : (int, int)
        The switch ``i -> j`` that sets ``mu``.
    mu_by_switch : tuple of ((int, int), float)
    decay : float
        ``lambda = min_i lambda_i`` [1/s].
    decays : tuple of float
        ``lambda_i`` per mode [1/s].
    dwell_time_s : float
        ``ln(mu) / (2 lambda)`` [s] (0 when ``mu <= 1``, ``inf`` when ``lambda <= 0``).
    """

    mu: float
    worst_switch: tuple[int, int]
    mu_by_switch: tuple[tuple[tuple[int, int], float], ...]
    decay: float
    decays: tuple[float, ...]
    dwell_time_s: float

    def as_dict(self) -> dict:
        return {
            "mu": self.mu,
            "worst_switch": list(self.worst_switch),
            "decay": self.decay,
            "decays": list(self.decays),
            "dwell_time_s": self.dwell_time_s if math.isfinite(self.dwell_time_s) else None,
            "mu_by_switch": [{"from": i, "to": j, "mu": m} for (i, j), m in self.mu_by_switch],
        }


def adjacent_switches(n_modes: int) -> tuple[tuple[int, int], ...]:
    """Switches between neighbouring regions, both ways.

    Parameters
    ----------
    n_modes : int
        Number of regions.

    Returns
    -------
    tuple of (int, int)
        The pairs ``(i, i + 1)`` and ``(i + 1, i)``.
    """
    return tuple((i, j) for i in range(n_modes) for j in (i - 1, i + 1) if 0 <= j < n_modes)


def _check_spd(name, P):
    P = np.asarray(P, dtype=float)
    if P.ndim != 2 or P.shape[0] != P.shape[1] or not np.all(np.isfinite(P)):
        raise ConfigError(name, "must be a finite square matrix", P.shape)
    P = 0.5 * (P + P.T)
    if np.linalg.eigvalsh(P)[0] <= 0:
        raise ConfigError(name, "must be positive definite", float(np.linalg.eigvalsh(P)[0]))
    return P


def dwell_time(P, decays, switches=None) -> DwellCertificate:
    """Dwell time ``ln(mu) / (2 lambda)`` of modes with Lyapunov functions ``V_i = x^T P_i x``.

    Each decays as ``dV_i/dt <= -2 lambda_i V_i``.

    Parameters
    ----------
    P : sequence of ndarray
        Positive definite ``P_i``, one per mode, same size.
    decays : sequence of float
        ``lambda_i`` [1/s].
    switches : sequence of (int, int), optional
        Allowed switches ``i -> j`` (default :func:`adjacent_switches`).

    Returns
    -------
    DwellCertificate
        The dwell time [s], mu, the decays and the worst switch.
    """
    Ps = [_check_spd(f"P[{i}]", Pi) for i, Pi in enumerate(P)]
    if len(Ps) < 2 or len({Pi.shape for Pi in Ps}) != 1:
        raise ConfigError("P", "needs at least two matrices of one size", [Pi.shape for Pi in Ps])
    lam = np.asarray(decays, dtype=float).ravel()
    if lam.size != len(Ps) or not np.all(np.isfinite(lam)):
        raise ConfigError("decays", f"must be {len(Ps)} finite decay rates [1/s]", decays)
    switches = (
        adjacent_switches(len(Ps))
        if switches is None
        else tuple((int(i), int(j)) for i, j in switches)
    )
    if not switches or any(
        not (0 <= i < len(Ps) and 0 <= j < len(Ps)) or i == j for i, j in switches
    ):
        raise ConfigError(
            "switches", f"must be pairs of distinct modes in 0..{len(Ps) - 1}", switches
        )
    mus = []
    for i, j in switches:
        Li = np.linalg.cholesky(Ps[i])
        M = np.linalg.solve(Li, np.linalg.solve(Li, Ps[j]).T)  # L_i^-1 P_j L_i^-T
        mus.append(((i, j), float(np.linalg.eigvalsh(0.5 * (M + M.T))[-1])))
    worst = max(mus, key=lambda m: m[1])
    decay = float(np.min(lam))
    if worst[1] <= 1.0:
        tau = 0.0
    elif decay <= 0.0:
        tau = math.inf
    else:
        tau = math.log(worst[1]) / (2.0 * decay)
    return DwellCertificate(worst[1], worst[0], tuple(mus), decay, tuple(lam.tolist()), tau)


def lyapunov_decay(P, A_list) -> float:
    """Largest ``lambda`` with ``A^T P + P A <= -2 lambda P`` for every ``A`` of ``A_list`` [1/s].

    Parameters
    ----------
    P : ndarray
        Positive definite Lyapunov matrix.
    A_list : sequence of ndarray
        Closed-loop matrices.

    Returns
    -------
    float
        The decay rate [1/s] (negative when some A grows in P's norm).
    """
    P = _check_spd("P", P)
    L_ = np.linalg.cholesky(P)
    worst = -math.inf
    for A in A_list:
        Q = A.T @ P + P @ A
        M = np.linalg.solve(L_, np.linalg.solve(L_, Q).T)
        worst = max(worst, float(np.linalg.eigvalsh(0.5 * (M + M.T))[-1]))
    return -0.5 * worst


def regional_certificate(design, *, nominal=None, rate_bound_deg_s: float = 0.0) -> dict:
    """Dwell-time certificates of a :class:`lpv.synthesis.regional.RegionalDesign`.

    Every region of the design must be certified.

    Returns the design's ``P_i``-based certificate three ways: with the certified decay of the
    design, with ``lambda_i`` recomputed at the region's frozen grid points, and (given
    ``nominal`` and a rate bound) with the sweep-rate term at ``+-nu``.

    Parameters
    ----------
    design : RegionalDesign
        A design with every region certified.
    nominal : VehicleModel, optional
        The model, for the sweep-rate term.
    rate_bound_deg_s : float, optional
        Bound nu on the sweep rate [deg/s].

    Returns
    -------
    dict
        The certificates (dwell time, mu, decays), each as a dict.
    """
    if not design.certified:
        raise ConfigError(
            "design", "every region must be certified (each needs its X_i)", design.certified
        )
    P = [np.linalg.inv(0.5 * (r.synthesis.X + r.synthesis.X.T)) for r in design.regions]
    loops = [[dp.A + dp.B @ r.synthesis.K for dp in r.points] for r in design.regions]
    certified = dwell_time(P, [design.spec.lmi.decay] * len(P))
    frozen = dwell_time(P, [lyapunov_decay(Pi, A) for Pi, A in zip(P, loops)])
    out = {
        "regions": len(P),
        "certified_decay": design.spec.lmi.decay,
        "with_certified_decay": certified.as_dict(),
        "with_frozen_decay": frozen.as_dict(),
        "rate_bound_deg_s": rate_bound_deg_s,
    }
    if nominal is not None and rate_bound_deg_s > 0:
        from lpv.gridded_build import rate_jacobian
        from nonlinear.plant import R_matrix

        moving = []
        for r, Pi, A_reg in zip(design.regions, P, loops):
            vertices = []
            for dp, A in zip(r.points, A_reg):
                A1, _ = rate_jacobian(nominal, dp.trim)
                T = np.eye(6)
                T[3:, 3:] = R_matrix(dp.trim.attitude)
                full = np.zeros_like(A)
                full[:6, :6] = T @ A1 @ np.linalg.inv(T) * (rate_bound_deg_s * DEG)
                vertices += [A + full, A - full]
            moving.append(lyapunov_decay(Pi, vertices))
        out["with_rate_terms"] = dwell_time(P, moving).as_dict()
    return out


@dataclass(frozen=True)
class SweepSwitches:
    """The sweep of one manoeuvre and the times it crosses the region boundaries.

    Attributes
    ----------
    duration_s : float
        Duration of the sweep command.
    switch_times_s : tuple of float
        Every boundary crossing, in time order [s].
    intervals_s : tuple of float
        Times between consecutive switches [s].
    min_interval_s : float or None
        Shortest of them (None with fewer than two switches).
    peak_rate_deg_s : float
        Largest ``|sigma_dot|`` of the sweep [deg/s].
    crossed_deg : tuple of float
        The boundary crossed at each switch [deg].
    """

    duration_s: float
    switch_times_s: tuple[float, ...]
    crossed_deg: tuple[float, ...]
    intervals_s: tuple[float, ...]
    min_interval_s: float | None
    peak_rate_deg_s: float

    def as_dict(self) -> dict:
        return {
            "duration_s": self.duration_s,
            "switch_times_s": list(self.switch_times_s),
            "crossed_deg": list(self.crossed_deg),
            "intervals_s": list(self.intervals_s),
            "min_interval_s": self.min_interval_s,
            "peak_rate_deg_s": self.peak_rate_deg_s,
        }


#: sweep trajectories kept by :func:`_sweep_trajectory` in one process (every schedule of a
#: sweep-rate study flies the same few manoeuvres)
_TRAJECTORIES_KEPT = 64


@lru_cache(maxsize=_TRAJECTORIES_KEPT)
def _sweep_trajectory(w1, z1, start_deg, end_deg, duration_s, settle_s, step_s):
    """Times [s], sweep [rad] and sweep rate [rad/s] of the mechanism (natural frequency ``w1``
    [rad/s], damping ``z1``) from rest at ``start_deg``, following the sweep command, by RK4 of
    step ``step_s`` [s] over ``duration_s + settle_s``; read-only arrays, kept per process.

    The two states are integrated as Python floats, operation for operation the arithmetic of
    RK4 on the state as a two-entry array (each entry's products and sums in the same order).
    """
    r = Reference(
        sweep_start_deg=start_deg,
        sweep_end_deg=end_deg,
        sweep_t0_s=0.0,
        sweep_duration_s=duration_s,
    ).pack()
    n = math.ceil((duration_s + settle_s) / step_s)
    t = np.arange(n + 1) * step_s
    sig, rate = np.empty(n + 1), np.empty(n + 1)
    stiffness, damping = w1 * w1, 2.0 * z1 * w1
    half, sixth = step_s / 2, step_s / 6
    x0, x1 = start_deg * DEG, 0.0
    for k in range(n):
        sig[k], rate[k] = x0, x1
        tk = float(t[k])
        command = sweep_command(tk, r)[0]
        a0, a1 = x1, stiffness * (command - x0) - damping * x1
        y0, y1 = x0 + half * a0, x1 + half * a1
        command = sweep_command(tk + half, r)[0]
        b0, b1 = y1, stiffness * (command - y0) - damping * y1
        y0, y1 = x0 + half * b0, x1 + half * b1
        c0, c1 = y1, stiffness * (command - y0) - damping * y1
        y0, y1 = x0 + step_s * c0, x1 + step_s * c1
        command = sweep_command(tk + step_s, r)[0]
        d0, d1 = y1, stiffness * (command - y0) - damping * y1
        x0 = x0 + sixth * (a0 + 2 * b0 + 2 * c0 + d0)
        x1 = x1 + sixth * (a1 + 2 * b1 + 2 * c1 + d1)
    sig[n], rate[n] = x0, x1
    for a in (t, sig, rate):
        a.setflags(write=False)
    return t, sig, rate


def sweep_switches(
    boundaries_deg,
    *,
    nominal: VehicleModel | None = None,
    start_deg: float = 10.0,
    end_deg: float = 20.0,
    duration_s: float = 10.0,
    settle_s: float = 10.0,
    step_s: float = 1e-3,
    hysteresis_deg: float = 1e-3,
) -> SweepSwitches:
    """Boundary crossings of the sweep mechanism following a sweep command.

    The mechanism starts from rest at ``start_deg``.

    Parameters
    ----------
    boundaries_deg : sequence of float
        Region boundaries [deg].
    nominal : VehicleModel, optional
        Supplies the sweep mechanism (``sweep_freq_hz``, ``sweep_damping``; default model).
    start_deg, end_deg, duration_s : float
        The sweep command (the guidance manoeuvre from t = 0).
    settle_s : float
        Time simulated after the command ends [s].
    step_s : float
        RK4 step [s].
    hysteresis_deg : float
        A switch to the other side of a boundary ``b`` is counted once the sweep is past
        ``b +- hysteresis_deg`` [deg]: a sweep that ends on a boundary then settles onto it without
        counting every rounding-level oscillation as a switch.

    Returns
    -------
    SweepSwitches
        The crossings and their intervals.
    """
    model = VehicleModel() if nominal is None else nominal
    p = model.pack()
    command = Reference(
        sweep_start_deg=start_deg,
        sweep_end_deg=end_deg,
        sweep_t0_s=0.0,
        sweep_duration_s=duration_s,
    )  # checked here: the kept trajectories are keyed on valid numbers
    t, sig, rate = _sweep_trajectory(
        float(p[L.P_W1]),
        float(p[L.P_Z1]),
        command.sweep_start_deg,
        command.sweep_end_deg,
        command.sweep_duration_s,
        float(settle_s),
        float(step_s),
    )
    sig_deg = sig / DEG
    events = []
    hyst = float(hysteresis_deg)
    if not (math.isfinite(hyst) and hyst >= 0):
        raise ConfigError("hysteresis_deg", "must be finite and >= 0 [deg]", hysteresis_deg)
    for b in np.asarray(boundaries_deg, dtype=float).ravel():
        upper = bool(sig_deg[0] >= b)  # the schedule's rule: sigma >= b is the upper region
        last = 0  # the latest step across b itself
        for k in range(1, sig_deg.size):
            if (sig_deg[k] >= b) != (sig_deg[k - 1] >= b):
                last = k
            if (upper and sig_deg[k] < b - hyst) or (not upper and sig_deg[k] >= b + hyst):
                upper = not upper
                frac = (
                    (b - sig_deg[last - 1]) / (sig_deg[last] - sig_deg[last - 1]) if last else 0.0
                )
                events.append((float(t[max(last - 1, 0)] + frac * step_s), float(b)))
    events.sort()
    times = tuple(e[0] for e in events)
    intervals = tuple(float(v) for v in np.diff(times))
    return SweepSwitches(
        float(duration_s),
        times,
        tuple(e[1] for e in events),
        intervals,
        min(intervals) if intervals else None,
        float(np.max(np.abs(rate)) / DEG),
    )
