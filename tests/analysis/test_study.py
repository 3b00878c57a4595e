"""Robustness studies: laws, validation before any run, seeded streams, identical tables
across backends and across a resume, replay of single runs, sparse logging, CLI."""

from __future__ import annotations

import math
import warnings
import zlib

import numpy as np
import pandas as pd
import pandas.testing as pdt
import pytest
from hypothesis import given, settings, strategies as st

import analysis.study as study_mod
import analysis.study.runner as runner_mod
from analysis.distributions import Normal, Uniform, parse_distribution, parse_grid
from analysis.metrics import method_metrics
from analysis.study import (SPARSE_LOGGING_TOLERANCE, flatten_metrics, load_study, make_study, replay,
                            run_setup, run_study, run_values, simulate_run, summary, worst_channel)
from nonlinear.scenario import paper
from workbench.cli import main
from safeio.errors import ConfigError, GuardWarning

SHORT = paper().replace(duration_s=2.0)


def small_study(runs=6, seed=11, **kw):
    laws = {"mismatch.inertia": "uniform:0.9:1.2", "plant.d_amplitude[1]": "uniform:0:40",
            "initial_error_deg[0]": "normal:0:2:-4:4", "reference.sweep_end_deg": "uniform:15:25"}
    return make_study(SHORT, ["pd"], distributions=kw.pop("distributions", laws), runs=runs, seed=seed, **kw)


class Stop(Exception):
    """The interruption of a study by its progress callback."""


def stop_after(k):
    def callback(done, total, new):
        if done >= k:
            raise Stop
    return callback


# --- laws and grids ------------------------------------------------------------------------
@pytest.mark.parametrize("spec, rule", [
    ("uniform:2:1", "LO must be <= HI"),
    ("normal:1:-0.1", "STD must be >= 0"),
    ("normal:1:0.1:2:1", "LO must be <= HI"),
    ("bernoulli:1.5", r"probability must lie in \[0, 1\]"),
    ("bernoulli:-0.1", r"probability must lie in \[0, 1\]"),
    ("choice:1,2@0.5,0.6", "sum to 1"),
    ("choice:1,2@1.2,-0.2", r"probability must lie in \[0, 1\]"),
    ("choice:1,2,3@0.5,0.5", "3 values but 2 probabilities"),
    ("gamma:1:2", "unknown distribution"),
    ("uniform:1", "takes 2"),
    ("uniform:a:2", "must be a number"),
])
def test_bad_laws_name_the_parameter(spec, rule):
    with pytest.raises(ConfigError, match=rule) as info:
        parse_distribution("mismatch.Cm_q", spec)
    assert info.value.field == "mismatch.Cm_q"


@settings(max_examples=60, deadline=None)
@given(lo=st.floats(-100, 100), width=st.floats(0, 50), seed=st.integers(0, 2**32))
def test_draws_stay_in_the_support(lo, width, seed):
    rng = np.random.default_rng(seed)
    for law in (Uniform(lo, lo + width), Normal(lo, 3.0, lo - width, lo + width),
                parse_distribution("x", f"choice:{lo},{lo + width}@0.25,0.75")):
        a, b = law.support
        assert all(a <= law.sample(rng) <= b for _ in range(20))


def test_choice_and_truncated_normal_frequencies():
    rng = np.random.default_rng(5)
    law = parse_distribution("x", "choice:1,2,3@0.2,0.5,0.3")
    n = 20_000
    draws = np.array([law.sample(rng) for _ in range(n)])
    for value, p in zip(law.values, law.probabilities):
        assert abs(np.mean(draws == value) - p) < 4 * math.sqrt(p * (1 - p) / n)
    # a normal truncated symmetrically keeps its mean; its variance shrinks as for N(0,1) on [-1, 1]
    half = Normal(0.0, 1.0, -1.0, 1.0)
    z = np.array([half.sample(rng) for _ in range(n)])
    phi1 = math.exp(-0.5) / math.sqrt(2 * math.pi)
    var = 1.0 - 2 * phi1 / (math.erf(1 / math.sqrt(2)))
    assert abs(z.mean()) < 4 * math.sqrt(var / n)
    assert abs(z.var() - var) < 0.02


