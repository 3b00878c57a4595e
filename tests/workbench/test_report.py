"""The paper report: regenerated (quick) and checked against freshly computed runs."""

from __future__ import annotations

import base64
import json
import math
import re
import shutil
import subprocess
import tomllib
from html.parser import HTMLParser

import pytest

from analysis.comparison import ratios
from analysis.implementation_study import MARGINS
from analysis.metrics import method_metrics
from analysis.tuning import family as tuning_family
from hmv.registry import make_controller
from lpv import cache as lpv_cache
from nonlinear.simulator import simulate
from safeio import audit
from workbench.config import controller_params, scenario_from_config
from workbench.report.build import build_paper_report
from workbench.report.document import fmt
from workbench.report.output import _clean
from workbench.report.settings import ReportSettings

PNG = b"\x89PNG\r\n\x1a\n"
PAPER_FIGURES = [f"fig{n:02d}_{ch}_{what}.png" for n, (ch, what) in enumerate(
    [(c, w) for w in ("angle", "rate", "angle_error", "moment") for c in ("roll", "pitch", "yaw")], start=3)]

#: the figures of the comparison, bandwidth and sweep-rate sections
STUDY_FIGURES = ["comparison_pareto.png", "study_bandwidth.png", "study_sensitivity_ptadp.png",
                 "sweep_rate_error.png", "sweep_rate_moment.png", "mc_settling_time.png"]


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    """The folder where the quick report records its runs and designs (safeio.audit)."""
    return tmp_path_factory.mktemp("work")


@pytest.fixture(scope="module")
def report(tmp_path_factory, work):
    out = tmp_path_factory.mktemp("report") / "paper"
    with audit.recording(work):
        result = build_paper_report(out, {}, quick=True, progress=False)
    return out, result


#: runs a quick report flies twice on purpose: {(controller, stages of its flights): reason}
FLOWN_TWICE = {
    **{
        (baseline, ("Pareto study", "matched runs")): (
            "the located energy of C3 needs the matched member's logged run; the Pareto study "
            "flew it in a worker among every member of its search and kept only its summary row "
            "(which member is matched is known only when the search ends)"
        )
        for baseline in ("esoft", "lpv_ref9")
    },
}


def test_no_run_is_flown_twice_and_no_design_is_solved_twice(report, work):
    """Every simulation and design of the report, in this process and in the pool's workers, is
    recorded; a run (controller, its parameters and model, scenario, log and stream) is flown once
    (the exceptions listed with their reason), a design is solved once."""
    lines = audit.read(work)
    runs = [line for line in lines if line["event"] == "run"]
    stages = {line["stage"] for line in runs}
    # the record covers this process and the workers, and every stage that flies
    assert len({line["pid"] for line in runs}) >= 2
    assert {"paper runs", "Pareto study", "matched runs", "margins", "Monte Carlo", "ADP study",
            "C2 ablation", "flight computer", "implementation study"} <= stages
    assert len(runs) > 200
    twice = {
        (group[0]["controller"], tuple(sorted(line["stage"] for line in group))): len(group)
        for group in audit.duplicates(lines, "run").values()
    }
    assert {k: n for k, n in twice.items() if k not in FLOWN_TWICE or n != 2} == {}
    designs = [line for line in lines if line["event"] == "design"]
    assert {line["kind"] for line in designs} >= {"regional", "lqr", "lpv_of", "pdlf"}
    if lpv_cache.enabled()[0]:  # without the design cache each process designs its own
        solved = audit.duplicates(lines, "design", where=lambda line: line["solved"])
        assert solved == {}


def test_every_file_is_written(report):
    out, _ = report
    names = {p.name for p in out.iterdir()}
    for name in ["report.md", "report.html", "metrics.json", "metrics.csv", "config.toml", *PAPER_FIGURES,
                 *STUDY_FIGURES]:
        assert name in names, name
    for fig in PAPER_FIGURES:
        assert (out / fig).read_bytes().startswith(PNG)


