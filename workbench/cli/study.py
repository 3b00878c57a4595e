"""``python -m workbench study montecarlo|sweep``: robustness studies from the command line.

Examples
--------
``python -m workbench study montecarlo --runs 1000 --controllers ptadp,esoft,lpv_ref9 --seed 1``
    1000 seeded runs over :data:`analysis.study.DEFAULT_UNCERTAINTY` (or the
    ``--dist`` laws), on all cores; ``--scheduler tcp://HOST:PORT`` runs the
    same study on a Dask cluster.
``python -m workbench study sweep --param ptadp.T_c=0.5:3:11``
    Convergence time against the prescribed time T_c.
``python -m workbench study bandwidth --controller ptadp --sweep-deg 15 --amplitude-nm 5 20 --json``
    Input sensitivity S_i and complementary sensitivity T_i of any controller measured on the
    nonlinear model at a frozen sweep (stepped sines, :mod:`analysis.bandwidth`): per frequency
    and amplitude the gain, phase, signal-to-noise ratio and 95 % interval, and omega_B, omega_BT;
    for a controller linear at a frozen sweep (:func:`hmv.registry.linear_controllers`) also the
    linear S_i, T_i and the measurement's errors against them.
``python -m workbench study margins --controller lqr --sweep-deg 15 --json``
    Delay and gain margins of any controller by bisection on the nonlinear closed loop
    (:mod:`analysis.simulated_margins`); for a controller linear at a frozen sweep also the
    linear margins and whether the simulated ones agree with them.

A configuration file (``--config``) may hold ``[scenario]``,
``[controllers.<name>]`` and a ``[study]`` table with the keys ``runs``,
``seed``, ``controllers``, ``metrics``, ``log_every``, ``steady_window_s``
and the sub-tables ``[study.distributions]`` and ``[study.grid]``
(``"mismatch.inertia" = "uniform:0.9:1.2"``); command-line options win.

The output folder (``--out``) receives ``study.json``, ``results.parquet``,
``results.csv`` and the summary figures; running the same command again
resumes an interrupted study (finished runs are kept) and a different study
needs ``--force``.
"""

from __future__ import annotations

import time
from pathlib import Path

from safeio.errors import ConfigError, unknown_name
from workbench.cli.help_format import examples, names
from workbench.cli.implementation import add_parser as add_implementation_parser
from workbench.cli.measured import add_bandwidth_parser, add_margins_parser
from workbench.cli.run_options import add_workers_option, workers_of

#: the one-line summary of ``study`` in the list of commands
SUMMARY = "Monte Carlo, parameter sweeps, measured bandwidth and margins"
#: The paper's three methods: the default controllers (those registered).
PAPER_METHODS = ("ptadp", "esoft", "lpv_ref9")
_STUDY_KEYS = (
    "runs",
    "seed",
    "controllers",
    "metrics",
    "log_every",
    "steady_window_s",
    "distributions",
    "grid",
)


