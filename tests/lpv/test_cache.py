"""Tests of the persistent design cache (lpv.cache).

* A second construction is a hit that rebuilds the *same* design: every array
  bit for bit (gains, certificates, linearisations, verification), every status,
  message and original time; it builds no LMI (the counter of LMI problems built
  does not move on a hit).
* Any change of a design parameter, of the nominal model, of the sources or of
  a package version changes the key (a miss).
* A corrupt, truncated or foreign entry is ignored and rebuilt; an unusable
  cache directory only means nothing is stored.
* ``cache=False`` and ``HMV_LPV_CACHE=0`` solve afresh and touch no file.
* Concurrent constructions of one key design it once (the others wait on the lock).

Every test runs in its own ``HMV_CACHE_DIR`` on a small one-region design.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import subprocess
import sys
import threading
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

import lpv.cache
import lpv.synthesis.lmi_problem
from hmv.registry import make_controller
from lpv.cache import cached_build, design_key
from lpv.cache_entry import read_entry, write_entry
from lpv.synthesis.lqr import LqrSpec, design_lqr
from lpv.synthesis.regional import RegionalDesign, RegionalSpec
from nonlinear.vehicle import VehicleModel

SMALL = {"n_regions": 1, "sweep_range_deg": (10.0, 15.0), "points_per_region": 2}


@pytest.fixture
def lmi_count(monkeypatch):
    """Number of LMI problems built (each one is a cvxpy problem)."""
    count = [0]
    original = lpv.synthesis.lmi_problem.LmiProblem.__init__

    def counting(self, *args, **kwargs):
        count[0] += 1
        original(self, *args, **kwargs)

    monkeypatch.setattr(lpv.synthesis.lmi_problem.LmiProblem, "__init__", counting)
    return count


def same(a, b, path="design") -> None:
    """Assert ``a`` and ``b`` are identical: arrays bit for bit (dtype too), fields recursively."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        assert isinstance(a, np.ndarray) and isinstance(b, np.ndarray), path
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), path
    elif dataclasses.is_dataclass(a):
        assert type(a) is type(b), path
        for f in dataclasses.fields(a):
            if f.name != "from_cache":
                same(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}")
    elif isinstance(a, (tuple, list)):
        assert type(a) is type(b) and len(a) == len(b), path
        for k, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{path}[{k}]")
    elif isinstance(a, float) and np.isnan(a):
        assert isinstance(b, float) and np.isnan(b), path
    else:
        assert type(a) is type(b) and a == b, path


def test_second_construction_is_an_identical_hit_without_lmis(vehicle, cache_dir, lmi_count,
                                                             monkeypatch):
    first = make_controller("lpv_ref9", vehicle, **SMALL)
    solves = lmi_count[0]
    assert solves >= 1 and not first.cache_info.hit and first.cache_info.stored and not first.design.from_cache
    assert Path(first.cache_info.path).parent == cache_dir and not list(cache_dir.glob("*.tmp"))
    import cvxpy
    with monkeypatch.context() as patch:   # a hit builds no LMI and calls no solver
        patch.setattr(cvxpy.Problem, "solve", lambda *a, **k: pytest.fail("cvxpy solve on a hit"))
        second = make_controller("lpv_ref9", vehicle, **SMALL)
    info = second.cache_info
    assert info.hit and second.design.from_cache and info.key == first.cache_info.key
    assert lmi_count[0] == solves   # no LMI built on a hit
    assert np.asarray(second.pack()).tobytes() == np.asarray(first.pack()).tobytes()
    same(first.design, second.design)
    same(first.verification, second.verification, "verification")
    syn = [r.synthesis for r in first.design.regions]
    assert info.design_time_s == first.design.design_time_s and info.verify_time_s == first.verification.time_s
    assert info.solve_time_s == sum(s.solve_time_s for s in syn) > 0
    assert info.compile_time_s == sum(s.compile_time_s for s in syn) > 0
    assert second.design.as_dict()["from_cache"] and not first.design.as_dict()["from_cache"]


