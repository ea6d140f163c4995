"""The cancellation stage: the bridge's response left after cancelling the shared track across runs.

:func:`ishm.crossrun.cancel_track` predicts each run's train-mean bogie response from the other
runs' by a filter in position fitted off the bridge; the residual on the bridge is what the bridge
added at that run's speed.  Per run, the residual's power spectrum on the bridge window is
compared with that in a held-out control window of the same length off the bridge: the run is
evidence if the band power ratio exceeds the F distribution's 1 −
:data:`~ishm.identification.refusals.CROSS_RUN_LEVEL` point with B·T degrees of freedom (half the
2·B·T of a rectangular window: Hann and coloured residuals).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from ishm.distributions import f_sf
from ishm.errors import ParameterError
from ishm.identification import refusals
from ishm.identification.validate import DEFAULT_METHOD
from ishm.identification.result import BogieEvidence, LoadedEvidence, RunEvidence, loaded_estimate
from ishm.identification.spectra import bogie_channels, interior_peak, summed_power
from ishm.windows import bogie_window

__all__ = ["Cancellation", "cancel"]

#: The method whose bridge fit takes every run that shares the track (its evidence test is the runs'
#: combined one); the spectrum-based comparison methods need runs that are evidence on their own.
POOLED_EVIDENCE_METHOD = DEFAULT_METHOD

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Cancellation:
    """Result of :func:`cancel`.

    Attributes
    ----------
    track : ishm.crossrun.CancelledCampaign or None
        The cancellation (None where it could not be made).
    runs : tuple of RunEvidence
        Per crossing: its residual's peak (Hz), its evidence test in ``details``, why it was left out.
    spectra : list of ndarray
        The evidence runs' on-bridge residual power spectra, each scaled to unit power in the band.
    f_grid_hz : ndarray
        The spectra's frequencies, Hz.
    refusal : str or None
        Why the cross-run methods cannot go on (None: they can).
    """

    track: object
    runs: tuple
    spectra: list
    f_grid_hz: np.ndarray
    refusal: str | None = None

    @property
    def n_evidence(self) -> int:
        """The runs with bridge evidence."""
        return len(self.spectra)

    def refused(self, method: str, band: tuple):
        """The loaded estimate refused for :attr:`refusal`."""
        return loaded_estimate(LoadedEvidence(method, band, self.runs, self.n_evidence), reason=self.refusal)


def cancel(setup) -> Cancellation:
    """The cancellation stage on the crossings of ``setup`` (:class:`~ishm.identification.validate.Setup`)."""
    start = time.perf_counter()
    out = _cancel(setup)
    logger.info("cancellation: %d of %d runs with bridge evidence%s (%.2f s)", out.n_evidence,
                len(setup.crossings), "" if out.refusal is None else f"; refused: {out.refusal}",
                time.perf_counter() - start)
    return out


def _cancel(setup) -> Cancellation:
    from ishm.crossrun import cancel_track

    crossings, files, band = setup.crossings, setup.files, setup.band_hz
    f_grid = np.arange(0.0, band[1] * 1.2, setup.resolution_hz)
    too_few = refusals.too_few_crossings(len(crossings))
    if too_few:
        return Cancellation(None, _unused_runs(crossings, files), [], f_grid, too_few)
    # the model's transmissibility reaches 1.5× the band's top: keep up to three times it
    try:
        cc = cancel_track(crossings, max_frequency_hz=3.0 * band[1])
    except ParameterError as exc:          # records too short for the cancellation: the data cannot tell
        return Cancellation(None, (), [], f_grid, refusals.no_cancellation(exc))
    unshared = refusals.too_few_share_the_track(np.count_nonzero(cc.used), len(crossings), cc.notes)
    if unshared:
        return Cancellation(cc, (), [], f_grid, unshared)
    runs, spectra = [], []
    for k, (c, name) in enumerate(zip(crossings, files)):
        run, spectrum = _run_evidence(cc, k, c, name, f_grid, band, setup.resolution_hz)
        runs.append(run)
        if spectrum is not None:
            spectra.append(spectrum)
    notes = "; ".join(cc.notes)
    if setup.method == POOLED_EVIDENCE_METHOD:
        p_values = [r.details["p_value"] for r in runs if "p_value" in r.details]
        refusal = refusals.campaign_shows_no_bridge(p_values, len(crossings), notes)
    else:
        refusal = refusals.too_few_evidence_runs(len(spectra), len(crossings), notes)
    return Cancellation(cc, tuple(runs), spectra, f_grid, refusal)


def _unused_runs(crossings, files) -> tuple:
    """The runs' bogie windows, none used (too few crossings for the cross-run method)."""
    runs = []
    for c, name in zip(crossings, files):
        bogies = []
        for b, names in sorted(bogie_channels(c).items()):
            try:
                w = bogie_window(c, b)
            except ParameterError:
                continue
            bogies.append(BogieEvidence(name, c.speed_kmh, b, tuple(names), (w.start_s, w.end_s), None,
                                        float("nan"), 1.0 / w.duration_s))
        runs.append(RunEvidence(name, c.speed_kmh, None, None, False, False, tuple(bogies), {},
                                "not used: too few crossings for the cross-run method"))
    return tuple(runs)


