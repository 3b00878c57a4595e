"""The report's section "Making PT-ADP flyable": the implementation variants' study, rendered.

The numbers, the goals, the best member and the binding goals come from
:func:`analysis.implementation_study.implementation_study` (the reduced study, three knob values
per variant); this module only renders them.
"""

from __future__ import annotations

from analysis.implementation_figure import front_figure
from analysis.implementation_study import GOALS, member_label
from workbench.report.document import Section, fmt
from workbench.report.threshold_marks import footnote, margin_cell

#: the figure's file in the report folder
FIGURE = "implementation_front.png"


def _ms(value) -> str:
    return "none" if value is None else fmt(1e3 * value)


def _per_channel(entry: dict, key: str, kind: str, scale: float = 1.0) -> str:
    """One margin of the three channels, roll / pitch / yaw."""
    return " / ".join(
        margin_cell(c.get(key), c["notes"].get(kind), scale, c.get("near_threshold", {}).get(kind))
        for c in entry["channels"].values()
    )


def _all_channel_ms(entry: dict) -> str:
    return margin_cell(
        entry["delay_margin_total_s"], entry["delay_note"], 1e3, entry.get("delay_near_threshold")
    )


def _single(members: list, goal: str) -> bool:
    """Whether some member meets every goal but ``goal``."""
    return any(all(v for k, v in m["goals"].items() if k != goal) for m in members)


def _row(index: int, member: dict, front: list) -> list:
    run = member["run"]
    if run["status"] != "ok":
        return [member_label(member), "diverged"] + ["-"] * 9
    moduli = [s["modulus_margin"] for s in member["sensitivity"].values() if s]
    windows = sum(s["limit_cycle_windows"] for s in member["sensitivity"].values() if s)
    cycles = [f"{ch} {c['frequency_hz']:.1f} Hz" for ch, c in run["limit_cycles"].items() if c]
    t_s = run["settling_time_s"]
    modulus = (
        "-"
        if not moduli
        else fmt(min(moduli)) + (f" ({windows} in limit cycle)" if windows else "")
    )
    return [
        member_label(member),
        "not settled" if t_s is None else t_s,
        run["steady_accuracy_deg"],
        modulus,
        _all_channel_ms(member),
        _per_channel(member, "delay_margin_s", "delay", 1e3),
        ", ".join(cycles) or "none",
        run["chatter_energy_N2m2s"],
        run["moment_peak_Nm"],
        run["moment_energy_N2m2s"],
        f"{sum(member['goals'].values())}/5" + (" front" if index in front else ""),
    ]


def implementation_section(study: dict, out_dir) -> Section:
    """The section on PT-ADP's implementation variants on the realistic flight computer.

    Parameters
    ----------
    study : dict
        :func:`analysis.implementation_study.implementation_study`'s result.
    out_dir : Path
        Report folder the figure :data:`FIGURE` is saved into.

    Returns
    -------
    Section
        "Making PT-ADP flyable": the method, the goals, the best member by the study's rule and
        its cost, the binding goals, the figure of the front, a table per member and baseline of
        t_s [s], steady error [deg], modulus margin, the all-channel and the per-channel delay
        margins [ms], limit cycles, chatter-band energy [N^2 m^2 s], moment peak [N m] and energy
        [N^2 m^2 s] and the goals met, and a table of every member's and baseline's margins per
        channel (modulus margin, disk margin where linear, delay margins [ms], gain margins
        [dB]).
    """
    import matplotlib.pyplot as plt

    s = Section("Making PT-ADP flyable")
    computer = study["computer"]
    s.text(
        "Each implementation variant of PT-ADP (docs: implementation) keeps the paper's "
        "surface, reaching term and ADP and changes only what it names: a boundary layer "
        "whose width follows from the sample time and the delay, implicit (backward-Euler) "
        "switching, super-twisting on the same surface, a delay-compensated law and a low-pass "
        "on the moment command. Each is flown over three values of its knob on the realistic "
        f"flight computer ({1e3 * computer['sample_time_s']:g} ms sampling, "
        f"{1e3 * computer['delay_s']:g} ms delay, sensor noise, 400 deg/s rate limit), beside "
        "the printed law, and the baselines, every family of section *Fair comparison* ("
        + ", ".join(b["controller"] for b in study.get("baselines", []))
        + "), are measured the same way (the rows after the members). The modulus margin is "
        "1 / max |S_i| from the bandwidth measurement with that computer in the loop; the "
        "all-channel delay margin is "
        "the largest computer delay at which the loop converges at the margins' operating "
        "point, bisected to 0.5 ms without noise, and the per-channel one that of one "
        "channel's moment command alone (defined with the margins table below)."
        + (
            " The realistic paper runs of "
            + ", ".join(study["reused_runs"])
            + " are those of section *Ideal and realistic flight computer*, not flown again."
            if study.get("reused_runs")
            else ""
        )
    )
    s.text(
        "The goals: "
        + "; ".join(f"({i + 1}) {g['text']}" for i, g in enumerate(study["goals"]))
        + f" (T_c = {study['T_c_s']:g} s; steady bound {study['accuracy_bound_deg']:.4f} deg, "
        "twice the printed law's on the ideal computer). The best member is chosen by the rule: "
        "the most goals met, then the least steady error, then the largest delay margin."
    )
    members = study["members"]
    best = members[study["best"]]
    failed = [text for key, text in GOALS if not best["goals"][key]]
    met = [text for key, text in GOALS if best["goals"][key]]
    verdict = f"**Best: {member_label(best)}**, meeting {len(met)} of the 5 goals" + (
        f" ({'; '.join(met)})" if met else ""
    )
    run = best["run"]
    if run["status"] == "ok":
        t_s = run["settling_time_s"]
        margin = best["delay_margin_total_s"]
        verdict += (
            f". It settles in {'no time' if t_s is None else fmt(t_s) + ' s'} with a steady "
            f"error of {fmt(run['steady_accuracy_deg'])} deg, and "
            + (
                "its loop does not converge on the computer even without delay"
                if margin is None
                else f"its delay margin is {_ms(margin)} ms"
            )
        )
    texts = dict(GOALS)
    if not study["binding"]:
        verdict += ". It meets every goal."
    elif _single(members, study["binding"][0]):
        verdict += (
            ". No member meets all five goals. Binding (a member would meet the other four without "
            "it): " + "; ".join(texts[k] for k in study["binding"]) + "."
        )
    else:
        verdict += (
            ". No member meets all five goals, and no single goal binds: without any one of them "
            "no member meets the other four. The goals the best member fails bind together: "
            + "; ".join(failed)
            + "."
        )
    s.text(verdict)
    figure = front_figure(study)
    figure.savefig(out_dir / FIGURE, dpi=110)
    plt.close(figure)
    s.figure(
        FIGURE,
        "Steady error and t_s against the delay margin; every member simulated, the Pareto front "
        "(steady error, t_s, delay margin) ringed, the goals dashed.",
    )
    rows = [_row(i, m, study["front"]) for i, m in enumerate(members)] + [
        _row(-1, b, []) for b in study.get("baselines", [])
    ]
    s.table(
        [
            "member",
            "t_s [s]",
            "steady [deg]",
            "modulus margin",
            "delay margin, all channels [ms]",
            "delay margin per channel, roll / pitch / yaw [ms]",
            "limit cycle",
            "chatter band [N^2 m^2 s]",
            "moment peak [N m]",
            "moment energy [N^2 m^2 s]",
            "goals",
        ],
        rows,
        "Realistic flight computer, paper scenario; the baselines (last rows) are judged against "
        "the same goals; chatter band: the produced moment's energy "
        f"above {study['cut_rad_s']:g} rad/s over the last 5 s, summed over the channels; 'none' "
        "delay margin: the loop does not converge even without delay; 'beyond range': it "
        f"converges up to the searched {_ms(study['margins']['delay_max_s'])} ms." + footnote(rows),
    )
    _margins_table(s, study)
    return s


