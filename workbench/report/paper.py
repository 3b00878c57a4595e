"""The paper report: the paper runs (flown by :func:`analysis.runs.method_runs`), and the sections
on the comparison, the claims and the options.

The sections on the studies are in :mod:`workbench.report.study_sections`, those on the bandwidth
and the Monte Carlo study in :mod:`workbench.report.robustness_sections`, those on the fair
comparison in :mod:`workbench.report.comparison_sections`.

Data flow: settings + scenario -> runs and studies (analysis/) -> metrics ->
claims -> sections -> files (:mod:`workbench.report.output`). Nothing here
reaches into a controller's internals except through a result's named signals.
"""

from __future__ import annotations

from analysis.metrics import method_metrics, settled_or_not
from analysis.runs import method_runs
from nonlinear.layout import CHANNELS
from workbench.report.document import Section, fmt

DEVIATIONS = [
    (
        "Sliding-surface exponent: alpha(e) = [(2/pi) arctan(k e^2/2)]^m with m = 1 - pi/(2 k "
        "T_c); the paper prints pi/(2 k T_c) = 1 - m, which makes chi singular at e1 = 0 (section "
        "*Printed versus corrected exponent*)."
    ),
    (
        "Lemma 1's reaching time is T_c s0^(1-m); the statement prints the exponent 1 - m, its "
        "proof uses m."
    ),
    (
        "The error dynamics' F includes Rdot omega and ddOmega_c, and R J^-1 d where the paper "
        "writes R d."
    ),
    (
        "The switching gains adapt as d lambda_i/dt = c_i |S_i| from lambda_i(0) = 0.05 (the paper "
        "prints lambda_i(t) = c_i |S_i| beside an initial value)."
    ),
    "A1 = 5 I and A2 = 10 I (the paper prints A_1 twice).",
    (
        "Eq. 5's garbled M_SD is read as the wing terms of the total inertia J(delta_1) = J_f + "
        "J_w(delta_1), moved to the left-hand side (Jdot omega term)."
    ),
]
RECONSTRUCTIONS = [
    (
        "Vehicle: wing geometry and masses, fuselage mass, reference dimensions (S = 0.17 m^2, c = "
        "1 m, b = 0.75 m), sweep dependence of C_m and of control effectiveness, sweep-mechanism "
        "dynamics (0.5 Hz, 0.7), disturbances and model mismatch (plant C_m_alpha +20 %, "
        "effectiveness -10 %, J +5 %) are ours; the aerodynamic moment fits are the NASA "
        "winged-cone's (published)."
    ),
    (
        "Commands: the paper gives none; ours are (5, 8.15, -4) deg with the sweep 10 -> 20 deg "
        "over 0-10 s."
    ),
    (
        "Ref. [9] and ref. [13] are reconstructions from the printed parameter lists only (their "
        "papers are not available here); where a printed value could not stabilise the scenario, "
        "the value used is stated with it."
    ),
]


#: The paper scenario with every method: analysis's runs (:func:`analysis.runs.method_runs`).
paper_runs = method_runs


def _channel_rows(metrics: dict) -> list:
    rows = []
    for method, m in metrics.items():
        for ch in CHANNELS:
            c = m["channels"][ch]
            rows.append(
                [
                    method,
                    ch,
                    settled_or_not(c["settling_time_s"]["0.1"]),
                    settled_or_not(c["settling_time_s"]["0.01"]),
                    c["steady_accuracy_deg"],
                    c["peak_moment_Nm"],
                    c["rms_moment_Nm"],
                    c["effort_Nms"],
                    c["energy_N2m2s"],
                    c["chattering_Nm_per_s"],
                ]
            )
    return rows


METRIC_HEADERS = [
    "method",
    "channel",
    "t_s(0.1 deg) [s]",
    "t_s(0.01 deg) [s]",
    "steady accuracy [deg]",
    "peak |M| [N m]",
    "RMS M [N m]",
    "effort [N m s]",
    "energy [N^2 m^2 s]",
    "chattering [N m/s]",
]


