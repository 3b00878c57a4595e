"""The rate-bounded ``pdlf`` design in the design cache (kind ``"pdlf"``).

* A second construction is a hit that solves nothing (cvxpy's solve fails the test if called)
  and flies the same table, bit for bit, with the same options and every figure of the result
  equal: the re-check (:func:`lpv.synthesis.pdlf_entry.recompute_pdlf`) judges the stored
  solution with the synthesis' own certifying code (:func:`certify_pdlf`) on plants linearised
  afresh, and on a genuine entry it gives the fresh design exactly (the known answer of the
  re-check, compared with a design made with ``cache=False``).
* A changed design parameter is another key, a miss that is designed and stored.
* An entry edited in any part it is checked by (its certificate X or Y, its level, its figures, its
  trims) is refused with the reason, and through the cache file it is a miss designed again.
* A corrupt entry file is a miss, rebuilt.
* A minimised level (``gamma=None``) is held to its certificate: raised, it is refused.

The designs are on two design sweeps (5 and 25 deg), the cheapest grid.
"""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest

import lpv.cache
from hmv.registry import make_controller
from lpv.cache_entry import read_entry, write_entry
from lpv.synthesis.pdlf_entry import StoredPdlfDesign, recompute_pdlf
from lpv.synthesis.pdlf_synthesis import certify_pdlf
from nonlinear.vehicle import VehicleModel
from safeio.errors import CacheWarning

SMALL = {"n_points": 2}


@pytest.fixture(scope="module")
def store(design_into_own_cache):
    """A cache folder of this module's own, and the design made into it."""
    return design_into_own_cache("pdlf", **SMALL)


@pytest.fixture(scope="module")
def fresh():
    """The same design solved without the cache."""
    return make_controller("pdlf", VehicleModel(), cache=False, **SMALL)


@pytest.fixture
def no_solve(monkeypatch):
    import cvxpy

    monkeypatch.setattr(cvxpy.Problem, "solve", lambda *a, **k: pytest.fail("cvxpy solve on a hit"))


def _pack_bytes(controller) -> bytes:
    return np.asarray(controller.pack()).tobytes()


def test_the_first_construction_stores_a_certified_design(store, fresh):
    _, first = store
    info = first.cache_info
    assert not info.hit and info.stored and info.reason == "miss: no entry"
    assert first.design.certified and not first.design.from_cache
    assert info.design_time_s == first.design.design_time_s > 0
    assert Path(info.path).is_file()
    off = fresh.cache_info
    assert not off.hit and off.key is None and off.reason == "cache off (cache=False)"


def test_a_second_construction_is_a_hit_that_solves_nothing(store, fresh, use_cache_at, no_solve):
    folder, first = store
    use_cache_at(folder)
    second = make_controller("pdlf", VehicleModel(), **SMALL)
    info = second.cache_info
    assert info.hit and info.key == first.cache_info.key and not info.stored
    assert second.design.from_cache
    assert _pack_bytes(second) == _pack_bytes(first) == _pack_bytes(fresh)
    assert second.options() == first.options() == fresh.options()
    a, b = fresh.design.result, second.design.result
    for name in ("K", "decay", "hinf", "X", "Y", "X_lmi", "Y_lmi"):
        x, y = np.asarray(getattr(a, name)), np.asarray(getattr(b, name))
        assert x.tobytes() == y.tobytes(), name
    for name in ("status", "certified", "message", "gamma", "rho", "residual"):
        assert getattr(a, name) == getattr(b, name), name
    for name in ("A", "B", "Bw", "C", "D", "A_rate"):
        x, y = getattr(fresh.design.plant, name), getattr(second.design.plant, name)
        assert x.tobytes() == y.tobytes(), name
    assert second.design.trim_u.tobytes() == fresh.design.trim_u.tobytes()
    assert second.design.design_time_s == first.design.design_time_s  # the original time


def test_the_environment_switch_designs_afresh(store, use_cache_at, monkeypatch):
    folder, first = store
    use_cache_at(folder)
    monkeypatch.setenv(lpv.cache.ENV_SWITCH, "0")
    again = make_controller("pdlf", VehicleModel(), **SMALL)
    assert not again.cache_info.hit and not again.design.from_cache
    assert again.cache_info.reason == f"cache off ({lpv.cache.ENV_SWITCH}=0)"
    assert _pack_bytes(again) == _pack_bytes(first)


@pytest.mark.parametrize("change", [{"W_e": 3000.0}, {"rate_bound_deg_s": 5.0}])
def test_a_changed_parameter_is_a_miss_designed_and_stored(store, use_cache_at, tmp_path, change):
    folder, first = store
    copy = tmp_path / "cache"
    shutil.copytree(folder, copy, symlinks=True)
    use_cache_at(copy)
    other = make_controller("pdlf", VehicleModel(), **SMALL, **change)
    info = other.cache_info
    assert not info.hit and info.stored and info.reason == "miss: no entry"
    assert info.key != first.cache_info.key
    assert _pack_bytes(other) != _pack_bytes(first)
    assert make_controller("pdlf", VehicleModel(), **SMALL, **change).cache_info.hit


def test_a_genuine_entry_recomputes_to_the_fresh_design(store, vehicle):
    _, first = store
    design, why = recompute_pdlf(vehicle, StoredPdlfDesign.of(first.design))
    assert why == "" and design is not None
    table, table_first = design.schedule_table(), first.design.schedule_table()
    assert np.asarray(table).tobytes() == np.asarray(table_first).tobytes()
    assert design.result.residual == first.design.result.residual < 0


