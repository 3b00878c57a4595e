"""The user-facing specifications are description models: their bounds are declared once and a
bad value is one ConfigError naming ``<prefix>.<field>`` and the allowed range (the same range the
docs' parameter tables show, :func:`safeio.description.field_table`)."""

from __future__ import annotations

import math

import pytest

from analysis.simulated_margins import MarginSpec
from lpv.synthesis.pdlf_design import PdlfSpec
from lpv.synthesis.pdlf_synthesis import PdlfOptions
from nonlinear.stream import StreamSpec
from safeio.description import field_table
from safeio.errors import ConfigError

SPECS = (StreamSpec, MarginSpec, PdlfSpec, PdlfOptions)


@pytest.mark.parametrize("spec, changes, field, message", [
    (StreamSpec, {"thresholds_deg": (0.1, 0.0)}, "stream.thresholds_deg", "every entry must be in (0, 180]"),
    (StreamSpec, {"window_s": math.inf}, "stream.window_s", "finite"),
    (StreamSpec, {"window_s": 0.0}, "stream.window_s", "must be in (0, 86400]"),
    (MarginSpec, {"floor": 1.0}, "margins.floor", "must be in (0, 1)"),
    (MarginSpec, {"sweep_deg": 61.0}, "margins.sweep_deg", "must be in [0, 60]"),
    (MarginSpec, {"excitation_deg": -0.1}, "margins.excitation_deg", "must be in (0, 10]"),
    (MarginSpec, {"delay_tolerance_s": 0.5}, "margins.delay_tolerance_s", "below delay_max_s = 0.5 s"),
    (MarginSpec, {"gain_tolerance_db": 1e-16}, "margins.gain_tolerance_db", "float spacings"),
    (MarginSpec, {"dt_s": "1e-3"}, "margins.dt_s", "must be a number"),
    (PdlfOptions, {"decay": -1.0}, "pdlf.decay", "must be in [0, 10000]"),
    (PdlfOptions, {"epsilon": 1.0}, "pdlf.epsilon", "must be in (0, 1)"),
    (PdlfOptions, {"solver": "mosek"}, "pdlf.solver", "'CLARABEL' or 'SCS'"),
    (PdlfOptions, {"state_scale": ()}, "pdlf.state_scale", "one entry per state"),
    (PdlfSpec, {"n_points": 61}, "pdlf.n_points", "must be in [2, 60]"),
    (PdlfSpec, {"sweep_range_deg": (25.0, 5.0)}, "pdlf.sweep_range_deg", "start < end"),
    (PdlfSpec, {"sweep_range_deg": (0.0, 75.0)}, "pdlf.sweep_range_deg", "every entry must be in [0, 60]"),
    (PdlfSpec, {"rate_bound_deg_s": -1.0}, "pdlf.rate_bound_deg_s", "must be in [0, 10000]"),
    (PdlfSpec, {"basis": "1,q"}, "pdlf.basis", "terms must be 1, s, s2"),
])
def test_a_bad_value_is_one_error_naming_the_field_and_its_range(spec, changes, field, message):
    with pytest.raises(ConfigError) as info:
        spec(**changes)
    assert info.value.field == field and message in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("spec", SPECS)
def test_every_field_is_declared_with_a_unit_and_the_defaults_validate(spec):
    rows = field_table(spec)
    assert [r.name for r in rows] == [n for n in spec.model_fields]
    assert all(r.unit and r.description for r in rows), [r.name for r in rows if not r.unit]
    assert spec() == spec(**spec().model_dump())   # the defaults are in range, and round-trip


def test_the_declared_bounds_are_the_ones_enforced():
    """Just outside each declared bound of a scalar MarginSpec field, the value is refused."""
    scalars = [r for r in field_table(MarginSpec) if MarginSpec.model_fields[r.name].annotation is float]
    assert len(scalars) >= 10
    for row in scalars:
        for bound, step in ((row.lower, -1.0), (row.upper, 1.0)):
            if bound is not None:
                outside = bound + step * max(1e-6, 1e-6 * abs(bound))
                with pytest.raises(ConfigError, match=f"margins.{row.name}"):
                    MarginSpec(**{row.name: outside})
