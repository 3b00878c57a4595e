"""``python -m workbench lpv design|margins``: the interactive LPV/LMI design tool.

Examples
--------
``python -m workbench lpv design --regions 4 --sweep-range 5 25 --gamma 3.5 --decay 0.5``
    With ``--eps 1e-4 --overlap 1``: the ref [9] design with the printed parameters, verified on a
    fine grid;
    ``--gamma min`` minimises the level per region (give ``--gain-bound``),
    ``--pole-disk R`` adds the closed-loop pole disk |s| < R [rad/s],
    ``--strict`` shares one certificate over all regions. ``--json`` prints the
    whole design: per region and grid point the linearised A, B and the gains,
    certificates, solver statuses and times, and the verification. A
    certified design is kept in the design cache (:mod:`lpv.cache`) and read
    back by the next identical call (``"cache"`` in the JSON says so, with the
    original times); ``--no-cache`` solves afresh. ``--out FILE`` also writes
    the JSON to a file (replacing an existing one only with ``--force``); every
    grid point there holds A, B, Bw, C, D, K, the LMI scaling, the solver, its
    status and times, and ``python -m lpv.analysis.recheck FILE`` re-checks every
    certificate from the file with NumPy and SciPy alone. ``--config FILE``
    reads the design from TOML (tables ``[lpv]``, ``[lmi]``, ``[weights]``;
    :mod:`lpv.design_config`), and the options override its keys.
``python -m workbench lpv margins --controller lpv_ref9 --sweep-grid 9``
    Per-channel gain, phase and delay margins, crossover, closed-loop bandwidth and its ratio to the
    25 Hz actuator bandwidth, MIMO disk margins, for any controller linear at a frozen sweep
    (:func:`hmv.registry.linear_controllers`: ``lpv_ref9``, ``lqr``, ``pdlf``, ``lpv_of``,
    ``lti_gains``, ``lti_systems``, and any registered class that declares it). The bandwidth of any
    controller measured on the nonlinear model is ``python -m workbench study bandwidth``.

A design that is not certified, or whose closed loop is unstable once the 25 Hz
actuators are in it, exits with status 1 (the report says which region failed,
with which solver status and constraint family); bad arguments exit with status 2.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from safeio.errors import ConfigError
from safeio.files import atomic_open
from workbench.cli.help_format import examples, names
from workbench.formatting import fmt

#: the one-line summary of ``lpv`` in the list of commands
SUMMARY = "LMI design, margins, loops and rate-bounded analysis"
#: Default fine-grid step of ``lpv design`` [deg] (that of
#: :func:`lpv.analysis.verify.verify_design`).
VERIFY_STEP_DEG = 0.25


def add_parser(subparsers) -> None:
    """Add the ``lpv`` command with its sub-commands.

    They are ``design``, ``margins``, ``analyze`` and ``loop``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-commands of the top-level parser.
    """
    lpv = subparsers.add_parser(
        "lpv",
        help=SUMMARY,
        description=(
            "linear design and analysis of the scheduled controllers: the LMI design (regional,\n"
            "ref [9], or one rate-bounded gain), linear margins on a sweep grid, the loops at one\n"
            "sweep, and the rate-bounded induced-L2 analysis"
        ),
        epilog=examples(
            (
                "python -m workbench lpv design --regions 4 --sweep-range 5 25 --json",
                "ref [9]'s regional design, verified, as JSON",
            ),
            (
                "python -m workbench lpv margins --controller lqr --sweep-grid 9",
                "linear margins of the LQR schedule at 9 sweeps",
            ),
        ),
    )
    from hmv.registry import linear_controllers

    kinds = lpv.add_subparsers(dest="lpv_kind", required=True)
    d = kinds.add_parser(
        "design",
        help="LPV state-feedback design by LMIs (regional, ref [9]; or --method pdlf)",
        description=(
            "LPV state-feedback design by LMIs: ref [9]'s regional design (one gain per region,\n"
            "switched by sweep) or, with --method pdlf, "
            "one gain smooth in the sweep for a bounded\n"
            "sweep rate. The design is verified on a fine "
            "grid; every option overrides the same key\n"
            "of --config. Exit status 1 when a region is not certified or the loop with the\n"
            "actuators is unstable."
        ),
        epilog=examples(
            (
                (
                    "python -m workbench lpv design --regions 4 --sweep-range 5 25 --gamma 3.5 "
                    "--decay 0.5 --eps 1e-4 --overlap 1"
                ),
                "the ref [9] design with the printed parameters",
            ),
            (
                "python -m workbench lpv design --gamma min --gain-bound 10 --out design.json",
                (
                    "the least level per region, written with every matrix for python -m "
                    "lpv.analysis.recheck design.json"
                ),
            ),
            (
                "python -m workbench lpv design --method pdlf --rate-bound 10 --json",
                "one rate-bounded gain over the range, as JSON",
            ),
        ),
    )
    d.add_argument(
        "--config",
        type=Path,
        metavar="FILE",
        help="TOML design file with the tables [lpv], [lmi], [weights] (lpv.design_config)",
    )
    d.add_argument("--regions", type=int, help="number of regions n_c (default 4)")
    d.add_argument(
        "--sweep-range",
        type=float,
        nargs=2,
        metavar=("LO", "HI"),
        help="designed sweep range [deg] (default 5 25)",
    )
    d.add_argument("--gamma", help="H-infinity level, or 'min' to minimise it (default 3.5)")
    d.add_argument("--decay", type=float, help="decay rate lambda [1/s] (default 0.5)")
    d.add_argument("--eps", type=float, help="LMI strictness margin epsilon [1/s] (default 1e-4)")
    d.add_argument("--overlap", type=float, help="overlap band half-width [deg] (default 1)")
    d.add_argument(
        "--pole-disk", type=float, metavar="R", help="closed-loop poles in |s| < R [rad/s]"
    )
    d.add_argument(
        "--strict", action="store_true", default=None, help="one certificate shared by all regions"
    )
    d.add_argument(
        "--gain-bound", type=float, help="bound on the scaled gain norm (see lpv.specs.LmiSpec)"
    )
    d.add_argument(
        "--W-e", type=float, dest="W_e", help="attitude-error weight [N m/rad] (default 2000)"
    )
    d.add_argument("--W-u", type=float, dest="W_u", help="moment weight [-] (default 1)")
    d.add_argument("--points", type=int, help="equally spaced design points per region (default 3)")
    d.add_argument("--solver", metavar="NAME", help="conic solver, CLARABEL (default) or SCS")
    d.add_argument(
        "--verify-step",
        type=float,
        default=VERIFY_STEP_DEG,
        help="fine verification grid step [deg]",
    )
    d.add_argument(
        "--no-cache",
        action="store_true",
        help="solve afresh: neither read nor write the design cache (lpv.cache)",
    )
    d.add_argument("--json", action="store_true", help="print the whole design as JSON on stdout")
    d.add_argument("--out", type=Path, metavar="FILE", help="also write the JSON to this file")
    d.add_argument("--force", action="store_true", help="overwrite an existing --out file")
    d.set_defaults(run=run)
    m = kinds.add_parser(
        "margins",
        help="linear margins and bandwidth of a scheduled controller on a sweep grid",
        description=(
            "per-channel gain, phase and delay margins, crossover, closed-loop bandwidth and its\n"
            "ratio to the actuator bandwidth, and the MIMO disk margin, of a scheduled linear\n"
            "controller on equally spaced sweeps of its range (loop broken at the plant input,\n"
            "actuators in the loop); the bandwidth of any controller measured on the nonlinear\n"
            "model is 'study bandwidth'"
        ),
        epilog=examples(
            (
                "python -m workbench lpv margins --controller lpv_ref9 --sweep-grid 9",
                "ref [9]'s schedule at 9 sweeps from 5 to 25 deg",
            ),
            (
                "python -m workbench lpv margins --controller lqr --sweep-grid 1 --json",
                "the LQR schedule at the middle of its range, as JSON",
            ),
        ),
    )
    m.add_argument(
        "--controller",
        default="lpv_ref9",
        metavar="NAME",
        help=f"controller linear at a frozen sweep, one of {names(linear_controllers())}",
    )
    m.add_argument(
        "--sweep-grid",
        type=int,
        default=5,
        metavar="N",
        help="number of equally spaced sweeps over the controller's range, 1..200 (1: its middle)",
    )
    m.add_argument(
        "--sweep-range",
        type=float,
        nargs=2,
        metavar=("LO", "HI"),
        help="the swept range [deg] (default the controller's scheduled range)",
    )
    m.add_argument(
        "--config",
        type=Path,
        metavar="FILE",
        help="TOML file with [controllers.<name>] parameters and a [scenario] vehicle table",
    )
    m.add_argument("--json", action="store_true", help="print the study as JSON on stdout")
    m.set_defaults(run=run)
    from workbench.cli.lpv_analyze import add_analyze_parser

    add_analyze_parser(kinds)
    from workbench.cli.lpv_loop import add_loop_parser

    add_loop_parser(kinds)
    from workbench.cli.lpv_synthesize import add_synthesize_parser

    add_synthesize_parser(kinds)
    from workbench.cli.lpv_simulate import add_simulate_parser

    add_simulate_parser(kinds)


def run(args) -> int:
    """Run ``lpv design`` (regional) or ``lpv margins``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0 on success, 1 for a design that is not certified or not stable with the actuators.
    """
    return _design(args) if args.lpv_kind == "design" else _margins(args)


def _gamma(text: str):
    """``--gamma``: a level, or None (minimise) for 'min'."""
    from lpv.design_config import MINIMISE

    if str(text).strip().lower() in MINIMISE:
        return None
    try:
        return float(text)
    except ValueError:
        raise ConfigError("--gamma", "must be a number > 0 or 'min'", text) from None


#: ``lpv design`` options and the key of the design file each one overrides.
_DESIGN_OPTIONS = {
    "regions": ("lpv", "n_regions"),
    "sweep_range": ("lpv", "sweep_range_deg"),
    "overlap": ("lpv", "overlap_deg"),
    "points": ("lpv", "points_per_region"),
    "strict": ("lpv", "strict"),
    "decay": ("lmi", "decay"),
    "eps": ("lmi", "epsilon"),
    "pole_disk": ("lmi", "pole_disk"),
    "gain_bound": ("lmi", "gain_bound"),
    "solver": ("lmi", "solver"),
    "W_e": ("weights", "W_e"),
    "W_u": ("weights", "W_u"),
}


def _design_spec(args):
    """The design of ``--config`` (if any) with every given option applied.

    Validated by the spec models.
    """
    from lpv.design_config import design_spec

    overrides: dict = {"lpv": {}, "lmi": {}, "weights": {}}
    for option, (table, key) in _DESIGN_OPTIONS.items():
        value = getattr(args, option)
        if value is not None:
            overrides[table][key] = tuple(value) if isinstance(value, list) else value
    if args.gamma is not None:
        overrides["lmi"]["gamma"] = _gamma(args.gamma)
    return design_spec(_read_design_file(args.config) if args.config else {}, overrides)


def _read_design_file(path: Path) -> dict:
    """The tables of a TOML design file (bad files are ConfigErrors on ``--config``)."""
    from workbench.config import read_toml

    return read_toml(path, tables=("lpv", "lmi", "weights"), field="--config")


def _design(args) -> int:
    from lpv.analysis.verify import verify_design, verify_points
    from lpv.cache import cached_build
    from lpv.synthesis.regional import design_regional
    from nonlinear.vehicle import VehicleModel

    spec = _design_spec(args)
    verify_points(
        args.verify_step, spec.sweep_range_deg, field="--verify-step"
    )  # before the design
    if args.out is not None and args.out.is_dir():
        raise ConfigError(
            "--out", "is a directory; give a file name such as design.json", str(args.out)
        )
    if args.out is not None and args.out.exists() and not args.force:
        raise ConfigError("--out", "file exists; use --force to overwrite", str(args.out))
    nominal = VehicleModel()

    def verify(design, step=args.verify_step):
        gains_ok = all(r.synthesis.K is not None for r in design.regions)
        return verify_design(nominal, design, step_deg=step) if gains_ok else None

    # the cache stores the default verification only; another step is verified here
    default_step = args.verify_step == VERIFY_STEP_DEG
    built = cached_build(
        "regional",
        nominal,
        spec,
        design=lambda: design_regional(nominal, spec),
        verify=verify if default_step else None,
        keep=lambda d: d.certified,
        cache=not args.no_cache,
        recheck=lambda d: verify(d, VERIFY_STEP_DEG),
    )
    design = built.design
    verification = built.verification if default_step else verify(design)
    report = design.as_dict()
    report["verification"] = verification.as_dict() if verification is not None else None
    report["cache"] = built.info.as_dict()
    if args.out is not None:
        _write_atomic(args.out, json.dumps(report, default=float))
    if args.json:
        json.dump(report, sys.stdout, default=float)
        sys.stdout.write("\n")
    else:
        _print_design(design, verification)
    usable = verification is not None and verification.agrees and verification.stable_with_actuators
    return 0 if design.certified and usable else 1


def _write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (:func:`safeio.files.atomic_open`)."""
    with atomic_open(path, "w", encoding="utf-8") as handle:
        handle.write(text)


