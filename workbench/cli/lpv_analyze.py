"""``python -m workbench lpv analyze``: rate-bounded induced-L2 analysis of a schedule or user data.

Examples
--------
``python -m workbench lpv analyze --controller lpv_ref9 --rate-bound 10 --basis 1,s,s2 --json``
    The closed loop of a workbench schedule (``lpv_ref9``, ``lqr``, the static adapter
    ``lti_gains``: any controller flying a packed gain schedule) linearised on ``--sweep-grid``
    sweeps over its range, analysed for ``|sigma_dot| <= nu`` [deg/s] with
    ``X(sigma) = sum f_i(sigma) X_i``. The JSON gives gamma (the solver's and the NumPy-certified
    one), the ``X_i``, the status, the cvxpy compile and solver times, the constant-X bound
    (rate-unbounded when ``A`` does not depend on the rate; with the plant's rate term it still sees
    ``A(sigma, +-nu)``), the frozen-point lower bound, a lower bound from simulated worst-case sweep
    trajectories, the certificate checked on a grid ``--fine-factor`` times finer (re-linearised),
    and what the model leaves out; for ``lpv_ref9`` also the switching certificate (dwell time)
    against the paper's sweep and faster ones.
``python -m workbench lpv analyze --system FILE.npz --rate-bound NU --json``
    User data: ``grid`` (N), ``A`` (N, n, n), ``B`` (N, n, m), ``C`` (N, p, n), ``D`` (N, p, m),
    ``basis`` (N, k), ``basis_derivative`` (N, k) (optional ``A_rate``); ``NU`` in the grid's unit
    per second. The finer-grid check interpolates the matrices and the basis linearly and says so.

``python -m workbench lpv design --method pdlf --rate-bound 10 --basis 1,s,s2 --json``
    The rate-bounded design: one smooth gain ``K(sigma) = Y(sigma) X(sigma)^-1`` for the whole range
    (:mod:`lpv.synthesis.pdlf_design`), with the design options of ``lpv design`` (``--gamma``,
    ``--decay``, ``--eps``, ``--pole-disk``, ``--gain-bound``, weights, ``--solver``, ``--out``);
    the JSON holds per grid point A, B, Bw, C, D and K, the X_i and Y_i, the fine-grid verification
    of the flown schedule and the rate-bounded analysis of the closed loop on a 4x finer grid.

Exit status: 0 with a certified bound (design), 1 without one, 2 for bad input (one line). The JSON
is strict: an infinite figure (the norm of an unstable frozen point) is ``null``, and
``frozen_lower_bound.unstable_at`` lists the unstable grid points.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from safeio.errors import ConfigError
from safeio.json_values import strict_json
from workbench.cli.help_format import examples
from workbench.formatting import fmt


def add_analyze_parser(kinds) -> None:
    """Add ``analyze`` to the ``lpv`` sub-commands, and ``--method pdlf`` to ``lpv design``.

    Parameters
    ----------
    kinds : argparse._SubParsersAction
        The sub-commands of ``lpv``; its ``design`` parser, when present, gets the pdlf options.
    """
    a = kinds.add_parser(
        "analyze",
        help="rate-bounded induced-L2 analysis of a schedule or a gridded LPV file",
        description=(
            "rate-bounded induced-L2 analysis (parameter-dependent Lyapunov LMIs) of the closed\n"
            "loop of a scheduled linear controller, or of a gridded LPV system from a file: the\n"
            "certified gamma for |sigma_dot| <= nu, the constant-X and frozen-point bounds, a\n"
            "simulated lower bound, and the certificate checked on a finer grid. Exit status 1\n"
            "without a certified bound."
        ),
        epilog=examples(
            (
                (
                    "python -m workbench lpv analyze --controller lpv_ref9 --rate-bound 10 --basis "
                    "1,s,s2"
                ),
                "ref [9]'s schedule for sweep rates up to 10 deg/s",
            ),
            (
                "python -m workbench lpv analyze --system plant.npz --rate-bound 0.5 --json",
                "your own gridded system (grid, A, B, C, D, basis, basis_derivative), as JSON",
            ),
        ),
    )
    src = a.add_mutually_exclusive_group(required=True)
    src.add_argument(
        "--controller",
        metavar="NAME",
        help="a controller flying a packed gain schedule: lpv_ref9, lqr or lti_gains",
    )
    src.add_argument(
        "--system",
        type=Path,
        metavar="FILE",
        help="gridded LPV system (.npz: grid, A, B, C, D, basis, basis_derivative)",
    )
    a.add_argument(
        "--rate-bound",
        type=float,
        required=True,
        dest="rate_bound",
        help="bound nu on |sigma_dot| (> 0) [deg/s for --controller; grid unit/s for --system]",
    )
    a.add_argument(
        "--basis",
        help="basis of X(sigma), monomials of the normalised sweep (default 1,s,s2; "
        "--controller only)",
    )
    a.add_argument(
        "--sweep-grid",
        type=int,
        default=9,
        dest="grid",
        metavar="N",
        help="analysis sweeps, equally spaced over the controller's range, 2..60",
    )
    a.add_argument(
        "--sweep-range",
        type=float,
        nargs=2,
        metavar=("LO", "HI"),
        dest="sweep_range",
        help="sweeps to analyse [deg] (default the controller's range)",
    )
    a.add_argument(
        "--fine-factor", type=int, default=4, help="the check grid is this many times finer, 4..20"
    )
    a.add_argument(
        "--actuators",
        action="store_true",
        help="the loop with the 25 Hz surface actuators (15 states)",
    )
    a.add_argument(
        "--no-rate-terms", action="store_true", help="leave the plant's sweep-rate term out of A"
    )
    a.add_argument(
        "--no-trajectory",
        action="store_true",
        help="skip the simulated worst-trajectory lower bound",
    )
    a.add_argument(
        "--solver", default="CLARABEL", metavar="NAME", help="conic solver, CLARABEL or SCS"
    )
    a.add_argument(
        "--config", type=Path, metavar="FILE", help="TOML file with [controllers.<name>] parameters"
    )
    a.add_argument("--json", action="store_true", help="print the analysis as JSON on stdout")
    a.set_defaults(run=run)
    design = kinds.choices.get("design")
    if design is not None:
        _add_pdlf_method(design)


def _agreement(verification: dict, certified: bool) -> str:
    """The verification's verdict, never "agrees" for a design with no certificate."""
    if not verification["agrees"]:
        return "DISAGREES with the certificate"
    if certified:
        return "agrees with the certificate"
    return "not certified, so there is no certificate to agree with"