def test_metrics_schema(report):
    out, _ = report
    data = json.loads((out / "metrics.json").read_text())
    for key in ("workbench_version", "config", "methods", "claims", "studies"):
        assert key in data
    for method in ("ptadp", "lpv_ref9", "esoft", "lqr"):
        entry = data["methods"][method]
        assert 0.0 <= entry["saturation_fraction"] <= 1.0
        for ch in ("roll", "pitch", "yaw"):
            c = entry["channels"][ch]
            assert set(c["settling_time_s"]) == {"0.1", "0.01"}
            for key in ("steady_accuracy_deg", "peak_moment_Nm", "rms_moment_Nm", "effort_Nms",
                        "energy_N2m2s", "chattering_Nm_per_s"):
                assert isinstance(c[key], float) and c[key] >= 0.0
    assert [c["id"] for c in data["claims"]] == ["C1", "C2", "C3", "C4", "C5", "E1"]
    for c in data["claims"]:
        assert c["text"] and c["measured"] and c["setting"] and c["basis"]
        # the quick grids judge C1 and C2 only: the others are withheld, never given a verdict
        if c["id"] in ("C3", "C4", "C5", "E1"):
            assert c["holds"] is None and c["not_judged"] == "quick"
        else:
            assert isinstance(c["holds"], bool)
    # the Monte Carlo fraction beside the nominal verdict
    for cid in ("C1", "C2"):
        mc = next(c for c in data["claims"] if c["id"] == cid)["montecarlo"]
        assert mc["runs"] == data["studies"]["montecarlo"]["runs"] and 0 <= mc["met"] <= mc["runs"]
        assert mc["fraction"]["low"] <= mc["fraction"]["estimate"] <= mc["fraction"]["high"]
        assert mc["holds"] is None and mc["not_judged"] == "quick"


def test_metrics_equal_a_fresh_run_from_config_toml(report):
    """The committed numbers are what the configuration produces (not typed in)."""
    out, _ = report
    config = tomllib.loads((out / "config.toml").read_text())
    data = json.loads((out / "metrics.json").read_text())
    scenario = scenario_from_config(config)
    for method in ("ptadp", "esoft"):
        controller = make_controller(method, scenario.vehicle, **controller_params(config, method))
        fresh = _clean(method_metrics(simulate(scenario, controller)))
        assert fresh == data["methods"][method], method


def test_claim_c1_follows_from_the_metrics(report):
    out, _ = report
    data = json.loads((out / "metrics.json").read_text())
    T_c = data["options"]["ptadp"]["T_c"]
    ts = [data["methods"]["ptadp"]["channels"][c]["settling_time_s"]["0.1"] for c in ("roll", "pitch", "yaw")]
    c1 = next(c for c in data["claims"] if c["id"] == "C1")
    assert c1["holds"] == (None not in ts and max(ts) <= T_c)


def test_csv_holds_the_json_numbers(report):
    out, _ = report
    rows = (out / "metrics.csv").read_text().splitlines()
    assert rows[0] == "key,value,unit"
    data = json.loads((out / "metrics.json").read_text())
    peak = data["methods"]["ptadp"]["channels"]["pitch"]["peak_moment_Nm"]
    assert f"methods.ptadp.channels.pitch.peak_moment_Nm,{peak!r},N m" in rows


class _Images(HTMLParser):
    def __init__(self):
        super().__init__()
        self.images, self.external = [], []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "img":
            self.images.append(attrs)
        for key in ("src", "href"):
            value = attrs.get(key)
            if value and not value.startswith(("data:", "#")):
                self.external.append(value)


#: the only links of the page: the data files beside it
DATA_FILES = ["metrics.json", "metrics.csv", "config.toml"]


def test_html_is_self_contained_with_every_figure(report):
    out, _ = report
    parser = _Images()
    parser.feed((out / "report.html").read_text())
    assert sorted(set(parser.external)) == sorted(DATA_FILES)
    assert all((out / name).is_file() for name in DATA_FILES)
    md = (out / "report.md").read_text()
    files = [img["data-file"] for img in parser.images]
    for fig in PAPER_FIGURES + STUDY_FIGURES:
        assert fig in files and f"]({fig})" in md
    for img in parser.images:
        assert img["src"].startswith("data:image/png;base64,")
        assert base64.b64decode(img["src"].split(",", 1)[1]) == (out / img["data-file"]).read_bytes()


_PROBE = """<script>window.addEventListener('load', function () {
  var imgs = document.images, ok = 0, files = [];
  for (var i = 0; i < imgs.length; i++) {
    if (imgs[i].complete && imgs[i].naturalWidth > 0) { ok++; files.push(imgs[i].getAttribute('data-file')); }
  }
  document.body.setAttribute('data-loaded', ok + '/' + imgs.length);
  document.body.setAttribute('data-files', files.sort().join(' '));
  document.body.setAttribute('data-scroll-width', document.documentElement.scrollWidth);
});</script></body>"""


