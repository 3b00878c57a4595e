"""Gridded LPV systems of the workbench's scheduled closed loops, from its own linearisations.

:func:`schedule_system` linearises the vehicle at every sweep of a grid and closes the loop with the
gain the controller flies there (:func:`lpv.controllers.schedule.scheduled_gain`, blends included):

* the design model (``actuators=False``): states ``[e1, e2, xi]`` (9), as in
  :func:`lpv.linearize.design_point`;
* the full loop (``actuators=True``): states ``[Omega, omega, delta_2, d delta_2/dt, xi]`` (15),
  the 25 Hz surface actuators in it, as in :func:`lpv.analysis.margins.loop_matrices`.

Disturbance ``d`` [N m] (the model's moment disturbance), output
``z = [W_e e1; W_u (u - u_trim)]``, the same weights as the design.

The sweep rate. The frozen linearisations hold the sweep still. With the wings moving, the
rotational equation gains ``-Jdot omega = -(dJ/d sigma) sigma_dot omega``: about ``omega* = 0`` it
leaves the trim unchanged and adds ``sigma_dot A_rate(sigma)`` to ``A``, with
``A_rate = d^2 f / (d x d sigma_dot)`` computed (:func:`lpv.rate_jacobian.rate_jacobian`)
from the compiled plant equations by a mixed central difference on the steps of
:func:`lpv.linearize.central_steps` (exact for this bilinear term; the affinity in ``sigma_dot``
is checked by a second rate step and reported). Terms that the gridded system does not carry are
listed in its notes: the unsteady morphing moment ``K_us sigma_dot`` (an additive moment, like
``d``, outside the ``d -> z`` bound); with actuators, the moving trim deflection
(``d delta_2*/d sigma * sigma_dot``, a forcing term); and the sweep mechanism itself
(``sigma(t)`` is any trajectory with ``|sigma_dot| <= nu``).

Units: sweep grid [deg], rate bound [deg/s], ``A_rate`` per deg/s.
"""

from __future__ import annotations

import numpy as np

from lpv.analysis.margins import loop_matrices
from lpv.controllers.schedule import scheduled_gain
from lpv.gridded import Basis, GriddedLPV, polynomial_basis
from lpv.linearize import Weights, design_point, trim
from lpv.rate_jacobian import rate_jacobian
from nonlinear.plant import R_matrix
from nonlinear.vehicle import DEG
from safeio.errors import ConfigError

__all__ = ["controller_schedule", "finer_grid", "rate_jacobian", "schedule_system"]


def finer_grid(grid, factor: int) -> np.ndarray:
    """``factor`` times as many intervals as ``grid``'s span in equal steps (the grid's ends kept).

    Parameters
    ----------
    grid : array_like
        Increasing grid points.
    factor : int
        How many times finer.

    Returns
    -------
    numpy.ndarray
        ``factor * (len(grid) - 1) + 1`` equally spaced points from the first to the last.
    """
    g = np.asarray(grid, dtype=float)
    if not isinstance(factor, (int, np.integer)) or factor < 1:
        raise ConfigError("fine_factor", "must be an integer >= 1", factor)
    return np.linspace(g[0], g[-1], factor * max(g.size - 1, 1) + 1)


def schedule_system(
    nominal,
    table: np.ndarray,
    grid_deg,
    *,
    weights: Weights | None = None,
    attitude_deg=(0.0, 10.15, 0.0),
    rate_bound_deg_s: float = 0.0,
    basis: str | Basis = "1,s,s2",
    actuators: bool = False,
    rate_terms: bool = True,
    label: str = "",
) -> GriddedLPV:
    """The closed loop ``d -> z`` of a packed schedule on a sweep grid, as a :class:`GriddedLPV`.

    Parameters
    ----------
    nominal : VehicleModel
        The model linearised (the controller's nominal one).
    table : lpv.controllers.schedule.ScheduleTable
        The schedule (a design's ``schedule_table()``) with the gains flown.
    grid_deg : array_like
        Increasing sweeps [deg] inside the model's range.
    weights : Weights, optional
        Performance weights of z (the design's).
    attitude_deg : sequence of 3
        Operating attitude [deg].
    rate_bound_deg_s : float
        nu [deg/s].
    basis : str or Basis
        Monomials of the normalised sweep (:func:`lpv.gridded.polynomial_basis`), or a Basis on the
        grid.
    actuators : bool
        The full loop (15 states) instead of the design model (9).
    rate_terms : bool
        Carry the plant's sweep-rate term ``A_rate``; False leaves it out (the notes say so).
    label : str
        Name of the system in reports.

    Returns
    -------
    GriddedLPV
        The closed loop on ``grid_deg``.
    """
    weights = Weights() if weights is None else weights
    grid = np.asarray(grid_deg, dtype=float).ravel()
    att = np.asarray(attitude_deg, dtype=float)
    We, Wu = np.diag(weights.W_e), np.diag(weights.W_u)
    A, B, C, A_rate = [], [], [], []
    nonaffinity = 0.0
    for s in grid:
        K = scheduled_gain(s * DEG, table)
        if actuators:
            A15, B15, Cm, Bd = loop_matrices(nominal, s, att)
            A.append(A15 + B15 @ K @ Cm)
            B.append(Bd)
            C.append(np.vstack([We @ Cm[:3], Wu @ K @ Cm]))
            tr = trim(nominal, s, att)
            n_rate, embed = 12, None
        else:
            dp = design_point(nominal, s, weights=weights, attitude_deg=att)
            A.append(dp.A + dp.B @ K)
            B.append(dp.Bw)
            C.append(dp.C + dp.D @ K)
            tr = dp.trim
            n_rate = 6
            embed = np.eye(6)
            embed[3:, 3:] = R_matrix(tr.attitude)
        if rate_terms:
            A1, gap = rate_jacobian(nominal, tr, actuators=actuators)
            nonaffinity = max(nonaffinity, gap)
            if embed is not None:
                A1 = embed @ A1 @ np.linalg.inv(embed)
            full = np.zeros_like(A[-1])
            full[:n_rate, :n_rate] = A1 * DEG  # per deg/s
            A_rate.append(full)
    A, B, C = np.array(A), np.array(B), np.array(C)
    D = np.zeros((grid.size, C.shape[1], B.shape[2]))
    notes = [
        (
            "the sweep is any trajectory sigma(t) with |sigma_dot| <= nu: the sweep mechanism is "
            "not modelled"
        ),
        (
            "unsteady morphing moment K_us*sigma_dot left out: an additive moment like d (up to "
            f"{float(nominal.K_us) * rate_bound_deg_s * DEG:.4g} N m at nu), outside the d -> z "
            "bound"
        ),
    ]
    if rate_terms:
        notes.insert(
            0,
            "Jdot*omega in A(sigma, sigma_dot), affine in sigma_dot (non-affinity "
            f"{nonaffinity:.1e})",
        )
    else:
        notes.insert(0, "Jdot*omega (the plant's sweep-rate term) left out of A")
    if actuators:
        notes.append(
            "moving trim deflection d(delta_2*)/dsigma*sigma_dot left out: a forcing term, not in A"
        )
    else:
        notes.append("surface actuators left out (the design model)")
    if not isinstance(basis, Basis):
        basis = polynomial_basis(grid, basis)
    return GriddedLPV(
        grid,
        A,
        B,
        C,
        D,
        basis,
        rate_bound_deg_s,
        np.array(A_rate) if rate_terms else None,
        parameter_unit="deg",
        notes=tuple(notes),
        label=label,
    )


