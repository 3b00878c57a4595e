"""Trim and linearisation of the nonlinear vehicle at frozen sweep (ref [9], step 1).

The method: :ref:`baselines-ref9-linearisation`.

Everything here evaluates :func:`nonlinear.plant.plant_rhs` and
:func:`nonlinear.plant.allocate` - the compiled functions the simulator
integrates - so the linear and the nonlinear worlds cannot drift apart.

Operating point at frozen sweep ``sigma``: sweep state ``delta_1 = sigma``,
``d delta_1/dt = 0``, sweep command ``delta_1c = sigma``; attitude
``Omega*`` (a design choice, default the paper's flight condition
(0, 10.15, 0) deg, alpha = 10.15 deg), ``omega* = 0``. The input is the
commanded total moment ``u`` [N m], turned into surface commands by the
model's own ``g^-1`` exactly as in the simulator, and the disturbance ``d``
[N m] is the model's own disturbance term made a constant
(:data:`CONSTANT_DISTURBANCE`, :func:`linearised_model`), so ``B_w`` too comes
from ``plant_rhs``.

Two plants:

* the *rigid-body* plant (``actuators=False``): the surfaces follow their
  command (the model's ideal-actuator switch), states ``[Omega, omega]``;
* the *full* plant (``actuators=True``): with the 25 Hz surface actuators,
  states ``[Omega, omega, delta_2, d delta_2/dt]`` (for margins and bandwidth).

Trim: ``u_trim`` with ``d omega/dt = 0`` at the operating point, by Newton's
method on ``u`` (numerical Jacobian). Jacobians: central differences with step
``h_j = eps^(1/3) max(|x_j|, s_j)`` (``s_j`` a typical size: 1 rad, 1 rad/s,
100 N m): truncation error ``O(h^2)`` and rounding ``O(eps/h)`` balance at
``h ~ eps^(1/3)``, relative error about ``eps^(2/3) ~ 4e-11``.

python-control (2-3 s to import) is imported only by the functions that
return its systems, so that a controller read from the design cache
(:mod:`lpv.cache`) does not pay for it.

Design model (ref [9] reading): state ``x = [e1; e2; xi]`` with
``e1 = Omega - Omega_c``, ``e2 = R(Omega) omega - dOmega_c``,
``xi = integral of e1`` (for zero steady error against the morphing
moments), input ``u - u_trim``, disturbance ``d``, performance output
``z = [W_e e1; W_u (u - u_trim)]``. About ``omega* = 0`` with a constant command,
``[e1; e2] = T [dOmega; domega]`` with ``T = diag(I, R(Omega*))``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from lpv.specs import Weights
from nonlinear import layout as L
from nonlinear.plant import R_matrix, allocate, plant_rhs
from nonlinear.reference import SWEEP_LIMITS_DEG, check_sweep_deg
from nonlinear.vehicle import DEG, VehicleModel
from safeio.errors import ConfigError

if TYPE_CHECKING:
    import control

__all__ = [
    "CONSTANT_DISTURBANCE",
    "DEFAULT_ATTITUDE_DEG",
    "DESIGN_STATES",
    "SWEEP_LIMITS_DEG",
    "DesignPoint",
    "Trim",
    "Weights",
    "as_nlsys",
    "central_jacobian",
    "central_steps",
    "design_point",
    "jacobians",
    "linearised_model",
    "plant_ss",
    "trim",
]

RIGID_STATES = L.STATE_NAMES[:6]
FULL_STATES = RIGID_STATES + L.STATE_NAMES[8:14]
INPUTS = ("u_x", "u_y", "u_z", "d_x", "d_y", "d_z")
_CH = ("gamma", "phi", "psi")
DESIGN_STATES = (
    tuple(f"e1_{c}" for c in _CH) + tuple(f"e2_{c}" for c in _CH) + tuple(f"xi_{c}" for c in _CH)
)
DESIGN_OUTPUTS = tuple(f"z_e_{c}" for c in _CH) + ("z_u_x", "z_u_y", "z_u_z")
DEFAULT_ATTITUDE_DEG = (0.0, 10.15, 0.0)

_EPS13 = np.finfo(float).eps ** (1.0 / 3.0)


def central_steps(x0, typical: float):
    """The central-difference steps about ``x0``: ``h_j = eps^(1/3) max(|x0_j|, typical)``.

    Parameters
    ----------
    x0 : ndarray
        The point differentiated about (any unit; ``typical`` in the same).
    typical : float
        A typical size of the entries (1 rad, 1 rad/s, 100 N m), the least step's scale.

    Yields
    ------
    j : int
        Index of the entry stepped.
    h : float
        Its step, in the unit of ``x0``.
    xp, xm : ndarray
        ``x0`` with entry ``j`` increased and decreased by ``h`` (fresh copies).
    """
    for j in range(x0.size):
        h = _EPS13 * max(abs(x0[j]), typical)
        xp, xm = x0.copy(), x0.copy()
        xp[j] += h
        xm[j] -= h
        yield j, h, xp, xm


def central_jacobian(f, x0, typical: float) -> np.ndarray:
    """``d f / d x`` at ``x0`` by central differences with the steps of :func:`central_steps`.

    Parameters
    ----------
    f : callable
        ``f(x) -> ndarray`` of shape (m,).
    x0 : ndarray
        The point, shape (n,).
    typical : float
        A typical size of the entries of ``x0``, in their unit.

    Returns
    -------
    ndarray
        Shape (m, n): column ``j`` is ``(f(x0 + h_j e_j) - f(x0 - h_j e_j)) / (2 h_j)``.
    """
    columns = [(f(xp) - f(xm)) / (2 * h) for _, h, xp, xm in central_steps(x0, typical)]
    return np.stack(columns, axis=1)


#: What the linearisation changes in the vehicle model, as VehicleModel field values. With frequency
#: 0, phase pi/2 (sin(pi/2) is exactly 1) and no unsteady morphing term, the vehicle's disturbance
#: ``d_i = d_amplitude_i sin(d_freq_i t + d_phase_i) + K_us (d delta_1/dt) us_direction_i`` is the
#: constant ``d_amplitude_i``: the amplitudes are the disturbance input d [N m] of the linear model,
#: zero at the operating point.
CONSTANT_DISTURBANCE = {
    "disturbance": True,
    "d_amplitude": (0.0, 0.0, 0.0),
    "d_freq": (0.0, 0.0, 0.0),
    "d_phase": (0.5 * math.pi,) * 3,
    "K_us": 0.0,
}


def linearised_model(nominal: VehicleModel, *, actuators: bool) -> VehicleModel:
    """The model that is trimmed and linearised: ``nominal`` with :data:`CONSTANT_DISTURBANCE`.

    ``actuators=False`` makes the surfaces follow their command (the rigid-body plant);
    ``True`` keeps the surface actuators (the full plant).

    Parameters
    ----------
    nominal : VehicleModel
        The model to linearise.
    actuators : bool
        Keep the surface actuators (True) or make the surfaces follow their command.

    Returns
    -------
    VehicleModel
        A copy of ``nominal`` with the constant disturbance.
    """
    return nominal.replace(**CONSTANT_DISTURBANCE, actuators=actuators)


@functools.lru_cache(maxsize=64)
def _linearised_values(nominal: VehicleModel, actuators: bool) -> np.ndarray:
    """The packed :func:`linearised_model`, kept per (frozen, hashable) model: a loop over sweeps
    then packs its model once."""
    return linearised_model(nominal, actuators=actuators).pack()


def _params(nominal, *, actuators: bool) -> np.ndarray:
    """The packed :func:`linearised_model` of ``nominal`` (a fresh copy the caller may change)."""
    if not isinstance(nominal, VehicleModel):
        raise ConfigError(
            "nominal", "must be a VehicleModel (nonlinear.vehicle)", type(nominal).__name__
        )
    return _linearised_values(nominal, actuators).copy()


def _check_attitude(attitude_deg, p) -> np.ndarray:
    """The attitude [deg] (default :data:`DEFAULT_ATTITUDE_DEG`) checked, returned in rad."""
    att = np.asarray(
        DEFAULT_ATTITUDE_DEG if attitude_deg is None else attitude_deg, dtype=float
    ).reshape(-1)
    if att.shape != (3,) or not np.all(np.isfinite(att)):
        raise ConfigError("attitude_deg", "must be 3 finite angles [deg]", attitude_deg)
    att = att * DEG
    if abs(att[1]) >= p[L.P_PHI_MAX]:
        raise ConfigError(
            "attitude_deg", "|pitch| must be below the gimbal-lock guard", att[1] / DEG
        )
    return att


def _rhs(xr, v, sigma, p, actuators):
    """Reduced right-hand side: state ``xr`` (rigid or full), input ``v = [u; d]``."""
    x = np.zeros(L.NX)
    x[:6] = xr[:6]
    if actuators:
        x[L.D2 : L.D2 + 6] = xr[6:12]
    x[L.D1] = sigma
    y = np.zeros(L.NY)
    y[: L.Y_OMC] = x[: L.Y_OMC]
    y[L.Y_D1C] = sigma
    p = p.copy()
    p[L.P_DAMP : L.P_DAMP + 3] = v[3:6]  # the constant disturbance's amplitudes are the input d
    d2c = allocate(y, np.ascontiguousarray(v[:3]), p)
    dx = plant_rhs(0.0, x, d2c, sigma, p)
    out = dx[:6] if not actuators else np.concatenate([dx[:6], dx[L.D2 : L.D2 + 6]])
    return out, d2c


@dataclass(frozen=True)
class Trim:
    """Trim at frozen sweep.

    Attributes
    ----------
    sigma : float
        Sweep angle [rad] (``sweep_deg`` in degrees).
    attitude : ndarray
        Omega* [rad] (``attitude_deg`` in degrees).
    u : ndarray
        Trim moment command u_trim [N m].
    surfaces : ndarray
        Surface deflections at trim [rad].
    residual : float
        max |d omega/dt| at the trim [rad/s^2].
    within_limits : bool
        Every trim deflection inside the deflection limit.
    """

    sigma: float
    attitude: np.ndarray
    u: np.ndarray
    surfaces: np.ndarray
    residual: float
    within_limits: bool

    @property
    def sweep_deg(self) -> float:
        return self.sigma / DEG

    @property
    def attitude_deg(self) -> np.ndarray:
        return self.attitude / DEG


#: most trims and linearisations kept by :func:`trim` and :func:`jacobians` in one process
MEMO_SIZE = 4096
#: the memo of :func:`trim` and :func:`jacobians`: pure functions of the packed model, the sweep
#: and the operating point, asked for again by every design and verification on the same grid
#: (a tuning family's members, the margins and bandwidth studies). Its arrays are read-only.
_MEMO: dict = {}


def _remember(key, value) -> None:
    """Keep ``value`` under ``key``, the oldest entry dropped once :data:`MEMO_SIZE` are kept."""
    while _MEMO and len(_MEMO) >= MEMO_SIZE:
        del _MEMO[next(iter(_MEMO))]
    _MEMO[key] = value


def _read_only(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _frozen_trim(tr: Trim) -> Trim:
    for a in (tr.attitude, tr.u, tr.surfaces):
        _read_only(a)
    return tr


def trim(
    nominal, sweep_deg: float, attitude_deg=None, *, tol: float = 1e-12, max_iterations: int = 20
) -> Trim:
    """Trim moment at frozen sweep by Newton's method on ``u`` (numerical Jacobian).

    Parameters
    ----------
    nominal : VehicleModel
        The model (a controller's nominal one).
    sweep_deg : float
        Frozen sweep angle [deg], inside :data:`SWEEP_LIMITS_DEG`.
    attitude_deg : array_like, optional
        Omega* [deg] (default :data:`DEFAULT_ATTITUDE_DEG`).
    tol : float, optional
        Newton stopping tolerance on the moment residual [N m].
    max_iterations : int, optional
        Newton iterations before giving up.

    Returns
    -------
    Trim
        The trim moment, attitude and sweep.
    """
    p = _params(nominal, actuators=False)
    sigma = check_sweep_deg(sweep_deg) * DEG
    att = _check_attitude(attitude_deg, p)
    key = ("trim", p.tobytes(), sigma, att.tobytes(), tol, max_iterations)
    if key not in _MEMO:
        _remember(key, _frozen_trim(_newton_trim(p, sigma, att, tol, max_iterations)))
    return _MEMO[key]


def _newton_trim(p, sigma, att, tol, max_iterations) -> Trim:
    """:func:`trim` on packed parameters ``p``, at ``sigma`` [rad] and ``att`` [rad]."""
    xr = np.concatenate([att, np.zeros(3)])
    u = np.zeros(3)
    for _ in range(max_iterations):
        v = np.concatenate([u, np.zeros(3)])
        f, _ = _rhs(xr, v, sigma, p, False)
        if np.max(np.abs(f[3:])) <= tol:
            break

        def moment_rates(uj):
            return _rhs(xr, np.concatenate([uj, np.zeros(3)]), sigma, p, False)[0][3:]

        J = central_jacobian(moment_rates, u, 100.0)
        u = u - np.linalg.solve(J, f[3:])
    f, d2c = _rhs(xr, np.concatenate([u, np.zeros(3)]), sigma, p, False)
    return Trim(
        sigma, att, u, d2c, float(np.max(np.abs(f[3:]))), bool(np.all(np.abs(d2c) <= p[L.P_D2MAX]))
    )


def jacobians(nominal, tr: Trim, *, actuators: bool = False):
    """Central-difference Jacobians ``(A, B_uv)`` of the reduced plant at a trim.

    Parameters
    ----------
    nominal : VehicleModel
        The model linearised (a controller's nominal one).
    tr : Trim
        The trim to linearise about.
    actuators : bool, optional
        Keep the surface actuators' states (the full plant).

    Returns
    -------
    A : ndarray
        d f / d x, shape (6, 6) rigid or (12, 12) with actuators.
    Bv : ndarray
        d f / d [u; d], shape (n, 6).
    """
    p = _params(nominal, actuators=actuators)
    x0 = np.concatenate(
        [tr.attitude, np.zeros(3)] + ([tr.surfaces, np.zeros(3)] if actuators else [])
    )
    v0 = np.concatenate([tr.u, np.zeros(3)])
    key = ("jacobians", p.tobytes(), tr.sigma, x0.tobytes(), v0.tobytes(), actuators)
    if key not in _MEMO:
        A = central_jacobian(lambda x: _rhs(x, v0, tr.sigma, p, actuators)[0], x0, 1.0)
        Bv = central_jacobian(lambda v: _rhs(x0, v, tr.sigma, p, actuators)[0], v0, 100.0)
        _remember(key, (_read_only(A), _read_only(Bv)))
    return _MEMO[key]


def plant_ss(
    nominal, operating_point, *, attitude_deg=None, actuators: bool = False
) -> control.StateSpace:
    """The linearised plant as a named StateSpace: inputs ``u_*, d_*``, outputs = states.

    Parameters
    ----------
    nominal : VehicleModel
        The model linearised (a controller's nominal one).
    operating_point : float or Trim
        A frozen sweep angle [deg], trimmed at ``attitude_deg``; or a :class:`Trim` to
        linearise about.
    attitude_deg : array_like, optional
        Operating attitude Omega* [deg] of the trim, when ``operating_point`` is a sweep
        (default :data:`DEFAULT_ATTITUDE_DEG`).
    actuators : bool, optional
        Keep the surface actuators' states (the full plant).

    Returns
    -------
    lpv.named_systems.AliasedStateSpace
        The linearised plant, signals named in the paper's letters (outputs ``gamma, phi, psi``
        roll, pitch, yaw [rad] and ``p, q, r`` [rad/s]) and indexed by their aliases too
        (``P["theta", "u_y"]``, ``P["pitch", "u_pitch"]``: :mod:`lpv.named_systems`).

    Examples
    --------
    >>> from nonlinear.vehicle import VehicleModel
    >>> plant_ss(VehicleModel(), 15.0).ninputs
    6
    """
    import control

    from lpv.named_systems import aliased

    tr = (
        operating_point
        if isinstance(operating_point, Trim)
        else trim(nominal, operating_point, attitude_deg)
    )
    A, Bv = jacobians(nominal, tr, actuators=actuators)
    states = list(FULL_STATES if actuators else RIGID_STATES)
    return aliased(
        control.ss(
            A,
            Bv,
            np.eye(A.shape[0]),
            np.zeros((A.shape[0], 6)),
            states=states,
            inputs=list(INPUTS),
            outputs=states,
            name=f"vehicle_sigma_{tr.sigma / DEG:.4g}deg".replace(".", "p"),
        )
    )


def as_nlsys(nominal, sweep_deg: float, *, actuators: bool = False) -> control.NonlinearIOSystem:
    """The frozen-sweep plant as a python-control ``nlsys`` (for cross-checks with ``linearize``).

    Parameters
    ----------
    nominal : VehicleModel
        The model linearised (a controller's nominal one).
    sweep_deg : float
        Frozen sweep [deg].
    actuators : bool, optional
        Keep the surface actuators' states (the full plant).

    Returns
    -------
    control.NonlinearIOSystem
        Inputs the moment command and disturbance, outputs the states.
    """
    import control

    p = _params(nominal, actuators=actuators)
    sigma = check_sweep_deg(sweep_deg) * DEG
    states = list(FULL_STATES if actuators else RIGID_STATES)

    def update(t, x, v, params):
        return _rhs(np.asarray(x, dtype=float), np.asarray(v, dtype=float), sigma, p, actuators)[0]

    return control.nlsys(
        update,
        None,
        states=states,
        inputs=list(INPUTS),
        outputs=states,
        name=f"vehicle_nl_sigma_{sigma / DEG:.4g}deg".replace(".", "p"),
    )


@dataclass(frozen=True)
class DesignPoint:
    """The ref [9] design model at one frozen sweep.

    ``x' = A x + B (u - u_trim) + Bw d``, ``z = C x + D (u - u_trim)``, states
    :data:`DESIGN_STATES`.

    Attributes
    ----------
    trim : Trim
    A, B, Bw, C, D : ndarray
        Shapes (9, 9), (9, 3), (9, 3), (6, 9), (6, 3).
    A_plant, B_plant : ndarray
        The rigid-body Jacobians in ``[Omega, omega]`` with inputs ``[u; d]``.
    """

    trim: Trim
    A: np.ndarray
    B: np.ndarray
    Bw: np.ndarray
    C: np.ndarray
    D: np.ndarray
    A_plant: np.ndarray
    B_plant: np.ndarray

    @property
    def sigma_deg(self) -> float:
        return self.trim.sigma / DEG

    def ss(self) -> control.StateSpace:
        """Named StateSpace with inputs ``u_*`` (deviation from trim) and ``d_*``, outputs z."""
        import control

        return control.ss(
            self.A,
            np.hstack([self.B, self.Bw]),
            self.C,
            np.hstack([self.D, np.zeros((6, 3))]),
            states=list(DESIGN_STATES),
            inputs=list(INPUTS),
            outputs=list(DESIGN_OUTPUTS),
            name=f"design_sigma_{self.sigma_deg:.4g}deg".replace(".", "p"),
        )


def design_point(
    nominal, sweep_deg: float, *, weights: Weights | None = None, attitude_deg=None
) -> DesignPoint:
    """Trim, linearise and transform to the error coordinates of the ref [9] design model.

    Parameters
    ----------
    nominal : VehicleModel
        The model linearised (a controller's nominal one).
    sweep_deg : float
        Frozen sweep [deg].
    weights : Weights, optional
        Performance weights of z (default :class:`~lpv.specs.Weights`).
    attitude_deg : array_like, optional
        Operating attitude Omega* [deg] (default :data:`DEFAULT_ATTITUDE_DEG`).

    Returns
    -------
    DesignPoint
        The trim and the design model's A, B, Bw, C, D at that sweep.
    """
    weights = Weights() if weights is None else weights
    tr = trim(nominal, sweep_deg, attitude_deg)
    Ap, Bv = jacobians(nominal, tr, actuators=False)
    T = np.eye(6)
    T[3:, 3:] = R_matrix(tr.attitude)
    Ti = np.linalg.inv(T)
    Ae = T @ Ap @ Ti
    A = np.zeros((9, 9))
    A[:6, :6] = Ae
    A[6:, :3] = np.eye(3)
    B = np.zeros((9, 3))
    B[:6] = T @ Bv[:, :3]
    Bw = np.zeros((9, 3))
    Bw[:6] = T @ Bv[:, 3:]
    C = np.zeros((6, 9))
    C[:3, :3] = np.diag(weights.W_e)
    D = np.zeros((6, 3))
    D[3:] = np.diag(weights.W_u)
    return DesignPoint(tr, A, B, Bw, C, D, Ap, Bv)
