"""Tests of the ref [9] regional design (lpv.synthesis.regional), its schedule and its verification.

With the printed parameters (gamma = 3.5, lambda = 0.5, eps = 1e-4, n_c = 4,
sigma in [5, 25] deg) every region must be certified, and the fine-grid
verification - re-linearised plants, the compiled schedule with its blends,
eigenvalues and Hamiltonian H-infinity norms, no LMI - must confirm decay >= lambda
and H-inf <= gamma everywhere. Infeasibility has an analytic witness: with the
integral state every stabilising gain gives T_ud(0) = -I (the integrator
forces the moment to cancel a constant disturbance), so ||T_zd|| >= W_u and
any gamma < W_u = 1 is infeasible.
"""

from __future__ import annotations

import numpy as np
import pytest

from lpv.linearize import Weights, design_point
from lpv.synthesis.lmi import RESIDUAL_TOL, LmiSpec
from lpv.synthesis.regional import RegionalSpec, design_regional, region_grid
from lpv.controllers.schedule import blend_weight, scheduled_gain, scheduled_trim
from lpv.analysis.verify import verify_design
from nonlinear.vehicle import DEG
from safeio.errors import ConfigError

PRINTED = {"gamma": 3.5, "decay": 0.5, "epsilon": 1e-4, "n_regions": 4, "range": (5.0, 25.0)}


def test_printed_parameters_are_the_default(ref9_design):
    spec = ref9_design.spec
    assert (spec.lmi.gamma, spec.lmi.decay, spec.lmi.epsilon) == (PRINTED["gamma"], PRINTED["decay"], PRINTED["epsilon"])
    assert spec.n_regions == PRINTED["n_regions"] and spec.sweep_range_deg == PRINTED["range"]
    assert spec.width_deg == 5.0   # delta_sigma


def test_every_region_of_the_default_design_is_certified(ref9_design):
    for r in ref9_design.regions:
        s = r.synthesis
        assert s.status == "optimal" and s.certified, s.message
        assert s.gamma <= PRINTED["gamma"] and s.residual <= RESIDUAL_TOL
        # at the design grid: recomputed decay and level meet the certificate
        assert min(p.decay for p in s.points) >= PRINTED["decay"]
        assert max(p.hinf for p in s.points) <= PRINTED["gamma"]
        lo, hi = r.limits_deg
        assert {lo, 0.5 * (lo + hi), hi} <= set(r.grid_deg)


def test_grids_share_the_overlap_band_points():
    spec = RegionalSpec()
    for k, b in enumerate(spec.boundaries_deg):
        band = {b - 1.0, b, b + 1.0}
        assert band <= set(region_grid(spec, k)) and band <= set(region_grid(spec, k + 1))


def test_fine_grid_verification_confirms_the_certificates(ref9_verification):
    v = ref9_verification
    assert v.sigma_deg[0] == 5.0 and v.sigma_deg[-1] == 25.0 and v.sigma_deg.size >= 81
    assert v.agrees and not v.violations
    assert v.min_decay >= PRINTED["decay"] and v.max_hinf <= PRINTED["gamma"]
    # the 25 Hz actuators, neglected by the design model, barely move the slow poles
    assert np.min(v.decay_with_actuators) >= PRINTED["decay"]


def test_strict_mode_shares_the_certificate_and_certifies_the_blends(vehicle, strict_design):
    assert strict_design.certified
    X = [r.synthesis.X for r in strict_design.regions]
    for Xj in X[1:]:
        assert np.allclose(Xj, X[0])
    v = verify_design(vehicle, strict_design)
    band_points = [s for b in strict_design.spec.boundaries_deg for s in (b - 1.0, b, b + 1.0)]
    assert set(band_points) <= set(v.sigma_deg[v.covered].tolist())   # blends are covered in strict mode
    assert v.agrees and v.min_decay >= PRINTED["decay"] and v.max_hinf <= PRINTED["gamma"]
    # and directly: every blend at a shared band point, re-linearised
    table = strict_design.schedule_table()
    for b in strict_design.spec.boundaries_deg:
        dp = design_point(vehicle, b)
        for w in np.linspace(0.0, 1.0, 5):
            k = int(np.searchsorted(strict_design.spec.boundaries_deg, b))
            K = w * strict_design.regions[k].synthesis.K + (1 - w) * strict_design.regions[k + 1].synthesis.K
            assert -np.max(np.linalg.eigvals(dp.A + dp.B @ K).real) >= PRINTED["decay"]
        assert np.allclose(scheduled_gain(b * DEG, table), 0.5 * (strict_design.regions[k].synthesis.K
                                                               + strict_design.regions[k + 1].synthesis.K))


