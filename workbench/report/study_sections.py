"""The report's sections on the paper's studies: Lemma 1, prescribed time, initial offset (C4),
exponent, C2 ablation, ADP, bandwidth (C5) and Monte Carlo. They render; the numbers come from
:mod:`analysis.lemma1`, :mod:`analysis.paper_studies`, :mod:`analysis.ablation` and :mod:`analysis.study`.
"""

from __future__ import annotations

import math

from analysis import figures
from nonlinear.layout import CHANNELS
from workbench.report.document import Section, fmt


def settled_curve(x, times, label: str, x_name: str):
    """A settling-time curve of the points that settled; the others are named in its label
    ('not settled at E = 20, 30'), never drawn at a stand-in value."""
    keep = [(a, t) for a, t in zip(x, times) if t is not None and math.isfinite(t)]
    lost = [f"{a:g}" for a, t in zip(x, times) if t is None or not math.isfinite(t)]
    if lost:
        label += f" (not settled at {x_name} = {', '.join(lost)})"
    return figures.Curve([a for a, _ in keep], [t for _, t in keep], label, "line+marker")


def lemma1_section(rows, T_c_values, out_dir) -> Section:
    s = Section("Lemma 1: reaching time")
    s.text("The equality case dV/dt = -(1 + k^2 V^2) [(2/pi) arctan(k V)]^m integrated numerically "
           "(DOP853, rtol 1e-10) against the closed form T_c s0^(1-m), s0 = (2/pi) arctan(k V0), "
           "k = 1.4 pi / T_c.")
    curves = []
    for T_c in T_c_values:
        sub = [r for r in rows if r["T_c_s"] == T_c]
        v0 = [r["V0"] for r in sub]
        curves.append(figures.Curve(v0, [r["exact_s"] for r in sub], f"exact, T_c = {T_c:g} s"))
        curves.append(figures.Curve(v0, [r["simulated_s"] for r in sub], f"simulated, T_c = {T_c:g} s", "scatter"))
    fig = figures.line_figure(curves, xlabel="V0 = e0^2 / 2 [rad^2]", ylabel="reaching time [s]",
                              title="Lemma 1: reaching time against initial value", logx=True)
    figures.save_figure(fig, out_dir / "study_lemma1.png")
    s.figure("study_lemma1.png", "Lemma 1: exact and simulated reaching times")
    worst = max(r["rel_error"] for r in rows)
    below = all(r["simulated_s"] < r["T_c_s"] for r in rows)
    s.text(f"Largest relative difference {fmt(worst)}; every simulated time below its T_c: {fmt(below)}.")
    return s


def prescribed_time_section(rows, out_dir) -> Section:
    s = Section("Prescribed versus actual convergence time")
    s.text("PT-ADP with k = 1.4 pi / T_c on the paper scenario (mismatch, disturbances, real actuators) "
           "and in Theorem 3's setting (exact model, no disturbance, ideal actuators, airframe moment off): worst-channel "
           "settling time at 0.1 deg. The paper names the gap between prescribed and actual time as its "
           "limitation.")
    tc = [r["T_c_s"] for r in rows]
    curves = [settled_curve(tc, [r["t_s_0.1_scenario_s"] for r in rows], "paper scenario", "T_c"),
              settled_curve(tc, [r["t_s_0.1_theorem_s"] for r in rows], "theorem setting", "T_c"),
              figures.Curve(tc, tc, "t = T_c"), figures.Curve(tc, [2 * t for t in tc], "t = 2 T_c")]
    fig = figures.line_figure(curves, xlabel="prescribed time T_c [s]", ylabel="t_s(0.1 deg) [s]",
                              title="Actual against prescribed convergence time")
    figures.save_figure(fig, out_dir / "study_prescribed_time.png")
    s.figure("study_prescribed_time.png", "Actual convergence time against T_c")
    s.table(["T_c [s]", "t_s(0.1) scenario [s]", "t_s(0.01) scenario [s]", "t_s(0.1) theorem [s]",
             "t_s(0.01) theorem [s]", "status"],
            [[r["T_c_s"], r["t_s_0.1_scenario_s"], r["t_s_0.01_scenario_s"], r["t_s_0.1_theorem_s"],
              r["t_s_0.01_theorem_s"], f"{r['status_scenario']}/{r['status_theorem']}"] for r in rows])
    return s


