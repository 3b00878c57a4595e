"""Tests of analysis.claims: each verdict follows from its inputs (synthetic studies with known verdicts)."""

from __future__ import annotations

import math

from analysis.bandwidth_claim import GUIDELINE_SOURCE, bandwidth_claim, bandwidth_guideline
from analysis.claim_settings import SETTING_SWEEP_HELD
from analysis.claims import accuracy_claim, claims, initial_error_claim, moment_claim

CHANNELS = ("roll", "pitch", "yaw")


def _metrics(accuracy):
    return {"ptadp": {"channels": {c: {"steady_accuracy_deg": a} for c, a in zip(CHANNELS, accuracy)}}}


def test_c2_names_the_ablation_cause_only_when_it_fails():
    from analysis.ablation import Factor, ablation

    # toy: the disturbance d causes the error; raising c only worsens it (no cause however large)
    result = ablation(lambda s: 0.02 * s["d"] * (1.0 + s["c"] / 10.0) / 1.1 + 0.001,
                      [Factor("d", 1.0, (0.5, 0.0)), Factor("c", 1.0, (0.0,), (10.0, 100.0))],
                      bound=0.01)
    failing = accuracy_claim(_metrics([0.005, 0.02, 0.01]), ablation=result)
    assert not failing["holds"]
    assert failing["cause"].startswith("cause (its removal alone meets the bound): d;")
    assert "c -> 0: 0.01918 deg, worse at 10, 100" in failing["cause"]
    assert "d + c removed: 0.001 deg" in failing["cause"]
    assert "cause" not in accuracy_claim(_metrics([0.005, 0.009, 0.01]), ablation=result)
    joint = ablation(lambda s: max(s["a"], s["b"]) * 0.02,
                     [Factor("a", 1.0, (0.0,)), Factor("b", 1.0, (0.0,))], bound=0.01)
    assert "no single factor; removing a and b together meets the bound" in accuracy_claim(
        _metrics([0.02] * 3), ablation=joint)["cause"]


def _row(offset, frozen, sweep, extrapolated=False, lam=None):
    row = {"offset_deg": offset, "ptadp_frozen_t_s_0.1_s": frozen, "ptadp_t_s_0.1_s": sweep,
           "ptadp_theorem_t_s_0.1_s": 1.0, "extrapolated": extrapolated}
    if lam is not None:
        row["ptadp_gains_at_T_c"] = {"lambda": list(lam), "W_a_norm": 0.7, "W_c_norm": 0.9}
    return row


def test_c4_is_judged_with_the_sweep_held_and_its_failure_with_the_sweep_stated_beside():
    trim = {"message": "trimmable"}
    rows = [_row(0.5, 0.8, 6.0, lam=(0.051, 0.052, 0.052)),
            _row(10.0, 1.2, 1.3, lam=(0.06, 0.07, 0.08)),
            _row(30.0, 9.0, 9.0, extrapolated=True, lam=(0.07, 0.1, 0.1))]
    claim = initial_error_claim({"trim": trim, "rows": rows}, T_c=1.5)
    # 1.2 s < 3 s; the 30 deg row is extrapolated
    assert claim["holds"]
    assert claim["setting"] == SETTING_SWEEP_HELD
    assert "extrapolated (alpha outside 0-12 deg): 30 deg" in claim["measured"]
    assert claim["with_sweep"]["holds"] is False                  # 6 s at 0.5 deg
    assert claim["with_sweep"]["measured"].endswith("above 2 T_c at 0.5 deg")
    assert "0.051-0.052 at the offsets that fail with the sweep (0.5 deg" in claim["mechanism"]
    assert "smaller in every channel" in claim["mechanism"]
    assert "the sweep changes" not in claim["mechanism"]      # no gains logged with the sweep held
    for row in rows:             # the gains with the sweep held: 2 % below those with the sweep
        swept = row["ptadp_gains_at_T_c"]["lambda"]
        row["ptadp_frozen_gains_at_T_c"] = {"lambda": [g / 1.02 for g in swept]}
    mechanism = initial_error_claim({"trim": trim, "rows": rows}, T_c=1.5)["mechanism"]
    assert "the sweep changes lambda(T_c) by at most 2 %" in mechanism
    # one channel's gain above the holding row's
    rows[0]["ptadp_gains_at_T_c"]["lambda"][2] = 0.09
    mechanism = initial_error_claim({"trim": trim, "rows": rows}, 1.5)["mechanism"]
    assert "not smaller in every channel" in mechanism
    rows[1]["ptadp_frozen_t_s_0.1_s"] = math.inf
    assert not initial_error_claim({"trim": trim, "rows": rows}, T_c=1.5)["holds"]
    settled = [_row(0.5, 0.8, 1.0), _row(10.0, 1.2, 1.3)]
    claim = initial_error_claim({"trim": trim, "rows": settled}, T_c=1.5)
    assert claim["with_sweep"]["holds"] and claim["mechanism"] == ""


def _point(omega_B, actuator=157.0, saturated=(False, False)):
    channels = {c: {"omega_B_rad_s": w, "omega_BT_rad_s": None, "saturated": list(saturated)}
                for c, w in zip(CHANNELS, omega_B)}
    return {"status": "ok", "actuator_bandwidth_rad_s": actuator,
            "amplitudes": [{"amplitude_Nm": 5.0, "channels": channels}]}


