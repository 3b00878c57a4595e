"""Reliability: every bad input is one clear error, no silent NaN, physical-limit guards.

The table below holds bad inputs across configuration files, command-line
arguments (``simulate``, ``lpv``, ``study``, the report) and Python entry
points. Each must end as ONE :class:`~safeio.errors.WorkbenchError` whose
message names the field: in-process through ``workbench.cli.main`` (exit
status 2, one ``error:`` line on stderr, nothing on stdout, no traceback) or,
for the API, as the raised exception. A few cases go through a real
subprocess. Every case fails before a simulation starts, except the
divergence and guard cases, which run under 0.2 s of simulated time.
"""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from analysis.study import make_study, run_study
from analysis.study.definition import load_study
from lpv.gridded import load_npz
from hmv.registry import make_controller
from nonlinear.result import SimResult
from nonlinear.controllers.pd import PD
from nonlinear.simulator import simulate
from nonlinear.vehicle import DEG, VehicleModel
from workbench import cli
from nonlinear.scenario import build_scenario
from workbench.config import read_toml
from safeio.errors import ConfigError, DivergenceError, GuardWarning, WorkbenchError
from safeio.output_folder import MANIFEST
from workbench.report import __main__ as report_cli
from workbench.report.output import REPORT_FILES, atomic_folder, check_target
from tests.hang_guard import no_hang

ROOT = Path(__file__).resolve().parents[2]
NOMINAL = VehicleModel()
SHORT = build_scenario("paper", duration_s=0.2)


def load_edited_study(**base_changes):
    """load_study on a study.json whose base scenario was edited by hand."""
    import json
    import tempfile

    from analysis.study import load_study, make_study
    study = make_study(SHORT, ["pd"], runs=1, seed=1)
    data = {"digest": study.digest, "study": study.to_dict()}
    data["study"]["base"].update(base_changes)
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        (folder / "study.json").write_text(json.dumps(data))
        return load_study(folder)


@dataclass(frozen=True)
class Bad:
    """One bad input: where it enters, what is given, the field the message must name.

    ``args`` is the argv of ``python -m workbench`` (``entry="cli"``) or of
    ``python -m workbench.report`` (``entry="report"``), where ``{cfg}`` is a file
    holding ``config``, ``{dir}`` an existing non-empty folder and ``{file}`` an
    existing file; or a callable (``entry="api"``).
    """

    entry: str
    args: object
    field: str
    rule: str
    config: str | None = None


def cfg(text, field, rule, *extra):
    """A ``simulate --config`` case."""
    return Bad("cli", ["simulate", "--config", "{cfg}", *extra], field, rule, text)


def report_cfg(text, field, rule):
    return Bad("report", ["paper", "--quick", "--out", "{new}", "--config", "{cfg}"], field, rule, text)


