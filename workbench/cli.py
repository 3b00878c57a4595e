"""Command line: ``python -m workbench <command> ...``.

Commands
--------
simulate    one scenario with one controller; ``--json`` prints its metrics
lpv         LMI design and margins (``lpv design``, ``lpv margins``)
study       Monte Carlo and parameter sweeps

Every rejected input (and a run that diverges, or a file that cannot be
written) prints one line ``error: <field>: <message>`` to stderr and exits
with status 2 (``--debug`` shows the traceback); warnings (a guard crossed)
print one line ``warning: <message>`` each; Ctrl-C exits with status 130.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from contextlib import contextmanager
from pathlib import Path

from safeio.errors import ConfigError, WorkbenchError, WorkbenchWarning
from safeio.files import writable_target
from workbench import cli_lpv, cli_study, designer

#: sub-command modules: each exposes add_parser(subparsers) and run(args) -> int
_SUBCOMMANDS = (cli_lpv, cli_study, designer)


class _Parser(argparse.ArgumentParser):
    """argparse whose bad arguments are a ConfigError (one line, status 2, from :func:`run_command`)."""

    def error(self, message):
        raise ConfigError(self.prog, message)


@contextmanager
def _one_line_warnings():
    """Workbench warnings as one line ``warning: <message>`` on stderr."""
    with warnings.catch_warnings():
        shown = warnings.showwarning

        def show(message, category, filename, lineno, file=None, line=None):
            if issubclass(category, WorkbenchWarning):
                print(f"warning: {message}", file=sys.stderr)
            else:
                shown(message, category, filename, lineno, file, line)

        warnings.showwarning = show
        yield


def run_command(command, argv, debug: bool) -> int:
    """Run ``command()`` as a command-line program: its status, or 2 with one error line.

    Workbench errors and file-system errors print ``error: ...`` (one line) to
    stderr and give status 2, Ctrl-C gives 130; ``debug`` re-raises instead.
    """
    try:
        with _one_line_warnings():
            return int(command() or 0)
    except (WorkbenchError, OSError) as exc:
        if debug:
            raise
        if isinstance(exc, OSError):
            where = f": {exc.filename}" if exc.filename else ""
            exc = f"{exc.strerror or exc}{where}"
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        if debug:
            raise
        print("error: interrupted", file=sys.stderr)
        return 130


def _add_simulate(sub) -> None:
    from hmv.registry import REGISTRY
    from nonlinear.scenario import SCENARIOS
    p = sub.add_parser("simulate", help="simulate one scenario with one controller")
    p.add_argument("--scenario", help=f"named scenario: {', '.join(SCENARIOS)} (default: the --config file's "
                   "[scenario] base, else paper; given here, it wins over the file's base)")
    p.add_argument("--controller", default="pd",
                   help=f"registered controller: {', '.join(REGISTRY)} (parameters: [controllers.<name>] of --config)")
    p.add_argument("--config", type=Path, help="TOML file: [scenario] and [controllers.<name>] tables")
    p.add_argument("--out", type=Path, help="save the run (.npz)")
    p.add_argument("--force", action="store_true", help="overwrite an existing --out file")
    p.add_argument("--json", action="store_true", help="print the run's metrics as JSON on stdout")
    p.set_defaults(run=_run_simulate)


def _run_simulate(args) -> int:
    from analysis.metrics import STEADY_WINDOW_S, method_metrics
    from hmv.registry import make_controller
    from nonlinear.simulator import simulate
    from workbench.config import controller_params, read_toml, scenario_from_config

    data = read_toml(args.config) if args.config else {}
    scenario = scenario_from_config(data, base=args.scenario)
    if args.out is not None:
        if args.out.is_dir():
            raise ConfigError("--out", "is a directory; give a file name such as run.npz", str(args.out))
        writable_target(args.out, "--out")   # a device or a socket is refused even with --force
        if args.out.exists() and not args.force:
            raise ConfigError("--out", "file exists; use --force to overwrite", str(args.out))
    controller = make_controller(args.controller, scenario.vehicle, **controller_params(data, args.controller))
    result = simulate(scenario, controller)
    if args.out is not None:
        result.save(args.out)
    # a run shorter than the steady-state window is judged over its whole length
    window = min(STEADY_WINDOW_S, float(result.t[-1] - result.t[0]))
    summary = {"scenario": scenario.name, "controller": controller.name,
               "options": controller.options(), "wall_time_s": result.meta["wall_time_s"],
               "metrics": method_metrics(result, steady_window_s=window)}
    if args.json:
        json.dump(summary, sys.stdout, indent=2, default=float)
        sys.stdout.write("\n")
    else:
        m = summary["metrics"]["channels"]
        print(f"{scenario.name} / {controller.name}: {result.meta['wall_time_s']:.3f} s wall")
        for ch, v in m.items():
            ts = v["settling_time_s"]
            print(f"  {ch:5s} t_s(0.1 deg) = {ts['0.1']}  t_s(0.01 deg) = {ts['0.01']}  "
                  f"steady = {v['steady_accuracy_deg']:.4g} deg  peak = {v['peak_moment_Nm']:.4g} N m")
        if args.out is not None:
            print(f"  saved {args.out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m workbench", description=__doc__.split("\n\n")[0])
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _add_simulate(sub)
    for module in _SUBCOMMANDS:
        module.add_parser(sub)
    return parser


def main(argv=None) -> int:
    """Entry point; returns the exit status (0 ok, 2 bad input or failed run, 130 interrupted)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv  # anywhere on the line, before or after the command

    def command():
        args = build_parser().parse_args([a for a in argv if a != "--debug"])
        return args.run(args)

    return run_command(command, argv, debug=debug)