def test_lqr_hit_keeps_dtypes_and_needs_no_python_control(vehicle, cache_dir, monkeypatch):
    first = make_controller("lqr", vehicle, **SMALL)
    import control
    monkeypatch.setattr(control, "lqr", lambda *a, **k: pytest.fail("control.lqr called on a hit"))
    second = make_controller("lqr", vehicle, **SMALL)
    assert second.cache_info.hit and not first.cache_info.hit
    same(first.design, second.design)
    same(first.verification, second.verification, "verification")
    assert second.design.regions[0].poles.dtype == first.design.regions[0].poles.dtype


_LQR_ENTRY = """
from hmv.registry import make_controller
from nonlinear.vehicle import VehicleModel
q = {q_scale!r}
c = make_controller("lqr", VehicleModel(), e1_max_deg=5.0 * q ** -0.5, e2_max_deg_s=10.0 * q ** -0.5,
                    xi_max_deg_s=5.0 * q ** -0.5)
print(c.cache_info.reason)
"""


@pytest.mark.parametrize("q_scale", [1.0e4])
def test_a_genuine_lqr_entry_is_a_hit_at_the_end_of_its_family(cache_dir, q_scale):
    # Q x 1e4 (the tuning family's end), each construction in its own process as in the report,
    # where a genuine entry at large Q was refused as "does not solve the Riccati equation" (SciPy's
    # solver against python-control's); the optimality check must accept it (this case alone did
    # not reproduce that refusal, which came from the report's own sequence of designs).
    # The processes read this one's compiled code (the same sources): compiling it afresh in the
    # test's own cache folder was most of the test's time, and no design depends on where the
    # compiled code is kept.
    import numba

    (cache_dir.parent / "numba").symlink_to(Path(numba.config.CACHE_DIR).parent)
    run = [sys.executable, "-W", "error::UserWarning", "-c", _LQR_ENTRY.format(q_scale=q_scale)]
    env = {**os.environ, "HMV_CACHE_DIR": str(cache_dir.parent)}
    reasons = [subprocess.run(run, check=False, capture_output=True, text=True, env=env, timeout=600)
               for _ in range(2)]
    assert [r.returncode for r in reasons] == [0, 0], reasons[-1].stderr
    assert reasons[0].stdout.startswith("miss") and reasons[1].stdout.strip() == "hit (re-verified)"


def test_changed_parameter_or_nominal_model_is_a_miss(vehicle, cache_dir):
    base = make_controller("lpv_ref9", vehicle, verify=False, **SMALL)
    keys = {base.cache_info.key}
    for name, nominal, params in (("decay", vehicle, dict(SMALL, decay=0.4)),
                                  ("epsilon", vehicle, dict(SMALL, epsilon=2e-4)),
                                  ("nominal", VehicleModel(m1=21.0), SMALL)):
        c = make_controller("lpv_ref9", nominal, verify=False, **params)
        assert not c.cache_info.hit and c.cache_info.stored, name
        keys.add(c.cache_info.key)
        if name == "nominal":   # a different model: a different design, not the cached one
            assert not np.array_equal(c.pack(), base.pack())
    assert len(keys) == 4 and len(list(cache_dir.glob("*.npz"))) == 4


@pytest.mark.parametrize("limit_deg_s", [400.0, 1.0])
@pytest.mark.parametrize("name, params", [("lpv_ref9", SMALL), ("lqr", {})])
def test_a_surface_rate_limit_is_not_seen_by_a_design_and_finds_its_entry(vehicle, cache_dir, name, params,
                                                                         limit_deg_s):
    # the known answer first: designed afresh (cache off) on the model with the realistic rate
    # limit, and with the least one the model admits, the gains, certificates and linearised plants
    # are the ideal model's to the bit; so the key leaves the limit out, and the entry served to the
    # limited model (re-checked on it) is that same design
    limited = vehicle.replace(surface_rate_limit_deg_s=limit_deg_s)
    ideal = make_controller(name, vehicle, **params)
    fresh = make_controller(name, limited, cache=False, **params)
    assert np.asarray(fresh.pack()).tobytes() == np.asarray(ideal.pack()).tobytes()
    if name == "lpv_ref9":
        for a, b in zip(ideal.design.regions, fresh.design.regions):
            same(a.synthesis.K, b.synthesis.K), same(a.synthesis.X, b.synthesis.X)
            same([dp.A for dp in a.points], [dp.A for dp in b.points], "plants")
    served = make_controller(name, limited, **params)
    assert served.cache_info.hit and served.cache_info.key == ideal.cache_info.key
    assert np.asarray(served.pack()).tobytes() == np.asarray(ideal.pack()).tobytes()
    assert design_key("regional", limited, RegionalSpec()) == design_key("regional", vehicle, RegionalSpec())


