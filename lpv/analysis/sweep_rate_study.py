"""The sweep-rate study's certified side.

For each sweep manoeuvre, its peak rate and every schedule's bound.

For the paper's 10 -> 20 deg sweep over 10 s and faster ones (2 s, 1 s, and a step command: the
fastest the sweep mechanism itself moves the wings), the sweep mechanism is integrated
(:func:`lpv.analysis.switching.sweep_switches`) for its peak rate ``nu`` and its switching times;
then, for each scheduled linear controller, the rate-bounded induced-L2 bound at that ``nu``
(:func:`lpv.analysis.rate_bounded.analyze_rate_bounded` on
:func:`lpv.gridded_build.schedule_system`), with the constant-X bound and the frozen-point lower
bound beside it, and for a regional design the dwell time
(:func:`lpv.analysis.switching.regional_certificate`) against the shortest time between switches.
The measured responses (tracking error, moments) of the same manoeuvres come from the simulator;
nonlinear controllers (PT-ADP) have no certificate here and are only simulated.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from lpv.analysis.hinf import hinf_norm
from lpv.analysis.rate_bounded import analyze_rate_bounded
from lpv.analysis.switching import regional_certificate, sweep_switches
from lpv.gridded import constant_basis
from lpv.gridded_build import controller_schedule, schedule_system
from lpv.synthesis.regional import RegionalDesign

__all__ = ["SWEEP_DURATIONS_S", "certified_sweep_study"]

#: The printed manoeuvre and faster ones [s]; 1e-3 s is a step command (the mechanism's own
#: response).
SWEEP_DURATIONS_S = (10.0, 2.0, 1.0, 1e-3)


def _rate_bounded_row(
    job, nominal, start_deg: float, end_deg: float, grid_points: int, basis: str
) -> dict:
    """One (manoeuvre, controller) row of :func:`certified_sweep_study`."""
    name, controller, duration, nu = job
    table, sweep_range, attitude, weights = controller_schedule(controller, f"controllers.{name}")
    design = getattr(controller, "design", None)
    grid = np.linspace(*sweep_range, grid_points)
    system = schedule_system(
        nominal,
        table,
        grid,
        weights=weights,
        attitude_deg=attitude,
        rate_bound_deg_s=nu,
        basis=basis,
        label=name,
    )
    bound = analyze_rate_bounded(system)
    # constant X: no dX/dsigma term, but the plant's own rate term A_rate at +-nu stays in
    constant = analyze_rate_bounded(system.with_basis(constant_basis(grid.size)))
    frozen = max(
        hinf_norm(system.A[k], system.B[k], system.C[k], system.D[k]).value
        for k in range(grid.size)
    )
    row = {
        "controller": name,
        "duration_s": duration,
        "peak_rate_deg_s": nu,
        "gamma": bound.gamma_certified if bound.certified else None,
        "status": bound.status,
        "gamma_constant_X": constant.gamma_certified if constant.certified else None,
        "frozen_lower_bound": frozen,
    }
    if isinstance(design, RegionalDesign) and design.certified:
        switches = sweep_switches(
            design.spec.boundaries_deg,
            nominal=nominal,
            start_deg=start_deg,
            end_deg=end_deg,
            duration_s=duration,
        )
        cert = regional_certificate(design, nominal=nominal, rate_bound_deg_s=nu)
        dwell = cert.get("with_rate_terms", cert["with_frozen_decay"])["dwell_time_s"]
        row.update(
            dwell_time_s=dwell,
            min_switch_interval_s=switches.min_interval_s,
            dwell_met=None
            if switches.min_interval_s is None or dwell is None
            else bool(switches.min_interval_s >= dwell),
        )
    return row


def certified_sweep_study(
    nominal,
    controllers: dict,
    *,
    durations=SWEEP_DURATIONS_S,
    start_deg: float = 10.0,
    end_deg: float = 20.0,
    grid_points: int = 9,
    basis: str = "1,s,s2",
    mapper=None,
) -> list[dict]:
    """One row per (manoeuvre, controller): peak sweep rate, certified gamma, bounds, dwell check.

    Parameters
    ----------
    nominal : VehicleModel
        The model the schedules are analysed on.
    controllers : dict
        Name -> a scheduled linear controller (its ``design.schedule_table()``, ``options()`` with
        ``sweep_range_deg`` and ``attitude_deg``, and ``spec.weights``), for example ``lpv_ref9``,
        ``lqr`` or :class:`lpv.controllers.pdlf.Pdlf`, or any other
        :class:`lpv.controllers.scheduled.ScheduledGainLaw`
        (:func:`lpv.gridded_build.controller_schedule`).
    durations : sequence of float
        Sweep-command durations [s].
    start_deg, end_deg : float
        The manoeuvre [deg].
    grid_points : int
        Analysis sweeps over each controller's range.
    basis : str
        Basis of the analysis certificate.
    mapper : callable, optional
        ``mapper(function, items) -> list`` in the order of ``items``, to run the analyses in
        parallel (for example :func:`analysis.backends.parallel_map` with its workers bound); the
        default runs them one after another here. Every analysis is independent, so the rows do
        not depend on it.

    Returns
    -------
    list of dict
        One row per manoeuvre and controller (controllers in the outer loop): ``controller``,
        ``duration_s``, ``peak_rate_deg_s`` [deg/s], ``gamma`` (rate-bounded, None when not
        certified), ``status``, ``gamma_constant_X`` (X constant, the plant's rate term in),
        ``frozen_lower_bound`` (the worst frozen-point H-infinity norm), and for a certified
        regional design ``dwell_time_s``, ``min_switch_interval_s`` [s] and ``dwell_met``.

    Raises
    ------
    ConfigError
        For a controller without a packed gain schedule.
    """
    mapper = mapper or (lambda function, items: [function(item) for item in items])
    for (
        name,
        controller,
    ) in controllers.items():  # a controller that is not scheduled is refused here
        controller_schedule(controller, f"controllers.{name}")
    rates = {
        d: sweep_switches(
            (), nominal=nominal, start_deg=start_deg, end_deg=end_deg, duration_s=d
        ).peak_rate_deg_s
        for d in dict.fromkeys(durations)
    }
    jobs = [
        (name, controller, d, rates[d])
        for name, controller in controllers.items()
        for d in durations
    ]
    return mapper(
        partial(
            _rate_bounded_row,
            nominal=nominal,
            start_deg=start_deg,
            end_deg=end_deg,
            grid_points=grid_points,
            basis=basis,
        ),
        jobs,
    )