def test_grids():
    assert parse_grid("ptadp.T_c", "0.5:3:11") == tuple(np.linspace(0.5, 3, 11))
    assert parse_grid("ptadp.T_c", "1,2.5") == (1.0, 2.5)
    for bad in ("3:1:4", "0:1:0", "0:1:x", "1:2"):
        with pytest.raises(ConfigError) as info:
            parse_grid("ptadp.T_c", bad)
        assert info.value.field == "ptadp.T_c"


# --- validation before any run -----------------------------------------------------------------
@pytest.mark.parametrize("name, spec, rule", [
    ("mismatch.inertia", "uniform:-0.5:1.0", "outside the valid range"),   # negative inertia
    ("mismatch.inertia", "normal:1:0.1", "unbounded"),                     # could draw <= 0
    ("mismatch.effectiveness", "uniform:0:1", "outside the valid range"),  # no control at all
    ("plant.J0[2]", "uniform:200:300", "triangle inequality"),
    ("plant.d_amplitude", "uniform:0:1", "give one as"),
    ("mismatch.inertai", "uniform:0.9:1.1", "did you mean 'inertia'"),
    ("reference.sweep_end_deg", "uniform:10:70", "outside the valid range"),
    ("guards.rates_limit_deg_s", "uniform:-1:100", "outside the valid range"),
    ("guards", "uniform:0:1", "must be 'guards.<field>'"),
])
def test_invalid_parameters_fail_before_any_run(name, spec, rule):
    with pytest.raises(ConfigError, match=rule) as info:
        make_study(SHORT, ["pd"], distributions={name: spec}, runs=3, seed=0)
    assert name.split("[")[0].split(".")[-1] in str(info.value)


def test_other_invalid_studies():
    with pytest.raises(ConfigError, match="both swept"):
        make_study(SHORT, ["pd"], distributions={"mismatch.inertia": "uniform:1:1.1"},
                   grid={"mismatch.inertia": "1,1.1"})
    with pytest.raises(ConfigError, match="not in the study's controllers"):
        make_study(SHORT, ["pd"], grid={"ptadp.T_c": "1,2"})
    with pytest.raises(ConfigError, match="pd.k_p"):
        make_study(SHORT, ["pd"], grid={"pd.k_p": "-1,2"})
    with pytest.raises(ConfigError, match="seed"):
        make_study(SHORT, ["pd"], seed=-1)
    with pytest.raises(ConfigError, match="steady_window_s"):
        make_study(SHORT, ["pd"], steady_window_s=5.0)
    with pytest.raises(ConfigError, match="unknown name"):
        make_study(SHORT, ["pdd"])


def test_jointly_invalid_draws_stop_the_study_before_any_run(tmp_path, monkeypatch):
    # each inertia alone is valid at both ends of its law; J_y = 150 with J_z = 250 breaks
    # the triangle inequality J_x + J_y >= J_z (90 + 150 < 250)
    study = make_study(SHORT, ["pd"], distributions={"plant.J0[1]": "uniform:150:250", "plant.J0[2]": "uniform:150:250"},
                       runs=40, seed=2)
    monkeypatch.setattr(runner_mod, "run_rows", lambda *a: pytest.fail("a run started"))
    with pytest.raises(ConfigError, match="triangle inequality") as info:
        run_study(study, backend="serial", out=tmp_path / "s")
    assert info.value.field.startswith("run ")
    assert not (tmp_path / "s").exists()


# --- streams and parameters -------------------------------------------------------------------
def test_streams_are_per_replicate_and_per_parameter():
    s10, s5 = small_study(runs=10), small_study(runs=5)
    # run i's draws do not depend on how many runs the study has
    for i in range(5):
        assert run_values(s10, i) == run_values(s5, i)
    # they are SeedSequence(seed).spawn(runs)[i]'s child crc32(name), one uniform per draw
    child = np.random.SeedSequence(11).spawn(10)[7]
    key = (*child.spawn_key, zlib.crc32(b"mismatch.inertia"))
    u = np.random.default_rng(np.random.SeedSequence(child.entropy, spawn_key=key)).random()
    assert run_values(s10, 7)["mismatch.inertia"] == 0.9 + 0.3 * u
    # adding a parameter leaves the others' draws unchanged; another seed changes them
    more = small_study(distributions={**{k: str(v) for k, v in s10.distributions.items()},
                                      "mismatch.Cn_r": "uniform:0.8:1.2"}, runs=10)
    other_seed = small_study(runs=10, seed=12)
    for i in range(10):
        values = run_values(more, i)
        assert {k: values[k] for k in s10.distributions} == run_values(s10, i)
        assert run_values(other_seed, i) != run_values(s10, i)


