"""The flown linear controllers: the classes the simulator runs, and their compiled schedule.

``lpv_ref9`` and ``lqr`` (:mod:`~lpv.controllers.scheduled.scheduled`), ``pdlf``, the adapters for a
user's own gains and systems, and the compiled gain and trim scheduling on the sweep.
"""
