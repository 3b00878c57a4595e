"""Tests of lpv.margins: loop-at-a-time margins, disk margins, bandwidth (linear and simulated).

* Definitions re-checked on the loop itself: |L(j w_c)| = 1 and
  PM = 180 + arg L(j w_c); the delay margin PM / w_c destabilises exactly
  (a delay e^(-s tau) at tau = DM puts the Nyquist curve through -1).
* Disk margins (all loops at once) can only be smaller than loop-at-a-time
  ones: the disk gain margin is below every channel's gain margin and the
  disk phase margin below every channel's phase margin.
* The loop (d -> u) and command (Omega_c -> Omega) gains measured by simulating
  sinusoids on the nonlinear model (nominal plant, frozen sweep) equal the
  linear closed-loop gains at the same sweep.
"""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest

from lpv.margins import _command_response, _loop_response, linear_margins, loop_matrices, simulated_bandwidth
from lpv.schedule import scheduled_gain
from nonlinear.vehicle import DEG


@pytest.fixture(scope="module")
def lqr_margins(vehicle, controllers):
    return linear_margins(vehicle, controllers["lqr"].pack(), [7.5, 20.0], controller="lqr")


def test_margins_match_their_definitions(vehicle, controllers, lqr_margins):
    table = controllers["lqr"].pack()
    for p in lqr_margins.points:
        assert p.stable
        A, B, C, _ = loop_matrices(vehicle, p.sigma_deg * DEG)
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


@pytest.mark.parametrize("mode", ["loop", "command"])
def test_simulated_gain_equals_the_linear_closed_loop(vehicle, controllers, mode):
    c = controllers["lqr"]
    freqs = np.array([1.0, 8.0, 16.0])
    sim = simulated_bandwidth(c, vehicle, mode=mode, sigma_deg=15.0, frequencies_rad_s=freqs, channels=(1,),
                              dt_s=1e-3)
    A, B, C, Bd = loop_matrices(vehicle, 15.0 * DEG)
    K = scheduled_gain(15.0 * DEG, c.pack())
    T = _command_response(A, B, C, K) if mode == "command" else _loop_response(A, B, C, Bd, K)
    linear = np.abs(np.squeeze(T[1, 1](1j * freqs)))
    assert np.allclose(sim.gain[1], linear, rtol=0.02)
    assert not sim.saturated.any()
    assert np.isnan(sim.gain[0]).all() and sim.bandwidth_rad_s[0] is None


def test_bandwidths_are_the_minus_3_db_points(vehicle, controllers, lqr_margins):
    table = controllers["lqr"].pack()
    p = lqr_margins.points[0]
    A, B, C, Bd = loop_matrices(vehicle, p.sigma_deg * DEG)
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
