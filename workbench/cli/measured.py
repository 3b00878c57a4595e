"""``python -m workbench study bandwidth|margins``: measured on the nonlinear closed loop.

``study bandwidth`` measures a controller's input sensitivity and bandwidth by stepped sines
(:mod:`analysis.bandwidth`); ``study margins`` its delay and gain margins by bisection
(:mod:`analysis.simulated_margins`). For a controller linear at a frozen sweep each also gives
the linear reference and the measurement's errors against it.
"""

from __future__ import annotations

import time

from analysis.progress import StageLines
from safeio.errors import unknown_name
from workbench.cli.help_format import examples, names
from workbench.cli.run_options import add_run_options, workers_of


def add_bandwidth_parser(kinds) -> None:
    """Add ``study bandwidth`` to the ``study`` sub-commands.

    Parameters
    ----------
    kinds : argparse._SubParsersAction
        The sub-commands of ``study``.
    """
    from analysis.bandwidth import BandwidthSpec
    from hmv.registry import REGISTRY

    text = "moment-input sensitivity and bandwidth measured on the nonlinear model (stepped sines)"
    d = BandwidthSpec()
    b = kinds.add_parser(
        "bandwidth",
        help=text,
        description=(
            "moment-input sensitivity S_i (loop broken after the actuators) and complementary\n"
            "sensitivity T_i of any controller, measured on\n"
            "the nonlinear model at a frozen sweep by "
            "stepped sines: per frequency and amplitude the\n"
            "gain, phase, signal-to-noise ratio and 95 % interval, and omega_B, omega_BT; for a\n"
            "controller linear at a frozen sweep also the "
            "linear S_i, T_i and the errors against them.\n"
            "Exit status 1 when a run diverges."
        ),
        epilog=examples(
            (
                (
                    "python -m workbench study bandwidth --controller ptadp --sweep-deg 15 "
                    "--amplitude-nm 5 20"
                ),
                "PT-ADP's bandwidth at 15 deg for injected moments of 5 and 20 N m",
            ),
            (
                "python -m workbench study bandwidth --controller lqr --json",
                "LQR measured and compared with its linear S_i and T_i, as JSON",
            ),
            (
                (
                    "python -m workbench study bandwidth --controller ptadp --flight-computer "
                    "realistic"
                ),
                "PT-ADP with the realistic flight computer and rate-limited surfaces",
            ),
        ),
    )
    b.add_argument(
        "--controller",
        required=True,
        metavar="NAME",
        help=f"registered controller, one of {names(REGISTRY)}",
    )
    b.add_argument(
        "--sweep-deg",
        type=float,
        default=d.sweep_deg,
        help=f"frozen sweep [deg] (default {d.sweep_deg:g})",
    )
    b.add_argument(
        "--amplitude-nm",
        type=float,
        nargs="+",
        default=list(d.amplitudes_Nm),
        metavar="A",
        help="amplitudes of the injected moment [N m] (default "
        f"{' '.join(f'{a:g}' for a in d.amplitudes_Nm)})",
    )
    b.add_argument(
        "--settle-s",
        type=float,
        default=d.settle_s,
        help=f"transient discarded per run [s] (default {d.settle_s:g})",
    )
    b.add_argument(
        "--periods",
        type=int,
        default=d.periods,
        help=f"fewest whole periods fitted, >= 10 (default {d.periods})",
    )
    b.add_argument(
        "--min-window-s",
        type=float,
        default=d.min_window_s,
        help=f"shortest fitted window [s] (default {d.min_window_s:g})",
    )
    b.add_argument(
        "--points", type=int, default=d.points, help=f"frequencies per channel (default {d.points})"
    )
    b.add_argument(
        "--frequency-range",
        type=float,
        nargs=2,
        default=(d.frequency_min_rad_s, d.frequency_max_rad_s),
        metavar=("LO", "HI"),
        help="lowest and highest roll line [rad/s] "
        f"(default {d.frequency_min_rad_s:g} {d.frequency_max_rad_s:g})",
    )
    b.add_argument(
        "--flight-computer",
        choices=("ideal", "realistic"),
        default="ideal",
        help=(
            "ideal: the controller at every step with exact sensors; realistic: 500 Hz, 4 ms "
            "delay, inertial-unit noise and rate-limited surfaces, the report's realistic setting; "
            "the linear reference is exact only for the ideal one (default ideal)"
        ),
    )
    add_run_options(b, "the measurement", run_bandwidth)


