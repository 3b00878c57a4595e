"""Summaries of a study table: worst-channel metrics and per-controller percentiles."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from nonlinear.layout import CHANNELS
from safeio.errors import ConfigError


def worst_channel(table: pd.DataFrame, metric: str) -> pd.Series:
    """Per row, the largest of a per-channel metric over roll, pitch and yaw.

    ``metric`` is the name without the channel (``"settling_time_s.0.1"``,
    ``"peak_moment_Nm"``); NaN for a diverged row, ``inf`` when a channel
    never settled.

    Parameters
    ----------
    table : pandas.DataFrame
        The study's results table.
    metric : str
        The metric's name without the channel.

    Returns
    -------
    pandas.Series
        The worst channel's value per row.
    """
    columns = [f"{c}.{metric}" for c in CHANNELS]
    missing = [c for c in columns if c not in table.columns]
    if missing:
        raise ConfigError(
            "metric", f"the table has no columns {missing} (kept metrics: study.metrics)", metric
        )
    out = np.max(table[columns].to_numpy(dtype=float), axis=1)  # NaN in any channel propagates
    return pd.Series(out, index=table.index, name=f"worst.{metric}")


#: Worst-channel metrics of :func:`summary` (name without channel, label).
SUMMARY_METRICS = {
    "settling_time_s.0.1": "t_s(0.1 deg) [s]",
    "steady_accuracy_deg": "steady accuracy [deg]",
    "peak_moment_Nm": "peak moment [N m]",
}


def summary(table: pd.DataFrame, controllers=None) -> pd.DataFrame:
    """Per controller: runs, diverged runs, runs never settled (0.1 deg), and the median
    and 95th percentile of the worst-channel metrics of :data:`SUMMARY_METRICS`
    (over the runs that did not diverge; an unsettled run counts as ``inf``).

    Parameters
    ----------
    table : pandas.DataFrame
        The study's results table.
    controllers : sequence of str, optional
        Row order (default: as in the table).

    Returns
    -------
    pandas.DataFrame
        One row per controller.
    """
    controllers = (
        list(dict.fromkeys(table["controller"])) if controllers is None else list(controllers)
    )
    rows = []
    for name in controllers:
        part = table[table["controller"] == name]
        ok = part[part["status"] == "ok"]
        row = {
            "controller": name,
            "runs": len(part),
            "diverged": int((part["status"] == "diverged").sum()),
        }
        for metric in SUMMARY_METRICS:
            if f"roll.{metric}" not in table.columns:
                continue
            values = worst_channel(ok, metric).to_numpy()
            if metric.startswith("settling_time_s"):
                row["never_settled"] = int(np.sum(np.isinf(values)))
            for label, q in (("median", 0.5), ("p95", 0.95)):
                row[f"{label}.{metric}"] = (
                    float(np.quantile(values, q, method="inverted_cdf"))
                    if values.size
                    else math.nan
                )
        rows.append(row)
    return pd.DataFrame(rows)
