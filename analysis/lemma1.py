"""Lemma 1 check: the reaching time of the prescribed-time inequality (:ref:`controller-lemma1`).

The equality case ``dV/dt = -(1 + k^2 V^2) [(2/pi) arctan(k V)]^m`` with
``m = 1 - pi / (2 k T_c)`` reaches ``V = 0`` at exactly ``T(V0) = T_c s0^(1-m)``,
``s0 = (2/pi) arctan(k V0)``. This study integrates the equality case
numerically (scipy's adaptive DOP853 with tight tolerances, stopped by an
event at ``V_end``) and compares with the closed form ``T(V0) - T(V_end)``.
"""

from __future__ import annotations

import math

from scipy.integrate import solve_ivp

from nonlinear.sliding import exponent_m, reaching_time

#: level at which the integration stops; T(V_end) is subtracted from the exact time
V_END = 1e-12


def _simulated_time(V0: float, k: float, m: float, horizon: float) -> float:
    def rhs(_t, v):
        s = (2.0 / math.pi) * math.atan(k * max(v[0], 0.0))
        return [-(1.0 + k * k * v[0] * v[0]) * s**m]

    def reached(_t, v):
        return v[0] - V_END

    reached.terminal = True
    sol = solve_ivp(
        rhs, (0.0, horizon), [V0], method="DOP853", events=reached, rtol=1e-10, atol=1e-15
    )
    if sol.t_events[0].size == 0:
        return math.inf
    return float(sol.t_events[0][0])


def lemma1_study(T_c_values, V0_values, k_factor: float = 1.4) -> list[dict]:
    """Exact and simulated reaching times over initial values and prescribed times.

    Parameters
    ----------
    T_c_values : sequence of float
        Prescribed times [s].
    V0_values : sequence of float
        Initial Lyapunov values V0 = e0^2 / 2 > V_END [rad^2].
    k_factor : float
        k = k_factor pi / T_c (the paper's 1.4).

    Returns
    -------
    list of dict
        Rows ``{"T_c_s", "k", "m", "V0", "exact_s", "simulated_s", "rel_error"}``.
    """
    rows = []
    for T_c in T_c_values:
        k = k_factor * math.pi / T_c
        m = exponent_m(k, T_c)
        for V0 in V0_values:
            exact = float(reaching_time(V0, k, T_c) - reaching_time(V_END, k, T_c))
            simulated = _simulated_time(float(V0), k, m, 2.0 * T_c)
            rows.append(
                {
                    "T_c_s": float(T_c),
                    "k": k,
                    "m": m,
                    "V0": float(V0),
                    "exact_s": exact,
                    "simulated_s": simulated,
                    "rel_error": abs(simulated - exact) / exact,
                }
            )
    return rows