def _add_pdlf_method(design) -> None:
    """``lpv design --method pdlf``: the rate-bounded design's options on the design parser.

    The regional design's own options that also make sense here are shared (``--sweep-range``,
    ``--gamma``, ``--decay``, ``--eps``, ``--pole-disk``, ``--gain-bound``, ``--W-e``, ``--W-u``,
    ``--solver``, ``--json``, ``--out``, ``--force``); the regional layout options are refused with
    it.
    """
    regional_run = design.get_default("run")
    design.add_argument(
        "--method",
        choices=("regional", "pdlf"),
        default="regional",
        help=(
            "regional (ref [9], switched) or pdlf (one rate-bounded smooth gain); default regional"
        ),
    )
    design.add_argument(
        "--rate-bound",
        type=float,
        dest="rate_bound",
        default=None,
        help="pdlf: bound on |sigma_dot| [deg/s] (>= 0, default 10)",
    )
    design.add_argument(
        "--basis", default=None, help="pdlf: basis of X(sigma) and Y(sigma) (default 1,s,s2)"
    )
    design.add_argument(
        "--sweep-grid",
        type=int,
        default=None,
        dest="grid",
        metavar="N",
        help="pdlf: equally spaced design sweeps over --sweep-range (default 9)",
    )

    def dispatch(args) -> int:
        if args.method == "pdlf":
            return run_pdlf(args)
        for name, option in (
            ("rate_bound", "--rate-bound"),
            ("basis", "--basis"),
            ("grid", "--sweep-grid"),
        ):
            if getattr(args, name) is not None:
                raise ConfigError(option, "applies to --method pdlf only", getattr(args, name))
        return regional_run(args)

    design.set_defaults(run=dispatch)


