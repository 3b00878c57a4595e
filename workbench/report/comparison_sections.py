"""The report's sections on fair comparison: Pareto fronts and matched members, the realistic flight
computer, simulated margins, and the sweep-rate study. They render; the numbers come from
:mod:`analysis.comparison`, :mod:`analysis.flight_computer_runs`, :mod:`analysis.simulated_margins`,
:mod:`analysis.paper_studies` and :mod:`lpv.analysis.sweep_rate_study`.
"""

from __future__ import annotations

import math

from analysis import figures
from analysis.comparison import ratios
from analysis.comparison_figures import distance_figure, pareto_figure, sweep_rate_figure
from analysis.member_search import REFINED_CENTRES
from analysis.metrics import NOT_SETTLED, settled_or_not
from analysis.tuning import DISTANCE_TIE, SATURATION_MAX, why_not_admissible
from nonlinear.layout import CHANNELS
from workbench.report.document import Section, fmt
from workbench.report.threshold_marks import footnote, marked

_ROW_HEADERS = [
    "method",
    "member",
    "knob value",
    "status",
    "worst t_s(0.1) [s]",
    "steady accuracy [deg]",
    "peak |M| [N m]",
    "energy (sum) [N^2 m^2 s]",
    "saturated fraction",
]


def _row(method, member, row) -> list:
    if row["status"] != "ok":
        return [method, member, row["value"], f"{row['status']}: {row['message'][:80]}"] + [
            None
        ] * 5
    return [
        method,
        member,
        None if math.isnan(row["value"]) else row["value"],
        "ok",
        settled_or_not(row["t_s_0.1_s"]),
        row["steady_accuracy_deg"],
        row["peak_moment_Nm"],
        row["energy_N2m2s"],
        row["saturation_fraction"],
    ]


def printed_baseline_note(
    metrics: dict, comparison: dict | None, percentiles=None, method: str = "lpv_ref9"
) -> str | None:
    """Why a baseline at its printed parameters does not settle, for its first figure.

    Parameters
    ----------
    metrics : dict
        ``{label: method_metrics}`` of the paper runs, with ``<method>_matched`` when the Pareto
        study matched it.
    comparison : dict or None
        :func:`analysis.comparison.comparison_study`'s result (its ``families`` and ``matched``),
        or None when it did not run.
    percentiles : list of dict, optional
        :func:`analysis.montecarlo_tables.montecarlo_percentiles`' rows: the Monte Carlo count
        of the runs that never settled is stated.
    method : str
        The baseline (default ref [9]'s ``lpv_ref9``).

    Returns
    -------
    str or None
        A paragraph: the channels that never settle to 0.1 deg and their steady accuracy [deg],
        the Monte Carlo runs that never settled, the cause (its attitude-error weight at the
        printed parameters) and the matched member, whose parameters differ only in that weight,
        with its settling time [s] and accuracy [deg]; None when the printed member settles in
        every channel or was not flown.
    """
    if method not in metrics:
        return None
    channels = metrics[method]["channels"]
    unsettled = [ch for ch in CHANNELS if channels[ch]["settling_time_s"]["0.1"] is None]
    if not unsettled:
        return None
    accuracy = ", ".join(f"{ch} {fmt(channels[ch]['steady_accuracy_deg'], 2)}" for ch in CHANNELS)
    text = (
        f"**Why `{method}` at its printed parameters does not settle.** Its error stays at "
        f"up to {fmt(max(channels[ch]['steady_accuracy_deg'] for ch in CHANNELS), 2)} deg to "
        f"the end of the run (largest |e| over the last 5 s: {accuracy} deg), and "
        f"{' and '.join(unsettled)} never settle{'s' if len(unsettled) == 1 else ''} "
        "to 0.1 deg"
    )
    mc = [
        r
        for r in percentiles or []
        if r["controller"] == method and r["metric"].startswith("settling_time")
    ]
    if mc:
        text += (
            f"; in the Monte Carlo study {mc[0]['not_finite']} of its {mc[0]['runs']} runs "
            "that did not diverge never settle"
        )
    text += ". This is not a broken design: "
    family = (comparison or {}).get("families", {}).get(method)
    matched = (comparison or {}).get("matched", {}).get(method)
    if family is None:
        return text + (
            "the printed parameters leave its weights to the design model's defaults "
            "(docs/baselines.rst); the fair-comparison study, which matches its weight, "
            "did not run in this report."
        )
    knob, unit = family["knob"], family["unit"]
    text += (
        "with the printed parameters the synthesis returns the least aggressive gain that "
        f"meets them, and that gain is set by the performance weight {knob}, which the "
        "paper does not print (the design model's default is used, docs/baselines.rst)."
    )
    label = f"{method}_matched"
    if matched is None or matched["status"] != "ok" or label not in metrics:
        return text + " The fair-comparison study found no matched member to compare it with."
    m = metrics[label]["channels"]
    times = [m[ch]["settling_time_s"]["0.1"] for ch in CHANNELS]
    worst = settled_or_not(None if None in times else max(times))
    accuracy = fmt(max(m[ch]["steady_accuracy_deg"] for ch in CHANNELS), 2)
    settles = (
        "does not settle to 0.1 deg in every channel either"
        if worst is NOT_SETTLED
        else f"settles to 0.1 deg in {fmt(worst)} s (worst channel)"
    )
    return text + (
        f" Its matched member, the same design with {knob} = {fmt(matched['value'])} "
        f"{unit} only (section *Fair comparison*, rows `{label}`), {settles}, with a "
        f"steady accuracy of {accuracy} deg: compare the baselines there."
    )