@pytest.mark.skipif(shutil.which("chromium") is None, reason="Chromium not installed (.ci/run installs it); "
                    "the HTML-parser check above still runs")
def test_html_loads_in_headless_chromium(report, tmp_path):
    out, _ = report
    page = tmp_path / "probe.html"
    page.write_text((out / "report.html").read_text().replace("</body>", _PROBE))
    dom = subprocess.run(
        ["chromium", "--headless", "--no-sandbox", "--disable-gpu", "--window-size=1100,900",
         "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", f"--user-data-dir={tmp_path / 'u'}",
         "--virtual-time-budget=10000", "--dump-dom", page.as_uri()],
        capture_output=True, text=True, timeout=120).stdout
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert f'data-loaded="{len(pngs)}/{len(pngs)}"' in dom
    assert f'data-files="{" ".join(pngs)}"' in dom                 # every figure of the folder, drawn
    width = int(re.search(r'data-scroll-width="(\d+)"', dom).group(1))
    assert 0 < width <= 1100                                        # no horizontal overflow at 1100 px


def test_claims_are_printed_plainly(report):
    out, result = report
    md = (out / "report.md").read_text()
    for c in result["claims"]:
        row = next(line for line in md.splitlines() if line.startswith(f"| {c['id']} |"))
        assert c["measured"].replace("|", "\\|") in row
        verdict = ("| not judged (quick) |" if c.get("not_judged")
                   else "| holds |" if c["holds"] else "| **fails** |")
        assert row.rstrip().endswith(verdict)


def test_claims_follow_from_the_studies(report):
    """C2's cause is the ablation's, C4 is judged on a trimmable command, C5 on the measured bandwidth."""
    out, _ = report
    data = json.loads((out / "metrics.json").read_text())
    claims = {c["id"]: c for c in data["claims"]}
    studies = data["studies"]
    if not claims["C2"]["holds"]:
        assert f": {studies['ablation_c2']['cause']};" in claims["C2"]["cause"]
    assert studies["initial_error"]["trim"]["feasible"]
    for row in studies["initial_error"]["rows"]:
        assert row["extrapolated"] == (row["alpha_min_deg"] < 0.0 or row["alpha_max_deg"] > 12.0)
    ptadp = studies["bandwidth"]["ptadp"]["points"]
    # C5 is measured with the realistic computer too, from its own measurement with that computer;
    # the quick bandwidth grid judges neither
    realistic = studies["bandwidth_realistic"]["ptadp"]["points"]
    assert claims["C5"]["realistic"]["holds"] is None
    assert claims["C5"]["realistic"]["not_judged"] == "quick"
    assert "not judged (quick)" not in claims["C5"]["measured"] and claims["C5"]["measured"]
    assert all(p["spec"]["flight_computer"]["sample_time_s"] > 0 and p["spec"]["surface_rate_limit_deg_s"] for p in realistic)
    assert all(p["spec"]["flight_computer"]["sample_time_s"] == 0 for p in ptadp)


MATCHED = ("esoft", "lpv_ref9", "lqr")
LINEAR = ("lqr", "lpv_ref9", "pdlf")


def test_metrics_hold_the_pareto_data_and_the_matched_members(report):
    out, _ = report
    data = json.loads((out / "metrics.json").read_text())
    comparison = data["studies"]["comparison"]
    points = data["config"]["report"]["comparison_points"]
    for method in ("ptadp", *MATCHED):
        rows = comparison["sweeps"][method]
        assert len(rows) == points and all(isinstance(r["pareto"], bool) for r in rows)
        values = [r["value"] for r in rows]
        assert math.isclose(min(values), tuning_family(method).low) and math.isclose(max(values), tuning_family(method).high)
        # a Pareto member is dominated by no other completed member of its family
        keys = ("t_s_0.1_s", "steady_accuracy_deg", "energy_N2m2s")
        for r in rows:
            if r["pareto"]:
                assert not any(all(o[k] <= r[k] for k in keys) and any(o[k] < r[k] for k in keys)
                               for o in rows if o["status"] == "ok" and None not in (o[k] for k in keys))
    for method in MATCHED:
        row = comparison["matched"][method]
        entry = data["methods"][f"{method}_matched"]          # the matched member, named after its family
        assert set(entry["channels"]) == {"roll", "pitch", "yaw"}
        assert max(entry["channels"][c]["peak_moment_Nm"] for c in entry["channels"]) == row["peak_moment_Nm"]
        assert math.isclose(sum(entry["channels"][c]["energy_N2m2s"] for c in entry["channels"]),
                            row["energy_N2m2s"], rel_tol=1e-9)


