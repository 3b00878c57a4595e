"""The regions' LMI problems solved on a process pool (``mapper`` of synthesize, design_regional).

Outside strict mode the regions' problems are independent, and a ``mapper`` may solve them in
other processes. The design must be the same bits as the serial one (every solve runs Clarabel on
one thread), which is checked on a real pool of 2 spawned workers; the comparison is first shown
to tell apart two results that differ by one unit in the last place of one gain entry. A shared
certificate is one problem and never goes through the mapper, and a test's injected ``runner``
keeps solving in the calling process.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import pickle
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from lpv.synthesis.lmi import LinearPlant, LmiSpec, synthesize
from lpv.synthesis.lmi_problem import run_solver
from lpv.synthesis.regional import RegionalSpec, design_regional

SMALL = {"n_regions": 2, "sweep_range_deg": (10.0, 20.0), "points_per_region": 2}
#: x' = -2 x + 3 u + d (feasible) and x' = x + d with no input (no certificate of decay exists)
STABLE = LinearPlant([[-2.0]], [[3.0]], [[1.0]], [[1.0], [0.0]], [[0.0], [1.0]], label="stable")
UNCONTROLLABLE = LinearPlant(
    [[1.0]], [[0.0]], [[1.0]], [[1.0], [0.0]], [[0.0], [1.0]], label="unstable, B = 0"
)
SPEC = LmiSpec(decay=0.3, gamma=None, epsilon=1e-6)
#: the reported figures of a synthesis (arrays and numbers)
FIGURES = ("K", "X", "gamma", "decay", "rho", "effort", "kappa", "gain_norm_scaled", "residual")


def _bits(value):
    """The exact bits of a number or an array (None as itself)."""
    return None if value is None else np.asarray(value, dtype=float).tobytes()


def fingerprint(syntheses) -> list:
    """Everything a synthesis reports except its solve and compile times [s], as exact bits."""
    out = []
    for s in syntheses:
        attempts = [(a.state_scale, a.input_scale, a.scaling, a.solver, a.status)
                    for a in s.attempts]
        points = [(p.label, _bits(p.decay), _bits(p.hinf)) for p in s.points]
        figures = [_bits(getattr(s, name)) for name in FIGURES]
        out.append((s.name, s.status, s.certified, s.family, s.message, s.n_solves, s.shared_with,
                    attempts, points, figures))
    return out


def design_fingerprint(design) -> list:
    """A regional design's regions (:func:`fingerprint`), grids, trim table, without its times."""
    regions = fingerprint([r.synthesis for r in design.regions])
    grids = [(r.limits_deg, r.grid_deg, r.relaxation) for r in design.regions]
    return [regions, grids, _bits(design.trim_sigma_deg), _bits(design.trim_u)]


class Recording:
    """A mapper that records its calls, checks that the function pickles, and maps with ``inner``.

    ``inner(function, items)`` defaults to a serial map in this process.
    """

    def __init__(self, inner=None):
        self.calls, self.inner = [], inner

    def __call__(self, function, items):
        items = list(items)
        pickle.dumps(function)
        self.calls.append(len(items))
        if self.inner is not None:
            return self.inner(function, items)
        return [function(item) for item in items]


@pytest.fixture(scope="module")
def pool_mapper():
    """``mapper(function, items)`` on a pool of 2 spawned worker processes."""
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        yield lambda function, items: list(pool.map(function, items))


def test_the_comparison_sees_one_unit_in_the_last_place():
    [syn] = synthesize([[STABLE]], SPEC)
    K = syn.K.copy()
    K[0, 0] = np.nextafter(K[0, 0], np.inf)
    changed = dataclasses.replace(syn, K=K)
    assert fingerprint([syn]) == fingerprint([dataclasses.replace(syn, K=syn.K.copy())])
    assert fingerprint([changed]) != fingerprint([syn])


def test_a_pool_design_is_the_serial_design_bit_for_bit(vehicle, pool_mapper):
    spec = RegionalSpec(**SMALL)
    counted = Recording(pool_mapper)
    serial = design_regional(vehicle, spec)
    pooled = design_regional(vehicle, spec, mapper=counted)
    assert counted.calls == [2]                     # both regions went through the mapper
    assert all(r.certified for r in serial.regions)
    assert design_fingerprint(pooled) == design_fingerprint(serial)


def test_pool_solves_with_an_infeasible_group_match_the_serial_ones(pool_mapper):
    groups, names = [[STABLE], [UNCONTROLLABLE], [STABLE, STABLE]], ["a", "b", "c"]
    serial = synthesize(groups, SPEC, names=names)
    pooled = synthesize(groups, SPEC, names=names, mapper=pool_mapper)
    assert [s.status for s in serial] == ["optimal", "infeasible", "optimal"]
    assert serial[1].family == "decay"              # the diagnosis ran in a worker too
    assert fingerprint(pooled) == fingerprint(serial)


def test_a_shared_certificate_does_not_use_the_mapper():
    mapper = Recording()
    groups = [[STABLE], [STABLE, STABLE]]
    shared = synthesize(groups, SPEC, shared_certificate=True, mapper=mapper)
    assert mapper.calls == []
    assert fingerprint(shared) == fingerprint(synthesize(groups, SPEC, shared_certificate=True))
    assert shared[0].shared_with == ("group 1", "group 2")


def test_a_strict_design_does_not_use_the_mapper(vehicle):
    spec = RegionalSpec(**SMALL, strict=True)
    mapper = Recording()
    strict = design_regional(vehicle, spec, mapper=mapper)
    assert mapper.calls == []
    first, second = strict.regions
    assert strict.certified and np.array_equal(first.synthesis.X, second.synthesis.X)
    assert design_fingerprint(strict) == design_fingerprint(design_regional(vehicle, spec))


def test_independent_groups_go_through_the_mapper_as_one_call():
    mapper = Recording()
    groups = [[STABLE], [STABLE, STABLE], [STABLE]]
    mapped = synthesize(groups, SPEC, mapper=mapper)
    assert mapper.calls == [3]
    assert fingerprint(mapped) == fingerprint(synthesize(groups, SPEC))


def test_a_given_runner_solves_in_this_process_without_the_mapper():
    mapper, calls = Recording(), []

    def runner(problem, solver):
        calls.append(solver)
        return run_solver(problem, solver)

    groups = [[STABLE], [STABLE]]
    results = synthesize(groups, SPEC, runner=runner, mapper=mapper)
    assert mapper.calls == [] and len(calls) == 2
    assert fingerprint(results) == fingerprint(synthesize(groups, SPEC))