# --- sections ---------------------------------------------------------------------------
def comparison_section(results, failures, metrics, T_c, fig_files, notes=()) -> Section:
    """The section on the paper's figures 3-14 and the metrics of the paper runs.

    Parameters
    ----------
    results : dict
        ``{method: SimResult}`` of the paper runs (not read: the figures are drawn already).
    failures : dict
        ``{method: divergence message}`` of the paper runs that diverged.
    metrics : dict
        ``{label: method_metrics}`` of the paper runs and, when the Pareto study ran, of the
        baselines' matched members (``<baseline>_matched``).
    T_c : float
        PT-ADP's prescribed time [s], named in the text.
    fig_files : list of tuple of (int, str)
        ``(figure number, file name)`` of figures 3-14 (``fig03_roll_angle.png`` ...), in order.
    notes : sequence of str
        Paragraphs placed before the first figure (a baseline that does not settle, and why).

    Returns
    -------
    Section
        "Paper comparison: figures 3-14": what the figures show, a line per diverged method, the
        twelve figures, a table per method and channel of t_s(0.1 and 0.01 deg) [s], steady
        accuracy [deg], peak and RMS moment [N m], effort [N m s], energy [N^2 m^2 s] and
        chattering [N m/s], the saturated fraction of time per method, and the peaks of PT-ADP's
        ADP terms [N m] against its moments when its metrics have them.
    """
    s = Section("Paper comparison: figures 3-14")
    s.text(
        "The paper scenario (docs/model.rst, the paper scenario) with the three methods overlaid: "
        "attitude angles (figures 3-5), body rates (6-8), attitude errors (9-11) and the surface "
        f"moments actually produced (12-14). The dotted line marks T_c = {T_c:g} s, the grey band "
        "the sweep manoeuvre."
    )
    for method, message in failures.items():
        s.text(f"**{method} diverged:** {message}")
    for note in notes:
        s.text(note)
    for number, path in fig_files:
        s.figure(path, f"Figure {number}: {path[6:-4].replace('_', ' ')}")
    s.table(
        METRIC_HEADERS,
        _channel_rows(metrics),
        "Metrics per method and channel ('never': not settled by the end).",
    )
    sat = [[mth, m["saturation_fraction"]] for mth, m in metrics.items()]
    s.table(["method", "saturated fraction of time"], sat)
    if "ptadp" in metrics and "ptadp" in metrics["ptadp"]:
        p = metrics["ptadp"]["ptadp"]
        s.text(
            "Size of the ADP terms in the PT-ADP run (docs/controller.rst, *Units matter*): "
            f"peak |M_RL| = {fmt(p.get('peak_M_RL_Nm'))} N m, peak |U_RL| as moment = "
            f"{fmt(p.get('peak_U_RL_Nm'))} N m, against moments of order "
            f"{fmt(max(metrics['ptadp']['channels'][c]['peak_moment_Nm'] for c in CHANNELS))} N m."
        )
    return s


def _verdict(holds, not_judged: str | None = None) -> str:
    if not_judged:
        return f"not judged ({not_judged})"
    return "not judged" if holds is None else ("holds" if holds else "**fails**")


def _beside_rows(claim_rows) -> list:
    """The claims judged in their other settings: ``[id, setting, measured, verdict]`` rows."""
    rows = [
        [
            c["id"],
            "baselines at their printed parameters",
            c["printed_measured"],
            _verdict(c["printed_holds"], c.get("printed_not_judged")),
        ]
        for c in claim_rows
        if "printed_measured" in c
    ]
    for key in ("with_sweep", "montecarlo"):
        rows += [
            [
                c["id"],
                c[key]["setting"],
                c[key]["measured"],
                _verdict(c[key]["holds"], c[key].get("not_judged")),
            ]
            for c in claim_rows
            if key in c
        ]
    rows += [
        [
            c["id"],
            "realistic flight computer",
            c["realistic"]["measured"],
            _verdict(c["realistic"]["holds"], c["realistic"].get("not_judged")),
        ]
        for c in claim_rows
        if "realistic" in c
    ]
    return rows


#: the report settings each study of :data:`analysis.claim_settings.CLAIM_BASIS` reads: a
#: study is shortened when one of them differs from the full report's
STUDY_SETTINGS = {
    "initial_offsets": ("initial_offsets_deg",),
    "bandwidth": (
        "bandwidth_sweeps_deg",
        "bandwidth_amplitudes_Nm",
        "bandwidth_points",
        "bandwidth_frequency_range",
        "bandwidth_settle_s",
        "bandwidth_periods",
        "bandwidth_min_window_s",
    ),
    "montecarlo": ("montecarlo_runs", "seed"),
    "matched_members": ("comparison_points", "comparison_rtol"),
}
#: the report settings no verdict rests on (the T_c and Lemma 1 checks, the sweep-rate study, the
#: simulated margins, and the bootstrap resamples, which set an interval's precision, not a
#: verdict): ``--quick`` may shorten them without withholding a verdict
UNCLAIMED_SETTINGS = (
    "bootstrap_resamples",
    "T_c_grid_s",
    "lemma1_T_c_s",
    "lemma1_V0_min_exp",
    "lemma1_V0_max_exp",
    "lemma1_points",
    "sweep_rate_durations_s",
    "sweep_rate_grid_points",
    "pdlf_points",
    "margin_run_s",
    "margin_slow_run_s",
    "margin_delay_tolerance_s",
    "margin_gain_tolerance_db",
)


def shortened_studies(used, full) -> set[str]:
    """The studies (:data:`STUDY_SETTINGS`) that ``used`` runs on other grids than ``full``.

    Parameters
    ----------
    used, full : ReportSettings
        The settings the report ran with (``--quick``: the coarse ones) and those of the full
        report of the same configuration.

    Returns
    -------
    set of str
        Names of the studies whose settings differ: their claims are not judged
        (:func:`analysis.claim_settings.withhold`).
    """
    return {
        study
        for study, fields in STUDY_SETTINGS.items()
        if any(getattr(used, f) != getattr(full, f) for f in fields)
    }


