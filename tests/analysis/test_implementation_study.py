"""The implementation study's rules on members with known measures (no simulation)."""

from analysis.implementation_study import (
    GOALS,
    VARIANTS,
    best_member,
    binding_goals,
    judge,
    members,
)

KEYS = [k for k, _ in GOALS]


def _member(met, accuracy=0.05, delay=None):
    return {
        "goals": dict(zip(KEYS, met)),
        "run": {"steady_accuracy_deg": accuracy},
        "delay_margin_total_s": delay,
    }


def test_the_grid_is_five_variants_by_five_knobs_beside_the_printed_law():
    full, reduced = members(), members(reduced=True)
    assert len(VARIANTS) == 6 and len(full) == 1 + 5 * 5 and len(reduced) == 1 + 5 * 3
    assert {m["variant"] for m in full} == set(VARIANTS)
    knobbed = [m for m in full if m["knob"] is not None]
    assert all(m["params"][m["knob"]] == m["value"] for m in knobbed)


def test_no_binding_goal_when_a_member_meets_all():
    study = [_member([True] * 5), _member([False] * 5)]
    assert binding_goals(study) == [] and best_member(study) == 0


def test_the_goal_whose_removal_lets_a_member_through_binds():
    study = [
        _member([True, True, True, True, False]),
        _member([True, True, False, True, False]),
        _member([False, True, True, True, True]),
    ]
    assert binding_goals(study) == ["no_limit_cycle", "accuracy"]


def test_without_a_single_binding_goal_the_best_members_failures_are_named():
    study = [
        _member([True, False, False, True, True], accuracy=0.04),
        _member([True, False, False, True, True], accuracy=0.03),
        _member([False] * 5),
    ]
    assert best_member(study) == 1  # equal counts: the smaller steady error
    assert binding_goals(study) == ["delay_margin", "modulus_margin"]


def test_judge_applies_the_thresholds():
    sensitivity = {
        ch: {"modulus_margin": 0.6, "limit_cycle_windows": 0} for ch in ("roll", "pitch", "yaw")
    }
    member = {
        "run": {
            "status": "ok",
            "limit_cycles": {"roll": None, "pitch": None, "yaw": None},
            "settling_time_s": 1.4,
            "steady_accuracy_deg": 0.02,
        },
        "sensitivity": sensitivity,
        "delay_margin_total_s": 0.009,
    }
    kw = {"computer_delay_s": 0.004, "T_c": 1.5, "accuracy_bound_deg": 0.027}
    assert all(judge(member, **kw).values())
    member["delay_margin_total_s"] = 0.0079
    member["sensitivity"]["yaw"] = {"modulus_margin": 0.9, "limit_cycle_windows": 1}
    goals = judge(member, **kw)
    assert not goals["delay_margin"] and not goals["modulus_margin"] and goals["settling"]


def test_the_delay_margin_on_the_computer_gives_lqrs_linear_margin():
    """Known answer: LQR is linear at the operating point, so its delay margin with the realistic
    computer in the loop is its least channel's phase margin / crossover (roll's, 66.9 ms with the
    simulator's hold of dt/2) less the half sample T_s/2 - dt/2 that the computer's slower hold
    adds (measured: 65.8 ms against 66.4 ms, 0.9 %; the issue asks for 5 %)."""
    from analysis.implementation_study import _plant, delay_margin
    from analysis.runs import cached_controller
    from analysis.simulated_margins import MarginSpec, linear_reference

    spec = MarginSpec(delay_max_s=0.2, delay_tolerance_s=5e-4)
    found = delay_margin({}, spec, "lqr")
    reference = linear_reference(cached_controller("lqr", _plant(), {}), _plant(), spec)
    least = min(r["with_hold"]["delay_margin_s"] for r in reference.values())
    expected = least - 0.5 * (0.002 - spec.dt_s)
    assert found["note"] is None
    # 1 % plus half the bisection tolerance (0.9 ms): a half-sample error of the hold fails
    assert abs(found["margin"] - expected) <= 0.01 * expected + 0.5 * spec.delay_tolerance_s


def test_the_per_channel_delay_margins_give_lqrs_loop_at_a_time_margins():
    """Known answer: LQR is linear at the operating point, so the delay margin of its channel i
    alone, with the realistic computer's sampling in the loop and its delay taken out, is the
    phase margin / crossover of the loop broken at that channel's plant input, the other two
    closed (python-control on the linearised loop, with the simulator's hold of dt/2), less the
    half sample T_s/2 - dt/2 that the computer's slower hold adds. Measured: 66.3, 126.3 and
    124.5 ms against 66.4, 126.5 and 124.6 ms (0.2 % at most)."""
    from analysis.implementation_study import MARGINS, _plant, channel_margins
    from analysis.runs import cached_controller
    from analysis.simulated_margins import linear_reference

    found = channel_margins("lqr", {}, MARGINS, kinds=("delay",))
    reference = linear_reference(cached_controller("lqr", _plant(), {}), _plant(), MARGINS)
    for channel, margins in found.items():
        expected = reference[channel]["with_hold"]["delay_margin_s"] - 0.5 * (0.002 - MARGINS.dt_s)
        margin = margins["delay"]["margin"]
        assert margins["delay"]["note"] is None
        # 1 % plus half the bisection tolerance: a half-sample error of the hold (1 ms) fails
        assert abs(margin - expected) <= 0.01 * expected + 0.5 * MARGINS.delay_tolerance_s, channel
    # the channels differ by far more than the tolerance: each is its own loop's margin
    assert found["pitch"]["delay"]["margin"] - found["roll"]["delay"]["margin"] > 0.05


