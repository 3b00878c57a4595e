"""The report's sections on the closed loop's robustness: the bandwidth measured across the sweep
(claim C5) with the linear margins, and the Monte Carlo study. They render; the numbers come from
:mod:`analysis.paper_studies` and :mod:`analysis.study`.
"""

from __future__ import annotations

import math

from analysis import figures
from analysis.bandwidth import LINEAR_START_FACTOR
from analysis.metrics import settled_or_not
from nonlinear.layout import CHANNELS
from workbench.report.document import Section, fmt
from workbench.report.threshold_marks import footnote, margin_cell, marked


def _bandwidth_cell(value, note, limit_cycles=None) -> str:
    if value is not None:
        return fmt(value)
    cycles = [c["frequency_hz"] for c in (limit_cycles or []) if c is not None]
    if cycles:  # not measurable because the loop oscillates by itself: no bound is printed
        return f"limit cycle at {sorted(cycles)[len(cycles) // 2]:.1f} Hz"
    if note.startswith("above -3 dB up to"):
        return "> " + note.split("(")[1].split(" rad/s")[0]
    if note.startswith("above -3 dB from"):
        return "< " + note.split("(")[1].split(" rad/s")[0]
    return "not measurable"


def bandwidth_section(study: dict, sweeps, out_dir, realistic: dict | None = None) -> Section:
    """The section on the measured bandwidth across the sweep (claim C5) and the linear margins.

    Parameters
    ----------
    study : dict
        :func:`analysis.paper_studies.bandwidth_study`'s result, one method at least: per method
        ``sweeps_deg``, ``points`` (a measurement per sweep), ``linear`` and ``margins``.
    sweeps : sequence of float
        The sweeps of the study [deg]; PT-ADP's sensitivity figure is drawn at the middle one.
    out_dir : Path
        Report folder the figures are saved into (``study_bandwidth.png``, and
        ``study_sensitivity_ptadp.png`` and ``study_sensitivity_lqr.png`` when those measurements
        completed).
    realistic : dict, optional
        The same study of PT-ADP with the realistic flight computer, listed beside it.

    Returns
    -------
    Section
        "Bandwidth across the sweep (claim C5)": the measurement, the figures, a table per method,
        sweep [deg], amplitude [N m] and channel of omega_B and omega_BT [rad/s] measured and linear
        with the windows in which a limit was active, and a table of the linear controllers' margins
        (gain [dB], phase [deg], delay [s], crossover [rad/s], disk margin) with their notes.

    Raises
    ------
    ConfigError
        When no method has a measured pitch omega_B, or a measurement drawn has no measurable pitch
        point (:mod:`analysis.comparison_figures`, :mod:`analysis.study.figures`).
    """
    from analysis.study.figures import sensitivity_figure

    s = Section("Bandwidth across the sweep (claim C5)")
    first = next(iter(study.values()))["points"][0]
    spec = first["spec"]
    s.text(
        "Measured on the nonlinear model (nominal plant, frozen sweep) for every method: a moment "
        "d injected at the plant input, M the moment the surfaces produce; the moment-input "
        "sensitivity S = (d + M)/d (loop broken at the rigid body's moment input, after the "
        "actuators; not the command-input S_command of `lpv loop`), whose first upward crossing "
        "of -3 dB is omega_B, and complementary sensitivity T = -M/d, whose last downward "
        "crossing of -3 dB is omega_BT. Stepped sines, the three axes at once on interleaved "
        f"frequencies, {spec['points']} per channel from {spec['frequency_min_rad_s']:g} rad/s "
        "(the scheduled linear controllers' grids reach down, by steps of the same spacing, to "
        f"{LINEAR_START_FACTOR:g} of their linear omega_B where that is lower, so their crossing "
        f"is bracketed: analysis.bandwidth.grid_from_linear); {spec['settle_s']:g} s discarded, "
        f"then at least {spec['periods']} whole periods and {spec['min_window_s']:g} s fitted. A "
        "point whose signal-to-noise ratio (against the residual in the neighbouring frequency "
        f"bins) is below {spec['snr_min']:g} is not measurable: it is not drawn and a crossing is "
        "not interpolated across it. The actuator bandwidth is "
        f"{first['actuator_bandwidth_rad_s']:.4g} rad/s. For the scheduled linear controllers the "
        "linear S and T of the same linearised loop (python-control) are the reference. PT-ADP, "
        "whose claim C5 rests on it, is measured at every sweep and amplitude; the other methods "
        "at the middle sweep and the first amplitude."
        + (
            ""
            if not realistic
            else " PT-ADP is measured a second time with the realistic flight computer and "
            "rate-limited surfaces of section *Ideal and realistic flight computer* (rows "
            "'realistic computer'); the last column counts the fitted windows in which a surface "
            "hit its position or rate limit, where the loop is not small-signal."
        )
    )
    from analysis.comparison_figures import bandwidth_summary_figure

    files = [
        (
            figures.save_figure(
                bandwidth_summary_figure(study), out_dir / "study_bandwidth.png"
            ).name,
            "Measured pitch omega_B against the sweep, every method (PT-ADP at every sweep)",
        )
    ]
    if "ptadp" in study and study["ptadp"]["points"][len(sweeps) // 2]["status"] == "ok":
        fig = sensitivity_figure(study["ptadp"]["points"][len(sweeps) // 2], "pitch")
        files.append(
            (
                figures.save_figure(fig, out_dir / "study_sensitivity_ptadp.png").name,
                "PT-ADP pitch |S| and |T| at each injected amplitude (95 % intervals)",
            )
        )
    if "lqr" in study and study["lqr"]["points"][0]["status"] == "ok":
        fig = sensitivity_figure(
            study["lqr"]["points"][0], "pitch", reference=study["lqr"]["linear"][0]
        )
        files.append(
            (
                figures.save_figure(fig, out_dir / "study_sensitivity_lqr.png").name,
                "LQR pitch |S| and |T|: measured against linear",
            )
        )
    for name, caption in files:
        s.figure(name, caption)
    rows = []
    labelled = [(m, e) for m, e in study.items()] + [
        (f"{m} (realistic computer)", e) for m, e in (realistic or {}).items()
    ]
    for method, entry in labelled:
        for sweep, p, lin in zip(
            entry["sweeps_deg"], entry["points"], entry["linear"] or [None] * len(sweeps)
        ):
            if p["status"] != "ok":
                rows.append([method, sweep, "-", f"diverged: {p['message']}"] + [None] * 5)
                continue
            for block in p["amplitudes"]:
                for ch in CHANNELS:
                    c = block["channels"][ch]
                    rows.append(
                        [
                            method,
                            sweep,
                            block["amplitude_Nm"],
                            ch,
                            _bandwidth_cell(
                                c["omega_B_rad_s"], c["omega_B_note"], c.get("limit_cycles")
                            ),
                            _bandwidth_cell(
                                c["omega_BT_rad_s"], c["omega_BT_note"], c.get("limit_cycles")
                            ),
                            "-" if lin is None else lin[ch]["omega_B_rad_s"],
                            "-" if lin is None else lin[ch]["omega_BT_rad_s"],
                            f"{sum(c['saturated'])}/{len(c['saturated'])}",
                        ]
                    )
    s.table(
        [
            "method",
            "sweep [deg]",
            "amplitude [N m]",
            "channel",
            "omega_B [rad/s]",
            "omega_BT [rad/s]",
            "linear omega_B [rad/s]",
            "linear omega_BT [rad/s]",
            "limit active [windows]",
        ],
        rows,
        "'limit cycle at F Hz': not measurable, and the fits' residuals hold a sustained "
        "oscillation at F (the median over the windows in which one was detected, "
        "analysis.limit_cycle); '> x': still above -3 dB at the highest measurable frequency x; '< "
        "x': already above at the lowest; 'not measurable': the crossing lies across points below "
        "the signal-to-noise threshold; linear: python-control on the linearised loop (scheduled "
        "linear controllers only, '-' for the others).",
    )
    margin_rows = []
    for method, entry in study.items():
        if entry["margins"] is None:
            continue
        for p in entry["margins"]["points"]:
            for c in p["channels"]:
                margins = [
                    _unbounded(c[k])
                    for k in (
                        "gain_margin_db",
                        "gain_reduction_margin_db",
                        "phase_margin_deg",
                        "delay_margin_s",
                    )
                ]
                margin_rows.append(
                    [
                        method,
                        p["sigma_deg"],
                        c["channel"],
                        *margins,
                        c["crossover_rad_s"],
                        "not computed" if p["disk_margin_note"] else p["disk_margin"],
                    ]
                )
        for note in entry["margins"].get("notes", []):
            s.text(f"{method}: {note}")
    if margin_rows:
        s.table(
            [
                "method",
                "sweep [deg]",
                "channel",
                "GM up [dB]",
                "GM down [dB]",
                "PM [deg]",
                "delay margin [s]",
                "crossover [rad/s]",
                "disk margin",
            ],
            margin_rows,
            "Linear margins, loop broken at the plant input of one channel, the others closed "
            "('unbounded': no such crossing, the margin is infinite; '-' crossover: the "
            "loop gain "
            "does not cross 1). Both gain margins are given: python-control's stability_margins "
            "reports only the one of GM up and GM down nearer 0 dB, often the reduction margin.",
        )
    return s


def _unbounded(margin):
    """A linear margin for the table: None (no crossing of its kind) is an infinite margin."""
    return math.inf if margin is None else margin


def _peak_cell(peak) -> str:
    if peak is None:
        return "not measured"
    parts = [
        "not measurable"
        if peak["peak"] is None
        else f"{peak['peak']:.3g} at {peak['frequency_rad_s']:.4g} rad/s"
    ]
    if 0 < peak["points"] < peak["windows"]:
        parts[0] += f" ({peak['points']} of {peak['windows']} points measurable)"
    if peak["limit_cycle_hz"] is not None:
        parts.append(
            f"limit cycle at {peak['limit_cycle_hz']:.1f} Hz in {peak['limit_cycle_windows']} of "
            f"{peak['windows']} windows"
        )
    return "; ".join(parts)


def _cycle_cells(cycle) -> list:
    if cycle == "not flown":
        return ["not flown", "-", "-", "-"]
    if cycle is None:
        return ["none", "-", "-", "-"]
    rate = cycle["fraction_at_rate_limit"]
    return [
        f"limit cycle at {cycle['frequency_hz']:.1f} Hz",
        math.degrees(cycle["amplitude"]),
        "-" if cycle["rate_peak"] is None else math.degrees(cycle["rate_peak"]),
        "-" if rate is None else 100.0 * rate,
    ]


def _realistic_delay_cell(simulated: bool, margin, note, near=None) -> str:
    """A delay margin with the realistic computer [ms], or why there is none; marked when
    decided near the criterion's threshold."""
    return "not simulated" if not simulated else margin_cell(margin, note, 1e3, near)


def _simulated_cell(channel: dict, key: str, scale: float = 1.0, absent: str = "-"):
    """A simulated margin of the ideal computer (``key`` of a summary channel, times ``scale``),
    ``absent`` when not simulated; marked when decided near the criterion's threshold."""
    if not channel["simulated"]:
        return absent
    value = channel[key]
    return marked(
        "beyond range" if value is None else scale * value,
        channel.get("near_threshold", {}).get(key),
    )


def robustness_section(summary: dict) -> Section:
    """The section on every method's robustness beside its nominal run.

    Parameters
    ----------
    summary : dict
        :func:`analysis.margins_table.robustness_summary`'s result.

    Returns
    -------
    Section
        "Robustness beside the nominal run": per method and channel the peak measured input
        sensitivity |S_i| (moment input) and its modulus margin 1/peak, with the realistic flight
        computer where measured, the disk margin where the loop is linear, the simulated delay
        margin [ms] beside the computer's delay, the delay margins [ms] with the realistic
        computer in the loop (this channel's command alone; every channel through the computer)
        and the simulated gain margins [dB]; then per
        method, setting and surface the limit cycle of the report's runs (frequency [Hz],
        amplitude [deg], peak rate [deg/s], time at the rate limit [%]) or "none".
    """
    from analysis import limit_cycle as lc

    s = Section("Robustness beside the nominal run")
    delay_ms = 1e3 * summary["computer_delay_s"]
    s.text(
        "The nominal run says how a method performs; these say how far it is from losing that. "
        "From runs the report already made: the peak of the measured moment-input sensitivity "
        "|S_i| of section *Bandwidth across the sweep* (the largest measurable point of the grid, "
        "a lower bound of the true peak; its inverse is the modulus margin, the distance of the "
        "loop to -1), the disk margin of the loop broken at all three plant inputs where the loop "
        "is linear (lpv.analysis.margins), and the simulated delay and gain margins of section "
        "*Stability margins by simulation*, the delay margin beside the realistic flight "
        f"computer's own {delay_ms:g} ms sensor-to-command delay (a ratio below 1: that computer "
        "alone is past the margin). Those delay margins are per channel on the ideal computer: "
        "one channel's moment command delayed, the others not. Beside them, from section *Making "
        "PT-ADP flyable*, the delay margins with the realistic computer in the loop (sampling, "
        "rate limit, no noise): per channel, that channel's command alone delayed with the "
        "computer's own delay taken out, and all channels at once, the computer's own delay, one "
        "value per method."
    )
    rows = []
    for method, entry in summary["methods"].items():
        for ch, c in entry["channels"].items():
            peak = c["peak_S"]
            ratio = c["delay_margin_over_computer_delay"]
            near = c.get("near_threshold", {})
            rows.append(
                [
                    method,
                    ch,
                    _peak_cell(peak),
                    "-" if not peak or peak["modulus_margin"] is None else peak["modulus_margin"],
                    "-" if c["peak_S_realistic"] is None else _peak_cell(c["peak_S_realistic"]),
                    "-" if entry["disk_margin"] is None else entry["disk_margin"],
                    _simulated_cell(c, "delay_margin_s", 1e3, "not simulated"),
                    "-" if ratio is None else ratio,
                    _realistic_delay_cell(
                        entry["realistic_simulated"],
                        c["delay_margin_realistic_s"],
                        c["delay_margin_realistic_note"],
                        near.get("delay_margin_realistic_s"),
                    ),
                    _realistic_delay_cell(
                        entry["realistic_simulated"],
                        entry["delay_margin_realistic_all_s"],
                        entry["delay_margin_realistic_all_note"],
                        entry.get("delay_margin_realistic_all_near_threshold"),
                    ),
                    _simulated_cell(c, "gain_margin_db"),
                    _simulated_cell(c, "gain_reduction_margin_db"),
                ]
            )
    s.table(
        [
            "method",
            "channel",
            "peak |S_i|",
            "modulus margin",
            "peak |S_i|, realistic computer",
            "disk margin",
            "delay margin [ms]",
            f"delay margin / {delay_ms:g} ms",
            "delay margin, realistic computer, this channel [ms]",
            "delay margin, realistic computer, all channels [ms]",
            "GM up [dB]",
            "GM down [dB]",
        ],
        rows,
        "peak |S_i|: at the sweep of the bandwidth measurement, smallest injected amplitude; "
        "'limit cycle at F Hz in k of n windows': the fits' residuals of k of its n windows hold a "
        "sustained oscillation (median frequency F), so the loop is not small-signal there; disk "
        "margin: the balanced disk margin alpha of the linear loop (all channels at once, '-': no "
        "linear loop); 'not simulated': the method is not in the margins study (realistic columns: "
        "not in the implementation study); realistic columns: 'none', the loop does not converge "
        "on that computer even without added delay; 'beyond range': it converges over the whole "
        "searched range." + footnote(rows),
    )
    s.text(
        "Limit cycles of the report's runs: the paper scenario as flown by each method (ideal "
        "computer) and with the realistic flight computer of section *Ideal and realistic flight "
        "computer*. Each surface's deflection over the last half of the run (10-20 s of the "
        "paper's 20 s) is examined (analysis.limit_cycle): a linear trend and everything below "
        f"{lc.FORCED_BAND_HZ:g} Hz (the forced response to the command and the disturbance) "
        f"removed, a limit cycle is a band of +-{100 * lc.BAND:g} % around the spectral peak "
        f"holding at least {100 * lc.CONCENTRATION_MIN:g} % of the power and "
        f"{lc.EXCESS_MIN:g} times what white noise would put there, at least "
        f"{lc.MIN_CYCLES} cycles, not decaying (last third's rms at least "
        f"{lc.DECAY_RATIO_MIN:g} of the first third's) and of at least "
        f"{math.degrees(lc.AMPLITUDE_FLOOR_RAD):g} deg amplitude. The detector gives the "
        "describing function's frequency on a relay loop and nothing on a settled run "
        "(tests/analysis/test_limit_cycle.py)."
    )
    cycle_rows = []
    for method, entry in summary["methods"].items():
        for setting in ("ideal", "realistic"):
            for ch, c in entry["channels"].items():
                cycle_rows.append([method, setting, ch] + _cycle_cells(c[f"limit_cycle_{setting}"]))
    s.table(
        [
            "method",
            "computer",
            "surface",
            "limit cycle",
            "amplitude [deg]",
            "peak rate [deg/s]",
            "time at the rate limit [%]",
        ],
        cycle_rows,
        "Surfaces: roll (aileron), pitch (elevator), yaw (rudder). Time at the rate limit: the "
        "simulator's rate-limiter flag over the same window (the ideal computer's surfaces have no "
        "rate limit).",
    )
    return s


def law_text(law: str) -> str:
    """A distribution string readably: ``uniform:0:6.283185307179586`` -> ``uniform on [0, 2 pi]``.

    Parameters
    ----------
    law : str
        ``"<kind>:<a>:<b>"`` (:data:`analysis.study.DEFAULT_UNCERTAINTY`).

    Returns
    -------
    str
        "uniform on [a, b]", "normal, mean a, standard deviation b" or "<kind> (a, b)", numbers by
        ``:g`` and pi and 2 pi by name; ``law`` itself when it is not of three parts.
    """
    parts = law.split(":")
    if len(parts) != 3:
        return law
    kind, *bounds = parts

    def number(text):
        try:
            value = float(text)
        except ValueError:
            return text
        for multiple in (1, 2):
            if value != 0 and abs(value - multiple * math.pi) < 1e-12:
                return "pi" if multiple == 1 else "2 pi"
        return f"{value:g}"

    lo, hi = (number(b) for b in bounds)
    if kind == "uniform":
        return f"uniform on [{lo}, {hi}]"
    if kind == "normal":
        return f"normal, mean {lo}, standard deviation {hi}"
    return f"{kind} ({lo}, {hi})"


def _interval(entry: dict, settling: bool, digits: int = 3) -> str:
    """A percentile and its interval, "never" where it reaches runs that did not settle."""

    def one(v):
        return fmt(settled_or_not(v) if settling else v, digits)

    if entry["n"] == 0:
        return "no run"
    return f"{one(entry['estimate'])} [{one(entry['low'])}, {one(entry['high'])}]"


#: the caption of each Monte Carlo figure, by worst-channel metric (analysis.study.SUMMARY_METRICS)
MONTECARLO_CAPTIONS = {
    "settling_time_s.0.1": "Worst-channel settling time to 0.1 deg of every Monte Carlo run, per "
    "method.",
    "steady_accuracy_deg": "Worst-channel steady accuracy (largest |e| over the last 5 s of the "
    "run) of every Monte Carlo run, per method.",
    "peak_moment_Nm": "Worst-channel peak surface moment of every Monte Carlo run, per method.",
}
#: what every Monte Carlo figure draws, after its own caption
MONTECARLO_BOXES = (
    " Box: quartiles and median; whiskers: 1.5 times the interquartile range. "
    "A run that diverged or never settled is not drawn: its count is under the "
    "method's name. The value axis is logarithmic (its label says so) when the "
    "runs span more than a decade."
)


def montecarlo_section(mc: dict, settings, out_dir) -> Section:
    """The section on the seeded Monte Carlo study of every method's robustness.

    Parameters
    ----------
    mc : dict
        The study: ``table`` (:func:`analysis.study.run_study`), ``distributions`` ({parameter:
        law}) and ``percentiles`` (:func:`analysis.montecarlo_tables.montecarlo_percentiles`).
    settings : ReportSettings
        Its ``montecarlo_runs``, ``seed`` and ``bootstrap_resamples``, named in the text.
    out_dir : Path
        Report folder the distribution figures are saved into
        (:func:`analysis.study.figures.distribution_figures`).

    Returns
    -------
    Section
        "Robustness: Monte Carlo": the design of the study, a table of the uncertain parameters and
        their laws, the distribution figures, and per method and worst-channel metric the runs,
        diverged and unsettled counts, and the median and 95th percentile with their 95 % bootstrap
        intervals.

    Raises
    ------
    ConfigError
        When the study table is empty but has a metric's columns
        (:func:`analysis.study.figures.distribution_figures`).
    """
    from analysis.study import SUMMARY_METRICS
    from analysis.study.figures import DISTRIBUTION_FILES, distribution_figures

    s = Section("Robustness: Monte Carlo")
    s.text(
        f"{settings.montecarlo_runs} seeded runs (seed {settings.seed}) per method of the paper "
        "scenario with the uncertain parameters below (analysis.study.DEFAULT_UNCERTAINTY). Every "
        "method sees the same plants (common random numbers); each row of the study table can be "
        "replayed alone. Each percentile carries its 95 % percentile-bootstrap interval "
        f"({settings.bootstrap_resamples} resamples, analysis.bootstrap)."
    )
    s.table(["parameter", "law"], [[k, law_text(v)] for k, v in mc["distributions"].items()])
    metric_of = {name: metric for metric, name in DISTRIBUTION_FILES.items()}
    for path in distribution_figures(mc["table"], out_dir):
        s.figure(path.name, MONTECARLO_CAPTIONS[metric_of[path.name]] + MONTECARLO_BOXES)
    rows = [
        [
            r["controller"],
            SUMMARY_METRICS[r["metric"]],
            r["runs"],
            r["diverged"],
            r["not_finite"],
            *(_interval(r[k], r["metric"].startswith("settling_time")) for k in ("median", "p95")),
        ]
        for r in mc["percentiles"]
    ]
    s.table(
        [
            "method",
            "worst-channel metric",
            "runs",
            "diverged",
            "not settled",
            "median [95 % CI]",
            "95th percentile [95 % CI]",
        ],
        rows,
        "Per method and metric over the runs that did not diverge ('not settled': runs "
        "that never settled to 0.1 deg; 'never': the percentile or its interval's end falls "
        "on such runs, so the interval is open).",
    )
    return s