def test_parameters_reach_the_plant_not_the_nominal_model():
    study = small_study()
    scenario, nominal, _, values = run_setup(study, 3)
    assert scenario.mismatch.inertia == values["mismatch.inertia"]
    assert scenario.plant.d_amplitude[1] == values["plant.d_amplitude[1]"]
    assert nominal == SHORT.vehicle                     # the controllers' model is the base one
    assert scenario.reference.sweep_end_deg == values["reference.sweep_end_deg"]
    guarded = make_study(SHORT, ["pd"], grid={"guards.rates_limit_deg_s": "50,100"})
    assert run_setup(guarded, 1)[0].guards.rates_limit_deg_s == 100.0
    e0 = scenario.initial_attitude_deg[0] - scenario.reference.attitude_deg[0]
    assert e0 == pytest.approx(values["initial_error_deg[0]"], abs=1e-12)


# --- backends, resume, replay -------------------------------------------------------------------
@pytest.fixture(scope="module")
def reference_table():
    study = small_study()
    return study, run_study(study, backend="serial", chunk_size=2)


def test_table_layout(reference_table):
    study, table = reference_table
    assert len(table) == study.n_runs * len(study.controllers)
    assert list(table["run"]) == list(range(study.n_runs))
    assert set(table["status"]) == {"ok"}
    assert (table["seed"] == "11").all() and list(table["spawn_key"]) == [str(i) for i in range(6)]
    assert table["param.mismatch.inertia"].between(0.9, 1.2).all()
    # every metric of method_metrics, flattened; a settling time never reached is inf
    result = simulate_run(study, 0, "pd")
    flat = flatten_metrics(method_metrics(result, steady_window_s=study.steady_window_s))
    assert list(table.columns[-len(flat):]) == list(flat)
    assert table.loc[0, list(flat)].tolist() == list(flat.values())


def test_same_table_on_every_backend(reference_table):
    study, expected = reference_table
    pdt.assert_frame_equal(run_study(study, backend="serial", chunk_size=4), expected)
    pdt.assert_frame_equal(run_study(study, backend="processes", workers=2, chunk_size=1), expected)
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        table = run_study(study, backend="dask", scheduler=cluster.scheduler_address, chunk_size=2)
    pdt.assert_frame_equal(table, expected)


@pytest.mark.parametrize("backend", ["serial", "processes"])
def test_resume_after_interruption(reference_table, tmp_path, backend):
    study, expected = reference_table
    out = tmp_path / "study"
    with pytest.raises(Stop):
        run_study(study, backend=backend, workers=2, out=out, chunk_size=1, on_chunk=stop_after(2))
    saved = pd.concat([pd.read_parquet(p) for p in sorted((out / "parts").glob("*.parquet"))])
    # the serial backend stops right after the 2nd chunk; worker processes may have finished
    # more chunks meanwhile, which are saved too (none is lost)
    assert saved["run"].nunique() == 2 if backend == "serial" else saved["run"].nunique() >= 2
    executed = []
    table = run_study(study, backend=backend, workers=2, out=out, chunk_size=1,
                      on_chunk=lambda done, total, new: executed.append(new))
    assert sum(executed) == study.n_runs - saved["run"].nunique()     # finished runs not re-run
    pdt.assert_frame_equal(table, expected)
    pdt.assert_frame_equal(pd.read_parquet(out / "results.parquet"), expected)
    csv = pd.read_csv(out / "results.csv")
    numeric = expected.select_dtypes("number").columns
    np.testing.assert_array_equal(csv[numeric].to_numpy(), expected[numeric].to_numpy())
    assert not list((out / "parts").glob("*.parquet"))
    # a finished study is read back, not re-run; the folder knows its study
    assert load_study(out).digest == study.digest
    pdt.assert_frame_equal(run_study(study, backend="serial", out=out,
                                     on_chunk=lambda *a: pytest.fail("re-ran a run")), expected)


