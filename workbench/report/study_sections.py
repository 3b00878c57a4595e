"""The report's sections on the paper's studies: Lemma 1, prescribed time, initial offset (C4),
exponent, C2 ablation and ADP. They render; the numbers come from :mod:`analysis.lemma1`,
:mod:`analysis.paper_studies` and :mod:`analysis.ablation`. The bandwidth (C5) and Monte Carlo
sections are in :mod:`workbench.report.robustness_sections`.
"""

from __future__ import annotations

import math

from analysis import figures, paper_figures
from analysis.metrics import settled_or_not
from workbench.report.document import Section, fmt


def settling_cell(t_s, status: str = "ok"):
    """A settling time for a table: the time [s], "never" (did not settle) or absent.

    Parameters
    ----------
    t_s : float or None
        A study's settling time [s]: None or +inf when the run did not settle or did not complete.
    status : str
        The run's status: a run that did not complete ("diverged") has no settling time.

    Returns
    -------
    float or Settling or None
        ``t_s`` [s], :data:`analysis.metrics.NOT_SETTLED` for a completed run that did not
        settle, or None (absent) for a run that did not complete.
    """
    return settled_or_not(t_s) if status == "ok" else None


def settled_curve(x, times, label: str, x_name: str):
    """A settling-time curve of the points that settled; the others are named in its label.

    A point that did not settle is never drawn at a stand-in value: the label says
    "(not settled at E = 20, 30)".

    Parameters
    ----------
    x : sequence of float
        Abscissae, in the unit of the figure's x axis.
    times : sequence of float or None
        Settling time at each abscissa [s]; None or non-finite when it did not settle.
    label : str
        Legend entry.
    x_name : str
        Name of the abscissa in the label ("E", "T_c").

    Returns
    -------
    analysis.figures.Curve
        A "line+marker" curve of the settled points, its label extended by the others.
    """
    keep = [(a, t) for a, t in zip(x, times) if t is not None and math.isfinite(t)]
    lost = [f"{a:g}" for a, t in zip(x, times) if t is None or not math.isfinite(t)]
    if lost:
        label += f" (not settled at {x_name} = {', '.join(lost)})"
    return figures.Curve([a for a, _ in keep], [t for _, t in keep], label, "line+marker")


def lemma1_section(rows, T_c_values, out_dir) -> Section:
    """The section checking Lemma 1's reaching time against a numerical integration.

    Parameters
    ----------
    rows : list of dict
        :func:`analysis.lemma1.lemma1_study`'s rows (``T_c_s``, ``V0``, ``exact_s``,
        ``simulated_s``, ``rel_error``).
    T_c_values : sequence of float
        Prescribed times of the rows [s], one exact and one simulated curve each.
    out_dir : Path
        Report folder the figure ``study_lemma1.png`` is saved into.

    Returns
    -------
    Section
        "Lemma 1: reaching time": the equation integrated, the figure of exact (lines) and simulated
        (points) reaching times [s] against V0 [rad^2] (log axis), the largest relative difference
        and whether every simulated time is below its T_c.
    """
    s = Section("Lemma 1: reaching time")
    s.text(
        "The equality case dV/dt = -(1 + k^2 V^2) [(2/pi) arctan(k V)]^m integrated numerically "
        "(DOP853, rtol 1e-10) against the closed form T_c s0^(1-m), s0 = (2/pi) arctan(k V0), "
        "k = 1.4 pi / T_c."
    )
    curves = []
    for T_c in T_c_values:
        sub = [r for r in rows if r["T_c_s"] == T_c]
        v0 = [r["V0"] for r in sub]
        curves.append(figures.Curve(v0, [r["exact_s"] for r in sub], f"exact, T_c = {T_c:g} s"))
        curves.append(
            figures.Curve(
                v0, [r["simulated_s"] for r in sub], f"simulated, T_c = {T_c:g} s", "scatter"
            )
        )
    fig = figures.line_figure(
        curves,
        xlabel="V0 = e0^2 / 2 [rad^2]",
        ylabel="reaching time [s]",
        title="Lemma 1: reaching time against initial value",
        logx=True,
    )
    figures.save_figure(fig, out_dir / "study_lemma1.png")
    s.figure("study_lemma1.png", "Lemma 1: exact and simulated reaching times")
    worst = max(r["rel_error"] for r in rows)
    below = all(r["simulated_s"] < r["T_c_s"] for r in rows)
    s.text(
        f"Largest relative difference {fmt(worst)}; every simulated time below its T_c: "
        f"{fmt(below)}."
    )
    return s


