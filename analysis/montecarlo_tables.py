"""The Monte Carlo study's tables for the report: percentiles with bootstrap intervals, and the
fraction of runs that meet claims C1 and C2 (the report's Monte Carlo runs, reused).
"""

from __future__ import annotations

import math

import numpy as np

#: the setting claims C1 and C2 are judged in over the report's Monte Carlo runs
MONTECARLO_SETTING = (
    "Monte Carlo, {runs} runs per method over the plant's mismatch factors, the "
    "disturbance amplitudes and phases, the initial errors and the sweep profile "
    "(ideal flight computer)"
)

#: percentiles the report's Monte Carlo table shows, each with its bootstrap interval
MC_QUANTILES = (("median", 0.5), ("p95", 0.95))


def montecarlo_percentiles(table, methods, *, resamples: int = 2000, seed: int = 0) -> list[dict]:
    """Per method and worst-channel metric: runs, and each percentile with its bootstrap interval.

    Parameters
    ----------
    table : pandas.DataFrame
        A study table (:func:`analysis.study.run_study`).
    methods : sequence of str
    resamples : int
        Bootstrap resamples (:func:`analysis.bootstrap.percentile_interval`).
    seed : int
        Seed of the resampling.

    Returns
    -------
    list of dict
        ``{"controller", "metric", "runs", "diverged", "not_finite", "median": Interval dict,
        "p95": Interval dict}`` (95 % intervals); diverged runs are left out of the sample, a run
        that never settled is ``inf`` (an interval bound that reaches it is ``inf``).
    """
    from analysis.bootstrap import percentile_interval
    from analysis.study import SUMMARY_METRICS, worst_channel

    rows = []
    for name in methods:
        part = table[table["controller"] == name]
        ok = part[part["status"] == "ok"]
        for metric in SUMMARY_METRICS:
            if f"roll.{metric}" not in table.columns:
                continue
            values = worst_channel(ok, metric).to_numpy(dtype=float)
            row = {
                "controller": name,
                "metric": metric,
                "runs": len(part),
                "diverged": int((part["status"] == "diverged").sum()),
                "not_finite": int(np.sum(~np.isfinite(values))),
            }
            for label, q in MC_QUANTILES:
                interval = percentile_interval(values, q, resamples=resamples, seed=seed)
                row[label] = interval.as_dict()
            rows.append(row)
    return rows


def montecarlo_claim_fractions(
    table,
    T_c: float,
    bound_deg: float = 0.01,
    method: str = "ptadp",
    *,
    resamples: int = 2000,
    seed: int = 0,
) -> dict | None:
    """Claims C1 and C2 over the Monte Carlo runs: the fraction of ``method``'s runs that meet each.

    A diverged run meets neither claim; a run that never settled does not meet C1.

    Parameters
    ----------
    table : pandas.DataFrame
        The report's Monte Carlo table (:func:`analysis.study.run_study`; its runs are reused).
    T_c : float
        PT-ADP's prescribed time [s]: C1 asks worst t_s(0.1 deg) <= T_c.
    bound_deg : float
        C2's bound on the worst steady |e1| [deg].
    method : str
        The controller judged.
    resamples : int
        Bootstrap resamples (:func:`analysis.bootstrap.fraction_interval`).
    seed : int
        Seed of the resampling.

    Returns
    -------
    dict or None
        ``{"C1": entry, "C2": entry}``, each ``{"runs", "met", "diverged", "fraction": Interval
        dict}``; None when ``method`` has no run in the table.
    """
    from analysis.bootstrap import fraction_interval
    from analysis.study import worst_channel

    part = table[table["controller"] == method]
    if part.empty:
        return None
    ok = (part["status"] == "ok").to_numpy()
    criteria = {
        "C1": (worst_channel(part, "settling_time_s.0.1").to_numpy(dtype=float), T_c),
        "C2": (worst_channel(part, "steady_accuracy_deg").to_numpy(dtype=float), bound_deg),
    }
    out = {}
    for cid, (values, bound) in criteria.items():
        met = ok & (np.nan_to_num(values, nan=math.inf) <= bound)
        out[cid] = {
            "runs": len(part),
            "met": int(met.sum()),
            "diverged": int((~ok).sum()),
            "fraction": fraction_interval(met, resamples=resamples, seed=seed).as_dict(),
        }
    return out
