"""The report's margins table: the simulated margins of several methods, every bisection in one pool.

:func:`analysis.simulated_margins.simulated_margins` finds the nine margins of one controller;
here the bisections of every controller are one list of jobs for
:func:`analysis.backends.parallel_map`, so that the workers stay busy to the end (a method's
slow downward-gain runs overlap the next method's), and the results are the same as one study
per method: each bisection is the same deterministic computation.
"""

from __future__ import annotations

import time
from functools import partial

from analysis.backends import parallel_map
from analysis.runs import cached_controller
from analysis.simulated_margins import (KINDS, LINEAR_CONTROLLERS, METHODS, MarginSpec, channel_margin, compare,
                                        linear_reference, margins_report, operating_command)


def _table_job(job, nominal, spec: MarginSpec, params: dict, u_stars: dict) -> dict:
    name, kind, channel = job
    return channel_margin((kind, channel), name, params.get(name, {}), nominal, spec, u_stars[name])


def margins_table(controllers=None, nominal=None, spec: MarginSpec | None = None, params: dict | None = None,
                  workers: int | None = None) -> dict:
    """The simulated margins of every method (the report's margins table).

    Parameters
    ----------
    controllers : sequence of str, optional
        Registered controllers (default: :data:`analysis.simulated_margins.METHODS`).
    nominal : VehicleModel, optional
        Their nominal model (default :class:`~nonlinear.vehicle.VehicleModel`).
    spec : MarginSpec, optional
    params : dict, optional
        ``{controller: {parameter: value}}``.
    workers : int, optional
        Processes for the nine bisections of every controller together.

    Returns
    -------
    dict
        ``{controller: simulated_margins(...)}`` (``time_s`` the whole table's); the
        scheduled linear controllers also carry a ``"linear"`` entry,
        :func:`~analysis.simulated_margins.compare` against
        :func:`~analysis.simulated_margins.linear_reference`.
    """
    from hmv.registry import REGISTRY
    from nonlinear.vehicle import VehicleModel

    names = list(controllers) if controllers is not None else [m for m in METHODS if m in REGISTRY]
    nominal = nominal or VehicleModel()
    spec = spec or MarginSpec()
    params = params or {}
    start = time.perf_counter()
    # built (and their errors raised) before forking
    u_stars = {n: operating_command(cached_controller(n, nominal, params.get(n, {})), nominal, spec) for n in names}
    jobs = [(n, kind, i) for n in names for i in range(3) for kind in KINDS]
    details = parallel_map(partial(_table_job, nominal=nominal, spec=spec, params=params, u_stars=u_stars), jobs, workers)
    out = {}
    for n in names:
        out[n] = margins_report(n, spec, u_stars[n], [d for j, d in zip(jobs, details) if j[0] == n],
                                time.perf_counter() - start)
        if n in LINEAR_CONTROLLERS:
            reference = linear_reference(cached_controller(n, nominal, params.get(n, {})), nominal, spec)
            out[n]["linear"] = compare(out[n], reference, spec)
    return out