def prescribed_time_section(rows, out_dir) -> Section:
    """The section on PT-ADP's actual convergence time against the prescribed time T_c.

    Parameters
    ----------
    rows : list of dict
        :func:`analysis.paper_studies.prescribed_time_study`'s rows, one per T_c (``T_c_s``,
        ``t_s_0.1_<case>_s``, ``t_s_0.01_<case>_s`` [s] and ``status_<case>`` for the cases
        ``scenario`` and ``theorem``).
    out_dir : Path
        Report folder the figure ``study_prescribed_time.png`` is saved into.

    Returns
    -------
    Section
        "Prescribed versus actual convergence time": the two settings, the figure of worst-channel
        t_s(0.1 deg) [s] against T_c [s] on the paper scenario and in the theorem's setting with
        the lines t = T_c and t = 2 T_c, and a table of both settling times in both settings with
        the runs' status.
    """
    s = Section("Prescribed versus actual convergence time")
    s.text(
        "PT-ADP with k = 1.4 pi / T_c on the paper scenario (mismatch, disturbances, real "
        "actuators) and in Theorem 3's setting (exact model, no disturbance, ideal actuators, "
        "airframe moment off): worst-channel settling time at 0.1 deg. The paper names the gap "
        "between prescribed and actual time as its limitation."
    )
    tc = [r["T_c_s"] for r in rows]
    curves = [
        settled_curve(tc, [r["t_s_0.1_scenario_s"] for r in rows], "paper scenario", "T_c"),
        settled_curve(tc, [r["t_s_0.1_theorem_s"] for r in rows], "theorem setting", "T_c"),
        figures.Curve(tc, tc, "t = T_c"),
        figures.Curve(tc, [2 * t for t in tc], "t = 2 T_c"),
    ]
    fig = figures.line_figure(
        curves,
        xlabel="prescribed time T_c [s]",
        ylabel="t_s(0.1 deg) [s]",
        title="Actual against prescribed convergence time",
    )
    figures.save_figure(fig, out_dir / "study_prescribed_time.png")
    s.figure("study_prescribed_time.png", "Actual convergence time against T_c")
    s.table(
        [
            "T_c [s]",
            "t_s(0.1) scenario [s]",
            "t_s(0.01) scenario [s]",
            "t_s(0.1) theorem [s]",
            "t_s(0.01) theorem [s]",
            "status",
        ],
        [
            [
                r["T_c_s"],
                settling_cell(r["t_s_0.1_scenario_s"], r["status_scenario"]),
                settling_cell(r["t_s_0.01_scenario_s"], r["status_scenario"]),
                settling_cell(r["t_s_0.1_theorem_s"], r["status_theorem"]),
                settling_cell(r["t_s_0.01_theorem_s"], r["status_theorem"]),
                f"{r['status_scenario']}/{r['status_theorem']}",
            ]
            for r in rows
        ],
        "'never': the run did not settle by its end.",
    )
    return s


def trim_section_rows(checks) -> list:
    """Rows of the trim table: one per command checked.

    Parameters
    ----------
    checks : list of dict
        :meth:`analysis.trim.TrimCheck.as_dict` of each command.

    Returns
    -------
    list of list
        Per check: the attitude [deg], the sweeps [deg], the trim deflection of aileron, elevator
        and rudder [deg] (a surface that cannot trim within its limit as "beyond the surface
        limits (short by M N m)" with its moment shortfall [N m]), the deflection limit [deg], the
        airframe moment to cancel [N m] and "yes" or "**no**" (trimmable); the sequences as
        comma-separated text.
    """
    return [
        [
            ", ".join(f"{a:g}" for a in c["attitude_deg"]),
            ", ".join(f"{s:g}" for s in c["sweeps_deg"]),
            ", ".join(
                _deflection_text(d, c["limit_deg"], m)
                for d, m in zip(c["deflection_deg"], c["shortfall_Nm"])
            ),
            c["limit_deg"],
            ", ".join(fmt(m) for m in c["airframe_moment_Nm"]),
            "yes" if c["feasible"] else "**no**",
        ]
        for c in checks
    ]