def _print_design(design, verification) -> None:
    import numpy as np

    from lpv.analysis.verify import agreement_summary

    spec = design.spec
    g = spec.lmi.gamma
    print(
        f"lpv design: {spec.n_regions} regions of {spec.width_deg:g} deg over "
        f"{spec.sweep_range_deg[0]:g}..{spec.sweep_range_deg[1]:g} deg, overlap "
        f"+-{spec.overlap_deg:g} deg, gamma {'min' if g is None else f'{g:g}'}, decay "
        f"{spec.lmi.decay:g}, eps {spec.lmi.epsilon:g}{', strict' if spec.strict else ''} "
        f"({'from the design cache; solved in ' if design.from_cache else ''}"
        f"{design.design_time_s:.2f} s)"
    )
    for r in design.regions:
        s = r.synthesis
        line = (
            f"  region {r.index + 1} [{r.limits_deg[0]:g}, {r.limits_deg[1]:g}] deg, "
            f"{len(r.grid_deg)} points: {s.status}"
        )
        if len(s.attempts) > 1:
            line += " after " + ", ".join(
                f"{a.status} ({a.scaling} scaling)" for a in s.attempts[:-1]
            )
        if s.certified:
            dec = min(p.decay for p in s.points)
            hin = max(p.hinf for p in s.points)
            line += (
                f", gamma {s.gamma:.4g}, |K| {np.linalg.norm(s.K, 2):.4g} N m/rad, decay "
                f"{dec:.3f}, H-inf {hin:.3f}; compile {s.compile_time_s:.3f} s, solve "
                f"{s.solve_time_s:.3f} s"
            )
        else:
            line += (f" ({s.family})" if s.family else "") + f": {s.message}"
        print(line)
    scaled = next((r.synthesis.attempts[0] for r in design.regions if r.synthesis.attempts), None)
    if scaled is not None:
        print(
            f"  LMI scaling ({scaled.scaling}): states "
            f"{', '.join(f'{t:.3g}' for t in scaled.state_scale)}; inputs "
            f"{', '.join(f'{t:.3g}' for t in scaled.input_scale)}"
        )
    if verification is not None:
        v = verification
        missed = "; spec missed between grid points at " + str(list(v.violations))
        missed = missed if v.violations else ""
        print(
            f"  verification on {v.sigma_deg.size} sweeps: min decay {v.min_decay:.3f} 1/s "
            f"(with actuators {np.min(v.decay_with_actuators):.3f}), max H-inf {v.max_hinf:.3f}; "
            f"{agreement_summary(design, v)}{missed}"
        )
        if not v.stable_with_actuators:
            bad = v.sigma_deg[v.decay_with_actuators <= 0]
            print(
                f"  UNSTABLE with the 25 Hz actuators in the loop at {bad.size} sweeps "
                f"({bad[0]:g}..{bad[-1]:g} deg): the design model neglects them; bound the gain "
                "harder or add --pole-disk"
            )


