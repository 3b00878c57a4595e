"""The ``lpv_of`` design in the design cache, and its tuning knob.

* A second construction is a hit that solves nothing (cvxpy's solve fails the test if called)
  and flies the same table, bit for bit, with the same certified level and flown check: the
  re-check (:func:`lpv.synthesis.vehicle_of_entry.recompute_lpv_of`) recomputes them with the
  synthesis' own NumPy code, and on a genuine entry it gives the fresh design's figures exactly
  (the known answer of the re-check).
* An entry edited in any part it is checked by (its levels among them) is refused with the
  reason, and through the cache it is a miss designed again.
* The knob, the moment scale u_max (a cheaper moment), makes the loop faster: every channel's
  crossover rises with it at a frozen sweep.

The designs are on two design sweeps (10 and 20 deg), the cheapest certified grid.
"""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest

from analysis.tuning import family
from hmv.registry import make_controller
from lpv.analysis.loops import loops
from lpv.cache_entry import read_entry, write_entry
from lpv.synthesis.vehicle_of_entry import StoredOfDesign, recompute_lpv_of
from nonlinear.vehicle import VehicleModel

SMALL = {"n_points": 2}


@pytest.fixture(scope="module")
def store(design_into_own_cache):
    """A cache folder of this module's own, and the design made into it."""
    return design_into_own_cache("lpv_of", **SMALL)


def test_the_first_construction_stores_a_certified_design(store):
    _, first = store
    info = first.cache_info
    assert not info.hit and info.stored and not first.design.from_cache
    assert first.design.result.certified and first.check.stable
    assert info.design_time_s == first.design.design_time_s > 0


def test_a_second_construction_is_a_re_verified_hit_that_solves_nothing(
    store, use_cache_at, monkeypatch
):
    folder, first = store
    use_cache_at(folder)
    import cvxpy

    monkeypatch.setattr(cvxpy.Problem, "solve", lambda *a, **k: pytest.fail("cvxpy solve on a hit"))
    second = make_controller("lpv_of", VehicleModel(), **SMALL)
    info = second.cache_info
    assert info.hit and info.reason == "hit (re-verified)" and second.design.from_cache
    assert info.key == first.cache_info.key
    assert np.asarray(second.pack()).tobytes() == np.asarray(first.pack()).tobytes()
    a, b = first.design.result, second.design.result
    assert b.certified and b.gamma_certified == a.gamma_certified
    assert b.message == a.message and b.numerics == a.numerics
    for name in ("A", "B", "C", "D"):
        assert getattr(b.controller, name).tobytes() == getattr(a.controller, name).tobytes()
    assert b.frozen_hinf.tobytes() == a.frozen_hinf.tobytes()
    for name in ("sweeps_deg", "max_real_pole", "hinf"):
        assert getattr(second.check, name).tobytes() == getattr(first.check, name).tobytes()
    assert second.check.time_s == first.check.time_s  # the original check's time


def test_a_genuine_entry_recomputes_to_the_fresh_figures(store, vehicle):
    _, first = store
    stored = StoredOfDesign.of(first.design)
    design, why = recompute_lpv_of(vehicle, stored)
    assert why == "" and design is not None
    assert design.result.gamma_certified == first.design.result.gamma_certified
    assert design.result.residual == first.design.result.residual
    assert design.schedule_table().tobytes() == first.design.schedule_table().tobytes()


def _scaled(arrays: tuple, index: int, factor: float) -> tuple:
    return tuple(a * factor if k == index else a for k, a in enumerate(arrays))


EDITS = {
    "X x 1.02": (lambda s: dataclasses.replace(s, X=_scaled(s.X, 0, 1.02)), "certificate"),
    "Dh x 1.1": (lambda s: dataclasses.replace(s, free=_scaled(s.free, 3, 1.1)), "certificate"),
    "gamma_certified - 1 %": (
        lambda s: dataclasses.replace(s, gamma_certified=0.99 * s.gamma_certified),
        "stored figures",
    ),
    "gamma_design x 1.1 (raised)": (
        lambda s: dataclasses.replace(s, gamma_design=1.1 * s.gamma_design),
        "levels",
    ),
    "gamma x 0.9": (lambda s: dataclasses.replace(s, gamma=0.9 * s.gamma), "levels"),
    "flown D x 1.1": (
        lambda s: dataclasses.replace(
            s, systems=((*s.systems[0][:3], 1.1 * s.systems[0][3]), *s.systems[1:])
        ),
        "flown systems",
    ),
    "trim + 1 N m": (
        lambda s: dataclasses.replace(s, trim_u_Nm=(s.trim_u_Nm[0] + 1.0, *s.trim_u_Nm[1:])),
        "trims",
    ),
}


@pytest.mark.parametrize("edit", list(EDITS))
def test_an_edited_entry_is_refused_with_the_reason(store, vehicle, edit):
    _, first = store
    change, found_by = EDITS[edit]
    design, why = recompute_lpv_of(vehicle, change(StoredOfDesign.of(first.design)))
    assert design is None and found_by in why


#: through the cache file, one edit: the path from the file to a miss designed again is the same
#: for every edit, and each edit's refusal, the levels' among them, is the table above
FILE_EDITS = {
    "X x 2": lambda s: dataclasses.replace(s, X=_scaled(s.X, 0, 2)),
}


@pytest.mark.parametrize("edit", list(FILE_EDITS))
def test_an_edited_entry_file_is_a_miss_designed_again(store, use_cache_at, tmp_path, edit):
    folder, first = store
    copy = tmp_path / "cache"
    shutil.copytree(folder, copy, symlinks=True)
    path = copy / "lpv" / Path(first.cache_info.path).name
    key = first.cache_info.key
    tampered = FILE_EDITS[edit](StoredOfDesign.of(first.design))
    write_entry(path, key, tampered, first.check)
    loaded, why = read_entry(path, key, StoredOfDesign, type(first.check))
    assert why == "" and loaded is not None  # it reads as a valid entry of the key
    use_cache_at(copy)
    with pytest.warns(Warning, match="does not hold up"):
        again = make_controller("lpv_of", VehicleModel(), **SMALL)
    info = again.cache_info
    assert not info.hit and "does not hold up" in info.reason and info.stored
    # the genuine design flies
    assert np.asarray(again.pack()).tobytes() == np.asarray(first.pack()).tobytes()
    assert make_controller("lpv_of", VehicleModel(), **SMALL).cache_info.hit


def test_the_knob_makes_every_channel_faster(store):
    """The tuning family's members (its knob scales the moment scale u_max of the performance
    output): each channel's gain crossover at 15 deg rises with the knob, member after member.

    The members come from the user's design cache, not this module's own folder: a hit flies the
    fresh design bit for bit (the tests above), so the property is the same, and a second run of
    the suite re-checks the members instead of designing them again. The member whose parameters
    are the module's design (the knob at 1, the default moment scale) is that design itself."""
    _, first = store
    members = family("lpv_of")
    crossovers = []
    for value in (0.5, 1.0, 1.6):
        params = members.params(value)
        if first.params.model_dump() == {**first.params.model_dump(), **params}:
            controller = first
        else:
            controller = make_controller("lpv_of", VehicleModel(), **SMALL, **params)
        crossovers.append(loops(controller, 15.0).crossover_rad_s)
    crossovers = np.array(crossovers, dtype=float)
    assert np.all(np.isfinite(crossovers))
    assert np.all(np.diff(crossovers, axis=0) > 0), crossovers