def test_key_covers_specification_sources_and_versions(vehicle, monkeypatch):
    spec = RegionalSpec(**SMALL)
    key = design_key("regional", vehicle, spec)
    assert design_key("regional", VehicleModel(), RegionalSpec(**SMALL)) == key   # equal inputs, equal key
    assert design_key("lqr", vehicle, spec) != key
    assert design_key("regional", vehicle, spec.replace(strict=True)) != key
    assert design_key("regional", vehicle, spec.replace(lmi=spec.lmi.replace(solver="SCS"))) != key
    env = lpv.cache._environment()
    for change in ({"sources": "0" * 16}, {"packages": dict(env["packages"], cvxpy="0.0")}):
        monkeypatch.setattr(lpv.cache, "_environment", lambda change=change: dict(env, **change))
        assert design_key("regional", vehicle, spec) != key
    assert design_key("regional", vehicle.pack(), spec) is None   # no model description: no caching


def test_key_covers_every_design_source_not_only_the_compiled_ones(monkeypatch):
    # an edit of the LMI formulation (no compiled function in it) must change the key: the
    # compiled-code digest alone does not see it
    from nonlinear._jit import source_digest

    before, compiled = lpv.cache.design_sources_digest(), source_digest()
    real = Path.read_bytes
    monkeypatch.setattr(Path, "read_bytes", lambda self: real(self) + (b"#" if self.name == "lmi_problem.py" else b""))
    assert lpv.cache.design_sources_digest() != before
    assert source_digest() == compiled


