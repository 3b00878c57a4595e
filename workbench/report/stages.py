"""The report's studies as the stages of one schedule (:func:`study_schedule`), and the stage
functions that run them.

A stage is a function of the results of the stages it comes after; the independent ones run
together on the report's shared process pool. This module is the one place a study is added to
the report; :func:`workbench.report.build.build_paper_report` reads each stage's result.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from analysis import paper_figures
from analysis import paper_studies as studies
from analysis.ablation import c2_ablation
from analysis.backends import parallel_map
from analysis.implementation_study import implementation_study
from analysis.lemma1 import lemma1_study
from analysis.montecarlo_tables import montecarlo_percentiles
from analysis.study.schedule import Schedule
from analysis.trim import scenario_trim, trim_check


def study_schedule(
    pool, bar, *, tmp, scenario, settings, params, built, results, shown, T_c, workers
) -> Schedule:
    """Every study of the report, as a stage of one schedule.

    This is the one place a study is added: a stage is a function of the results of the stages
    it comes ``after``; the independent ones run together on the shared ``pool``. ``priority``
    orders their runs in the pool: 0 for the chain that decides the report's wall time (the
    Pareto study, then what flies its matched members), higher for the studies that fill the
    cores around it (the Monte Carlo last). Each stage's result is read by
    :func:`workbench.report.build.build_paper_report` from
    :meth:`~analysis.study.schedule.Schedule.run`'s result.

    Parameters
    ----------
    pool : analysis.backends.SharedPool or None
        The report's shared pool (None: the stages run one after the other).
    bar : callable
        Called with a stage's name and wall time [s] when it finishes.
    tmp : Path
        The report folder being written (figures are drawn into it).
    scenario : Scenario
        The paper scenario.
    settings : ReportSettings
        The ``[report]`` settings.
    params : dict
        ``{method: parameters}`` of every method.
    built : dict
        ``{method: controller}`` of every method, built by the report's process.
    results : dict
        ``{method: SimResult}`` of the paper runs that completed.
    shown : dict
        The paper runs drawn in figures 3-14.
    T_c : float
        PT-ADP's prescribed time [s].
    workers : int
        Processes of the studies.

    Returns
    -------
    analysis.study.schedule.Schedule
        Not yet run.
    """
    from analysis.flight_computer_runs import realistic_comparison
    from analysis.margins_table import margins_table

    ptadp = params.get("ptadp")
    plan = Schedule(pool, on_done=lambda name, timing: bar(name, timing["wall_s"]))
    plan.add("Pareto study", lambda _: _pareto(scenario, settings, params, workers), priority=0)
    plan.add(
        "matched runs",
        lambda d: _matched_runs(d["Pareto study"], scenario, params, workers, T_c),
        after=("Pareto study",),
        priority=0,
    )
    plan.add(
        "sweep-rate (matched)",
        lambda d: _sweep_rate(
            {f"{m} (matched)": (m, p) for m, p in _matched(d["Pareto study"]).items()},
            scenario,
            settings,
            workers,
        ),
        after=("Pareto study",),
        priority=0,
    )
    plan.add(
        "sweep-rate study",
        lambda _: _sweep_rate(_sweep_rate_printed(settings, params), scenario, settings, workers),
        priority=1,
    )
    plan.add("figures 3-14", lambda _: _figures(shown, tmp, T_c, scenario), priority=1)
    plan.add(
        "Lemma 1",
        lambda _: lemma1_study(
            settings.lemma1_T_c_s,
            np.logspace(
                settings.lemma1_V0_min_exp, settings.lemma1_V0_max_exp, settings.lemma1_points
            ),
        ),
        priority=1,
    )
    plan.add(
        "T_c study",
        lambda _: studies.prescribed_time_study(scenario, settings.T_c_grid_s, ptadp, workers),
        priority=2,
    )
    c4_methods = [m for m in settings.methods if m in results]
    plan.add(
        "initial-error study",
        lambda _: _initial_error(scenario, settings, c4_methods, params, workers),
        priority=1,
    )
    plan.add(
        "exponent study", lambda _: studies.exponent_study(scenario, ptadp, workers), priority=1
    )
    plan.add("ADP study", lambda _: studies.adp_study(scenario, ptadp, workers=workers), priority=1)
    ablated = {**params.get("ptadp", {}), "c": tuple(built["ptadp"].options()["c"])}
    # after the ADP study: the runs it flew that are settings of the ablation are read, not flown
    plan.add(
        "C2 ablation",
        lambda d: c2_ablation(
            scenario, ablated, workers=workers, flown=studies.adp_runs(d["ADP study"], ptadp)
        ),
        after=("ADP study",),
        priority=1,
    )
    bw_methods = [m for m in settings.study_methods if m != "pd"]
    bw_spec = settings.bandwidth_spec()
    plan.add(
        "bandwidth study",
        lambda _: studies.bandwidth_study(
            scenario.vehicle,
            settings.bandwidth_sweeps_deg,
            bw_methods,
            params,
            workers,
            spec=bw_spec,
        ),
        priority=1,
    )
    plan.add(
        "bandwidth (realistic)",
        lambda _: studies.bandwidth_study(
            scenario.vehicle,
            settings.bandwidth_sweeps_deg,
            ["ptadp"],
            params,
            workers,
            spec=bw_spec.realistic(),
        ),
        priority=1,
    )
    measured = [m for m in settings.study_methods if m != "pd"]
    plan.add(
        "flight computer",
        lambda _: realistic_comparison(measured, base=scenario, params=params, workers=workers),
        priority=1,
    )
    plan.add(
        "margins",
        lambda _: margins_table(
            settings.margin_methods(),
            nominal=scenario.vehicle,
            spec=settings.margin_spec(),
            params={**params, "pdlf": pdlf_params(settings, params)},
            workers=workers,
        ),
        priority=1,
    )
    # after the flight computer: the realistic runs it flew are read, not flown again
    plan.add(
        "implementation study",
        lambda d: implementation_study(
            reduced=True,
            workers=workers,
            base=scenario,
            params={**params, "pdlf": pdlf_params(settings, params)},
            flown=d["flight computer"],
            spec=settings.implementation_margin_spec(),
        ),
        after=("flight computer",),
        priority=1,
    )
    plan.add("Monte Carlo", lambda _: _montecarlo(scenario, settings, params), priority=3)
    return plan


def _pareto(scenario, settings, params, workers):
    """The Pareto study with the matched members (None when no baseline is studied)."""
    from analysis.claims import BASELINES
    from analysis.comparison import comparison_study
    from analysis.tuning import PDLF_DESIGN_POINTS

    baselines = settings.matched_methods()
    if not baselines:
        return None
    pdlf_family = {
        **pdlf_params(settings, params),
        "n_points": min(settings.pdlf_points, PDLF_DESIGN_POINTS),
    }
    # its lpv_ref9 and pdlf members solve LMIs in forked workers: safe, every solve runs on one
    # thread (lpv.synthesis.lmi_problem.solver_options)
    return comparison_study(
        scenario,
        baselines,
        points=settings.comparison_points,
        workers=workers,
        rtol=settings.comparison_rtol,
        base_params={"pdlf": pdlf_family},
        bar_methods=[m for m in BASELINES if m in baselines],
    )


def _matched(comparison) -> dict:
    """``{family: parameters}`` of the Pareto study's matched members that qualified."""
    if comparison is None:
        return {}
    return {m: row["params"] for m, row in comparison["matched"].items() if row["status"] == "ok"}