def _deflection_text(deflection_deg: float, limit_deg: float, shortfall_Nm: float) -> str:
    """A trim deflection [deg] within the limit, or the moment [N m] the surface falls short by."""
    if abs(deflection_deg) <= limit_deg:
        return fmt(deflection_deg)
    return f"beyond the surface limits (short by {fmt(shortfall_Nm)} N m)"


def initial_offset_section(study, trims, methods, T_c, out_dir) -> Section:
    """The section on the convergence time against the initial attitude offset (claim C4).

    Parameters
    ----------
    study : dict
        :func:`analysis.paper_studies.initial_offset_study`'s result; its ``rows`` are shown.
    trims : list of dict
        :meth:`analysis.trim.TrimCheck.as_dict` of every command the report uses
        (:func:`trim_section_rows`).
    methods : sequence of str
        Methods of the study, each with its ``<method>_t_s_0.1_s`` column in the rows.
    T_c : float
        PT-ADP's prescribed time [s]; the figure marks 2 T_c.
    out_dir : Path
        Report folder the figure ``study_initial_error.png`` is saved into.

    Returns
    -------
    Section
        "Convergence time against initial error (claim C4)": how the offsets are applied, the trim
        table, the figure of worst-channel t_s(0.1 deg) [s] against the offset E [deg] (log axis)
        per method with the sweep and for PT-ADP with the sweep held and in the theorem's setting,
        and a table of those times per offset with the initial error [deg] and the angle of attack
        range visited [deg] ("**extrapolated**" when it left the fits).
    """
    s = Section("Convergence time against initial error (claim C4)")
    s.text(
        "The paper's command is kept and the initial attitude is offset by E in roll and yaw "
        "and downwards in pitch only as far as the initial angle of attack stays inside the "
        "aerodynamic fits (0-12 deg) with 1 deg to spare. Moving the command instead (the "
        "former study) asks for attitudes the surfaces cannot hold: the trim check below "
        "rejects those commands. Worst-channel settling time at 0.1 deg with the sweep "
        "manoeuvre, and for PT-ADP also without it (the sweep held at its initial value): claim "
        "C4 is judged with the sweep held, where only the initial error differs between the "
        "runs, and its verdict with the sweep is stated beside it, since the initial error and "
        "the sweep interact; the theorem's setting (exact model, no disturbance, ideal "
        "actuators, airframe moment off) is given too."
    )
    s.table(
        [
            "command [deg]",
            "sweeps [deg]",
            "trim deflection a, e, r [deg]",
            "limit [deg]",
            "moment to cancel [N m]",
            "trimmable",
        ],
        trim_section_rows(trims),
        "Trim of every command the report uses (the former C4 commands last), on the plant "
        "flown; 'beyond the surface limits': the surface at its limit leaves the stated "
        "moment uncancelled.",
    )
    rows = study["rows"]
    err = [r["offset_deg"] for r in rows]
    curves = [
        settled_curve(err, [r[f"{m}_t_s_0.1_s"] for r in rows], f"{m}, with sweep", "E")
        for m in methods
    ]
    curves.append(
        settled_curve(err, [r["ptadp_frozen_t_s_0.1_s"] for r in rows], "ptadp, sweep held", "E")
    )
    curves.append(
        settled_curve(
            err, [r["ptadp_theorem_t_s_0.1_s"] for r in rows], "ptadp, theorem setting", "E"
        )
    )
    fig = figures.line_figure(
        curves,
        xlabel="initial attitude offset E [deg]",
        ylabel="t_s(0.1 deg) [s]",
        title="Settling time against initial attitude offset",
        logx=True,
        hlines=[(2 * T_c, "2 T_c")],
    )
    figures.save_figure(fig, out_dir / "study_initial_error.png")
    s.figure("study_initial_error.png", "Settling time against initial attitude offset")
    gains = adaptive_gains_figures(rows, T_c, out_dir)
    if gains:
        s.text(
            f"PT-ADP's adaptive gains at T_c = {T_c:g} s against the offset, read from the "
            "runs' logged signals (controller states lambda_i, the actor and critic weights' "
            "norms), with the sweep and with it held: the switching gains adapt from the "
            "integral of |S|, so a small initial error leaves them small when the sweep's "
            "disturbance arrives."
        )
        for name, caption in gains:
            s.figure(name, caption)
    headers = (
        ["E [deg]", "initial error r, p, y [deg]"]
        + [f"{m} t_s [s]" for m in methods]
        + ["ptadp sweep held t_s [s]", "ptadp theorem t_s [s]", "alpha visited [deg]", "fits"]
    )
    s.table(
        headers,
        [
            [r["offset_deg"], ", ".join(f"{e:g}" for e in r["initial_error_deg"])]
            + [settling_cell(r[f"{m}_t_s_0.1_s"], r[f"{m}_status"]) for m in methods]
            + [
                settling_cell(r["ptadp_frozen_t_s_0.1_s"], r["ptadp_frozen_status"]),
                settling_cell(r["ptadp_theorem_t_s_0.1_s"], r["ptadp_theorem_status"]),
                f"{fmt(r['alpha_min_deg'], 3)} to {fmt(r['alpha_max_deg'], 3)}",
                "**extrapolated**" if r["extrapolated"] else "inside",
            ]
            for r in rows
        ],
        "'never': the run did not settle by its end. alpha visited: range over PT-ADP's runs "
        "on the plant (with and without the sweep); 'extrapolated': it left the fits' 0-12 "
        "deg.",
    )
    return s