def test_corrupt_or_foreign_entries_are_rebuilt(vehicle, cache_dir):
    first = make_controller("lpv_ref9", vehicle, verify=False, **SMALL)
    path = Path(first.cache_info.path)
    good = path.read_bytes()
    with zipfile.ZipFile(path) as z:   # one flipped bit in the middle of the stored description
        member = z.getinfo("meta.npy")
    start = member.header_offset + 30 + len(member.filename.encode()) + len(member.extra)
    flipped = bytearray(good)
    flipped[start + member.compress_size // 2] ^= 0x01
    other = make_controller("lpv_ref9", vehicle, verify=False, **dict(SMALL, decay=0.4))
    foreign = Path(other.cache_info.path).read_bytes()
    cases = (("garbage", b"not an npz file", "unreadable"), ("truncated", good[:len(good) // 2], "unreadable"),
             ("flipped bit", bytes(flipped), "unreadable"), ("other key", foreign, "another key"))
    for label, data, why in cases:
        path.write_bytes(data)
        c = make_controller("lpv_ref9", vehicle, verify=False, **SMALL)
        assert not c.cache_info.hit and c.cache_info.stored, label
        assert why in c.cache_info.reason, (label, c.cache_info.reason)
        assert np.asarray(c.pack()).tobytes() == np.asarray(first.pack()).tobytes(), label
        assert make_controller("lpv_ref9", vehicle, verify=False, **SMALL).cache_info.hit, label


def test_cache_off_solves_afresh_and_writes_nothing(vehicle, cache_dir, lmi_count, monkeypatch):
    c = make_controller("lpv_ref9", vehicle, verify=False, cache=False, **SMALL)
    assert not c.cache_info.hit and c.cache_info.path is None and "cache=False" in c.cache_info.reason
    assert not cache_dir.exists() and lmi_count[0] >= 1
    make_controller("lpv_ref9", vehicle, verify=False, **SMALL)   # stored
    n = lmi_count[0]
    monkeypatch.setenv(lpv.cache.ENV_SWITCH, "0")
    c = make_controller("lpv_ref9", vehicle, verify=False, **SMALL)
    assert not c.cache_info.hit and lmi_count[0] > n and "HMV_LPV_CACHE=0" in c.cache_info.reason


def test_a_verification_is_added_to_a_stored_design_without_solving(vehicle, cache_dir, lmi_count):
    make_controller("lpv_ref9", vehicle, verify=False, **SMALL)
    n = lmi_count[0]
    c = make_controller("lpv_ref9", vehicle, **SMALL)
    assert c.verification is not None and c.verification.agrees and lmi_count[0] == n
    assert c.cache_info.stored and "verified now" in c.cache_info.reason
    again = make_controller("lpv_ref9", vehicle, **SMALL)
    assert again.cache_info.hit
    same(c.verification, again.verification, "verification")


def test_uncertified_designs_and_unusable_directories_are_not_stored(vehicle, tmp_path, monkeypatch):
    monkeypatch.setenv("HMV_CACHE_DIR", str(tmp_path))
    spec = LqrSpec(layout=RegionalSpec(**SMALL))
    built = cached_build("lqr", vehicle, spec, design=lambda: design_lqr(vehicle, spec), keep=lambda d: False)
    assert not built.info.stored and "not certified" in built.info.reason
    shutil.rmtree(tmp_path / "lpv")
    (tmp_path / "lpv").write_text("a file where the cache directory should be")
    built = cached_build("lqr", vehicle, spec, design=lambda: design_lqr(vehicle, spec))
    assert not built.info.stored and "not stored" in built.info.reason and built.design.regions


def test_least_recently_used_entries_go_beyond_the_size_cap(vehicle, cache_dir, monkeypatch):
    def build(u_max):
        spec = LqrSpec(u_max=u_max, layout=RegionalSpec(**SMALL))
        return cached_build("lqr", vehicle, spec, design=lambda: design_lqr(vehicle, spec))

    a, b = build(200.0), build(250.0)
    size = Path(a.info.path).stat().st_size
    monkeypatch.setattr(lpv.cache, "MAX_BYTES", int(2.7 * size))
    now = time.time()
    os.utime(a.info.path, (now - 200, now - 200))
    os.utime(b.info.path, (now - 100, now - 100))
    assert build(200.0).info.hit   # a hit marks a as recently used
    c = build(300.0)               # three entries exceed the cap: the least recently used (b) goes
    assert [Path(r.info.path).exists() for r in (a, b, c)] == [True, False, True]


def test_concurrent_builds_of_one_key_design_once(vehicle, cache_dir):
    spec = LqrSpec(layout=RegionalSpec(**SMALL))
    calls, results = [], []

    def slow_design():
        calls.append(1)
        threading.Event().wait(0.3)   # hold the lock while the other thread arrives
        return design_lqr(vehicle, spec)

    def build():
        results.append(cached_build("lqr", vehicle, spec, design=slow_design))

    threads = [threading.Thread(target=build) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(calls) == 1 and sorted(r.info.hit for r in results) == [False, True, True]
    for r in results[1:]:
        same(results[0].design, r.design)


_CHILD = """
import sys
import numpy as np
from hmv.registry import make_controller
from nonlinear.vehicle import VehicleModel
c = make_controller("lpv_ref9", VehicleModel(), n_regions=1, sweep_range_deg=(10.0, 15.0), points_per_region=2)
sys.stdout.write(f"{int(c.cache_info.hit)} {np.asarray(c.pack()).tobytes().hex()}")
"""


@pytest.mark.slow
def test_concurrent_processes_share_one_design(tmp_path):
    import numba
    # keep the compiled-code cache (under the same base directory) instead of recompiling
    (tmp_path / "numba").symlink_to(Path(numba.config.CACHE_DIR).parent)
    env = {**os.environ, "HMV_CACHE_DIR": str(tmp_path)}
    env.pop(lpv.cache.ENV_SWITCH, None)
    root = Path(__file__).resolve().parents[2]
    procs = [subprocess.Popen([sys.executable, "-c", _CHILD], cwd=root, env=env, stdout=subprocess.PIPE, text=True)
             for _ in range(3)]
    outs = [p.communicate(timeout=300)[0].split() for p in procs]
    assert all(p.returncode == 0 for p in procs)
    assert sorted(int(o[0]) for o in outs) == [0, 1, 1] and len({o[1] for o in outs}) == 1


def test_cli_design_reads_the_cache_unless_told_not_to(cache_dir, capsys):
    from workbench.cli import main
    argv = ["lpv", "design", "--regions", "1", "--sweep-range", "10", "15", "--points", "2", "--json"]
    reports = []
    for extra in ([], [], ["--no-cache"], ["--verify-step", "0.5"]):
        assert main(argv + extra) == 0
        reports.append(json.loads(capsys.readouterr().out))
    fresh, cached, uncached, coarse = reports
    assert not fresh["cache"]["hit"] and cached["cache"]["hit"] and cached["from_cache"]
    assert not uncached["cache"]["hit"] and uncached["cache"]["path"] is None and not uncached["from_cache"]
    for report in (fresh, cached):
        report.pop("cache"), report.pop("from_cache")
    assert cached == fresh   # the whole design and verification, original times included
    assert coarse["cache"]["hit"] and coarse["verification"]["sigma_deg"] == [10.0 + 0.5 * k for k in range(11)]
    assert main(argv[:-1]) == 0 and "from the design cache" in capsys.readouterr().out


def _tampered(design, verification, *, gain_factor=1.0, flip_decay=False):
    """The same entry edited consistently, as someone who can write the cache folder could: the
    gains scaled (the schedule table rewritten from them on storage) or the stored verification's
    decay rates negated."""
    regions = tuple(dataclasses.replace(r, synthesis=dataclasses.replace(r.synthesis, K=r.synthesis.K * gain_factor))
                    for r in design.regions)
    design = dataclasses.replace(design, regions=regions)
    if flip_decay:
        verification = dataclasses.replace(verification, decay=-verification.decay)
    return design, verification


@pytest.mark.parametrize("edit, found_by", [({"gain_factor": 10.0}, "does not hold up: region 1"),
                                            ({"flip_decay": True}, "failed its re-verification")],
                         ids=["K x 10", "decay flipped"])
@pytest.mark.parametrize("verify", [True, False])
def test_an_edited_entry_is_found_by_its_re_verification_and_designed_again(vehicle, cache_dir, lmi_count, edit,
                                                                             found_by, verify):
    first = make_controller("lpv_ref9", vehicle, **SMALL)
    path, key = Path(first.cache_info.path), first.cache_info.key
    write_entry(path, key, *_tampered(first.design, first.verification, **edit))
    loaded, why = read_entry(path, key, RegionalDesign)
    assert why == "" and loaded is not None   # the edited file reads as a valid entry of the key
    solves = lmi_count[0]
    again = make_controller("lpv_ref9", vehicle, verify=verify, **SMALL)
    info = again.cache_info   # re-checked even when no verification is asked for
    assert not info.hit and found_by in info.reason and info.stored
    assert lmi_count[0] > solves                                  # designed again
    assert np.asarray(again.pack()).tobytes() == np.asarray(first.pack()).tobytes()      # the genuine gains fly
    assert make_controller("lpv_ref9", vehicle, verify=verify, **SMALL).cache_info.hit   # the entry is sound again


def test_a_sound_entry_is_re_verified_on_every_hit(vehicle, cache_dir):
    make_controller("lpv_ref9", vehicle, **SMALL)
    hit = make_controller("lpv_ref9", vehicle, **SMALL).cache_info
    assert hit.hit and hit.reason == "hit (re-verified)"
