"""Command line: ``python -m workbench <command> ...``.

Commands
--------
simulate    one scenario with one controller; ``--json`` prints its metrics
lpv         LMI design, margins, loops and rate-bounded analysis
study       Monte Carlo, parameter sweeps, measured bandwidth and margins
designer    the LPV/LMI design page in the browser
export      C99 code of a controller (``export c``)

The same program is installed as the console script ``hmv`` (``hmv --help``).

Every rejected input (and a run that diverges, or a file that cannot be
written) prints one line ``error: <field>: <message>`` to stderr and exits
with status 2 (``--debug`` shows the traceback); warnings (a guard crossed)
print one line ``warning: <message>`` each; Ctrl-C exits with status 130.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import warnings
from contextlib import contextmanager
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from safeio.errors import ConfigError, WorkbenchError, WorkbenchWarning
from safeio.files import writable_target
from workbench.cli import export as cli_export
from workbench.cli import lpv as cli_lpv
from workbench.cli import study as cli_study
from workbench.cli.help_format import HelpFormatter, examples, names
from workbench.designer import server as designer

#: sub-command modules by command: each exposes add_parser(subparsers) and run(args) -> int
_SUBCOMMANDS = {"lpv": cli_lpv, "study": cli_study, "designer": designer, "export": cli_export}

#: one-line summaries of the commands whose parsers import the computing stack (the controller
#: registry, the scenarios, the studies' specifications); a command that does not run is listed
#: with its summary only, so that ``--help`` and ``--version`` import none of it
_SIMULATE_SUMMARY = "simulate one scenario with one controller"
_HEAVY_SUMMARIES = {
    "simulate": _SIMULATE_SUMMARY,
    "lpv": cli_lpv.SUMMARY,
    "study": cli_study.SUMMARY,
    "export": cli_export.SUMMARY,
}


#: epilogs of the sub-commands whose module gives none
_EPILOGS = {
    "designer": examples(
        (
            "python -m workbench designer --port 5007",
            "serve the page on http://127.0.0.1:5007/ until Ctrl-C",
        )
    )
}


def package_version() -> str:
    """The installed version of the workbench.

    Returns
    -------
    str
        The version of the ``hmv-workbench`` distribution, or ``"unknown"`` when the package runs
        from a source tree that was never installed.
    """
    try:
        return version("hmv-workbench")
    except PackageNotFoundError:
        return "unknown"


class _Parser(argparse.ArgumentParser):
    """argparse whose bad arguments are a ConfigError.

    One line, status 2, from :func:`run_command`.

    Its help shows the defaults and keeps descriptions and epilogs as written
    (:class:`workbench.cli.help_format.HelpFormatter`); sub-parsers inherit both.
    """

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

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

    Parameters
    ----------
    command : callable
        The program, called without arguments; it returns its exit status (None means 0).
    argv : list of str
        The command line, kept for the caller's record (the program has parsed it already).
    debug : bool
        Re-raise errors and interruptions with their traceback instead of one line.

    Returns
    -------
    int
        The exit status: the program's, 2 for bad input or a failed run, 130 when interrupted.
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

    text = (
        "simulate one scenario with one controller: settling times, steady accuracy and moments\n"
        "of every channel, or the whole set of metrics as JSON"
    )
    p = sub.add_parser(
        "simulate",
        help=_SIMULATE_SUMMARY,
        description=text,
        epilog=examples(
            (
                "python -m workbench simulate --scenario paper --controller ptadp",
                "the paper's controller on the paper scenario: a summary per channel",
            ),
            (
                "python -m workbench simulate --scenario sinusoid --controller esoft --out run.npz",
                "ref [13]'s controller tracking sines, the run saved for plotting",
            ),
            (
                "python -m workbench simulate --config my.toml --controller pd --json",
                "a scenario and gains from a TOML file, every metric as JSON",
            ),
        ),
    )
    p.add_argument(
        "--scenario",
        metavar="NAME",
        help=f"named scenario, one of {names(SCENARIOS)} (default: the --config file's "
        "[scenario] base, else paper; given here, it wins over the file's base)",
    )
    p.add_argument(
        "--controller",
        default="pd",
        metavar="NAME",
        help=f"registered controller, one of {names(REGISTRY)} (parameters: [controllers.<name>] "
        "of --config)",
    )
    p.add_argument(
        "--config",
        type=Path,
        metavar="FILE",
        help="TOML file: [scenario] and [controllers.<name>] tables",
    )
    p.add_argument("--out", type=Path, metavar="FILE", help="save the run (.npz)")
    p.add_argument("--force", action="store_true", help="overwrite an existing --out file")
    p.add_argument("--json", action="store_true", help="print the run's metrics as JSON on stdout")
    p.add_argument(
        "--sil",
        action="store_true",
        help="fly the controller's exported C (software in the loop; needs a C compiler)",
    )
    p.add_argument(
        "--float32",
        action="store_true",
        help="with --sil: fly the single-precision build of the exported C",
    )
    p.set_defaults(run=_run_simulate)


def _check_folder_writable(path: Path, field: str) -> None:
    """Refuse ``path`` when the folder that would hold it cannot be made or written.

    The nearest existing folder above ``path`` must be a folder in which a file can be created
    (a probe file, removed at once); nothing else is created.
    """
    folder = path.absolute().parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise ConfigError(field, f"cannot be written: {folder} is a file, not a folder", str(path))
    try:
        handle, probe = tempfile.mkstemp(dir=folder, prefix=".hmv-probe-")
    except OSError as exc:
        raise ConfigError(
            field, f"cannot be written: {exc.strerror or exc} in {folder}", str(path)
        ) from None
    os.close(handle)
    os.unlink(probe)


def _seconds(value) -> str:
    """A settling time for the summary: ``1.11 s``, or ``not settled``."""
    return "not settled" if value is None else f"{value:.3g} s"


def _run_simulate(args) -> int:
    from analysis.metrics import STEADY_WINDOW_S, method_metrics
    from hmv.registry import make_controller
    from nonlinear.simulator import simulate
    from workbench.config import controller_params, read_toml, scenario_from_config

    data = read_toml(args.config) if args.config else {}
    scenario = scenario_from_config(data, base=args.scenario)
    if args.out is not None:
        if args.out.is_dir():
            raise ConfigError(
                "--out", "is a directory; give a file name such as run.npz", str(args.out)
            )
        writable_target(args.out, "--out")  # a device or a socket is refused even with --force
        if args.out.exists() and not args.force:
            raise ConfigError("--out", "file exists; use --force to overwrite", str(args.out))
        _check_folder_writable(args.out, "--out")  # before the run, not after it
    if args.float32 and not args.sil:
        raise ConfigError("--float32", "needs --sil (the single-precision build of the exported C)")
    if args.sil:
        from workbench.export_c.export import export_spec

        export_spec(args.controller)  # a controller without a C export is refused before its design
    controller = make_controller(
        args.controller, scenario.vehicle, **controller_params(data, args.controller)
    )
    if args.sil:
        from workbench.export_c.sil import simulate_sil

        result = simulate_sil(scenario, controller, single=args.float32)
    else:
        result = simulate(scenario, controller)
    if args.out is not None:
        result.save(args.out)
    # a run shorter than the steady-state window is judged over its whole length
    window = min(STEADY_WINDOW_S, float(result.t[-1] - result.t[0]))
    summary = {
        "scenario": scenario.name,
        "controller": controller.name,
        "options": controller.options(),
        "wall_time_s": result.meta["wall_time_s"],
        "metrics": method_metrics(result, steady_window_s=window),
    }
    if args.json:
        json.dump(summary, sys.stdout, indent=2, default=float)
        sys.stdout.write("\n")
    else:
        m = summary["metrics"]["channels"]
        print(
            f"{scenario.name} / {controller.name}: {float(result.t[-1]):.3g} s simulated in "
            f"{result.meta['wall_time_s']:.2f} s; steady accuracy over the last {window:.3g} s"
        )
        for ch, v in m.items():
            ts = v["settling_time_s"]
            print(
                f"  {ch:5s}  t_s(0.1 deg) = {_seconds(ts['0.1']):11s}  t_s(0.01 deg) = "
                f"{_seconds(ts['0.01']):11s}  steady = {v['steady_accuracy_deg']:.3g} deg  peak = "
                f"{v['peak_moment_Nm']:.4g} N m"
            )
        if args.out is not None:
            print(f"  saved {args.out}")
    return 0


def build_parser(prog: str = "python -m workbench", commands=None) -> argparse.ArgumentParser:
    """The parser of the command line, every sub-command included.

    Parameters
    ----------
    prog : str, optional
        The program name its usage lines show (``hmv`` for the console script).
    commands : collection of str, optional
        The commands whose options are built (default: all). The others are listed with their
        one-line summary only, without importing what their options need (the controller
        registry, python-control, cvxpy, numba); parsing one of them is then not possible.

    Returns
    -------
    argparse.ArgumentParser
        The parser; ``parse_args`` gives a namespace whose ``run(args)`` runs the chosen command.
    """
    parser = _Parser(
        prog=prog,
        description="control design for hypersonic morphing vehicles: simulate a "
        "controller, design and\nanalyse the linear ones, run studies "
        "(the report is python -m workbench.report)",
        epilog=examples(
            (f"{prog} simulate --scenario paper --controller ptadp", "one run, summarised"),
            (f"{prog} simulate --help", "the options of one command"),
        ),
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {package_version()}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    adders = {
        "simulate": _add_simulate,
        **{name: module.add_parser for name, module in _SUBCOMMANDS.items()},
    }
    for command, add in adders.items():
        if commands is None or command in commands or command not in _HEAVY_SUMMARIES:
            add(sub)
        else:
            sub.add_parser(command, help=_HEAVY_SUMMARIES[command])
    for command, epilog in _EPILOGS.items():
        if command in sub.choices and not sub.choices[command].epilog:
            sub.choices[command].epilog = epilog
    return parser


def main(argv=None) -> int:
    """Entry point of ``python -m workbench`` and of the console script ``hmv``.

    Parameters
    ----------
    argv : list of str, optional
        The arguments after the program name (default: those of the process).

    Returns
    -------
    int
        The exit status: 0 ok, 2 bad input or a failed run, 130 interrupted.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv  # anywhere on the line, before or after the command
    prog = "hmv" if Path(sys.argv[0]).name == "hmv" else "python -m workbench"

    words = [a for a in argv if a != "--debug"]
    # the top-level options take no value: the first other word is the command (only it is built)
    chosen = next((w for w in words if not w.startswith("-")), None)

    def command():
        args = build_parser(prog, commands=(chosen,)).parse_args(words)
        return args.run(args)

    return run_command(command, argv, debug=debug)