def pareto_section(study: dict, out_dir) -> Section:
    """The section on the tuning families, their Pareto fronts and the matched members (claim C3).

    Parameters
    ----------
    study : dict
        :func:`analysis.comparison.comparison_study`'s result: ``families``, ``reference``,
        ``printed``, ``matched`` (rows with ``rule`` and ``evaluations``) and ``sweeps``.
    out_dir : Path
        Report folder the figure ``comparison_pareto.png`` is saved into.

    Returns
    -------
    Section
        "Fair comparison: ...": the matching rule with its admissibility guard and search, a table
        of each family's knob, unit, range, grid points, search budget and stated limit, the Pareto
        figure, the figure of the distance D against each baseline's knob, a table of the reference
        and of each baseline at its printed parameters and at its matched member (worst t_s(0.1 deg)
        [s], steady accuracy [deg], peak moment [N m], summed energy [N^2 m^2 s], saturated
        fraction), PT-ADP's peak and energy over each baseline's [-], and every grid member (Pareto
        or dominated), each member with whether it is admissible and why not.

    Raises
    ------
    ConfigError
        When ``study`` has no family sweep (:func:`analysis.comparison_figures.pareto_figure`).
    """
    s = Section("Fair comparison: tuning families, Pareto fronts and matched members (claim C3)")
    s.text(_rule_text(study))
    families = [
        [
            m,
            f["knob"],
            f["unit"],
            f"{f['range'][0]:g} .. {f['range'][1]:g}",
            f["grid_points"],
            f["max_evaluations"],
            f["limits"] or "-",
        ]
        for m, f in study["families"].items()
    ]
    s.table(
        ["method", "knob", "unit", "range", "grid points", "search budget", "stated limit"],
        families,
    )
    fig = pareto_figure(study)
    figures.save_figure(fig, out_dir / "comparison_pareto.png")
    s.figure(
        "comparison_pareto.png",
        "Pareto study: worst t_s(0.1 deg) and steady accuracy against "
        "moment energy and peak for every family (filled: Pareto member; star: matched; X: "
        "printed; diamond: PT-ADP printed; open triangle at the top: not settled)",
    )
    figures.save_figure(distance_figure(study), out_dir / "comparison_distance.png")
    s.figure(
        "comparison_distance.png",
        "Distance D to the reference against each baseline's knob, "
        "every member simulated (circles: grid; dots: search; open: not admissible), the "
        "matched member as a star",
    )
    headers = _ROW_HEADERS + ["admissible"]
    rows = [_row("ptadp", "printed (reference)", study["reference"])]
    for method in study["matched"]:
        rows.append(_row(method, "printed", study["printed"][method]))
        m = study["matched"][method]
        rows.append(_row(method, f"matched: {m['rule']} ({_searched(m)})", m))
    s.table(
        headers,
        [r + [_admissible(row)] for r, row in zip(rows, _members(study))],
        "Each baseline twice: at its printed parameters and at its matched member.",
    )
    bar_rows = [
        _row(
            method,
            f"at equal {'t_s' if bar == 't_s' else 'accuracy'} alone: {row['rule']} "
            f"({_searched(row)})",
            row,
        )
        + [_admissible(row)]
        for method, bars in study.get("bars", {}).items()
        for bar, row in bars.items()
    ]
    if bar_rows:
        s.table(
            headers,
            bar_rows,
            "Claim C3's baselines at each bar alone: the least-energy "
            "admissible member no slower than the reference (equal t_s), and the one no less "
            "accurate (equal accuracy); C3's peak is judged at both.",
        )
    ratio_rows = []
    for method in study["matched"]:
        for member in ("matched", "printed"):
            r = ratios(study[member][method], study["reference"])
            ratio_rows.append([method, member, r["peak_moment_Nm"], r["energy_N2m2s"]])
    s.table(
        ["baseline", "member", "PT-ADP peak / baseline peak", "PT-ADP energy / baseline energy"],
        ratio_rows,
        "Worst-channel peak and summed energy; below 1: PT-ADP uses less.",
    )
    sweep_rows = [
        _row(method, "Pareto" if row.get("pareto") else "dominated", row) + [_admissible(row)]
        for method, family_rows in study["sweeps"].items()
        for row in family_rows
    ]
    s.table(
        headers,
        sweep_rows,
        "Every grid member (the Pareto data; also in metrics.json, "
        "studies.comparison.sweeps; the searched members are in studies.comparison.searched).",
    )
    return s