def trim_section_rows(checks) -> list:
    """Rows of the trim table: one per command checked."""
    return [[", ".join(f"{a:g}" for a in c["attitude_deg"]), ", ".join(f"{s:g}" for s in c["sweeps_deg"]),
             ", ".join(f"{d:.4g}" for d in c["deflection_deg"]), c["limit_deg"],
             ", ".join(f"{m:.4g}" for m in c["airframe_moment_Nm"]), "yes" if c["feasible"] else "**no**"]
            for c in checks]


def initial_offset_section(study, trims, methods, T_c, out_dir) -> Section:
    s = Section("Convergence time against initial error (claim C4)")
    s.text("The paper's command is kept and the initial attitude is offset by E in roll and yaw and downwards in "
           "pitch only as far as the initial angle of attack stays inside the aerodynamic fits (0-12 deg) with "
           "1 deg to spare. Moving the command instead (the former study) asks for attitudes the surfaces cannot "
           "hold: the trim check below rejects those commands. Worst-channel settling time at 0.1 deg with the sweep "
           "manoeuvre, and for PT-ADP also without it (the sweep held at its initial value), which separates the "
           "sweep's own effect from the initial error's; the theorem's setting (exact model, no disturbance, ideal "
           "actuators, airframe moment off) is given beside them.")
    s.table(["command [deg]", "sweeps [deg]", "trim deflection a, e, r [deg]", "limit [deg]",
             "moment to cancel [N m]", "trimmable"], trim_section_rows(trims),
            "Trim of every command the report uses (the former C4 commands last), on the plant flown.")
    rows = study["rows"]
    err = [r["offset_deg"] for r in rows]
    curves = [settled_curve(err, [r[f"{m}_t_s_0.1_s"] for r in rows], f"{m}, with sweep", "E") for m in methods]
    curves.append(settled_curve(err, [r["ptadp_frozen_t_s_0.1_s"] for r in rows], "ptadp, sweep held", "E"))
    curves.append(settled_curve(err, [r["ptadp_theorem_t_s_0.1_s"] for r in rows], "ptadp, theorem setting", "E"))
    fig = figures.line_figure(curves, xlabel="initial attitude offset E [deg]", ylabel="t_s(0.1 deg) [s]",
                              title="Settling time against initial attitude offset", logx=True,
                              hlines=[(2 * T_c, "2 T_c")])
    figures.save_figure(fig, out_dir / "study_initial_error.png")
    s.figure("study_initial_error.png", "Settling time against initial attitude offset")
    headers = (["E [deg]", "initial error r, p, y [deg]"] + [f"{m} t_s [s]" for m in methods]
               + ["ptadp sweep held t_s [s]", "ptadp theorem t_s [s]", "alpha visited [deg]", "fits"])
    s.table(headers, [[r["offset_deg"], ", ".join(f"{e:g}" for e in r["initial_error_deg"])]
                      + [r[f"{m}_t_s_0.1_s"] for m in methods]
                      + [r["ptadp_frozen_t_s_0.1_s"], r["ptadp_theorem_t_s_0.1_s"],
                         f"{fmt(r['alpha_min_deg'], 3)} to {fmt(r['alpha_max_deg'], 3)}",
                         "**extrapolated**" if r["extrapolated"] else "inside"] for r in rows],
            "alpha visited: range over PT-ADP's runs on the plant (with and without the sweep); 'extrapolated': "
            "it left the fits' 0-12 deg.")
    return s


