"""What to relax when a region is not certified, and the least-relaxed alternative that certifies.

A region whose synthesis ends without a verdict on feasibility (``optimal_inaccurate``, an
iteration limit, a solver error) says nothing about what to change. :func:`relax` finds out with
a few more syntheses of the region's own plants (:func:`lpv.synthesis.lmi.synthesize`, at most
``2 + probes``; about 8 s for a five-point region):

1. the level: the same decay with ``gamma`` minimised. If that certifies at a level above the
   spec's, the bounded-real family binds ("the level binds") and that least level is offered; if
   no level certifies, the decay family binds; if it certifies at a level within the spec's, no
   family binds: the LMIs are feasible at the spec (the minimised design's certificate meets
   them) and only the effort objective at fixed ``gamma`` missed the solver's accuracy;
2. the decay: with the spec's ``gamma``, the largest decay rate in ``[0, lambda]`` that certifies,
   by bisection (``probes`` halvings, so within ``lambda / 2^probes``): the least-relaxed
   alternative of the same objective. The bisection is skipped only when the decay 0 is proved
   infeasible; a solve at the decay 0 that ends without a verdict (a solver error, an inaccurate
   optimum) says nothing about the larger decays, so they are probed (a decay is offered only
   when its own synthesis certifies).

A narrower region (more regions over the range) is always the third way out; it is named, not
solved for.
"""

from __future__ import annotations

from dataclasses import dataclass

from lpv.specs import LmiSpec
from lpv.synthesis.lmi import _INFEASIBLE, synthesize

__all__ = ["ADVISED_STATUSES", "Relaxation", "relax"]

#: Statuses that say nothing about what binds, so a relaxation is sought for them.
ADVISED_STATUSES = ("optimal_inaccurate", "user_limit", "solver_error", "infeasible_or_unbounded")


@dataclass(frozen=True)
class Relaxation:
    """Which constraint family binds, and the least-relaxed alternatives found.

    Attributes
    ----------
    family : str or None
        ``"bounded_real"`` (the level binds), ``"decay"`` (the decay binds), or None when neither
        relaxation tells (the LMIs are feasible at the spec, or nothing certified).
    level : float or None
        Least H-infinity level that certifies at the spec's decay (``gamma`` minimised) [-].
    decay : float or None
        Largest decay rate found to certify with the spec's ``gamma`` [1/s].
    decay_resolution : float
        Width of the last bisection bracket of ``decay`` [1/s].
    solves : int
        Syntheses run to find these.
    advice : str
        One sentence: what binds, what to relax, and by how much.
    """

    family: str | None
    level: float | None
    decay: float | None
    decay_resolution: float
    solves: int
    advice: str


def _synthesis(plants, spec: LmiSpec, name: str, runner):
    return synthesize([plants], spec, names=[name], runner=runner)[0]


def _certified(plants, spec: LmiSpec, name: str, runner):
    syn = _synthesis(plants, spec, name, runner)
    return syn if syn.certified else None


def relax(plants, spec: LmiSpec, name: str, *, probes: int = 4, runner=None) -> Relaxation:
    """The least-relaxed alternatives to ``spec`` that certify the group ``plants``.

    Parameters
    ----------
    plants : sequence of LinearPlant
        The region's design plants (one certificate).
    spec : LmiSpec
        The specification that did not certify.
    name : str
        The region's name, for the messages.
    probes : int, optional
        Halvings of the decay bracket (at least 1).
    runner : callable, optional
        As in :func:`lpv.synthesis.lmi.synthesize` (tests inject statuses with it).

    Returns
    -------
    Relaxation
        What binds and what certifies.
    """
    solves, level = 0, None
    if spec.gamma is not None:
        solves += 1
        minimised = _certified(plants, spec.replace(gamma=None), name, runner)
        level = None if minimised is None else float(minimised.gamma)
    lo, hi, best = 0.0, spec.decay, None
    if spec.decay > 0.0:
        solves += 1
        zero = _synthesis(plants, spec.replace(decay=0.0), name, runner)
        if zero.certified:
            best = 0.0
        if zero.certified or zero.status not in _INFEASIBLE:
            for _ in range(max(1, probes)):
                mid = 0.5 * (lo + hi)
                solves += 1
                if _certified(plants, spec.replace(decay=mid), name, runner) is not None:
                    lo = best = mid
                else:
                    hi = mid
    gamma = _gamma_text(spec)
    if best is None:
        decay_text = f"no decay in [0, {spec.decay:g}] certifies with gamma {gamma}"
    else:
        decay_text = f"with gamma {gamma}, decay {best:.4g} 1/s certifies (bracket {hi - lo:.2g})"
    feasible = level is not None and level <= spec.gamma * (1 + 1e-4)
    if feasible:
        family = None
        advice = (
            f"no constraint family binds: the LMIs are feasible at this spec (gamma "
            f"minimised certifies {level:.4g} <= {spec.gamma:g} at decay {spec.decay:g}, "
            f"the least level rather than the least effort); the effort objective at fixed "
            f"gamma missed the solver's accuracy; {decay_text}, or use gamma 'min'"
        )
    else:
        family = "bounded_real" if level is not None else "decay" if best is not None else None
        if spec.gamma is None:
            level_text = ""
        elif level is not None:
            level_text = f"gamma {level:.4g} certifies at decay {spec.decay:g}"
        else:
            level_text = f"no level certifies at decay {spec.decay:g}"
        binds = {
            "bounded_real": "the level binds (bounded_real)",
            "decay": "the decay binds (decay)",
            None: "neither relaxation certifies",
        }[family]
        found = "; ".join(p for p in (level_text, decay_text) if p)
        advice = (
            f"{binds}: {found}; relax the decay or gamma that far, or narrow the region "
            "(more regions)"
        )
    resolution = hi - lo if best is not None else spec.decay
    return Relaxation(family, level, best, resolution, solves, advice)


def _gamma_text(spec: LmiSpec) -> str:
    return "minimised" if spec.gamma is None else f"{spec.gamma:g}"
