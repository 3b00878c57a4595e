"""Tests of lpv.synthesis.lmi: LMI state-feedback synthesis against Riccati answers and recomputed figures.

* Minimised gamma equals the optimal H-infinity state-feedback level from the
  Riccati equation (lpv.analysis.hinf.state_feedback_level, an independent method)
  within 1 % on textbook plants.
* Every certified design is re-checked without LMIs: eigenvalues (decay and
  disk) and the Hamiltonian H-infinity norm at every plant of the group; the gain
  bound against the 2-norm of the scaled gain.
* Strict (shared-certificate) designs: every convex blend of two groups' gains
  meets the decay rate at the plants they share.
* Infeasible specifications give structured results naming the constraint family.
"""

from __future__ import annotations

import numpy as np
import pytest

from lpv.analysis.hinf import hinf_norm, state_feedback_level
from lpv.synthesis.lmi import LinearPlant, LmiSpec, synthesize
from safeio.errors import ConfigError


def _plant(A, B, Bw, C1, r, label=""):
    A, B, Bw, C1 = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (A, B, Bw, C1))
    n, m = A.shape[0], B.shape[1]
    C = np.vstack([C1, np.zeros((m, n))])
    D = np.vstack([np.zeros((C1.shape[0], m)), r * np.eye(m)])
    return LinearPlant(A, B, Bw, C, D, label=label)


TEXTBOOK = {
    "scalar": _plant([[-2.0]], [[3.0]], [[1.0]], [[1.0]], 1.0),
    "mass_spring_damper": _plant([[0, 1], [-2, -0.5]], [[0], [1]], [[0], [1]], [[1, 0]], 1.0),
    "inverted_mass_spring": _plant([[0, 1], [2, -0.5]], [[0], [1]], [[0], [1]], [[1, 0]], 1.0),
    "dc_motor": _plant([[-10, 1, 0], [0, -0.1, 1], [0, -0.05, -2]], [[0], [0], [1]], [[1], [0], [0]],
                       [[1, 0, 0], [0, 1, 0]], 0.5),
    "two_mass": _plant([[0, 0, 1, 0], [0, 0, 0, 1], [-1, 1, -0.1, 0.1], [1, -1, 0.1, -0.1]],
                       [[0], [0], [1], [0]], [[0], [0], [0], [1]], [[0, 1, 0, 0]], 1.0),
    "mimo": _plant([[-1, 2, 0], [0, -3, 1], [1, 0, -2]], [[1, 0], [0, 1], [1, 1]], [[1], [0], [1]],
                   np.eye(3), 1.0),
}


UNIT_SCALES = {name: {"state_scale": (1.0,) * pl.dims[0], "input_scale": (1.0,) * pl.dims[1]}
               for name, pl in TEXTBOOK.items()}

# optimum attained with a finite gain / only approached as |K| -> infinity
ATTAINED = ("scalar", "mass_spring_damper", "dc_motor", "mimo")
UNATTAINED = ("inverted_mass_spring", "two_mass")


@pytest.mark.parametrize("name", ATTAINED)
def test_minimised_gamma_matches_riccati_level(name):
    pl = TEXTBOOK[name]
    level = state_feedback_level(pl.A, pl.B, pl.Bw, pl.C, pl.D)
    res = synthesize([[pl]], LmiSpec(decay=0.0, gamma=None, epsilon=1e-9))[0]
    assert res.status == "optimal" and res.certified, res.message
    assert res.gamma == pytest.approx(level, rel=0.01)
    # the gain really achieves the certified level
    assert res.points[0].hinf <= res.gamma * (1 + 1e-6)


@pytest.mark.parametrize("name", UNATTAINED)
def test_bounded_gain_levels_decrease_to_the_riccati_level(name):
    pl = TEXTBOOK[name]
    level = state_feedback_level(pl.A, pl.B, pl.Bw, pl.C, pl.D)
    gammas = []
    for kappa in (10.0, 30.0, 100.0):
        # the gain bound is stated in the scaled coordinates: unit scales make it ||K||_2
        res = synthesize([[pl]], LmiSpec(decay=0.0, gamma=None, epsilon=1e-9, gain_bound=kappa,
                                         **UNIT_SCALES[name]))[0]
        assert res.certified, res.message
        assert res.gain_norm_scaled <= kappa * (1 + 1e-6)
        gammas.append(res.gamma)
    assert gammas[0] > gammas[1] > gammas[2] >= level * (1 - 1e-6)   # nothing beats the Riccati optimum
    assert gammas[2] == pytest.approx(level, rel=0.03)


def test_unbounded_gains_are_not_certified_blindly():
    # optimum 1 approached only with infinite gain: the free LMI returns |K| ~ 1e8, whose
    # recomputed closed loop must either meet the certificate or be flagged
    pl = TEXTBOOK["inverted_mass_spring"]
    res = synthesize([[pl]], LmiSpec(decay=0.0, gamma=None, epsilon=1e-9))[0]
    meets = res.points[0].hinf <= res.gamma * (1 + 1e-4)
    assert res.certified == meets
    if not res.certified:
        assert res.family == "certificate" and "bound the gain" in res.message


