"""``python -m workbench.report paper [--out DIR] [--config FILE] [--quick] [--force]``."""

from __future__ import annotations

import sys
from pathlib import Path

from workbench.cli import _Parser, run_command


def main(argv=None) -> int:
    """Entry point; returns the exit status (0 ok, 2 bad input, 130 interrupted).

    An interrupted or failed build leaves the previous report folder as it was.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    return run_command(lambda: _build(argv), argv, debug="--debug" in argv)


def _build(argv) -> int:
    parser = _Parser(prog="python -m workbench.report", description="Regenerate a report.")
    parser.add_argument("report", choices=["paper"], help="which report")
    parser.add_argument("--out", type=Path, default=Path("reports/paper"), help="report folder (default reports/paper)")
    parser.add_argument("--config", type=Path, help="TOML configuration ([scenario], [controllers.*], [report])")
    parser.add_argument("--quick", action="store_true", help="coarse study grids (tests)")
    parser.add_argument("--force", action="store_true", help="replace --out even if it is not a report folder")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    args = parser.parse_args(argv)
    from workbench.config import read_toml
    from workbench.report.build import build_paper_report
    data = read_toml(args.config) if args.config else {}
    result = build_paper_report(args.out, data, quick=args.quick, force=args.force)
    failing = [c["id"] for c in result["claims"] if not c["holds"]]
    print(f"report written to {args.out} in {result['wall_time_s']:.1f} s; "
          f"claims failing: {', '.join(failing) or 'none'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