def _check_args(args) -> None:
    if not (np.isfinite(args.rate_bound) and args.rate_bound > 0):
        raise ConfigError("--rate-bound", "must be finite and > 0", args.rate_bound)
    if not 2 <= args.grid <= 60:
        raise ConfigError("--sweep-grid", "must be an integer in [2, 60]", args.grid)
    if not 4 <= args.fine_factor <= 20:
        raise ConfigError("--fine-factor", "must be an integer in [4, 20]", args.fine_factor)
    if args.system is not None and args.sweep_range is not None:
        raise ConfigError(
            "--sweep-range", "comes from the file's grid with --system", args.sweep_range
        )
    if args.system is not None and args.basis is not None:
        raise ConfigError(
            "--basis",
            "comes from the file with --system (its basis and basis_derivative)",
            args.basis,
        )
    if str(args.solver).upper() not in ("CLARABEL", "SCS"):
        raise ConfigError("--solver", "must be CLARABEL or SCS", args.solver)


def _controller_systems(args):
    from hmv.registry import REGISTRY, make_controller
    from lpv.gridded_build import controller_schedule, finer_grid, schedule_system
    from nonlinear.vehicle import VehicleModel
    from safeio.errors import unknown_name
    from workbench.config import controller_params, read_toml

    if args.controller not in REGISTRY:
        raise unknown_name("--controller", args.controller, REGISTRY)
    data = read_toml(args.config) if args.config else {}
    nominal = VehicleModel()
    controller = make_controller(
        args.controller, nominal, **controller_params(data, args.controller)
    )
    if args.sweep_range is not None:
        from lpv.linearize import SWEEP_LIMITS_DEG

        lo, hi = args.sweep_range
        if not (SWEEP_LIMITS_DEG[0] <= lo < hi <= SWEEP_LIMITS_DEG[1]):
            raise ConfigError(
                "--sweep-range",
                f"must satisfy {SWEEP_LIMITS_DEG[0]:g} <= LO < HI <= {SWEEP_LIMITS_DEG[1]:g} [deg]",
                args.sweep_range,
            )
    table, (lo, hi), attitude, weights = controller_schedule(
        controller, "--controller", args.sweep_range
    )
    grid = np.linspace(lo, hi, args.grid)
    build = {
        "weights": weights,
        "attitude_deg": attitude,
        "rate_bound_deg_s": args.rate_bound,
        "basis": args.basis or "1,s,s2",
        "actuators": args.actuators,
        "rate_terms": not args.no_rate_terms,
    }
    start = time.perf_counter()
    system = schedule_system(nominal, table, grid, label=args.controller, **build)
    linearise = time.perf_counter() - start
    start = time.perf_counter()
    fine = schedule_system(
        nominal, table, finer_grid(grid, args.fine_factor), label=args.controller, **build
    )
    fine = fine.replace(notes=fine.notes + ("re-linearised at every point of the finer grid",))
    return (
        system,
        fine,
        controller,
        nominal,
        {"linearisation_s": linearise, "fine_linearisation_s": time.perf_counter() - start},
    )


def _file_systems(args):
    from lpv.gridded import load_npz
    from lpv.gridded_build import finer_grid

    system = load_npz(args.system, rate_bound=args.rate_bound)
    if system.grid.size < 2:
        fine = system
    else:
        fine = system.interpolated(finer_grid(system.grid, args.fine_factor))
    return system, fine, None, None, {}


