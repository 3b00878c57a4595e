"""``python -m workbench.report paper [--out DIR] [--config FILE] [--quick] [--force]``."""

from __future__ import annotations

import sys
from pathlib import Path

from workbench.cli import _Parser, run_command
from workbench.cli.help_format import examples


def main(argv=None) -> int:
    """Entry point of ``python -m workbench.report``.

    An interrupted or failed build leaves the previous report folder as it was.

    Parameters
    ----------
    argv : list of str, optional
        The arguments after the program name (default: those of the process).

    Returns
    -------
    int
        The exit status: 0 ok, 2 bad input, 130 interrupted.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    return run_command(lambda: _build(argv), argv, debug="--debug" in argv)


_DESCRIPTION = """\
regenerate the paper report: figures 3-14 of the paper's scenario for the paper's three
methods, the claims table (C1-C5, each judged from the runs, with the cause of a failed
claim), and the study pages (prescribed time T_c, initial errors, the Lemma 1 check, the
bandwidth measured on the nonlinear model, Monte Carlo), with report.md, report.html, the
tables as CSV and JSON, and the configuration that produced them

--quick keeps the same code paths with coarse grids, for tests: two prescribed times, two
initial errors, one Lemma 1 curve of 5 points, two sweeps and 5 frequencies for the
bandwidth, at most 4 Monte Carlo runs; the paper-scenario runs and figures 3-14 are
unchanged, and the report's header says it was built with --quick"""


def build_parser() -> _Parser:
    """The parser of ``python -m workbench.report``.

    Returns
    -------
    workbench.cli._Parser
        The parser: its help says what the report contains and what ``--quick`` changes.
    """
    parser = _Parser(
        prog="python -m workbench.report",
        description=_DESCRIPTION,
        epilog=examples(
            ("python -m workbench.report paper", "the full report in reports/paper"),
            (
                "python -m workbench.report paper --quick --out /tmp/quick",
                "a short report with coarse study grids, for a check",
            ),
            (
                "python -m workbench.report paper --config my.toml --out my_report",
                "the report of your own [scenario], [controllers.*] and [report] tables",
            ),
        ),
    )
    parser.add_argument("report", choices=["paper"], help="which report")
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("reports/paper"),
        metavar="DIR",
        help="report folder; written only if missing, empty or the workbench's own "
        "(its .hmv-manifest.json lists every file, unchanged); a failed build "
        "leaves it as it was",
    )
    parser.add_argument(
        "--config",
        type=Path,
        metavar="FILE",
        help="TOML configuration ([scenario], [controllers.*], [report])",
    )
    parser.add_argument(
        "--quick", action="store_true", help="coarse study grids, the same code paths (tests)"
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="write into a --out holding other files: they are kept, never replaced",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    return parser


def _build(argv) -> int:
    args = build_parser().parse_args(argv)
    from workbench.config import read_toml
    from workbench.report.build import build_paper_report

    data = read_toml(args.config) if args.config else {}
    result = build_paper_report(args.out, data, quick=args.quick, force=args.force)
    failing = [c["id"] for c in result["claims"] if c["holds"] is False]
    withheld = [c["id"] for c in result["claims"] if c["holds"] is None]
    print(
        f"report written to {args.out} in {result['wall_time_s']:.1f} s; "
        f"claims failing: {', '.join(failing) or 'none'}"
        + (f"; not judged: {', '.join(withheld)}" if withheld else "")
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
