"""``python -m workbench export c``: a controller as C99 code for a flight computer.

Examples
--------
``python -m workbench export c --controller ptadp --out ptadp_c``
    Writes ``ptadp.c``, ``ptadp.h`` and ``ptadp_params.h`` into ``ptadp_c`` (the folder rule of
    :mod:`safeio.output_folder`: only files the workbench wrote are ever replaced).
``python -m workbench export c --controller lqr --config my.toml --out lqr_c --check``
    The LQR schedule designed on the nominal model of the ``--config`` scenario, with the
    parameters of its ``[controllers.lqr]`` table; ``--check`` compiles the written files with
    ``-std=c99 -Wall -Wextra -Werror -pedantic``.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from safeio.errors import ConfigError
from workbench.cli.help_format import examples, names

#: the one-line summary of ``export`` in the list of commands
SUMMARY = "C99 code of a controller, for a flight computer"


def add_parser(subparsers) -> None:
    """Add the ``export`` command with its sub-command ``c``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-commands of the top-level parser.
    """
    from nonlinear.scenario import SCENARIOS
    from workbench.export_c.export import EXPORTS

    export = subparsers.add_parser(
        "export",
        help=SUMMARY,
        description="export a controller as code for a flight computer",
        epilog=examples(
            (
                "python -m workbench export c --controller ptadp --out ptadp_c",
                "the paper's controller as ptadp.c, ptadp.h and ptadp_params.h",
            )
        ),
    )
    kinds = export.add_subparsers(dest="export_kind", required=True)
    c = kinds.add_parser(
        "c",
        help="C99 source, header and parameter header of one controller",
        description="C99 source, header and parameter header of one controller: init and step\n"
        "functions over a state struct the caller owns, no allocation, no global mutable\n"
        "state, only <math.h> and <stdint.h>",
        epilog=examples(
            (
                "python -m workbench export c --controller ptadp --out ptadp_c",
                "the paper's controller as ptadp.c, ptadp.h and ptadp_params.h",
            ),
            (
                "python -m workbench export c --controller lqr --out lqr_c --check",
                "the LQR schedule, compiled warning-free as a check",
            ),
        ),
    )
    c.add_argument(
        "--controller",
        required=True,
        metavar="NAME",
        help=f"the controller, one of {names(EXPORTS)} (parameters: [controllers.<name>] "
        "of --config)",
    )
    c.add_argument(
        "--scenario",
        metavar="NAME",
        help=f"scenario whose vehicle is the nominal model, one of {names(SCENARIOS)} "
        "(default: the --config file's, else paper)",
    )
    c.add_argument(
        "--config",
        type=Path,
        metavar="FILE",
        help="TOML file: [scenario] and [controllers.<name>] tables",
    )
    c.add_argument("--out", type=Path, required=True, metavar="DIR", help="the output folder")
    c.add_argument(
        "--force",
        action="store_true",
        help="write beside files the workbench did not write (never over one)",
    )
    c.add_argument(
        "--float32",
        action="store_true",
        help="single precision: float throughout, for flight computers without doubles",
    )
    c.add_argument(
        "--check",
        action="store_true",
        help="compile the written files with the strict flags (needs a C compiler)",
    )
    c.set_defaults(run=run)


def run(args) -> int:
    """Run ``export c``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options.

    Returns
    -------
    int
        0 when written (and, with ``--check``, compiled).
    """
    from hmv.registry import make_controller
    from workbench.config import controller_params, read_toml, scenario_from_config
    from workbench.export_c.build import compile_library
    from workbench.export_c.export import export_controller, export_spec

    export_spec(args.controller)  # refused before any design
    data = read_toml(args.config, field="--config") if args.config else {}
    scenario = scenario_from_config(data, base=args.scenario)
    controller = make_controller(
        args.controller, scenario.vehicle, **controller_params(data, args.controller)
    )
    start = time.perf_counter()
    try:
        files = export_controller(controller, args.out, force=args.force, single=args.float32)
    except OSError as exc:
        raise ConfigError(
            "--out", f"cannot be written: {exc.strerror or exc}", str(args.out)
        ) from None
    message = f"wrote {', '.join(files)} into {args.out}"
    if args.check:
        with tempfile.TemporaryDirectory(prefix="hmv-export-check-") as folder:
            compile_library(args.out, controller.name, Path(folder) / "check.so")
        message += "; compiled warning-free (-std=c99 -Wall -Wextra -Werror -pedantic)"
    print(f"{message} in {time.perf_counter() - start:.2f} s")
    return 0