def _matched_runs(comparison, scenario, params, workers, T_c):
    """The matched and single-bar members' metrics runs and C3's energy located (None without a
    Pareto study)."""
    from analysis.band_energy import located_runs
    from analysis.claims import BASELINES

    if comparison is None:
        return None
    matched = _matched(comparison)
    at_bars = {
        f"{m}_bar_{bar}": (m, row["params"])
        for m, rows in comparison["bars"].items()
        for bar, row in rows.items()
        if row["status"] == "ok"
    }
    runs = studies.metrics_runs(
        scenario, {**{f"{m}_matched": (m, p) for m, p in matched.items()}, **at_bars}, workers
    )
    located = {"ptadp": ("ptadp", params.get("ptadp", {}))}
    located.update({f"{m}_matched": (m, p) for m, p in matched.items() if m in BASELINES})
    return {
        "runs": runs,
        "energy_located": located_runs(scenario, located, 2.0 * T_c, workers=workers),
    }


def _sweep_rate_printed(settings, params) -> dict:
    """The sweep-rate study's members at their printed (or configured) parameters."""
    return {
        "ptadp": ("ptadp", params.get("ptadp", {})),
        "lqr": ("lqr", params.get("lqr", {})),
        "lpv_ref9 (printed)": ("lpv_ref9", params.get("lpv_ref9", {})),
        "pdlf": ("pdlf", pdlf_params(settings, params)),
    }