def controller_schedule(controller, name: str = "controller", sweep_range_deg=None):
    """(packed gain table, sweep range, attitude, weights) of a scheduled linear controller.

    The sweep range and the attitude are in deg. A controller qualifies when it flies a packed
    schedule: ``controller.design.schedule_table()`` (``lpv_ref9``, ``lqr``,
    :class:`lpv.controllers.pdlf.Pdlf`), with ``options()`` giving ``sweep_range_deg`` and
    ``attitude_deg``; else any :class:`lpv.controllers.scheduled.ScheduledGainLaw`, by the table
    it packs, its ``scheduled_range_deg()`` and its ``loop_attitude_deg()``; or the static adapter
    ``lti_gains``
    (:class:`lpv.controllers.lti_adapter.LtiGains`, whose packed table starts with the schedule; its
    range is that of its trim table and boundaries unless ``sweep_range_deg`` is given). The weights
    are the design's (``spec.weights`` or ``spec.layout.weights``), else the default ones. A dynamic
    controller (``lti_systems``) is refused: the states that reach its output change with the sweep,
    so its frozen loops share no state realisation.

    Parameters
    ----------
    controller : Controller
        A built controller.
    name : str, optional
        The name errors give (the option that chose it).
    sweep_range_deg : tuple of 2 float, optional
        The range to analyse [deg] (default: the controller's).

    Returns
    -------
    table : numpy.ndarray
        The packed gain schedule.
    sweep_range_deg : tuple of 2 float
        Its sweep range [deg].
    attitude_deg : tuple of 3 float
        Its operating attitude [deg].
    weights : Weights
        The performance weights of z.
    """
    from lpv.controllers.lti_adapter import LtiGains, LtiSystems
    from lpv.controllers.scheduled import ScheduledGainLaw

    if isinstance(controller, LtiSystems):
        raise ConfigError(
            name,
            "is dynamic (lti_systems): its live states change with the sweep, so the frozen "
            "loops share no state realisation; give its loops as a --system file",
            controller.name,
        )
    if isinstance(controller, LtiGains):
        p = controller.params
        sweeps = list(p.trim_sweep_deg) + list(p.boundaries_deg)
        lo, hi = (min(sweeps), max(sweeps)) if sweep_range_deg is None else sweep_range_deg
        if not lo < hi:
            raise ConfigError(
                "--sweep-range",
                "lti_gains: give the range to analyse (its trim table and "
                "boundaries span a single sweep)",
                [lo, hi],
            )
        return controller.pack(), (float(lo), float(hi)), tuple(p.attitude_deg), Weights()
    design = getattr(controller, "design", None)
    by_design = hasattr(design, "schedule_table") and hasattr(controller, "options")
    if not (by_design or isinstance(controller, ScheduledGainLaw)):
        raise ConfigError(
            name,
            "must fly a packed gain schedule (lpv_ref9, lqr, pdlf, lti_gains)",
            getattr(controller, "name", type(controller).__name__),
        )
    spec = getattr(controller, "spec", None)
    weights = next(
        (
            w
            for w in (
                getattr(spec, "weights", None),
                getattr(getattr(spec, "layout", None), "weights", None),
            )
            if isinstance(w, Weights)
        ),
        Weights(),
    )
    if by_design:
        options = controller.options()
        table, rng, attitude = (
            design.schedule_table(),
            options["sweep_range_deg"],
            options["attitude_deg"],
        )
    else:
        table, rng, attitude = (
            controller.pack(),
            controller.scheduled_range_deg(),
            controller.loop_attitude_deg(),
        )
    rng = tuple(rng) if sweep_range_deg is None else tuple(sweep_range_deg)
    return table, rng, tuple(attitude), weights