def run_bandwidth(args) -> int:
    """Run ``study bandwidth``: the measurement as JSON or as a summary.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0 when every run finished, 1 when one diverged.
    """
    from analysis.bandwidth import (
        BandwidthSpec,
        linear_reference,
        measure_bandwidth,
        validation,
    )

    def spec_of():
        spec = BandwidthSpec(
            sweep_deg=_sweep_deg(args.sweep_deg),
            amplitudes_Nm=tuple(args.amplitude_nm),
            frequency_min_rad_s=args.frequency_range[0],
            frequency_max_rad_s=args.frequency_range[1],
            points=args.points,
            settle_s=args.settle_s,
            periods=args.periods,
            min_window_s=args.min_window_s,
        )
        return spec.realistic() if args.flight_computer == "realistic" else spec

    def linear(report, controller, nominal, spec):
        if report["status"] != "ok" or args.flight_computer != "ideal":
            return None
        return validation(report, linear_reference(nominal, controller(), spec))

    report, stage = _measured_study(
        args, "study bandwidth", spec_of, measure_bandwidth, "measured", linear
    )
    report["time_s"] = time.perf_counter() - stage.start
    _emit(args, report, _print_bandwidth)
    return 0 if report["status"] == "ok" else 1


def _measured_study(args, title: str, spec_of, measure, verb: str, linear):
    """The run of ``study bandwidth`` and ``study margins``: measure, then the linear reference.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``controller``, ``workers``, ``config``).
    title : str
        The study's name in its stage lines.
    spec_of : callable
        ``spec_of() -> spec``: the study's description, built after the controller and the
        workers are checked.
    measure : callable
        ``measure(name, nominal, spec, params, workers) -> dict``: the measurement.
    verb : str
        What the measurement's stage line says was done.
    linear : callable
        ``linear(report, controller, nominal, spec) -> dict or None`` with ``controller()`` the
        cached controller: the comparison with the linear reference (None: none made), asked of
        a controller linear at a frozen sweep (its class says so).

    Returns
    -------
    report : dict
        The measurement, with ``linear`` when the comparison was made.
    stage : analysis.progress.StageLines
        The stage lines (their ``start`` is the study's start).
    """
    from analysis.runs import cached_controller
    from hmv.registry import REGISTRY, controller_class
    from nonlinear.vehicle import VehicleModel
    from workbench.config import controller_params, read_toml

    if args.controller not in REGISTRY:
        raise unknown_name("--controller", args.controller, REGISTRY)
    workers = workers_of(args)
    spec = spec_of()
    data = read_toml(args.config) if args.config else {}
    params = controller_params(data, args.controller)
    nominal = VehicleModel()
    stage = StageLines(title)
    report = measure(args.controller, nominal, spec, params, workers)
    stage(f"{args.controller} {verb}")
    if controller_class(args.controller).linear:

        def controller():
            return cached_controller(args.controller, nominal, params)

        comparison = linear(report, controller, nominal, spec)
        if comparison is not None:
            report["linear"] = comparison
            stage("linear reference")
    return report, stage


def _emit(args, report: dict, print_summary) -> None:
    """The report as one line of JSON on stdout with ``--json``, else ``print_summary(report)``."""
    import json
    import sys

    if args.json:
        json.dump(report, sys.stdout)
        sys.stdout.write("\n")
    else:
        print_summary(report)


def _rad_s(value, note) -> str:
    return f"{value:.4g} rad/s" if value is not None else f"not measured ({note})"


def _print_bandwidth(report) -> None:
    spec = report["spec"]
    print(
        f"study bandwidth: {report['controller']} at sweep {spec['sweep_deg']:g} deg, "
        f"{spec['points']} frequencies per channel, settle {spec['settle_s']:g} s, >= "
        f"{spec['periods']} periods and >= {spec['min_window_s']:g} s fitted, points below SNR "
        f"{spec['snr_min']:g} not measurable ({report['time_s']:.1f} s)"
    )
    if report["status"] != "ok":
        print(f"  diverged: {report['message']}")
        return
    for block in report["amplitudes"]:
        for ch, c in block["channels"].items():
            lost = sum(not m for m in c["S"]["measurable"])
            print(
                f"  {block['amplitude_Nm']:g} N m {ch:5s} omega_B "
                f"{_rad_s(c['omega_B_rad_s'], c['omega_B_note'])}, omega_BT "
                f"{_rad_s(c['omega_BT_rad_s'], c['omega_BT_note'])}; {lost} of "
                f"{len(c['S']['measurable'])} S points not measurable"
            )
    if "linear" in report:
        for block in report["linear"]["errors"]:
            for ch, e in block["channels"].items():
                ref = report["linear"]["reference"][ch]
                b_error = e["omega_B_error"]
                b_error = "n/a" if b_error is None else format(100 * b_error, ".2f") + " %"
                print(
                    f"  linear {ch:5s} omega_B {ref['omega_B_rad_s']:.4g} rad/s, omega_BT "
                    f"{ref['omega_BT_rad_s']:.4g} rad/s; measured at {block['amplitude_Nm']:g} "
                    f"N m: largest gain error {100 * e['max_gain_error']:.2f} % over "
                    f"{e['points']} points, omega_B error {b_error}"
                )


