"""Re-check every certificate of an ``lpv design --json`` file with NumPy and SciPy alone.

The design file holds, per grid point, the design model ``A, B, Bw, C, D``,
the gain ``K`` and the scaling the LMIs were solved in, and per region the
certificate ``X`` (physical coordinates) and the certified figures. From
these alone, this module recomputes for every certified region:

* the relative residual of every LMI (the certificate ``X > 0``, decay,
  pole disk, bounded real, gain bound; the forms of the design's LMIs, with
  ``Y = K X`` in the scaled coordinates ``X~ = T_x^-1 X T_x^-1``,
  ``Y~ = T_u^-1 Y T_x^-1``), which must be at most ``1e-6``;
* at every grid point the closed-loop decay rate ``-max Re eig(A + B K)`` and
  the H-infinity norm of ``d -> z``, ``(C + D K)(sI - A - B K)^-1 Bw``, by the
  Hamiltonian level-set method, which must meet the certified decay and level;
* the effort ``sqrt(gamma trace(K X K^T))`` and the scaled gain norm
  ``||T_u^-1 K T_x||_2``.

It imports nothing of the workbench, so it can be copied next to a design
file and run on its own: ``python recheck.py design.json`` (or
``python -m lpv.recheck design.json``) prints one line per region and exits
with status 1 if a certificate fails or disagrees with the file's figures.
"""

from __future__ import annotations

import json
import sys

import numpy as np
import scipy.linalg

__all__ = ["recheck", "hinf_norm", "RESIDUAL_TOL", "FIGURE_RTOL"]

#: Largest relative LMI residual a certificate may have.
RESIDUAL_TOL = 1e-6
#: Relative tolerance of the recomputed decay and level against the certified ones.
FIGURE_RTOL = 1e-4


def hinf_norm(A, B, C, rtol: float = 1e-10) -> float:
    """H-infinity norm of ``C (sI - A)^-1 B`` (``inf`` when ``A`` is not Hurwitz).

    Level-set iteration: ``gamma`` is a singular value of ``G(jw)`` exactly when
    ``[[A, B B^T / gamma], [-C^T C / gamma, -A^T]]`` has the eigenvalue ``jw``.

    Parameters
    ----------
    A, B, C : ndarray
        State-space matrices (no feedthrough).
    rtol : float, optional
        Relative tolerance of the level-set iteration.

    Returns
    -------
    float
        The norm, or inf.
    """
    A, B, C = (np.asarray(M, dtype=float) for M in (A, B, C))
    poles = np.linalg.eigvals(A)
    if np.max(poles.real) >= 0.0:
        return float("inf")
    n = A.shape[0]

    def sigma(w):
        return np.linalg.svd(C @ np.linalg.solve(1j * w * np.eye(n) - A, B), compute_uv=False)[0]

    candidates = np.concatenate([[0.0], np.abs(poles)])
    lower = max(sigma(w) for w in candidates)
    if lower == 0.0:
        return 0.0
    for _ in range(100):
        level = (1.0 + 2.0 * rtol) * lower
        H = np.block([[A, B @ B.T / level], [-C.T @ C / level, -A.T]])
        ev = scipy.linalg.eigvals(H)
        w = np.sort(np.abs(ev[np.abs(ev.real) <= 1e-9 * max(1.0, np.max(np.abs(ev)))].imag))
        if w.size == 0:
            return float(level)
        mids = np.concatenate([np.sqrt(w[:-1] * w[1:]), 0.5 * (w[:-1] + w[1:])]) if w.size > 1 else w
        best = max(sigma(x) for x in mids)
        if best <= lower * (1.0 + rtol):
            return float(level)
        lower = best
    return float((1.0 + 2.0 * rtol) * lower)


def _rel(M, *terms) -> float:
    """``lmax(M)`` relative to the largest entry of ``M`` and of the terms it is made of."""
    M = 0.5 * (M + M.T)
    size = max(float(np.abs(t).max()) for t in (M, *terms))
    return float(np.max(np.linalg.eigvalsh(M)) / max(size, 1e-300))


