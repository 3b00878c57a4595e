"""Shared, expensive objects of the lpv tests (each built once per session)."""

from __future__ import annotations

import pytest

from lpv.regional import RegionalSpec, design_regional
from lpv.verify import verify_design
from nonlinear.vehicle import VehicleModel


@pytest.fixture(scope="session")
def vehicle():
    return VehicleModel()


@pytest.fixture(scope="session")
def ref9_design(vehicle):
    """The default ref [9] design with the printed parameters."""
    return design_regional(vehicle, RegionalSpec())


@pytest.fixture(scope="session")
def ref9_verification(vehicle, ref9_design):
    return verify_design(vehicle, ref9_design)


@pytest.fixture(scope="session")
def strict_design(vehicle):
    return design_regional(vehicle, RegionalSpec(strict=True))


@pytest.fixture(scope="session")
def controllers(vehicle):
    from nonlinear.controllers import make_controller
    return {name: make_controller(name, vehicle) for name in ("lpv_ref9", "lqr")}