def _margins(args) -> int:
    import numpy as np

    from hmv.registry import linear_controller_class, make_controller
    from lpv.analysis.loops import frozen_margins
    from nonlinear.reference import check_sweep_deg
    from workbench.cli.lpv_loop import linearised_vehicle
    from workbench.config import controller_params, read_toml

    linear_controller_class(args.controller, "--controller")
    if not 1 <= args.sweep_grid <= 200:
        raise ConfigError("--sweep-grid", "must be an integer in [1, 200]", args.sweep_grid)
    if args.sweep_range is not None:
        lo, hi = (check_sweep_deg(v, "--sweep-range") for v in args.sweep_range)
        if not lo <= hi:
            raise ConfigError("--sweep-range", "needs LO <= HI [deg]", args.sweep_range)
    data = read_toml(args.config) if args.config else {}
    nominal = linearised_vehicle(data, "lpv margins")
    controller = make_controller(
        args.controller, nominal, **controller_params(data, args.controller)
    )
    if args.sweep_range is None:
        lo, hi = controller.scheduled_range_deg()
    grid = (
        np.linspace(lo, hi, args.sweep_grid) if args.sweep_grid > 1 else np.array([0.5 * (lo + hi)])
    )
    study = frozen_margins(controller, [float(s) for s in grid])
    report = {"controller": args.controller, "linear": study.as_dict()}
    if args.json:
        json.dump(report, sys.stdout, default=float)
        sys.stdout.write("\n")
    else:
        _print_margins(report)
    return 0


