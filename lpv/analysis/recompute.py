"""Every figure of a stored design recomputed from its gains, on plants of the current model.

A design read back from a file (the design cache, :mod:`lpv.cache`) carries figures - decay
rates, H-infinity norms, LMI residuals, efforts, closed-loop poles - that whoever wrote the file
may have edited together with the gain. The functions here trust none of them:

* the design points are linearised afresh from the current model, and the stored ones must equal
  them (:data:`PLANT_RTOL`); so must the trim table the schedule flies;
* the region layout (limits, grid, names) must be the one the design's own spec gives;
* per region, the closed-loop figures of the stored gain ``K`` on those plants are recomputed
  (``-max Re eig(A + B K)``, the H-infinity norm of ``d -> z``, the largest pole modulus), and so
  are the LMI residual of the stored certificate ``X`` with ``Y = K X``, ``rho``, the effort and the
  scaled gain norm; a region stored as certified must still be certified by them
  (:data:`lpv.synthesis.lmi.RESIDUAL_TOL`, :data:`lpv.synthesis.lmi.VERIFY_RTOL`, the spec's pole
  disk), and the stored figures must equal the recomputed ones (:data:`FIGURE_RTOL`), else the file
  was edited;
* an LQR gain must solve the Riccati equation of its region's plant (:data:`LQR_RTOL`), checked
  by its optimality condition on the closed loop's Lyapunov solution, which needs no Riccati
  solver (SciPy's and python-control's part by more than that tolerance where Q is large); its
  stored poles must be the closed loop's (:data:`LQR_POLE_RTOL`).

The design returned carries the recomputed closed-loop figures (decay, H-infinity norm per
design point), ``rho`` and effort in place of the stored ones, so what is printed of it is true
of the gain it flies; the stored LMI residual and scaled gain norm must equal the recomputed ones
(:data:`RESIDUAL_ATOL`, :data:`FIGURE_RTOL`; their recomputation from the physical ``X`` and
``K`` differs from the solver's in the last bits, so the stored values are kept, to keep a hit
bit-exact). What cannot be told apart: an edit that keeps every
figure consistent *and* the LMIs satisfied is a certified design of the same spec on the same
plants, and is accepted as one.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg

from lpv.analysis.hinf import hinf_norm
from lpv.linearize import design_point, trim
from lpv.synthesis.lmi import RESIDUAL_TOL, VERIFY_RTOL, PointResult
from lpv.synthesis.lmi_problem import LinearPlant, residual, scale_plant
from lpv.synthesis.regional import region_grid

__all__ = [
    "FIGURE_RTOL",
    "LQR_RTOL",
    "PLANT_RTOL",
    "RESIDUAL_ATOL",
    "recompute_lqr",
    "recompute_regional",
]

#: Relative tolerance of a stored linearisation or trim against the fresh one of the current model.
PLANT_RTOL = 1e-9
#: Relative tolerance of a stored figure against the one recomputed from the stored gain.
FIGURE_RTOL = 1e-9
#: Largest difference between a stored relative LMI residual and the recomputed one [-].
RESIDUAL_ATOL = 1e-9
#: Relative tolerance of a stored LQR gain's optimality condition ``K = -R^-1 B' P`` [-], plus
#: :data:`LQR_COND_RTOL` per unit of the condition number of ``P``: a gain solved to working
#: accuracy meets it with a residual that grows with that conditioning (7e-10 at cond(P) = 930,
#: 2e-5 at 1.1e4 for Q x 1e4, the family's end), where a gain x 1.05 leaves 4.7e-2
LQR_RTOL = 1e-6
LQR_COND_RTOL = 1e-8
#: Relative tolerance of stored LQR poles against the eigenvalues of ``A + B K`` [-]: looser than
#: the gain's, because the eigenvalues of a strongly non-normal closed loop (Q x 1e4) are
#: ill-conditioned, and python-control's returned poles part from ``eig(A + B K)`` by ~1e-5
LQR_POLE_RTOL = 1e-4


def _is_lqr_optimal(A, B, Q, R, K) -> bool:
    """Whether ``u = K x`` is the LQR gain of ``(A, B, Q, R)``, whichever solver made it.

    The closed loop's cost matrix ``P`` solves the Lyapunov equation
    ``(A + B K)' P + P (A + B K) + Q + K' R K = 0``; the gain is optimal when it is also
    stationary, ``K = -R^-1 B' P``, to :data:`LQR_RTOL` (plus :data:`LQR_COND_RTOL` x cond(P)) of
    ``|K|``. No Riccati solver is asked, so
    two solvers that part in their last digits (SciPy's and SLICOT's, at large Q) agree.
    """
    K = np.asarray(K, dtype=float)
    Acl = A + B @ K
    if not np.all(np.isfinite(K)) or np.max(np.linalg.eigvals(Acl).real) >= 0.0:
        return False
    P = scipy.linalg.solve_continuous_lyapunov(Acl.T, -(Q + K.T @ R @ K))
    return _close(K, -np.linalg.solve(R, B.T @ P), LQR_RTOL + LQR_COND_RTOL * np.linalg.cond(P))


def _close(a, b, rtol: float) -> bool:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        return False
    scale = max(
        float(np.max(np.abs(a), initial=0.0)), float(np.max(np.abs(b), initial=0.0)), 1e-300
    )
    return bool(np.max(np.abs(a - b), initial=0.0) <= rtol * scale)


def _same_figure(stored, fresh) -> bool:
    if stored is None or fresh is None:
        return stored is None and fresh is None
    if np.isinf(fresh) or np.isinf(stored):
        return bool(stored == fresh)
    return _close(stored, fresh, FIGURE_RTOL)


def _point_difference(fresh, stored) -> str:
    """'' when a stored design point is the fresh one of the current model, else what differs."""
    for name in ("A", "B", "Bw", "C", "D", "A_plant", "B_plant"):
        if not _close(getattr(stored, name), getattr(fresh, name), PLANT_RTOL):
            return f"its {name} at {fresh.sigma_deg:g} deg is not the current model's"
    if not _close(stored.trim.u, fresh.trim.u, PLANT_RTOL):
        return f"its trim at {fresh.sigma_deg:g} deg is not the current model's"
    return ""


def _fresh_points(nominal, sigmas, weights, attitude_deg, stored) -> tuple[dict, str]:
    """Fresh design points at ``sigmas`` and '' (or why the stored ones differ)."""
    fresh = {}
    for s, dp in zip(sigmas, stored):
        if not np.isfinite(dp.sigma_deg) or round(float(dp.sigma_deg), 9) != round(float(s), 9):
            return {}, f"its design point {dp.sigma_deg!r} deg is not on its grid"
        new = design_point(
            nominal, float(s), weights=weights, attitude_deg=np.asarray(attitude_deg)
        )
        why = _point_difference(new, dp)
        if why:
            return {}, why
        fresh[round(float(s), 9)] = new
    return fresh, ""


def _trim_difference(nominal, design, fresh: dict, attitude_deg) -> str:
    sig, u = np.asarray(design.trim_sigma_deg, dtype=float), np.asarray(design.trim_u, dtype=float)
    if sig.ndim != 1 or u.shape != (sig.size, 3) or not np.all(np.isfinite(sig)):
        return "its trim table has the wrong shape"
    for s, row in zip(sig, u):
        known = fresh.get(round(float(s), 9))
        if known is not None:
            expected = known.trim.u
        else:
            expected = trim(nominal, float(s), np.asarray(attitude_deg)).u
        if not _close(row, expected, PLANT_RTOL):
            return f"its trim table at {s:g} deg is not the current model's trim"
    return ""


def _closed_loop(points, K, pole_disk):
    """Per plant: PointResult of ``K`` and the largest closed-loop pole modulus [rad/s]."""
    results, radius = [], 0.0
    for dp in points:
        Acl = dp.A + dp.B @ K
        poles = np.linalg.eigvals(Acl)
        radius = max(radius, float(np.max(np.abs(poles))))
        results.append(
            PointResult(
                f"sigma={dp.sigma_deg:.6g}deg",
                float(-np.max(poles.real)),
                hinf_norm(Acl, dp.Bw, dp.C + dp.D @ K).value,
            )
        )
    return tuple(results), radius


def _recompute_synthesis(syn, points, lmi):
    """The synthesis with its figures recomputed from ``syn.K`` and ``syn.X``, and '' or why not."""
    K = np.asarray(syn.K, dtype=float)
    if K.shape != (points[0].B.shape[1], points[0].A.shape[0]) or not np.all(np.isfinite(K)):
        return None, "its gain is not a finite matrix of the design's shape"
    results, radius = _closed_loop(points, K, lmi.pole_disk)
    changes = {"points": results}
    if not syn.certified:
        return dataclasses.replace(syn, **changes), ""
    last = syn.last_attempt
    X = None if syn.X is None else np.asarray(syn.X, dtype=float)
    gamma = syn.gamma
    if (
        last is None
        or X is None
        or X.shape != (K.shape[1],) * 2
        or not np.all(np.isfinite(X))
        or gamma is None
        or not np.isfinite(gamma)
        or gamma <= 0
    ):
        return None, "it is stored as certified without a finite certificate X and level"
    if lmi.gamma is not None and gamma != lmi.gamma:
        return None, f"its level {gamma!r} is not the spec's {lmi.gamma!r}"
    tx, tu = np.asarray(last.state_scale, dtype=float), np.asarray(last.input_scale, dtype=float)
    fits = tx.shape == (K.shape[1],) and tu.shape == (K.shape[0],)
    if not (fits and np.all(tx > 0) and np.all(tu > 0)):
        return None, "its LMI scaling does not fit the design"
    scaled = [scale_plant(LinearPlant(dp.A, dp.B, dp.Bw, dp.C, dp.D), tx, tu) for dp in points]
    Xs, Ys = X / np.outer(tx, tx), (K @ X) / np.outer(tu, tx)
    fresh_residual = residual(scaled, lmi, Xs, Ys, gamma)
    gain_norm = float(np.linalg.norm(K * tx[None, :] / tu[:, None], 2))
    rho = float(np.trace(K @ X @ K.T)) if lmi.gamma is not None else None
    changes.update(rho=rho, effort=None if rho is None else float(np.sqrt(gamma * rho)))
    if not fresh_residual <= RESIDUAL_TOL:
        return None, (
            f"its certificate X does not hold for its gain (relative LMI residual "
            f"{fresh_residual:.3g} > {RESIDUAL_TOL:g})"
        )
    for pr in results:
        meets = pr.decay >= lmi.decay * (1 - VERIFY_RTOL) - 1e-9 and pr.hinf <= gamma * (
            1 + VERIFY_RTOL
        )
        if not meets:
            return None, (
                f"its gain misses the certified decay {lmi.decay:g} or level {gamma:.6g} "
                f"at {pr.label} (decay {pr.decay:.6g}, H-inf {pr.hinf:.6g})"
            )
    if lmi.pole_disk is not None and not radius <= lmi.pole_disk * (1 + VERIFY_RTOL):
        return None, (
            f"its closed-loop poles leave the disk |s| < {lmi.pole_disk:g} (|s| = {radius:.6g})"
        )
    pairs = [(p.decay, q.decay) for p, q in zip(syn.points, results)]
    pairs += [(p.hinf, q.hinf) for p, q in zip(syn.points, results)]
    pairs += [
        (syn.rho, changes["rho"]),
        (syn.effort, changes["effort"]),
        (syn.gain_norm_scaled, gain_norm),
    ]
    consistent = (
        len(syn.points) == len(results)
        and all(_same_figure(a, b) for a, b in pairs)
        and syn.residual is not None
        and abs(syn.residual - fresh_residual) <= RESIDUAL_ATOL
    )
    if not consistent:
        return None, "its stored figures are not those of its stored gain"
    return dataclasses.replace(syn, **changes), ""


def recompute_regional(nominal, design):
    """A regional design with every figure recomputed from its gains on the current model's plants.

    Parameters
    ----------
    nominal : VehicleModel
        The model the design is said to be made for (its plants are linearised afresh).
    design : RegionalDesign
        The design read back.

    Returns
    -------
    design : RegionalDesign or None
        The design with each region's closed-loop figures, residual, ``rho``, effort and scaled
        gain norm replaced by the recomputed ones; None when it cannot be trusted.
    why : str
        ``""``, or one sentence naming the region and what does not hold.
    """
    spec = design.spec
    if len(design.regions) != spec.n_regions:
        return None, f"it has {len(design.regions)} regions where its spec has {spec.n_regions}"
    fresh_all: dict = {}
    regions = []
    for j, r in enumerate(design.regions):
        name = f"region {j + 1}"
        grid = region_grid(spec, j)
        layout_ok = (
            r.index == j
            and r.synthesis.name == name
            and tuple(r.limits_deg) == spec.region_limits_deg(j)
            and np.array_equal(np.asarray(r.grid_deg, dtype=float), grid)
        )
        if not layout_ok:
            return None, f"{name}: its limits, grid or name are not those of its spec"
        if not r.points:
            if r.synthesis.certified or r.synthesis.K is not None:
                return None, f"{name}: it has a gain but no design points"
            regions.append(r)
            continue
        if len(r.points) != grid.size:
            return None, f"{name}: it has {len(r.points)} design points for {grid.size} grid sweeps"
        fresh, why = _fresh_points(nominal, grid, spec.weights, spec.attitude_deg, r.points)
        if why:
            return None, f"{name}: {why}"
        fresh_all.update(fresh)
        if r.synthesis.K is None:
            if r.synthesis.certified:
                return None, f"{name}: it is stored as certified without a gain"
            regions.append(r)
            continue
        syn, why = _recompute_synthesis(r.synthesis, r.points, spec.lmi)
        if why:
            return None, f"{name}: {why}"
        regions.append(dataclasses.replace(r, synthesis=syn))
    why = _trim_difference(nominal, design, fresh_all, spec.attitude_deg)
    if why:
        return None, why
    return dataclasses.replace(design, regions=tuple(regions)), ""


def recompute_lqr(nominal, design):
    """An LQR design checked: its gains solve their Riccati equations, its poles are theirs.

    Parameters
    ----------
    nominal : VehicleModel
        The model the design is said to be made for.
    design : LqrDesign
        The design read back.

    Returns
    -------
    design : LqrDesign or None
        The design (its poles equal the recomputed ones to :data:`LQR_RTOL`); None when it cannot
        be trusted.
    why : str
        ``""``, or one sentence naming the region and what does not hold.
    """
    spec = design.spec
    lay = spec.layout
    Q, R = spec.weights()
    if len(design.regions) != lay.n_regions:
        return None, f"it has {len(design.regions)} regions where its spec has {lay.n_regions}"
    fresh_all, regions = {}, []
    for j, r in enumerate(design.regions):
        name = f"region {j + 1}"
        a, b = lay.region_limits_deg(j)
        if r.index != j or tuple(r.limits_deg) != (a, b):
            return None, f"{name}: its limits are not those of its spec"
        fresh, why = _fresh_points(
            nominal, [0.5 * (a + b)], lay.weights, lay.attitude_deg, [r.point]
        )
        if why:
            return None, f"{name}: {why}"
        fresh_all.update(fresh)
        for s in (a, b):
            if round(s, 9) not in fresh_all:
                fresh_all[round(s, 9)] = design_point(
                    nominal, s, weights=lay.weights, attitude_deg=np.asarray(lay.attitude_deg)
                )
        K = np.asarray(r.K, dtype=float)
        dp = r.point
        if not _is_lqr_optimal(dp.A, dp.B, Q, R, K):
            return None, f"{name}: its gain does not solve the Riccati equation of its plant"
        poles = np.sort_complex(np.linalg.eigvals(dp.A + dp.B @ K))
        stored = np.sort_complex(np.asarray(r.poles).astype(complex).ravel())
        same = stored.shape == poles.shape and _close(
            stored.view(float), poles.view(float), LQR_POLE_RTOL
        )
        if not same:
            return None, f"{name}: its stored poles are not those of its gain"
        regions.append(r)
    why = _trim_difference(nominal, design, fresh_all, lay.attitude_deg)
    if why:
        return None, why
    return dataclasses.replace(design, regions=tuple(regions)), ""
