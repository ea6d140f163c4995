"""Identify the bridge frequency from bogie accelerations of one or more crossings.

Identification runs in stages, each a module with a public function and a result type:

1. :func:`~ishm.identification.validate.validate` — the arguments and crossings checked, the
   search band fixed (:class:`~ishm.identification.validate.Setup`);
2. :func:`~ishm.identification.cancel.cancel` — the shared track cancelled across runs, each
   run's residual on the bridge tested against its control floor
   (:class:`~ishm.identification.cancel.Cancellation`);
3. :func:`~ishm.identification.fit.fit_loaded` — the bridge model fitted to the residuals
   (:class:`ishm.bridgefit.BridgeFit`);
4. :func:`~ishm.identification.judge.judge_loaded` — its uncertainty and verdict: the loaded
   :class:`Estimate`;
5. :func:`~ishm.identification.unloaded.estimate_unloaded` — the unloaded n1 with the train's
   added mass taken out (:class:`Estimate`);
6. :func:`~ishm.identification.answer.answer` — the :class:`Identification`.

Every rule by which a stage refuses is in :mod:`ishm.identification.refusals`.  The comparison
methods (``cross-run-spectrum``, ``aligned-residual``, ``spectral-consensus``) are in
:mod:`ishm.identification.baselines`.  Measured accuracy: ``benchmarks/identify_accuracy.py``.
"""

from ishm.identification.masses import FROM_CROSSINGS, Masses
from ishm.identification.pipeline import identify
from ishm.identification.refusals import (CORRECTION_SPREAD, CROSS_RUN_LEVEL, DISTINCT_LEVEL, MIN_JACKKNIFE_RUNS,
                                          SELF_WEIGHING_FITS, SELF_WEIGHING_TOL, SIGNIFICANCE, WEIGHTING_SIGMAS)
from ishm.identification.result import (LOADED, MASS_CORRECTION, MOVING_MASS, NO_LOADED, NO_MASSES, UNLOADED,
                                        WEIGHED, WEIGHED_BY_FIT, BogieEvidence, Candidate, Estimate,
                                        Identification, LoadedEvidence, RunEvidence, UnloadedEvidence)
from ishm.identification.validate import DEFAULT_METHOD, METHODS, en1991_frequency_band

__all__ = ["identify", "Identification", "Estimate", "Candidate", "LoadedEvidence", "UnloadedEvidence",
           "RunEvidence", "BogieEvidence", "Masses", "en1991_frequency_band", "METHODS", "DEFAULT_METHOD",
           "FROM_CROSSINGS", "LOADED", "UNLOADED", "MOVING_MASS", "MASS_CORRECTION", "NO_MASSES", "NO_LOADED",
           "WEIGHED", "WEIGHED_BY_FIT", "CROSS_RUN_LEVEL", "DISTINCT_LEVEL", "MIN_JACKKNIFE_RUNS",
           "CORRECTION_SPREAD", "SELF_WEIGHING_TOL", "SELF_WEIGHING_FITS", "WEIGHTING_SIGMAS", "SIGNIFICANCE"]
