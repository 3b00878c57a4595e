"""The vehicle's output-feedback LPV attitude design (the ``lpv_of`` controller's synthesis).

The generalised plant at each design sweep ``sigma_k`` (:func:`generalized_plant_at`):

* the vehicle linearised with its 25 Hz second-order surface actuators
  (:func:`lpv.linearize.jacobians` with ``actuators=True``, 12 states), in the error coordinates
  ``[e1; e2]`` of :mod:`lpv.linearize` (``e2 = R(Omega*) domega``), and the integral ``xi`` of
  the attitude error (``xi' = e1``, 3 states): 15 states;
* disturbances ``w = [d; n_1; n_2; n_xi]``: a moment disturbance at the plant input
  (``d_scale`` N m per unit) and unit sensor noises on the three attitude angles, the three rates
  and the integral;
* controls ``u``: the moment command about trim [N m];
* performance outputs ``z = [e1 / e1_max; e2 / e2_max; xi / xi_max; u / u_max]``, the Bryson
  scaling of the ``lqr`` baseline (:mod:`lpv.synthesis.lqr`), so that ``gamma`` bounds the
  normalised errors and moment per unit disturbance and noise;
* measurements ``y = [e1 + a n_1; e2 + r n_2; xi + q n_xi]``: the three attitude angles and the
  three rates (as errors from the command) with the sensor-noise weights ``a`` [deg], ``r``
  [deg/s], and the integral the flight computer forms from the measured angles, with the weight
  ``q`` [deg s]. ``y`` is the input ``v = [e1; e2; xi]`` of :class:`lpv.controllers.lti_adapter.
  LtiSystems`, which flies the controller.

:func:`lpv.synthesize` solves it on the grid. With ``basis = "1"`` ``X`` and ``Y`` are constant: the
rate-unbounded case, whose certificate holds for every sweep rate, the design's rate bound
included, and the controller does not depend on ``sigma_dot``. With a parameter-dependent basis
(``"1,s"``) the LMIs are imposed at both rate vertices ``+-rate_bound_deg_s``, and the controller
carries a rate term the flown schedule does not (its rate is not measured): the flown controller is
the frozen one, and the fine-grid check below is what it is verified by.

Fast controller modes. An H-infinity controller can have modes far faster than the loop (near 1300
rad/s with noise weights five and ten times below the defaults), which a 500 Hz flight computer's
forward-Euler update cannot integrate (``|1 + lambda T_s| > 1`` beyond 1000 rad/s). The modes of
each grid point's controller faster than ``max_pole_rad_s`` are residualised (their states set to
their quasi-static values; the DC gain is kept): :func:`residualise`. The certificate belongs to the
full controller; the flown, reduced one is checked on its own by :func:`verify_flown` on a fine
sweep grid (frozen loop stable, its H-infinity norm against the certified level).

Units: sweeps in deg, rates in deg/s, moments in N m, angles in rad inside the matrices.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import scipy.linalg
from pydantic import Field, field_validator, model_validator

from lpv.generalized_plant import GriddedPlant
from lpv.gridded import constant_basis, polynomial_basis
from lpv.linearize import SWEEP_LIMITS_DEG, jacobians, trim
from lpv.synthesis.output_feedback import OutputFeedbackResult, synthesize
from nonlinear.controllers.base import Parameters
from nonlinear.plant import R_matrix
from nonlinear.vehicle import DEG
from safeio.description import entries
from safeio.errors import ConfigError

__all__ = [
    "N_CTRL",
    "N_MEAS",
    "N_W",
    "N_Z",
    "FlownCheck",
    "LpvOfParams",
    "VehicleOfDesign",
    "design_basis",
    "design_grid",
    "design_lpv_of",
    "design_rate_bound",
    "flown_systems",
    "flown_table",
    "generalized_plant_at",
    "gridded_plant",
    "residualise",
    "verify_flown",
]

#: sizes of the partition: w = [d (3); n_1, n_2, n_xi (9)], u (3), z (12), y = [e1; e2; xi] (9)
N_W, N_CTRL, N_Z, N_MEAS = 12, 3, 12, 9
#: vehicle states with actuators (attitude, rates, surfaces and their rates)
N_VEHICLE = 12
#: highest power of the normalised sweep in the basis of X and Y
MAX_BASIS_POWER = 3


class LpvOfParams(Parameters):
    """The design knobs of ``lpv_of`` (weights of the generalised plant, grid, numerics)."""

    prefix: ClassVar[str] = "lpv_of"

    sweep_range_deg: entries(2, ge=SWEEP_LIMITS_DEG[0], le=SWEEP_LIMITS_DEG[1]) = Field(
        (10.0, 20.0), description="designed sweep range, increasing within the vehicle's [deg]"
    )
    n_points: int = Field(3, ge=2, le=9, description="equally spaced design sweeps")
    rate_bound_deg_s: float = Field(
        5.0, ge=0.0, le=100.0, description="bound nu on |sigma_dot| the design covers [deg/s]"
    )
    basis: str = Field(
        "1",
        description="basis of X(sigma), Y(sigma): 1 (constant, every rate) "
        "or monomials such as 1,s of the normalised sweep",
    )
    e1_max_deg: float = Field(
        5.0, gt=0.0, le=180.0, description="scale of the attitude error [deg]"
    )
    e2_max_deg_s: float = Field(5.0, gt=0.0, le=1e4, description="scale of the rate error [deg/s]")
    xi_max_deg_s: float = Field(0.5, gt=0.0, le=1e4, description="scale of the integral [deg s]")
    u_max_Nm: float = Field(250.0, gt=0.0, le=1e6, description="scale of each moment [N m]")
    d_scale_Nm: float = Field(
        100.0, gt=0.0, le=1e5, description="moment disturbance per unit w [N m]"
    )
    noise_attitude_deg: float = Field(
        0.05, gt=0.0, le=10.0, description="attitude noise weight a [deg]"
    )
    noise_rate_deg_s: float = Field(
        0.5, gt=0.0, le=100.0, description="rate noise weight r [deg/s]"
    )
    noise_integral_deg_s: float = Field(
        0.01, gt=0.0, le=100.0, description="integral noise weight q [deg s]"
    )
    back_off: float = Field(
        0.2,
        ge=0.0,
        le=1.0,
        description="back-off b of the synthesis: controller built at (1 + b) gamma_min [-]",
    )
    max_pole_rad_s: float = Field(
        400.0,
        gt=0.0,
        le=1e5,
        description="controller modes faster "
        "than this are residualised (a 500 Hz forward-Euler update "
        "needs |lambda| < 1000) [rad/s]",
    )
    attitude_deg: entries(3, ge=-180.0, le=180.0) = Field(
        (0.0, 10.15, 0.0), description="operating attitude of the linearisations [deg]"
    )
    cache: bool = Field(
        True, description="read and keep the certified design in the design cache (lpv.cache)"
    )

    @field_validator("basis")
    @classmethod
    def _monomials(cls, value: str) -> str:
        terms = [t.strip() for t in value.split(",") if t.strip()]
        allowed = {"1", "s"} | {f"s{k}" for k in range(2, MAX_BASIS_POWER + 1)}
        if (
            not terms
            or "1" not in terms
            or not set(terms) <= allowed
            or len(set(terms)) < len(terms)
        ):
            raise ValueError(
                f"must be distinct monomials 1, s, s2, ... up to s{MAX_BASIS_POWER}, with 1"
            )
        return ",".join(terms)

    @model_validator(mode="after")
    def _range_inside_the_vehicle(self):
        lo, hi = self.sweep_range_deg
        if not SWEEP_LIMITS_DEG[0] <= lo < hi <= SWEEP_LIMITS_DEG[1]:
            raise ValueError(
                f"sweep_range_deg: must be increasing within [{SWEEP_LIMITS_DEG[0]:g}, "
                f"{SWEEP_LIMITS_DEG[1]:g}] deg (got {lo:g}, {hi:g})"
            )
        if not abs(self.attitude_deg[1]) < 85.0:
            raise ValueError("attitude_deg: the pitch must satisfy |pitch| < 85 deg")
        return self


def generalized_plant_at(nominal, sweep_deg: float, p: LpvOfParams):
    """The generalised plant ``[w; u] -> [z; y]`` at one frozen sweep (module docstring).

    Parameters
    ----------
    nominal : nonlinear.vehicle.VehicleModel
        The controller's model of the vehicle.
    sweep_deg : float
        Frozen sweep [deg].
    p : LpvOfParams
        The weights.

    Returns
    -------
    control.StateSpace
        15 states (12 of the vehicle with actuators, 3 of ``xi``), inputs ``[w (12); u (3)]``,
        outputs ``[z (12); y (9)]``.
    """
    import control

    tr = trim(nominal, sweep_deg, p.attitude_deg)
    A, Bv = jacobians(nominal, tr, actuators=True)
    n = A.shape[0]
    T = np.eye(n)
    T[3:6, 3:6] = R_matrix(tr.attitude)
    A, Bv = T @ A @ np.linalg.inv(T), T @ Bv
    m = n + 3
    AA = np.zeros((m, m))
    AA[:n, :n] = A
    AA[n:, :3] = np.eye(3)
    B1 = np.zeros((m, N_W))
    B1[:n, :3] = Bv[:, 3:] * p.d_scale_Nm
    B2 = np.zeros((m, N_CTRL))
    B2[:n] = Bv[:, :3]
    eye = np.eye(3)
    C1 = np.zeros((N_Z, m))
    C1[0:3, 0:3] = eye / (p.e1_max_deg * DEG)
    C1[3:6, 3:6] = eye / (p.e2_max_deg_s * DEG)
    C1[6:9, n:] = eye / (p.xi_max_deg_s * DEG)
    D12 = np.zeros((N_Z, N_CTRL))
    D12[9:] = eye / p.u_max_Nm
    C2 = np.zeros((N_MEAS, m))
    C2[:6, :6] = np.eye(6)
    C2[6:, n:] = eye
    D21 = np.zeros((N_MEAS, N_W))
    D21[0:3, 3:6] = p.noise_attitude_deg * DEG * eye
    D21[3:6, 6:9] = p.noise_rate_deg_s * DEG * eye
    D21[6:9, 9:12] = p.noise_integral_deg_s * DEG * eye
    D = np.block([[np.zeros((N_Z, N_W)), D12], [D21, np.zeros((N_MEAS, N_CTRL))]])
    return control.ss(AA, np.hstack([B1, B2]), np.vstack([C1, C2]), D)


def residualise(A, B, C, D, max_pole: float) -> tuple[tuple, int]:
    """The system with its modes faster than ``max_pole`` residualised (DC gain kept).

    The real Schur form is ordered slow modes first, the coupling removed by a Sylvester
    equation, and the fast block ``x_f' = A_f x_f + B_f u`` replaced by its quasi-static value
    ``x_f = -A_f^-1 B_f u``: ``D_r = D - C_f A_f^-1 B_f``.

    Parameters
    ----------
    A, B, C, D : ndarray
        The system (``A`` Hurwitz in its fast part).
    max_pole : float
        Modes with ``|lambda| > max_pole`` are residualised [rad/s].

    Returns
    -------
    (A_r, B_r, C_r, D_r) : tuple of ndarray
        The reduced system.
    removed : int
        Number of states residualised.
    """
    A, B, C, D = (np.asarray(M, dtype=float) for M in (A, B, C, D))
    T, Z, n_slow = scipy.linalg.schur(
        A, output="real", sort=lambda re, im: abs(complex(re, im)) <= max_pole
    )
    n = A.shape[0]
    if n_slow == n:
        return (A, B, C, D), 0
    A11, A12, A22 = T[:n_slow, :n_slow], T[:n_slow, n_slow:], T[n_slow:, n_slow:]
    if np.max(np.linalg.eigvals(A22).real) >= 0:
        raise ConfigError(
            "lpv_of.max_pole_rad_s", "residualises an unstable mode; raise it", max_pole
        )
    # x = Z [[I, S], [0, I]] x~ decouples the blocks when A11 S - S A22 = -A12
    S = scipy.linalg.solve_sylvester(A11, -A22, -A12)
    W = np.eye(n)
    W[:n_slow, n_slow:] = S
    Winv = np.eye(n)
    Winv[:n_slow, n_slow:] = -S
    Bt, Ct = Winv @ Z.T @ B, C @ Z @ W
    Bs, Bf, Cs, Cf = Bt[:n_slow], Bt[n_slow:], Ct[:, :n_slow], Ct[:, n_slow:]
    Dr = D - Cf @ np.linalg.solve(A22, Bf)
    return (A11, Bs, Cs, Dr), n - n_slow


@dataclass(frozen=True)
class VehicleOfDesign:
    """The synthesis and the controllers to fly.

    Attributes
    ----------
    params : LpvOfParams
        The knobs.
    result : OutputFeedbackResult
        The synthesis with its status and NumPy re-check.
    plant : GriddedPlant
        The generalised plant on the design grid [deg].
    trim_u_Nm : tuple of ndarray
        The trim moment per grid sweep [N m].
    systems : tuple of dict
        Per grid point the flown controller ``v = [e1; e2; xi] -> du`` [N m] (``A``, ``B``,
        ``C``, ``D``), its fast modes residualised.
    removed_states : tuple of int
        States residualised per grid point.
    design_time_s : float
        Processor time of the linearisations and the synthesis [s] (the original one when read
        from the design cache).
    from_cache : bool
        Read from the design cache (:mod:`lpv.cache`), every figure recomputed.
    """

    params: LpvOfParams
    result: OutputFeedbackResult
    plant: GriddedPlant
    trim_u_Nm: tuple
    systems: tuple
    removed_states: tuple
    design_time_s: float
    from_cache: bool = False

    @property
    def grid_deg(self) -> np.ndarray:
        """The design sweeps [deg]."""
        return self.plant.system.grid

    @property
    def spec(self) -> LpvOfParams:
        """The specification the design cache keys it by (its ``params``)."""
        return self.params

    @property
    def certified(self) -> bool:
        """The synthesis is certified (``result.certified``)."""
        return bool(self.result.certified)

    def schedule_table(self) -> np.ndarray:
        """The flown controllers as one array: the grid, then each system's ``A, B, C, D``.

        Returns
        -------
        ndarray
            1-D, in the design's units (deg, N m per unit of ``v``).
        """
        return flown_table(self.grid_deg, self.systems)


def flown_table(grid_deg, systems) -> np.ndarray:
    """The grid [deg] and every system's ``A, B, C, D`` flattened, as one 1-D array.

    Parameters
    ----------
    grid_deg : array_like
        The design sweeps [deg].
    systems : sequence of dict
        Per grid point ``A``, ``B``, ``C``, ``D``.

    Returns
    -------
    ndarray
        The table (what a cache entry's schedule table is checked against).
    """
    parts = [np.asarray(grid_deg, dtype=float).ravel()]
    for system in systems:
        parts += [np.asarray(system[m], dtype=float).ravel() for m in "ABCD"]
    return np.concatenate(parts)


def _basis(spec: str, grid):
    terms = [t.strip() for t in spec.split(",") if t.strip()]
    if terms == ["1"]:
        return constant_basis(grid.size)
    return polynomial_basis(grid, spec)


def design_lpv_of(nominal, p: LpvOfParams) -> VehicleOfDesign:
    """Grid the generalised plant over the sweep range, synthesise, reduce (module docstring).

    Parameters
    ----------
    nominal : nonlinear.vehicle.VehicleModel
        The controller's model of the vehicle.
    p : LpvOfParams
        The design knobs.

    Returns
    -------
    VehicleOfDesign
        The synthesis (certified or not: read ``result.certified``) and, when it gave a
        controller, the reduced controllers per grid point.
    """
    start = time.process_time()
    grid = design_grid(p)
    plant = gridded_plant(nominal, p, grid)
    basis = design_basis(p, grid)
    result = synthesize(
        plant,
        basis_X=basis,
        basis_Y=basis,
        rate_bound=design_rate_bound(p, basis),
        back_off=p.back_off,
    )
    flown, removed = flown_systems(result, p)
    trims = tuple(trim(nominal, s, p.attitude_deg).u for s in grid)
    return VehicleOfDesign(p, result, plant, trims, flown, removed, time.process_time() - start)


def design_grid(p: LpvOfParams) -> np.ndarray:
    """The equally spaced design sweeps of ``p``.

    Parameters
    ----------
    p : LpvOfParams
        The knobs (``sweep_range_deg``, ``n_points``).

    Returns
    -------
    ndarray
        The sweeps [deg].
    """
    return np.linspace(*p.sweep_range_deg, p.n_points)


def design_basis(p: LpvOfParams, grid):
    """The basis of ``X(sigma)`` and ``Y(sigma)`` on ``grid``.

    Parameters
    ----------
    p : LpvOfParams
        The knobs (``basis``).
    grid : ndarray
        The design sweeps [deg].

    Returns
    -------
    lpv.gridded.Basis
        Its values and derivatives on the grid.
    """
    return _basis(p.basis, grid)


def design_rate_bound(p: LpvOfParams, basis) -> float:
    """The synthesis' rate bound: ``inf`` with a constant basis (rate-unbounded).

    Parameters
    ----------
    p : LpvOfParams
        The knobs (``rate_bound_deg_s``).
    basis : lpv.gridded.Basis
        The basis of ``X`` and ``Y``.

    Returns
    -------
    float
        The rate bound [deg/s].
    """
    return math.inf if basis.values.shape[1] == 1 else p.rate_bound_deg_s


def gridded_plant(nominal, p: LpvOfParams, grid) -> GriddedPlant:
    """The generalised plant of :func:`generalized_plant_at` on ``grid`` [deg].

    Parameters
    ----------
    nominal : nonlinear.vehicle.VehicleModel
        The controller's model of the vehicle.
    p : LpvOfParams
        The weights.
    grid : array_like
        The design sweeps [deg].

    Returns
    -------
    GriddedPlant
        The partitioned plant, rate bound ``p.rate_bound_deg_s``.
    """
    return GriddedPlant.from_statespace(
        [generalized_plant_at(nominal, float(s), p) for s in grid],
        np.asarray(grid, dtype=float),
        N_MEAS,
        N_CTRL,
        rate_bound=p.rate_bound_deg_s,
        parameter_unit="deg",
        label="vehicle attitude loop",
    )


def flown_systems(result: OutputFeedbackResult, p: LpvOfParams) -> tuple[tuple, tuple]:
    """Each grid point's synthesised controller with its fast modes residualised.

    Parameters
    ----------
    result : OutputFeedbackResult
        The synthesis (no controller: none flown).
    p : LpvOfParams
        Its knobs (``max_pole_rad_s``).

    Returns
    -------
    systems : tuple of dict
        ``A``, ``B``, ``C``, ``D`` per grid point, ``v -> du`` [N m].
    removed : tuple of int
        States residualised per grid point.
    """
    flown, removed = [], []
    if result.controller is not None:
        K = result.controller
        for k in range(K.grid.size):
            (A, B, C, D), r = residualise(K.A[k], K.B[k], K.C[k], K.D[k], p.max_pole_rad_s)
            flown.append({"A": A, "B": B, "C": C, "D": D})
            removed.append(int(r))
    return tuple(flown), tuple(removed)


@dataclass(frozen=True)
class FlownCheck:
    """The flown controller's frozen loops on a fine sweep grid.

    Attributes
    ----------
    sweeps_deg : ndarray
        The sweeps checked [deg].
    max_real_pole : ndarray
        Largest real part of the closed-loop poles per sweep [1/s].
    hinf : ndarray
        H-infinity norm of the frozen closed loop ``w -> z`` per sweep (``inf``: unstable).
    time_s : float
        Processor time of the check [s] (the original one when read from the design cache).
    """

    #: the figures a design cache entry's stored check must share with the fresh one
    compared_fields: ClassVar[tuple] = ("sweeps_deg", "max_real_pole", "hinf")

    sweeps_deg: np.ndarray
    max_real_pole: np.ndarray
    hinf: np.ndarray
    time_s: float = 0.0

    @property
    def stable(self) -> bool:
        """Every frozen loop stable."""
        return bool(np.all(self.max_real_pole < 0))

    @property
    def agrees(self) -> bool:
        """The check agrees with the certificate: every flown frozen loop is stable."""
        return self.stable

    def as_dict(self) -> dict:
        """A JSON-ready summary (an unstable point's norm as None)."""
        return {
            "sweeps_deg": self.sweeps_deg.tolist(),
            "stable": self.stable,
            "max_real_pole": self.max_real_pole.tolist(),
            "hinf": [float(h) if np.isfinite(h) else None for h in self.hinf],
        }


def verify_flown(
    nominal, design: VehicleOfDesign, frozen_controller, *, points: int = 21
) -> FlownCheck:
    """The frozen loops of the flown (reduced, blended) controller on the generalised plant.

    Parameters
    ----------
    nominal : nonlinear.vehicle.VehicleModel
        The controller's model of the vehicle.
    design : VehicleOfDesign
        The design.
    frozen_controller : callable
        ``sweep_deg -> (A_k, B_k, C_k, D_k)``, the controller that flies at a frozen sweep
        (:meth:`lpv.controllers.lti_adapter.LtiSystems.frozen_controller`), ``v -> du``.
    points : int
        Equally spaced sweeps over the design range.

    Returns
    -------
    FlownCheck
        Stability and H-infinity norm per sweep.
    """
    from lpv.analysis.hinf import hinf_norm

    start = time.process_time()
    sweeps = np.linspace(*design.params.sweep_range_deg, points)
    worst, norms = [], []
    for s in sweeps:
        P = generalized_plant_at(nominal, float(s), design.params)
        Ak, Bk, Ck, Dk = frozen_controller(float(s))
        A, B1, B2 = P.A, P.B[:, :N_W], P.B[:, N_W:]
        C1, C2 = P.C[:N_Z], P.C[N_Z:]
        D11, D12, D21 = P.D[:N_Z, :N_W], P.D[:N_Z, N_W:], P.D[N_Z:, :N_W]
        Acl = np.block([[A + B2 @ Dk @ C2, B2 @ Ck], [Bk @ C2, Ak]])
        Bcl = np.vstack([B1 + B2 @ Dk @ D21, Bk @ D21])
        Ccl = np.hstack([C1 + D12 @ Dk @ C2, D12 @ Ck])
        Dcl = D11 + D12 @ Dk @ D21
        re = float(np.max(np.linalg.eigvals(Acl).real))
        worst.append(re)
        norms.append(hinf_norm(Acl, Bcl, Ccl, Dcl).value if re < 0 else math.inf)
    return FlownCheck(sweeps, np.array(worst), np.array(norms), time.process_time() - start)