def analyze(args) -> dict:
    """The whole analysis as a JSON-ready dict (also used by the tests).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``lpv analyze`` command line.

    Returns
    -------
    dict
        The source, the grid, the certified gamma and its certificate, the bounds, the finer-grid
        check and the notes; non-finite figures still as floats (see :func:`strict_json`).
    """
    from lpv.analysis.hinf import hinf_norm
    from lpv.analysis.rate_bounded import analyze_rate_bounded, check_on_grid
    from lpv.analysis.worst_trajectory import trajectory_lower_bound
    from lpv.gridded import constant_basis
    from lpv.synthesis.regional import RegionalDesign

    _check_args(args)
    begin = time.perf_counter()
    system, fine, controller, nominal, times = (
        _controller_systems if args.controller else _file_systems
    )(args)
    result = analyze_rate_bounded(system, solver=args.solver)
    constant = analyze_rate_bounded(
        system.with_basis(constant_basis(system.grid.size)), solver=args.solver
    )
    frozen = np.array(
        [
            hinf_norm(system.A[k], system.B[k], system.C[k], system.D[k]).value
            for k in range(system.grid.size)
        ]
    )
    k_worst = int(np.argmax(frozen))
    report = {
        "system": system.summary(),
        "rate_bounded": result.as_dict(),
        "constant_X": constant.as_dict(include_X=False),
        "frozen_lower_bound": {
            "gamma": float(frozen[k_worst]),
            "at": float(system.grid[k_worst]),
            "per_point": frozen.tolist(),
            "unstable_at": system.grid[~np.isfinite(frozen)].tolist(),
        },
    }
    report["fine_grid"] = (
        check_on_grid(result, fine).as_dict()
        if result.X and np.isfinite(result.gamma_certified or np.inf)
        else None
    )
    report["trajectory_lower_bound"] = (
        None if args.no_trajectory else trajectory_lower_bound(system).as_dict()
    )
    if isinstance(getattr(controller, "design", None), RegionalDesign):  # it switches by region
        report["switching"] = _switching(controller, nominal, args.rate_bound)
    times.update(
        compile_s=result.compile_time_s,
        solve_s=result.solve_time_s,
        build_s=result.build_time_s,
        total_s=time.perf_counter() - begin,
    )
    report["times"] = times
    report["notes"] = list(system.notes)
    return report


def _switching(controller, nominal, rate_bound) -> dict:
    """Dwell-time certificate of the regional design against the sweep's own switching."""
    from lpv.analysis.sweep_rate_study import SWEEP_DURATIONS_S
    from lpv.analysis.switching import regional_certificate, sweep_switches

    design = controller.design
    cert = regional_certificate(design, nominal=nominal, rate_bound_deg_s=rate_bound)
    dwell = cert.get("with_rate_terms", cert["with_frozen_decay"])["dwell_time_s"]
    sweeps = []
    for duration in SWEEP_DURATIONS_S:
        s = sweep_switches(
            design.spec.boundaries_deg, nominal=nominal, duration_s=duration
        ).as_dict()
        s["dwell_time_s"] = dwell
        s["dwell_met"] = (
            None
            if s["min_interval_s"] is None or dwell is None
            else bool(s["min_interval_s"] >= dwell)
        )
        sweeps.append(s)
    cert["sweeps"] = sweeps
    cert["note"] = (
        "hard switching at the region boundaries (overlap bands ignored); the blended schedule "
        "is what the rate-bounded analysis above covers"
    )
    return cert


def run(args) -> int:
    """Run ``lpv analyze``: the analysis as JSON or as a summary.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0 with a certified bound, 1 without.
    """
    report = strict_json(analyze(args))
    if args.json:
        json.dump(report, sys.stdout, allow_nan=False)
        sys.stdout.write("\n")
    else:
        _print(report)
    return 0 if report["rate_bounded"]["certified"] else 1


def _fmt(value, digits: int = 5) -> str:
    """``value`` by the one formatter, None shown as "none"."""
    return fmt(value, digits, absent="none")


