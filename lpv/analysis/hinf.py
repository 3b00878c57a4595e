"""H-infinity norms and the optimal H-infinity state-feedback level, without LMIs.

Two independent checks of what :mod:`lpv.synthesis.lmi` certifies:

* :func:`hinf_norm` - the H-infinity norm of a stable ``(A, B, C, D)`` by the
  Hamiltonian level-set method (Boyd-Balakrishnan-Bruinsma-Steinbuch): ``gamma``
  is a singular value of ``G(j w)`` exactly when the Hamiltonian ``H(gamma)``
  has the eigenvalue ``j w``. The lower bound is always an evaluated
  ``sigma_max(G(j w))``; the upper bound is a ``gamma`` whose Hamiltonian has
  no imaginary-axis eigenvalue; the iteration stops when they are within
  ``rtol``. :func:`hinf_norm_slycot` is python-control's slycot ``ab13dd``
  for cross-checks.
* :func:`state_feedback_level` - the infimum over stabilising static
  state feedbacks ``u = K x`` of ``||T_zw||_inf`` for
  ``x' = A x + B u + B_w w, z = C x + D u`` with ``D^T C = 0`` and ``D^T D > 0``,
  by bisection on ``gamma`` of the H-infinity Riccati equation
  ``A^T P + P A + C^T C - P (B (D^T D)^-1 B^T - gamma^-2 B_w B_w^T) P = 0``
  (``gamma`` is achievable iff a stabilising ``P >= 0`` exists; the gain is
  ``K = -(D^T D)^-1 B^T P``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from safeio.bisection import geometric_bisection_steps
from safeio.errors import ConfigError

__all__ = [
    "HinfNorm",
    "hinf_norm",
    "hinf_norm_slycot",
    "is_hurwitz",
    "riccati_gain",
    "state_feedback_level",
]


@dataclass(frozen=True)
class HinfNorm:
    """An H-infinity norm with its certificate interval.

    Attributes
    ----------
    value : float
        The norm (upper end of the interval; ``inf`` for an unstable ``A``).
    lower : float
        A value of ``sigma_max(G(j w))`` actually attained (``lower <= value``).
    peak_frequency : float
        Frequency of the attained lower bound [rad/s] (``nan`` when unstable).
    iterations : int
        Hamiltonian eigenvalue problems solved.
    """

    value: float
    lower: float
    peak_frequency: float
    iterations: int


def _as_system(A, B, C, D):
    A = np.atleast_2d(np.asarray(A, dtype=float))
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    C = np.asarray(C, dtype=float).reshape(-1, A.shape[0])
    D = (
        np.zeros((C.shape[0], B.shape[1]))
        if D is None
        else np.asarray(D, dtype=float).reshape(C.shape[0], B.shape[1])
    )
    if A.shape[0] != A.shape[1]:
        raise ConfigError("A", "must be square", A.shape)
    for name, m in (("A", A), ("B", B), ("C", C), ("D", D)):
        if not np.all(np.isfinite(m)):
            raise ConfigError(name, "must be finite")
    return A, B, C, D


def is_hurwitz(A, margin: float = 0.0) -> bool:
    """True if every eigenvalue of ``A`` has real part < ``-margin``.

    Parameters
    ----------
    A : ndarray
        Square matrix.
    margin : float, optional
        Required distance of the eigenvalues from the imaginary axis [1/s].

    Returns
    -------
    bool
        Whether every eigenvalue has real part < ``-margin``.
    """
    return bool(np.max(np.linalg.eigvals(A).real) < -margin)


def _sigma_max(A, B, C, D, w) -> np.ndarray:
    """``sigma_max(G(j w))`` at every frequency of ``w`` (one batched solve and SVD)."""
    w = np.asarray(w, dtype=float).ravel()
    n = A.shape[0]
    M = 1j * w[:, None, None] * np.eye(n) - A
    G = C @ np.linalg.solve(M, np.broadcast_to(B, (w.size,) + B.shape)) + D
    return np.linalg.svd(G, compute_uv=False)[:, 0]


def _imaginary_eigenvalues(A, B, C, D, gamma, tol):
    """Frequencies w >= 0 at which sigma_max(G(j w)) = gamma (Bruinsma-Steinbuch H(gamma))."""
    p, m = D.shape
    R = D.T @ D - gamma**2 * np.eye(m)
    S = D @ D.T - gamma**2 * np.eye(p)
    Ri = np.linalg.inv(R)
    Si = np.linalg.inv(S)
    H = np.block(
        [
            [A - B @ Ri @ D.T @ C, -gamma * B @ Ri @ B.T],
            [gamma * C.T @ Si @ C, -A.T + C.T @ D @ Ri @ B.T],
        ]
    )
    ev = np.linalg.eigvals(H)
    scale = max(1.0, np.max(np.abs(ev)))
    w = np.abs(ev[np.abs(ev.real) <= tol * scale].imag)
    return np.unique(np.round(w, 12))


def hinf_norm(A, B, C, D=None, *, rtol: float = 1e-8, max_iterations: int = 60) -> HinfNorm:
    """H-infinity norm of ``G(s) = C (sI - A)^-1 B + D`` by the Hamiltonian level-set method.

    Parameters
    ----------
    A, B, C, D : array_like
        State-space matrices (``D`` defaults to zero).
    rtol : float, optional
        Relative width of the returned interval ``[lower, value]``.
    max_iterations : int, optional
        Bound on the number of Hamiltonian eigenvalue problems.

    Returns
    -------
    HinfNorm
        ``value = inf`` when ``A`` is not Hurwitz.

    Examples
    --------
    >>> round(hinf_norm([[-1.0]], [[1.0]], [[1.0]]).value, 6)  # 1/(s+1)
    1.0
    """
    A, B, C, D = _as_system(A, B, C, D)
    if not is_hurwitz(A):
        return HinfNorm(np.inf, np.inf, np.nan, 0)
    # initial lower bound: DC, infinite frequency, and the natural frequencies of the poles
    poles = np.linalg.eigvals(A)
    candidates = np.unique(np.concatenate([[0.0], np.abs(poles), np.abs(poles.imag)]))
    values = _sigma_max(A, B, C, D, candidates)
    k = int(np.argmax(values))
    lower, w_peak = float(values[k]), float(candidates[k])
    d_norm = float(np.linalg.svd(D, compute_uv=False)[0]) if D.size else 0.0
    if d_norm > lower:
        lower, w_peak = d_norm, np.inf
    if lower == 0.0:
        return HinfNorm(0.0, 0.0, 0.0, 0)
    for it in range(1, max_iterations + 1):
        gamma = (1.0 + 2.0 * rtol) * lower
        w = _imaginary_eigenvalues(A, B, C, D, gamma, tol=1e-9)
        if w.size == 0:
            return HinfNorm(gamma, lower, w_peak, it)
        mids = np.sqrt(w[:-1] * w[1:]) if w.size > 1 else w
        mids = np.concatenate([mids, 0.5 * (w[:-1] + w[1:])]) if w.size > 1 else mids
        values = _sigma_max(A, B, C, D, mids)
        k = int(np.argmax(values))
        if values[k] <= lower * (1.0 + rtol):
            # the eigenvalues found are numerical, not a higher peak: gamma bounds the norm
            return HinfNorm(gamma, lower, w_peak, it)
        lower, w_peak = float(values[k]), float(mids[k])
    return HinfNorm((1.0 + 2.0 * rtol) * lower, lower, w_peak, max_iterations)


def hinf_norm_slycot(A, B, C, D=None) -> float:
    """H-infinity norm by python-control / slycot (``ab13dd``), for cross-checks.

    Parameters
    ----------
    A, B, C : ndarray
        State-space matrices.
    D : ndarray, optional
        Feedthrough (default zero).

    Returns
    -------
    float
        The H-infinity norm (inf for an unstable system).

    Raises
    ------
    ImportError
        When slycot is not installed.
    """
    import control
    import slycot

    del slycot  # imported only to fail clearly, here, without slycot

    A, B, C, D = _as_system(A, B, C, D)
    return float(control.system_norm(control.ss(A, B, C, D), p="inf", method="slycot"))


def _check_feedback_form(B, C, D):
    if not np.allclose(D.T @ C, 0.0, atol=1e-12 * max(1.0, np.abs(C).max())):
        raise ConfigError("D", "the Riccati level needs D^T C = 0 (no cross weight)")
    R = D.T @ D
    if np.linalg.matrix_rank(R) < B.shape[1]:
        raise ConfigError("D", "the Riccati level needs D^T D > 0 (every input weighted)")
    return R


def riccati_gain(A, B, Bw, C, D, gamma: float):
    """Stabilising solution of the H-infinity state-feedback Riccati equation at ``gamma``.

    Parameters
    ----------
    A, B, Bw, C, D : ndarray
        The design model: states, control input, disturbance input, performance output.
    gamma : float
        The H-infinity level to achieve [-].

    Returns
    -------
    (P, K) or None
        ``P >= 0`` and ``K = -(D^T D)^-1 B^T P`` with ``A + B K`` Hurwitz, or
        None when no stabilising solution exists (``gamma`` not achievable).
    """
    A, B, C, D = _as_system(A, B, C, D)
    Bw = np.asarray(Bw, dtype=float).reshape(A.shape[0], -1)
    R = _check_feedback_form(B, C, D)
    n = A.shape[0]
    G = B @ np.linalg.solve(R, B.T) - Bw @ Bw.T / gamma**2
    H = np.block([[A, -G], [-C.T @ C, -A.T]])
    ev = np.linalg.eigvals(H)
    if np.min(np.abs(ev.real)) <= 1e-9 * max(1.0, np.max(np.abs(ev))):
        return None
    # imported here: the other functions need only NumPy (0.3 s of import saved per process)
    import scipy.linalg

    _T, Z, sdim = scipy.linalg.schur(H, output="real", sort="lhp")
    if sdim != n:
        return None
    U1, U2 = Z[:n, :n], Z[n:, :n]
    if np.linalg.cond(U1) > 1e12:
        return None
    P = np.linalg.solve(U1.T, U2.T).T
    P = 0.5 * (P + P.T)
    if np.min(np.linalg.eigvalsh(P)) < -1e-9 * max(1.0, np.max(np.abs(P))):
        return None
    K = -np.linalg.solve(R, B.T @ P)
    if not is_hurwitz(A + B @ K):
        return None
    return P, K


def state_feedback_level(A, B, Bw, C, D, *, rtol: float = 1e-6, gamma_max: float = 1e8) -> float:
    """Optimal H-infinity level of static state feedback, by Riccati bisection on ``gamma``.

    Parameters
    ----------
    A, B, Bw, C, D : array_like
        ``x' = A x + B u + Bw w``, ``z = C x + D u`` with ``D^T C = 0``, ``D^T D > 0``.
    rtol : float, optional
        Relative accuracy of the returned level.
    gamma_max : float, optional
        Largest level tried; beyond it the plant is declared not stabilisable.

    Returns
    -------
    float
        The infimum of achievable levels (within ``rtol``, from above).

    Raises
    ------
    ConfigError
        When no level up to ``gamma_max`` is achievable.
    """
    if not (np.isfinite(gamma_max) and gamma_max >= 1.0):
        raise ConfigError("gamma_max", "must be finite and >= 1 (it bounds the search)", gamma_max)
    hi = 1.0
    while riccati_gain(A, B, Bw, C, D, hi) is None:
        hi *= 4.0
        if hi > gamma_max:
            raise ConfigError("A", f"no H-infinity state feedback with gamma <= {gamma_max:g}")
    lo = hi / 4.0
    while lo > 1e-12 and riccati_gain(A, B, Bw, C, D, lo) is not None:
        hi, lo = lo, lo / 4.0
    for _ in range(geometric_bisection_steps("rtol", lo, hi, rtol)):
        if hi / lo <= 1.0 + rtol:
            break
        mid = np.sqrt(hi * lo)
        if riccati_gain(A, B, Bw, C, D, mid) is None:
            lo = mid
        else:
            hi = mid
    return float(hi)