def _withheld(claim_rows) -> list:
    """Why each verdict of the rows was withheld (None where judged)."""
    out = [c.get(k) for c in claim_rows for k in ("not_judged", "printed_not_judged")]
    return out + [
        c[k].get("not_judged")
        for c in claim_rows
        for k in ("with_sweep", "montecarlo", "realistic")
        if k in c
    ]


def claims_section(claim_rows) -> Section:
    """The section that states each claim, its setting, its measured figure and its verdict.

    Parameters
    ----------
    claim_rows : list of dict
        :func:`analysis.claims.claims`' result (``id``, ``text``, ``setting``, ``measured``,
        ``holds``, and ``printed_measured``/``printed_holds``, ``with_sweep``, ``montecarlo``,
        ``realistic``, ``cause``, ``mechanism``, ``source`` and ``not_judged`` where present).

    Returns
    -------
    Section
        "Claims": a table of id, claim, the setting it is judged in, measured and verdict
        ("holds", "**fails**", "not judged" or "not judged (quick)" for a verdict withheld by
        :func:`analysis.claim_settings.withhold`); a second table of the same claims judged in the
        other settings (baselines at their printed parameters, the sweep manoeuvre, the Monte
        Carlo, the realistic flight computer) when a claim has one; the causes an ablation
        measured and the mechanisms read from logged signals, as a list, when a claim has one.
    """
    s = Section("Claims")
    s.text(
        "Each claim of the paper, the setting it is judged in, the figure measured on our "
        "reconstruction, and whether it holds there. A failing claim is a finding about this "
        "reconstruction, stated as measured. C3 is judged against the baselines' matched "
        "members (section *Fair comparison*); C4 with the sweep held (only the initial error "
        "differs between its runs). The next table judges the same claims in the other "
        "settings: the baselines at their printed parameters, the sweep manoeuvre, the Monte "
        "Carlo runs (fraction that meets the claim, with its 95 % bootstrap interval) and the "
        "realistic flight computer (section *Ideal and realistic flight computer*)."
    )
    if "quick" in _withheld(claim_rows):
        s.text(
            'A verdict marked "not judged (quick)" rests on a grid or search that `--quick` '
            "shortens (the initial offsets, the bandwidth grid, the Monte Carlo runs or the "
            "matched-member search): its measured figure is shown, its verdict only by the full "
            "report."
        )
    s.table(
        ["id", "claim", "judged in", "measured", "verdict"],
        [
            [
                c["id"],
                c["text"],
                c.get("setting", "-"),
                c["measured"],
                _verdict(c["holds"], c.get("not_judged")),
            ]
            for c in claim_rows
        ],
    )
    sources = [f"{c['id']}: {c['source']}." for c in claim_rows if c.get("source")]
    if sources:
        s.text(
            "Engineering rows are checks a flight-control engineer applies, not claims of the "
            "paper: " + " ".join(sources)
        )
    beside = _beside_rows(claim_rows)
    if beside:
        s.table(
            ["id", "judged in", "measured", "verdict"],
            beside,
            "The same claims judged in the other settings.",
        )
    causes = [f"- {c['id']}: {c['cause']}" for c in claim_rows if c.get("cause")]
    causes += [f"- {c['id']}: {c['mechanism']}" for c in claim_rows if c.get("mechanism")]
    if causes:
        s.text(
            "Causes measured by ablation (section *What limits the steady accuracy*) and "
            "mechanisms read from the runs' logged signals (section *Convergence time against "
            "initial error*):"
        )
        s.text("\n".join(causes))
    return s


def options_section(options: dict, scenario) -> Section:
    """The section on the deviations from the printed paper, the reconstructions and the options.

    Parameters
    ----------
    options : dict
        ``{method: controller.options()}`` of every method run.
    scenario : Scenario
        The scenario flown (not read: the section's text does not depend on it).

    Returns
    -------
    Section
        "Reconstructions, deviations and options": :data:`DEVIATIONS` and :data:`RECONSTRUCTIONS`
        as lists, and a table of method, option and value (numbers, bools and None as they are,
        anything else as text).
    """
    s = Section("Reconstructions, deviations and options")
    s.text("Deviations from the printed paper (typesetting errors fixed, docs/controller.rst):")
    s.text("\n".join(f"- {d}" for d in DEVIATIONS))
    s.text("Reconstructions (docs/model.rst, docs/baselines.rst):")
    s.text("\n".join(f"- {d}" for d in RECONSTRUCTIONS))
    rows = []
    for method, opts in options.items():
        for k, v in opts.items():
            rows.append(
                [method, k, v if isinstance(v, (int, float, bool)) or v is None else str(v)]
            )
    s.table(
        ["method", "option", "value"],
        rows,
        "Option values of every run (controller "
        "defaults unless configured); '-': not set (the option is off).",
    )
    return s


def metrics_of(results: dict) -> dict:
    """``metrics.json`` ``methods`` entries of the runs.

    Parameters
    ----------
    results : dict
        ``{method: SimResult}`` (:func:`analysis.runs.method_runs`).

    Returns
    -------
    dict
        ``{method: method_metrics}`` (:func:`analysis.metrics.method_metrics`).
    """
    return {m: method_metrics(r) for m, r in results.items()}