def _residual(points, lmi, X, Y, gamma) -> float:
    """Largest relative eigenvalue of the design's LMIs (each ``M <= 0``) at a scaled solution."""
    eps, decay, disk, kappa = lmi["epsilon"], lmi["decay"], lmi["pole_disk"], lmi["gain_bound"]
    worst = [_rel(-X)]
    if kappa is not None:
        floor = kappa ** 2 * np.min(np.linalg.eigvalsh(X)) * np.eye(Y.shape[0])
        worst.append(_rel(-np.block([[floor, Y], [Y.T, X]]), floor, Y, X))
    for A, B, Bw, C, D in points:
        M = A @ X + B @ Y
        shift = (2.0 * decay + eps) * X
        worst.append(_rel(M + M.T + shift, M, shift))
        if disk is not None:
            r = disk - eps
            worst.append(_rel(np.block([[-r * X, M], [M.T, -r * X]]), r * X, M))
        q, p = Bw.shape[1], C.shape[0]
        N = C @ X + D @ Y
        worst.append(_rel(np.block([[M + M.T + eps * X, Bw, N.T], [Bw.T, -gamma * np.eye(q), np.zeros((q, p))],
                                    [N, np.zeros((p, q)), -gamma * np.eye(p)]]), M, Bw, N, np.array(gamma)))
    return max(worst)


def _relative(a, b) -> float:
    if a is None or b is None:
        return 0.0 if a is None and b is None else float("inf")
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


def recheck(report) -> list[dict]:
    """Recompute every certified region of a design report (a dict, or the path of its JSON file).

    Parameters
    ----------
    report : dict or path-like
        The JSON of ``lpv design --json`` (``--out FILE``), or its path.

    Returns
    -------
    list of dict
        Per certified region: ``name``, ``residual``, ``decay`` and ``hinf`` (per grid point),
        ``effort``, ``gain_norm_scaled``, ``certified`` (every check passes) and
        ``max_relative_difference`` from the file's own figures (decay, H-infinity norm,
        effort, scaled gain norm).
    """
    if not isinstance(report, dict):
        with open(report, encoding="utf-8") as handle:
            report = json.load(handle)
    lmi = report["spec"]["lmi"]
    out = []
    for region in report["regions"]:
        syn = region["synthesis"]
        if not syn["certified"]:
            continue
        X, gamma = np.array(syn["X"]), syn["gamma"]
        grid = region["grid_points"]
        tx, tu = np.array(grid[0]["state_scale"]), np.array(grid[0]["input_scale"])
        K = np.array(grid[0]["K"])
        plants = [tuple(np.array(g[k]) for k in ("A", "B", "Bw", "C", "D")) for g in grid]
        scaled = [(A * tx[None, :] / tx[:, None], B * tu[None, :] / tx[:, None], Bw / tx[:, None],
                   C * tx[None, :], D * tu[None, :]) for A, B, Bw, C, D in plants]
        Xs = X / np.outer(tx, tx)
        Ys = (K @ X) / np.outer(tu, tx)
        residual = _residual(scaled, lmi, Xs, Ys, gamma)
        decay, hinf, diff = [], [], []
        for g, (A, B, Bw, C, D) in zip(grid, plants):
            Kg = np.array(g["K"])
            Acl = A + B @ Kg
            decay.append(float(-np.max(np.linalg.eigvals(Acl).real)))
            hinf.append(hinf_norm(Acl, Bw, C + D @ Kg))
            diff += [_relative(decay[-1], g["decay"]), _relative(hinf[-1], g["hinf"])]
        effort = float(np.sqrt(gamma * np.trace(K @ X @ K.T))) if syn["effort"] is not None else None
        gain = float(np.linalg.norm(K * tx[None, :] / tu[:, None], 2))
        diff += [_relative(effort, syn["effort"]), _relative(gain, syn["gain_norm_scaled"])]
        ok = (residual <= RESIDUAL_TOL and min(decay) >= lmi["decay"] * (1 - FIGURE_RTOL) - 1e-9
              and max(hinf) <= gamma * (1 + FIGURE_RTOL))
        out.append({"name": syn["name"], "residual": residual, "decay": decay, "hinf": hinf, "effort": effort,
                    "gain_norm_scaled": gain, "certified": bool(ok), "max_relative_difference": max(diff)})
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m lpv.recheck DESIGN.json", file=sys.stderr)
        return 2
    failed = False
    for r in recheck(argv[0]):
        good = r["certified"] and r["max_relative_difference"] <= 1e-6
        failed |= not good
        print(f"{r['name']}: {'re-checked' if good else 'FAILS'}: residual {r['residual']:.3g}, decay >= "
              f"{min(r['decay']):.6g} 1/s, H-inf <= {max(r['hinf']):.6g}, largest relative difference from "
              f"the file {r['max_relative_difference']:.2g}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