def _rule_text(study: dict) -> str:
    """The matching rule, its admissibility guard and its search, as the section states them."""
    grids = " or ".join(
        str(g) for g in sorted({f["grid_points"] for f in study["families"].values()})
    )
    return (
        "Each method is a family indexed by one aggressiveness knob (analysis.tuning), swept "
        f"over {grids} log-spaced values from a member too gentle to settle to 0.1 deg (or a "
        "stated limit of the knob) to one that saturates a surface more than 1 % of the time. "
        "**Matching rule** (applied by the code): the reference is PT-ADP at its printed "
        "parameters. A member is *admissible* when it saturates a surface at most "
        f"{100 * SATURATION_MAX:g} % of the time (the family's own aggressive end) and no "
        "surface is in a sustained limit cycle over the last half of the run "
        "(analysis.limit_cycle: above a 1 Hz high-pass, at least 5 cycles of one period, not "
        "decaying, amplitude at least 0.05 deg). An admissible member qualifies when its worst "
        "t_s(0.1 deg) and steady accuracy are no worse than the reference's; the matched "
        "member is the least-energy qualifying one. When none qualifies it is the admissible "
        "member closest by D = max(t_s / t_s,ref, accuracy / accuracy_ref), the least-energy "
        f"one within {100 * DISTANCE_TIE:g} % of the smallest D (when no admissible member "
        "settles, the most accurate admissible one). **Search:** the coarse grid, then a "
        f"pattern search in log knob around the grid's {REFINED_CENTRES} best local minima "
        "(no unimodal D assumed), every member simulated, never interpolated; a search ends "
        "when its next step would be below the knob tolerance or its budget is spent, and each "
        "chosen member states its search's last knob step (between it and the members simulated "
        "on either side, as a relative change); "
        f"{study['runs']} runs in all."
    )


