"""workbench.report.document: units of the metrics table and number formatting."""

from __future__ import annotations

import pytest

from workbench.report.document import unit_of


@pytest.mark.parametrize("key, unit", [
    ("methods.ptadp.channels.roll.peak_moment_Nm", "N m"),
    ("methods.ptadp.channels.roll.energy_N2m2s", "N^2 m^2 s"),
    ("methods.ptadp.channels.roll.steady_accuracy_deg", "deg"),
    ("studies.bandwidth.ptadp.points.0.omega_B_rad_s", "rad/s"),
    ("studies.sweep_rate.certified.0.peak_rate_deg_s", "deg/s"),
    ("studies.sweep_rate.certified.0.duration_s", "s"),
    ("methods.ptadp.channels.roll.settling_time_s.0.1", "s"),
    ("methods.ptadp.saturation_fraction", "1"),
    ("methods.ptadp.channels.roll.status", ""),
])
def test_a_compound_suffix_wins_over_its_last_part(key, unit):
    assert unit_of(key) == unit
