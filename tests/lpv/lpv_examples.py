"""Gridded LPV examples with known answers, shared by the analysis tests.

``lpvtools_worst_case``: the LPVTools demo "Worst-Case Gain Analysis of LPV System" (from Pfifer and
Seiler, ACC 2014, after Tan, Hang and Chai, Automatica 1997). A first-order plant with
``tau(rho) = sqrt(133.6 - 16.8 rho)``, ``K(rho) = sqrt(4.8 rho - 8.6)`` on ``rho = 2..7`` (6 grid
points), a second-order Pade delay of 0.5 s, a multiplicative input factor ``1 + Delta`` and a
gain-scheduled PI controller (``zeta = 0.7``, ``omega = 0.25``); the output is the error
``e = d - y`` (the sensitivity). With the worst-case ``Delta`` inserted the demo prints the nominal
induced-L2 norms 20.1476 (rate-unbounded) and 1.2968 (``|rho_dot| <= 0.1`` with the basis
``1, rho, rho^2, 1/rho, sqrt(rho)``). It does not print that ``Delta``; ``Delta = +0.1``, the end of
its range, reproduces both figures (``-0.1`` gives 17.28 and 1.28).
"""

from __future__ import annotations

import numpy as np

from lpv.gridded import Basis, GriddedLPV

LPVTOOLS_RATE_UNBOUNDED = 20.1476
LPVTOOLS_RATE_BOUNDED = 1.2968
LPVTOOLS_RATE = 0.1


def lpvtools_loop(rho: float, delta: float = 0.1):
    """State matrices of the demo's closed loop at ``rho``: states ``[x_G, x_delay (2), x_C]``."""
    Td = 0.5
    a, b = Td ** 2 / 12.0, Td / 2.0
    # Pade (a s^2 - b s + 1) / (a s^2 + b s + 1) = 1 - 2 b s / (a s^2 + b s + 1)
    At = np.array([[0.0, 1.0], [-1.0 / a, -b / a]])
    Bt = np.array([0.0, 1.0])
    Ct = np.array([0.0, -2.0 * b / a])
    tau, K = np.sqrt(133.6 - 16.8 * rho), np.sqrt(4.8 * rho - 8.6)
    Kp, Ki = (2 * 0.7 * 0.25 * tau - 1.0) / K, 0.25 ** 2 * tau / K
    g = 1.0 + delta
    u_x, u_d = np.array([-Kp * K, 0.0, 0.0, 1.0]), Kp       # u = x_C + Kp e, e = d - K x_G
    A, B = np.zeros((4, 4)), np.zeros(4)
    A[1:3, 1:3] = At
    A[1:3] += np.outer(Bt * g, u_x)
    B[1:3] += Bt * g * u_d
    v_x = np.concatenate([[0.0], Ct, [0.0]]) + g * u_x       # delay output
    A[0] += v_x / tau
    A[0, 0] -= 1.0 / tau
    B[0] += g * u_d / tau
    A[3, 0] -= Ki * K
    B[3] += Ki
    return A, B[:, None], np.array([[-K, 0.0, 0.0, 0.0]]), np.array([[1.0]])


def lpvtools_basis(rho) -> Basis:
    """The demo's richest basis ``1, rho, rho^2, 1/rho, sqrt(rho)`` with its derivatives."""
    def functions(x):
        x = np.asarray(x, dtype=float).reshape(-1)
        values = np.stack([np.ones_like(x), x, x ** 2, 1.0 / x, np.sqrt(x)], axis=1)
        derivs = np.stack([np.zeros_like(x), np.ones_like(x), 2 * x, -1.0 / x ** 2, 0.5 / np.sqrt(x)], axis=1)
        return values, derivs
    v, d = functions(rho)
    return Basis(v, d, ("1", "rho", "rho2", "1/rho", "sqrt(rho)"), functions)


def lpvtools_worst_case(rate_bound: float = LPVTOOLS_RATE, grid=None, delta: float = 0.1) -> GriddedLPV:
    grid = np.arange(2.0, 8.0) if grid is None else np.asarray(grid, dtype=float)
    mats = [lpvtools_loop(r, delta) for r in grid]
    A, B, C, D = (np.array([m[i] for m in mats]) for i in range(4))
    return GriddedLPV(grid, A, B, C, D, lpvtools_basis(grid), rate_bound, label="LPVTools worst-case demo")


def scalar_system(rate_bound: float = 0.5) -> GriddedLPV:
    """``x' = a x + b d, z = c x`` on two grid points, basis ``1, sigma``."""
    grid = np.array([0.0, 1.0])
    a, b, c = np.array([-1.0, -3.0]), np.array([1.0, 2.0]), np.array([1.0, 1.0])
    basis = Basis(np.stack([np.ones(2), grid], axis=1), np.stack([np.zeros(2), np.ones(2)], axis=1), ("1", "s"))
    return GriddedLPV(grid, a[:, None, None], b[:, None, None], c[:, None, None], np.zeros((2, 1, 1)), basis,
                      rate_bound, label="scalar")
