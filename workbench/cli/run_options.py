"""The run options the ``study`` commands share: ``--workers`` (declared and checked), and the
``--config`` / ``--workers`` / ``--json`` group of the measured studies."""

from __future__ import annotations

from pathlib import Path

from safeio.errors import ConfigError


def add_workers_option(parser) -> None:
    """Add ``--workers`` (the local pool's size; None: every core) to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        A sub-command's parser.
    """
    parser.add_argument("--workers", type=int, help="worker processes (default: all cores)")


def add_run_options(parser, what: str, run) -> None:
    """The options both measurements share (``--config``, ``--workers``, ``--json``) and the run.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser (``study bandwidth`` or ``study margins``).
    what : str
        What ``--json`` prints, for its help.
    run : callable
        ``run(args) -> int``, set as the sub-command's ``run``.
    """
    parser.add_argument(
        "--config", type=Path, metavar="FILE", help="TOML file: [controllers.<name>] parameters"
    )
    add_workers_option(parser)
    parser.add_argument("--json", action="store_true", help=f"print {what} as JSON on stdout")
    parser.set_defaults(run=run)


def workers_of(args) -> int:
    """``--workers``, checked as a local pool's size (1 to 4 per core); default all cores.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (its ``workers``, None for every core).

    Returns
    -------
    int
        The number of worker processes.

    Raises
    ------
    safeio.errors.ConfigError
        ``--workers`` out of its range.
    """
    from analysis.backends import make_backend

    try:
        return make_backend("processes", workers=args.workers).workers
    except ConfigError as err:
        raise ConfigError("--workers", err.message, err.value) from None
