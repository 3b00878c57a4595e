"""The report's margins table: the simulated margins of several methods, with the linear check.

The bisections of every method run in one pool (:func:`analysis.simulated_margins.margins_of`);
the scheduled linear controllers also get their simulated margins compared with the linear ones
(:func:`analysis.simulated_margins.compare`).
"""

from __future__ import annotations

from analysis.runs import cached_controller
from analysis.simulated_margins import LINEAR_CONTROLLERS, METHODS, MarginSpec, compare, linear_reference, margins_of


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
    out = margins_of(names, nominal, spec, params, workers)
    for n in names:
        if n in LINEAR_CONTROLLERS:
            reference = linear_reference(cached_controller(n, nominal, params.get(n, {})), nominal, spec)
            out[n]["linear"] = compare(out[n], reference, spec)
    return out