def add_parser(subparsers) -> None:
    """Add the ``study`` command and its sub-commands.

    They are ``montecarlo``, ``sweep``, ``bandwidth`` and ``margins``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-commands of the top-level parser.
    """
    from analysis.backends import BACKENDS
    from hmv.registry import REGISTRY
    from nonlinear.scenario import SCENARIOS

    study = subparsers.add_parser(
        "study",
        help=SUMMARY,
        description=(
            "robustness studies on the nonlinear model: "
            "seeded Monte Carlo runs, parameter sweeps,\n"
            "the moment-input sensitivity and bandwidth "
            "measured by stepped sines, and delay and gain\n"
            "margins by bisection on the closed loop"
        ),
        epilog=examples(
            (
                "python -m workbench study montecarlo --runs 1000 --seed 1 --out mc/",
                "1000 seeded runs of the paper's three methods",
            ),
            (
                "python -m workbench study sweep --param ptadp.T_c=0.5:3:11 --out sweep/",
                "convergence time against the prescribed time T_c",
            ),
        ),
    )
    kinds = study.add_subparsers(dest="study_kind", required=True)
    add_margins_parser(kinds)
    add_bandwidth_parser(kinds)
    add_implementation_parser(kinds)
    texts = {
        "montecarlo": (
            "seeded Monte Carlo over uncertain parameters",
            (
                "seeded Monte Carlo runs of each controller: "
                "every run draws the uncertain parameters\n"
                "(--dist, default analysis.study.DEFAULT_UNCERTAINTY) "
                "and records the metrics; the table,\n"
                "a summary per controller and the distribution "
                "figures go to --out. Running the same\n"
                "command again resumes an interrupted study."
            ),
            examples(
                (
                    (
                        "python -m workbench study montecarlo --runs 1000 "
                        "--controllers ptadp,esoft,lpv_ref9 --seed 1 --out mc/"
                    ),
                    "1000 runs of each of the paper's methods on all cores",
                ),
                (
                    (
                        "python -m workbench study montecarlo --runs 200 --dist "
                        "mismatch.inertia=uniform:0.9:1.2"
                    ),
                    "only the inertia uncertain, drawn uniformly in [0.9, 1.2]",
                ),
                (
                    "python -m workbench study montecarlo --backend dask --scheduler tcp://HOST:8786",
                    "the same study on a Dask cluster you trust",
                ),
            ),
        ),
        "sweep": (
            "parameter sweep over a grid",
            (
                "runs of each controller at every point of a "
                "grid of parameters (--param, repeatable: the\n"
                "Cartesian product), a metric drawn against "
                "each swept parameter; the table, a summary\n"
                "and the figures go to --out. Running the same "
                "command again resumes an interrupted study."
            ),
            examples(
                (
                    "python -m workbench study sweep --param ptadp.T_c=0.5:3:11 --out sweep/",
                    "PT-ADP's convergence time against its prescribed time T_c, 11 values",
                ),
                (
                    (
                        "python -m workbench study sweep --param mismatch.inertia=0.8,1.0,1.2 "
                        "--controllers lqr,esoft"
                    ),
                    "two controllers at three inertia mismatches",
                ),
            ),
        ),
    }
    for kind, (text, description, epilog) in texts.items():
        p = kinds.add_parser(kind, help=text, description=description, epilog=epilog)
        if kind == "sweep":
            p.add_argument(
                "--param",
                action="append",
                default=[],
                metavar="NAME=GRID",
                help="swept parameter and grid LO:HI:N or V1,V2,... (e.g. ptadp.T_c=0.5:3:11); "
                "repeat for a Cartesian product",
            )
        p.add_argument(
            "--runs",
            type=int,
            help="runs (Monte Carlo; default 100) or replicates per grid point (sweep; default 1)",
        )
        p.add_argument(
            "--controllers",
            metavar="A,B",
            help=f"comma-separated controllers among {names(REGISTRY)} (default: the paper's "
            "methods that are registered; sweep: those swept)",
        )
        p.add_argument(
            "--dist",
            action="append",
            default=[],
            metavar="NAME=SPEC",
            help="uncertain parameter and law, e.g. mismatch.inertia=uniform:0.9:1.2 (repeatable; "
            "Monte Carlo default: analysis.study.DEFAULT_UNCERTAINTY)",
        )
        p.add_argument("--seed", type=int, help="root seed (default 0)")
        p.add_argument(
            "--scenario",
            metavar="NAME",
            help=(
                f"base scenario, one of {names(SCENARIOS)} (default: the --config base, else paper)"
            ),
        )
        p.add_argument(
            "--config",
            type=Path,
            metavar="FILE",
            help="TOML file: [scenario], [controllers.<name>], [study]",
        )
        p.add_argument("--duration", type=float, help="override the scenario duration [s]")
        p.add_argument(
            "--metrics", help="comma-separated metric name patterns to keep (default: all)"
        )
        p.add_argument(
            "--log-every", type=int, help="log every n-th step (default 1: exact metrics)"
        )
        p.add_argument(
            "--backend",
            choices=BACKENDS,
            default="processes",
            help="serial, local processes (default) or dask",
        )
        add_workers_option(p)
        p.add_argument("--scheduler", metavar="ADDR", help="Dask scheduler address tcp://HOST:PORT")
        p.add_argument("--chunk-size", type=int, help="runs per task and per part file")
        p.add_argument(
            "--out",
            type=Path,
            default=Path("studies") / kind,
            metavar="DIR",
            help=f"output folder (default studies/{kind})",
        )
        p.add_argument(
            "--force", action="store_true", help="replace results of another study in --out"
        )
        p.add_argument("--no-figures", action="store_true", help="skip the summary figures")
        if kind == "sweep":
            p.add_argument(
                "--figure-metric",
                default="settling_time_s.0.1",
                help="per-channel metric drawn against the swept parameter (worst channel; "
                "default settling_time_s.0.1)",
            )
        p.add_argument(
            "--no-progress", action="store_true", help="no progress bar even on a terminal"
        )
        p.set_defaults(run=run)


def _pairs(option: str, items) -> dict:
    out = {}
    for item in items:
        name, sep, spec = item.partition("=")
        if not sep or not name.strip() or not spec.strip():
            raise ConfigError(option, "must be NAME=VALUE", item)
        if name.strip() in out:
            raise ConfigError(option, f"{name.strip()} is given twice; give each name once", item)
        out[name.strip()] = spec.strip()
    return out


def _study_table(data: dict) -> dict:
    table = dict(data.get("study", {}))
    for key in table:
        if key not in _STUDY_KEYS:
            raise unknown_name("study", key, _STUDY_KEYS)
    for key in ("distributions", "grid"):
        if not isinstance(table.get(key, {}), dict):
            raise ConfigError(f"study.{key}", "must be a table of NAME = SPEC", table[key])
    return table


