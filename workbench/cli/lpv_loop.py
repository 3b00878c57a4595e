"""``python -m workbench lpv loop``: the loops of a linear controller at a frozen sweep.

Examples
--------
``python -m workbench lpv loop --controller lqr --sweep-deg 15 --json``
    The loop ``L`` broken at the plant input's command side (the moment command, before the
    actuators), the command-input sensitivity ``S_command`` and its complementary ``T_command``
    (JSON keys) at 15 deg, with the 25 Hz actuators in the loop (:func:`lpv.analysis.loops.loops`):
    their A, B, C, D and signal names, the per-channel gain, phase and delay margins with the
    crossover frequency (those of ``lpv margins``), and the disk margin.
``python -m workbench lpv loop --controller pdlf --sweep-deg 15``
    Any controller linear at a frozen sweep (:func:`hmv.registry.linear_controllers`).
``python -m workbench lpv loop --controller lti_systems --config my.toml --sweep-deg 12.5``
    Your own gains or systems (``[controllers.lti_gains]`` or
    ``[[controllers.lti_systems.systems]]`` tables, :mod:`lpv.controllers.lti_adapter`), read from
    the configuration file.

Exit status: 0, or 1 when the closed loop is unstable at that sweep; bad arguments (a controller
that is not linear at a frozen sweep, a sweep outside the model's range) exit with status 2 and one
line.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from safeio.errors import ConfigError
from workbench.cli.help_format import examples
from workbench.formatting import fmt

#: the ``[scenario]`` keys a linear command applies: the vehicle model it linearises (of the
#: ``base`` scenario, with the ``vehicle`` table on top)
LINEAR_SCENARIO_KEYS = ("base", "vehicle")


def linearised_vehicle(data: dict, command: str):
    """The vehicle model that ``lpv loop`` and ``lpv margins`` linearise, from ``[scenario]``.

    The table is validated as a scenario (an unknown key or a bad value is refused as by
    ``simulate``); a key other than :data:`LINEAR_SCENARIO_KEYS` (a mismatch, a reference, initial
    conditions, guards) is refused by name, since a loop linearised at a frozen sweep cannot use it.

    Parameters
    ----------
    data : dict
        The ``--config`` file's tables (:func:`workbench.config.read_toml`).
    command : str
        The command, for the error message (``"lpv loop"``).

    Returns
    -------
    nonlinear.vehicle.VehicleModel
        The scenario's vehicle model; the default model when the file has no ``[scenario]``.

    Raises
    ------
    ConfigError
        On ``scenario.<key>`` for an unknown, invalid or unusable key.
    """
    from nonlinear.vehicle import VehicleModel
    from workbench.config import scenario_from_config

    table = data.get("scenario")
    if table is None:
        return VehicleModel()
    scenario = scenario_from_config(data)
    unusable = [key for key in table if key not in LINEAR_SCENARIO_KEYS]
    if unusable:
        raise ConfigError(
            f"scenario.{unusable[0]}",
            f"{command} cannot use it: it linearises the vehicle model "
            f"at a frozen sweep, so only {', '.join(LINEAR_SCENARIO_KEYS)} apply (runs of the "
            "scenario: simulate, study)",
        )
    return scenario.vehicle


def add_loop_parser(kinds) -> None:
    """Add ``loop`` to the ``lpv`` sub-commands.

    Parameters
    ----------
    kinds : argparse._SubParsersAction
        The sub-commands of ``lpv``.
    """
    p = kinds.add_parser(
        "loop",
        help="L, S_command and T_command of a scheduled linear controller at a frozen sweep",
        description=(
            "the loop broken at the moment command (before the actuators), the command-input\n"
            "sensitivity S_command and T_command, margins and crossover of a scheduled linear\n"
            "controller at a frozen sweep (actuators in the loop). Not the moment-input S of\n"
            "'study bandwidth'. Exit status 1 when the closed loop is unstable at that sweep."
        ),
        epilog=examples(
            (
                "python -m workbench lpv loop --controller lqr --sweep-deg 15 --json",
                "the matrices of L, S_command and T_command and the margins at 15 deg, as JSON",
            ),
            (
                (
                    "python -m workbench lpv loop --controller lti_systems --config my.toml "
                    "--sweep-deg 12.5"
                ),
                "your own systems from [[controllers.lti_systems.systems]] tables",
            ),
        ),
    )
    from hmv.registry import linear_controllers
    from workbench.cli.help_format import names

    p.add_argument(
        "--controller",
        default="lpv_ref9",
        metavar="NAME",
        help=f"controller linear at a frozen sweep, one of {names(linear_controllers())}",
    )
    p.add_argument(
        "--sweep-deg", type=float, required=True, dest="sweep_deg", help="frozen sweep [deg]"
    )
    p.add_argument(
        "--config",
        type=Path,
        metavar="FILE",
        help="TOML file with [controllers.<name>] parameters and a [scenario] vehicle table",
    )
    p.add_argument(
        "--json", action="store_true", help="print the matrices and margins as JSON on stdout"
    )
    p.set_defaults(run=run)


def run(args) -> int:
    """Print the loops of ``--controller`` at ``--sweep-deg``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0 on success, 1 when the closed loop is unstable at that sweep.
    """
    from hmv.registry import linear_controller_class, make_controller
    from lpv.analysis.loops import loops
    from nonlinear.reference import check_sweep_deg
    from workbench.config import controller_params, read_toml

    linear_controller_class(args.controller, "--controller")
    sweep_deg = check_sweep_deg(args.sweep_deg, "--sweep-deg")
    data = read_toml(args.config) if args.config else {}
    vehicle = linearised_vehicle(data, "lpv loop")
    controller = make_controller(
        args.controller, vehicle, **controller_params(data, args.controller)
    )
    result = loops(controller, sweep_deg)
    if args.json:
        json.dump(result.as_dict(), sys.stdout)
        sys.stdout.write("\n")
    else:
        _print(result)
    return 0 if result.stable else 1


def _fmt(value, digits: int = 4) -> str:
    """``value`` by the one formatter, None shown as "unbounded"."""
    return fmt(value, digits, absent="unbounded")


def _print(result) -> None:
    print(
        f"lpv loop: {result.controller} at {result.sweep_deg:g} deg, loop broken at the plant "
        f"input ({result.L.nstates} states, actuators in the loop): "
        f"{'stable' if result.stable else 'UNSTABLE'}"
    )
    for m in result.margins:
        print(
            f"  {m.channel:5s} w_c {_fmt(m.crossover_rad_s)} rad/s, GM up "
            f"{_fmt(m.gain_margin_db)} dB, down {_fmt(m.gain_reduction_margin_db)} dB "
            "(python-control's stability_margins: "
            f"{_fmt(m.python_control_gain_margin_db)} dB), PM {_fmt(m.phase_margin_deg)} deg, "
            f"delay margin {_fmt(m.delay_margin_s)} s"
        )
    disk = result.disk_margin_note or (
        f"{_fmt(result.disk_margin)} (gain +-{_fmt(result.disk_gain_margin_db)} dB, "
        f"phase {_fmt(result.disk_phase_margin_deg)} deg)"
    )
    print(f"  disk margin {disk}; --json prints the A, B, C, D of L, S_command and T_command")
