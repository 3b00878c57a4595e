"""Linear design tools: linearisation, LMI synthesis, analysis, and the flown linear controllers.

Three subpackages and the models they share:

* :mod:`lpv.synthesis` - designs with their certificates: state feedback by LMIs
  (:mod:`~lpv.synthesis.lmi`, :mod:`~lpv.synthesis.lmi_problem`, :mod:`~lpv.synthesis.lmi_scaling`),
  ref [9]'s regional design (:mod:`~lpv.synthesis.regional`, :mod:`~lpv.synthesis.relax`),
  gain-scheduled LQR (:mod:`~lpv.synthesis.lqr`), the rate-bounded ``pdlf`` design
  (:mod:`~lpv.synthesis.pdlf_synthesis`, :mod:`~lpv.synthesis.pdlf_design`,
  :mod:`~lpv.synthesis.pdlf_pipeline`) and rate-bounded output feedback on a grid
  (:mod:`~lpv.synthesis.output_feedback`, ``lpv.synthesize``; :mod:`~lpv.synthesis.of_controller`);
* :mod:`lpv.analysis` - what a design or a gridded system does: fine-grid verification
  (:mod:`~lpv.analysis.verify`), H-infinity norms (:mod:`~lpv.analysis.hinf`), margins, loops and
  loop sensitivities (:mod:`~lpv.analysis.margins`, :mod:`~lpv.analysis.loops`,
  :mod:`~lpv.analysis.loop_analysis`, :mod:`~lpv.analysis.frozen_stability`), rate-bounded bounds
  (:mod:`~lpv.analysis.rate_bounded`, :mod:`~lpv.analysis.worst_trajectory`,
  :mod:`~lpv.analysis.sweep_rate_study`), ref [9]'s dwell-time certificates
  (:mod:`~lpv.analysis.switching`), LPV simulation (:mod:`~lpv.analysis.simulate`, ``lpv.simulate``)
  and the re-checks of stored designs (:mod:`~lpv.analysis.recheck`,
  :mod:`~lpv.analysis.recompute`);
* :mod:`lpv.controllers` - the controllers the simulator flies: ``lpv_ref9`` and ``lqr``
  (:mod:`~lpv.controllers.scheduled`), ``pdlf`` (:mod:`~lpv.controllers.pdlf`), a user's own gains
  and systems (:mod:`~lpv.controllers.lti_adapter`) and the compiled schedule on the sweep
  (:mod:`~lpv.controllers.schedule`);
* shared: trim and linearisation (:mod:`lpv.linearize`), validated specifications
  (:mod:`lpv.specs`, :mod:`lpv.design_config`), gridded systems and generalised plants
  (:mod:`lpv.gridded`, :mod:`lpv.gridded_build`, :mod:`lpv.generalized_plant`,
  :mod:`lpv.named_systems`) and the persistent cache of certified designs (:mod:`lpv.cache`,
  :mod:`lpv.cache_entry`).
"""


def __getattr__(name):
    """``lpv.synthesize`` and ``lpv.simulate``, imported when first used.

    The package stays light.
    """
    if name == "synthesize":
        from lpv.synthesis.output_feedback import synthesize

        return synthesize
    if name == "simulate":
        from lpv.analysis.simulate import simulate

        return simulate
    raise AttributeError(f"module 'lpv' has no attribute {name!r}")
