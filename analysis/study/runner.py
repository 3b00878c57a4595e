"""Running a study: its rows, run by run, on a backend, saved as they finish.

:func:`run_study` checks the arguments and every run's scenario, warms up each controller's
compiled loop in this process (:func:`warm_up`), then hands chunks of runs to a backend
(:mod:`analysis.backends`) and assembles the table (:mod:`analysis.study`, "Table"); with an
output folder each chunk is saved as it finishes (:mod:`analysis.study.store`) and a rerun resumes.
"""

from __future__ import annotations

import fnmatch
import math
import sys
import time

import numpy as np
import pandas as pd
from tqdm import tqdm

from analysis.progress import progress_mode, stage_line
from analysis.runs import cached_controller, simulate_quietly
from analysis.study.definition import (
    Study,
    built_run,
    built_runs_token,
    check_runs,
    forget_built_runs,
    run_values,
)
from analysis.study.parameters import controller_kwargs, parse_target, scenario_for
from nonlinear.simulator import GUARD_NAMES
from safeio.errors import ConfigError, unknown_name

#: Columns every table starts with, and their dtypes.
FIXED_COLUMNS = {
    "run": "int64",
    "grid_point": "int64",
    "replicate": "int64",
    "controller": "str",
    "status": "str",
    "message": "str",
    "diverged_at_s": "float64",
    "seed": "str",
    "spawn_key": "str",
}
#: Time outside each guard's limit [s], by guard name.
GUARD_COLUMNS = {name: f"guard.{name}_s" for name in GUARD_NAMES}
#: How far metrics with ``log_every = 10`` may be from ``log_every = 1`` (dt = 1 ms), by
#: metric family: settling times [s, absolute]; steady accuracy, the integrals (RMS,
#: effort, energy) and the PT-ADP peaks [relative]; peak moment and chattering
#: [relative, below the full log's value only]; saturation fraction [absolute].
#: Measured on 12 paper-scenario Monte Carlo runs of pd, esoft, ptadp, lpv_ref9 and lqr:
#: at most 0.042 s (ptadp's t_s(0.01 deg), its error hovering at the band; t_s(0.1 deg)
#: 3e-4 s), 0.006, 0.005, 0.031, 0.16 (ptadp's chattering) and 2e-4.
SPARSE_LOGGING_TOLERANCE = {
    "settling_time_s": 0.05,
    "steady_accuracy_deg": 0.01,
    "integrals": 0.01,
    "ptadp": 0.05,
    "peak_moment_Nm": 0.05,
    "chattering_Nm_per_s": 0.2,
    "saturation_fraction": 0.005,
}


def run_setup(study: Study, run: int, token: str | None = None):
    """Everything run ``run`` simulates.

    Parameters
    ----------
    study : Study
        The study.
    run : int
        Run index, from 0.
    token : str, optional
        :func:`~analysis.study.definition.built_runs_token` of the study: the run's scenario is
        taken as :func:`~analysis.study.definition.check_runs` built it, when it is kept.

    Returns
    -------
    scenario : Scenario
        The run's scenario; its ``plant`` is the true vehicle.
    nominal : VehicleModel
        The controllers' nominal model.
    controller_kwargs : dict of str to dict
        Keyword parameters of each controller.
    values : dict of str to float
        The run's parameter values.
    """
    built = built_run(token, run)
    if built is None:
        values = run_values(study, run)
        scenario, nominal = scenario_for(study.base, values)
    else:
        scenario, nominal, values = built
    return (
        scenario,
        nominal,
        controller_kwargs(study.controllers, study.controller_params, values),
        values,
    )


def flatten_metrics(metrics: dict) -> dict:
    """:func:`~analysis.metrics.method_metrics` flattened with dots, ``None`` as ``inf``.

    ``{"channels": {"roll": {"settling_time_s": {"0.1": 1.2}}}}`` becomes
    ``{"roll.settling_time_s.0.1": 1.2}`` (the ``channels`` level is dropped).

    Parameters
    ----------
    metrics : dict
        The nested metrics of one run.

    Returns
    -------
    dict
        Flat metric names to values.
    """
    flat = {}

    def walk(prefix, node):
        for key, value in node.items():
            name = f"{prefix}{key}" if prefix or key != "channels" else ""
            if isinstance(value, dict):
                walk(f"{name}." if name else "", value)
            else:
                flat[name] = math.inf if value is None else float(value)

    walk("", metrics)
    return flat