def _levels_text(f: dict, kind: str) -> str:
    """``level: response`` of a factor's levels of one kind (``reduced`` or ``other``), or "-"."""
    parts = [
        f"{lv:g}: {r:.4g}" if isinstance(lv, float) else f"{lv}: {r:.4g}"
        for lv, r, k in zip(f["levels"], f["responses"], f["kinds"])
        if k == kind
    ]
    return ", ".join(parts) if parts else "-"


#: PT-ADP's channels as the paper names their angles
_CHANNEL_LETTERS = ("roll (gamma)", "pitch (phi)", "yaw (psi)")


def adaptive_gains_figures(rows, T_c, out_dir) -> list[tuple[str, str]]:
    """Figures of PT-ADP's adaptive gains at T_c against the initial offset (claim C4).

    Parameters
    ----------
    rows : list of dict
        The C4 study's rows: ``offset_deg`` [deg] and, for the runs that completed,
        ``ptadp_gains_at_T_c`` (with the sweep) and ``ptadp_frozen_gains_at_T_c`` (sweep held),
        each ``{"lambda": [3 gains, rad/s^2], "W_a_norm", "W_c_norm"}``.
    T_c : float
        PT-ADP's prescribed time [s], named in the titles.
    out_dir : Path
        Report folder the figures ``study_c4_switching_gains.png`` and
        ``study_c4_adp_weights.png`` are saved into.

    Returns
    -------
    list of tuple of (str, str)
        ``(file name, caption)`` of each figure saved; empty when no row has the gains.
    """
    curves = {"lambda": [], "weights": []}
    for key, label in (
        ("ptadp_gains_at_T_c", "with sweep"),
        ("ptadp_frozen_gains_at_T_c", "sweep held"),
    ):
        logged = [(r["offset_deg"], r[key]) for r in rows if r.get(key)]
        if not logged:
            continue
        x = [e for e, _ in logged]
        style = "line+marker" if label == "with sweep" else "scatter"
        for i, channel in enumerate(_CHANNEL_LETTERS):
            curves["lambda"].append(
                figures.Curve(x, [g["lambda"][i] for _, g in logged], f"{channel}, {label}", style)
            )
        for norm in ("W_a_norm", "W_c_norm"):
            curves["weights"].append(
                figures.Curve(x, [g[norm] for _, g in logged], f"|{norm[:3]}|, {label}", style)
            )
    if not curves["lambda"]:
        return []
    out = []
    for kind, name, ylabel, title in (
        (
            "lambda",
            "study_c4_switching_gains.png",
            "switching gain lambda_i(T_c) [rad/s^2]",
            f"Switching gains at T_c = {T_c:g} s against initial offset",
        ),
        (
            "weights",
            "study_c4_adp_weights.png",
            "weight norm at T_c [-]",
            f"ADP weights' norms at T_c = {T_c:g} s against initial offset",
        ),
    ):
        fig = figures.line_figure(
            curves[kind],
            xlabel="initial attitude offset E [deg]",
            ylabel=ylabel,
            title=title,
            logx=True,
        )
        figures.save_figure(fig, out_dir / name)
        out.append((name, title))
    return out