def _run_evidence(cc, k: int, c, name: str, f_grid: np.ndarray, band: tuple, resolution_hz: float) -> tuple:
    """Run ``k``'s evidence and, when it is evidence, its on-bridge residual spectrum (unit power in band)."""
    x, dx = cc.x_m, float(cc.x_m[1] - cc.x_m[0])
    on_mask = (x >= cc.bridge_m[0]) & (x <= cc.bridge_m[1])
    in_band = (f_grid >= band[0]) & (f_grid <= band[1])
    width = band[1] - band[0]
    v = float(cc.speed_m_s[k])
    details = {"speed_correction": float(cc.speed_correction[k]), "position_offset_m": float(cc.offset_m[k]),
               "track_match": None if not np.isfinite(cc.match[k]) else float(cc.match[k])}
    bogies = _cross_run_bogies(c, name, cc, k)
    if not cc.used[k]:
        return RunEvidence(name, c.speed_kmh, None, None, False, False, bogies, {},
                           "left out: it shares no track with the other runs", details), None
    fs_x = v / dx
    nfft = int(2 ** np.ceil(np.log2(fs_x / resolution_hz)))
    p_on = summed_power([cc.residual[k][on_mask]], fs_x, nfft, f_grid)
    duration = on_mask.sum() * dx / v
    if cc.control_m is None:
        return RunEvidence(name, c.speed_kmh, None, None, False, False, bogies, {},
                           "no control window off the bridge", details), None
    ctl = (x >= cc.control_m[0]) & (x <= cc.control_m[1])
    p_ctl = summed_power([cc.residual[k][ctl]], fs_x, nfft, f_grid)
    ratio = float(p_on[in_band].sum() / p_ctl[in_band].sum()) if p_ctl[in_band].sum() > 0 else float("inf")
    dof = max(2.0, width * duration)
    p_value = float(f_sf(dof, dof, ratio))
    details.update({"on_to_control_power": ratio, "p_value": p_value,
                    "window_m": [float(cc.bridge_m[0]), float(cc.bridge_m[1])],
                    "control_window_m": [float(cc.control_m[0]), float(cc.control_m[1])]})
    pk = interior_peak(f_grid, p_on, band)
    peak = None if pk is None else float(pk.frequency_hz)
    no_bridge = refusals.run_shows_no_bridge(ratio, p_value)
    if no_bridge:
        return RunEvidence(name, c.speed_kmh, peak, None, False, False, bogies, {}, no_bridge, details), None
    area = float(p_on[in_band].sum())
    return RunEvidence(name, c.speed_kmh, peak, None, True, False, bogies, {}, None, details), p_on / area


def _cross_run_bogies(c, name, cc, k) -> tuple:
    """Per bogie: the time window (s) in which its first axle is inside the campaign's on-bridge window."""
    from ishm.crossrun import run_times_s

    out = []
    v = float(cc.speed_m_s[k])
    entry = c.entry_time_s + float(cc.offset_m[k]) / v
    groups = bogie_channels(c)
    for b, names in sorted(groups.items()):
        axles = c.train.axles_of_bogie(b)
        if not axles.size:
            continue
        a = float(c.train.axle_distances_m[axles[0]])
        t0, t1 = (float(t) for t in run_times_s(c, v, entry, np.array(cc.bridge_m) + a))
        out.append(BogieEvidence(name, c.speed_kmh, b, tuple(names), (t0, t1), None, float("nan"),
                                 1.0 / (t1 - t0)))
    return tuple(out)
