"""The rate-bounded (``pdlf``) design from its description to a verified, analysed result.

:func:`pdlf_spec` builds the :class:`lpv.synthesis.pdlf_design.PdlfSpec` of a set of design values
(each left out takes the ``lpv design --method pdlf`` default). :func:`design_verified_pdlf` designs
it (:func:`lpv.synthesis.pdlf_design.design_pdlf`), verifies the flown schedule on a fine sweep grid
(:func:`lpv.analysis.verify.verify_schedule`) and analyses the closed loop for the rate bound on a
finer, re-linearised grid (:func:`lpv.analysis.rate_bounded.analyze_rate_bounded`);
:class:`VerifiedPdlf` keeps the three result objects and gives the JSON document of
``lpv design --method pdlf --json``. Units: sweep [deg], rate bound [deg/s], decay and epsilon
[1/s], W_e [N m/rad].
"""

from __future__ import annotations

from dataclasses import dataclass

from lpv.analysis.rate_bounded import RateBoundedResult, analyze_rate_bounded
from lpv.analysis.verify import Verification, verify_points, verify_schedule
from lpv.gridded_build import finer_grid
from lpv.specs import Weights
from lpv.synthesis.pdlf_design import INPUT_SCALE, STATE_SCALE, PdlfDesign, PdlfSpec, design_pdlf
from lpv.synthesis.pdlf_synthesis import PdlfOptions

__all__ = [
    "ANALYSIS_FACTOR",
    "VERIFY_STEP_DEG",
    "VerifiedPdlf",
    "design_verified_pdlf",
    "pdlf_spec",
]

#: Spacing of the verification grid of the flown schedule [deg].
VERIFY_STEP_DEG = 0.25
#: The rate-bounded analysis grid is this many times finer than the design grid [-].
ANALYSIS_FACTOR = 4


def pdlf_spec(
    *,
    sweep_range_deg=(5.0, 25.0),
    n_points: int = 9,
    rate_bound_deg_s: float = 10.0,
    basis: str = "1,s,s2",
    gamma: float | None = 3.5,
    decay: float = 0.5,
    epsilon: float = 1e-4,
    pole_disk: float | None = None,
    gain_bound: float | None = None,
    W_e=2000.0,
    W_u=1.0,
    solver: str = "CLARABEL",
) -> PdlfSpec:
    """The specification of a pdlf design from its values (defaults: ``lpv design --method pdlf``).

    Parameters
    ----------
    sweep_range_deg : (float, float)
        Designed sweep range [deg].
    n_points : int
        Equally spaced design sweeps, ends included (2..60).
    rate_bound_deg_s : float
        Bound nu on ``|sigma_dot|`` [deg/s] (>= 0).
    basis : str
        Basis of X(sigma) and Y(sigma) (:func:`lpv.gridded.polynomial_basis`).
    gamma : float or None
        Level of the induced L2 gain [-]; None minimises it.
    decay : float
        Decay rate lambda [1/s].
    epsilon : float
        LMI strictness margin [1/s].
    pole_disk : float or None
        Closed-loop poles in ``|s| < pole_disk`` [rad/s]; None: no disk.
    gain_bound : float or None
        Bound on the scaled gain norm [-]; None: no bound.
    W_e : float or sequence of 3 float
        Attitude-error weight [N m/rad].
    W_u : float or sequence of 3 float
        Moment weight [-].
    solver : str
        Conic solver, ``CLARABEL`` or ``SCS``.

    Returns
    -------
    PdlfSpec
        The specification; a ConfigError names the first field out of its range.
    """
    options = PdlfOptions(
        decay=decay,
        gamma=gamma,
        epsilon=epsilon,
        pole_disk=pole_disk,
        gain_bound=gain_bound,
        state_scale=STATE_SCALE,
        input_scale=INPUT_SCALE,
        solver=solver,
    )
    return PdlfSpec(
        sweep_range_deg=tuple(sweep_range_deg),
        n_points=n_points,
        rate_bound_deg_s=rate_bound_deg_s,
        basis=basis,
        options=options,
        weights=Weights(W_e=W_e, W_u=W_u),
    )