def ablation_section(ablation: dict, bound_deg: float = 0.01) -> Section:
    """The section on the ablation of what limits PT-ADP's steady accuracy (claim C2).

    Parameters
    ----------
    ablation : dict
        :func:`analysis.ablation.c2_ablation`'s result: ``factors`` (``name``, ``unit``,
        ``levels``, ``kinds``, ``responses`` [deg], ``removal_level``, ``effect`` [deg],
        ``meets_bound``), ``interactions``, ``baseline_response`` [deg], ``cause`` and
        ``joint_cause``.
    bound_deg : float
        Claim C2's accuracy bound [deg], named in the text.

    Returns
    -------
    Section
        "What limits the steady accuracy (claim C2): ablation by removal": the rule, a table per
        factor of its removal or reduction levels and the other levels with the max steady |e1|
        at each [deg], the effect of removal [deg] and whether removal meets the bound, a table
        of the 2x2 designs, and the cause.
    """
    s = Section("What limits the steady accuracy (claim C2): ablation by removal")
    s.text(
        "PT-ADP on the paper scenario with one factor at a time removed or reduced toward zero "
        "from the paper run: the external sinusoidal disturbance, the morphing (unsteady sweep) "
        "moment, the RK4 step, the exact sign of the switching term (replaced by a boundary "
        "layer), the adaptation gain c of the switching gains and the ADP term. Levels that "
        "move a factor the other way are measured and listed, but make no cause. Response: "
        "claim C2's max steady |e1| over the last 5 s. Effect: the change of the response at "
        "the factor's best removal or reduction. The cause is a factor whose removal alone "
        f'meets {bound_deg:g} deg (the one that improves most when several do), or "no single '
        'factor"; the factors whose removal helps most are also removed two at a time (a 2x2 '
        "design: interaction = r(both) - r(each) - r(other) + r(paper run))."
    )
    rows = [
        [
            f["name"],
            f["unit"],
            _levels_text(f, "reduced"),
            _levels_text(f, "other"),
            f["effect"],
            "yes" if f["meets_bound"] else "no",
        ]
        for f in ablation["factors"]
    ]
    s.table(
        [
            "factor",
            "unit",
            "removed or reduced: max steady |e1| [deg]",
            "other levels (no cause) [deg]",
            "effect of removal [deg]",
            f"removal meets {bound_deg:g} deg",
        ],
        rows,
        f"Largest improvement first; paper run {ablation['baseline_response']:.4g} deg.",
    )
    if ablation["interactions"]:
        s.table(
            [
                "removed together",
                "each alone [deg]",
                "both [deg]",
                "interaction [deg]",
                f"meets {bound_deg:g} deg",
            ],
            [
                [
                    " + ".join(i["factors"]),
                    ", ".join(f"{i['responses'][n]:.4g}" for n in i["factors"]),
                    i["responses"]["both"],
                    i["interaction"],
                    "yes" if i["meets_bound"] else "no",
                ]
                for i in ablation["interactions"]
            ],
            "2x2 designs of the factors whose removal helps most.",
        )
    cause = ablation["cause"]
    if ablation.get("joint_cause"):
        cause += f" (removing {' and '.join(ablation['joint_cause'])} together meets the bound)"
    s.text(f"**Cause named by the ablation:** {cause}.")
    return s