def test_c5_counts_the_windows_with_a_surface_limit_active():
    clean = {"points": [_point([20.0, 20.0, 20.0]), _point([21.0, 20.5, 20.0])]}
    assert "limit active" not in bandwidth_claim(clean, [5.0, 25.0], 0.1)["measured"]
    limited = {"points": [_point([20.0, 20.0, 20.0], saturated=(True, False)), _point([21.0, 20.5, 20.0])]}
    claim = bandwidth_claim(limited, [5.0, 25.0], 0.1)
    # 3 channels x 2 lines x 2 sweeps
    assert "(a surface limit active in 3 of 12 windows)" in claim["measured"]
    assert claim["holds"]    # counted, not a verdict: the figure is that of the limited loop


def test_c5_is_the_ratio_maintained_and_the_fifth_rule_a_separate_guideline():
    steady = {"points": [_point([20.0, 20.0, 20.0]), _point([21.0, 20.5, 20.0])]}
    assert bandwidth_claim(steady, [5.0, 25.0], variation_max=0.1)["holds"]
    assert bandwidth_guideline(steady, ratio_max=0.2)["holds"]                 # 21 / 157 = 0.134
    fast = {"points": [_point([60.0, 70.0, 70.0]), _point([61.0, 70.0, 70.0])]}
    # maintained (2 %): the claim holds
    assert bandwidth_claim(fast, [5.0, 25.0], 0.1)["holds"]
    guideline = bandwidth_guideline(fast, 0.2)
    # 61 / 157 > 0.2
    assert not guideline["holds"] and "roll at most 0.389" in guideline["measured"]
    assert (guideline["id"], guideline["kind"], guideline["source"]) == ("E1", "engineering",
                                                                         GUIDELINE_SOURCE)
    assert "design guideline" in guideline["text"]
    assert "not a claim of the paper" in guideline["text"]
    drifting = {"points": [_point([20.0, 20.0, 20.0]), _point([23.0, 20.0, 20.0])]}
    claim = bandwidth_claim(drifting, [5.0, 25.0], 0.1)
    # 3 / 21.5 = 14 % >= 10 %
    assert not claim["holds"] and "roll 0.127-0.146 (14 %)" in claim["measured"]
    missing = {"points": [_point([20.0, None, 20.0]), _point([20.0, 20.0, 20.0])]}
    claim = bandwidth_claim(missing, [5.0, 25.0], 0.1)
    assert not claim["holds"] and "pitch not measurable at 1 of 2 sweeps" in claim["measured"]
    assert not bandwidth_guideline(missing, 0.2)["holds"]


def _moments(peak, energy):
    return {"channels": {c: {"peak_moment_Nm": peak, "energy_N2m2s": energy} for c in CHANNELS}}


def test_c3_is_judged_against_the_matched_members_with_the_printed_comparison_beside():
    # printed baselines gentler than PT-ADP (PT-ADP uses more), matched ones harder (PT-ADP uses less)
    metrics = {"ptadp": _moments(100.0, 1000.0), "esoft": _moments(50.0, 500.0), "lpv_ref9": _moments(80.0, 900.0),
               "esoft_matched": _moments(200.0, 2000.0), "lpv_ref9_matched": _moments(125.0, 4000.0)}
    claim = moment_claim(metrics)
    assert claim["holds"] and not claim["printed_holds"]
    # against 125, 2000
    assert "roll peak 0.8x" in claim["measured"] and "roll energy 0.5x" in claim["measured"]
    # 50, 500
    assert "roll peak 2x" in claim["printed_measured"]
    assert "roll energy 2x" in claim["printed_measured"]
    # one matched member with a smaller peak: fails
    metrics["esoft_matched"] = _moments(90.0, 2000.0)
    assert not moment_claim(metrics)["holds"]
    alone = moment_claim({k: v for k, v in metrics.items() if not k.endswith("_matched")})
    # no matched member: judged as printed
    assert not alone["holds"] and "printed_measured" not in alone


def test_c2_and_c5_carry_their_realistic_verdicts():
    metrics = {"ptadp": {"channels": {c: {"steady_accuracy_deg": 0.005, "settling_time_s": {"0.1": 1.0},
                                          "peak_moment_Nm": 1.0, "energy_N2m2s": 1.0} for c in CHANNELS}}}
    realistic = {"channels": {c: {"steady_accuracy_deg": a} for c, a in zip(CHANNELS, (0.004, 0.03, 0.002))}}
    steady = {"points": [_point([20.0, 20.0, 20.0]), _point([21.0, 20.5, 20.0])]}
    rows = {c["id"]: c for c in claims(metrics, 1.5, bandwidth=steady, sweeps_deg=[5.0, 25.0],
                                       realistic={"metrics": realistic, "bandwidth": None, "bandwidth_note": "why"})}
    assert rows["C2"]["holds"] and rows["C2"]["realistic"] == {"measured": "max steady |e1| = 0.03 deg", "holds": False}
    assert rows["C5"]["holds"] and rows["C5"]["realistic"] == {"measured": "not measured: why", "holds": None}
    assert rows["E1"]["holds"] and rows["E1"]["realistic"]["holds"] is None
    assert all(row["setting"] for row in rows.values())
    judged = claims(metrics, 1.5, bandwidth=steady, sweeps_deg=[5.0, 25.0],
                    realistic={"metrics": None, "bandwidth": steady})
    c2, c5 = (next(c for c in judged if c["id"] == i) for i in ("C2", "C5"))
    assert c2["realistic"]["holds"] is False and "diverged" in c2["realistic"]["measured"]
    assert c5["realistic"]["holds"] is True
