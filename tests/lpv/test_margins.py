"""Tests of lpv.analysis.margins: loop-at-a-time margins, disk margins, bandwidth, input sensitivities.

* Definitions re-checked on the loop itself: |L(j w_c)| = 1 and
  PM = 180 + arg L(j w_c); the delay margin PM / w_c destabilises exactly
  (a delay e^(-s tau) at tau = DM puts the Nyquist curve through -1).
* Disk margins (all loops at once) can only be smaller than loop-at-a-time
  ones: the disk gain margin is below every channel's gain margin and the
  disk phase margin below every channel's phase margin.
* The input sensitivities S_i, T_i (d at the plant input, M the surface moment)
  equal the closed loop recomputed by a plain solve; their measurement on the
  nonlinear model is tested in tests/analysis/test_bandwidth.py.
"""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest

from lpv.analysis.margins import (_command_response, _loop_response, input_sensitivities, linear_margins, loop_matrices,
                         surface_moment_output)
from lpv.controllers.schedule import scheduled_gain
from nonlinear.vehicle import DEG


@pytest.fixture(scope="module")
def lqr_margins(vehicle, controllers):
    return linear_margins(vehicle, controllers["lqr"].pack(), [7.5, 20.0], controller="lqr")


def test_margins_match_their_definitions(vehicle, controllers, lqr_margins):
    table = controllers["lqr"].pack()
    for p in lqr_margins.points:
        assert p.stable
        A, B, C, _ = loop_matrices(vehicle, p.sigma_deg)
        K = scheduled_gain(p.sigma_deg * DEG, table)
        for i, ch in enumerate(p.channels):
            others = [j for j in range(3) if j != i]
            Ai = A + B[:, others] @ K[others] @ C

            def L(w):
                return complex((-K[[i]] @ C @ np.linalg.solve(1j * w * np.eye(15) - Ai, B[:, [i]]))[0, 0])

            wc = ch.crossover_rad_s
            assert abs(L(wc)) == pytest.approx(1.0, rel=1e-6)
            expected = (180.0 + math.degrees(cmath.phase(L(wc))) + 180.0) % 360.0 - 180.0
            assert ch.phase_margin_deg == pytest.approx(expected, abs=1e-4)
            tau = ch.delay_margin_s
            assert abs(1 + L(wc) * cmath.exp(-1j * wc * tau)) < 1e-5   # the delay margin reaches -1
            assert ch.gain_margin_db > 0 and ch.gain_reduction_margin_db < 0
            assert 0 < ch.loop_bandwidth_ratio < 1 and 0 < ch.command_bandwidth_ratio < 1


def test_disk_margins_are_below_loop_at_a_time_margins(lqr_margins):
    assert not lqr_margins.notes   # slycot is a declared dependency: every disk margin is computed
    assert all(p.disk_margin_note is None for p in lqr_margins.points)
    for p in lqr_margins.points:
        assert p.disk_margin is not None and 0 < p.disk_margin < 2
        a = p.disk_margin / 2
        assert p.disk_gain_margin_db == pytest.approx(20 * math.log10((1 + a) / (1 - a)), rel=1e-6)
        assert p.disk_phase_margin_deg == pytest.approx(math.degrees(2 * math.atan(a)), rel=1e-6)
        for ch in p.channels:
            assert p.disk_gain_margin_db <= ch.gain_margin_db + 1e-6
            assert p.disk_phase_margin_deg <= ch.phase_margin_deg + 1e-6


def test_a_disk_margin_that_cannot_be_computed_says_so(vehicle, controllers, monkeypatch):
    import control

    def fail(*args, **kwargs):
        raise control.ControlSlycot("can't find slycot module ab13md")

    monkeypatch.setattr(control, "disk_margins", fail)
    study = linear_margins(vehicle, controllers["lqr"].pack(), [7.5], controller="lqr")
    (point,) = study.points
    assert (point.disk_margin, point.disk_gain_margin_db, point.disk_phase_margin_deg) == (None, None, None)
    assert point.disk_margin_note == "not computed: ControlSlycot: can't find slycot module ab13md"
    assert study.notes == ("disk margin at 7.5 deg not computed: ControlSlycot: can't find slycot module ab13md",)
    assert study.as_dict()["points"][0]["disk_margin_note"] == point.disk_margin_note
    assert all(ch.phase_margin_deg > 0 for ch in point.channels)   # the other margins are still there


def test_input_sensitivities_are_the_closed_loop_from_d_to_the_surface_moment(vehicle, controllers):
    """S = (d + M)/d and T = -M/d recomputed here from the closed loop by a plain solve; the surface
    moment output is g(sigma) delta_2 (the model's surface gain), and S + T = 1."""
    from nonlinear.plant import surface_gain

    table = controllers["lqr"].pack()
    freqs = np.array([0.5, 7.0, 40.0, 300.0])
    S, T = input_sensitivities(vehicle, table, 15.0, freqs)
    A, B, C, Bd = loop_matrices(vehicle, 15.0)
    C_M = surface_moment_output(A, Bd)
    gain = surface_gain(15.0 * DEG, vehicle.pack())
    assert np.allclose(C_M[:, 6:9], np.diag(gain), rtol=1e-6) and not C_M[:, :6].any() and not C_M[:, 9:].any()
    Acl = A + B @ scheduled_gain(15.0 * DEG, table) @ C
    for k, w in enumerate(freqs):
        G = C_M @ np.linalg.solve(1j * w * np.eye(15) - Acl, Bd)
        assert np.allclose(S[:, k], 1.0 + np.diag(G), rtol=1e-9)
    assert np.allclose(S + T, 1.0)
    assert np.all(np.abs(S[:, 0]) < 0.1)   # integral action: a slow disturbance is rejected


def test_bandwidths_are_the_minus_3_db_points(vehicle, controllers, lqr_margins):
    table = controllers["lqr"].pack()
    p = lqr_margins.points[0]
    A, B, C, Bd = loop_matrices(vehicle, p.sigma_deg)
    K = scheduled_gain(p.sigma_deg * DEG, table)
    for T, attr in ((_command_response(A, B, C, K), "command_bandwidth_rad_s"),
                    (_loop_response(A, B, C, Bd, K), "loop_bandwidth_rad_s")):
        for i, ch in enumerate(p.channels):
            dc = abs(complex(np.squeeze(T[i, i](0.0))))
            # integral action: exact tracking of a constant command, full rejection of a constant d
            assert dc == pytest.approx(1.0, rel=1e-6)
            bw = getattr(ch, attr)
            # python-control: the first frequency where the gain is 3 dB (a factor 10^(-3/20)) below DC
            assert abs(complex(np.squeeze(T[i, i](1j * bw)))) == pytest.approx(dc * 10 ** (-3 / 20), rel=1e-6)
            w = np.linspace(0.0, bw, 200)[:-1]
            assert np.all(np.abs(np.squeeze(T[i, i](1j * w))) > dc * 10 ** (-3 / 20))


def test_margin_study_to_pandas_is_its_points_row_by_row(lqr_margins):
    frame = lqr_margins.to_pandas()
    assert len(frame) == 3 * len(lqr_margins.points)
    assert list(frame["channel"][:3]) == ["roll", "pitch", "yaw"]
    for (_, row), (p, c) in zip(frame.iterrows(), [(p, c) for p in lqr_margins.points for c in p.channels]):
        assert row["sigma_deg"] == p.sigma_deg and row["phase_margin_deg"] == c.phase_margin_deg
        assert row["disk_margin"] == p.disk_margin