def _sweep_deg(value: float) -> float:
    """``--sweep-deg`` in the model's range (:func:`nonlinear.reference.check_sweep_deg`)."""
    from nonlinear.reference import check_sweep_deg

    return check_sweep_deg(value, "--sweep-deg")


def add_margins_parser(kinds) -> None:
    """Add ``study margins`` to the ``study`` sub-commands.

    Parameters
    ----------
    kinds : argparse._SubParsersAction
        The sub-commands of ``study``.
    """
    from analysis.simulated_margins import MarginSpec
    from hmv.registry import REGISTRY

    text = "delay and gain margins of a controller by simulation of the nonlinear closed loop"
    d = MarginSpec()
    m = kinds.add_parser(
        "margins",
        help=text,
        description=(
            "delay and gain margins of any controller, found by bisection on the nonlinear closed\n"
            "loop at a frozen sweep (one channel perturbed "
            "at a time); for lqr and lpv_ref9 also the\n"
            "linear margins and whether the simulated ones agree with them"
        ),
        epilog=examples(
            (
                "python -m workbench study margins --controller lqr --sweep-deg 15 --json",
                "LQR's simulated and linear margins at 15 deg, as JSON",
            ),
            (
                "python -m workbench study margins --controller ptadp --excitation-deg 2",
                "PT-ADP's margins from a 2 deg initial error",
            ),
        ),
    )
    m.add_argument(
        "--controller",
        required=True,
        metavar="NAME",
        help=f"registered controller, one of {names(REGISTRY)}",
    )
    m.add_argument(
        "--sweep-deg",
        type=float,
        default=d.sweep_deg,
        help=f"frozen sweep [deg] (default {d.sweep_deg:g})",
    )
    m.add_argument(
        "--excitation-deg",
        type=float,
        default=d.excitation_deg,
        help=(
            f"initial attitude error of the perturbed channel [deg] (default {d.excitation_deg:g})"
        ),
    )
    m.add_argument(
        "--delay-tolerance-s",
        type=float,
        default=d.delay_tolerance_s,
        help=f"bisection tolerance of the delay margin [s] (default {d.delay_tolerance_s:g})",
    )
    m.add_argument(
        "--gain-tolerance-db",
        type=float,
        default=d.gain_tolerance_db,
        help=f"bisection tolerance of the gain margins [dB] (default {d.gain_tolerance_db:g})",
    )
    add_run_options(m, "the margins", run_margins)


def run_margins(args) -> int:
    """Run ``study margins``: the simulated margins (and the linear ones) as JSON or a summary.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0.
    """
    from analysis.simulated_margins import (
        MarginSpec,
        compare,
        linear_reference,
        simulated_margins,
    )

    def spec_of():
        return MarginSpec(
            sweep_deg=_sweep_deg(args.sweep_deg),
            excitation_deg=args.excitation_deg,
            delay_tolerance_s=args.delay_tolerance_s,
            gain_tolerance_db=args.gain_tolerance_db,
        )

    def linear(report, controller, nominal, spec):
        return compare(report, linear_reference(controller(), nominal, spec), spec)

    report, _ = _measured_study(
        args, "study margins", spec_of, simulated_margins, "bisected", linear
    )
    _emit(args, report, _print_margins)
    return 0


def _print_margins(report: dict) -> None:
    spec = report["spec"]
    print(
        f"study margins: {report['controller']} at sweep {spec['sweep_deg']:g} deg, excitation "
        f"{spec['excitation_deg']:g} deg ({report['time_s']:.1f} s); {report['criterion']}"
    )
    units = {"delay_margin_s": "s", "gain_margin_db": "dB", "gain_reduction_margin_db": "dB"}
    for ch, margins in report["channels"].items():
        cells = []
        for key, value in margins.items():
            cell = f"{key} {'not found' if value is None else format(value, '.4g')} {units[key]}"
            if "linear" in report and report["linear"][ch][key]["with_hold"] is not None:
                row = report["linear"][ch][key]
                cell += (
                    f" (linear {row['with_hold']:.4g} with the hold, {row['linear']:.4g} without)"
                )
            cells.append(cell)
        print(f"  {ch:5s} " + "; ".join(cells))