CASES = [
    # --- configuration files: form ---------------------------------------------------------
    pytest.param(cfg("", "config", "empty"), id="file-empty"),
    pytest.param(cfg("  \n\n", "config", "empty"), id="file-blank"),
    pytest.param(cfg("[scenario\n", "config", "not valid TOML"), id="file-not-toml"),
    pytest.param(cfg("scenario = 3\n", "scenario", "must be a TOML table"), id="table-not-a-table"),
    pytest.param(Bad("cli", ["simulate", "--config", "missing.toml"], "config", "file not found"), id="file-missing"),
    pytest.param(Bad("cli", ["simulate", "--config", "{dir}"], "config", "not a directory"), id="file-is-a-folder"),
    # --- configuration files: unknown keys (with a close match) ---------------------------
    pytest.param(cfg("[scenaro]\nx = 1\n", "config table", "did you mean 'scenario'"), id="unknown-table"),
    pytest.param(cfg("[scenario]\nduraton_s = 3\n", "scenario.duraton_s", "did you mean 'duration_s'"),
                 id="unknown-scenario-key"),
    pytest.param(cfg("[scenario.vehicle]\nmachh = 8.0\n", "scenario.vehicle.machh", "did you mean 'mach'"),
                 id="unknown-vehicle-key"),
    pytest.param(cfg("[scenario.guards]\nalfa = 'stop'\n", "scenario.guards.alfa", "did you mean 'alpha'"),
                 id="unknown-guard-key"),
    pytest.param(cfg("[controllers.pd]\nkp = 1.0\n", "controllers.pd.kp", "did you mean 'k_p'"),
                 id="unknown-controller-parameter"),
    pytest.param(cfg("[controllers.ptadp]\nTc = 1.0\n", "controllers.ptadp.Tc", "did you mean 'T_c'"),
                 id="unknown-parameter-of-another-controller"),
    pytest.param(cfg("[controllers.pdd]\nk_p = 1.0\n", "controllers", "did you mean 'pd'"), id="unknown-controller"),
    pytest.param(cfg("[scenario]\nbase = 'papr'\n", "scenario", "did you mean 'paper'"), id="unknown-base"),
    # --- configuration files: types, NaN, inf, ranges --------------------------------------
    pytest.param(cfg("[scenario]\nduration_s = nan\n", "scenario.duration_s", "finite"), id="nan"),
    pytest.param(cfg("[scenario]\ndt_s = inf\n", "scenario.dt_s", "finite"), id="inf"),
    pytest.param(cfg("[scenario.mismatch]\ninertia = -inf\n", "scenario.mismatch.inertia", "finite"), id="minus-inf"),
    pytest.param(cfg("[scenario]\nduration_s = true\n", "scenario.duration_s", "number"), id="bool-for-number"),
    pytest.param(cfg("[scenario]\nduration_s = '20'\n", "scenario.duration_s", "number"), id="string-for-number"),
    pytest.param(cfg("[scenario]\ninitial_rates_deg_s = [0, true, 0]\n", "scenario.initial_rates_deg_s",
                     "every entry must be a number"), id="bool-in-list"),
    pytest.param(cfg("[scenario]\nbase = 3\n", "scenario.base", "scenario name"), id="base-not-a-name"),
    pytest.param(cfg("[scenario]\nduration_s = -1.0\n", "scenario.duration_s", "must be in (0, 3600]"), id="negative"),
    pytest.param(cfg("[scenario.reference]\nsweep_end_deg = 90.0\n", "scenario.reference.sweep_end_deg",
                     "must be in [0, 60]"), id="sweep-command-out-of-range"),
    pytest.param(cfg("[scenario]\ninitial_attitude_deg = [0.0, 10.0]\n", "scenario.initial_attitude_deg",
                     "list of 3 numbers"), id="list-too-short"),
    pytest.param(cfg("[scenario]\ninitial_attitude_deg = [0, 10, 0, 1]\n", "scenario.initial_attitude_deg",
                     "list of 3 numbers"), id="list-too-long"),
    pytest.param(cfg("[scenario.guards]\nalpha = 'loud'\n", "scenario.guards.alpha", "'off', 'warn' or 'stop'"),
                 id="guard-action"),
    pytest.param(cfg("[scenario.guards]\nrates_limit_deg_s = 0.0\n", "scenario.guards.rates_limit_deg_s",
                     "must be in (0, 10000]"), id="guard-limit"),
    pytest.param(cfg("[controllers.pd]\nk_p = -1.0\n", "pd.k_p", "must be in [0, 10000]"), id="controller-range"),
    pytest.param(cfg("[controllers.pd]\nk_d = nan\n", "pd.k_d", "finite"), id="controller-nan"),
    pytest.param(cfg("[controllers]\npd = 3\n", "controllers.pd", "table of parameters"), id="controller-not-a-table"),
    # --- configuration files: contradictory settings ---------------------------------------
    pytest.param(cfg("[controllers.ptadp]\nT_c = 1.5\nk = 2.0\n", "ptadp.k", "pi / T_c", "--controller", "ptadp"),
                 id="ptadp-k-below-pi-over-Tc"),
    pytest.param(cfg("[scenario]\nduration_s = 0.001\ndt_s = 0.002\n", "scenario.dt_s", "<= duration_s"),
                 id="step-longer-than-run"),
    pytest.param(cfg("[scenario]\ninitial_attitude_deg = [0.0, 89.0, 0.0]\n", "scenario.initial_attitude_deg",
                     "pitch_limit_deg"), id="initial-pitch-beyond-gimbal-guard"),
    pytest.param(cfg("[scenario.vehicle]\nJ0 = [10.0, 50.0, 200.0]\n", "scenario.vehicle.J0", "triangle"),
                 id="inertia-not-physical"),
    # --- command-line arguments ----------------------------------------------------------
    pytest.param(Bad("cli", [], "python -m workbench", "required: command"), id="no-command"),
    pytest.param(Bad("cli", ["simulate", "--bogus"], "python -m workbench", "unrecognized arguments"),
                 id="unknown-option"),
    pytest.param(Bad("cli", ["simulate", "--controller", "pdd"], "controller", "did you mean 'pd'"),
                 id="unknown-controller-arg"),
    pytest.param(Bad("cli", ["simulate", "--scenario", "papr"], "scenario", "did you mean 'paper'"),
                 id="unknown-scenario-arg"),
    pytest.param(Bad("cli", ["simulate", "--out", "{file}"], "--out", "--force"), id="out-exists"),
    pytest.param(Bad("cli", ["simulate", "--out", "{dir}", "--force"], "--out", "is a directory"), id="out-is-a-folder"),
    pytest.param(Bad("cli", ["lpv", "design", "--regions", "0"], "n_regions", "[1, 50]"), id="lpv-regions"),
    pytest.param(Bad("cli", ["lpv", "design", "--sweep-range", "25", "5"], "sweep_range_deg", "start < end"),
                 id="lpv-sweep-range-reversed"),
    pytest.param(Bad("cli", ["lpv", "design", "--eps", "nan"], "epsilon", "finite"), id="lpv-eps-nan"),
    pytest.param(Bad("cli", ["lpv", "margins", "--sweep-grid", "0"], "--sweep-grid", "[1, 200]"), id="lpv-grid"),
    pytest.param(Bad("cli", ["study", "montecarlo", "--runs", "0"], "runs", "[1, 1000000]"), id="study-runs"),
    # --- sizes, nesting and types: a stated limit, never a hang, a crash or a huge allocation -----
    pytest.param(cfg("a = " + "[" * 100_000 + "]" * 100_000, "config", "nests its values too deeply"),
                 id="toml-nested-100000-deep"),
    pytest.param(cfg("[scenario]\nduration_s = " + "9" * 5000, "config", "cannot be read"), id="toml-5000-digits"),
    pytest.param(cfg("[scenario]\n" + "[scenario.reference]\n" * 1 + "x = [[[[[[[[[1]]]]]]]]]", "config",
                     "at most 8"), id="toml-lists-too-deep"),
    pytest.param(cfg("[scenario]\ninitial_attitude_deg = [1e300, 10.15, 0.0]\n", "scenario.initial_attitude_deg",
                     "every entry must be in [-180, 180]"), id="initial-roll-1e300"),
    pytest.param(cfg("[scenario.vehicle]\nd_freq = [1e300, 1.0, 1.0]\n", "scenario.vehicle.d_freq",
                     "every entry must be in [0, 1000]"), id="disturbance-frequency-1e300"),
    pytest.param(cfg("[scenario.reference]\nfrequency_rad_s = [0.0, 5e3, 0.0]\n", "scenario.reference.frequency_rad_s",
                     "every entry must be in [0, 1000]"), id="command-frequency-huge"),
    # every value in range: learning rates of 1e4 with no leakage, large synchronisation gains and
    # initial weights of 1e3 make the actor weights overflow to inf at 0.09 s (10 ms steps)
    pytest.param(cfg("[scenario]\nduration_s = 0.2\ndt_s = 0.01\n[controllers.ptadp]\nT_c = 0.1\n"
                     "A1 = 1e4\nA2 = 1e4\nw_a = 0.0\nw_c = 0.0\np_a = 1e3\np_c = 1e3\nW_a0 = 1e3\nW_c0 = 1e3\n",
                     "simulation stopped", "sig.W_a_norm is not finite", "--controller", "ptadp", "--json"),
                 id="logged-signal-overflows-to-inf"),
    pytest.param(Bad("cli", ["study", "montecarlo", "--runs", "1000000000"], "runs", "[1, 1000000]"),
                 id="study-runs-huge"),
    pytest.param(Bad("cli", ["study", "sweep", "--param", "mismatch.inertia=0.9:1.1:1000000000"], "mismatch.inertia",
                     "[1, 10000]"), id="study-grid-huge"),
    pytest.param(Bad("cli", ["study", "sweep", "--param", "mismatch.inertia=0.9:1.1:1000", "--param",
                             "mismatch.Cm_alpha=0.9:1.1:1000", "--runs", "2"], "runs", "= 2000000 runs"),
                 id="study-grid-product-huge"),
    pytest.param(Bad("cli", ["study", "montecarlo", "--runs", "2", "--workers", "1000"], "workers", "cores"),
                 id="study-workers-1000"),
    pytest.param(Bad("cli", ["study", "montecarlo", "--runs", "2", "--log-every", str(10 ** 30)], "log_every",
                     "the run's steps"), id="study-log-every-huge"),
    pytest.param(Bad("cli", ["study", "montecarlo", "--runs", "2", "--scheduler", "foo"], "scheduler",
                     "tcp://HOST:PORT"), id="study-scheduler-word"),
    pytest.param(Bad("cli", ["study", "montecarlo", "--runs", "2", "--scheduler", "tcp://"], "scheduler",
                     "tcp://HOST:PORT"), id="study-scheduler-no-host"),
    pytest.param(Bad("cli", ["study", "montecarlo", "--runs", "2", "--scheduler", "http://127.0.0.1:8786"],
                     "scheduler", "tcp://HOST:PORT"), id="study-scheduler-http"),
    pytest.param(Bad("cli", ["study", "montecarlo", "--config", "{cfg}"], "controllers", "list of controller names",
                     "[study]\ncontrollers = 5\n"), id="study-toml-controllers-number"),
    pytest.param(Bad("cli", ["study", "montecarlo", "--config", "{cfg}"], "metrics", "list of metric name patterns",
                     "[study]\nmetrics = 5\n"), id="study-toml-metrics-number"),
    pytest.param(Bad("cli", ["study", "sweep", "--param", "mismatch.inertai=1,2"], "mismatch field",
                     "did you mean 'inertia'"), id="study-unknown-parameter"),
    pytest.param(Bad("cli", ["study", "montecarlo", "--dist", "mismatch.inertia=uniform:2:1"], "mismatch.inertia",
                     "LO must be <= HI"), id="study-distribution-reversed"),
    pytest.param(Bad("cli", ["study", "montecarlo", "--duration", "nan"], "scenario.duration_s", "finite"),
                 id="study-duration-nan"),
    # --- report ----------------------------------------------------------------------------
    pytest.param(report_cfg("[report]\nmethods = ['pdd']\n", "report.methods", "unknown controller"),
                 id="report-unknown-method"),
    pytest.param(report_cfg("[report]\nlemma1_points = true\n", "report.lemma1_points", "number"),
                 id="report-bool-for-number"),
    pytest.param(report_cfg("[report]\nT_c_grid_s = []\n", "report.T_c_grid_s", "non-empty"), id="report-empty-grid"),
    pytest.param(report_cfg("[report]\nseeds = 3\n", "report.seeds", "did you mean 'seed'"), id="report-unknown-key"),
    pytest.param(report_cfg("[report]\nmethods = ['esoft']\n", "report.methods", "must include 'ptadp'"),
                 id="report-without-the-papers-method"),
    pytest.param(Bad("report", ["paper", "--out", "{dir}"], "--out", "the workbench did not write (notes.txt)"),
                 id="report-out-not-a-report"),
    pytest.param(Bad("report", ["paper", "--out", "{file}", "--force"], "--out", "is a file"), id="report-out-file"),
    pytest.param(Bad("report", ["papr"], "python -m workbench.report", "invalid choice"), id="report-unknown"),
    # --- Python entry points -----------------------------------------------------------
    pytest.param(Bad("api", lambda: build_scenario(3), "scenario", "scenario name"), id="api-base-type"),
    pytest.param(Bad("api", lambda: build_scenario("paper", reference=5), "scenario.reference", "dictionary"),
                 id="api-nested-not-a-table"),
    pytest.param(Bad("api", lambda: build_scenario("paper", guards={"rates": True}), "scenario.guards.rates",
                     "'off', 'warn' or 'stop'"), id="api-guard-bool"),
    pytest.param(Bad("api", lambda: build_scenario("paper", initial_attitude_deg="level"),
                     "scenario.initial_attitude_deg", "list of 3 numbers"), id="api-string-for-list"),
    # an in-range inertia factor whose total the default wings alone exceed (a fuselage inertia < 0)
    pytest.param(Bad("api", lambda: build_scenario("paper", mismatch={"inertia": 0.2}), "scenario.mismatch",
                     "invalid plant"), id="api-mismatch-breaks-the-plant"),
    pytest.param(Bad("api", lambda: simulate(build_scenario("paper", dt_s=1e-9), make_controller("pd", NOMINAL)),
                     "log_every", "GiB"), id="api-log-too-large"),
    pytest.param(Bad("api", lambda: NOMINAL.replace(mach=2.0), "vehicle.mach", "must be in [4, 24]"),
                 id="api-vehicle-replace"),
    pytest.param(Bad("api", lambda: SHORT.replace(duration=1.0), "scenario.duration", "did you mean 'duration_s'"),
                 id="api-scenario-replace"),
    pytest.param(Bad("api", lambda: make_controller("pd", NOMINAL, kp=1.0), "pd.kp", "did you mean 'k_p'"),
                 id="api-unknown-kwarg"),
    pytest.param(Bad("api", lambda: make_controller("esoft", NOMINAL, tau=2.0), "esoft.tau", "(0, 1]"),
                 id="api-esoft-exponent"),
    pytest.param(Bad("api", lambda: make_controller("ptadp", NOMINAL, T_c=0.0), "ptadp.T_c",
                     "must be in [0.01, 1000]"),
                 id="api-ptadp-Tc"),
    pytest.param(Bad("api", lambda: make_controller("pdd", NOMINAL), "controller", "did you mean 'pd'"),
                 id="api-unknown-controller"),
    pytest.param(Bad("api", lambda: simulate(None, make_controller("pd", NOMINAL)), "scenario", "Scenario"),
                 id="api-simulate-no-scenario"),
    pytest.param(Bad("api", lambda: simulate(SHORT, "pd"), "controller", "make_controller"),
                 id="api-simulate-name-not-controller"),
    pytest.param(Bad("api", lambda: simulate(SHORT, make_controller("pd", NOMINAL), log_every=0), "log_every",
                     ">= 1"), id="api-log-every"),
    pytest.param(Bad("api", lambda: simulate(SHORT, make_controller("pd", NOMINAL), hold="no"), "hold", "True"),
                 id="api-hold-not-bool"),
    pytest.param(Bad("api", lambda: read_toml(ROOT), "config", "not a directory"), id="api-read-folder"),
    pytest.param(Bad("api", lambda: make_controller("pd", NOMINAL, feedback_linearisation="no"),
                     "pd.feedback_linearisation", "True or False"), id="api-pd-switch-string"),
    pytest.param(Bad("api", lambda: load_edited_study(duration_s=-1.0), "study.base.duration_s", "must be in (0, 3600]"),
                 id="api-load-study-edited-by-hand"),
    pytest.param(Bad("api", lambda: make_controller("pd", None), "pd.nominal", "VehicleModel"),
                 id="api-nominal-not-a-vehicle"),
    pytest.param(Bad("api", lambda: make_controller(["pd"], NOMINAL), "controller", "registry name"),
                 id="api-controller-name-a-list"),
    pytest.param(Bad("api", lambda: make_study(SHORT, ["pd"], distributions=[1]), "distributions", "table"),
                 id="api-study-distributions-a-list"),
    pytest.param(Bad("api", lambda: run_study(make_study(SHORT, ["pd"], seed=1), backend="serial", out=123), "out",
                     "folder path"), id="api-study-out-a-number"),
]