def test_matched_member_metrics_equal_a_fresh_run_of_its_knob(report):
    """The matched member's metrics are a simulation at its knob value, not an interpolation."""
    out, _ = report
    data = json.loads((out / "metrics.json").read_text())
    scenario = scenario_from_config(tomllib.loads((out / "config.toml").read_text()))
    row = data["studies"]["comparison"]["matched"]["esoft"]
    fresh = method_metrics(simulate(scenario, make_controller("esoft", scenario.vehicle,
                                                              **tuning_family("esoft").params(row["value"]))))
    stored = data["methods"]["esoft_matched"]
    for c in ("roll", "pitch", "yaw"):
        assert stored["channels"][c]["settling_time_s"] == _clean(fresh["channels"][c]["settling_time_s"])
        assert stored["channels"][c]["peak_moment_Nm"] == fresh["channels"][c]["peak_moment_Nm"]
        assert math.isclose(stored["channels"][c]["energy_N2m2s"], fresh["channels"][c]["energy_N2m2s"], rel_tol=1e-9)


def test_c3_follows_from_the_matched_and_the_printed_members(report):
    out, _ = report
    data = json.loads((out / "metrics.json").read_text())
    c3 = next(c for c in data["claims"] if c["id"] == "C3")
    methods = data["methods"]
    ptadp = methods["ptadp"]["channels"]

    def below(names):
        return all(ptadp[c][k] < min(methods[n]["channels"][c][k] for n in names)
                   for c in ptadp for k in ("peak_moment_Nm", "energy_N2m2s"))
    # the quick matched-member search cannot judge it
    assert c3["holds"] is None and c3["not_judged"] == "quick"
    assert c3["printed_holds"] == below(["lpv_ref9", "esoft"])
    comparison = data["studies"]["comparison"]
    r = ratios(comparison["matched"]["lpv_ref9"], comparison["reference"])
    assert r["peak_moment_Nm"] == comparison["reference"]["peak_moment_Nm"] / comparison["matched"]["lpv_ref9"]["peak_moment_Nm"]


def test_every_percentile_of_the_monte_carlo_has_its_interval(report):
    out, _ = report
    data = json.loads((out / "metrics.json").read_text())
    mc = data["studies"]["montecarlo"]
    assert {r["controller"] for r in mc["percentiles"]} == {"ptadp", "lpv_ref9", "esoft", "lqr"}
    for row in mc["percentiles"]:
        for q in ("median", "p95"):
            entry = row[q]
            assert entry["n"] == row["runs"] - row["diverged"]
            if entry["n"] and entry["estimate"] is not None and entry["high"] is not None:
                assert entry["low"] <= entry["estimate"] <= entry["high"]
    md = (out / "report.md").read_text()
    assert "uniform on [0, 2 pi]" in md and "uniform:0:6.28" not in md


