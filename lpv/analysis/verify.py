"""Independent verification of a scheduled linear design on a fine frozen-sweep grid.

At every sweep of the fine grid the design model is re-linearised
(:func:`lpv.linearize.design_point`), the gain is taken from the *compiled*
schedule the controller flies (:func:`lpv.controllers.schedule.scheduled_gain`, blends
included), and the closed loop is checked without any LMI:

* decay rate ``-max Re eig(A + B K)`` of the design model;
* H-infinity norm of ``d -> z`` by the Hamiltonian method (:func:`lpv.analysis.hinf.hinf_norm`);
* decay rate of the loop with the 25 Hz surface actuators in it (the full
  linearisation, :func:`lpv.linearize.plant_ss` with actuators): not part of
  any certificate, since the design model neglects the actuators, but a
  high-gain design (``gamma`` minimised with a loose gain bound) can be
  certified on the design model and unstable with them (``stable_with_actuators``).

Flags. ``certificate_mismatch``: a sweep that a certificate covers (a design
grid point, with the gain of a certified region, or a blend in strict mode)
where the recomputed figures break the certified ``lambda`` or ``gamma``
beyond ``rtol`` - the certificate and the verification disagree.
``violations``: every fine-grid sweep (covered or not) that breaks them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from lpv.analysis.hinf import hinf_norm
from lpv.controllers.schedule import ScheduleTable, scheduled_gain
from lpv.linearize import Weights, design_point, jacobians
from lpv.synthesis.lmi import RESIDUAL_TOL
from nonlinear.plant import R_matrix
from nonlinear.vehicle import DEG
from safeio.errors import ConfigError

__all__ = [
    "MAX_VERIFY_POINTS",
    "Verification",
    "closed_loop_with_actuators",
    "verify_design",
    "verify_points",
    "verify_schedule",
]


@dataclass(frozen=True)
class Verification:
    """Fine-grid check of a schedule.

    Attributes
    ----------
    sigma_deg, decay, hinf, decay_with_actuators : ndarray
        Per fine-grid sweep [deg]; decay rates [1/s]; H-infinity norms of d -> z.
    covered : ndarray of bool
        Sweeps a certificate covers.
    decay_required, gamma_required : float or None
        The certified figures checked against (None: only reported).
    certificate_mismatch : tuple of float
        Covered sweeps [deg] where the certificate and the recomputation disagree.
    violations : tuple of float
        Fine-grid sweeps [deg] that break ``decay_required`` or ``gamma_required``.
    time_s : float
        Wall time of the verification [s].
    """

    sigma_deg: np.ndarray
    decay: np.ndarray
    hinf: np.ndarray
    decay_with_actuators: np.ndarray
    covered: np.ndarray
    decay_required: float | None
    gamma_required: float | None
    certificate_mismatch: tuple[float, ...]
    violations: tuple[float, ...]
    time_s: float

    @property
    def agrees(self) -> bool:
        """No covered sweep contradicts its certificate (also true when no sweep is covered:
        :attr:`compared` says whether any certificate was compared at all)."""
        return not self.certificate_mismatch

    @property
    def compared(self) -> int:
        """Number of sweeps compared with a certificate (0 when no region is certified)."""
        return int(np.count_nonzero(self.covered))

    @property
    def stable_with_actuators(self) -> bool:
        """Every frozen closed loop stable with the 25 Hz actuators in it.

        The LMIs do not certify this.
        """
        return bool(np.min(self.decay_with_actuators) > 0.0)

    @property
    def min_decay(self) -> float:
        return float(np.min(self.decay))

    @property
    def max_hinf(self) -> float:
        return float(np.max(self.hinf))

    def as_dict(self) -> dict:
        return {
            "sigma_deg": self.sigma_deg.tolist(),
            "decay": self.decay.tolist(),
            "hinf": self.hinf.tolist(),
            "decay_with_actuators": self.decay_with_actuators.tolist(),
            "covered": self.covered.tolist(),
            "decay_required": self.decay_required,
            "gamma_required": self.gamma_required,
            "min_decay": self.min_decay,
            "max_hinf": self.max_hinf,
            "min_decay_with_actuators": float(np.min(self.decay_with_actuators)),
            "stable_with_actuators": self.stable_with_actuators,
            "certificate_mismatch": list(self.certificate_mismatch),
            "violations": list(self.violations),
            "agrees": self.agrees,
            "time_s": self.time_s,
        }


def closed_loop_with_actuators(nominal, dp, K) -> np.ndarray:
    """Closed-loop matrix of the full linearisation (actuators in).

    With ``u = u_trim + K [e1; e2; xi]``.

    States ``[Omega, omega, delta_2, d delta_2/dt, xi]`` (15); ``e1 = dOmega``,
    ``e2 = R(Omega*) domega`` about the trim.

    Parameters
    ----------
    nominal : VehicleModel
        The model linearised (a controller's nominal one).
    dp : DesignPoint
        The design point (its trim).
    K : ndarray
        The gain, shape (3, 9), in the workbench's convention ``du = +K v`` (``A + B K``;
        python-control's gain for ``u = -K x`` is ``-K``) [N m per design-state unit].

    Returns
    -------
    numpy.ndarray
        Shape (15, 15).
    """
    A, Bv = jacobians(nominal, dp.trim, actuators=True)
    Bu = Bv[:, :3]
    T = np.zeros((6, 12))
    T[:3, :3] = np.eye(3)
    T[3:, 3:6] = R_matrix(dp.trim.attitude)
    Acl = np.zeros((15, 15))
    Acl[:12, :12] = A + Bu @ K[:, :6] @ T
    Acl[:12, 12:] = Bu @ K[:, 6:]
    Acl[12:, :3] = np.eye(3)
    return Acl


#: most sweeps of a fine verification grid: each costs a linearisation, two eigenvalue problems
#: and an H-infinity norm (about 15 ms), so the largest grid takes a few minutes
MAX_VERIFY_POINTS = 10_000


def verify_points(step_deg: float, sweep_range_deg, *, field: str = "verify.step_deg") -> int:
    """The number of sweeps of the fine grid of spacing ``step_deg``, bounded before any work.

    Parameters
    ----------
    step_deg : float
        Fine-grid spacing [deg].
    sweep_range_deg : (float, float)
        Range to check [deg].
    field : str, optional
        The name of the spacing in the error (``"--verify-step"`` on the command line).

    Returns
    -------
    int
        The number of grid sweeps, both ends included, in [2, :data:`MAX_VERIFY_POINTS`].

    Raises
    ------
    ConfigError
        On ``field`` when the spacing is not finite and > 0, or gives more than
        :data:`MAX_VERIFY_POINTS` sweeps.
    """
    lo, hi = (float(v) for v in sweep_range_deg)
    least = (hi - lo) / (MAX_VERIFY_POINTS - 1)
    rule = (
        f"must be a finite spacing >= {least:.4g} deg (at most {MAX_VERIFY_POINTS} verification "
        f"points over the sweep range [{lo:g}, {hi:g}] deg)"
    )
    if not (isinstance(step_deg, (int, float)) and np.isfinite(step_deg) and step_deg > 0):
        raise ConfigError(field, rule, step_deg)
    n = (hi - lo) / step_deg
    if not n < MAX_VERIFY_POINTS - 0.5:
        raise ConfigError(field, rule, step_deg)
    return max(2, round(n) + 1)


def verify_schedule(
    nominal,
    table: ScheduleTable,
    sweep_range_deg,
    *,
    weights: Weights | None = None,
    attitude_deg=(0.0, 10.15, 0.0),
    step_deg: float = 0.25,
    decay: float | None = None,
    gamma: float | None = None,
    covered_deg=(),
    rtol: float = 1e-3,
) -> Verification:
    """Verify a gain schedule on a fine sweep grid.

    Parameters
    ----------
    nominal : VehicleModel
        The model the design was made for.
    table : lpv.controllers.schedule.ScheduleTable
        The schedule (gains, bands, trim table): a design's ``schedule_table()`` or a scheduled
        controller's ``pack()``.
    sweep_range_deg : (float, float)
        Range to check [deg]; the grid includes both ends and every ``covered_deg``.
    weights, attitude_deg
        As in the design (the performance output and the operating attitude).
    step_deg : float
        Fine-grid spacing [deg] (> 0, at most :data:`MAX_VERIFY_POINTS` sweeps:
        :func:`verify_points`).
    decay, gamma : float, optional
        Certified figures to check against.
    covered_deg : sequence of float
        Sweeps a certificate covers (design grid points) [deg].
    rtol : float
        Relative tolerance of the certificate comparison.

    Returns
    -------
    Verification
        Decay and H-infinity norm on the fine grid, with and without actuators, and mismatches.
    """
    start = time.perf_counter()
    n = verify_points(step_deg, sweep_range_deg)
    lo, hi = (float(v) for v in sweep_range_deg)
    covered_deg = np.asarray(covered_deg, dtype=float).ravel()
    sig = np.unique(np.round(np.concatenate([np.linspace(lo, hi, n), covered_deg]), 9))
    att = np.asarray(attitude_deg, dtype=float)
    dec, hin, dact = (np.empty(sig.size) for _ in range(3))
    cov = np.isin(sig, np.round(covered_deg, 9))
    for k, s in enumerate(sig):
        dp = design_point(nominal, s, weights=weights, attitude_deg=att)
        K = scheduled_gain(s * DEG, table)
        Acl = dp.A + dp.B @ K
        dec[k] = -np.max(np.linalg.eigvals(Acl).real)
        hin[k] = hinf_norm(Acl, dp.Bw, dp.C + dp.D @ K).value
        dact[k] = -np.max(np.linalg.eigvals(closed_loop_with_actuators(nominal, dp, K)).real)
    bad = np.zeros(sig.size, dtype=bool)
    if decay is not None:
        bad |= dec < decay * (1.0 - rtol) - 1e-9
    if gamma is not None:
        bad |= hin > gamma * (1.0 + rtol)
    return Verification(
        sig,
        dec,
        hin,
        dact,
        cov,
        decay,
        gamma,
        tuple(sig[bad & cov].tolist()),
        tuple(sig[bad].tolist()),
        time.perf_counter() - start,
    )


def verify_design(nominal, design, *, step_deg: float = 0.25, rtol: float = 1e-3) -> Verification:
    """Verify a :class:`lpv.synthesis.regional.RegionalDesign` against its own certificates.

    Covered sweeps: the grid points of certified regions; in strict mode with
    every region certified, the overlap-band grid points too (blends there
    are certified by the shared X). In non-strict mode a band sweep is covered
    only where the blend weight puts the whole gain on one region.

    Parameters
    ----------
    nominal : VehicleModel
        The model the design was made for.
    design : RegionalDesign
        The design.
    step_deg : float, optional
        Fine-grid spacing [deg].
    rtol : float, optional
        Relative tolerance of the certificate comparison.

    Returns
    -------
    Verification
        Decay and H-infinity norm on the fine grid, with and without actuators, and mismatches.
    """
    spec = design.spec
    table = design.schedule_table()
    covered = []
    bands = [(b - spec.overlap_deg, b + spec.overlap_deg) for b in spec.boundaries_deg]
    for r in design.regions:
        if not r.certified:
            continue
        for s in r.grid_deg:
            in_band = any(a < s < b for a, b in bands)
            if not in_band or (spec.strict and design.certified):
                covered.append(s)
    gammas = [r.synthesis.gamma for r in design.regions if r.certified]
    gamma = spec.lmi.gamma if spec.lmi.gamma is not None else (max(gammas) if gammas else None)
    return verify_schedule(
        nominal,
        table,
        spec.sweep_range_deg,
        weights=spec.weights,
        attitude_deg=spec.attitude_deg,
        step_deg=step_deg,
        decay=spec.lmi.decay,
        gamma=gamma,
        covered_deg=covered,
        rtol=rtol,
    )


def agreement_summary(design, verification: Verification) -> str:
    """What a verification says of a regional design's certificates, in words that cannot
    contradict the regions' statuses.

    Parameters
    ----------
    design : RegionalDesign
        The design verified.
    verification : Verification
        Its fine-grid verification (:func:`verify_design`).

    Returns
    -------
    str
        ``"agrees with the certificates of ..."``, ``"DISAGREES ..."``, or, when no region is
        certified, that there is no certificate to agree with, and why (a solver whose
        residuals stay above the certification tolerance cannot certify at that accuracy).
    """
    certified = [r for r in design.regions if r.certified]
    if not certified or verification.compared == 0:
        text = "no region is certified, so there is no certificate to agree with"
        residuals = [
            (r.synthesis.last_attempt.solver, r.synthesis.residual)
            for r in design.regions
            if r.synthesis.residual is not None
            and r.synthesis.residual > RESIDUAL_TOL
            and r.synthesis.last_attempt is not None
        ]
        if residuals:
            solvers = sorted({solver for solver, _ in residuals})
            worst = max(res for _, res in residuals)
            text += (
                f"; {', '.join(solvers)} stopped at relative LMI residuals up to {worst:.3g}, "
                f"above the {RESIDUAL_TOL:g} a certificate needs: it cannot certify at this "
                "accuracy (the figures above are of uncertified gains)"
            )
        return text
    if not verification.agrees:
        return f"DISAGREES with the certificates at {list(verification.certificate_mismatch)} deg"
    which = (
        "every region"
        if len(certified) == len(design.regions)
        else f"{len(certified)} of {len(design.regions)} regions"
    )
    return f"agrees with the certificates of {which} ({verification.compared} sweeps compared)"