def _summary_rows(summaries: dict) -> list:
    rows = []
    for label, v in summaries.items():
        if v["status"] != "ok":
            rows.append([label, v["status"], None, None, None, None, None, None, None])
            continue
        rows.append(
            [
                label,
                "ok",
                settled_or_not(v["t_s_0.1_s"]),
                settled_or_not(v["t_s_0.01_s"]),
                v["steady_accuracy_deg"],
                v["peak_moment_Nm"],
                v["energy_N2m2s"],
                v["saturation_fraction"],
                v.get("peak_M_RL_Nm"),
            ]
        )
    return rows


SUMMARY_HEADERS = [
    "variant",
    "status",
    "worst t_s(0.1) [s]",
    "worst t_s(0.01) [s]",
    "steady accuracy [deg]",
    "peak |M| [N m]",
    "energy (sum) [N^2 m^2 s]",
    "saturated fraction",
    "peak |M_RL| [N m]",
]


def exponent_section(study, T_c, out_dir) -> Section:
    """The section comparing the printed and the corrected sliding-surface exponent.

    Parameters
    ----------
    study : dict
        :func:`analysis.paper_studies.exponent_study`'s result: summaries ``printed`` and
        ``corrected`` and the completed runs ``results``.
    T_c : float
        PT-ADP's prescribed time [s], marked on the figure.
    out_dir : Path
        Report folder the figure ``study_exponent.png`` is saved into.

    Returns
    -------
    Section
        "Printed versus corrected exponent": the two exponents, the divergence of a failed variant,
        the summary table (:data:`SUMMARY_HEADERS`) and, when a run completed, the figure of the
        pitch error of each.
    """
    s = Section("Printed versus corrected exponent")
    s.text(
        "The same PT-ADP run with the sliding-surface exponent as printed, pi/(2 k T_c), and as "
        "corrected, m = 1 - pi/(2 k T_c) (docs/controller.rst)."
    )
    for label in ("printed", "corrected"):
        if study[label]["status"] != "ok":
            s.text(f"**{label}:** {study[label]['message']}")
    s.table(SUMMARY_HEADERS, _summary_rows({k: study[k] for k in ("printed", "corrected")}))
    if study["results"]:
        res = {f"ptadp ({k})": v for k, v in study["results"].items()}
        fig = paper_figures.angle_error_figure(res, "pitch", prescribed_time_s=T_c)
        figures.save_figure(fig, out_dir / "study_exponent.png")
        s.figure(
            "study_exponent.png", "Pitch error with the printed and with the corrected exponent"
        )
    return s


def adp_section(study, T_c, out_dir) -> Section:
    """The section on the ADP term's contribution and on the scaling of its inputs and outputs.

    Parameters
    ----------
    study : dict
        :func:`analysis.paper_studies.adp_study`'s result: a summary per variant (``adp_off``,
        ``adp_<scaling>``) and the completed runs ``results``.
    T_c : float
        PT-ADP's prescribed time [s], marked on the figure.
    out_dir : Path
        Report folder the figure ``study_adp.png`` is saved into.

    Returns
    -------
    Section
        "ADP contribution and scaling": the variants, the summary table (:data:`SUMMARY_HEADERS`)
        and, when a run completed, the figure of the pitch moment of each variant.
    """
    s = Section("ADP contribution and scaling")
    s.text(
        "PT-ADP without the ADP term and with it, in SI units as the paper (scaling 'none') and "
        "with the documented scalings of the ADP's inputs/outputs (docs/controller.rst, *Units "
        "matter*)."
    )
    labels = [k for k in study if k != "results"]
    s.table(SUMMARY_HEADERS, _summary_rows({k: study[k] for k in labels}))
    if study["results"]:
        fig = paper_figures.moment_figure(study["results"], "pitch", prescribed_time_s=T_c)
        figures.save_figure(fig, out_dir / "study_adp.png")
        s.figure("study_adp.png", "Pitch moment with and without the ADP term")
    return s