def test_the_new_sections_are_rendered(report):
    out, _ = report
    md = (out / "report.md").read_text()
    for title in ("## Fair comparison", "## Ideal and realistic flight computer", "## Stability margins by simulation",
                  "## Sweep rate", "## Making PT-ADP flyable",
                  "Adaptive Prescribed-Time Agile Control for Hypersonic Morphing Vehicles",
                  "[9] Wang et al.", "[13] Zhang et al."):
        assert title in md, title
    data = json.loads((out / "metrics.json").read_text())
    runs = data["studies"]["sweep_rate"]["runs"]
    labels = {r["label"] for r in runs}
    assert {"ptadp", "lqr", "lpv_ref9 (printed)", "pdlf"} <= labels
    matched = {f"{m} (matched)" for m, row in data["studies"]["comparison"]["matched"].items()
               if row["status"] == "ok"}
    assert matched == {"esoft (matched)", "lpv_ref9 (matched)", "lqr (matched)", "pdlf (matched)",
                       "lpv_of (matched)"}
    assert matched <= labels                     # every matched member is flown
    summary = md.split("*Summary: every member flown", 1)[1].split("\n\n", 2)[1]   # the table
    assert all(f"| {label} |" in summary for label in matched)      # and summarised
    certified = {(c["controller"], c["duration_s"]) for c in data["studies"]["sweep_rate"]["certified"]}
    # every scheduled linear controller's run has its certificate (ptadp and esoft are nonlinear)
    assert all((r["label"], r["duration_s"]) in certified for r in runs if r["controller"] in LINEAR)
    realistic = data["studies"]["flight_computer"]["methods"]
    assert set(realistic) == {"ptadp", "lpv_ref9", "esoft", "lqr"}
    assert all(set(v) == {"ideal", "realistic"} for v in realistic.values())
    # the study methods and every family the fair comparison matches (by its tuning knob)
    assert set(data["studies"]["margins"]) == {"ptadp", "lpv_ref9", "esoft", "lqr", "pdlf", "lpv_of"}
    implementation = data["studies"]["implementation"]   # the reduced study: 3 knob values
    assert len(implementation["members"]) == 1 + 5 * 3 and implementation["front"]
    # its margins bisected as the quick settings ask (coarse), not at the study's own tolerances
    quick = ReportSettings().quick().implementation_margin_spec()
    assert implementation["margins"] == quick.as_dict() != MARGINS.as_dict()
    # the baselines: every family of the fair comparison
    assert [b["controller"] for b in implementation["baselines"]] == ["esoft", "lpv_ref9", "lqr", "pdlf",
                                                                      "lpv_of"]
    # the realistic runs the flight-computer section flew are read, not flown again
    assert sorted(implementation["reused_runs"]) == sorted(realistic)
    assert all(m["channels"]["roll"].keys() >= {"delay_margin_s", "gain_margin_db", "gain_reduction_margin_db"}
               for m in implementation["members"] + implementation["baselines"])


def test_the_progress_count_never_passes_its_total():
    from workbench.report.build import _Progress
    bar = _Progress(total=2, mode="off")
    for stage in ("a", "b", "c"):   # one stage more than counted
        bar(stage)
        assert bar.done <= bar.total
    bar.close()
    assert bar.done == bar.total == 3 and list(bar.timings) == ["a", "b", "c"]


def test_robustness_is_reported_beside_the_nominal_run(report):
    """Every compared method has its robustness beside the nominal run: a peak |S_i| (or the
    reason there is none), the simulated delay margin against the realistic computer's 4 ms, the
    disk margin of the linear loops, and a limit-cycle entry per surface and computer. The known
    finding on this scenario is found: PT-ADP's elevator and rudder in a 12-17 Hz limit cycle with
    the realistic computer, at the rate limit part of the time, and no limit cycle for the
    baselines. Where the realistic measurement is in a limit cycle, no bandwidth cell is a bound."""
    out, _ = report
    data = json.loads((out / "metrics.json").read_text())
    robustness = data["studies"]["robustness"]
    assert robustness["computer_delay_s"] == pytest.approx(4e-3)
    for method in ("ptadp", "lpv_ref9", "esoft", "lqr"):
        entry = robustness["methods"][method]
        for c in entry["channels"].values():
            assert c["peak_S"] is not None and c["simulated"]
            assert c["limit_cycle_ideal"] != "not flown" and c["limit_cycle_realistic"] != "not flown"
            if c["delay_margin_s"] is not None:
                assert c["delay_margin_over_computer_delay"] == pytest.approx(c["delay_margin_s"] / 4e-3)
        if method in ("lpv_ref9", "lqr"):
            assert entry["disk_margin"] is not None or entry["disk_margin_note"]
        else:
            assert entry["disk_margin"] is None
    ptadp = robustness["methods"]["ptadp"]["channels"]
    for ch in ("pitch", "yaw"):
        cycle = ptadp[ch]["limit_cycle_realistic"]
        assert cycle is not None and 12.0 < cycle["frequency_hz"] < 17.0
        assert 0.05 < cycle["fraction_at_rate_limit"] < 0.9
    for method in ("lpv_ref9", "esoft", "lqr"):
        assert all(c["limit_cycle_realistic"] is None for c in robustness["methods"][method]["channels"].values())
    # with the realistic computer: per channel and all channels at once; LQR is linear, so its
    # all-channel margin is about its least per-channel one (the bisection's tolerance, 2 % more)
    lqr = robustness["methods"]["lqr"]
    per_channel = [c["delay_margin_realistic_s"] for c in lqr["channels"].values()]
    assert all(robustness["methods"][m]["realistic_simulated"] for m in ("ptadp", "lpv_ref9", "esoft", "lqr"))
    tolerance = data["studies"]["implementation"]["margins"]["delay_tolerance_s"]
    assert abs(lqr["delay_margin_realistic_all_s"] - min(per_channel)) <= tolerance + 0.02 * min(per_channel)
    md = (out / "report.md").read_text()
    assert "## Robustness beside the nominal run" in md
    rows = [line for line in md.splitlines() if line.startswith("| ptadp (realistic computer)")]
    assert rows and any("limit cycle at" in line for line in rows)
    assert not any("| < " in line for line in rows if "limit cycle at" in line)