@pytest.fixture
def places(tmp_path):
    folder = tmp_path / "folder"
    folder.mkdir()
    (folder / "notes.txt").write_text("not a report\n")
    existing = tmp_path / "existing.npz"
    existing.write_bytes(b"previous run")
    return {"{dir}": str(folder), "{file}": str(existing), "{new}": str(tmp_path / "new_report")}


def assert_one_error_line(rc, out, err, field, rule):
    assert rc == 2, err
    assert out == ""
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert field in lines[0] and rule in lines[0], lines[0]


def test_the_table_has_at_least_30_cases_across_configs_cli_and_api():
    entries = [c.values[0].entry for c in CASES]
    assert len(entries) >= 30
    assert entries.count("cli") >= 20 and entries.count("api") >= 10 and entries.count("report") >= 5


@pytest.mark.parametrize("case", CASES)
def test_bad_input_is_one_error_naming_the_field(case, tmp_path, places, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    if case.entry == "api":
        with pytest.raises(WorkbenchError) as info:
            case.args()
        text = str(info.value)
        assert isinstance(info.value, ConfigError) and "\n" not in text
        assert info.value.field == case.field or info.value.field.startswith(case.field), text
        assert case.rule in text
        return
    if case.config is not None:
        (tmp_path / "bad.toml").write_text(case.config, encoding="utf-8")
    subs = {**places, "{cfg}": str(tmp_path / "bad.toml")}
    argv = [subs.get(a, a) for a in case.args]
    entry = cli.main if case.entry == "cli" else report_cli.main
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    rc = entry(argv)
    out, err = capsys.readouterr()
    assert_one_error_line(rc, out, err, case.field, case.rule)
    # a rejected command leaves every file as it was, and writes nothing new
    after = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    assert after == before


def test_lpv_controller_rejects_a_sweep_command_outside_its_design_range():
    scenario = build_scenario("paper", duration_s=0.05, reference={"sweep_end_deg": 30.0})
    controller = make_controller("lpv_ref9", scenario.vehicle)
    with pytest.raises(ConfigError) as info:
        simulate(scenario, controller)
    assert info.value.field == "scenario.reference.sweep_end_deg" and "[5, 25] deg" in str(info.value)


# --- divergence: non-finite values and the gimbal-lock guard, through the CLI ------------------
def pd_gain_beyond_its_range(monkeypatch):
    """Fly PD with k_p = 1e308, set below the parameter validation (its parameters rebuilt by
    pydantic's unvalidated ``model_construct`` as it packs them).

    The ranges (k_p <= 1e4, k_d <= 1e3, bounded states and scenario values) make a moment command
    that overflows while the state is still finite unreachable from input; the simulator's check of
    the controller output stays as a defence (a user's own controller, a future parameter), so it
    is reached here, through the whole command line, below the validation layer.
    """
    pack = PD.pack

    def pack_with_the_gain(self):
        self.params = type(self.params).model_construct(**{**self.params.model_dump(), "k_p": 1e308})
        return pack(self)

    monkeypatch.setattr(PD, "pack", pack_with_the_gain)


@pytest.mark.parametrize("config, signal, below_validation", [
    # a gain beyond the range overflows the moment command to inf at the first step
    ("[scenario]\nduration_s = 0.1\n", "u_x is not finite (controller output)", pd_gain_beyond_its_range),
    # in range: a 500 Hz actuator on 10 ms RK4 steps (omega dt = 31, beyond RK4's stability
    # interval) grows its deflection by about 4e4 per step until the state is not finite
    ("[scenario]\nduration_s = 1.0\ndt_s = 0.01\n[scenario.vehicle]\nactuator_freq_hz = 500.0\n"
     "[controllers.pd]\nk_p = 1e4\nk_d = 1e3\n", "gamma became non-finite", None),
    # no control, a pure pitch rate of 150 deg/s: phi reaches the 85 deg guard at 0.499 s
    ("[scenario]\nduration_s = 1.0\ninitial_rates_deg_s = [0.0, 150.0, 0.0]\n[scenario.reference]\n"
     "sweep_end_deg = 10.0\n[scenario.vehicle]\naerodynamics = false\ngravity_moment = false\n"
     "disturbance = false\n[controllers.pd]\nk_p = 0.0\nk_d = 0.0\nfeedback_linearisation = false\n", "phi",
     None),
], ids=["overflow-to-inf", "unstable-integration-in-range", "gimbal-lock"])
def test_a_diverging_run_is_one_line_naming_the_time_the_signal_and_the_state(
        config, signal, below_validation, tmp_path, capsys, monkeypatch):
    if below_validation is not None:
        below_validation(monkeypatch)
    path = tmp_path / "run.toml"
    path.write_text(config)
    rc = cli.main(["simulate", "--config", str(path), "--out", str(tmp_path / "run.npz")])
    out, err = capsys.readouterr()
    assert_one_error_line(rc, out, err, signal, "simulation stopped at t = ")
    assert "last finite state: gamma=" in err
    assert not (tmp_path / "run.npz").exists()  # nothing written for a failed run


def test_controller_check_scenario_hook_rejects_before_the_run():
    controller = make_controller("pd", NOMINAL)  # the PD loop is compiled already: no new class

    def check_scenario(scenario):
        if scenario.reference.sweep_end_deg > 15.0:
            raise ConfigError("scenario.reference.sweep_end_deg", "must be <= 15 deg for this controller",
                              scenario.reference.sweep_end_deg)

    controller.check_scenario = check_scenario
    with pytest.raises(ConfigError, match="sweep_end_deg: must be <= 15 deg"):
        simulate(SHORT, controller)
    assert simulate(SHORT.replace(reference={"sweep_end_deg": 12.0}), controller).t[-1] == pytest.approx(0.2)


# --- physical-limit guards ----------------------------------------------------------------------
LARGE = build_scenario("large_error", duration_s=1.5)  # a 30 deg command: alpha exceeds 12 deg near 0.56 s


def pd_on(scenario):
    return make_controller("pd", scenario.vehicle)


def run_quietly(scenario, **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = simulate(scenario, pd_on(scenario), **kw)
    return result, [w.message for w in caught if issubclass(w.category, GuardWarning)]


def test_alpha_guard_warns_by_default_with_what_the_log_shows():
    result, caught = run_quietly(LARGE)
    alpha = np.degrees(result["alpha"])
    outside = (alpha < 0.0) | (alpha > 12.0)
    assert outside.any() and not outside[0]
    info = result.meta["guards"]["alpha"]
    first = np.argmax(outside)
    assert info["first_time_s"] == pytest.approx(result.t[first], abs=1e-12)
    assert info["first_value"] == pytest.approx(alpha[first], rel=1e-12)
    assert info["worst_value"] == pytest.approx(alpha[outside].max(), rel=1e-12)
    assert info["duration_s"] == pytest.approx(outside.sum() * LARGE.dt_s, abs=1e-9)
    # the aux flag of the log agrees
    np.testing.assert_array_equal(result["alpha_valid"] == 0.0, outside)
    assert len(caught) == 1 and caught[0].guard == "alpha"
    assert f"t = {info['first_time_s']:.4f} s" in str(caught[0]) and "[0, 12] deg" in str(caught[0])


def test_guards_check_every_step_even_when_the_log_is_sparse():
    full, _ = run_quietly(LARGE)
    sparse, _ = run_quietly(LARGE, log_every=7)
    assert sparse.meta["guards"]["alpha"] == full.meta["guards"]["alpha"]


def test_guards_never_change_the_trajectory():
    warned, _ = run_quietly(LARGE.replace(guards={"rates": "warn", "attitude": "warn", "attitude_limit_deg": 20.0}))
    silent, caught = run_quietly(LARGE.replace(guards={"alpha": "off"}))
    assert caught == [] and silent.meta["guards"] == {}
    assert set(warned.meta["guards"]) == {"alpha", "attitude"}  # rates stay below 200 deg/s
    for name in warned.names:
        np.testing.assert_array_equal(warned[name], silent[name], err_msg=name)


def test_alpha_stop_ends_the_run_at_the_first_crossing():
    full, _ = run_quietly(LARGE)
    first = full.meta["guards"]["alpha"]["first_time_s"]
    with pytest.raises(DivergenceError) as info:
        simulate(LARGE.replace(guards={"alpha": "stop"}), pd_on(LARGE))
    err = info.value
    assert err.signal == "alpha" and err.time_s == pytest.approx(first, abs=1e-12)
    k = int(round(first / LARGE.dt_s))
    assert err.last_state["phi"] == full["phi"][k] and err.last_state["q"] == full["q"][k]
    assert "scenario.guards.alpha = 'stop'" in str(err)


@pytest.mark.parametrize("guards, limit_deg, index", [
    ({"rates": "stop", "rates_limit_deg_s": 10.0}, 10.0, ("p", "q", "r")),
    ({"attitude": "stop", "attitude_limit_deg": 20.0}, 20.0, ("gamma", "phi", "psi")),
])
def test_rate_and_attitude_stops_name_the_component_that_crossed(guards, limit_deg, index):
    full, _ = run_quietly(LARGE)
    values = np.abs(full.vector(*index))
    limit = limit_deg * DEG
    k = int(np.argmax(values.max(axis=1) > limit))
    assert k > 0
    with pytest.raises(DivergenceError) as info:
        simulate(LARGE.replace(guards=guards), pd_on(LARGE))
    assert info.value.time_s == pytest.approx(full.t[k], abs=1e-12)
    assert info.value.signal == index[int(np.argmax(values[k]))]


def test_guard_warnings_print_one_line_each_in_the_cli(tmp_path, capsys):
    path = tmp_path / "large.toml"
    path.write_text("[scenario]\nbase = 'large_error'\nduration_s = 6.0\n")
    assert cli.main(["simulate", "--config", str(path)]) == 0
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("warning: alpha left the aerodynamic fits' validity range")
    assert "large_error / pd" in out


# --- files ------------------------------------------------------------------------------------
def test_a_failed_save_leaves_the_previous_file_and_no_temporary(tmp_path, monkeypatch):
    result = simulate(SHORT, pd_on(SHORT))
    target = tmp_path / "run.npz"
    result.save(target)
    before = target.read_bytes()

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez_compressed", interrupted)
    with pytest.raises(KeyboardInterrupt):
        result.save(target)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.npz"]
    monkeypatch.undo()
    np.testing.assert_array_equal(SimResult.load(target)["phi"], result["phi"])


# --- the report's folder: only the workbench's own files are ever replaced ---------------------
def stub_report(out, data, *, quick=False, force=False, progress=None):
    """The report's folder handling with the runs left out: the real check, then the real writer."""
    check_target(out, force=force)
    with atomic_folder(Path(out), force=force) as tmp:
        for name in REPORT_FILES:
            (tmp / name).write_text(f"new {name}\n")
        (tmp / "fig03_roll_angle.png").write_bytes(b"\x89PNG new")
    return {"claims": [], "wall_time_s": 0.0}


def user_folder(folder: Path, *, own_metrics: bool = False) -> dict:
    """A user's file, folder and (``own_metrics``) own metrics.json in ``folder``: path -> bytes."""
    (folder / "results").mkdir(parents=True)
    (folder / "notes.txt").write_bytes(b"two years of notes\n")
    (folder / "results" / "run1.csv").write_bytes(b"t,phi\n0,1\n")
    if own_metrics:
        (folder / "metrics.json").write_bytes(b'{"mine": true}\n')
    return {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def report_in(folder: Path, *extra) -> tuple[int, str, str]:
    """Run the report command (stubbed build) into ``folder``; (exit status, stdout, stderr)."""
    return report_cli.main(["paper", "--out", str(folder), *extra])


@pytest.fixture
def stubbed_report(monkeypatch):
    monkeypatch.setattr("workbench.report.build.build_paper_report", stub_report)


FOREIGN_FOLDERS = [
    # (what U holds, --force?, the one line's rule)
    pytest.param(True, [], "did not write (metrics.json, notes.txt, results/); use --force",
                 id="the-data-loss-case-a-foreign-metrics-json"),
    pytest.param(False, [], "did not write (notes.txt, results/); use --force", id="user-files"),
    pytest.param(True, ["--force"], "holds metrics.json, not written by the workbench, where it "
                 "would write its own; it is never replaced, even with --force",
                 id="forced-onto-a-file-of-the-same-name"),
]


@pytest.mark.parametrize("own_metrics, extra, rule", FOREIGN_FOLDERS)
def test_the_report_refuses_a_folder_holding_foreign_files_and_changes_nothing(
        own_metrics, extra, rule, tmp_path, stubbed_report, capsys):
    folder = tmp_path / "U"
    before = user_folder(folder, own_metrics=own_metrics)
    rc = report_in(folder, *extra)
    out, err = capsys.readouterr()
    assert_one_error_line(rc, out, err, "--out", rule)
    assert {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()} == before


def test_the_report_with_force_writes_beside_the_users_files_and_replaces_only_its_own(
        tmp_path, stubbed_report, capsys):
    folder = tmp_path / "U"
    before = user_folder(folder)
    assert report_in(folder, "--force") == 0
    assert report_in(folder, "--force") == 0      # the second time, over its own files
    capsys.readouterr()
    after = {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()}
    assert {p: after[p] for p in before} == before          # the user's files, byte-identical
    assert (folder / "metrics.json").read_text() == "new metrics.json\n"
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        [MANIFEST, *REPORT_FILES, "fig03_roll_angle.png", "notes.txt", "results"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["U"]   # no temporary left


def test_a_folder_the_workbench_wrote_is_replaced_without_force(tmp_path, stubbed_report, capsys):
    folder = tmp_path / "U"
    assert report_in(folder) == 0
    (folder / "report.md").unlink()                    # a file of its own, deleted by the user
    assert report_in(folder) == 0
    capsys.readouterr()
    assert (folder / "report.md").read_text() == "new report.md\n"


@pytest.mark.parametrize("tamper, rule", [
    (lambda f: (f / "report.md").write_text("my edits\n"), "did not write (report.md)"),
    (lambda f: (f / "results").mkdir(), "did not write (results/)"),
    (lambda f: (f / MANIFEST).write_text((f / MANIFEST).read_text().replace('"sha256": "', '"sha256": "0', 1)[:-1]),
     f"did not write ({MANIFEST}"),
], ids=["listed-file-changed-since", "new-folder", "manifest-edited"])
def test_a_tampered_report_folder_is_refused(tamper, rule, tmp_path, stubbed_report, capsys):
    folder = tmp_path / "U"
    assert report_in(folder) == 0
    capsys.readouterr()
    tamper(folder)
    before = {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()}
    rc = report_in(folder)
    out, err = capsys.readouterr()
    assert_one_error_line(rc, out, err, "--out", rule)
    assert {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()} == before


# --- readers: only regular files are read, and nothing blocks -----------------------------------
def _fifo_at(path: Path) -> Path:
    os.mkfifo(path)
    return path


def _link_at(path: Path, device: str) -> Path:
    path.symlink_to(device)
    return path


NOT_A_FILE = [
    pytest.param(_fifo_at, "is a named pipe (FIFO)", id="fifo"),
    pytest.param(lambda path: _link_at(path, "/dev/zero"), "is a device", id="dev-zero"),
    pytest.param(lambda path: _link_at(path, "/dev/urandom"), "is a device", id="dev-urandom"),
]


def _study_folder(make):
    def read(folder: Path):
        make(folder / "study.json")
        return load_study(folder)
    return read


READERS = [
    pytest.param(lambda folder, make: read_toml(make(folder / "run.toml")), "config", id="config-toml"),
    pytest.param(lambda folder, make: SimResult.load(make(folder / "run.npz")), "path",
                 id="saved-run-npz"),
    pytest.param(lambda folder, make: _study_folder(make)(folder), "out", id="study-json"),
    pytest.param(lambda folder, make: load_npz(make(folder / "system.npz")), "--system",
                 id="lpv-system-npz"),
]


@pytest.mark.parametrize("make, rule", NOT_A_FILE)
@pytest.mark.parametrize("read, field", READERS)
def test_every_reader_refuses_what_is_not_a_regular_file_without_blocking(
        read, field, make, rule, tmp_path):
    with no_hang(), pytest.raises(ConfigError) as caught:
        read(tmp_path, make)
    assert caught.value.field == field and rule in str(caught.value)
    assert "\n" not in str(caught.value)


@pytest.mark.parametrize("make, rule", NOT_A_FILE)
def test_the_cli_refuses_a_pipe_or_device_as_its_config_in_one_line(make, rule, tmp_path, capsys):
    path = make(tmp_path / "run.toml")
    with no_hang():
        rc = cli.main(["simulate", "--config", str(path)])
    out, err = capsys.readouterr()
    assert_one_error_line(rc, out, err, "config", rule)


# --- real subprocesses: what a user sees ---------------------------------------------------------
def run(*args, cwd):
    return subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True, timeout=120)


def test_subprocess_bad_config_and_report_target_are_one_line(tmp_path):
    (tmp_path / "empty.toml").write_text("")
    proc = run("-m", "workbench", "simulate", "--config", "empty.toml", cwd=tmp_path)
    assert_one_error_line(proc.returncode, proc.stdout, proc.stderr, "config", "empty")
    (tmp_path / "a_file").write_text("x")
    proc = run("-m", "workbench.report", "paper", "--out", "a_file", cwd=tmp_path)
    assert_one_error_line(proc.returncode, proc.stdout, proc.stderr, "--out", "is a file")
    assert (tmp_path / "a_file").read_text() == "x"


@pytest.mark.parametrize("argv", [["--debug", "simulate", "--controller", "pdd"],
                                  ["simulate", "--controller", "pdd", "--debug"]], ids=["before", "after"])
def test_subprocess_debug_shows_the_traceback(argv, tmp_path):
    proc = run("-m", "workbench", *argv, cwd=tmp_path)
    assert proc.returncode != 0 and "Traceback" in proc.stderr and "ConfigError" in proc.stderr
    assert "did you mean 'pd'" in proc.stderr