def test_an_output_folder_holds_one_study(reference_table, tmp_path):
    study, expected = reference_table
    run_study(study, backend="serial", out=tmp_path)
    other = small_study(seed=12)
    with pytest.raises(ConfigError, match="different study"):
        run_study(other, backend="serial", out=tmp_path)
    (tmp_path / "notes.txt").write_text("kept\n")
    # a forced run interrupted after its first chunk leaves the previous study as it was
    with pytest.raises(Stop):
        run_study(other, backend="serial", out=tmp_path, force=True, chunk_size=1, on_chunk=stop_after(1))
    assert load_study(tmp_path).digest == study.digest
    pdt.assert_frame_equal(pd.read_parquet(tmp_path / "results.parquet"), expected)
    assert sorted(p.name for p in tmp_path.iterdir()) == [".lock", "notes.txt", "parts", "results.csv",
                                                          "results.parquet", "study.json"]
    # finished, it replaces the previous study's files, and only them
    table = run_study(other, backend="serial", out=tmp_path, force=True)
    assert not table.equals(expected)
    assert load_study(tmp_path).digest == other.digest
    pdt.assert_frame_equal(pd.read_parquet(tmp_path / "results.parquet"), table)
    assert sorted(p.name for p in tmp_path.iterdir()) == [".lock", "notes.txt", "parts", "results.csv",
                                                          "results.parquet", "study.json"]
    assert not list((tmp_path / "parts").iterdir())
    pdt.assert_frame_equal(run_study(other, backend="serial", out=tmp_path,
                                     on_chunk=lambda *a: pytest.fail("re-ran a run")), table)


