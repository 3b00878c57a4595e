"""``python -m workbench study implementation``: PT-ADP's implementation variants, flown.

Each variant of :data:`analysis.implementation_study.VARIANTS` over its knob (five values, three
with ``--reduced``), every member measured and judged against the five goals, the baselines
(:func:`analysis.implementation_study.baseline_methods`) measured the same way
(:func:`analysis.implementation_study.implementation_study`); the summary, or the JSON with
``--json``, goes to stdout, and ``--out DIR`` receives ``implementation.json`` and the figure
``implementation.png`` (a folder of the workbench's own, :mod:`safeio.output_folder`).
"""

from __future__ import annotations

import io
import json
from pathlib import Path

from safeio.errors import ConfigError
from workbench.cli.help_format import examples
from workbench.cli.run_options import add_workers_option
from workbench.report.threshold_marks import footnote, marked

#: the files ``--out`` receives
FILES = ("implementation.json", "implementation.png")


def add_parser(kinds) -> None:
    """Add ``study implementation`` to the sub-commands of ``study``.

    Parameters
    ----------
    kinds : argparse._SubParsersAction
        The sub-commands of ``study``.
    """
    text = "PT-ADP's implementation variants on the realistic flight computer, against five goals"
    p = kinds.add_parser(
        "implementation",
        help=text,
        description=(
            "each implementation variant of PT-ADP (sampled boundary layer, implicit\n"
            "switching, super-twisting, delay compensation, moment low-pass) over its knob on\n"
            "the realistic flight computer: t_s, steady accuracy, limit cycles, chatter-band\n"
            "energy, moment peak and energy, peak |S_i|, the all-channel and per-channel delay\n"
            "margins and the gain margins, beside the baselines (every family of the fair\n"
            "comparison: ESO-FT, ref [9], LQR, PD-LF, lpv_of and any registered one);\n"
            "the Pareto front, the best member and the goal that binds"
        ),
        epilog=examples(
            (
                "python -m workbench study implementation --out studies/implementation",
                "5 variants x 5 knob values, the JSON and the figure in the folder",
            ),
            (
                "python -m workbench study implementation --reduced --json",
                "3 knob values per variant, the JSON on stdout",
            ),
        ),
    )
    p.add_argument("--reduced", action="store_true", help="3 knob values per variant instead of 5")
    add_workers_option(p)
    p.add_argument("--out", type=Path, metavar="DIR", help=f"folder for {' and '.join(FILES)}")
    p.add_argument(
        "--force", action="store_true", help="write beside foreign files in --out (kept)"
    )
    p.add_argument("--json", action="store_true", help="print the study as JSON on stdout")
    p.set_defaults(run=run)


def run(args) -> int:
    """Run ``study implementation``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0.

    Raises
    ------
    ConfigError
        On ``--workers`` below 1, or on ``--out`` when the folder holds files the workbench did
        not write (checked before any run).
    """
    from analysis.implementation_figure import front_figure
    from analysis.implementation_study import implementation_study
    from safeio.output_folder import OutputFolder

    if args.workers is not None and args.workers < 1:
        raise ConfigError("--workers", "must be an integer >= 1", args.workers)
    folder = None
    if args.out is not None:
        folder = OutputFolder(args.out, "--out", force=args.force)
        folder.check_writable(FILES)
    study = implementation_study(reduced=args.reduced, workers=args.workers)
    text = json.dumps(study, indent=1, allow_nan=False)
    if folder is not None:
        import matplotlib.pyplot as plt

        figure = front_figure(study)
        png = io.BytesIO()
        figure.savefig(png, format="png", dpi=110)
        plt.close(figure)
        folder.write_bytes(FILES[0], text.encode())
        folder.write_bytes(FILES[1], png.getvalue())
    if args.json:
        print(text)
    else:
        print_summary(study)
    return 0


def _ms(value, near=None) -> str:
    """A margin [s] in ms, marked when it was decided near the criterion's threshold."""
    return "none" if value is None else marked(f"{1e3 * value:.2f} ms", near)


def _per_channel_ms(entry: dict) -> str:
    """The per-channel delay margins, roll / pitch / yaw ("none": not converged without delay,
    "beyond": converged over the whole range)."""
    cells = []
    for c in entry["channels"].values():
        value, note = c["delay_margin_s"], c["notes"]["delay"] or ""
        cells.append(
            marked(f"{1e3 * value:.2f}", c.get("near_threshold", {}).get("delay"))
            if value is not None
            else "beyond"
            if note.startswith("converges")
            else "none"
        )
    return " / ".join(cells) + " ms"


def print_summary(study: dict) -> None:
    """One line per member and per baseline, then the best member and the binding goals.

    Parameters
    ----------
    study : dict
        :func:`analysis.implementation_study.implementation_study`'s result.
    """
    from analysis.implementation_study import member_label

    print(
        f"study implementation: {len(study['members'])} members in {study['time_s']:.1f} s; goals: "
        + "; ".join(g["text"] for g in study["goals"])
    )
    baselines = study.get("baselines", [])
    lines = []
    for i, m in enumerate(study["members"] + baselines):
        run = m["run"]
        met = sum(m["goals"].values())
        if run["status"] != "ok":
            print(f"  {member_label(m)}: diverged ({run['message']})")
            continue
        moduli = [s["modulus_margin"] for s in m["sensitivity"].values() if s]
        cycles = [ch for ch, c in run["limit_cycles"].items() if c]
        t_s = run["settling_time_s"]
        windows = sum(s["limit_cycle_windows"] for s in m["sensitivity"].values() if s)
        cycling = f" ({windows} windows in a limit cycle)" if windows else ""
        parts = [
            f"t_s {'not settled' if t_s is None else f'{t_s:.2f} s'}",
            f"steady {run['steady_accuracy_deg']:.4f} deg",
            f"delay margin {_ms(m['delay_margin_total_s'], m.get('delay_near_threshold'))}"
            + (f" ({m['delay_note']})" if m["delay_note"] else ""),
            f"per channel {_per_channel_ms(m)}",
            f"modulus margin {min(moduli):.2f}{cycling}"
            if moduli
            else "modulus margin not measured",
            f"limit cycle in {', '.join(cycles)}" if cycles else "no limit cycle",
            f"{met}/5 goals{' (front)' if i in study['front'] else ''}",
        ]
        label = member_label(m) + (" (baseline)" if m.get("baseline") else "")
        lines.append(f"  {label}: " + "; ".join(parts))
        print(lines[-1])
    note = footnote([lines])
    if note:
        print(" " + note)
    best = study["members"][study["best"]]
    print(
        f"best: {member_label(best)}; "
        f"binding: {', '.join(study['binding']) or 'none (all goals met)'}"
    )
