"""Grid-wise loop analysis of a gridded plant and controller (``loopsens`` and ``loopmargin``).

At every grid point the plant ``P = u -> y`` (``D22 = 0``) and the frozen controller ``K = y -> u``
(``sigma_dot = 0``), connected as ``u = K y``, are first checked for closed-loop stability (the
eigenvalues of the loop's ``A``). Only a stable loop gets its figures:

* the loops broken at the plant input, ``L_i = -K P``, and output, ``L_o = -P K`` (the
  negative-feedback convention of python-control);
* the sensitivities ``S = (I + L)^-1`` and complementary sensitivities ``T = L (I + L)^-1`` at
  input and output, as python-control ``StateSpace`` objects, with their H-infinity norms;
* the balanced MIMO disk margins (skew 0) of ``L_i`` and ``L_o`` by python-control's
  ``disk_margins`` over the given frequencies.

An unstable point reports ``stable: False`` and no margin, no norm and no system: a margin of an
unstable loop would be a number with no meaning.

Units: frequencies [rad/s], gain margins [dB], phase margins [deg].
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import control
import numpy as np

from lpv.analysis.hinf import hinf_norm
from lpv.generalized_plant import GriddedPlant
from lpv.gridded import GriddedLPV
from safeio.errors import ConfigError

__all__ = ["LoopPoint", "loop_analysis"]


@dataclass(frozen=True)
class LoopPoint:
    """The loop at one grid point.

    Attributes
    ----------
    sigma : float
        The grid point [unit].
    stable : bool
        Every closed-loop eigenvalue has a negative real part.
    max_real_pole : float
        The largest real part of the closed-loop eigenvalues [1/s].
    systems : dict
        ``Li``, ``Lo``, ``Si``, ``Ti``, ``So``, ``To`` as python-control ``StateSpace`` (empty
        when unstable).
    peaks : dict
        H-infinity norm of each of ``Si``, ``Ti``, ``So``, ``To`` (empty when unstable).
    disk_input, disk_output : dict
        ``alpha``, ``gain_db``, ``phase_deg`` (None where infinite or not computed) and
        ``note`` (None, or why not computed); empty when unstable.
    """

    sigma: float
    stable: bool
    max_real_pole: float
    systems: dict
    peaks: dict
    disk_input: dict
    disk_output: dict

    def row(self) -> dict:
        """One table row (numbers only).

        Returns
        -------
        dict
            The point's figures.
        """
        out = {"sigma": self.sigma, "stable": self.stable, "max_real_pole": self.max_real_pole}
        out.update({f"peak_{k}": v for k, v in self.peaks.items()})
        for side, dm in (("input", self.disk_input), ("output", self.disk_output)):
            out.update({f"disk_{side}_{k}": v for k, v in dm.items()})
        return out


def _finite(value):
    v = float(np.min(np.atleast_1d(value)))
    return v if np.isfinite(v) else None


def _disk(L, omega) -> dict:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            dm, dgm, dpm = control.disk_margins(L, omega, skew=0.0)
    except (ImportError, ValueError, np.linalg.LinAlgError) as exc:
        return {
            "alpha": None,
            "gain_db": None,
            "phase_deg": None,
            "note": f"not computed: {type(exc).__name__}: {exc}",
        }
    return {"alpha": _finite(dm), "gain_db": _finite(dgm), "phase_deg": _finite(dpm), "note": None}


def loop_analysis(plant: GriddedPlant, controller: GriddedLPV, *, omega=None) -> list[LoopPoint]:
    """Stability, S and T at plant input and output, and disk margins, at every grid point.

    Parameters
    ----------
    plant : GriddedPlant
        The generalised plant; its ``u -> y`` block is the plant of the loop (``D22 = 0``).
    controller : GriddedLPV
        ``y -> u`` on the plant's grid (``u = K y``), frozen at ``sigma_dot = 0``.
    omega : array_like, optional
        Frequencies of the disk margins [rad/s] (default 400 from 1e-3 to 1e4, log-spaced).

    Returns
    -------
    list of LoopPoint
        One per grid point.
    """
    if not isinstance(plant, GriddedPlant):
        raise ConfigError("plant", "must be a GriddedPlant", type(plant).__name__)
    if not isinstance(controller, GriddedLPV) or not np.array_equal(
        controller.grid, plant.system.grid
    ):
        raise ConfigError("controller", "must be a GriddedLPV on the plant's grid")
    b = plant.blocks()
    if np.any(b["D22"]):
        raise ConfigError("D22", "must be 0 for the loop analysis", float(np.max(np.abs(b["D22"]))))
    if controller.B.shape[2] != plant.n_meas or controller.C.shape[1] != plant.n_ctrl:
        raise ConfigError(
            "controller", f"must map {plant.n_meas} measurements to {plant.n_ctrl} controls"
        )
    w = np.logspace(-3, 4, 400) if omega is None else np.asarray(omega, dtype=float).reshape(-1)
    if w.size == 0 or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise ConfigError("omega", "must be finite frequencies > 0 [rad/s]")
    points = []
    for k, sigma in enumerate(plant.system.grid):
        A, B2, C2 = b["A"][k], b["B2"][k], b["C2"][k]
        Ak, Bk, Ck, Dk = controller.A[k], controller.B[k], controller.C[k], controller.D[k]
        A_cl = np.block([[A + B2 @ Dk @ C2, B2 @ Ck], [Bk @ C2, Ak]])
        worst = float(np.max(np.linalg.eigvals(A_cl).real))
        if not worst < 0:
            points.append(LoopPoint(float(sigma), False, worst, {}, {}, {}, {}))
            continue
        P = control.ss(A, B2, C2, np.zeros((C2.shape[0], B2.shape[1])))
        K = control.ss(Ak, Bk, Ck, Dk)
        Li, Lo = -K * P, -P * K
        Ii, Io = (control.ss([], [], [], np.eye(m)) for m in (plant.n_ctrl, plant.n_meas))
        systems = {
            "Li": Li,
            "Lo": Lo,
            "Si": control.feedback(Ii, Li),
            "Ti": control.feedback(Li, Ii),
            "So": control.feedback(Io, Lo),
            "To": control.feedback(Lo, Io),
        }
        peaks = {
            name: float(hinf_norm(s.A, s.B, s.C, s.D).value)
            for name, s in systems.items()
            if name[0] in "ST"
        }
        points.append(
            LoopPoint(float(sigma), True, worst, systems, peaks, _disk(Li, w), _disk(Lo, w))
        )
    return points
