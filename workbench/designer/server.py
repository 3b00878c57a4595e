"""``python -m workbench designer [--port N]``: the LPV/LMI designer in the browser.

Serves a local page (Panel, on ``127.0.0.1`` only) with the design controls of ``lpv design``
(sweep range, regions, overlap, gamma or 'minimise', lambda, eps, W_e, W_u, pole disk, gain
bound, strict mode, the method: ``regional`` or ``pdlf``), the per-region certificates, the
closed-loop poles against sweep, |S| and |T| and the linear responses at a chosen sweep, the
nonlinear paper-scenario run of the designed schedule, and the exports: the design JSON (what
``lpv design --json`` prints) and a TOML design file that ``lpv design --config FILE``
reproduces. Before it serves, it starts its worker processes, which solve a fresh regional
design's regions side by side (:mod:`workbench.designer.pool`), and designs the default settings
once (from the design cache when it can), so that a page's first design answers at once. Open the
address it prints; Ctrl-C stops it (and the workers).

A port outside 1..65535, or one already in use, is refused with one line and status 2.
"""

from __future__ import annotations

import socket
import sys
import time

from safeio.errors import ConfigError

__all__ = ["ADDRESS", "DEFAULT_PORT", "add_parser", "check_port", "run"]

DEFAULT_PORT = 5006
#: The page is served on the loopback interface only.
ADDRESS = "127.0.0.1"
#: The interpreter's thread switch interval in the server [s] (Python's default: 0.005).
SWITCH_INTERVAL_S = 0.0005


def add_parser(subparsers) -> None:
    """Add the ``designer`` command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-commands of ``python -m workbench``.
    """
    p = subparsers.add_parser(
        "designer",
        help="interactive LPV/LMI design in the browser (a local page)",
        description="serve the LPV/LMI designer on http://127.0.0.1:PORT/",
    )
    p.add_argument(
        "--port",
        type=int,
        default=DEFAULT_PORT,
        help=f"local port of the page, 1..65535 (default {DEFAULT_PORT})",
    )
    p.set_defaults(run=run)


def check_port(port) -> int:
    """Check that a port can be served on :data:`ADDRESS`.

    Parameters
    ----------
    port : int
        TCP port, 1..65535.

    Returns
    -------
    int
        ``port``, once a socket could bind it.

    Raises
    ------
    ConfigError
        On ``--port``, for a port out of range or in use.
    """
    if isinstance(port, bool) or not isinstance(port, int) or not 1 <= port <= 65535:
        raise ConfigError("--port", "must be an integer in [1, 65535]", port)
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        try:
            probe.bind((ADDRESS, port))
        except OSError as err:
            raise ConfigError(
                "--port",
                f"cannot listen on {ADDRESS}:{port} ({err.strerror or err}); "
                "choose a free port in [1, 65535]",
                port,
            ) from None
    return port


def run(args) -> int:
    """Serve the page until interrupted.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``args.port``).

    Returns
    -------
    int
        0 once the server has stopped.
    """
    port = check_port(args.port)
    import panel as pn

    from workbench.designer import pool
    from workbench.designer.app import page
    from workbench.designer.model import warm_up

    print("designer: warming up (workers, the default design and its views) ...", flush=True)
    started = time.perf_counter()
    workers = pool.start()
    try:
        warm = warm_up()
        solved = f"{workers} worker processes" if workers else "this process (no workers)"
        print(
            f"designer: warm in {time.perf_counter() - started:.1f} s (the default design "
            f"{warm:.1f} s); the regions are solved in {solved}",
            flush=True,
        )
        _serve(pn, page, port)
    finally:
        pool.stop()
    return 0


def _serve(pn, page, port: int) -> None:
    """Serve ``page`` on :data:`ADDRESS`:``port`` until the server's loop stops."""
    # The loop thread sends each view's messages while a page's design thread computes the next
    # view, and each frame it writes needs the interpreter lock: at Python's default 5 ms
    # switch interval that thread waits up to 5 ms per handover.
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    pn.extension()
    server = pn.serve(
        {"/": page},
        port=port,
        address=ADDRESS,
        show=False,
        start=False,
        threaded=False,
        title="hmv-workbench designer",
        websocket_origin=[f"{ADDRESS}:{port}", f"localhost:{port}"],
    )
    print(f"designer: http://{ADDRESS}:{port}/ (Ctrl-C stops it)", flush=True)
    sys.stdout.flush()
    server.start()
    server.io_loop.start()