def ablation_section(ablation: dict, bound_deg: float = 0.01) -> Section:
    s = Section("What limits the steady accuracy (claim C2): ablation")
    s.text("PT-ADP on the paper scenario with one factor moved at a time from the paper run (first level): the RK4 "
           "step, the boundary layer of the switching term (0: the exact sign), the adaptation gain c of the "
           "switching gains (a factor on the defaults), the disturbance amplitude (a factor on the external "
           "disturbance and the morphing moment together) and the ADP scaling. Response: claim C2's max steady "
           "|e1| over the last 5 s. Effect: its range over the factor's levels; the factor with the largest effect "
           f"is named as the cause. Levels at or below {bound_deg:g} deg meet the claim. An effect depends on the "
           "range of levels chosen, so every level and response is listed.")
    rows = []
    for f in ablation["factors"]:
        levels = ", ".join(f"{lv:g}" if isinstance(lv, float) else str(lv) for lv in f["levels"])
        rows.append([f["name"], f"{levels} {f['unit']}".strip(), ", ".join(f"{r:.4g}" for r in f["responses"]),
                     f["effect"], f["relative_effect"]])
    s.table(["factor", "levels", "max steady |e1| [deg]", "effect [deg]", "effect / paper run"], rows,
            f"Largest effect first; paper run {ablation['baseline_response']:.4g} deg.")
    s.text(f"**Cause named by the ablation:** {ablation['cause']}.")
    return s


def _summary_rows(summaries: dict) -> list:
    rows = []
    for label, v in summaries.items():
        if v["status"] != "ok":
            rows.append([label, v["status"], None, None, None, None, None, None, None])
            continue
        rows.append([label, "ok", v["t_s_0.1_s"], v["t_s_0.01_s"], v["steady_accuracy_deg"], v["peak_moment_Nm"],
                     v["energy_N2m2s"], v["saturation_fraction"], v.get("peak_M_RL_Nm")])
    return rows


SUMMARY_HEADERS = ["variant", "status", "worst t_s(0.1) [s]", "worst t_s(0.01) [s]", "steady accuracy [deg]",
                   "peak |M| [N m]", "energy (sum) [N^2 m^2 s]", "saturated fraction", "peak |M_RL| [N m]"]


def exponent_section(study, T_c, out_dir) -> Section:
    s = Section("Printed versus corrected exponent")
    s.text("The same PT-ADP run with the sliding-surface exponent as printed, pi/(2 k T_c), and as corrected, "
           "m = 1 - pi/(2 k T_c) (docs/controller.rst).")
    for label in ("printed", "corrected"):
        if study[label]["status"] != "ok":
            s.text(f"**{label}:** {study[label]['message']}")
    s.table(SUMMARY_HEADERS, _summary_rows({k: study[k] for k in ("printed", "corrected")}))
    if study["results"]:
        res = {f"ptadp ({k})": v for k, v in study["results"].items()}
        fig = figures.angle_error_figure(res, "pitch", prescribed_time_s=T_c)
        figures.save_figure(fig, out_dir / "study_exponent.png")
        s.figure("study_exponent.png", "Pitch error with the printed and with the corrected exponent")
    return s


def adp_section(study, T_c, out_dir) -> Section:
    s = Section("ADP contribution and scaling")
    s.text("PT-ADP without the ADP term and with it, in SI units as the paper (scaling 'none') and with the "
           "documented scalings of the ADP's inputs/outputs (docs/controller.rst, *Units matter*).")
    labels = [k for k in study if k != "results"]
    s.table(SUMMARY_HEADERS, _summary_rows({k: study[k] for k in labels}))
    if study["results"]:
        fig = figures.moment_figure(study["results"], "pitch", prescribed_time_s=T_c)
        figures.save_figure(fig, out_dir / "study_adp.png")
        s.figure("study_adp.png", "Pitch moment with and without the ADP term")
    return s


