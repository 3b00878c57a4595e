"""safeio.description: strict, validated descriptions, and the table of their fields."""

from __future__ import annotations

import pytest
from pydantic import Field

from nonlinear.scenario import build_scenario
from nonlinear.vehicle import VehicleModel
from safeio.description import Description, field_table
from safeio.errors import ConfigError


class Probe(Description):
    gain: float = Field(2.0, gt=0.0, le=10.0, description="loop gain [1/s]")
    switch: bool = Field(True, description="feed-forward on")
    count: int = Field(3, ge=1, description="points")


def test_model_copy_with_an_update_is_validated():
    scenario = build_scenario("paper")
    with pytest.raises(ConfigError, match=r"^scenario\.dt_s: "):
        scenario.model_copy(update={"dt_s": 0.5})
    with pytest.raises(ConfigError, match=r"^vehicle\.mach: "):
        VehicleModel().model_copy(update={"mach": 2.0})
    assert scenario.model_copy(update={"duration_s": 3.0}).duration_s == 3.0
    assert scenario.model_copy() == scenario


@pytest.mark.parametrize("field, value", [("gain", "9"), ("gain", True), ("switch", "false"), ("switch", 1),
                                          ("count", "3"), ("gain", float("nan")), ("gain", 11.0)])
def test_values_are_strict_in_type_and_range(field, value):
    with pytest.raises(ConfigError, match=rf"^probe\.{field}: "):
        Probe.validate_under("probe", {field: value})


def test_field_table_reads_bounds_units_and_descriptions():
    gain, switch, count = field_table(Probe)
    assert (gain.name, gain.default, gain.unit, gain.description, gain.bounds_text()) == \
        ("gain", 2.0, "1/s", "loop gain", "(0, 10]")
    assert (switch.unit, switch.bounds_text()) == ("", "any")
    assert count.bounds_text() == ">= 1"
