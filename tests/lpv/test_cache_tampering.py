"""An edited, foreign or unreadable design-cache entry is a miss with one warning, never a hit.

Each case writes one entry under the key of the default small design, as someone who can write
the cache folder could, then constructs the controller: the entry must be ignored (not a hit,
one CacheWarning naming why, no exception, no hang), the genuine gains must fly, and the
entry must be sound again afterwards (or left alone where it is not a regular file). The edits
that keep the file self-consistent (another spec, K x 1.05 with its verification recomputed to
match) are the ones the key and the stored verification alone cannot see.

The recomputation is trusted first on the genuine entry: its recomputed figures are the stored
ones bit for bit, and the hit serves them.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import warnings
from pathlib import Path

import numpy as np
import pytest

import lpv.cache
import lpv.cache_entry
from hmv.registry import make_controller
from lpv.cache_entry import write_entry
from lpv.analysis.recompute import recompute_regional
from lpv.analysis.verify import verify_design
from nonlinear.vehicle import VehicleModel
from safeio.errors import CacheWarning

NOMINAL = VehicleModel()
SMALL = {"n_regions": 1, "sweep_range_deg": (10.0, 15.0), "points_per_region": 2}


@pytest.fixture(scope="module")
def designs(vehicle):
    """The genuine small design, the same layout at W_e = 1000, and the LQR design of the layout."""
    v = vehicle
    return {"genuine": make_controller("lpv_ref9", v, cache=False, **SMALL),
            "other spec": make_controller("lpv_ref9", v, cache=False, W_e=1000.0, **SMALL),
            "other type": make_controller("lqr", v, cache=False, **SMALL)}


@pytest.fixture
def no_hang():
    """Fail (SIGALRM) instead of hanging if a named pipe is opened for a blocking read or write."""
    def alarm(signum, frame):
        raise TimeoutError("the cache blocked on a named pipe")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(120)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


def _with_gain(controller, factor=1.0, nan=False):
    """The design with its gains scaled (or one entry NaN), its verification recomputed to match."""
    def gain(K):
        K = K * factor
        if nan:
            K = K.copy()
            K[0, 0] = np.nan
        return K

    d = controller.design
    regions = tuple(dataclasses.replace(r, synthesis=dataclasses.replace(r.synthesis,
                                                                         K=gain(r.synthesis.K)))
                    for r in d.regions)
    edited = dataclasses.replace(d, regions=regions)
    return edited, (None if nan else verify_design(NOMINAL, edited))


def _edited_figures(controller):
    """The genuine gain with its stored closed-loop decay figures raised by 0.1 1/s."""
    d = controller.design
    def raised(syn):
        return tuple(dataclasses.replace(p, decay=p.decay + 0.1) for p in syn.points)

    regions = tuple(dataclasses.replace(r, synthesis=dataclasses.replace(
        r.synthesis, points=raised(r.synthesis))) for r in d.regions)
    return dataclasses.replace(d, regions=regions), controller.verification


# label -> (how the entry is made, how its content is made, the words of the reason)
CASES = {
    "other spec": ("entry", lambda c: (c["other spec"].design, c["other spec"].verification),
                   "another specification (lpv.weights.W_e"),
    "other type": ("entry", lambda c: (c["other type"].design, c["other type"].verification),
                   "holds a LqrDesign, not a RegionalDesign"),
    "K x 1.05, verification recomputed": ("entry", lambda c: _with_gain(c["genuine"], 1.05),
                                          "does not hold up: region 1: its certificate X"),
    "K x 10": ("entry", lambda c: _with_gain(c["genuine"], 10.0), "does not hold up: region 1"),
    "NaN in the gain": ("entry", lambda c: _with_gain(c["genuine"], nan=True),
                        "rebuilds a different schedule table"),
    "figures edited": ("entry", lambda c: _edited_figures(c["genuine"]),
                       "stored figures are not those of its stored gain"),
    "truncated file": ("truncated", None, "unreadable entry"),
    "FIFO as entry": ("fifo entry", None, "is a named pipe (FIFO)"),
    "FIFO as lock": ("fifo lock", None, None),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_tampered_entry_is_a_miss_with_one_warning(designs, cache_dir, no_hang, case):
    how, make, reason = CASES[case]
    genuine = designs["genuine"]
    v = NOMINAL
    stored = make_controller("lpv_ref9", v, **SMALL).cache_info   # the genuine entry of the key
    path, key = Path(stored.path), stored.key
    lock = path.with_suffix(".lock")
    if how == "entry":
        write_entry(path, key, *make(designs))
    elif how == "truncated":
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    elif how == "fifo entry":
        path.unlink()
        os.mkfifo(path)
    else:   # a FIFO as the lock, and no entry, so the construction must take the lock
        path.unlink()
        lock.unlink(missing_ok=True)
        os.mkfifo(lock)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        again = make_controller("lpv_ref9", v, **SMALL)
    cache_warnings = [w for w in caught if issubclass(w.category, CacheWarning)]
    info = again.cache_info
    assert not info.hit, (case, info.reason)
    assert len(cache_warnings) == 1, (case, [str(w.message) for w in caught])
    if reason is not None:
        assert reason in info.reason, (case, info.reason)
        assert reason in str(cache_warnings[0].message), case
    else:
        message = str(cache_warnings[0].message)
        assert "lock" in message and "not a regular file" in message
    assert np.asarray(again.pack()).tobytes() == np.asarray(genuine.pack()).tobytes(), case     # the genuine gains fly
    assert again.design.spec == genuine.design.spec
    if how == "fifo entry":   # never replaced: a path the cache did not write
        assert path.is_fifo() and not info.stored and "not a regular file" in info.reason
    else:
        assert info.stored
        assert make_controller("lpv_ref9", v, **SMALL).cache_info.hit, case


def test_an_oversized_entry_is_a_miss_without_being_read(designs, cache_dir, monkeypatch):
    stored = make_controller("lpv_ref9", NOMINAL, **SMALL).cache_info
    monkeypatch.setattr(lpv.cache_entry, "MAX_ENTRY_BYTES", Path(stored.path).stat().st_size - 1)
    with pytest.warns(CacheWarning, match="bytes, more than the"):
        again = make_controller("lpv_ref9", NOMINAL, **SMALL)
    assert not again.cache_info.hit and "bytes, more than the" in again.cache_info.reason


def test_recomputed_figures_of_a_genuine_entry_are_the_stored_ones(designs):
    # the known answer: on the design as solved, recomputation changes nothing, bit for bit
    genuine = designs["genuine"].design
    recomputed, why = recompute_regional(NOMINAL, genuine)
    assert why == ""
    for a, b in zip(genuine.regions, recomputed.regions):
        assert a.synthesis.points == b.synthesis.points
        assert (a.synthesis.rho, a.synthesis.effort) == (b.synthesis.rho, b.synthesis.effort)


def test_a_hit_serves_figures_recomputed_from_its_gain(designs, cache_dir):
    make_controller("lpv_ref9", NOMINAL, **SMALL)
    hit = make_controller("lpv_ref9", NOMINAL, **SMALL)
    assert hit.cache_info.hit
    for r in hit.design.regions:
        K = r.synthesis.K
        for dp, pr in zip(r.points, r.synthesis.points):
            Acl = dp.A + dp.B @ K
            assert pr.decay == float(-np.max(np.linalg.eigvals(Acl).real))
    fresh = verify_design(NOMINAL, hit.design)
    assert np.array_equal(fresh.decay, hit.verification.decay)
    assert np.array_equal(fresh.hinf, hit.verification.hinf)


def test_an_entry_whose_arrays_declare_gigabytes_is_a_miss_before_any_is_read(designs, cache_dir):
    import io
    import zipfile
    from numpy.lib import format as npy_format

    stored = make_controller("lpv_ref9", NOMINAL, **SMALL).cache_info
    header = io.BytesIO()
    npy_format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False,
                                               "shape": (2**31,)})
    data = io.BytesIO()
    with zipfile.ZipFile(Path(stored.path)) as good, zipfile.ZipFile(data, "w") as bomb:
        for member in good.infolist():
            bomb.writestr(member, good.read(member))
        bomb.writestr("a999.npy", header.getvalue())   # magic and header: 16 GiB claimed, no data
    Path(stored.path).write_bytes(data.getvalue())
    with pytest.warns(CacheWarning, match=r"declares 1717\d{7} bytes"):
        again = make_controller("lpv_ref9", NOMINAL, **SMALL)
    assert not again.cache_info.hit and np.asarray(again.pack()).tobytes() == np.asarray(designs["genuine"].pack()).tobytes()


def test_an_lqr_entry_whose_gain_is_not_the_riccati_solution_is_a_miss(designs, cache_dir):
    stored = make_controller("lqr", NOMINAL, **SMALL).cache_info
    lqr = designs["other type"]
    regions = tuple(dataclasses.replace(r, K=1.05 * r.K) for r in lqr.design.regions)
    write_entry(Path(stored.path), stored.key, dataclasses.replace(lqr.design, regions=regions),
                lqr.verification)
    with pytest.warns(CacheWarning, match="does not solve the Riccati equation"):
        again = make_controller("lqr", NOMINAL, **SMALL)
    assert not again.cache_info.hit and np.asarray(again.pack()).tobytes() == np.asarray(lqr.pack()).tobytes()
    assert make_controller("lqr", NOMINAL, **SMALL).cache_info.hit