def _bandwidth_cell(value, note) -> str:
    if value is not None:
        return f"{value:.4g}"
    if note.startswith("above -3 dB up to"):
        return "> " + note.split("(")[1].split(" rad/s")[0]
    if note.startswith("above -3 dB from"):
        return "< " + note.split("(")[1].split(" rad/s")[0]
    return "not measurable"


def bandwidth_section(study: dict, sweeps, out_dir, realistic: dict | None = None) -> Section:
    from analysis.study_figures import sensitivity_figure

    s = Section("Bandwidth across the sweep (claim C5)")
    first = next(iter(study.values()))["points"][0]
    spec = first["spec"]
    s.text("Measured on the nonlinear model (nominal plant, frozen sweep) for every method: a moment d injected at "
           "the plant input, M the moment the surfaces produce; input sensitivity S = (d + M)/d, whose first upward "
           "crossing of -3 dB is omega_B, and complementary sensitivity T = -M/d, whose last downward crossing of "
           f"-3 dB is omega_BT. Stepped sines, the three axes at once on interleaved frequencies, {spec['points']} "
           f"per channel from {spec['frequency_min_rad_s']:g} rad/s; {spec['settle_s']:g} s discarded, then at least "
           f"{spec['periods']} whole periods and {spec['min_window_s']:g} s fitted. A point whose signal-to-noise "
           f"ratio (against the residual in the neighbouring frequency bins) is below {spec['snr_min']:g} is not "
           "measurable: it is not drawn and a crossing is not interpolated across it. The actuator bandwidth is "
           f"{first['actuator_bandwidth_rad_s']:.4g} rad/s. For the scheduled linear controllers the linear S and T "
           "of the same linearised loop (python-control) are the reference. PT-ADP, whose claim C5 rests on it, is "
           "measured at every sweep and amplitude; the other methods at the middle sweep and the first amplitude."
           + ("" if not realistic else " PT-ADP is measured a second time with the realistic flight computer and "
              "rate-limited surfaces of section *Ideal and realistic flight computer* (rows 'realistic computer'); "
              "the last column counts the fitted windows in which a surface hit its position or rate limit, where "
              "the loop is not small-signal."))
    from analysis.comparison_figures import bandwidth_summary_figure

    files = [(figures.save_figure(bandwidth_summary_figure(study), out_dir / "study_bandwidth.png").name,
              "Measured pitch omega_B against the sweep, every method (PT-ADP at every sweep)")]
    if "ptadp" in study and study["ptadp"]["points"][len(sweeps) // 2]["status"] == "ok":
        fig = sensitivity_figure(study["ptadp"]["points"][len(sweeps) // 2], "pitch")
        files.append((figures.save_figure(fig, out_dir / "study_sensitivity_ptadp.png").name,
                      "PT-ADP pitch |S| and |T| at each injected amplitude (95 % intervals)"))
    if "lqr" in study and study["lqr"]["points"][0]["status"] == "ok":
        fig = sensitivity_figure(study["lqr"]["points"][0], "pitch", reference=study["lqr"]["linear"][0])
        files.append((figures.save_figure(fig, out_dir / "study_sensitivity_lqr.png").name,
                      "LQR pitch |S| and |T|: measured against linear"))
    for name, caption in files:
        s.figure(name, caption)
    rows = []
    labelled = [(m, e) for m, e in study.items()] + [(f"{m} (realistic computer)", e) for m, e in (realistic or {}).items()]
    for method, entry in labelled:
        for sweep, p, lin in zip(entry["sweeps_deg"], entry["points"], entry["linear"] or [None] * len(sweeps)):
            if p["status"] != "ok":
                rows.append([method, sweep, "-", f"diverged: {p['message']}"] + [None] * 5)
                continue
            for block in p["amplitudes"]:
                for ch in CHANNELS:
                    c = block["channels"][ch]
                    rows.append([method, sweep, block["amplitude_Nm"], ch,
                                 _bandwidth_cell(c["omega_B_rad_s"], c["omega_B_note"]),
                                 _bandwidth_cell(c["omega_BT_rad_s"], c["omega_BT_note"]),
                                 "-" if lin is None else lin[ch]["omega_B_rad_s"],
                                 "-" if lin is None else lin[ch]["omega_BT_rad_s"],
                                 f"{sum(c['saturated'])}/{len(c['saturated'])}"])
    s.table(["method", "sweep [deg]", "amplitude [N m]", "channel", "omega_B [rad/s]", "omega_BT [rad/s]",
             "linear omega_B [rad/s]", "linear omega_BT [rad/s]", "limit active [windows]"], rows,
            "'> x': still above -3 dB at the highest measurable frequency x; '< x': already above at the lowest; "
            "'not measurable': the crossing lies across points below the signal-to-noise threshold; linear: "
            "python-control on the linearised loop (scheduled linear controllers only, '-' for the others).")
    margin_rows = []
    for method, entry in study.items():
        if entry["margins"] is None:
            continue
        for p in entry["margins"]["points"]:
            for c in p["channels"]:
                margin_rows.append([method, p["sigma_deg"], c["channel"], c["gain_margin_db"],
                                    c["gain_reduction_margin_db"], c["phase_margin_deg"], c["delay_margin_s"],
                                    c["crossover_rad_s"],
                                    "not computed" if p["disk_margin_note"] else p["disk_margin"]])
        for note in entry["margins"].get("notes", []):
            s.text(f"{method}: {note}")
    if margin_rows:
        s.table(["method", "sweep [deg]", "channel", "GM up [dB]", "GM down [dB]", "PM [deg]", "delay margin [s]",
                 "crossover [rad/s]", "disk margin"], margin_rows,
                "Linear margins, loop broken at the plant input of one channel, the others closed "
                "('never': no such crossing).")
    return s


def law_text(law: str) -> str:
    """A distribution string readably: ``uniform:0:6.283185307179586`` -> ``uniform on [0, 2 pi]``."""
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


def _interval(entry: dict, digits: int = 3) -> str:
    def one(v):
        return "not settled" if v is None or math.isinf(v) else f"{v:.{digits}g}"
    if entry["n"] == 0:
        return "no run"
    return f"{one(entry['estimate'])} [{one(entry['low'])}, {one(entry['high'])}]"


def montecarlo_section(mc: dict, settings, out_dir) -> Section:
    from analysis.study import SUMMARY_METRICS
    from analysis.study_figures import distribution_figures

    s = Section("Robustness: Monte Carlo")
    s.text(f"{settings.montecarlo_runs} seeded runs (seed {settings.seed}) per method of the paper scenario with the "
           "uncertain parameters below (analysis.study.DEFAULT_UNCERTAINTY). Every method sees the same plants "
           "(common random numbers); each row of the study table can be replayed alone. Each percentile carries its "
           f"95 % percentile-bootstrap interval ({settings.bootstrap_resamples} resamples, analysis.bootstrap).")
    s.table(["parameter", "law"], [[k, law_text(v)] for k, v in mc["distributions"].items()])
    for path in distribution_figures(mc["table"], out_dir):
        s.figure(path.name, path.stem.replace("_", " "))
    rows = [[r["controller"], SUMMARY_METRICS[r["metric"]], r["runs"], r["diverged"], r["not_finite"],
             _interval(r["median"]), _interval(r["p95"])] for r in mc["percentiles"]]
    s.table(["method", "worst-channel metric", "runs", "diverged", "not settled", "median [95 % CI]",
             "95th percentile [95 % CI]"], rows,
            "Per method and metric over the runs that did not diverge ('not settled': t_s is infinite for a run "
            "that never settled to 0.1 deg; an interval reaching such runs is open).")
    return s
