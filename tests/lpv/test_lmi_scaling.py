"""The designed gain does not depend on the LMIs' scaling (lpv.synthesis.lmi, lpv.synthesis.lmi_scaling).

The objective (the moments' peaks per unit disturbance energy) and the
strictness margins are physical, so on the vehicle's design plants of one
region:

* a numerical scaling 10 or 0.1 times the automatic one, on the states or on the
  inputs, changes the gain by less than 1e-4 relative (matrix 2-norm);
* the plant written in other units (states or inputs times 10 or 0.1) gives the
  same gain in those units, because the automatic scaling follows the units;
* the hand-built ``RegionalSpec(lmi=LmiSpec(decay=0.8, gamma=2.0))`` certifies, since
  ``LmiSpec()`` and the regional default are now the same spec.
"""

from __future__ import annotations

import numpy as np
import pytest

from lpv.linearize import design_point
from lpv.synthesis.lmi import LinearPlant, LmiSpec, synthesize
from lpv.synthesis.lmi_scaling import automatic_scaling
from lpv.synthesis.regional import RegionalSpec, design_regional, region_grid

SPEC = LmiSpec()   # the printed parameters: gamma 3.5, decay 0.5, eps 1e-4


@pytest.fixture(scope="module")
def group(vehicle):
    grid = region_grid(RegionalSpec(points_per_region=2), 1)
    return [LinearPlant(dp.A, dp.B, dp.Bw, dp.C, dp.D, f"{dp.sigma_deg:g}")
            for dp in (design_point(vehicle, s) for s in grid)]


@pytest.fixture(scope="module")
def reference(group):
    res = synthesize([group], SPEC)[0]
    assert res.certified and [a.scaling for a in res.attempts] == ["balanced"], res.message
    return res


def _relative(K, K0):
    return float(np.linalg.norm(K - K0, 2) / np.linalg.norm(K0, 2))


@pytest.mark.parametrize("factor", [10.0, 0.1])
@pytest.mark.parametrize("which", ["state", "input"])
def test_a_tenfold_scaling_leaves_the_gain(group, reference, factor, which):
    auto = reference.attempts[0]
    tx = np.array(auto.state_scale) * (factor if which == "state" else 1.0)
    tu = np.array(auto.input_scale) * (factor if which == "input" else 1.0)
    res = synthesize([group], SPEC.replace(state_scale=tuple(tx), input_scale=tuple(tu)))[0]
    assert res.certified, res.message
    assert _relative(res.K, reference.K) < 1e-4
    # a solver error on the given scaling is retried with the automatic one, and says so
    assert [a.status for a in res.attempts] in (["optimal"], ["solver_error", "optimal"])
    assert res.effort == pytest.approx(reference.effort, rel=1e-6)


@pytest.mark.parametrize("factor", [10.0, 0.1])
def test_the_plant_in_other_units_gives_the_same_physical_gain(group, reference, factor):
    s = np.full(group[0].A.shape[0], factor)      # x' = s x: every state in other units
    states = [LinearPlant(s[:, None] * p.A / s[None, :], s[:, None] * p.B, s[:, None] * p.Bw, p.C / s[None, :],
                          p.D, p.label) for p in group]
    K_states = synthesize([states], SPEC)[0].K * s[None, :]        # back to the original units
    inputs = [LinearPlant(p.A, p.B / factor, p.Bw, p.C, p.D / factor, p.label) for p in group]   # u' = f u
    K_inputs = synthesize([inputs], SPEC)[0].K / factor
    assert _relative(K_states, reference.K) < 1e-6 and _relative(K_inputs, reference.K) < 1e-6
    scaled = automatic_scaling(states, SPEC)
    assert np.allclose(np.array(scaled.state), factor * np.array(reference.attempts[0].state_scale), rtol=1e-9)


def test_lmispec_defaults_are_the_regional_defaults():
    assert RegionalSpec().lmi == LmiSpec() and LmiSpec().state_scale is None


def test_a_hand_built_spec_certifies(vehicle):
    design = design_regional(vehicle, RegionalSpec(lmi=LmiSpec(decay=0.8, gamma=2.0)))
    assert design.certified, [r.synthesis.message for r in design.regions]
    for r in design.regions:
        assert min(p.decay for p in r.synthesis.points) >= 0.8
        assert max(p.hinf for p in r.synthesis.points) <= 2.0
    # one scaling for every region, chosen from the plants and reported
    scales = {r.synthesis.attempts[0].state_scale for r in design.regions}
    assert len(scales) == 1 and design.regions[0].synthesis.attempts[0].scaling == "balanced"