def _sweep_rate(members: dict, scenario, settings, workers) -> dict:
    """The sweep-rate study of ``members`` (``{label: (method, params)}``): their runs and the
    certificates of those with a static gain schedule
    (:func:`analysis.paper_studies.certified_members`)."""
    from analysis.runs import cached_controller
    from lpv.analysis.sweep_rate_study import certified_sweep_study

    linear = {
        label: cached_controller(method, scenario.vehicle, p)
        for label, (method, p) in studies.certified_members(members).items()
    }  # built here (pdlf solves its LMIs); their certificates' jobs carry them
    return {
        "runs": studies.sweep_rate_runs(
            scenario, members, settings.sweep_rate_durations_s, workers
        ),
        "certified": certified_sweep_study(
            scenario.vehicle,
            linear,
            durations=settings.sweep_rate_durations_s,
            grid_points=settings.sweep_rate_grid_points,
            mapper=partial(parallel_map, workers=workers),
        ),
    }


def _figures(shown, tmp, T_c, scenario) -> list:
    """Figures 3-14 drawn into ``tmp``: ``(figure number, file name)`` of each."""
    files = paper_figures.paper_figures(shown, tmp, prescribed_time_s=T_c, plant=scenario.plant)
    return [(number, f.name) for (number, _, _), f in zip(paper_figures.PAPER_FIGURES, files)]


def _initial_error(scenario, settings, c4_methods, params, workers):
    """Claim C4's study and the trims of every command the report uses."""
    c4 = studies.initial_offset_study(
        scenario, settings.initial_offsets_deg, c4_methods, params, workers
    )
    return c4, _trims(scenario, settings, c4["trim"])


def _trims(scenario, settings, command_trim: dict) -> list[dict]:
    """Trim of every command the report uses: the scenario's (runs, C4, C2 ablation), the bandwidth
    operating attitude through its sweeps, then the former C4 commands (moved, not trimmable)."""
    from analysis.bandwidth import BandwidthSpec

    operating = trim_check(
        scenario.vehicle, BandwidthSpec().attitude_deg, settings.bandwidth_sweeps_deg
    )
    former = [
        scenario_trim(studies.moved_command(scenario, e)) for e in settings.initial_offsets_deg
    ]
    return [command_trim, operating.as_dict()] + [t.as_dict() for t in former]


def _montecarlo(scenario, settings, params):
    """The seeded Monte Carlo study.

    ``None`` when ``montecarlo_runs`` is 0 or only ``pd`` is studied.
    """
    methods = [m for m in settings.study_methods if m != "pd"]
    if settings.montecarlo_runs == 0 or not methods:
        return None
    from analysis.study import DEFAULT_UNCERTAINTY, make_study, run_study, summary

    study = make_study(
        scenario,
        methods,
        distributions=DEFAULT_UNCERTAINTY,
        runs=settings.montecarlo_runs,
        seed=settings.seed,
        controller_params={m: params[m] for m in methods if params.get(m)},
        name="report-montecarlo",
    )
    backend = "serial" if settings.workers == 1 else "processes"
    # chunks of two runs: the shared pool dispatches the other studies' runs between them
    table = run_study(
        study, backend=backend, workers=settings.workers, progress=False, chunk_size=2
    )
    return {
        "table": table,
        "summary": summary(table, methods),
        "distributions": DEFAULT_UNCERTAINTY,
        "percentiles": montecarlo_percentiles(
            table, methods, resamples=settings.bootstrap_resamples, seed=settings.seed
        ),
    }


def pdlf_params(settings, params) -> dict:
    """The parameters ``pdlf`` is flown with: the report's ``pdlf_points`` unless
    ``[controllers.pdlf]`` sets them.

    Parameters
    ----------
    settings : ReportSettings
    params : dict
        ``{method: parameters}``.

    Returns
    -------
    dict
    """
    return {"n_points": settings.pdlf_points, **params.get("pdlf", {})}