def _keep(study: Study, name: str) -> bool:
    return any(fnmatch.fnmatchcase(name, pattern) for pattern in study.metrics)


def _controller(setup, name: str):
    _, nominal, kwargs, _ = setup
    return cached_controller(name, nominal, kwargs[name])


def simulate_run(study: Study, run: int, controller: str, *, log_every: int | None = None):
    """The :class:`~nonlinear.result.SimResult` of one run and controller (to inspect it).

    Raises :class:`~safeio.errors.DivergenceError` when the run diverges.

    Parameters
    ----------
    study : Study
        The study.
    run : int
        Run index, from 0.
    controller : str
        One of the study's controllers.
    log_every : int, optional
        Logging decimation (default: the study's).

    Returns
    -------
    nonlinear.result.SimResult
        The logged run.
    """
    from nonlinear.simulator import simulate

    if controller not in study.controllers:
        raise unknown_name("controller", controller, study.controllers)
    setup = run_setup(study, run)
    return simulate(
        setup[0],
        _controller(setup, controller),
        log_every=study.log_every if log_every is None else log_every,
    )


def run_rows(study: Study, runs) -> list[dict]:
    """Table rows of some runs (every controller of each); the unit of work of a backend.

    Each run keeps no log: its metrics are streamed by the simulator
    (:func:`analysis.metrics.stream_metrics`, equal to the full log's
    :func:`~analysis.metrics.method_metrics` up to round-off in the integrals), so memory does
    not grow with the run's length.

    Parameters
    ----------
    study : Study
        The study.
    runs : iterable of int
        Run indices.

    Returns
    -------
    list of dict
        One row per run and controller.
    """
    from analysis.metrics import stream_metrics, stream_spec

    spec = stream_spec(steady_window_s=study.steady_window_s)
    kept = {}  # metric name -> whether the study keeps it (the same names every run)
    token = built_runs_token(study)
    rows = []
    for run in runs:
        setup = run_setup(study, run, token)
        replicate = run % study.runs
        head = {
            "run": int(run),
            "grid_point": int(run // study.runs),
            "replicate": int(replicate),
            "seed": str(study.seed),
            "spawn_key": str(replicate),
            **{f"param.{k}": float(v) for k, v in setup[3].items()},
        }
        for name in study.controllers:
            row = {
                **head,
                "controller": name,
                "status": "ok",
                "message": "",
                "diverged_at_s": math.nan,
            }
            # a parameter of another controller does not apply to this row
            row.update({f"param.{k}": math.nan for k in setup[3] if _owner(k) not in (None, name)})
            # no log: the metrics are streamed at every step (study.log_every is for simulate_run)
            outcome = simulate_quietly(
                setup[0], _controller(setup, name), log_every=None, stream=spec
            )
            if not outcome.ok:
                row.update(
                    status=outcome.status,
                    message=outcome.message,
                    diverged_at_s=outcome.diverged_at_s,
                )
            else:
                result = outcome.result
                crossed = result.meta.get("guards", {})
                row.update(
                    {
                        column: float(crossed[guard]["duration_s"]) if guard in crossed else 0.0
                        for guard, column in GUARD_COLUMNS.items()
                    }
                )
                flat = flatten_metrics(stream_metrics(result))
                for k in flat.keys() - kept.keys():
                    kept[k] = _keep(study, k)
                row.update({k: v for k, v in flat.items() if kept[k]})
            rows.append(row)
    return rows


def _owner(parameter: str) -> str | None:
    """The controller a study parameter belongs to (``"ptadp.T_c"`` -> ``"ptadp"``), else None."""
    target = parse_target(parameter)
    return target.controller if target.section == "controller" else None


def assemble(study: Study, rows, metric_names=()) -> pd.DataFrame:
    """The table of some rows (lists of dicts or DataFrames): sorted by run and
    controller order, fixed columns first, then the parameters, then
    ``metric_names`` (:func:`warm_up`; so that the columns do not depend on which
    runs diverged) and any other metric, dtypes fixed (module docstring).

    Parameters
    ----------
    study : Study
        The study.
    rows : iterable
        Rows: lists of dicts or DataFrames.
    metric_names : sequence of str, optional
        Metric columns every table has.

    Returns
    -------
    pandas.DataFrame
        The table.
    """
    frames = [r if isinstance(r, pd.DataFrame) else pd.DataFrame(r) for r in rows]
    frames = [f for f in frames if len(f)]
    columns = [
        *FIXED_COLUMNS,
        *(f"param.{p}" for p in study.parameters),
        *GUARD_COLUMNS.values(),
        *metric_names,
    ]
    if not frames:
        return pd.DataFrame({c: pd.Series(dtype=FIXED_COLUMNS.get(c, "float64")) for c in columns})
    table = pd.concat(frames, ignore_index=True)
    table = table.drop_duplicates(subset=["run", "controller"], keep="first")
    order = {c: i for i, c in enumerate(study.controllers)}
    table = table.assign(_order=table["controller"].map(order)).sort_values(["run", "_order"])
    table = table.drop(columns="_order").reset_index(drop=True)
    others = [c for c in table.columns if c not in columns]
    table = table.reindex(columns=[*columns, *others])
    return table.astype({c: FIXED_COLUMNS.get(c, "float64") for c in table.columns})


def replay(study: Study, run: int) -> pd.DataFrame:
    """Re-run run ``run`` alone, in this process: its rows of the study's table.

    Parameters
    ----------
    study : Study
        The study.
    run : int
        Run index, from 0.

    Returns
    -------
    pandas.DataFrame
        The run's rows, one per controller.
    """
    if not isinstance(run, (int, np.integer)) or not 0 <= run < study.n_runs:
        raise ConfigError("run", f"must be an integer in [0, {study.n_runs - 1}]", run)
    return assemble(study, [run_rows(study, [int(run)])], warm_up(study))


# --- running a study -----------------------------------------------------------------------
def warm_up(study: Study) -> list[str]:
    """Compile (or load from the disk cache) each controller's simulation loop in this
    process, on a 20-step run; returns the kept flattened metric names, in
    controller order.

    Done in the parent before fanning out, so that workers load the cache
    instead of each compiling; checks that each controller builds with its
    parameters and that every metric pattern matches a metric.

    Parameters
    ----------
    study : Study
        The study.

    Returns
    -------
    list of str
        The kept flattened metric names.
    """
    from analysis.metrics import stream_metrics, stream_spec

    short = study.base.replace(duration_s=20 * study.base.dt_s)
    kwargs = controller_kwargs(study.controllers, study.controller_params, run_values(study, 0))
    names = []
    for name in study.controllers:
        ctrl = cached_controller(name, study.base.vehicle, kwargs[name])
        outcome = simulate_quietly(
            short, ctrl, log_every=None, stream=stream_spec(steady_window_s=short.duration_s)
        )
        if not outcome.ok:
            continue
        for key in flatten_metrics(stream_metrics(outcome.result)):
            if key not in names:
                names.append(key)
    for pattern in study.metrics:
        if names and not any(fnmatch.fnmatchcase(n, pattern) for n in names):
            raise ConfigError(
                "metrics", f"pattern {pattern!r} matches no metric; metrics are {names}"
            )
    return [n for n in names if _keep(study, n)]


def _chunks(runs: list[int], size: int) -> list[list[int]]:
    return [runs[k : k + size] for k in range(0, len(runs), size)]


def run_study(
    study: Study,
    backend="processes",
    workers: int | None = None,
    out=None,
    progress=None,
    *,
    scheduler: str | None = None,
    chunk_size: int | None = None,
    force: bool = False,
    on_chunk=None,
) -> pd.DataFrame:
    """Run a study and return its table (module docstring).

    Parameters
    ----------
    study : Study
    backend : {"serial", "processes", "dask"} or analysis.backends.Backend
        Where runs execute: this process, a local process pool (default), or
        Dask (``scheduler`` address, else a local Dask cluster).
    workers : int, optional
        Worker processes (default: all cores); ignored by ``"serial"`` and by
        an existing Dask scheduler.
    out : path-like, optional
        Output folder. Each finished chunk of runs is written at once as
        ``parts/part-NNNNNN.parquet``; at the end the parts are merged into
        ``results.parquet`` and ``results.csv``. Running the same study into
        the same folder resumes it: finished runs are read back, not re-run.
    progress : bool, optional
        True: a tqdm bar; False: nothing; default: the bar when stdout and stderr are terminals,
        else one line per finished chunk on stderr (:func:`analysis.progress.progress_mode`).
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://HOST:PORT``), for ``backend="dask"``.
    chunk_size : int, optional
        Runs per task (and per part file); default keeps about eight tasks per
        worker, at most 16 runs each.
    force : bool
        Replace results in ``out`` from an earlier (possibly different) study;
        they stay in place until this study has finished (an interrupted
        forced run leaves them intact).
    on_chunk : callable, optional
        ``on_chunk(done_runs, total_runs, chunk_runs)`` after each chunk is
        saved (runs finished in total, in the study, in this chunk).

    Returns
    -------
    pandas.DataFrame
        One row per run and controller, sorted by run then controller.

    Raises
    ------
    ConfigError
        A bad backend, ``workers``, ``scheduler`` or ``chunk_size``, ``out``
        holding another study without ``force`` (all checked before the
        warm-up), or invalid runs (checked before any run).
    """
    from analysis import backends
    from analysis.study.store import StudyStore

    # the cheap checks first, so that a bad argument is rejected before the warm-up compiles
    engine = backends.make_backend(
        backend, workers=workers, scheduler=scheduler
    )  # starts nothing yet
    if chunk_size is not None and (
        not isinstance(chunk_size, (int, np.integer))
        or isinstance(chunk_size, bool)
        or chunk_size < 1
    ):
        raise ConfigError("chunk_size", "must be an integer >= 1", chunk_size)
    if out is not None:
        StudyStore.check(out, study, force=force)
    # every run built once, here: the rows computed here or in workers forked from here take
    # the kept scenarios instead of building and validating them again
    check_runs(study, keep=True)
    try:
        metric_names = warm_up(study)
        if out is None:
            return assemble(
                study, _execute(study, engine, [], chunk_size, progress, on_chunk), metric_names
            )
        store = StudyStore(out, study, force=force)
        try:
            saved = store.read()
            parts = [
                saved,
                *_execute(
                    study,
                    engine,
                    set(saved["run"].tolist()),
                    chunk_size,
                    progress,
                    on_chunk,
                    store.write_part,
                ),
            ]
            table = assemble(study, parts, metric_names)
            store.finish(table)
        except BaseException:
            store.abandon()
            raise
        finally:
            store.close()
        return table
    finally:
        forget_built_runs()


def _execute(
    study: Study, engine, done, chunk_size, progress, on_chunk, save=None
) -> list[pd.DataFrame]:
    """Run the runs not in ``done`` on ``engine``; each finished chunk's rows as a frame,
    passed to ``save`` as it arrives (and, after an interruption, those that finished
    meanwhile)."""
    todo = [r for r in range(study.n_runs) if r not in done]
    if not todo:
        return []
    if chunk_size is None:
        chunk_size = max(1, min(16, math.ceil(len(todo) / (8 * engine.workers))))
    mode = progress_mode(progress)
    bar = tqdm(total=len(todo), unit="run", desc=study.name, disable=mode != "bar", file=sys.stderr)
    finished = len(done)
    frames = []
    start = last = time.perf_counter()
    kept = len(done)

    def keep(rows):
        nonlocal last, kept
        frame = pd.DataFrame(rows)
        if save is not None:
            save(frame)
        frames.append(frame)
        n = len(rows) // len(study.controllers)
        bar.update(n)
        kept += n
        if mode == "lines":
            now = time.perf_counter()
            stage_line(study.name, f"{kept}/{study.n_runs} runs", now - last, now - start)
            last = now
        return n

    try:
        with engine:
            try:
                for rows in engine.map_unordered(run_rows, study, _chunks(todo, int(chunk_size))):
                    n = keep(rows)
                    finished += n
                    if on_chunk is not None:
                        on_chunk(finished, study.n_runs, n)
            except BaseException:
                # interrupted: keep the chunks that finished meanwhile, then stop
                for rows in engine.salvage():
                    keep(rows)
                raise
    finally:
        bar.close()
    return frames