def _searched(member: dict) -> str:
    """How many members a search simulated, and its last knob step (relative)."""
    text = f"{member['evaluations']} searched"
    resolution = member.get("resolution")
    if resolution is not None and math.isfinite(resolution):
        text += f", last knob step {100.0 * math.expm1(resolution):.2g} %"
    return text


def _members(study: dict) -> list[dict]:
    """The members table's rows in its order: the reference, then each baseline printed and
    matched."""
    out = [study["reference"]]
    for method in study["matched"]:
        out += [study["printed"][method], study["matched"][method]]
    return out


def _admissible(row: dict) -> str:
    reason = why_not_admissible(row)
    return "yes" if not reason else f"no: {reason}"


def realistic_section(study: dict) -> Section:
    """The section comparing every method with the ideal and with the realistic flight computer.

    Parameters
    ----------
    study : dict
        :func:`analysis.flight_computer_runs.realistic_comparison`'s result: ``settings`` (per
        setting the flight computer and ``surface_rate_limit_deg_s``), ``realistic_reasons`` and
        ``methods`` (per method and setting a run's ``status``, ``metrics``, ``rate_saturation``,
        or its ``message``).

    Returns
    -------
    Section
        "Ideal and realistic flight computer": why the realistic values were chosen, a table of both
        settings' parameters, and per method and setting the worst t_s(0.1 deg) [s], steady
        accuracy [deg], peak moment [N m], summed energy [N^2 m^2 s], the fraction of time at a
        position or rate limit and the rate-limited fraction (or the divergence).
    """
    s = Section("Ideal and realistic flight computer")
    ideal, real = study["settings"]["ideal"], study["settings"]["realistic"]
    fc = real["flight_computer"]
    s.text(
        "The paper scenario flown twice by every method: with the paper's idealised computer (the "
        "controller at every 1 ms step, continuous state integration, exact measurements, surfaces "
        "without a rate limit) and with a realistic one. **Why these values:** "
        + study["realistic_reasons"]["flight_computer"]
        + " **Surface rate limit:** "
        + study["realistic_reasons"]["surface_rate_limit"]
    )
    s.table(
        ["setting", "parameter", "value"],
        [["ideal", k, v] for k, v in ideal["flight_computer"].items()]
        + [["ideal", "surface_rate_limit_deg_s", ideal["surface_rate_limit_deg_s"] or "none"]]
        + [["realistic", k, v] for k, v in fc.items()]
        + [["realistic", "surface_rate_limit_deg_s", real["surface_rate_limit_deg_s"] or "none"]],
    )
    rows = []
    for method, settings in study["methods"].items():
        for name in ("ideal", "realistic"):
            run = settings[name]
            if run["status"] != "ok":
                rows.append([method, name, f"diverged: {run['message'][:80]}"] + [None] * 6)
                continue
            m = run["metrics"]["channels"]
            ts = [m[c]["settling_time_s"]["0.1"] for c in CHANNELS]
            rate = run.get("rate_saturation") or {}
            rows.append(
                [
                    method,
                    name,
                    "ok",
                    settled_or_not(None if None in ts else max(ts)),
                    max(m[c]["steady_accuracy_deg"] for c in CHANNELS),
                    max(m[c]["peak_moment_Nm"] for c in CHANNELS),
                    sum(m[c]["energy_N2m2s"] for c in CHANNELS),
                    run["metrics"]["saturation_fraction"],
                    rate.get("any"),
                ]
            )
    s.table(
        [
            "method",
            "setting",
            "status",
            "worst t_s(0.1) [s]",
            "steady accuracy [deg]",
            "peak |M| [N m]",
            "energy (sum) [N^2 m^2 s]",
            "limited fraction (position or rate)",
            "rate-limited fraction",
        ],
        rows,
        "Worst channel; energy summed; fractions of the run's time with a surface at a limit, any "
        "surface. Claim C5 in this setting is measured in section *Bandwidth across the sweep "
        "(claim C5)*.",
    )
    return s


