"""State-feedback synthesis by LMIs (cvxpy + Clarabel), one certificate per group of plants.

The LMIs, their margins and objectives are in :mod:`lpv.synthesis.lmi_problem`; the
numerical scaling in :mod:`lpv.synthesis.lmi_scaling`. This module solves them and
says what happened.

Statuses are reported as the solver gave them: ``optimal``,
``optimal_inaccurate`` (stopped at reduced accuracy: not certified),
``infeasible`` / ``infeasible_inaccurate`` (primal infeasible: the solver
found a certificate that no ``X, Y`` exist; the message then names the
constraint family whose addition made the problem infeasible and the plants
infeasible on their own), ``unbounded`` / ``unbounded_inaccurate`` (dual
infeasible), ``user_limit``, and ``solver_error`` (the solver failed; it says
nothing about feasibility). After a ``solver_error`` the problem is solved
once more with another scaling (:func:`lpv.synthesis.lmi_scaling.retry_scaling`), after
``optimal_inaccurate`` once more in the scaling of the inaccurate solution
(:func:`lpv.synthesis.lmi_scaling.solution_scaling`); every attempt is recorded
(:class:`Attempt`) and the last one decides.

Only the status ``optimal`` with a passing numerical re-check certifies a
design: the relative residual of every LMI recomputed with NumPy, and the
closed-loop decay rate and H-infinity norm of ``K = Y X^-1`` recomputed at
every plant without LMIs (an ill-conditioned X can satisfy the LMIs while
``Y X^-1`` does not).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from lpv.analysis.hinf import hinf_norm
from lpv.specs import SOLVERS, LmiSpec
from lpv.synthesis.lmi_problem import FAMILIES, LinearPlant, LmiProblem, residual, scale_plant
from lpv.synthesis.lmi_scaling import (
    Scaling,
    automatic_scaling,
    given_scaling,
    retry_scaling,
    solution_scaling,
)
from safeio.errors import ConfigError

__all__ = [
    "FAMILIES",
    "SOLVERS",
    "STATUS_MEANING",
    "Attempt",
    "LinearPlant",
    "LmiSpec",
    "PointResult",
    "Synthesis",
    "synthesize",
]

#: Relative tolerance of the recomputed decay rate and H-infinity norm against the certificate.
VERIFY_RTOL = 1e-4
#: Largest relative LMI residual (:func:`lpv.synthesis.lmi_problem.residual`) a certified solution
#: may have.
RESIDUAL_TOL = 1e-6

#: What each solver status means, as the messages say it.
STATUS_MEANING = {
    "optimal": "solved to the solver's accuracy",
    "optimal_inaccurate": "the solver stopped at reduced accuracy; the solution is not certified",
    "infeasible": "primal infeasible: the solver proved that no certificate exists",
    "infeasible_inaccurate": "primal infeasible, at reduced accuracy",
    "unbounded": "dual infeasible: the solver reports the objective unbounded below",
    "unbounded_inaccurate": "dual infeasible, at reduced accuracy",
    "infeasible_or_unbounded": "primal or dual infeasible (the solver cannot tell which)",
    "user_limit": "the solver stopped at its iteration or time limit",
    "solver_error": "the solver failed; this says nothing about feasibility",
}
_INFEASIBLE = ("infeasible", "infeasible_inaccurate")


def _meaning(status: str) -> str:
    return STATUS_MEANING.get(status, "status reported by the solver")


@dataclass(frozen=True)
class PointResult:
    """Closed-loop figures of one plant of a group with the group's gain (recomputed, no LMI).

    Attributes
    ----------
    label : str
    decay : float
        ``-max Re eig(A + B K)`` [1/s].
    hinf : float
        ``||(C + D K)(sI - A - B K)^-1 Bw||_inf`` (``inf`` if unstable).
    """

    label: str
    decay: float
    hinf: float


@dataclass(frozen=True)
class Attempt:
    """One solve of a group's problem: its scaling, solver, status and times.

    Attributes
    ----------
    state_scale, input_scale : tuple of float
        Diagonals of ``T_x``, ``T_u`` (units of the states and inputs).
    scaling : str
        How they were chosen (:mod:`lpv.synthesis.lmi_scaling`): ``balanced`` (the default),
        ``given`` (the spec's), ``gramian`` (retry after a solver error), ``refined`` (retry after
        ``optimal_inaccurate``).
    solver : str
    status : str
        The solver's status (:data:`STATUS_MEANING`).
    solve_time_s, compile_time_s : float
        Solver time and cvxpy compilation time [s].
    """

    state_scale: tuple[float, ...]
    input_scale: tuple[float, ...]
    scaling: str
    solver: str
    status: str
    solve_time_s: float
    compile_time_s: float


@dataclass(frozen=True)
class Synthesis:
    """Outcome of one group's synthesis.

    Attributes
    ----------
    name : str
        Group name (``"region 2"``).
    status : str
        Solver status of the last attempt (:data:`STATUS_MEANING`), or a caller's status
        for a group it did not solve (``outside_model_range``...).
    certified : bool
        ``status == "optimal"`` and the numerical re-check passed.
    family : str or None
        For an infeasible problem: the constraint family whose addition made it infeasible
        (one of :data:`FAMILIES`); ``certificate`` when the re-check failed; else None.
    message : str
        One readable sentence (what happened, at which plants).
    K : ndarray or None
        Gain, physical units (u = K x, ``A + B K`` stable; python-control's gain for
        ``u = -K x`` is ``-K``).
    X : ndarray or None
        Certificate, physical coordinates (``T_x X~ T_x``).
    gamma : float or None
        Certified H-infinity level.
    decay : float
        Certified decay rate [1/s].
    rho : float or None
        With a fixed ``gamma``: the minimised ``trace(K X K^T)`` [input units^2], recomputed
        from ``K`` and ``X``.
    effort : float or None
        ``sqrt(gamma rho)``: the certified bound on ``sqrt(sum_i max_t u_i(t)^2)`` per unit root
        disturbance energy ``sqrt(int |d|^2 dt)`` (the objective, a physical quantity).
    kappa : float or None
        Gain bound the certificate proves for ``||K~||_2`` (the spec's).
    gain_norm_scaled : float or None
        ``||K~||_2`` actually obtained (in the final attempt's scaling).
    residual : float or None
        Largest relative eigenvalue over every LMI (recomputed; <= 0 up to solver tolerance).
    solve_time_s, compile_time_s : float
        Solver and cvxpy compilation time summed over the attempts [s].
    n_solves : int
        Number of attempts.
    points : tuple of PointResult
        The recomputed figures at every plant of the group.
    shared_with : tuple of str
        Groups solved jointly with this one (one shared X), else empty.
    attempts : tuple of Attempt
        Every solve of this group's problem, in order (two after a solver error).
    """

    name: str
    status: str
    certified: bool
    family: str | None
    message: str
    K: np.ndarray | None = None
    X: np.ndarray | None = None
    gamma: float | None = None
    decay: float = 0.0
    rho: float | None = None
    effort: float | None = None
    kappa: float | None = None
    gain_norm_scaled: float | None = None
    residual: float | None = None
    solve_time_s: float = 0.0
    compile_time_s: float = 0.0
    n_solves: int = 0
    points: tuple[PointResult, ...] = ()
    shared_with: tuple[str, ...] = field(default=())
    attempts: tuple[Attempt, ...] = ()

    @property
    def last_attempt(self) -> Attempt | None:
        """The attempt that decided (the reported figures are in its scaling), or None."""
        return self.attempts[-1] if self.attempts else None

    def as_dict(self) -> dict:
        """Plain values (lists for arrays) for JSON reports."""

        def arr(a):
            return None if a is None else np.asarray(a).tolist()

        return {
            "name": self.name,
            "status": self.status,
            "certified": self.certified,
            "family": self.family,
            "message": self.message,
            "K": arr(self.K),
            "X": arr(self.X),
            "gamma": self.gamma,
            "decay": self.decay,
            "rho": self.rho,
            "effort": self.effort,
            "kappa": self.kappa,
            "gain_norm_scaled": self.gain_norm_scaled,
            "residual": self.residual,
            "solve_time_s": self.solve_time_s,
            "compile_time_s": self.compile_time_s,
            "n_solves": self.n_solves,
            "shared_with": list(self.shared_with),
            "attempts": [
                {
                    "state_scale": list(a.state_scale),
                    "input_scale": list(a.input_scale),
                    "scaling": a.scaling,
                    "solver": a.solver,
                    "status": a.status,
                    "solve_time_s": a.solve_time_s,
                    "compile_time_s": a.compile_time_s,
                }
                for a in self.attempts
            ],
            "points": [{"label": p.label, "decay": p.decay, "hinf": p.hinf} for p in self.points],
        }


def _point_results(group, K) -> tuple[PointResult, ...]:
    out = []
    for pl in group:
        Acl = pl.A + pl.B @ K
        decay = float(-np.max(np.linalg.eigvals(Acl).real))
        out.append(PointResult(pl.label, decay, hinf_norm(Acl, pl.Bw, pl.C + pl.D @ K).value))
    return tuple(out)


def _families(spec) -> list[str]:
    return (
        ["decay", "bounded_real"]
        + (["pole_disk"] if spec.pole_disk is not None else [])
        + (["gain_bound"] if spec.gain_bound is not None else [])
    )


# --- diagnosis of an infeasible problem ---------------------------------------------
def _diagnose(scaled, spec, shared, names, tu, runner) -> tuple[str | None, str]:
    """The family whose addition first makes the problem infeasible.

    And the plants infeasible alone with it.
    """
    order = ["decay"] + (["pole_disk"] if spec.pole_disk is not None else [])
    order += (["gain_bound"] if spec.gain_bound is not None else []) + ["bounded_real"]
    active: list[str] = []
    for fam in order:
        active.append(fam)
        status = LmiProblem(scaled, spec, active, shared, tu, runner).solve()[0]
        if status == "optimal":
            continue
        before = " + ".join(["certificate"] + active[:-1])
        if status not in _INFEASIBLE:
            return None, (
                f"adding {fam} to {before} gives status {status!r} ({_meaning(status)}); "
                "the diagnosis stops there"
            )
        alone, undecided = [], []
        for gi, group in enumerate(scaled):
            for pl in group:
                own = LmiProblem([[pl]], spec, active, False, tu, runner).solve()[0]
                where = f"{names[gi]} at {pl.label or 'plant'}"
                if own in _INFEASIBLE:
                    alone.append(where)
                elif own != "optimal":
                    undecided.append(f"{where} ({own})")
        where = (
            f"infeasible on their own: {', '.join(alone)}"
            if alone
            else "each plant is feasible on its own, the common certificate is not"
            if not undecided
            else "no plant is proved infeasible on its own"
        )
        if undecided:
            where += f"; undecided: {', '.join(undecided)}"
        return fam, f"adding {fam} to {before} gives status {status!r}; {where}"
    return "bounded_real", "every family passes when added one at a time; the full problem does not"


# --- the synthesis -----------------------------------------------------------------
def _check_groups(groups, names):
    if len(groups) == 0:
        raise ConfigError("groups", "must contain at least one group of plants")
    if names is not None and len(names) != len(groups):
        raise ConfigError("names", f"must name every group ({len(groups)})", names)
    dims = None
    for group in groups:
        if len(group) == 0:
            raise ConfigError("groups", "every group needs at least one plant")
        for pl in group:
            if not isinstance(pl, LinearPlant):
                raise ConfigError("groups", "entries must be LinearPlant", type(pl).__name__)
            dims = dims or pl.dims
            if pl.dims != dims:
                raise ConfigError("groups", f"every plant must have the dimensions {dims}", pl.dims)


def synthesize(
    groups,
    spec: LmiSpec,
    *,
    names=None,
    shared_certificate: bool = False,
    runner=None,
    mapper=None,
) -> list[Synthesis]:
    """Synthesise one state-feedback gain per group of plants.

    Parameters
    ----------
    groups : sequence of sequence of LinearPlant
        The plants each gain must handle (one common X per group).
    spec : LmiSpec
        Decay rate, H-infinity level, pole disk, strictness, gain bound, scaling.
    names : sequence of str, optional
        Group names for reports (default ``"group 1"``...).
    shared_certificate : bool, optional
        One X shared by every group (solved jointly): any convex blend of the
        groups' gains then meets the decay, disk and level LMIs at every plant
        that two groups share (the LMIs are affine in Y).
    runner : callable, optional
        ``runner(problem, solver) -> status`` that solves a cvxpy problem
        (default :func:`lpv.synthesis.lmi_problem.run_solver`; tests inject statuses with it).
        A given runner solves every group in this process, one after the other (``mapper`` is
        then not used).
    mapper : callable, optional
        ``mapper(function, items) -> list``, like :func:`map` (for example a process pool's
        ``map`` made into a list): solves the independent problems, one per group (without
        ``shared_certificate``), with a picklable ``function`` of one item (that group's
        plants and name). The results are the same bits as without it, since every solve runs
        Clarabel on one thread (:func:`lpv.synthesis.lmi_problem.solver_options`); only the
        reported times [s] differ. Default None: the groups are solved in this process, one
        after the other. A shared certificate is one problem, always solved in this process.

    Returns
    -------
    list of Synthesis
        One per group, in order. Infeasibility and solver errors are results, not exceptions. One
        scaling serves every group (the spec's, else
        :func:`lpv.synthesis.lmi_scaling.automatic_scaling` of all the plants); each result records
        it in its attempts.

    Raises
    ------
    ConfigError
        For malformed groups or a scaling of the wrong size.

    Examples
    --------
    >>> plant = LinearPlant([[-2.0]], [[3.0]], [[1.0]], [[1.0], [0.0]], [[0.0], [1.0]])
    >>> res = synthesize([[plant]], LmiSpec(decay=0.0, gamma=None, epsilon=1e-8))[0]
    >>> res.status, round(res.gamma, 4)   # optimal level 1/sqrt(a^2 + b^2)
    ('optimal', 0.2774)
    """
    if not isinstance(spec, LmiSpec):
        raise ConfigError("spec", "must be an LmiSpec", type(spec).__name__)
    _check_groups(groups, names)
    names = list(names) if names is not None else [f"group {j + 1}" for j in range(len(groups))]
    plants = [pl for group in groups for pl in group]
    first = given_scaling(plants, spec)
    scalings = (
        (first, automatic_scaling(plants, spec))
        if first is not None
        else (automatic_scaling(plants, spec), retry_scaling(plants, spec))
    )
    batches = (
        [list(range(len(groups)))] if shared_certificate else [[j] for j in range(len(groups))]
    )
    items = [([groups[j] for j in batch], [names[j] for j in batch]) for batch in batches]
    if mapper is not None and runner is None and len(items) > 1:
        solve = functools.partial(
            _solve_item, spec=spec, shared=shared_certificate, scalings=scalings
        )
        solved = list(mapper(solve, items))
    else:
        solved = [
            _solve_batch(batch_groups, batch_names, spec, shared_certificate, scalings, runner)
            for batch_groups, batch_names in items
        ]
    return [syn for batch in solved for syn in batch]


def _solve_item(item, *, spec, shared, scalings) -> list[Synthesis]:
    """One batch ``(groups, names)`` solved with the default runner (picklable for a mapper)."""
    batch_groups, batch_names = item
    return _solve_batch(batch_groups, batch_names, spec, shared, scalings, None)


def _attempt(groups, spec, shared, scaling: Scaling, runner):
    tx, tu = scaling.arrays()
    scaled = [[scale_plant(pl, tx, tu) for pl in group] for group in groups]
    prob = LmiProblem(scaled, spec, _families(spec), shared, tu, runner)
    status, solve_time, compile_time = prob.solve()
    record = Attempt(
        scaling.state, scaling.input, scaling.method, spec.solver, status, solve_time, compile_time
    )
    return prob, scaled, record


def _refined(prob, scaling: Scaling, n_groups: int) -> Scaling | None:
    """The scaling of an inaccurate solution (physical X and gains), or None without one."""
    tx, tu = scaling.arrays()
    try:
        solutions = [prob.solution(j) for j in range(n_groups)]
        gains = [tu[:, None] * (Ys @ np.linalg.inv(Xs)) / tx[None, :] for Xs, Ys, _ in solutions]
    except (TypeError, AttributeError, np.linalg.LinAlgError):  # no values, or a singular X~
        return None
    Xs = solutions[0][0]
    if not (np.all(np.isfinite(Xs)) and all(np.all(np.isfinite(K)) for K in gains)):
        return None
    return solution_scaling(tx[:, None] * Xs * tx[None, :], gains)


def _solve_batch(groups, names, spec, shared, scalings, runner) -> list[Synthesis]:
    prob, scaled, record = _attempt(groups, spec, shared, scalings[0], runner)
    attempts, used = [record], scalings[0]
    retry = (
        scalings[1]
        if record.status == "solver_error"
        else _refined(prob, scalings[0], len(groups))
        if record.status == "optimal_inaccurate"
        else None
    )
    if retry is not None:
        prob, scaled, record = _attempt(groups, spec, shared, retry, runner)
        attempts.append(record)
        used = retry
    status = record.status
    shared_with = tuple(names) if shared and len(names) > 1 else ()
    common = {
        "solve_time_s": sum(a.solve_time_s for a in attempts),
        "compile_time_s": sum(a.compile_time_s for a in attempts),
        "n_solves": len(attempts),
        "attempts": tuple(attempts),
        "shared_with": shared_with,
    }
    history = "; ".join(
        f"attempt {k + 1} ({a.scaling} scaling): {a.status}" for k, a in enumerate(attempts)
    )
    tx, tu = used.arrays()
    if status != "optimal":
        family, why = None, _meaning(status)
        if status in _INFEASIBLE:
            family, diagnosis = _diagnose(scaled, spec, shared, names, tu, runner)
            why += f"; {diagnosis}"
        return [
            Synthesis(nm, status, False, family, f"{nm}: {history}: {why}", **common)
            for nm in names
        ]
    out = []
    for j, nm in enumerate(names):
        Xs, Ys, gamma = prob.solution(j)
        Ks = Ys @ np.linalg.inv(Xs)
        K = tu[:, None] * Ks / tx[None, :]
        X = tx[:, None] * Xs * tx[None, :]
        rho = float(np.trace(K @ X @ K.T)) if spec.gamma is not None else None
        gnorm = float(np.linalg.norm(Ks, 2))
        points = _point_results(groups[j], K)
        res = residual(scaled[j], spec, Xs, Ys, gamma)
        # the certificate promises these figures for K = Y X^-1: recompute them without LMIs
        broken = [
            pr.label or "plant"
            for pr in points
            if pr.decay < spec.decay * (1 - VERIFY_RTOL) - 1e-9
            or pr.hinf > gamma * (1 + VERIFY_RTOL)
        ]
        if res > RESIDUAL_TOL:
            ok, msg = (
                False,
                (
                    f"{nm}: solver status optimal but the re-checked relative LMI residual "
                    f"{res:.3g} > {RESIDUAL_TOL:g}"
                ),
            )
        elif broken:
            ok, msg = (
                False,
                (
                    f"{nm}: the LMIs hold but K = Y X^-1 (||K~|| = {gnorm:.3g}, cond X~ = "
                    f"{np.linalg.cond(Xs):.3g}) misses the certified decay or level at "
                    f"{', '.join(broken)}: an ill-conditioned certificate; bound the gain"
                ),
            )
        else:
            ok, msg = (
                True,
                (
                    f"{nm}: certified: gamma = {gamma:.6g}, decay = {spec.decay:g}, ||K~|| = "
                    f"{gnorm:.4g}"
                ),
            )
        if len(attempts) > 1:
            msg += f" ({history})"
        out.append(
            Synthesis(
                nm,
                status,
                ok,
                None if ok else "certificate",
                msg,
                K=K,
                X=X,
                gamma=gamma,
                decay=spec.decay,
                rho=rho,
                effort=None if rho is None else float(np.sqrt(gamma * rho)),
                kappa=spec.gain_bound,
                gain_norm_scaled=gnorm,
                residual=res,
                points=points,
                **common,
            )
        )
    return out
