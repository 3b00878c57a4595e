"""The paper runs, the default design JSON and a seeded study table match their stored references.

``tests/golden.py`` states the tolerances (1e-9 of each signal's scale, 1e-8 on certificates and
metrics and on the signals of the LMI-designed controller, 1e-9 absolute on a solver's residual),
what is stored, what cross-version variation they absorb, and how to regenerate the references.
The comparisons are trusted because they fail
where they must: a 1e-6 relative change of one signal sample (on the stored stride or between
two stored samples), of one designed gain or of one study metric fails, a 1e-12 change passes, and
a real run of the PD controller with its proportional gain changed by 1e-6 relative fails.
"""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from tests import golden


@pytest.fixture(scope="module")
def signal_reference():
    return golden.load_signals()


@pytest.fixture(scope="module")
def runs():
    return golden.paper_runs()


@pytest.fixture(scope="module")
def design_reference():
    return json.loads(golden.DESIGN.read_text())


@pytest.fixture(scope="module")
def design_now():
    return golden.design_json()


@pytest.fixture(scope="module")
def study_reference():
    return json.loads(golden.STUDY.read_text())


def test_paper_runs_match_the_reference(runs, signal_reference):
    assert sorted(runs) == sorted(signal_reference) == sorted(golden.PAPER_CONTROLLERS)
    failures = []
    for controller, result in runs.items():
        failures += golden.compare_run(controller, golden.run_signals(result),
                                       signal_reference[controller])
    assert failures == [], "\n".join(failures[:40])


def test_default_design_json_matches_the_reference(design_now, design_reference):
    failures = golden.compare_json(design_now, design_reference)
    assert failures == [], "\n".join(failures[:40])


def test_seeded_study_table_matches_the_reference(study_reference):
    failures = golden.compare_table(golden.study_table(), study_reference)
    assert failures == [], "\n".join(failures[:40])


def test_no_volatile_field_is_recorded(design_reference, study_reference):
    keys = set()

    def walk(value):
        if isinstance(value, dict):
            keys.update(value)
            for v in value.values():
                walk(v)
        elif isinstance(value, list):
            for v in value:
                walk(v)

    walk(design_reference)
    assert "certified" in keys and "K" in keys  # the walk reaches the design's fields
    assert not keys & golden.CACHE_KEYS
    assert not [k for k in keys | set(study_reference["columns"]) if k.endswith("time_s")]


# --- the comparisons can fail -----------------------------------------------------------------

def _perturbed_sample(runs, signal_reference, offset: int, relative: float) -> list[str]:
    """The pd roll-rate signal with one sample moved by ``relative`` of its value, compared."""
    signals = golden.run_signals(runs["pd"])
    x = signals["p"].copy()
    # a sample of at least half the signal's scale, ``offset`` samples past a stored one
    big = np.flatnonzero(np.abs(x) >= 0.5 * np.abs(x).max())
    k = int(big[big % golden.STRIDE == 0][0]) + offset
    assert abs(x[k]) >= 0.05 * np.abs(x).max(), "the chosen sample must be one the blocks can see"
    x[k] *= 1.0 + relative
    signals["p"] = x
    return golden.compare_run("pd", signals, signal_reference["pd"])