def margins_section(table: dict) -> Section:
    """The section on the stability margins found by simulation, beside the linear ones.

    Parameters
    ----------
    table : dict
        :func:`analysis.margins_table.margins_table`'s result, one method at least: per method
        ``criterion``, ``spec`` (``sweep_deg``), ``channels`` (margins per channel) and, for the
        scheduled linear controllers, ``linear`` (:func:`analysis.simulated_margins.compare`).

    Returns
    -------
    Section
        "Stability margins by simulation": the convergence criterion, and per method and channel
        the delay margin [ms], upward and downward gain margins [dB], each beside the linear margin
        with the one-step hold (a margin decided near the criterion's threshold marked,
        :mod:`workbench.report.threshold_marks`), and whether all of them agree within tolerance.
    """
    s = Section("Stability margins by simulation")
    first = next(iter(table.values()))
    linear_methods = [name for name, report in table.items() if report.get("linear")]
    s.text(
        "Delay and gain margins of every method found by bisection on the nonlinear closed loop, "
        "one channel perturbed at the plant input at a time (analysis.simulated_margins). "
        "Convergence criterion: "
        + first["criterion"]
        + (
            f" For the controllers linear at a frozen sweep ({', '.join(linear_methods)}) the "
            "linear margins of the same loop with the simulator's one-step hold are beside them, "
            "with the allowed difference (half the bisection tolerance plus 1 % of the linear "
            "margin)."
            if linear_methods
            else ""
        )
    )
    rows = []
    for name, report in table.items():
        for channel, margins in report["channels"].items():
            linear = (report.get("linear") or {}).get(channel, {})
            near = (report.get("near_threshold") or {}).get(channel, {})
            row = [name, channel]
            for key, scale in (
                ("delay_margin_s", 1e3),
                ("gain_margin_db", 1.0),
                ("gain_reduction_margin_db", 1.0),
            ):
                value = margins.get(key)
                row.append(
                    marked("beyond range" if value is None else value * scale, near.get(key))
                )
                lin = linear.get(key)
                row.append(
                    "-"
                    if not lin
                    else ("-" if lin["with_hold"] is None else lin["with_hold"] * scale)
                )
            within = [v["within"] for v in linear.values()] if linear else []
            row.append(
                "-" if not within else ("yes" if all(w is not False for w in within) else "no")
            )
            rows.append(row)
    s.table(
        [
            "method",
            "channel",
            "delay margin [ms]",
            "linear [ms]",
            "GM up [dB]",
            "linear [dB]",
            "GM down [dB]",
            "linear [dB]",
            "within tolerance",
        ],
        rows,
        f"At {first['spec']['sweep_deg']:g} deg sweep; 'beyond range': the loop still converges at "
        "the end of the searched range." + footnote(rows),
    )
    return s


