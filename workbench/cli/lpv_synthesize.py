"""``python -m workbench lpv synthesize``: rate-bounded output-feedback synthesis of a plant file.

Examples
--------
``lpv synthesize --system plant.npz --meas 2 --ctrl 2 --basis 1,cos,sin --rate-bound 5 --json``
    The generalised plant of the file (the arrays of ``lpv analyze --system``, inputs ``[w; u]``,
    outputs ``[z; y]``, optionally ``n_meas`` and ``n_ctrl``), the controller of
    :func:`lpv.synthesize` for ``|sigma_dot| <= R`` with ``X(sigma)``, ``Y(sigma)`` on the basis
    (``file``: the file's ``basis`` and ``basis_derivative``; ``1,s,s2``: monomials of the
    normalised parameter; ``1,cos,sin``: harmonics). ``--rate-bound inf`` with ``--basis 1`` is the
    rate-unbounded synthesis. The JSON holds gamma (minimum, design level, certified by the NumPy
    re-check), the statuses, the numerics done, the frozen closed-loop norms, ``X_i``, ``Y_j`` and
    the controller's matrices per grid point.

Exit status: 0 with a certified controller, 1 without one (infeasible, or the re-check failed; the
message says which), 2 for bad input (one line).
"""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path

from safeio.errors import ConfigError
from safeio.json_values import strict_json
from workbench.cli.help_format import examples


def add_synthesize_parser(kinds) -> None:
    """Add ``synthesize`` to the ``lpv`` sub-commands.

    Parameters
    ----------
    kinds : argparse._SubParsersAction
        The sub-commands of ``lpv``.
    """
    p = kinds.add_parser(
        "synthesize",
        help="rate-bounded output-feedback LPV synthesis of a gridded plant file",
        description="induced-L2 output-feedback synthesis of a gridded generalised plant\n"
        "([w; u] -> [z; y]) with parameter-dependent X(sigma), Y(sigma) for |sigma_dot| <= R,\n"
        "the controller rebuilt at every grid point and the closed loop re-checked with NumPy.\n"
        "Exit status 1 without a certified controller.",
        epilog=examples(
            (
                (
                    "python -m workbench lpv synthesize --system plant.npz --meas 2 --ctrl 2 "
                    "--basis 1,cos,sin --rate-bound 5 --back-off 0.02 --json"
                ),
                "the controller and its certificate, as JSON",
            )
        ),
    )
    p.add_argument(
        "--system",
        type=Path,
        required=True,
        metavar="FILE",
        help="gridded generalised plant (.npz: grid, A, B, C, D, basis, basis_derivative; "
        "optional n_meas, n_ctrl, rate_bound, A_rate)",
    )
    p.add_argument(
        "--meas",
        type=int,
        metavar="N",
        help="number of measurements y, the last outputs (default the file's n_meas)",
    )
    p.add_argument(
        "--ctrl",
        type=int,
        metavar="N",
        help="number of controls u, the last inputs (default the file's n_ctrl)",
    )
    p.add_argument(
        "--basis",
        default="file",
        help="basis of X and Y: file (default), monomials 1,s,s2 or harmonics 1,cos,sin",
    )
    p.add_argument(
        "--rate-bound",
        dest="rate_bound",
        metavar="R",
        help="bound on |sigma_dot| [grid unit/s], >= 0 or inf (default the file's)",
    )
    p.add_argument(
        "--back-off",
        dest="back_off",
        type=float,
        default=0.0,
        metavar="B",
        help="re-solve at gamma <= (1 + B) gamma_min, B in [0, 1] (default 0)",
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    p.set_defaults(run=run)


def _rate_bound(text):
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(
            "--rate-bound", "must be a number >= 0 [grid unit/s] or inf", text
        ) from None
    if math.isnan(value) or value < 0:
        raise ConfigError("--rate-bound", "must be a number >= 0 [grid unit/s] or inf", text)
    return value


def _basis(spec: str, plant):
    from lpv.generalized_plant import trigonometric_basis
    from lpv.gridded import polynomial_basis

    if spec == "file":
        return plant.system.basis
    terms = [t.strip() for t in spec.split(",") if t.strip()]
    if (
        terms
        and all(re.fullmatch(r"1|(cos|sin)\d*", t) for t in terms)
        and any(t != "1" for t in terms)
    ):
        return trigonometric_basis(plant.system.grid, spec)
    return polynomial_basis(plant.system.grid, spec)


def run(args) -> int:
    """Run ``lpv synthesize``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0 with a certified controller, 1 without one.
    """
    from lpv.generalized_plant import load_plant_npz
    from lpv.synthesis.output_feedback import synthesize

    nu = _rate_bound(args.rate_bound)
    for option, value in (("--meas", args.meas), ("--ctrl", args.ctrl)):
        if value is not None and value < 1:
            raise ConfigError(option, "must be an integer >= 1", value)
    plant = load_plant_npz(args.system, n_meas=args.meas, n_ctrl=args.ctrl)
    basis = _basis(args.basis, plant)
    result = synthesize(plant, basis_X=basis, basis_Y=basis, rate_bound=nu, back_off=args.back_off)
    report = {"system": plant.summary(), "synthesis": result.as_dict()}
    if args.json:
        json.dump(strict_json(report), sys.stdout, allow_nan=False)
        sys.stdout.write("\n")
    else:
        s, r = report["system"], report["synthesis"]
        bound = "inf" if r["rate_unbounded"] else f"{r['rate_bound']:g}"
        print(
            f"lpv synthesize: {s['label']}: {s['n_points']} points, {s['n_states']} states, "
            f"w {s['n_w']}, u {s['n_u']}, z {s['n_z']}, y {s['n_y']}; |sigma_dot| <= {bound}, "
            f"basis {','.join(r['basis_X'])}"
        )
        print(f"  {r['status']}: {r['message']} ({r['solve_time_s']:.2f} s)")
        for line in r["numerics"]:
            print(f"  - {line}")
    return 0 if result.certified else 1
