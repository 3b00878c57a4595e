"""Shared, expensive objects of the lpv tests (each built once per session, through the design cache).

The designs come from :mod:`lpv.cache` (bit-identical to a fresh solve, see
``test_cache.py``), so a session on unchanged sources solves no LMI.
"""

from __future__ import annotations

import pytest

import lpv.cache
from lpv.cache import cached_build
from lpv.synthesis.regional import RegionalSpec, design_regional
from nonlinear.vehicle import VehicleModel


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    """A design cache of the test's own (``HMV_CACHE_DIR`` set to its temporary folder, on)."""
    monkeypatch.setenv("HMV_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv(lpv.cache.ENV_SWITCH, raising=False)
    return tmp_path / "lpv"


@pytest.fixture
def use_cache_at(monkeypatch):
    """``use_cache_at(folder)``: the design cache of this test is ``folder`` (on)."""
    def point_at(folder):
        monkeypatch.setenv("HMV_CACHE_DIR", str(folder))
        monkeypatch.delenv(lpv.cache.ENV_SWITCH, raising=False)

    return point_at


@pytest.fixture(scope="session")
def design_into_own_cache(tmp_path_factory):
    """``design_into_own_cache(name, **params)``: a new cache folder of its own, and the
    controller ``name`` first designed into it, as ``(folder, controller)``."""
    from hmv.registry import make_controller

    def designed(name: str, **params):
        folder = tmp_path_factory.mktemp(f"{name}_cache")
        with pytest.MonkeyPatch.context() as patch:
            patch.setenv("HMV_CACHE_DIR", str(folder))
            patch.delenv(lpv.cache.ENV_SWITCH, raising=False)
            first = make_controller(name, VehicleModel(), **params)
        return folder, first

    return designed


@pytest.fixture(scope="session")
def vehicle():
    return VehicleModel()


@pytest.fixture(scope="session")
def controllers(vehicle):
    from hmv.registry import make_controller
    return {name: make_controller(name, vehicle) for name in ("lpv_ref9", "lqr")}


@pytest.fixture(scope="session")
def ref9_design(controllers):
    """The default ref [9] design with the printed parameters (the ``lpv_ref9`` default)."""
    design = controllers["lpv_ref9"].design
    assert design.spec == RegionalSpec()
    return design


@pytest.fixture(scope="session")
def ref9_verification(controllers):
    return controllers["lpv_ref9"].verification


@pytest.fixture(scope="session")
def strict_design(vehicle):
    spec = RegionalSpec(strict=True)
    return cached_build("regional", vehicle, spec, design=lambda: design_regional(vehicle, spec),
                        keep=lambda d: d.certified).design
