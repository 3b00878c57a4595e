"""An uncertified region says what binds and what certifies; summaries never contradict statuses.

* :func:`lpv.synthesis.relax.relax` is trusted first on a scalar plant with known answers,
  ``x' = -x + u + d``, ``z = [x; u]``, ``u = K x`` with ``|K| <= 2`` (scaling 1): the largest decay
  is ``1 + 2 - epsilon/2`` (pole at ``-1 + K``, ``K = -2``), and the least level is ``1/sqrt(2)``
  (``sqrt(1 + K^2) / (1 - K)`` at ``s = 0``, least at ``K = -1``).
* A region that ends ``optimal_inaccurate`` gets that advice in its message, and the command line
  prints no stray ``(None)`` for a region without a constraint family.
* A design with no certified region (as with SCS's residuals above 1e-6) is never summarised as
  "agrees with the certificates".
* Regions are numbered from 1 in ``to_pandas()`` as in the messages; a regional region has ``.K``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import lpv.synthesis.regional
from lpv.synthesis.lmi import Attempt, LinearPlant
from lpv.synthesis.regional import RegionalSpec, design_regional
from lpv.synthesis.relax import relax
from lpv.specs import LmiSpec
from lpv.analysis.verify import agreement_summary, verify_design

SCALAR = LinearPlant([[-1.0]], [[1.0]], [[1.0]], [[1.0], [0.0]], [[0.0], [1.0]], label="scalar")
SMALL = {"n_regions": 1, "sweep_range_deg": (10.0, 15.0), "points_per_region": 2}


def _scalar_spec(**changes):
    return LmiSpec(**{"decay": 4.0, "gamma": 1e3, "gain_bound": 2.0, "state_scale": (1.0,),
                      "input_scale": (1.0,), "epsilon": 1e-4, **changes})


def test_the_largest_certified_decay_is_bracketed_around_the_known_one():
    found = relax([SCALAR], _scalar_spec(), "region 1", probes=4)
    true_decay = 3.0 - 0.5e-4
    assert found.family == "decay" and found.level is None
    assert found.decay <= true_decay <= found.decay + found.decay_resolution
    assert found.decay_resolution == pytest.approx(4.0 / 2**4)
    assert "decay 2.75 1/s certifies" in found.advice and "the decay binds" in found.advice


def _decay_zero_ends(status, monkeypatch):
    """Make every synthesis at the decay 0 end with ``status`` (not certified); the others real."""
    import lpv.synthesis.relax as relax_module

    real = relax_module.synthesize

    def synthesize(groups, spec, **kwargs):
        found = real(groups, spec, **kwargs)
        if spec.decay != 0.0:
            return found
        return [dataclasses.replace(s, status=status, certified=False, family=None, K=None,
                                    X=None, message=f"{s.name}: attempt 1: {status}")
                for s in found]

    monkeypatch.setattr(relax_module, "synthesize", synthesize)


def test_a_decay_zero_without_a_verdict_still_bisects_to_the_known_decay(monkeypatch):
    # a solver error at the decay 0 says nothing about the larger decays: the bisection runs and
    # brackets the known largest decay 3 - epsilon/2, as when the decay 0 certifies
    _decay_zero_ends("solver_error", monkeypatch)
    found = relax([SCALAR], _scalar_spec(), "region 1", probes=4)
    true_decay = 3.0 - 0.5e-4
    assert found.family == "decay" and found.solves == 2 + 4
    assert found.decay <= true_decay <= found.decay + found.decay_resolution
    assert "decay 2.75 1/s certifies" in found.advice


def test_a_decay_zero_proved_infeasible_stops_the_decay_search(monkeypatch):
    _decay_zero_ends("infeasible", monkeypatch)
    found = relax([SCALAR], _scalar_spec(), "region 1", probes=4)
    assert found.decay is None and found.solves == 2
    assert "no decay in [0, 4] certifies" in found.advice


def test_the_least_level_is_the_known_one_and_the_level_is_said_to_bind():
    found = relax([SCALAR], _scalar_spec(decay=0.5, gamma=0.5), "region 1", probes=3)
    assert found.family == "bounded_real" and "the level binds" in found.advice
    assert found.level == pytest.approx(1 / np.sqrt(2), rel=2e-3)
    assert 0.5 < found.level
    assert found.decay is None and "no decay in [0, 0.5] certifies with gamma 0.5" in found.advice


@pytest.fixture(scope="module")
def small_design(vehicle):
    return design_regional(vehicle, RegionalSpec(**SMALL))


def test_an_inaccurate_region_is_advised_and_printed_without_a_stray_none(vehicle, monkeypatch,
                                                                          capsys):
    real = lpv.synthesis.regional.synthesize

    def inaccurate(groups, spec, **kwargs):   # the solver's verdict replaced; the plants are real
        return [dataclasses.replace(s, status="optimal_inaccurate", certified=False, family=None,
                                    K=None, X=None,
                                    message=f"{s.name}: attempt 1: optimal_inaccurate")
                for s in real(groups, spec, **kwargs)]

    monkeypatch.setattr(lpv.synthesis.regional, "synthesize", inaccurate)
    design = design_regional(vehicle, RegionalSpec(**SMALL))
    syn, found = design.regions[0].synthesis, design.regions[0].relaxation
    assert syn.status == "optimal_inaccurate" and syn.family is None   # nothing proved
    assert found.family is None and found.level <= 3.5 and 0.0 < found.decay < 0.5
    assert found.advice in syn.message and "no constraint family binds" in syn.message
    assert design.regions[0].as_dict()["relaxation"]["decay"] == found.decay
    from workbench.cli.lpv import _print_design
    _print_design(design, None)
    line = [t for t in capsys.readouterr().out.splitlines() if t.startswith("  region 1")][0]
    assert "(None)" not in line
    assert line.startswith("  region 1 [10, 15] deg, 2 points: optimal_inaccurate: ")


def test_a_design_with_no_certified_region_is_never_said_to_agree(vehicle, small_design):
    def uncertified(region):
        s = region.synthesis
        scs = dataclasses.replace(s.attempts[-1], solver="SCS")
        return dataclasses.replace(region, synthesis=dataclasses.replace(
            s, certified=False, family="certificate", residual=2.14e-5,
            attempts=(*s.attempts[:-1], scs)))

    bad = dataclasses.replace(small_design,
                              regions=tuple(uncertified(r) for r in small_design.regions))
    check = verify_design(vehicle, bad)
    assert check.agrees and check.compared == 0           # vacuously: nothing was compared
    text = agreement_summary(bad, check)
    assert "agrees" not in text and text.startswith("no region is certified")
    assert "SCS stopped at relative LMI residuals up to 2.14e-05" in text
    assert "cannot certify" in text
    good = verify_design(vehicle, small_design)
    assert agreement_summary(small_design, good) == ("agrees with the certificates of every region "
                                                     f"({good.compared} sweeps compared)")
    assert good.compared == len(small_design.regions[0].grid_deg)


def test_one_region_numbering_and_a_gain_on_every_region(small_design):
    frame = small_design.to_pandas()
    assert list(frame["region"]) == [1]
    region = small_design.regions[0]
    assert region.number == 1 and region.synthesis.name == "region 1" and region.index == 0
    assert region.K is region.synthesis.K and region.K.shape == (3, 9)
    assert isinstance(region.synthesis.attempts[0], Attempt)


def test_the_rate_bounded_summary_never_agrees_without_a_certificate():
    from workbench.cli.lpv_analyze import _agreement
    assert _agreement({"agrees": True}, True) == "agrees with the certificate"
    assert "agrees with" not in _agreement({"agrees": True}, False)
    assert _agreement({"agrees": False}, True).startswith("DISAGREES")