def _print(report) -> None:
    s, r = report["system"], report["rate_bounded"]
    unit = s["parameter_unit"] or "unit"
    print(
        f"lpv analyze: {s['label']}, {len(s['grid'])} grid points "
        f"{s['grid'][0]:g}..{s['grid'][-1]:g} {unit}, |sigma_dot| <= {s['rate_bound']:g} {unit}/s, "
        f"basis {','.join(s['basis'])}, {s['states']} states"
    )
    print(
        f"  rate-bounded gamma {_fmt(r['gamma_certified'])} ({r['status']}; {r['message']}); "
        f"compile {r['compile_time_s']:.3f} s, solve {r['solve_time_s']:.3f} s"
    )
    c = report["constant_X"]
    kind = "with A(sigma, +-nu)" if s["rate_dependent_A"] else "rate-unbounded"
    print(
        f"  constant-X ({kind}) gamma {_fmt(c['gamma_certified'])}; frozen-point lower bound "
        f"{report['frozen_lower_bound']['gamma']:.5g} at {report['frozen_lower_bound']['at']:g} "
        f"{unit}"
    )
    t = report["trajectory_lower_bound"]
    if t is not None:
        print(
            f"  simulated lower bound {_fmt(t['gamma_lower'])} ({t['trajectory']}, "
            f"{t['horizon_s']:.3g} s window)"
        )
    f = report["fine_grid"]
    if f is not None:
        print(
            f"  on a {f['points']}-point grid the certificate needs gamma "
            f"{_fmt(f['max_gamma_required'])} "
            f"({'holds' if f['holds'] else 'does NOT hold between the grid points'}); frozen max "
            f"{f['max_frozen_hinf']:.5g}"
        )
    sw = report.get("switching")
    if sw is not None:
        dwell = sw.get("with_rate_terms", sw["with_frozen_decay"])
        print(
            f"  switching: mu {dwell['mu']:.5g}, decay {dwell['decay']:.4g} 1/s, dwell time "
            f"{_fmt(dwell['dwell_time_s'], 4)} s"
        )
        for sweep in sw["sweeps"]:
            met = sweep["dwell_met"]
            dwell_note = "" if met is None else ", dwell met" if met else ", DWELL MISSED"
            print(
                f"    sweep over {sweep['duration_s']:g} s (peak {sweep['peak_rate_deg_s']:.3g} "
                f"deg/s): {len(sweep['switch_times_s'])} switches, shortest interval "
                f"{_fmt(sweep['min_interval_s'], 3)} s{dwell_note}"
            )
    for note in report["notes"]:
        print(f"  note: {note}")


def _pdlf_spec(args):
    """The :class:`lpv.synthesis.pdlf_design.PdlfSpec` of the command line.

    Each option left out takes its default.
    """
    from lpv.synthesis.pdlf_pipeline import pdlf_spec

    for name in ("config", "regions", "overlap", "strict", "points"):
        if getattr(args, name, None) not in (None, False):
            raise ConfigError(f"--{name}", "applies to --method regional only", getattr(args, name))
    values = {}
    if args.gamma is not None:
        gamma_text = str(args.gamma).strip().lower()
        if gamma_text in ("min", "none"):
            values["gamma"] = None
        else:
            try:
                values["gamma"] = float(gamma_text)
            except ValueError:
                raise ConfigError("--gamma", "must be a number > 0 or 'min'", args.gamma) from None
    if args.rate_bound is not None and not (np.isfinite(args.rate_bound) and args.rate_bound >= 0):
        raise ConfigError("--rate-bound", "must be finite and >= 0 [deg/s]", args.rate_bound)
    for key, value in (
        ("decay", args.decay),
        ("epsilon", args.eps),
        ("pole_disk", args.pole_disk),
        ("gain_bound", args.gain_bound),
        ("solver", args.solver or None),
        ("W_e", args.W_e),
        ("W_u", args.W_u),
        ("sweep_range_deg", args.sweep_range),
        ("n_points", args.grid),
        ("rate_bound_deg_s", args.rate_bound),
        ("basis", args.basis),
    ):
        if value is not None:
            values[key] = value
    try:
        return pdlf_spec(**values)
    except ConfigError as err:  # named by the option that set the field
        option = _PDLF_OPTIONS.get(err.field.split(".", 1)[-1].split(".")[0])
        if option is None:
            raise
        raise ConfigError(option, err.message, err.value) from None