@pytest.mark.parametrize("offset", [0, golden.STRIDE // 2])
def test_a_signal_sample_changed_by_1e_6_fails_and_by_1e_12_passes(runs, signal_reference, offset):
    assert _perturbed_sample(runs, signal_reference, offset, 0.0) == []
    assert _perturbed_sample(runs, signal_reference, offset, 1e-12) == []
    failures = _perturbed_sample(runs, signal_reference, offset, 1e-6)
    assert failures and all(f.startswith("pd.p") for f in failures), failures


def test_lmi_designed_signals_are_held_to_the_certificate_tolerance(runs, signal_reference):
    """``lpv_ref9``'s signals: 3e-9 of the scale passes (its measured spread), 2e-8 fails."""
    signals = golden.run_signals(runs["lpv_ref9"])
    reference = signal_reference["lpv_ref9"]
    x = signals["xc.xi_psi"]
    scale = float(reference["xc.xi_psi"]["summary"][3])
    for shift, fails in ((3e-9, False), (2e-8, True)):
        moved = dict(signals, **{"xc.xi_psi": x + shift * scale})
        assert bool(golden.compare_run("lpv_ref9", moved, reference)) is fails
    # the same shift of a signal of a controller held to RTOL_SIGNAL fails
    pd = golden.run_signals(runs["pd"])
    pd["p"] = pd["p"] + 3e-9 * float(signal_reference["pd"]["p"]["summary"][3])
    assert golden.compare_run("pd", pd, signal_reference["pd"])


def test_a_rerun_with_the_pd_gain_changed_by_1e_6_fails(signal_reference):
    from hmv.registry import make_controller
    from nonlinear.scenario import paper

    k_p = make_controller("pd", paper().vehicle).params.k_p
    assert k_p > 0
    result = golden.paper_runs(pd={"k_p": k_p * (1 + 1e-6)})["pd"]
    failures = golden.compare_run("pd", golden.run_signals(result), signal_reference["pd"])
    assert any(f.startswith("pd.e_gamma") or f.startswith("pd.gamma") for f in failures), failures


def _largest_gain(design: dict) -> tuple[list, int]:
    row_index, row = max(enumerate(design["regions"][0]["synthesis"]["K"]),
                         key=lambda item: max(abs(v) for v in item[1]))
    return row, max(range(len(row)), key=lambda j: abs(row[j]))


@pytest.mark.parametrize("relative, fails", [(1e-12, False), (1e-6, True)])
def test_a_design_gain_changed_fails_only_beyond_the_tolerance(design_reference, relative, fails):
    changed = copy.deepcopy(design_reference)
    row, j = _largest_gain(changed)
    row[j] *= 1.0 + relative
    failures = golden.compare_json(changed, design_reference)
    assert bool(failures) is fails, failures
    if fails:
        assert failures == ["$.regions[0].synthesis.K: 1 of 27 numbers differ (first at flat index "
                            f"{changed['regions'][0]['synthesis']['K'].index(row) * 9 + j})"]


def _synthesis(design: dict) -> dict:
    return design["regions"][0]["synthesis"]


@pytest.mark.parametrize("change, fails", [
    (lambda d: d.update(certified=not d["certified"]), True),                 # a bool
    (lambda d: _synthesis(d).update(status="optimal_inaccurate"), True),      # a string
    (lambda d: _synthesis(d).update(n_solves=_synthesis(d)["n_solves"] + 1), True),  # an integer
    (lambda d: d["regions"].pop(), True),                                     # a list's length
    (lambda d: d["spec"].pop("strict"), True),                                # a missing key
    (lambda d: d.update(from_cache=True), True),                  # a key the reference has not
    # a residual beyond its absolute bound, and a rounding-level change of one
    (lambda d: _synthesis(d).update(residual=_synthesis(d)["residual"] + 2e-9), True),
    (lambda d: _synthesis(d).update(residual=_synthesis(d)["residual"] * 1.4), False),
    (lambda d: None, False),
])
def test_the_design_comparison_is_exact_on_everything_but_floats(design_reference, change, fails):
    changed = copy.deepcopy(design_reference)
    change(changed)
    assert bool(golden.compare_json(changed, design_reference)) is fails


@pytest.mark.parametrize("relative, fails", [(1e-12, False), (1e-6, True)])
def test_a_study_metric_changed_fails_only_beyond_the_tolerance(study_reference, relative, fails):
    changed = copy.deepcopy(study_reference)
    column = changed["data"]["roll.peak_moment_Nm"]
    k = max(range(len(column)), key=lambda i: abs(column[i]))
    column[k] *= 1.0 + relative
    assert bool(golden.compare_table(changed, study_reference)) is fails


def test_the_strip_leaves_out_times_and_the_cache_record():
    raw = {"a": 1.0, "solve_time_s": 2.0, "cache": {"key": "x"}, "from_cache": True,
           "inner": [{"design_time_s": 3.0, "b": [1, 2]}]}
    assert golden.strip_volatile(raw) == {"a": 1.0, "inner": [{"b": [1, 2]}]}
