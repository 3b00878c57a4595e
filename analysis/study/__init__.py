"""Robustness studies: seeded Monte Carlo and parameter sweeps of the closed loop.

A :class:`Study` is a base scenario, uncertain parameters with probability
laws (:mod:`analysis.distributions`), a grid of parameter values, a list of
controllers and the metrics to keep. :func:`run_study` runs it on a backend
(:mod:`analysis.backends`: serial, local processes or a Dask cluster) and
returns a table with one row per run and controller; :func:`replay` re-runs
any single run alone and gives the same rows.

Parameters (study parameter names)
----------------------------------
``mismatch.<field>``
    A factor of :class:`nonlinear.vehicle.Mismatch` (``inertia``,
    ``Cm_alpha``, ``effectiveness``, ``Cl_beta`` ... ``Cn_r``): the plant
    differs from the controllers' nominal model.
``plant.<field>[i]``
    A :class:`~nonlinear.vehicle.VehicleModel` field of the plant only
    (``plant.d_amplitude[1]``, ``plant.d_phase[0]``, ``plant.K_us``); the
    controllers keep the base scenario's vehicle as their nominal model.
``vehicle.<field>[i]``
    A vehicle field of both the nominal model and the plant.
``reference.<field>[i]``
    A command field of :class:`~nonlinear.reference.Reference` (sweep profile
    ``reference.sweep_end_deg``, ``reference.sweep_duration_s`` ...).
``guards.<field>``
    A numeric guard limit of :class:`~nonlinear.scenario.Guards`.
``initial_error_deg[i]``
    The initial attitude error ``Omega_i(0) - Omega_c,i(0)`` [deg]: sets the
    initial attitude from the run's command.
``<scenario field>[i]``
    Any other :class:`~nonlinear.scenario.Scenario` field
    (``initial_attitude_deg[0]``, ``initial_rates_deg_s[2]``,
    ``initial_sweep_deg``).
``<controller>.<param>``
    A keyword parameter of a registered controller (``ptadp.T_c``); only
    that controller's rows change.

``[i]`` (0, 1, 2 = roll/x, pitch/y, yaw/z) is required for tuple fields.

Runs and random streams
-----------------------
The runs are the grid points (Cartesian product of the grid values, in the
order given) times ``runs`` replicates: run ``i`` is grid point
``i // runs``, replicate ``r = i % runs``. Replicate ``r`` draws parameter
``name`` from ``default_rng(SeedSequence(seed, spawn_key=(r, crc32(name))))``,
a child of ``SeedSequence(seed).spawn(runs)[r]``: every run has its own
independent stream, recorded in its row (``seed``, ``spawn_key``), so any run
can be replayed alone; all controllers of a run, and all grid points of a
replicate, see the same plant (common random numbers), and adding a
parameter leaves the others' draws unchanged.

Table
-----
Columns: ``run``, ``grid_point``, ``replicate``, ``controller``, ``status`` (``"ok"`` or
``"diverged"``), ``message`` (the divergence, else empty), ``diverged_at_s`` (NaN when ok),
``seed``, ``spawn_key``, one ``param.<name>`` column per study parameter (a controller parameter is
NaN on the other controllers' rows), the time each physical-limit guard of the scenario
(:class:`nonlinear.scenario.Guards`) was crossed, ``guard.alpha_s``, ``guard.rates_s``,
``guard.attitude_s`` [s] (0 when never; the runs' guard warnings are recorded there instead of being
printed), then the kept metrics of :func:`analysis.metrics.method_metrics` flattened with dots
(``roll.settling_time_s.0.1``, ``pitch.peak_moment_Nm``, ``saturation_fraction``,
``ptadp.peak_M_RL_Nm``): a settling time never reached is ``inf``, a metric a row does not have
(diverged run, or a metric of another controller) is NaN.

Metrics and logging
-------------------
A study's rows take their metrics from the simulator's stream (every step, no log kept:
:func:`analysis.metrics.stream_metrics`), the single-run metrics of the report exactly, and a
run's memory does not grow with its length. ``log_every`` sets only the log of
:func:`simulate_run` (a run inspected alone); metrics computed from a log decimated by
``log_every`` would move by up to :data:`SPARSE_LOGGING_TOLERANCE` (peaks and chattering of a
non-smooth moment are under-estimated when samples are skipped).
"""

from analysis.study.definition import Study, check_runs, load_study, make_study, run_values
from analysis.study.parameters import DEFAULT_UNCERTAINTY, Target, parse_target
from analysis.study.runner import (
    FIXED_COLUMNS,
    GUARD_COLUMNS,
    SPARSE_LOGGING_TOLERANCE,
    assemble,
    flatten_metrics,
    replay,
    run_rows,
    run_setup,
    run_study,
    simulate_run,
    warm_up,
)
from analysis.study.summaries import SUMMARY_METRICS, summary, worst_channel

__all__ = [
    "DEFAULT_UNCERTAINTY",
    "FIXED_COLUMNS",
    "GUARD_COLUMNS",
    "SPARSE_LOGGING_TOLERANCE",
    "SUMMARY_METRICS",
    "Study",
    "Target",
    "assemble",
    "check_runs",
    "flatten_metrics",
    "load_study",
    "make_study",
    "parse_target",
    "replay",
    "run_rows",
    "run_setup",
    "run_study",
    "run_values",
    "simulate_run",
    "summary",
    "warm_up",
    "worst_channel",
]
