"""Assemble the paper report: run everything, then write the folder atomically."""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import time
from contextlib import nullcontext
from importlib import metadata
from pathlib import Path

from pydantic import ValidationError
from tqdm import tqdm

from analysis import paper_studies as studies
from analysis.backends import shared_pool
from analysis.claim_settings import withhold
from analysis.claims import claims
from analysis.montecarlo_tables import (
    MONTECARLO_SETTING,
    montecarlo_claim_fractions,
)
from analysis.progress import progress_mode, stage_line
from analysis.runs import LoopCompilation, forget_runs
from safeio import audit
from safeio.description import validation_error
from workbench.config import controller_params, scenario_from_config
from workbench.report import comparison_sections as fair
from workbench.report import implementation_sections, paper, robustness_sections, study_sections
from workbench.report.document import Section, to_html, to_markdown
from workbench.report.output import atomic_folder, check_target, write_csv, write_json, write_toml
from workbench.report.settings import ReportSettings
from workbench.report.stages import pdlf_params, study_schedule

TITLE = (
    "Adaptive prescribed-time agile control for hypersonic morphing vehicles: reproduction report"
)
PAPER = "Adaptive Prescribed-Time Agile Control for Hypersonic Morphing Vehicles"
REFERENCES = [
    (
        "[9] Wang et al.: regional LPV state-feedback controllers designed by LMIs, switched with "
        "overlap on the sweep angle (here `lpv_ref9`)."
    ),
    (
        "[13] Zhang et al.: extended state observers with finite-time control, for a "
        "variable-sweep vehicle (here `esoft`)."
    ),
]
_PACKAGES = (
    "hmv-workbench",
    "numpy",
    "scipy",
    "control",
    "cvxpy",
    "clarabel",
    "numba",
    "matplotlib",
    "jinja2",
)


def _versions() -> dict:
    out = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    try:
        rev = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            cwd=Path(__file__).resolve().parent,
            timeout=5,
            check=False,
        )
        out["git_revision"] = rev.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        out["git_revision"] = None
    return out


def load_settings(data: dict, quick: bool) -> ReportSettings:
    """The report settings of a configuration: its ``[report]`` table, validated.

    Parameters
    ----------
    data : dict
        The configuration; a missing ``report`` table gives the defaults.
    quick : bool
        Return the coarse settings of :meth:`~workbench.report.settings.ReportSettings.quick`
        instead (for tests).

    Returns
    -------
    ReportSettings
        The validated settings.

    Raises
    ------
    ConfigError
        The first invalid field, as ``report.<field>`` with its allowed range.
    """
    try:
        settings = ReportSettings.model_validate(data.get("report", {}))
    except ValidationError as exc:
        raise validation_error(exc, "report", ReportSettings) from None
    return settings.quick() if quick else settings


class _Progress:
    """The stages' timings; shown as tqdm ("bar"), one line per stage ("lines") or not ("off")."""

    def __init__(self, total: int, mode: str):
        self.bar = tqdm(
            total=total, disable=mode != "bar", unit="step", leave=False, file=sys.stderr
        )
        self.total, self.done, self.lines = total, 0, mode == "lines"
        self.timings: dict[str, float] = {}
        self._start = self._last = time.perf_counter()

    def __call__(self, label: str, seconds: float | None = None) -> None:
        """Stage ``label`` finished; it took ``seconds`` [s] (default: since the last stage
        finished; a stage that ran beside others gives its own)."""
        now = time.perf_counter()
        took = now - self._last if seconds is None else seconds
        self.timings[label] = round(took, 3)
        if self.lines:
            stage_line("report", label, took, now - self._start)
        self._last = now
        self.bar.set_description_str(label[:40])
        self.done += 1
        if self.done > self.total:  # a stage more than counted: grow, never show "13 of 12"
            self.total = self.bar.total = self.done
        self.bar.update(1)

    def close(self):
        """End the bar at the stages done (a skipped stage shortens it; it never overshoots)."""
        self.total = self.bar.total = self.done
        self.bar.refresh()
        self.bar.close()