def test_the_shared_undelayed_run_gives_pitchs_own_margin():
    """The all-channel bisection's undelayed run is the per-channel pitch bisection's unperturbed
    run (the same scenario), so sharing it leaves pitch's margin and bracket unchanged."""
    from analysis.implementation_study import MARGINS, channel_margins, delay_margins

    shared = delay_margins({}, MARGINS, "lqr")["pitch"]
    alone = channel_margins("lqr", {}, MARGINS, kinds=("delay",), channels=(1,))["pitch"]["delay"]
    assert shared == alone


def test_the_all_channel_margin_says_when_a_channel_at_rounding_level_decides_it():
    """Pitch excited, LQR's roll and yaw move at rounding level (below 1e-13 of pitch's peak rate)
    and roll's loop decides the all-channel margin: both bracket ends are decided at rounding level,
    so the margin is flagged near the threshold; the slack of each end is the least channel's, of
    the sign of its decision. Pitch's own margin, judged in the excited channel, is not."""
    from analysis.implementation_study import MARGINS, delay_margins

    found = delay_margins({}, MARGINS, "lqr")
    every = found["all"]
    assert every["rounding_level"] == [True, True] and every["near_threshold"] is True
    stable, unstable = every["slack"]
    assert stable >= 0.0 > unstable
    assert "rounding_level" not in found["pitch"] and found["pitch"]["near_threshold"] is False


def test_a_run_flown_by_the_realistic_comparison_gives_the_studys_measures():
    """A baseline's run read from the realistic comparison (not flown again) has exactly the
    measures the study's own run gives."""
    from analysis.flight_computer_runs import realistic_comparison
    from analysis.implementation_study import flown_measures, paper_run_measures

    flown = realistic_comparison(["esoft"], workers=1)["methods"]["esoft"]["realistic"]
    assert flown_measures(flown) == paper_run_measures({}, "esoft")


def test_the_disk_margin_is_the_linear_loops_and_absent_without_one():
    from analysis.implementation_study import MARGINS, _plant, disk_margin
    from analysis.runs import cached_controller
    from lpv.analysis.loops import loops

    assert disk_margin("ptadp", {}) is None and disk_margin("esoft", {}) is None
    found = disk_margin("lqr", {})
    frozen = loops(cached_controller("lqr", _plant(), {}), MARGINS.sweep_deg,
                   attitude_deg=MARGINS.attitude_deg)
    assert found == {"disk_margin": frozen.disk_margin, "note": frozen.disk_margin_note}
    assert 0.0 < found["disk_margin"] < 2.0


def test_the_per_channel_gain_margins_give_lqrs_linear_ones_with_the_computers_latency():
    """Known answer: LQR's gain margins with the realistic computer in the loop are those of its
    linear loop broken at that channel's plant input (python-control) with the computer's latency
    as a delay: its 4 ms plus the half sample of its hold (Pade, order 7). Measured: 15.5, 21.1,
    20.8 dB up and -28.6, -23.3, -23.3 dB down against 15.6, 21.3, 21.1 and -28.5, -23.4,
    -23.4 dB; allowed: half the bisection tolerance plus 1 % of the linear margin, as for the
    ideal computer (analysis.simulated_margins.compare)."""
    import math
    import warnings

    import control
    import numpy as np

    from analysis.implementation_study import MARGINS, _plant, channel_margins
    from analysis.runs import cached_controller
    from lpv.analysis.loops import loops

    found = channel_margins("lqr", {}, MARGINS, kinds=("gain_up", "gain_down"))
    frozen = loops(cached_controller("lqr", _plant(), {}), MARGINS.sweep_deg,
                   attitude_deg=MARGINS.attitude_deg)
    latency = control.tf(*control.pade(0.004 + 0.5 * 0.002, 7))
    for channel, loop in zip(found, frozen.channel_loops):
        with warnings.catch_warnings():   # the polynomial evaluation overflows far above crossover
            warnings.simplefilter("ignore")
            gains = np.atleast_1d(control.stability_margins(loop * latency, returnall=True)[0])
        expected = {"gain_up": 20 * math.log10(min(g for g in gains if g > 1.0)),
                    "gain_down": 20 * math.log10(max(g for g in gains if 0.0 < g < 1.0))}
        for kind, value in expected.items():
            margin = found[channel][kind]["margin"]
            allowed = 0.5 * MARGINS.gain_tolerance_db + 0.01 * abs(value)
            assert abs(margin - value) <= allowed, (channel, kind, margin, value)
