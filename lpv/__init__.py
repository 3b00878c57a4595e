"""Linear design tools: trim and linearisation, LMI synthesis, the ref [9] and LQR baselines, margins.

Modules, one job each:

* :mod:`lpv.linearize` - trim and Jacobians of the simulator's own ``plant_rhs`` at frozen sweep,
  python-control StateSpace / nlsys wrappers, the ref [9] design model.
* :mod:`lpv.lmi` - state-feedback synthesis by LMIs (cvxpy + Clarabel) with structured results.
* :mod:`lpv.hinf` - H-infinity norms (Hamiltonian) and the Riccati state-feedback level.
* :mod:`lpv.regional` - the regional design over a sweep range (ref [9]).
* :mod:`lpv.lqr` - gain-scheduled LQR on the same linearisations.
* :mod:`lpv.schedule` - compiled gain/trim scheduling with overlap blending.
* :mod:`lpv.verify` - fine-grid verification of a schedule without LMIs.
* :mod:`lpv.controllers` - the ``lpv_ref9`` and ``lqr`` controllers.
* :mod:`lpv.margins` - margins, disk margins and bandwidths (linear and simulated).
"""