#: the field of the pdlf specification each ``lpv design --method pdlf`` option sets
_PDLF_OPTIONS = {
    "decay": "--decay",
    "epsilon": "--eps",
    "pole_disk": "--pole-disk",
    "gain_bound": "--gain-bound",
    "gamma": "--gamma",
    "solver": "--solver",
    "W_e": "--W-e",
    "W_u": "--W-u",
    "sweep_range_deg": "--sweep-range",
    "n_points": "--sweep-grid",
    "rate_bound_deg_s": "--rate-bound",
    "basis": "--basis",
}


def pdlf_report(args) -> tuple[dict, bool]:
    """The pdlf design, its verification and its analysis on a 4x finer grid.

    And whether the design is usable.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``lpv design --method pdlf`` command line.

    Returns
    -------
    report : dict
        The design, the verification of the flown schedule and the analysis, JSON-ready
        (:meth:`lpv.synthesis.pdlf_pipeline.VerifiedPdlf.as_dict`).
    usable : bool
        Whether the design is certified, verified and stable with the actuators.
    """
    from lpv.analysis.verify import verify_points
    from lpv.synthesis.pdlf_pipeline import design_verified_pdlf
    from nonlinear.vehicle import VehicleModel

    spec = _pdlf_spec(args)
    verify_points(
        args.verify_step, spec.sweep_range_deg, field="--verify-step"
    )  # before the design
    if args.out is not None and args.out.is_dir():
        raise ConfigError(
            "--out", "is a directory; give a file name such as design.json", str(args.out)
        )
    if args.out is not None and args.out.exists() and not args.force:
        raise ConfigError("--out", "file exists; use --force to overwrite", str(args.out))
    verified = design_verified_pdlf(
        VehicleModel(), spec, verify_step_deg=args.verify_step, verify_field="--verify-step"
    )
    return verified.as_dict(), verified.usable


def run_pdlf(args) -> int:
    """Run ``lpv design --method pdlf``.

    The design is printed as JSON or as a summary, and optionally written to ``--out``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0 for a certified, verified design, 1 otherwise.
    """
    from safeio.files import atomic_open

    report, usable = pdlf_report(args)
    report = strict_json(report)
    text = json.dumps(report, allow_nan=False)
    if args.out is not None:
        with atomic_open(args.out, "w", encoding="utf-8") as handle:
            handle.write(text)
    if args.json:
        sys.stdout.write(text + "\n")
    else:
        spec, syn = report["spec"], report["synthesis"]
        print(
            f"lpv design --method pdlf: {spec['n_points']} sweeps over "
            f"{spec['sweep_range_deg'][0]:g}..{spec['sweep_range_deg'][1]:g} deg, |sigma_dot| <= "
            f"{spec['rate_bound_deg_s']:g} deg/s, basis {spec['basis']}: {syn['status']}, "
            f"{syn['message']} (compile {syn['compile_time_s']:.3f} s, solve "
            f"{syn['solve_time_s']:.3f} s)"
        )
        v, a = report["verification"], report["analysis"]
        if v is not None:
            print(
                f"  verification on {len(v['sigma_deg'])} sweeps: min decay "
                f"{v['min_decay']:.3f} 1/s (with actuators {v['min_decay_with_actuators']:.3f}), "
                f"max H-inf {v['max_hinf']:.3f}; {_agreement(v, report['certified'])}"
            )
        if a is not None:
            print(
                f"  rate-bounded analysis on {a['grid_points']} sweeps (re-linearised): gamma "
                f"{_fmt(a['gamma_certified'])} ({a['status']})"
            )
    return 0 if usable else 1