def build_paper_report(
    out: Path, data: dict, *, quick: bool = False, force: bool = False, progress: bool | None = None
) -> dict:
    """Regenerate the paper report into ``out``; returns the ``metrics.json`` content.

    Parameters
    ----------
    out : Path
        Report folder (replaced atomically).
    data : dict
        Configuration (``[scenario]``, ``[controllers.*]``, ``[report]`` tables).
    quick : bool
        Coarse study grids (for tests).
    force : bool
        Write into ``out`` beside files the workbench did not make (they are kept).
    progress : bool, optional
        True: a progress bar; False: nothing; default: the bar when stdout and stderr are
        terminals, else one line per stage on stderr (:func:`analysis.progress.progress_mode`).

    Returns
    -------
    dict
        The ``metrics.json`` content: ``workbench_version``, ``versions`` (Python, packages, git
        revision), ``config`` (the ``config.toml`` tables), ``methods`` (method_metrics of each
        paper run and, when the Pareto study ran, of each matched member ``<baseline>_matched``),
        ``failures`` ({method: divergence message}), ``options`` (every controller's option values),
        ``claims`` (:func:`analysis.claims.claims`), ``studies`` (``lemma1``, ``prescribed_time``,
        ``initial_error``, ``trim``, ``ablation_c2``, ``exponent``, ``adp``, ``bandwidth``,
        ``bandwidth_realistic``, ``montecarlo``, ``comparison``, ``energy_located``,
        ``flight_computer``, ``margins``, ``robustness``, ``sweep_rate``), ``wall_time_s`` [s] and
        ``timings_s`` (per stage [s]).

    Raises
    ------
    ConfigError
        When ``out`` may not be written (:func:`~workbench.report.output.check_target`) or a table
        of ``data`` is invalid (``[report]``, ``[scenario]``, ``[controllers.*]``), checked before
        any run; when the scenario's command cannot be trimmed (claim C4's study). ``out`` is then
        left as it was.
    """
    check_target(out, force=force)  # before minutes of runs, not after
    started = time.perf_counter()
    settings = load_settings(data, quick)
    scenario = scenario_from_config(data, default="paper")
    methods = list(dict.fromkeys(settings.methods + settings.study_methods))
    params = {m: controller_params(data, m) for m in methods}
    workers = settings.workers or os.cpu_count() or 1
    clock = _StageClock()
    # every loop starts compiling now, on the workers: lpv_of's first (a long design, made by the
    # worker that compiles its loop), then the paper methods' loops, ptadp's (the longest to
    # compile) first and the scheduled-gain law's flown by lqr (its quickest design), pdlf last.
    # Meanwhile this process builds the paper runs' controllers and pdlf (flown by the studies),
    # so that every worker forked later inherits them
    first = [m for m in ("ptadp", "esoft", "lqr") if m in methods]
    compile_order = first + [m for m in methods if m not in first]
    with audit.label("compiling"):
        compilation = LoopCompilation(
            scenario,
            [(m, params[m]) for m in compile_order] + [("pdlf", pdlf_params(settings, params))],
            workers,
            built_by_workers=[(m, params.get(m) or {}) for m in settings.studied_only(methods)],
        )
    with compilation:
        with audit.label("controllers"):  # validates all first
            built = {m: studies.controller(m, scenario.vehicle, params[m]) for m in methods}
            T_c = float(studies.controller("ptadp", scenario.vehicle, params.get("ptadp")).T_c)
        clock.done("controllers")
        bar = _Progress(total=len(methods) + 18, mode=progress_mode(progress))
        try:
            with atomic_folder(Path(out), force=force) as tmp:
                with audit.label("compiling"):
                    compilation.finish()
                clock.done("compiling")
                # in this process, before the pool forks its workers: they inherit the compiled
                # loops and these runs (kept: an identical run later returns them,
                # analysis.runs.keep_runs)
                with audit.label("paper runs"):
                    results, failures = paper.paper_runs(scenario, methods, params, bar, keep=True)
                clock.done("paper runs")
                metrics = paper.metrics_of(results)
                shown = {m: results[m] for m in settings.methods if m in results}
                try:
                    with _pool(workers) as pool:
                        plan = study_schedule(
                            pool,
                            bar,
                            tmp=tmp,
                            scenario=scenario,
                            settings=settings,
                            params=params,
                            built=built,
                            results=results,
                            shown=shown,
                            T_c=T_c,
                            workers=workers,
                        )
                        done = plan.run()
                finally:
                    forget_runs()
                timings = {**clock.timings, **plan.timings(), "all": clock.since_start()}
                fig_files = done["figures 3-14"]
                lemma_rows, tc_rows = done["Lemma 1"], done["T_c study"]
                c4, trims = done["initial-error study"]
                exp_study, adp_study = done["exponent study"], done["ADP study"]
                ablation = done["C2 ablation"]
                bw_study, bw_realistic = done["bandwidth study"], done["bandwidth (realistic)"]
                mc = done["Monte Carlo"]
                fair_studies = _fair_studies(done, metrics)
                c4_methods = [m for m in settings.methods if m in results]
                realistic = (
                    fair_studies["realistic"]["methods"].get("ptadp", {}).get("realistic", {})
                )
                mc_claims = (
                    None
                    if mc is None
                    else montecarlo_claim_fractions(
                        mc["table"], T_c, resamples=settings.bootstrap_resamples, seed=settings.seed
                    )
                )
                claim_rows = claims(
                    metrics,
                    T_c,
                    c4=c4,
                    bandwidth=bw_study.get("ptadp"),
                    c2_ablation=ablation,
                    sweeps_deg=settings.bandwidth_sweeps_deg,
                    ratio_max=settings.bandwidth_ratio_max,
                    variation_max=settings.bandwidth_variation_max,
                    realistic={
                        "metrics": realistic.get("metrics"),
                        "bandwidth": bw_realistic["ptadp"],
                    },
                    montecarlo=mc_claims,
                    montecarlo_setting=MONTECARLO_SETTING.format(runs=settings.montecarlo_runs),
                    energy_located=fair_studies["energy_located"],
                )
                shortened = paper.shortened_studies(settings, load_settings(data, False))
                withhold(claim_rows, shortened, "quick")
                ref9_note = fair.printed_baseline_note(
                    metrics, fair_studies["comparison"], None if mc is None else mc["percentiles"]
                )
                sections = [
                    paper.claims_section(claim_rows),
                    paper.comparison_section(
                        results,
                        failures,
                        metrics,
                        T_c,
                        fig_files,
                        notes=[ref9_note] if ref9_note else [],
                    ),
                    study_sections.lemma1_section(lemma_rows, settings.lemma1_T_c_s, tmp),
                    study_sections.prescribed_time_section(tc_rows, tmp),
                    study_sections.initial_offset_section(c4, trims, c4_methods, T_c, tmp),
                    study_sections.exponent_section(exp_study, T_c, tmp),
                    study_sections.ablation_section(ablation),
                    study_sections.adp_section(adp_study, T_c, tmp),
                    robustness_sections.bandwidth_section(
                        bw_study, settings.bandwidth_sweeps_deg, tmp, realistic=bw_realistic
                    ),
                ]
                if fair_studies["comparison"] is not None:
                    sections.insert(2, fair.pareto_section(fair_studies["comparison"], tmp))
                implementation = done["implementation study"]
                robustness = _robustness(
                    methods,
                    results,
                    scenario,
                    settings,
                    bw_study,
                    bw_realistic,
                    fair_studies,
                    implementation,
                )
                sections += [
                    fair.realistic_section(fair_studies["realistic"]),
                    fair.margins_section(fair_studies["margins"]),
                    robustness_sections.robustness_section(robustness),
                    fair.sweep_rate_section(
                        fair_studies["sweep_rate"], fair_studies["sweep_rate_certified"], tmp
                    ),
                ]
                if mc is not None:
                    sections.append(robustness_sections.montecarlo_section(mc, settings, tmp))
                sections.append(implementation_sections.implementation_section(implementation, tmp))
                options = {m: c.options() for m, c in built.items()}
                sections.append(paper.options_section(options, scenario))
                versions = _versions()
                config = {
                    "scenario": {"base": scenario.name, **scenario.model_dump(mode="json")},
                    "controllers": {m: p for m, p in params.items() if p},
                    "report": settings.model_dump(mode="json"),
                }
                wall = time.perf_counter() - started
                sections.insert(0, _header(scenario, settings, versions, quick, wall))
                result = {
                    "workbench_version": versions["hmv-workbench"],
                    "versions": versions,
                    "config": config,
                    "methods": metrics,
                    "failures": failures,
                    "options": options,
                    "claims": claim_rows,
                    "studies": {
                        "lemma1": lemma_rows,
                        "prescribed_time": tc_rows,
                        "initial_error": c4,
                        "trim": trims,
                        "ablation_c2": ablation,
                        "exponent": {k: v for k, v in exp_study.items() if k != "results"},
                        "adp": {k: v for k, v in adp_study.items() if k != "results"},
                        "bandwidth": bw_study,
                        "bandwidth_realistic": bw_realistic,
                        "montecarlo": None
                        if mc is None
                        else {
                            "distributions": mc["distributions"],
                            "runs": settings.montecarlo_runs,
                            "seed": settings.seed,
                            "summary": mc["summary"].to_dict(orient="records"),
                            "percentiles": mc["percentiles"],
                        },
                        "comparison": fair_studies["comparison"],
                        "energy_located": fair_studies["energy_located"],
                        "flight_computer": fair_studies["realistic"],
                        "implementation": implementation,
                        "margins": fair_studies["margins"],
                        "robustness": robustness,
                        "sweep_rate": {
                            "runs": fair_studies["sweep_rate"],
                            "certified": fair_studies["sweep_rate_certified"],
                        },
                    },
                    "wall_time_s": wall,
                    "timings_s": timings,
                }
                bar("writing")
                (tmp / "report.md").write_text(to_markdown(TITLE, sections), encoding="utf-8")
                (tmp / "report.html").write_text(to_html(TITLE, sections, tmp), encoding="utf-8")
                write_json(tmp / "metrics.json", result)
                write_csv(tmp / "metrics.csv", result)
                write_toml(tmp / "config.toml", config)
        finally:
            bar.close()
    return result


