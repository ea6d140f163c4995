"""The identification pipeline: validate → cancel the track → fit the bridge → judge → unloaded estimate
→ corroborate (coherence, reported, not judged) → answer."""

from __future__ import annotations

from ishm._threads import one_blas_thread
from ishm.errors import ParameterError
from ishm.identification import fit, refusals
from ishm.identification.answer import answer
from ishm.identification.baselines import BASELINES, estimate_baseline
from ishm.identification.cancel import cancel
from ishm.identification.corroborate import corroborate
from ishm.identification.judge import judge_loaded
from ishm.identification.masses import FROM_CROSSINGS
from ishm.identification.result import Identification, LoadedEvidence, loaded_estimate
from ishm.identification.unloaded import estimate_unloaded
from ishm.identification.validate import DEFAULT_METHOD, validate

__all__ = ["identify"]


def identify(crossings, *, band_hz=None, resolution_hz: float = 0.05, method: str = DEFAULT_METHOD,
             files=None, max_chance: float = 0.05, max_spread: float = 0.5,
             max_rel_uncertainty: float = 0.025, unsprung_mass_kg: float | None = None,
             bridge_mass_kg_m: float | None = None, train_model=FROM_CROSSINGS,
             mass_uncertainty: float = 0.0) -> Identification:
    """Identify the bridge frequency from bogie channels of crossings of one bridge.

    The answer, ``frequency_hz``, is the bridge's unloaded first bending frequency n1 when the
    masses for it are at hand: the train's model (by default the one the crossings describe) or
    the unsprung mass per axle, with the bridge's mass per length given or (``cross-run-model``,
    the train's model) weighed from its response.  Otherwise it is the loaded frequency the
    bogies see.  ``refers_to`` says which (:data:`UNLOADED`, :data:`LOADED`);
    :attr:`Identification.loaded` gives the loaded answer either way.

    Parameters
    ----------
    crossings : sequence of Crossing
        Crossings of the same bridge, with speed, entry time, span and train
        geometry, and at least one bogie acceleration channel.
    band_hz : (float, float) or None
        Search band, Hz (default: EN 1991-2 band for the span, widened ×1.25).
    resolution_hz : float
        Frequency grid spacing after zero padding, Hz.
    method : str
        One of :data:`METHODS`: ``cross-run-model`` (the default: a bridge model fitted to the
        cross-run residuals) or a comparison method of :mod:`ishm.identification.baselines`.
    files : sequence of str or None
        Names to report per crossing (default: "run 1", "run 2", …).
    max_chance, max_spread : float
        Refusal thresholds of the consensus methods (aligned-residual, spectral-consensus): the
        largest accepted probability that the agreement of the estimates is chance
        (:func:`ishm.identification.refusals.chance_agreement`), and the largest standard
        deviation of the agreeing estimates as a fraction of the window resolution 1/T.
    max_rel_uncertainty : float
        cross-run: the largest accepted uncertainty as a fraction of the frequency; a larger one
        is reported as a refusal with the estimate kept as the candidate.  For the moving-mass
        unloaded estimate only its evidence (the fit's own uncertainty, half the load models'
        difference and half its difference from the loaded answer corrected) is held against it:
        the loaded frequency's spread over the passage and the masses' uncertainty widen the
        stated uncertainty, which may then exceed it.
    unsprung_mass_kg, bridge_mass_kg_m : float or None
        Both or neither (or the bridge's mass with ``train_model``): the unsprung mass per axle
        (a wheelset with what moves with it, kg) and the bridge's mass per length (kg/m).  With
        them the answer is the unloaded n1 (the loaded one kept beside it): cross-run-model fits
        the bridge model again with the axles as moving masses, the other methods correct their
        loaded answer by the wheelsets' mean added mass (:mod:`ishm.loading`).
    train_model : str, path, mapping, sim.Train, FROM_CROSSINGS or None
        Instead of ``unsprung_mass_kg``: the model of the train that made the crossings (a preset
        name, a train TOML file, a train description in the train-file schema or a
        :class:`sim.train.Train`).  By default (:data:`FROM_CROSSINGS`) the crossings' own: the
        description their train geometry carries (``TrainGeometry.model``), when every crossing
        carries the same one and ``unsprung_mass_kg`` is not given; without one (or with one that
        is no full model) there is no unloaded estimate, and ``unloaded_reason`` says why.  With a
        model the axles carry the train's apparent mass where the loaded bridge vibrates
        (:func:`ishm.loading.apparent_mass`).  Without ``bridge_mass_kg_m`` (cross-run-model
        only) the bridge is weighed from the level of its fitted response to the train's weight:
        the loaded fit's where it answered, else the moving-mass fit's own
        (:mod:`ishm.identification.unloaded`; ``Identification.bridge_mass_kg_m`` and
        ``bridge_mass_from``, its relative uncertainty joining ``mass_uncertainty``).  ``None``:
        no model (the loaded answer, unless ``unsprung_mass_kg`` is given).
    mass_uncertainty : float
        With the masses: the relative standard uncertainty (1σ) of the ratio of the train's mass
        to the bridge's (0.1: the bridge's mass per length known to 10 %).  The unloaded frequency
        scales with sqrt(1 + r), so it adds (f/2)·r/(1 + r)·mass_uncertainty to the unloaded
        estimate's uncertainty, r the mean added-mass ratio.  0 (default): the masses are taken as
        exact, and the summary says so.  With a weighed bridge its own uncertainty is always added.

    Returns
    -------
    Identification
        The answer (``frequency_hz``, ``uncertainty_hz``, both None with a ``reason`` when refused),
        what it refers to, the loaded and unloaded estimates, the evidence per run and the
        coherence at the answer; ``to_dict()`` is the ``--json`` output, ``summary()`` the text.

    Raises
    ------
    ParameterError
        For invalid arguments or crossings that cannot be identified (the message says how to fix it).

    Examples
    --------
    >>> import ishm
    >>> result = ishm.identify(ishm.read("runs/"))                       # doctest: +SKIP
    >>> print(f"{result.frequency_hz:.2f} ± {result.uncertainty_hz:.2f} Hz")   # doctest: +SKIP
    4.52 ± 0.02 Hz
    >>> result.loaded["frequency_hz"]                                    # doctest: +SKIP
    4.46
    """
    setup = validate(crossings, band_hz=band_hz, resolution_hz=resolution_hz, method=method, files=files,
                     max_chance=max_chance, max_spread=max_spread, max_rel_uncertainty=max_rel_uncertainty,
                     unsprung_mass_kg=unsprung_mass_kg, bridge_mass_kg_m=bridge_mass_kg_m, train_model=train_model,
                     mass_uncertainty=mass_uncertainty)
    # one BLAS thread: the fits' matrices are small, and the candidates are already spread over the
    # cores (ishm._threads); BLAS threads on top of them contend for the same cores
    with one_blas_thread():
        loaded, unloaded = _estimates(setup)
        return answer(loaded, unloaded, corroborate(setup, loaded))


def _estimates(setup) -> tuple:
    """The loaded and the unloaded :class:`~ishm.identification.result.Estimate` of a validated campaign."""
    if setup.method in BASELINES:
        loaded = estimate_baseline(setup)
        return loaded, estimate_unloaded(setup, loaded)
    cancellation = cancel(setup)
    if cancellation.refusal:
        loaded = cancellation.refused(setup.method, setup.band_hz)
        return loaded, estimate_unloaded(setup, loaded)
    try:
        bf = fit.fit_loaded(cancellation.track, setup.crossings, setup.span_m, setup.band_hz)
    except ParameterError as exc:
        loaded = loaded_estimate(LoadedEvidence(setup.method, setup.band_hz, cancellation.runs,
                                                cancellation.n_evidence), reason=refusals.no_bridge_fit(exc))
        return loaded, estimate_unloaded(setup, loaded)
    loaded = judge_loaded(setup, cancellation, bf)
    return loaded, estimate_unloaded(setup, loaded, bf, cancellation.track)