def test_schedule_switches_and_blends_as_specified(ref9_design):
    table = ref9_design.schedule_table()
    K = ref9_design.gains
    for j, r in enumerate(ref9_design.regions):
        mid = 0.5 * sum(r.limits_deg)
        assert np.array_equal(scheduled_gain(mid * DEG, table), K[j])
    b = ref9_design.spec.boundaries_deg[0]
    for s in np.linspace(b - 1.0, b + 1.0, 9):
        w = blend_weight(s * DEG, b * DEG, 1.0 * DEG)
        assert w == pytest.approx((b + 1.0 - s) / 2.0)
        assert np.allclose(scheduled_gain(s * DEG, table), w * K[0] + (1 - w) * K[1])
    # beyond the range the end regions hold
    assert np.array_equal(scheduled_gain(0.0, table), K[0])
    assert np.array_equal(scheduled_gain(40 * DEG, table), K[-1])


def test_trim_feedforward_interpolates_the_trim(vehicle, ref9_design):
    table = ref9_design.schedule_table()
    for s in (5.0, 10.0, 12.5, 21.0):   # table points: exact
        assert np.allclose(scheduled_trim(s * DEG, table), design_point(vehicle, s).trim.u, atol=1e-9)
    # between table points the trim moment is smooth in sigma: linear interpolation within 0.1 N m
    for s in (6.1, 13.3, 23.7):
        assert np.allclose(scheduled_trim(s * DEG, table), design_point(vehicle, s).trim.u, atol=0.1)


def test_gamma_below_the_integral_action_bound_is_reported_infeasible(vehicle):
    # SCS proves the infeasibility; Clarabel fails on this problem with either scaling, and
    # that must be reported as a solver error, never as infeasibility
    statuses = {}
    for solver in ("SCS", "CLARABEL"):
        spec = RegionalSpec(sweep_range_deg=(10.0, 15.0), n_regions=1, points_per_region=2,
                            lmi=LmiSpec(decay=0.5, gamma=0.9, solver=solver), weights=Weights(W_u=1.0))
        d = design_regional(vehicle, spec)
        s = statuses[solver] = d.regions[0].synthesis
        assert not d.certified and s.K is None and "region 1" in s.message
        with pytest.raises(ConfigError, match="region 1"):
            d.schedule_table()
    scs, clarabel = statuses["SCS"], statuses["CLARABEL"]
    assert scs.status in ("infeasible", "infeasible_inaccurate") and scs.family == "bounded_real"
    assert "infeasible on their own" in scs.message
    if clarabel.status == "solver_error":
        assert clarabel.family is None and "infeasible" not in clarabel.message
        assert [a.status for a in clarabel.attempts] == ["solver_error", "solver_error"]
    else:
        assert clarabel.status in ("infeasible", "infeasible_inaccurate") and clarabel.family == "bounded_real"


def test_sweep_range_outside_the_model_is_reported_not_solved(vehicle):
    d = design_regional(vehicle, RegionalSpec(sweep_range_deg=(40.0, 70.0), n_regions=3, overlap_deg=1.0))
    status = [r.synthesis.status for r in d.regions]
    assert status[-1] == "outside_model_range" and d.regions[-1].synthesis.family == "model_range"
    assert d.regions[-1].synthesis.n_solves == 0
    assert status[0] == "optimal"


def test_trim_beyond_the_surface_limit_is_reported(vehicle):
    weak = vehicle.replace(surface_moment_max=(5.0, 5.0, 5.0))   # M_SG alone is 40 N m at 20 deg
    d = design_regional(weak, RegionalSpec(sweep_range_deg=(15.0, 25.0), n_regions=2))
    assert [r.synthesis.status for r in d.regions] == ["trim_infeasible"] * 2
    assert all(r.synthesis.family == "trim" for r in d.regions)


@pytest.mark.parametrize("kwargs, field", [
    ({"n_regions": 0}, "lpv.n_regions"), ({"sweep_range_deg": (25.0, 5.0)}, "lpv.sweep_range_deg"),
    ({"overlap_deg": 3.0}, "lpv.overlap_deg"), ({"points_per_region": 1}, "lpv.points_per_region"),
    ({"attitude_deg": (0.0, 89.0, 0.0)}, "lpv.attitude_deg"),
])
def test_bad_regional_arguments_are_config_errors(kwargs, field):
    with pytest.raises(ConfigError) as err:
        RegionalSpec(**kwargs)
    assert err.value.field == field


def test_regional_design_to_pandas_is_its_regions(ref9_design):
    frame = ref9_design.to_pandas()
    # one numbering: from 1, as in the regions' names and every message
    assert list(frame["region"]) == [r.number for r in ref9_design.regions] == [1, 2, 3, 4]
    names = [r.synthesis.name for r in ref9_design.regions]
    assert names == [f"region {n}" for n in frame["region"]]
    assert all(r.K is r.synthesis.K for r in ref9_design.regions)
    assert frame["certified"].all() and (frame["gamma"] <= 3.5).all() and (frame["decay"] >= 0.5).all()
    for (_, row), r in zip(frame.iterrows(), ref9_design.regions):
        assert row["gain_norm"] == pytest.approx(np.linalg.svd(r.synthesis.K, compute_uv=False)[0], rel=1e-12)