def _robustness(
    methods, results, scenario, settings, bw_study, bw_realistic, fair_studies, implementation
) -> dict:
    """Every method's robustness beside its nominal run.

    By :func:`analysis.margins_table.robustness_summary`, from the runs already made: the paper
    runs' limit cycles are read from ``results``.
    """
    from analysis.flight_computer_runs import run_limit_cycles
    from analysis.margins_table import robustness_summary

    realistic = fair_studies["realistic"]
    sweeps = sorted(settings.bandwidth_sweeps_deg)
    return robustness_summary(
        methods,
        bandwidth=bw_study,
        bandwidth_realistic=bw_realistic,
        margins=fair_studies["margins"],
        flight=realistic,
        ideal_limit_cycles={m: run_limit_cycles(r, scenario.plant) for m, r in results.items()},
        computer_delay_s=realistic["settings"]["realistic"]["flight_computer"]["delay_s"],
        sweep_deg=sweeps[len(sweeps) // 2],
        implementation=implementation,
    )


def _pool(workers: int):
    """The shared process pool of the report's studies (none for one worker: they run here)."""
    return shared_pool(workers) if workers > 1 else nullcontext(None)


def _thread_and_children_cpu() -> float:
    """CPU time [s] of this thread and of this process's finished child processes."""
    t = os.times()
    return time.thread_time() + t.children_user + t.children_system


class _StageClock:
    """Wall and CPU time of the stages run in this thread before the schedule (the compiling,
    in child processes, and the paper runs)."""

    def __init__(self):
        self.timings: dict[str, dict] = {}
        self._start = self._last = time.perf_counter()
        self._cpu = _thread_and_children_cpu()

    def done(self, label: str) -> None:
        now, cpu = time.perf_counter(), _thread_and_children_cpu()
        self.timings[label] = {
            "start_s": round(self._last - self._start, 3),
            "end_s": round(now - self._start, 3),
            "wall_s": round(now - self._last, 3),
            "cpu_s": round(cpu - self._cpu, 3),
        }
        self._last, self._cpu = now, cpu

    def since_start(self) -> dict:
        """Wall [s] since the clock started and the CPU [s] of this process and its finished
        children (the shared pool's workers, once it is closed)."""
        t = os.times()
        return {
            "wall_s": round(time.perf_counter() - self._start, 3),
            "cpu_s": round(t.user + t.system + t.children_user + t.children_system, 3),
        }


def _fair_studies(done: dict, metrics: dict) -> dict:
    """The fair comparison's results from the schedule's stages: the Pareto study, the matched
    members' runs (their metrics added to ``metrics`` as ``<family>_matched``), C3's energy
    located, the realistic flight computer, the simulated margins and the sweep-rate study (the
    printed members' rows first, then the matched members')."""
    comparison, matched_runs = done["Pareto study"], done["matched runs"]
    out = {"comparison": comparison, "energy_located": None}
    if matched_runs is not None:
        runs = matched_runs["runs"]
        metrics.update(
            {label: run["metrics"] for label, run in runs.items() if run["status"] == "ok"}
        )
        for label, run in runs.items():
            if label.endswith("_matched"):
                comparison["matched"][label[: -len("_matched")]]["full_run_status"] = run["status"]
        out["energy_located"] = matched_runs["energy_located"]
    out["realistic"], out["margins"] = done["flight computer"], done["margins"]
    printed, matched = done["sweep-rate study"], done["sweep-rate (matched)"]
    out["sweep_rate"] = printed["runs"] + matched["runs"]
    out["sweep_rate_certified"] = printed["certified"] + matched["certified"]
    return out


def _header(scenario, settings, versions, quick, wall) -> Section:
    s = Section("About this report")
    s.text(
        f"A reproduction of *{PAPER}*: its prescribed-time sliding-mode controller with "
        "actor-critic ADP (`ptadp`) against the paper's two comparison controllers and a "
        "scheduled LQR (`lqr`). The paper's references, as it describes them:"
    )
    s.text("\n".join(f"- {r}" for r in REFERENCES))
    s.text(
        "Generated by `python -m workbench.report paper`"
        + (" with `--quick` (coarse study grids)" if quick else "")
        + f" in {wall:.1f} s. [config.toml](config.toml) beside this page reproduces it; "
        "[metrics.json](metrics.json) and [metrics.csv](metrics.csv) hold every number shown."
    )
    ref = scenario.reference
    s.text(
        f"Scenario `{scenario.name}`: {scenario.duration_s:g} s at dt = {scenario.dt_s * 1e3:g} ms "
        f"(RK4), initial attitude {scenario.initial_attitude_deg} deg, command "
        f"{ref.attitude_deg} deg, sweep {ref.sweep_start_deg:g} -> {ref.sweep_end_deg:g} deg over "
        f"{ref.sweep_t0_s:g}-{ref.sweep_t0_s + ref.sweep_duration_s:g} s; "
        f"plant mismatch {scenario.mismatch.model_dump()}."
    )
    s.table(["package", "version"], [[k, v] for k, v in versions.items()])
    return s