@pytest.mark.skipif(shutil.which("chromium") is None,
                    reason="Chromium not installed (.ci/run installs it)")
def test_no_table_cell_of_the_report_wraps_inside_a_word_at_1200_px(report, tmp_path):
    from tests.workbench.chromium_words import words_wrapped_inside

    out, _ = report
    html = (out / "report.html").read_text()
    cells, broken = words_wrapped_inside(html, tmp_path, width=1200)
    assert cells == len(re.findall(r"<t[dh][ >]", html)) > 1000   # every cell laid out
    assert broken == []


def _table_after(md: str, caption_start: str) -> list[str]:
    """The rows of the Markdown table whose caption starts with ``caption_start``."""
    block = md.split(f"*{caption_start}", 1)[1].split("\n\n", 2)[1]
    return [line for line in block.splitlines() if line.startswith("| ") and "---|" not in line]


def test_the_page_prints_never_for_a_run_that_did_not_settle_and_nothing_else(report):
    """"never" is a settling time not reached; an option that is off is "-" with its footnote,
    a linear margin without a crossing "unbounded"; no docstring and no parameter name leaks in."""
    out, result = report
    md = (out / "report.md").read_text()
    options = _table_after(md, "Option values of every run")
    assert any(r.startswith("| lpv_ref9 | pole_disk | - |") for r in options)
    assert not any("never" in r for r in options)
    metrics_rows = _table_after(md, "Metrics per method and channel")
    unsettled = sum(c["settling_time_s"][th] is None for m in result["methods"].values()
                    for c in m["channels"].values() for th in ("0.1", "0.01"))
    assert sum(r.count("| never ") for r in metrics_rows) == unsettled > 0
    margins = _table_after(md, "Linear margins, loop broken")
    assert not any("never" in r for r in margins)
    assert "Returns" not in md and "-------" not in md and "`floor`" not in md
    assert "The flight computer, validated" not in md
    assert "below 1 % of its peak" in md


def test_every_figure_has_a_caption_written_for_the_page(report):
    out, _ = report
    md = (out / "report.md").read_text()
    for name in ("mc_settling_time", "mc_accuracy", "mc_peak_moment"):
        caption = re.search(rf"!\[([^\]]*)\]\({name}\.png\)", md).group(1)
        assert caption != name.replace("_", " ") and "Monte Carlo run" in caption


def test_the_ref9_baseline_is_explained_at_its_first_figure(report):
    out, result = report
    md = (out / "report.md").read_text()
    note = md.index("**Why `lpv_ref9` at its printed parameters does not settle.**")
    assert note < md.index("(fig03_roll_angle.png)")                 # before its first figure
    text = md[note:md.index("\n", note)]
    matched = result["studies"]["comparison"]["matched"]["lpv_ref9"]
    assert f"W_e = {fmt(matched['value'])} N m/rad only" in text     # the member it points to
    assert "*Fair comparison*" in text and "`lpv_ref9_matched`" in text


def test_the_linear_controllers_bandwidth_grid_starts_below_their_linear_estimate(report):
    """lpv_ref9's linear omega_B is 2-3 rad/s: its measured grid reaches below it, so no cell of its
    measured omega_B is the bound "< lowest line"."""
    out, result = report
    for method in ("lpv_ref9", "lqr"):
        entry = result["studies"]["bandwidth"][method]
        for point, linear in zip(entry["points"], entry["linear"]):
            lowest = point["spec"]["frequency_min_rad_s"]
            assert all(lowest < linear[ch]["omega_B_rad_s"] for ch in ("roll", "pitch", "yaw"))
    md = (out / "report.md").read_text()
    rows = [r for r in _table_after(md, "'limit cycle at F Hz': not measurable")
            if r.startswith("| lpv_ref9 |")]
    assert rows and not any("| < " in r for r in rows)
