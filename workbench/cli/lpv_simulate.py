"""``python -m workbench lpv simulate``: a gridded closed loop along a parameter trajectory.

Examples
--------
``lpv simulate --system loop.npz --trajectory sweep --from 10 --to 20 --ramp-time 10 --json``
    The closed loop of the file (the arrays of ``lpv analyze --system``, ``w -> z``) along the
    paper's sweep profile from 10 to 20 over 0..10 s, a unit step on its first input.
``lpv simulate --system plant.npz --controller synthesis.json --trajectory ramp --plot step.png``
    The generalised plant of the file (``[w; u] -> [z; y]``, as ``lpv synthesize --system``)
    closed with the controller ``lpv synthesize --json`` printed (its ``synthesis.controller``:
    the matrices per grid point and the rate term), along a ramp; the response drawn to a new
    PNG file.

Trajectories (``sigma`` in the grid's unit, ``t`` [s]): ``frozen`` holds ``--at`` (default the
grid's middle) and tells the system ``--rate`` (default 0); ``ramp`` moves from ``--from``
to ``--to`` (default the grid's ends) at a constant rate over ``[--start, --start +
--ramp-time]``; ``sweep`` is the paper's sweep manoeuvre over the same interval,
``sigma = a + (b - a) (s - sin(2 pi s) / (2 pi))``, ``sigma_dot = (b - a)(1 - cos(2 pi s)) / D``,
``s = (t - t0) / D`` (the profile of :func:`nonlinear.reference.sweep_command`), whose peak rate is
``2 |b - a| / D``. The simulation is :func:`lpv.simulate` (matrices interpolated linearly between
grid points).

Exit status: 0, or 2 for bad input (one line naming the option and its range).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from safeio.errors import ConfigError
from safeio.json_values import strict_json
from workbench.cli.help_format import examples

#: Most samples of one simulation (duration / dt + 1)
MAX_SAMPLES = 200_001
#: Largest controller file read [bytes]
MAX_CONTROLLER_BYTES = 64 * 1024 * 1024
TRAJECTORIES = ("frozen", "ramp", "sweep")


def add_simulate_parser(kinds) -> None:
    """Add ``simulate`` to the ``lpv`` sub-commands.

    Parameters
    ----------
    kinds : argparse._SubParsersAction
        The sub-commands of ``lpv``.
    """
    p = kinds.add_parser(
        "simulate",
        help="simulate a gridded closed loop along a parameter trajectory",
        description="the response of a gridded LPV closed loop (or of a generalised plant closed\n"
        "with the controller of 'lpv synthesize --json') to a step on one input, along a frozen,\n"
        "ramp or sweep parameter trajectory with its rate",
        epilog=examples(
            (
                (
                    "python -m workbench lpv simulate --system loop.npz --trajectory sweep "
                    "--from 10 --to 20 --ramp-time 10 --duration 20 --json"
                ),
                "the closed loop along the paper's sweep, as JSON",
            ),
            (
                (
                    "python -m workbench lpv simulate --system plant.npz --controller "
                    "synthesis.json --plot response.png"
                ),
                "a synthesised controller's closed loop, drawn",
            ),
        ),
    )
    p.add_argument(
        "--system",
        type=Path,
        required=True,
        metavar="FILE",
        help="gridded closed loop (.npz of 'lpv analyze'), or with --controller the "
        "generalised plant of 'lpv synthesize'",
    )
    p.add_argument(
        "--controller",
        type=Path,
        metavar="FILE",
        help="the JSON 'lpv synthesize --json' printed; closes the plant of --system",
    )
    p.add_argument(
        "--meas",
        type=int,
        metavar="N",
        help="measurements of the plant file (default the file's n_meas; with --controller)",
    )
    p.add_argument(
        "--ctrl",
        type=int,
        metavar="N",
        help="controls of the plant file (default the file's n_ctrl; with --controller)",
    )
    p.add_argument(
        "--trajectory",
        default="sweep",
        choices=TRAJECTORIES,
        help="parameter trajectory (default sweep)",
    )
    p.add_argument(
        "--at", dest="sigma", type=float, help="frozen parameter [grid unit] (default the middle)"
    )
    p.add_argument(
        "--rate",
        dest="sigma_dot",
        type=float,
        default=0.0,
        help="rate the frozen system is told [grid unit/s] (default 0)",
    )
    p.add_argument(
        "--from",
        dest="sigma_from",
        type=float,
        help="start of a ramp or sweep [grid unit] (default the grid's first point)",
    )
    p.add_argument(
        "--to",
        dest="sigma_to",
        type=float,
        help="end of a ramp or sweep [grid unit] (default the grid's last point)",
    )
    p.add_argument(
        "--start", type=float, default=0.0, help="start time of the move [s] (default 0)"
    )
    p.add_argument(
        "--ramp-time",
        dest="ramp_time",
        type=float,
        help="duration of the move [s] (default half the duration)",
    )
    p.add_argument(
        "--input",
        dest="input_channel",
        type=int,
        default=1,
        metavar="K",
        help="input w_K that gets the step, 1..inputs (default 1)",
    )
    p.add_argument("--amplitude", type=float, default=1.0, help="step amplitude (default 1)")
    p.add_argument("--duration", type=float, default=20.0, help="simulated time [s] (default 20)")
    p.add_argument("--dt", type=float, default=0.01, help="sample time [s] (default 0.01)")
    p.add_argument(
        "--plot",
        type=Path,
        metavar="FILE",
        help="draw the response to this new PNG file (an existing file is refused)",
    )
    p.add_argument("--json", action="store_true", help="print the response as JSON on stdout")
    p.set_defaults(run=run)


def _finite(option: str, value, allowed: str) -> float:
    if value is None or not math.isfinite(value):
        raise ConfigError(option, f"must be a finite number, {allowed}", value)
    return float(value)


def time_grid(duration: float, dt: float) -> np.ndarray:
    """Equally spaced times ``0, dt, ..., duration`` [s].

    Parameters
    ----------
    duration : float
        Simulated time, > 0 [s].
    dt : float
        Sample time, in ``(0, duration]`` [s].

    Returns
    -------
    ndarray
        At most :data:`MAX_SAMPLES` times [s].
    """
    duration = _finite("--duration", duration, "> 0 [s]")
    if duration <= 0:
        raise ConfigError("--duration", "must be > 0 [s]", duration)
    dt = _finite("--dt", dt, f"in (0, {duration:g}] [s]")
    if not 0 < dt <= duration:
        raise ConfigError("--dt", f"must be in (0, {duration:g}] [s] (the duration)", dt)
    steps = round(duration / dt)
    if steps + 1 > MAX_SAMPLES:
        raise ConfigError(
            "--dt",
            f"gives {steps + 1} samples; at most {MAX_SAMPLES} "
            f"(dt >= {duration / (MAX_SAMPLES - 1):.3g} s)",
            dt,
        )
    return np.linspace(0.0, steps * dt, steps + 1)


def trajectory(
    kind: str,
    t,
    grid,
    *,
    sigma=None,
    sigma_dot=0.0,
    sigma_from=None,
    sigma_to=None,
    start=0.0,
    ramp_time=None,
) -> tuple[np.ndarray, np.ndarray]:
    """``sigma(t)`` and ``sigma_dot(t)`` of a frozen, ramp or sweep trajectory (module docstring).

    Parameters
    ----------
    kind : {"frozen", "ramp", "sweep"}
        The trajectory.
    t : ndarray
        Times [s].
    grid : ndarray
        The system's grid [unit]: every value of ``sigma`` must lie in it.
    sigma, sigma_dot : float, optional
        The frozen parameter [unit] and the rate the system is told [unit/s].
    sigma_from, sigma_to : float, optional
        Ends of a ramp or sweep [unit].
    start, ramp_time : float, optional
        Start [s] and duration [s] of the move (default half of ``t``'s span).

    Returns
    -------
    sigma, sigma_dot : ndarray
        Sampled at ``t`` [unit], [unit/s].
    """
    lo, hi = float(grid[0]), float(grid[-1])
    inside = f"in the grid [{lo:g}, {hi:g}]"

    def in_grid(option, value, default):
        value = default if value is None else _finite(option, value, inside)
        if not lo <= value <= hi:
            raise ConfigError(option, f"must lie {inside}", value)
        return value

    if kind == "frozen":
        s = in_grid("--at", sigma, 0.5 * (lo + hi))
        rate = _finite("--rate", sigma_dot, "the rate told [grid unit/s]")
        return np.full(t.size, s), np.full(t.size, rate)
    if kind not in TRAJECTORIES:
        raise ConfigError("--trajectory", f"must be one of {', '.join(TRAJECTORIES)}", kind)
    a, b = in_grid("--from", sigma_from, lo), in_grid("--to", sigma_to, hi)
    t_end = float(t[-1])
    t0 = _finite("--start", start, f"in [0, {t_end:g}] [s]")
    if not 0 <= t0 <= t_end:
        raise ConfigError("--start", f"must be in [0, {t_end:g}] [s] (the duration)", t0)
    span = 0.5 * t_end if ramp_time is None else _finite("--ramp-time", ramp_time, "> 0 [s]")
    if span <= 0:
        raise ConfigError("--ramp-time", "must be > 0 [s]", span)
    s = np.clip((t - t0) / span, 0.0, 1.0)
    moving = (t > t0) & (t < t0 + span)
    if kind == "ramp":
        return a + (b - a) * s, np.where(moving, (b - a) / span, 0.0)
    two_pi = 2.0 * math.pi
    return (
        a + (b - a) * (s - np.sin(two_pi * s) / two_pi),
        np.where(moving, (b - a) * (1.0 - np.cos(two_pi * s)) / span, 0.0),
    )


def _controller(path: Path, plant):
    """The controller of an ``lpv synthesize --json`` file, as a GriddedLPV on the plant's grid."""
    from lpv.gridded import GriddedLPV, constant_basis
    from safeio.files import read_regular_text

    text = read_regular_text(path, MAX_CONTROLLER_BYTES, "--controller")
    try:
        data = json.loads(text)
    except ValueError as exc:
        raise ConfigError(
            "--controller", f"is not JSON ({exc.msg}, line {exc.lineno})", str(path)
        ) from None
    K = data.get("synthesis", {}).get("controller") if isinstance(data, dict) else None
    if not isinstance(K, dict):
        raise ConfigError(
            "--controller",
            "holds no synthesis.controller (the JSON of "
            "'lpv synthesize --json' with a certified controller)",
            str(path),
        )
    arrays = {}
    for key in ("grid", "A", "B", "C", "D", "A_rate"):
        value = K.get(key)
        if value is None and key == "A_rate":
            arrays[key] = None
            continue
        try:
            arrays[key] = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(
                f"--controller synthesis.controller.{key}",
                "must be a numeric array",
                type(value).__name__,
            ) from None
    if not np.array_equal(arrays["grid"], plant.system.grid):
        raise ConfigError(
            "--controller synthesis.controller.grid",
            f"must be the plant's grid ({plant.system.grid.size} points)",
            arrays["grid"].shape,
        )
    try:
        return GriddedLPV(
            arrays["grid"],
            arrays["A"],
            arrays["B"],
            arrays["C"],
            arrays["D"],
            constant_basis(arrays["grid"].size),
            0.0,
            arrays["A_rate"],
            label=f"controller of {path}",
        )
    except ConfigError as exc:
        raise ConfigError(
            f"--controller synthesis.controller ({exc.field})", exc.message, exc.value
        ) from None


def load_system(args):
    """The closed loop ``w -> z`` the options name (``--system``, with ``--controller``).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    lpv.gridded.GriddedLPV
        The closed loop.
    """
    from lpv.generalized_plant import load_plant_npz
    from lpv.gridded import load_npz
    from lpv.synthesis.of_controller import closed_loop

    if args.controller is None:
        for option, value in (("--meas", args.meas), ("--ctrl", args.ctrl)):
            if value is not None:
                raise ConfigError(
                    option, "applies only with --controller (a generalised plant)", value
                )
        return load_npz(args.system)
    for option, value in (("--meas", args.meas), ("--ctrl", args.ctrl)):
        if value is not None and value < 1:
            raise ConfigError(option, "must be an integer >= 1", value)
    plant = load_plant_npz(args.system, n_meas=args.meas, n_ctrl=args.ctrl)
    controller = _controller(args.controller, plant)
    return closed_loop(plant, controller)


def _summary(response) -> list[dict]:
    rows = []
    for k, z in enumerate(response.outputs):
        i = int(np.argmax(np.abs(z)))
        rows.append(
            {
                "output": k + 1,
                "peak": float(z[i]),
                "peak_time_s": float(response.t[i]),
                "final": float(z[-1]),
            }
        )
    return rows


def _plot(path: Path, response, channel: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from safeio.files import atomic_open

    fig, (ax_z, ax_s) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    for k, z in enumerate(response.outputs):
        ax_z.plot(response.t, z, label=f"z{k + 1}")
    ax_z.set_ylabel(f"outputs (step on w{channel})")
    ax_z.legend(loc="best", fontsize="small", ncol=2)
    ax_s.plot(response.t, response.sigma, label="sigma")
    ax_s.plot(response.t, response.sigma_dot, "--", label="sigma_dot [/s]")
    ax_s.set_xlabel("t [s]")
    ax_s.legend(loc="best", fontsize="small")
    fig.tight_layout()
    with atomic_open(path, "wb", field="--plot") as handle:
        fig.savefig(handle, format="png", dpi=100)
    plt.close(fig)


def run(args) -> int:
    """Run ``lpv simulate``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0.
    """
    from lpv.analysis.simulate import simulate

    if args.plot is not None and (args.plot.exists() or args.plot.is_symlink()):
        raise ConfigError("--plot", "file exists; give a new file name", str(args.plot))
    if args.plot is not None and args.plot.suffix.lower() != ".png":
        raise ConfigError("--plot", "must name a .png file", str(args.plot))
    t = time_grid(args.duration, args.dt)
    system = load_system(args)
    q = system.dims[2]
    if not 1 <= args.input_channel <= q:
        raise ConfigError(
            "--input", f"must be an integer in [1, {q}] (the system's inputs)", args.input_channel
        )
    amplitude = _finite("--amplitude", args.amplitude, "the step's size")
    sigma, sigma_dot = trajectory(
        args.trajectory,
        t,
        system.grid,
        sigma=args.sigma,
        sigma_dot=args.sigma_dot,
        sigma_from=args.sigma_from,
        sigma_to=args.sigma_to,
        start=args.start,
        ramp_time=args.ramp_time,
    )
    inputs = np.zeros((q, t.size))
    inputs[args.input_channel - 1] = amplitude
    response = simulate(system, (sigma, sigma_dot), inputs, t)
    if not np.all(np.isfinite(response.outputs)):
        raise ConfigError(
            "--system",
            "the response overflowed (the loop is unstable along this trajectory)",
            str(args.system),
        )
    summary = _summary(response)
    if args.plot is not None:
        _plot(args.plot, response, args.input_channel)
    if args.json:
        report = {
            "system": system.summary(),
            "trajectory": args.trajectory,
            "input": args.input_channel,
            "amplitude": amplitude,
            "summary": summary,
            "notes": list(response.notes),
            "t": response.t.tolist(),
            "sigma": response.sigma.tolist(),
            "sigma_dot": response.sigma_dot.tolist(),
            "outputs": response.outputs.tolist(),
        }
        json.dump(strict_json(report), sys.stdout, allow_nan=False)
        sys.stdout.write("\n")
    else:
        print(
            f"lpv simulate: {system.label}, {args.trajectory} trajectory, sigma "
            f"{sigma[0]:g} -> {sigma[-1]:g} (|sigma_dot| <= {np.max(np.abs(sigma_dot)):.4g}/s), "
            f"step {amplitude:g} on w{args.input_channel}, {t.size} samples to {t[-1]:g} s"
        )
        for row in summary:
            print(
                f"  z{row['output']}: peak {row['peak']:.4g} at {row['peak_time_s']:.3g} s, "
                f"final {row['final']:.4g}"
            )
        for note in response.notes:
            print(f"  note: {note}")
        if args.plot is not None:
            print(f"  drawn to {args.plot}")
    return 0