def test_the_certifying_code_refuses_a_solution_that_misses_the_lmis(store):
    """The check both paths share, on a case with a known answer: X~ = -X~ is not positive."""
    _, first = store
    r, opts = first.design.result, first.spec.options
    args = (first.design.plant, opts, r.status)
    same = certify_pdlf(*args, r.X_lmi, r.Y_lmi, r.gamma, r.rho)
    assert same.certified and same.residual == r.residual
    flipped = certify_pdlf(*args, tuple(-x for x in r.X_lmi), r.Y_lmi, r.gamma, r.rho)
    assert not flipped.certified and flipped.residual > 0


def _scaled(arrays: tuple, index: int, factor: float) -> tuple:
    return tuple(a * factor if k == index else a for k, a in enumerate(arrays))


EDITS = {
    "X x 2": (
        lambda s: dataclasses.replace(s, X_lmi=_scaled(s.X_lmi, 0, 2.0)),
        "certificate does not hold",
    ),
    "X x -1": (
        lambda s: dataclasses.replace(s, X_lmi=_scaled(s.X_lmi, 0, -1.0)),
        "certificate does not hold",
    ),
    "Y x 3": (
        lambda s: dataclasses.replace(s, Y_lmi=_scaled(s.Y_lmi, 0, 3.0)),
        "certificate does not hold",
    ),
    "X NaN": (
        lambda s: dataclasses.replace(s, X_lmi=_scaled(s.X_lmi, 0, np.nan)),
        "finite matrices",
    ),
    "gamma x 1.1": (
        lambda s: dataclasses.replace(s, gamma=1.1 * s.gamma),
        "not the specification's 3.5",
    ),
    "residual x 0.5": (
        lambda s: dataclasses.replace(s, residual=0.5 * s.residual),
        "stored figures",
    ),
    "message": (
        lambda s: dataclasses.replace(s, message="certified: gamma 1"),
        "stored figures",
    ),
    "trim + 1 N m": (lambda s: dataclasses.replace(s, trim_u=s.trim_u + 1.0), "trims"),
    "one X of three dropped": (
        lambda s: dataclasses.replace(s, X_lmi=s.X_lmi[:-1]),
        "3 finite matrices",
    ),
}


@pytest.mark.parametrize("edit", list(EDITS))
def test_an_edited_entry_is_refused_with_the_reason(store, vehicle, edit):
    _, first = store
    change, found_by = EDITS[edit]
    design, why = recompute_pdlf(vehicle, change(StoredPdlfDesign.of(first.design)))
    assert design is None and found_by in why, why


def _tampered_copy(folder, first, tmp_path, change):
    copy = tmp_path / "cache"
    shutil.copytree(folder, copy, symlinks=True)
    path = copy / "lpv" / Path(first.cache_info.path).name
    key = first.cache_info.key
    write_entry(path, key, change(StoredPdlfDesign.of(first.design)), None)
    loaded, why = read_entry(path, key, StoredPdlfDesign)
    assert why == "" and loaded is not None  # it reads as a valid entry of the key
    return copy, path


def test_an_entry_whose_certificate_no_longer_holds_is_designed_again(store, use_cache_at, tmp_path):
    folder, first = store
    copy, _ = _tampered_copy(folder, first, tmp_path, EDITS["X x 2"][0])
    use_cache_at(copy)
    with pytest.warns(CacheWarning, match="certificate does not hold") as caught:
        again = make_controller("pdlf", VehicleModel(), **SMALL)
    assert len([w for w in caught if issubclass(w.category, CacheWarning)]) == 1
    info = again.cache_info
    assert not info.hit and info.stored and "certificate does not hold" in info.reason
    assert _pack_bytes(again) == _pack_bytes(first)  # the genuine design flies
    assert make_controller("pdlf", VehicleModel(), **SMALL).cache_info.hit


@pytest.mark.parametrize("content", [b"not an npz file", "truncated"], ids=["garbage", "truncated"])
def test_a_corrupt_entry_file_is_rebuilt(store, use_cache_at, tmp_path, content):
    folder, first = store
    copy = tmp_path / "cache"
    shutil.copytree(folder, copy, symlinks=True)
    path = copy / "lpv" / Path(first.cache_info.path).name
    good = path.read_bytes()
    path.write_bytes(good[: len(good) // 2] if content == "truncated" else content)
    use_cache_at(copy)
    with pytest.warns(CacheWarning, match="unreadable entry"):
        again = make_controller("pdlf", VehicleModel(), **SMALL)
    assert not again.cache_info.hit and again.cache_info.stored
    assert _pack_bytes(again) == _pack_bytes(first)
    assert path.read_bytes() != good[: len(good) // 2]
    assert make_controller("pdlf", VehicleModel(), **SMALL).cache_info.hit


def test_a_minimised_level_is_held_to_its_certificate(vehicle):
    """With ``gamma=None`` the level is the solver's: a genuine entry recomputes to the fresh
    design, and a raised level (a certificate still, of a weaker claim) is refused because the
    stored largest eigenvalue is no longer the recomputed one."""
    design = make_controller("pdlf", vehicle, gamma=None, cache=False, **SMALL).design
    assert design.certified and design.spec.options.gamma is None
    stored = StoredPdlfDesign.of(design)
    again, why = recompute_pdlf(vehicle, stored)
    assert why == "" and again.result.gamma == design.result.gamma
    assert again.result.residual == design.result.residual
    raised, why = recompute_pdlf(vehicle, dataclasses.replace(stored, gamma=1.1 * stored.gamma))
    assert raised is None and "stored figures" in why