def _modulus_cells(entry: dict) -> str:
    cells = []
    for c in entry["sensitivity"].values():
        if not c or c["modulus_margin"] is None:
            cells.append("-")
        else:
            cycling = c["limit_cycle_windows"]
            cells.append(fmt(c["modulus_margin"], 3) + (f" ({cycling} lc)" if cycling else ""))
    return " / ".join(cells)


def _margins_table(s: Section, study: dict) -> None:
    """Every member's and baseline's margins per channel with the realistic computer."""
    spec = study["margins"]
    rows = []
    for entry in study["members"] + study.get("baselines", []):
        disk = entry.get("disk_margin")
        rows.append(
            [
                member_label(entry),
                _modulus_cells(entry),
                "-"
                if not disk
                else (
                    "not computed" if disk["disk_margin"] is None else fmt(disk["disk_margin"], 3)
                ),
                _all_channel_ms(entry),
                _per_channel(entry, "delay_margin_s", "delay", 1e3),
                _per_channel(entry, "gain_margin_db", "gain_up"),
                _per_channel(entry, "gain_reduction_margin_db", "gain_down"),
            ]
        )
    s.text(
        "Margins with the realistic flight computer in the loop (sampling, rate limit, no noise), "
        f"at the margins' operating point (sweep {spec['sweep_deg']:g} deg), for every member and "
        "the baselines. The all-channel delay margin is the largest delay of the computer itself "
        "(every channel; the run excited in pitch, converged in every channel). The per-channel "
        "delay margin is the largest delay of that channel's moment command alone, the computer's "
        "own delay taken out so that the other channels are undelayed (the loop broken at that "
        "channel's plant input; excited and judged in that channel). For a linear loop the "
        "all-channel margin is about the least per-channel one; for the nonlinear controllers the "
        "two need not be ordered, the computer's delay acting on the measurement of every channel "
        "and the per-channel one on one command path. The gain margins scale that channel's "
        "command path about its operating command with the computer's "
        f"{1e3 * study['computer']['delay_s']:g} ms delay in. Delays bisected to "
        f"{1e3 * spec['delay_tolerance_s']:g} ms, gains to {spec['gain_tolerance_db']:g} dB within "
        f"+-{spec['gain_max_db']:g} dB."
    )
    s.table(
        [
            "controller",
            "modulus margin, roll / pitch / yaw",
            "disk margin",
            "delay margin, all channels [ms]",
            "delay margin per channel [ms]",
            "GM up per channel [dB]",
            "GM down per channel [dB]",
        ],
        rows,
        "'k lc': k of the bandwidth windows in a limit cycle (the loop is not small-signal there); "
        "disk margin: the balanced disk margin alpha of the continuous linear loop broken at the "
        "three plant inputs ('-': no linear loop); 'none': the unperturbed loop does not "
        "converge; 'beyond range': converges over the whole searched range." + footnote(rows),
    )