def build_study(args):
    """The :class:`analysis.study.Study` of parsed ``study`` arguments.

    Options win over the ``[study]`` table of ``--config``, which wins over the defaults.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``study montecarlo`` or ``study sweep`` command line.

    Returns
    -------
    analysis.study.Study
        The validated study, not yet run.

    Raises
    ------
    safeio.errors.ConfigError
        For a bad option or table entry (a sweep without a grid, an unknown controller or key).
    """
    from analysis.study import DEFAULT_UNCERTAINTY, make_study
    from hmv.registry import REGISTRY
    from workbench.config import controller_params, read_toml, scenario_from_config

    data = read_toml(args.config) if args.config else {}
    table = _study_table(data)
    base = scenario_from_config(data, base=args.scenario)
    if args.duration is not None:
        from nonlinear.scenario import build_scenario

        base = build_scenario(base, duration_s=args.duration)
    grid = {**table.get("grid", {}), **_pairs("--param", getattr(args, "param", []))}
    if args.study_kind == "sweep" and not grid:
        raise ConfigError(
            "--param", "a sweep needs at least one --param NAME=GRID (or [study.grid])"
        )
    distributions = {**table.get("distributions", {}), **_pairs("--dist", args.dist)}
    if args.study_kind == "montecarlo" and not distributions:
        distributions = dict(DEFAULT_UNCERTAINTY)
    controllers = args.controllers or table.get("controllers")
    if controllers is None:
        swept = [name.split(".")[0] for name in grid if name.split(".")[0] in REGISTRY]
        controllers = list(dict.fromkeys(swept)) or [c for c in PAPER_METHODS if c in REGISTRY]
    if isinstance(controllers, str):
        controllers = [c.strip() for c in controllers.split(",") if c.strip()]
    metrics = args.metrics.split(",") if args.metrics else table.get("metrics", ("*",))
    runs = (
        args.runs
        if args.runs is not None
        else table.get("runs", 100 if args.study_kind == "montecarlo" else 1)
    )
    listed = (
        controllers if isinstance(controllers, (list, tuple)) else ()
    )  # make_study names a bad type
    params = {c: controller_params(data, c) for c in listed if isinstance(c, str) and c in REGISTRY}
    return make_study(
        base,
        controllers,
        distributions=distributions,
        grid=grid,
        runs=runs,
        seed=args.seed if args.seed is not None else table.get("seed", 0),
        controller_params={c: p for c, p in params.items() if p},
        metrics=metrics,
        log_every=args.log_every if args.log_every is not None else table.get("log_every", 1),
        steady_window_s=table.get("steady_window_s"),
        name=f"{args.study_kind}-{base.name}",
    )


def run(args) -> int:
    """Run a ``study montecarlo`` or ``study sweep`` command.

    It writes the table and figures, and a summary on stdout.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0 (a failed study raises a workbench error instead).
    """
    from analysis import backends
    from analysis.study import run_study, summary

    study = build_study(args)
    if args.workers is not None:
        workers_of(args)  # refused even where the backend would ignore it (serial)
    backends.make_backend(
        args.backend, workers=args.workers, scheduler=args.scheduler
    )  # rejects bad ones now
    print(
        f"{study.name}: {study.n_runs} runs x {len(study.controllers)} controllers "
        f"({', '.join(study.controllers)}), seed {study.seed}, digest {study.digest}, out "
        f"{args.out}"
    )
    executed = []
    start = time.perf_counter()
    table = run_study(
        study,
        backend=args.backend,
        workers=args.workers,
        out=args.out,
        progress=False if args.no_progress else None,
        scheduler=args.scheduler,
        chunk_size=args.chunk_size,
        force=args.force,
        on_chunk=lambda done, total, new: executed.append(new),
    )
    wall = time.perf_counter() - start
    resumed = study.n_runs - sum(executed)
    print(
        f"{sum(executed)} runs in {wall:.1f} s ({sum(executed) / wall:.2f} runs/s)"
        + (f"; {resumed} runs read back from {args.out}" if resumed else "")
    )
    print(
        summary(table, study.controllers).to_string(index=False, float_format=lambda v: f"{v:.4g}")
    )
    print(f"  table: {args.out / 'results.parquet'}, {args.out / 'results.csv'}")
    if not args.no_figures:
        from analysis.study import figures as study_figures

        try:
            if study.grid:
                paths = study_figures.sweep_figures(
                    table, list(study.grid), args.out, args.figure_metric
                )
            else:
                paths = study_figures.distribution_figures(table, args.out)
        except ConfigError as exc:
            print(f"  no figure: {exc}")
            paths = []
        for path in paths:
            print(f"  figure: {path}")
    return 0