def sweep_rate_section(rows: list[dict], certified: list[dict], out_dir) -> Section:
    """The section on the sweep rate: measured runs and the linear controllers' certificates.

    Parameters
    ----------
    rows : list of dict
        :func:`analysis.paper_studies.sweep_rate_runs`'s result: per member (``label``) and sweep
        command (``duration_s`` [s]) the ``status`` and ``peak_error_deg``, ``peak_moment_Nm``,
        ``energy_N2m2s``, ``measured_peak_rate_deg_s``, or a ``message``.
    certified : list of dict
        :func:`lpv.analysis.sweep_rate_study.certified_sweep_study`'s rows, matched to ``rows`` by
        controller label and duration (``gamma``, ``gamma_constant_X``, ``frozen_lower_bound``,
        ``status`` and, for the switched design, the dwell check).
    out_dir : Path
        Report folder the figures ``sweep_rate_error.png`` and ``sweep_rate_moment.png`` are saved
        into.

    Returns
    -------
    Section
        "Sweep rate: ...": the manoeuvres, a summary of every member's peak |e1| [deg] per sweep
        command (every matched member included), the figures of peak error and peak moment against
        the sweep rate, and a table per member and sweep command of peak |e1| [deg], peak moment
        [N m], energy [N^2 m^2 s], peak sweep rate [deg/s], the certified and constant-X gamma, the
        frozen lower bound and the dwell time against the shortest switch interval [s].

    Raises
    ------
    ConfigError
        When no row is a completed run (:func:`analysis.comparison_figures.sweep_rate_figure`).
    """
    s = Section("Sweep rate: switching, smooth LPV, LQR and PT-ADP")
    s.text(
        "The 10 -> 20 deg sweep commanded over 10 s (the paper's), 2 s, 1 s and 1 ms (a step: the "
        "fastest the sweep mechanism itself follows), from t = 2 s, after every method's initial "
        "transient, on the paper scenario otherwise. Measured: worst-channel max |e1|, peak moment "
        "and summed moment energy from the sweep's start to the end of the run. Certified "
        "(lpv.analysis.sweep_rate_study): the mechanism's peak sweep rate nu, the rate-bounded "
        "induced-L2 bound gamma of each scheduled linear controller at that nu (with the "
        "constant-X bound and the frozen-point lower bound), and for the switched design the dwell "
        "time against the shortest time between switches. PT-ADP is nonlinear: no certificate, "
        "only simulated. pdlf is the rate-bounded smooth design (registry name)."
    )
    durations = list(dict.fromkeys(r["duration_s"] for r in rows))
    by_member = {}
    for r in rows:
        by_member.setdefault(r["label"], {})[r["duration_s"]] = r
    summary = [
        [label]
        + [
            (runs[d]["peak_error_deg"] if runs[d]["status"] == "ok" else runs[d]["status"])
            if d in runs
            else "-"
            for d in durations
        ]
        for label, runs in by_member.items()
    ]
    s.table(
        ["member"] + [f"peak |e1| [deg], {fmt(d)} s sweep" for d in durations],
        summary,
        "Summary: every member flown, the printed ones and every baseline's matched member "
        "(analysis.tuning).",
    )
    for key, name, caption in (
        ("peak_error_deg", "sweep_rate_error.png", "Peak tracking error against sweep rate"),
        ("peak_moment_Nm", "sweep_rate_moment.png", "Peak moment against sweep rate"),
    ):
        figures.save_figure(sweep_rate_figure(rows, key), out_dir / name)
        s.figure(name, caption)
    bounds = {(c["controller"], c["duration_s"]): c for c in certified}
    table = []
    for r in rows:
        c = bounds.get((r["label"], r["duration_s"]), {})
        measured = (
            [
                r["peak_error_deg"],
                r["peak_moment_Nm"],
                r["energy_N2m2s"],
                r["measured_peak_rate_deg_s"],
            ]
            if r["status"] == "ok"
            else [f"{r['status']}: {r['message'][:60]}", None, None, None]
        )
        dwell = (
            "-"
            if "dwell_met" not in c
            else (
                f"{fmt(c['dwell_time_s'])} s vs {fmt(c['min_switch_interval_s'])} s"
                f" ({'met' if c['dwell_met'] else 'not met'})"
            )
        )
        table.append(
            [
                r["label"],
                r["duration_s"],
                *measured,
                "-"
                if not c
                else (c["gamma"] if c["gamma"] is not None else f"none ({c['status']})"),
                "-"
                if not c
                else ("none" if c["gamma_constant_X"] is None else c["gamma_constant_X"]),
                "-" if not c else c["frozen_lower_bound"],
                dwell,
            ]
        )
    s.table(
        [
            "controller",
            "sweep command [s]",
            "peak |e1| [deg]",
            "peak |M| [N m]",
            "energy [N^2 m^2 s]",
            "peak sweep rate [deg/s]",
            "certified gamma",
            "constant-X gamma",
            "frozen lower bound",
            "dwell time vs shortest switch interval",
        ],
        table,
        "'-': no certificate for this controller (nonlinear); 'none': no certificate found at that "
        "rate.",
    )
    return s
