"""The numerical scaling of the LMIs (``x = T_x x~``, ``u = T_u u~``), chosen from the plants.

The LMIs of :mod:`lpv.synthesis.lmi_problem` have a physical objective and physical
margins, so the scaling changes only the conditioning of the problem the
solver sees. The default is chosen from the plants, the same way for every
caller, and every synthesis reports the scaling it used.

Common ground: every plant is shifted to ``A_a = A - a I`` with
``a = rho(A) + lambda + eps`` (spectral radius plus the decay spec, so ``A_a``
is Hurwitz). ``W_d`` is the controllability Gramian of ``(A_a, Bw)``,
``W_j`` that of ``(A_a, B[:, j])``. Input ``j`` is scaled by
``s_j = sqrt(min_i W_d,ii / W_j,ii)`` over the states both reach (the input
size that moves its states as much as a unit disturbance), and
``W = W_d + sum_j s_j^2 W_j``.

``balanced`` (the default, :func:`automatic_scaling`). With the observability
Gramian ``W_o`` of ``(A_a, C)``, ``t_i = (W_ii / W_o,ii)^(1/4)`` equalises the
scaled diagonals of the two Gramians (the diagonal of a balanced
realisation), so the performance weights in ``C`` set the state sizes. States
that ``z`` does not see (``W_o,ii = 0``, the integral states) take
``sqrt(W_ii)`` times the geometric mean of the others' ratio of the two.

``gramian`` (the retry after a solver error, :func:`retry_scaling`):
``t_i = sqrt(W_ii)``, the state size that unit disturbances and scaled inputs
reach, blind to ``C``.

``refined`` (the retry after ``optimal_inaccurate``, :func:`solution_scaling`):
the sizes of the inaccurate solution itself, ``sqrt(diag X)`` and
``sqrt(diag K X K^T)``.

``balanced`` and ``gramian`` are equivariant: expressing the plants in other
units (``x' = S x``, ``u' = R u`` with diagonal ``S``, ``R``) multiplies ``T_x``
by ``S`` and ``T_u`` by ``R`` and leaves the scaled problem, hence the designed
gain in physical units, unchanged. For several plants the scales are the
geometric means over the plants.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from safeio.errors import ConfigError

__all__ = ["Scaling", "automatic_scaling", "given_scaling", "retry_scaling", "solution_scaling"]


@dataclass(frozen=True)
class Scaling:
    """Diagonals of ``T_x`` and ``T_u``, and how they were chosen.

    The choice is ``gramian``, ``balanced`` or ``given``.

    Attributes
    ----------
    state : tuple of float
        Diagonal of ``T_x`` (one entry per state).
    input : tuple of float
        Diagonal of ``T_u`` (one entry per input).
    method : str
        ``"gramian"``, ``"balanced"``, ``"refined"`` or ``"given"``.
    """

    state: tuple[float, ...]
    input: tuple[float, ...]
    method: str

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(self.state, dtype=float), np.asarray(self.input, dtype=float)

    def as_dict(self) -> dict:
        return {
            "state_scale": list(self.state),
            "input_scale": list(self.input),
            "method": self.method,
        }


def _gramian(A, B):
    import scipy.linalg  # here: a cached design (lpv.cache) does not need scipy.linalg

    W = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    return 0.5 * (W + W.T)


def _fill(values: np.ndarray) -> np.ndarray:
    """Entries that are not finite and positive become the geometric mean of those that are.

    The mean is 1 when none is.
    """
    ok = np.isfinite(values) & (values > 0)
    fill = float(np.exp(np.mean(np.log(values[ok])))) if np.any(ok) else 1.0
    return np.where(ok, values, fill)


def _plant_scales(pl, decay: float, epsilon: float, balanced: bool):
    n, m = pl.B.shape
    a = float(np.max(np.abs(np.linalg.eigvals(pl.A)))) + decay + epsilon
    Aa = pl.A - a * np.eye(n)
    Wd = np.diag(_gramian(Aa, pl.Bw))
    s = np.ones(m)
    W = Wd.copy()
    for j in range(m):
        Wj = np.diag(_gramian(Aa, pl.B[:, [j]]))
        both = (Wd > 0) & (Wj > 0)
        s[j] = float(np.sqrt(np.min(Wd[both] / Wj[both]))) if np.any(both) else 1.0
        W += s[j] ** 2 * Wj
    t = _fill(np.sqrt(np.clip(W, 0.0, None)))
    if balanced:
        Wo = np.diag(_gramian(Aa.T, pl.C.T))
        seen = Wo > 1e-300
        if np.any(seen):
            change = np.ones(n)
            change[seen] = (W[seen] / Wo[seen]) ** 0.25 / t[seen]
            change[~seen] = np.exp(np.mean(np.log(change[seen])))
            t = t * change
    return t, s


def _group_scales(plants, decay, epsilon, balanced):
    logs = [tuple(np.log(v) for v in _plant_scales(pl, decay, epsilon, balanced)) for pl in plants]
    tx = np.exp(np.mean([lt for lt, _ in logs], axis=0))
    tu = np.exp(np.mean([ls for _, ls in logs], axis=0))
    return tx, tu


def automatic_scaling(plants, spec) -> Scaling:
    """The ``balanced`` scaling of ``plants`` (every plant of every group of one synthesis).

    Parameters
    ----------
    plants : sequence of LinearPlant
        Every plant of the synthesis.
    spec : LmiSpec
        The LMI specification.

    Returns
    -------
    Scaling
        The balanced scaling.
    """
    tx, tu = _group_scales(plants, spec.decay, spec.epsilon, balanced=True)
    return Scaling(tuple(tx.tolist()), tuple(tu.tolist()), "balanced")


def retry_scaling(plants, spec) -> Scaling:
    """The ``gramian`` scaling of ``plants``: what a retry after a solver error uses.

    Parameters
    ----------
    plants : sequence of LinearPlant
        Every plant of the synthesis.
    spec : LmiSpec
        The LMI specification.

    Returns
    -------
    Scaling
        The gramian scaling.
    """
    tx, tu = _group_scales(plants, spec.decay, spec.epsilon, balanced=False)
    return Scaling(tuple(tx.tolist()), tuple(tu.tolist()), "gramian")


def given_scaling(plants, spec) -> Scaling | None:
    """The spec's own scaling (entries left None chosen by ``gramian``), or None when it gives none.

    Parameters
    ----------
    plants : sequence of LinearPlant
        Every plant of the synthesis.
    spec : LmiSpec
        The LMI specification, with its ``state_scale`` and ``input_scale``.

    Returns
    -------
    Scaling or None
        The given scaling, or None.
    """
    if spec.state_scale is None and spec.input_scale is None:
        return None
    n, m, _, _ = plants[0].dims
    auto = automatic_scaling(plants, spec) if None in (spec.state_scale, spec.input_scale) else None
    tx = auto.state if spec.state_scale is None else spec.state_scale
    tu = auto.input if spec.input_scale is None else spec.input_scale
    if len(tx) != n:
        raise ConfigError(
            "lmi.state_scale", f"must have {n} entries (one per state)", spec.state_scale
        )
    if len(tu) != m:
        raise ConfigError(
            "lmi.input_scale", f"must have {m} entries (one per input)", spec.input_scale
        )
    return Scaling(tuple(float(v) for v in tx), tuple(float(v) for v in tu), "given")


def solution_scaling(X: np.ndarray, gains) -> Scaling:
    """The ``refined`` scaling of a (possibly inaccurate) solution: ``T_x = sqrt(diag X)``,
    ``T_u = sqrt(diag K X K^T)`` (the mean over ``gains``), so that ``X~`` has a unit diagonal.

    What a retry after ``optimal_inaccurate`` uses: the solver came close, and its answer tells
    the sizes of the states and inputs better than the plants do.

    Parameters
    ----------
    X : ndarray
        The Lyapunov matrix of the solution (unscaled).
    gains : sequence of ndarray
        The gains K of the solution.

    Returns
    -------
    Scaling
        The refined scaling.
    """
    X = 0.5 * (X + X.T)
    tx = _fill(np.sqrt(np.clip(np.diag(X), 0.0, None)))
    tu = _fill(np.sqrt(np.clip(np.mean([np.diag(K @ X @ K.T) for K in gains], axis=0), 0.0, None)))
    return Scaling(tuple(tx.tolist()), tuple(tu.tolist()), "refined")
