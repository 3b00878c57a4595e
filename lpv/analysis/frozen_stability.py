"""Is the frozen loop of a user's linear controller stable? The check the adapters of
:mod:`lpv.controllers.lti_adapter` make when they are built, before they are flown.

At each sweep of the controller's grid (:func:`grid_sweeps_deg`) the loop is closed on the full
linearisation of :func:`lpv.analysis.margins.loop_matrices` (25 Hz surface actuators in, the
integral ``xi`` appended), ``x' = A x + B du``, ``v = C x``, with the controller as it flies there,
``x_k' = A_k x_k + B_k v``, ``du = C_k x_k + D_k v``::

    A_cl = [[A + B D_k C, B C_k],
            [B_k C,       A_k  ]]

the matrix :func:`lpv.analysis.loops.loops` closes. A pole with a real part >= 0 at any grid sweep
gives an :class:`UnstableLoopWarning`: most often a gain given in the other sign convention
(python-control's ``control.lqr`` returns ``K`` for ``u = -K x``).
"""

from __future__ import annotations

import itertools
import warnings

import numpy as np

from safeio.errors import WorkbenchWarning

__all__ = [
    "UnstableLoopWarning",
    "closed_loop_matrix",
    "grid_sweeps_deg",
    "unstable_sweeps",
    "warn_if_unstable",
]


class UnstableLoopWarning(WorkbenchWarning):
    """A controller's frozen closed loop has a pole in the closed right half-plane at a grid
    sweep (it is flown anyway: the warning is the user's cue to check the gain's sign)."""


def closed_loop_matrix(A, B, C, Ak, Bk, Ck, Dk) -> np.ndarray:
    """The closed-loop state matrix of the plant ``(A, B, C)`` under ``du = C_k x_k + D_k v``.

    Parameters
    ----------
    A, B, C : ndarray
        The plant from the moment command ``du`` [N m] to ``v = [e1; e2; xi]``, n states.
    Ak, Bk, Ck, Dk : ndarray
        The controller from ``v`` to ``du`` as it flies (the flown signs), n_k states.

    Returns
    -------
    ndarray
        ``A_cl``, shape (n + n_k, n + n_k) [1/s], states ``[x; x_k]``.
    """
    return np.block([[A + B @ Dk @ C, B @ Ck], [Bk @ C, Ak]])


def grid_sweeps_deg(trim_sweep_deg, boundaries_deg) -> tuple[float, ...]:
    """The sweeps at which an adapter's frozen loop is checked [deg].

    The trim table's sweeps and the region boundaries (where neighbouring gains are blended),
    and the middle of each two neighbours of those, so every region's interior is visited.

    Parameters
    ----------
    trim_sweep_deg, boundaries_deg : sequence of float
        The adapter's trim-table sweeps and interior boundaries [deg].

    Returns
    -------
    tuple of float
        Increasing sweeps [deg], without repeats.
    """
    points = sorted({float(s) for s in (*trim_sweep_deg, *boundaries_deg)})
    middles = [0.5 * (a + b) for a, b in itertools.pairwise(points)]
    return tuple(sorted(points + middles))


def unstable_sweeps(controller, sweeps_deg, attitude_deg) -> list[tuple[float, float]]:
    """The grid sweeps where the frozen closed loop has a pole with real part >= 0.

    Parameters
    ----------
    controller : lpv.controllers.lti_adapter.LtiGains or lpv.controllers.lti_adapter.LtiSystems
        A built adapter (its ``frozen_controller`` and ``nominal`` model).
    sweeps_deg : sequence of float
        Frozen sweeps [deg].
    attitude_deg : sequence of 3 float
        Operating attitude of the linearisation [deg].

    Returns
    -------
    list of (float, float)
        ``(sweep [deg], largest real part of the closed-loop poles [1/s])`` per unstable sweep.
    """
    from lpv.analysis.margins import loop_matrices

    att = np.asarray(attitude_deg, dtype=float)
    found = []
    for sweep in sweeps_deg:
        A, B, C, _ = loop_matrices(controller.nominal, sweep, att)
        A_cl = closed_loop_matrix(A, B, C, *controller.frozen_controller(sweep))
        worst = float(np.max(np.linalg.eigvals(A_cl).real))
        if not worst < 0.0:
            found.append((float(sweep), worst))
    return found


def warn_if_unstable(
    controller, sweeps_deg, attitude_deg, convention: str
) -> list[tuple[float, float]]:
    """Warn (:class:`UnstableLoopWarning`, one line) if the frozen loop is unstable at a grid sweep.

    Parameters
    ----------
    controller : lpv.controllers.lti_adapter.LtiGains or lpv.controllers.lti_adapter.LtiSystems
        A built adapter.
    sweeps_deg : sequence of float
        The grid sweeps [deg] (:func:`grid_sweeps_deg`).
    attitude_deg : sequence of 3 float
        Operating attitude [deg].
    convention : str
        How the adapter read its gains, and how to read them the other way (said in the warning).

    Returns
    -------
    list of (float, float)
        The unstable sweeps [deg] and their largest pole real parts [1/s] (:func:`unstable_sweeps`).
    """
    found = unstable_sweeps(controller, sweeps_deg, attitude_deg)
    if found:
        shown = [f"{s:g}" for s, _ in found]
        at = ", ".join(shown) if len(shown) <= 5 else f"{shown[0]}, {shown[1]}, ..., {shown[-1]}"
        worst = max(re for _, re in found)
        warnings.warn(
            f"{controller.name}: the frozen closed loop (25 Hz actuators in) is unstable "
            f"at {len(found)} of {len(sweeps_deg)} grid sweeps ({at} deg; largest pole "
            f"real part {worst:+.4g} 1/s); {convention}",
            UnstableLoopWarning,
            stacklevel=3,
        )
    return found
