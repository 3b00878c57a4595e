"""Controllers made with python-control for the adapter tests: the lqr schedule, and an
observer-based LQG per region designed on the same linearised plants."""

from __future__ import annotations

import control
import numpy as np

from lpv.controllers.lti_adapter import LtiGains, LtiSystems

#: Kalman-filter intensities: moment-disturbance process noise [N m], attitude-error noise [rad]
PROCESS_NM, MEASUREMENT_RAD = 100.0, 1e-4


def schedule_of(lqr) -> dict:
    """The region layout and trim table of an ``lqr`` controller, as adapter parameters."""
    design = lqr.design
    layout = design.spec.layout
    return {"boundaries_deg": tuple(layout.boundaries_deg), "overlap_deg": layout.overlap_deg,
            "trim_sweep_deg": tuple(design.trim_sigma_deg), "trim_u_Nm": design.trim_u,
            "attitude_deg": layout.attitude_deg}


def lqr_gains(lqr) -> LtiGains:
    """The static adapter fed the ``lqr`` controller's own schedule, gains and trim table (the
    workbench's gains fly ``du = +K v``: ``sign = +1``)."""
    return LtiGains(lqr.nominal, gains=list(lqr.design.gains), sign=1, **schedule_of(lqr))


def lqg_system(point, K) -> control.StateSpace:
    """Observer-based controller at one design point, in python-control's convention: the LQR
    gain ``K_pc = -K`` (``K`` the workbench's 3 x 9 gain, ``du = +K v``) on a Kalman estimate of
    ``[e1; e2]`` from ``e1`` alone, ``xi`` fed through, the output fed back negatively.

    ``x' = (A6 - B6 K6 - L C1) x + L e1 - B6 K_xi xi``, ``y = K6 x + K_xi xi`` with ``K6, K_xi``
    the blocks of ``K_pc``, flown as ``du = -y`` (the adapter's default ``sign = -1``; inputs
    ``[e1; e2; xi]``, the ``e2`` columns zero: no rate measurement is used).
    """
    A6, B6, G6 = point.A[:6, :6], point.B[:6], point.Bw[:6]
    C1 = np.hstack([np.eye(3), np.zeros((3, 3))])
    gain, _, _ = control.lqe(A6, G6, C1, np.eye(3) * PROCESS_NM**2, np.eye(3) * MEASUREMENT_RAD**2)
    K_pc = -np.asarray(K)
    K6, K_xi = K_pc[:, :6], K_pc[:, 6:]
    A = A6 - B6 @ K6 - gain @ C1
    B = np.hstack([gain, np.zeros((6, 3)), -B6 @ K_xi])
    D = np.hstack([np.zeros((3, 6)), K_xi])
    return control.ss(A, B, K6, D)


def lqg_systems(lqr) -> LtiSystems:
    """One observer-based LQG per ``lqr`` region (its design point and gain), outputs blended."""
    systems = [lqg_system(r.point, r.K) for r in lqr.design.regions]
    return LtiSystems(lqr.nominal, systems=systems, **schedule_of(lqr))