def _fmt(value, digits: int = 3) -> str:
    """``value`` by the one formatter, None shown as "unbounded"."""
    return fmt(value, digits, absent="unbounded")


def _print_margins(report) -> None:
    from lpv.analysis.margins import python_control_gain_margin_db

    print(f"lpv margins: {report['controller']}")
    lin = report.get("linear")
    if lin:
        print(
            f"  loop broken at the plant input, actuators in the loop ({lin['time_s']:.2f} s); "
            f"actuator bandwidth {lin['actuator_bandwidth_rad_s']:.4g} rad/s"
        )
        for p in lin["points"]:
            if p["disk_margin_note"]:
                disk = p["disk_margin_note"]
            else:
                disk = (
                    f"{_fmt(p['disk_margin'])} (gain +-{_fmt(p['disk_gain_margin_db'])} dB, "
                    f"phase {_fmt(p['disk_phase_margin_deg'])} deg)"
                )
            print(
                f"  sigma {p['sigma_deg']:g} deg: {'stable' if p['stable'] else 'UNSTABLE'}, disk "
                f"margin {disk}"
            )
            for c in p["channels"]:
                up, down = c["gain_margin_db"], c["gain_reduction_margin_db"]
                print(
                    f"    {c['channel']:5s} GM up {_fmt(up)} dB, down {_fmt(down)} dB "
                    "(python-control's stability_margins: "
                    f"{_fmt(python_control_gain_margin_db(up, down))} dB), PM "
                    f"{_fmt(c['phase_margin_deg'])} deg, delay margin "
                    f"{_fmt(c['delay_margin_s'])} s, w_c {_fmt(c['crossover_rad_s'])} rad/s, "
                    f"bandwidth loop {_fmt(c['loop_bandwidth_rad_s'])} rad/s "
                    f"({_fmt(c['loop_bandwidth_ratio'])} of the actuator's), command "
                    f"{_fmt(c['command_bandwidth_rad_s'])} rad/s"
                )
        for note in lin["notes"]:
            print(f"  note: {note}")