def _group(shift):
    # a family of lightly damped oscillators: the grid points of one "region"
    return [_plant([[0, 1], [-(2 + s), -0.2 + 0.1 * s]], [[0], [1 + 0.2 * s]], [[0], [1]], [[1, 0]], 0.5,
                   label=f"s={s:g}") for s in shift]


@pytest.mark.parametrize("gamma, decay, disk", [(2.0, 0.5, None), (1.5, 1.0, 8.0), (None, 0.3, 5.0)])
def test_certified_design_is_verified_without_lmis(gamma, decay, disk):
    group = _group([-0.5, 0.0, 0.5, 1.0])
    spec = LmiSpec(decay=decay, gamma=gamma, epsilon=1e-5, pole_disk=disk, gain_bound=20.0 if gamma is None else None)
    res = synthesize([group], spec)[0]
    assert res.certified, res.message
    assert np.allclose(res.X, res.X.T) and np.min(np.linalg.eigvalsh(res.X)) > 0
    for pl, pr in zip(group, res.points):
        ev = np.linalg.eigvals(pl.A + pl.B @ res.K)
        assert -np.max(ev.real) >= decay and pr.decay == pytest.approx(-np.max(ev.real))
        if disk is not None:
            assert np.max(np.abs(ev)) < disk
        h = hinf_norm(pl.A + pl.B @ res.K, pl.Bw, pl.C + pl.D @ res.K).value
        assert h <= res.gamma * (1 + 1e-6)
    if gamma is not None:
        assert res.gamma <= gamma * (1 + 1e-9)
    else:
        assert res.gain_norm_scaled <= 20.0 * (1 + 1e-6)


def test_scaling_changes_conditioning_not_answer():
    pl = TEXTBOOK["dc_motor"]
    plain = synthesize([[pl]], LmiSpec(decay=0.2, gamma=None, epsilon=1e-9, gain_bound=None))[0]
    scaled = synthesize([[pl]], LmiSpec(decay=0.2, gamma=None, epsilon=1e-9, state_scale=(10.0, 0.1, 1.0),
                                        input_scale=(5.0,)))[0]
    assert scaled.certified and plain.certified
    assert scaled.gamma == pytest.approx(plain.gamma, rel=1e-3)


def test_shared_certificate_makes_every_blend_stable():
    low, high = _group([-0.5, 0.0, 0.5]), _group([0.5, 1.0, 1.5])
    spec = LmiSpec(decay=0.8, gamma=3.0, epsilon=1e-5)
    r1, r2 = synthesize([low, high], spec, shared_certificate=True)
    assert r1.certified and r2.certified and r1.shared_with == (r1.name, r2.name)
    assert np.allclose(r1.X, r2.X)
    shared = [pl for pl in low if pl.label in {p.label for p in high}]
    assert shared
    for pl in shared:
        for w in np.linspace(0.0, 1.0, 11):
            K = w * r1.K + (1 - w) * r2.K
            assert -np.max(np.linalg.eigvals(pl.A + pl.B @ K).real) >= 0.8
            assert hinf_norm(pl.A + pl.B @ K, pl.Bw, pl.C + pl.D @ K).value <= 3.0 * (1 + 1e-6)


@pytest.mark.parametrize("spec, family", [
    (LmiSpec(decay=0.5, gamma=0.05), "bounded_real"),          # gamma far too small
    (LmiSpec(decay=2.0, gamma=None, pole_disk=1.0), "pole_disk"),   # disk inside the decay line
    (LmiSpec(decay=1.0, gamma=None, gain_bound=0.05), "gain_bound"),
])
def test_infeasible_specifications_are_structured_results(spec, family):
    res = synthesize([_group([0.0, 0.5])], spec, names=["region 7"])[0]
    assert res.status in ("infeasible", "infeasible_inaccurate")
    assert not res.certified and res.K is None and res.X is None
    assert res.family == family
    assert "region 7" in res.message and family in res.message


@pytest.mark.parametrize("kwargs, field", [
    ({"decay": -1.0}, "lmi.decay"), ({"gamma": 0.0}, "lmi.gamma"), ({"epsilon": 0.0}, "lmi.epsilon"),
    ({"epsilon": 2.0}, "lmi.epsilon"), ({"pole_disk": -3.0}, "lmi.pole_disk"),
    ({"gain_bound": float("nan")}, "lmi.gain_bound"), ({"solver": "MOSEK"}, "lmi.solver"),
    ({"state_scale": (1.0, -1.0)}, "lmi.state_scale.1"), ({"state_scale": ()}, "lmi.state_scale"),
    ({"decay": True}, "lmi.decay"),
])
def test_bad_specification_is_a_config_error(kwargs, field):
    with pytest.raises(ConfigError) as err:
        LmiSpec(**kwargs)
    assert err.value.field == field


def test_bad_groups_are_config_errors():
    pl = TEXTBOOK["scalar"]
    with pytest.raises(ConfigError, match="dimensions"):
        synthesize([[pl, TEXTBOOK["mimo"]]], LmiSpec())
    with pytest.raises(ConfigError, match="state_scale"):
        synthesize([[pl]], LmiSpec(state_scale=(1.0, 2.0)))
    with pytest.raises(ConfigError, match="shape"):
        LinearPlant(np.eye(2), np.ones((3, 1)), np.ones((2, 1)), np.ones((1, 2)), np.zeros((1, 1)))