@dataclass(frozen=True)
class VerifiedPdlf:
    """A pdlf design with the verification of its flown schedule and its rate-bounded analysis.

    Attributes
    ----------
    design : lpv.synthesis.pdlf_design.PdlfDesign
        The synthesis, the grid, the trims; its schedule is what the controllers fly.
    verification : lpv.analysis.verify.Verification or None
        The flown schedule on the fine sweep grid (None when the design is not certified).
    analysis : lpv.analysis.rate_bounded.RateBoundedResult or None
        The closed loop analysed for the rate bound on the finer grid (None when not certified).
    analysis_points : int or None
        Number of sweeps of the analysis grid [-].
    """

    design: PdlfDesign
    verification: Verification | None = None
    analysis: RateBoundedResult | None = None
    analysis_points: int | None = None

    @property
    def certified(self) -> bool:
        """Whether the synthesis is certified by its LMI residuals."""
        return self.design.certified

    @property
    def usable(self) -> bool:
        """Certified, agreeing with the verification, stable with the actuators, analysed."""
        if not self.certified or self.verification is None or self.analysis is None:
            return False
        return bool(
            self.verification.agrees
            and self.verification.stable_with_actuators
            and self.analysis.certified
        )

    def as_dict(self) -> dict:
        """The design, the verification and the analysis, JSON-ready (non-finite floats kept).

        Returns
        -------
        dict
            :meth:`lpv.synthesis.pdlf_design.PdlfDesign.as_dict` with ``verification`` and
            ``analysis`` (``grid_points`` and the analysis without its X_i), each None when not
            made.
        """
        report = self.design.as_dict()
        report["verification"] = None if self.verification is None else self.verification.as_dict()
        report["analysis"] = None
        if self.analysis is not None:
            report["analysis"] = {
                "grid_points": self.analysis_points,
                **self.analysis.as_dict(include_X=False),
            }
        return report


def design_verified_pdlf(
    nominal,
    spec: PdlfSpec | None = None,
    *,
    verify_step_deg: float = VERIFY_STEP_DEG,
    verify_field: str = "verify_step_deg",
) -> VerifiedPdlf:
    """Design, verify and analyse a pdlf design; never raises on an infeasible design.

    Parameters
    ----------
    nominal : VehicleModel
        The model linearised.
    spec : PdlfSpec, optional
        The design (default :class:`lpv.synthesis.pdlf_design.PdlfSpec`).
    verify_step_deg : float
        Spacing of the verification grid [deg] (:func:`lpv.analysis.verify.verify_points`), checked
        before the design.
    verify_field : str
        The name a bad ``verify_step_deg`` is reported under.

    Returns
    -------
    VerifiedPdlf
        The design, and for a certified one its verification and its analysis on a grid
        :data:`ANALYSIS_FACTOR` times finer than the design grid.
    """
    spec = PdlfSpec() if spec is None else spec
    verify_points(verify_step_deg, spec.sweep_range_deg, field=verify_field)
    design = design_pdlf(nominal, spec)
    if not design.certified:
        return VerifiedPdlf(design)
    verification = verify_schedule(
        nominal,
        design.schedule_table(),
        spec.sweep_range_deg,
        weights=spec.weights,
        attitude_deg=spec.attitude_deg,
        step_deg=verify_step_deg,
        decay=spec.options.decay,
        gamma=design.result.gamma,
        covered_deg=spec.grid_deg,
    )
    fine = design.closed_loop(finer_grid(spec.grid_deg, ANALYSIS_FACTOR), nominal)
    analysis = analyze_rate_bounded(fine, solver=spec.options.solver)
    return VerifiedPdlf(design, verification, analysis, int(fine.grid.size))