@pytest.mark.parametrize("kwargs, field", [
    ({"workers": 0}, "workers"), ({"backend": "threads"}, "backend"), ({"chunk_size": 0}, "chunk_size"),
    ({"backend": "serial", "scheduler": "tcp://localhost:1"}, "scheduler"), ({"out": "a_file"}, "out"),
])
def test_bad_arguments_are_rejected_before_the_warm_up(kwargs, field, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a_file").write_text("x")
    monkeypatch.setattr(runner_mod, "warm_up", lambda study: pytest.fail("warmed up"))
    with pytest.raises(ConfigError) as info:
        run_study(small_study(runs=1), **kwargs)
    assert info.value.field == field


def test_replay_reproduces_rows_exactly(reference_table):
    study, table = reference_table
    for i in (0, 4):
        pdt.assert_frame_equal(replay(study, i), table[table["run"] == i].reset_index(drop=True))


def test_grid_study_with_divergence_rows_and_replay():
    # an initial pitch rate of 10000 deg/s cannot be stopped by 250 N m: gimbal-lock guard
    study = make_study(SHORT, ["pd"], grid={"initial_rates_deg_s[1]": "0,10000", "pd.k_p": "2,4"}, runs=2,
                       distributions={"mismatch.inertia": "uniform:0.95:1.05"}, seed=3,
                       metrics=["*.peak_moment_Nm", "*.settling_time_s.*"])
    table = run_study(study, backend="serial")
    assert len(table) == 8
    assert list(table["grid_point"]) == [0, 0, 1, 1, 2, 2, 3, 3]
    assert list(table["param.pd.k_p"]) == [2.0, 2.0, 4.0, 4.0] * 2
    # replicates share draws across grid points (common random numbers)
    assert table["param.mismatch.inertia"].tolist()[:2] * 4 == table["param.mismatch.inertia"].tolist()
    diverged = table[table["status"] == "diverged"]
    assert (diverged["param.initial_rates_deg_s[1]"] == 10000).all() and len(diverged) == 4
    assert diverged["message"].str.contains("phi").all()
    assert diverged["diverged_at_s"].between(0.0, SHORT.duration_s).all()
    assert diverged["pitch.peak_moment_Nm"].isna().all() and diverged["guard.alpha_s"].isna().all()
    assert table.columns[-1] == "yaw.peak_moment_Nm" and "roll.rms_moment_Nm" not in table
    for i in (5, 6):
        pdt.assert_frame_equal(replay(study, i), table[table["run"] == i].reset_index(drop=True))
    with pytest.raises(ConfigError, match="matches no metric"):
        run_study(make_study(SHORT, ["pd"], metrics=["*.nothing"]), backend="serial")


# --- sparse logging -------------------------------------------------------------------------------
def check_sparse_logging(study, controllers):
    """Metrics of log_every = 10 against log_every = 1, within SPARSE_LOGGING_TOLERANCE."""
    tol = SPARSE_LOGGING_TOLERANCE
    for name in controllers:
        for run in range(study.n_runs):
            full, sparse = (flatten_metrics(method_metrics(simulate_run(study, run, name, log_every=n),
                                                           steady_window_s=study.steady_window_s))
                            for n in (1, 10))
            assert set(full) == set(sparse)
            for key, a in full.items():
                b, family = sparse[key], key.split(".")[1] if "." in key else key
                where = (name, run, key)
                if family == "settling_time_s":
                    assert (a == b == math.inf) or abs(a - b) <= tol["settling_time_s"], where
                elif family in ("peak_moment_Nm", "chattering_Nm_per_s"):
                    # decimation can only miss extremes and variation
                    assert a * (1 - tol[family]) <= b <= a * (1 + 1e-12), where
                elif family == "saturation_fraction":
                    assert abs(a - b) <= tol[family], where
                elif key.startswith("ptadp."):
                    assert b == pytest.approx(a, rel=tol["ptadp"]), where
                else:
                    assert b == pytest.approx(a, rel=tol["steady_accuracy_deg" if "accuracy" in key
                                                      else "integrals"]), where


def test_sparse_logging_metrics_within_the_stated_tolerance():
    check_sparse_logging(small_study(runs=3), ["pd"])


@pytest.mark.slow
def test_sparse_logging_tolerance_on_the_paper_scenario():
    from hmv.registry import REGISTRY
    controllers = [c for c in ("pd", "esoft", "ptadp", "lpv_ref9", "lqr") if c in REGISTRY]
    study = make_study("paper", controllers, distributions=study_mod.DEFAULT_UNCERTAINTY, runs=4, seed=5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GuardWarning)
        check_sparse_logging(study, controllers)


# --- summaries ----------------------------------------------------------------------------------
def test_worst_channel_and_summary():
    table = pd.DataFrame({
        "controller": ["a", "a", "a", "b"], "status": ["ok", "ok", "diverged", "ok"],
        **{f"{c}.settling_time_s.0.1": v for c, v in
           zip(("roll", "pitch", "yaw"), ([1.0, 2.0, np.nan, 0.5], [3.0, math.inf, np.nan, 0.7], [2.0, 1.0, np.nan, 0.6]))},
    })
    worst = worst_channel(table, "settling_time_s.0.1")
    assert worst.iloc[0] == 3.0 and math.isinf(worst.iloc[1]) and math.isnan(worst.iloc[2]) and worst.iloc[3] == 0.7
    one_missing = table.iloc[[0]].assign(**{"pitch.settling_time_s.0.1": np.nan})
    assert math.isnan(worst_channel(one_missing, "settling_time_s.0.1").iloc[0])   # not the other channels' max
    s = summary(table).set_index("controller")
    assert s.loc["a", "runs"] == 3 and s.loc["a", "diverged"] == 1 and s.loc["a", "never_settled"] == 1
    assert s.loc["b", "median.settling_time_s.0.1"] == 0.7
    with pytest.raises(ConfigError, match="no columns"):
        worst_channel(table, "peak_moment_Nm")


# --- command line and figures -----------------------------------------------------------------------
def test_cli_montecarlo_resume_and_errors(tmp_path, capsys):
    out = tmp_path / "mc"
    common = ["study", "montecarlo", "--runs", "3", "--controllers", "pd", "--duration", "2", "--backend",
              "serial", "--out", str(out)]
    args = [*common, "--dist", "mismatch.inertia=uniform:0.9:1.1", "--seed", "4"]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "3 runs in" in text and "mc_peak_moment.png" in text
    table = pd.read_parquet(out / "results.parquet")
    assert len(table) == 3 and table["param.mismatch.inertia"].between(0.9, 1.1).all()
    for name in ("mc_settling_time.png", "mc_accuracy.png", "mc_peak_moment.png", "results.csv"):
        assert (out / name).stat().st_size > 0
    assert main(args) == 0
    assert "0 runs in" in capsys.readouterr().out
    assert main([*args[:-1], "5"]) == 2
    assert "different study" in capsys.readouterr().err
    assert main([*common, "--dist", "mismatch.inertia=uniform:-1:1", "--force"]) == 2
    assert "error: mismatch.inertia" in capsys.readouterr().err
    assert main(["study", "sweep", "--controllers", "pd", "--out", str(tmp_path / "sw")]) == 2
    assert "--param" in capsys.readouterr().err


def test_cli_sweep_figure_is_reproducible(tmp_path, capsys):
    runs = []
    for name in ("a", "b"):
        out = tmp_path / name
        args = ["study", "sweep", "--param", "pd.k_p=1:4:3", "--duration", "2", "--backend", "serial",
                "--out", str(out), "--no-progress", "--figure-metric", "steady_accuracy_deg"]
        assert main(args) == 0
        runs.append((out / "sweep_pd.k_p.png").read_bytes())
    assert "figure:" in capsys.readouterr().out
    assert runs[0] == runs[1]


def test_switches_drawn_as_bernoulli():
    study = make_study(SHORT, ["pd"], distributions={"plant.disturbance": "bernoulli:0.5"}, runs=40, seed=1)
    switches = [run_setup(study, i)[0].vehicle.disturbance for i in range(40)]
    assert set(switches) == {True, False}                  # P(all 40 equal) = 2^-39
    for i in range(40):
        scenario, nominal, _, values = run_setup(study, i)
        assert scenario.vehicle.disturbance == (values["plant.disturbance"] == 1.0)
        assert nominal.disturbance                          # the nominal model keeps its own


def test_guard_crossings_are_columns_not_warnings():
    # a 1000 deg/s initial pitch rate swings alpha far outside the fits' validity (guard "warn")
    study = make_study(SHORT, ["pd"], grid={"initial_rates_deg_s[1]": "0,1000"})
    with warnings.catch_warnings():
        warnings.simplefilter("error", GuardWarning)
        table = run_study(study, backend="serial")
    assert list(table["status"]) == ["ok", "ok"]
    assert table.loc[0, "guard.alpha_s"] == 0.0 and table.loc[0, "guard.rates_s"] == 0.0
    with pytest.warns(GuardWarning) as record:
        result = simulate_run(study, 1, "pd")
    assert table.loc[1, "guard.alpha_s"] == result.meta["guards"]["alpha"]["duration_s"] > 0.1
    assert record[0].message.guard == "alpha"


def test_cli_reads_a_study_table_from_the_config(tmp_path, capsys):
    config = tmp_path / "study.toml"
    config.write_text('[scenario]\nduration_s = 2.0\n\n[controllers.pd]\nk_d = 3.0\n\n'
                      '[study]\nruns = 2\nseed = 9\ncontrollers = ["pd"]\nmetrics = ["*.peak_moment_Nm"]\n\n'
                      '[study.distributions]\n"mismatch.inertia" = "uniform:0.9:1.1"\n\n'
                      '[study.grid]\n"pd.k_p" = [2.0, 3.0]\n')
    out = tmp_path / "out"
    assert main(["study", "sweep", "--config", str(config), "--backend", "serial", "--out", str(out),
                 "--figure-metric", "peak_moment_Nm"]) == 0
    study = load_study(out)
    assert (study.runs, study.seed, study.controllers) == (2, 9, ("pd",))
    assert study.controller_params == {"pd": {"k_d": 3.0}} and study.grid == {"pd.k_p": (2.0, 3.0)}
    table = pd.read_parquet(out / "results.parquet")
    pdt.assert_frame_equal(table, run_study(study, backend="serial"))
    assert [c for c in table.columns if c.endswith("_Nm")] == ["roll.peak_moment_Nm", "pitch.peak_moment_Nm",
                                                                "yaw.peak_moment_Nm"]
    assert (out / "sweep_pd.k_p.png").is_file()
    config.write_text("[study]\nrunz = 2\n")
    assert main(["study", "montecarlo", "--config", str(config), "--out", str(tmp_path / "x")]) == 2
    assert "did you mean 'runs'" in capsys.readouterr().err
