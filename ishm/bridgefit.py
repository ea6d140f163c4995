"""Fit a bridge model to the cross-run residuals: the frequency that explains what the bridge added.

After :func:`ishm.crossrun.cancel_track` each run's residual on the bridge is
what the bridge added at that run's speed, seen through the vehicle and
through the cancellation itself (each run's prediction used the other runs'
bridge responses too).  Both are linear, so a candidate bridge predicts the
residuals up to the vehicle's frequency response:

1. the first bending mode (frequency f, damping ratio ζ, unit modal mass)
   driven by the train's axles as moving forces, every axle the same load
   (the fitted amplitude absorbs the level): modal coordinate q(t) for every
   run from its axle geometry, speed and (refined) entry time;
2. the contact displacement each bogie rides on, φ(x)·q(t) under each of its
   axles (φ the mode shape sin(πx/L)), averaged over the bogie's axles and
   over the instrumented bogies exactly as the train mean averages them;
3. the vehicle: contact displacement to bogie acceleration, −(2πf)²·T(f), with
   the transmissibility T(f) unknown — a complex piecewise-linear function
   of log f with ``n_knots`` knots, the same for all runs (the same bogies),
   fitted by linear least squares for every candidate.  T must be smooth
   compared with the bridge's resonance: a T free to vary as fast as the
   ratio of two bridge responses could turn any candidate into the true one.
   Six knots over half the band's lower limit to 1.5× its upper limit
   (about ×1.6 apart) follow a suspension resonance of 10-30 % damping but
   not a bridge resonance of a few per cent;
4. the cancellation: the same filters that produced the residuals, applied
   to the predicted bogie responses (:attr:`CancelledCampaign.filters`), so
   the model's residual is compared with the data's residual;
5. the axles' dynamic loads: each axle presses on the deck with its weight
   plus the inertia of what it carries, and on irregular track the bridge's
   response to that part, near its resonance, can be nearly as large as
   its response to the weight (simulated apart on FRA class 4 track: 20-95 %
   of its power in the bogie window).  The bogies measure it: each axle's
   dynamic load is taken as the run's train-mean bogie acceleration, with
   the bogies' geometric filter divided out and read where the sensors
   were over the axle (:func:`_sensor_geometry`), a second moving load
   (:meth:`_Model.dynamic_loads`) whose bridge response reaches the bogies
   through one complex gain fitted
   with T's knots (2 more real parameters; T times that gain taken as
   constant: the bridge passes its response near its resonance).  The train
   mean stands for every axle (the same track at the same speed), also for
   bogies without sensors.  Only what the other runs predict of it enters
   (the cancellation's prediction: the response to the track): the run's
   own bridge-induced part is the data being fitted, and with a free gain
   it would act as a mass on the bridge and trade off with the frequency
   (tried: the loaded answers moved towards the unloaded n1, 0.76 % from
   the loaded reference against 0.55 % without the term).  The other
   runs' records on the bridge hold their bridge responses too, and these
   reach the prediction through the filters (with 3 runs a campaign was
   answered 9 % low; 5.6 % low after this, still wrong).  So the fit of
   the weight alone is made first, and its fitted bridge-induced response,
   through the same filters, is taken out of the prediction (:meth:`_Model.clean_dynamic_loads`).  On a seeded
   campaign that brings the stand-in from 67 % to 25 % rms off the
   prediction made from a rigid bridge's records.  On the benchmark, against
   the loaded reference, it gave 114 answers against 111 (median 0.51 %
   against 0.56 %).
   The geometric filter: a bogie's frame rides its axles, so its sensors
   see the rail through them, a pair either side of the centre (the train
   mean) through cos(πκ·wheelbase) in wavenumber κ: nothing at twice the
   wheelbase or at two thirds of it, the sign reversed between, while each
   wheelset's inertia loads the deck wherever it is.  Where the bridge's
   frequency meets wavelengths of about the wheelbase (short spans: 18 Hz
   at 100-180 km/h is 1.5-2.8 m, the Shinkansen's 2.5 m) the stand-in read
   where each axle's bogie was, the filter left in, changed sign between
   runs, which one gain cannot follow: an 8.3 m, 18.2 Hz campaign under the
   Shinkansen was answered 4.6 % below n1 (stated 0.2 %) against the
   loaded frequency's 1.9 %.  With the filter divided out (Wiener-
   regularised, :data:`GEOMETRY_FLOOR`) it is answered 1.5 % below n1;
   this fit alone finds 1.6 % below, as it does with the simulated rail
   itself standing in (read where the sensors were over each axle without
   dividing: 1.2 %; before, 3.5 %).  Where a run meets the bridge's
   frequency at wavelengths its bogies barely see (near twice the
   wheelbase), the loads there are not measured at all: no stand-in can
   give them (tried: refusing where the median over runs of |G| at the
   estimate is below 0.3 and the weight-only fit refuses; it refused a 3-run
   campaign answered 6.8 % low, and a right answer on FRA class 4 track,
   median 0.26).

The quasi-static deflection is in the model (the forces' static response)
and cancels in both, like everything fixed in position.  For every
candidate the share of the residual power on the bridge that the best T(f)
leaves unexplained is the misfit; the frequency and damping with the least
misfit are the estimate.  Every run counts equally in the fit (its residual
normalised by its own power): what the model misses (interaction with the
vehicle, the train's mass) grows with the bridge response, so a plain least
squares would let the runs near a resonance speed, with 10-40× the residual
power of the others, decide alone — and they can place the "bridge" where
the bogies bounce.  The plain least-squares estimate is fitted alongside
(both weightings come out of every evaluation; it gets its own bridge place
and damping) as a check.  By default the train's mass on the bridge
is not in the model (moving forces), so the estimate is an effective
*loaded* frequency; given each axle's unsprung mass over the modal mass
(``axle_mass_ratio``), or the train's apparent mass matrix over the axles at
each frequency (``axle_mass_matrices``, :func:`ishm.loading.apparent_mass`:
the bodies' share through the suspension), the axles are moving masses too
and the estimate is the unloaded frequency.
Frequencies in Hz, lengths in m, speeds in m/s, times in s.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass, field

import numpy as np
from scipy.special import fdtrc, fdtri

from ishm._threads import thread_map
from ishm.crossrun import _fast_length, _shifted
from ishm.errors import ParameterError

__all__ = ["BridgeFit", "fit_bridge"]

#: Level of the F test by which a run left out moves the jackknife's estimate to another minimum.
JACKKNIFE_LEVEL = 0.05
#: The rivals of the distinctness test are scanned at every place on every RIVAL_EVERY-th frequency of the
#: grid (the best one's valley then refined): valleys are wider than two grid steps.
RIVAL_EVERY = 2
#: Level of the F test by which a bridge elsewhere within the place search, at another frequency within
#: 10 %, fits as well as the estimate (:attr:`BridgeFit.place_rel_std`): the distinctness test's.
PLACE_LEVEL = 0.05
#: The bogies' geometric filter (:func:`_sensor_geometry`) is divided out of the dynamic loads' stand-in
#: Wiener-regularised, |G|² + GEOMETRY_FLOOR² below: where the sensors see a wavelength at a tenth of its
#: level or less, what they saw of it is not amplified further.
GEOMETRY_FLOOR = 0.1
#: The fit's place-and-frequency search starts again (at most PLACE_RESTARTS times) from a misfit,
#: found within 10 % of the estimate at another place by the scans that follow it, lower than the
#: estimate's by more than the share RESTART_GAIN of it.
PLACE_RESTARTS = 2
RESTART_GAIN = 1e-3
#: Damping ratios searched (the misfit is flat in ζ compared with f; a coarse set suffices).
DAMPING_GRID = (0.005, 0.01, 0.02, 0.04)


@dataclass(frozen=True)
class BridgeFit:
    """Result of :func:`fit_bridge`.

    Attributes
    ----------
    frequency_hz, damping_ratio : float
        The candidate with the least misfit.
    unexplained : float
        Share of the residual power on the bridge left unexplained by it (0-1).
    frequencies_hz, profile : ndarray
        The misfit over the searched frequencies (at the best damping).
    second_unexplained, second_frequency_hz, second_shift_m : float
        The least misfit of candidates more than 10 % away from the estimate, at the estimate's
        place or at any place of the shift grid (the bridge's place and its frequency trade off),
        and where it is: its frequency (Hz) and place (m).  The places are scanned on every
        :data:`RIVAL_EVERY`-th frequency of the grid, the best one's valley refined there.
    jackknife_hz : ndarray
        The estimate with each run's residual left out of the fit in turn.
    fit_length_m : float
        Length of track per run over which the residuals are fitted, m.
    n_parameters : int
        Real parameters fitted per candidate (the transmissibility's knots and the dynamic loads'
        gain).
    dof : float
        Effective number of independent samples in what the best fit leaves
        (:func:`_effective_samples`, summed over runs).
    shift_m : float
        Fitted place of the bridge's first support in the campaign frame, m: with the estimate, the
        least misfit the search found within 10 % of it (:data:`PLACE_RESTARTS`).
    at_edge : bool
        The estimate, the power-weighted one or a jackknife estimate (the
        minimum each run left out takes) lies at the first or last frequency
        searched: no minimum inside the band.
    grid_step : float
        Step of the frequency grid in log f.
    power_weighted_hz, power_weighted_jackknife_hz : float, ndarray
        The estimate with every run weighted by its residual power (plain least squares)
        instead of equally, with its own bridge place, damping and profile (its jackknife): the
        strongest runs decide it.
    power_weighted_unexplained, power_weighted_unexplained_at_estimate : float
        The plain least squares' unexplained share at its own estimate, and at the equal-weight
        estimate (that fit's place and damping).
    curvature_rel_std : float
        Relative standard error of the estimate from the misfit's curvature and the noise left
        (non-linear least squares: var(log f) = 2·s²/m'', s² = m/(dof − p)); inf if the misfit
        is not convex there.
    place_rel_std : float
        Relative uncertainty the bridge's place adds (its error is common to all runs, so the
        jackknife over runs cannot see it): the frequencies within 10 % of the estimate that a
        bridge at any place of the place search fits not significantly worse than the least misfit
        found (the distinctness test's F test, at :data:`PLACE_LEVEL`) can reach farther from it
        than those at the fitted place alone; each farthest reach d taken as two of this
        uncertainty, the excess sqrt(d_free² − d_here²)/2, relative to the estimate (see
        :func:`_place_doubt` for how conservative that is).  0 without a place search or with too
        few degrees of freedom; NaN if not computed (:func:`fit_bridge`'s ``place_doubt``).
    place_range_hz : (float, float)
        From the lowest to the highest of those frequencies with the place free, Hz (there can be
        gaps between; the estimate always within; cut at 10 % from it and at the band's edges);
        (NaN, NaN) if not computed.
    dynamic_loads : bool
        The axles' dynamic loads were in the model (False: their weight alone, by choice or as
        nothing was predicted).
    weight_only : BridgeFit or None
        With the dynamic loads: the fit of the axles' weight alone, made first (its bridge-induced
        response is taken out of the dynamic loads' stand-in); a second model of the same residuals.
        None without the dynamic loads, or when another fit's response was given to clean with.
    transmissibility : ndarray
        The fitted vehicle transmissibility at the estimate, complex, fitted to all runs and with each
        run left out in turn (shape (1 + run,)), times the axles' load over the loaded modal mass
        (the bridge's and the train's added; with the axles as moving masses, the bridge's alone),
        N/kg (:meth:`_Model.transmissibility`): with the train's own transmissibility, axle load and
        added mass it weighs the bridge (:func:`ishm.loading.modal_mass_from_response`).
    bridge_response_m_s2 : ndarray
        The fit's bridge-induced train-mean bogie acceleration, before the cancellation, one row
        per run fitted (the runs ``cc.used`` marks, in order) on the campaign's position grid
        (``cc.x_m``; 0 outside the modelled stretch), m/s²: what the estimate says the bridge
        added to each run.
    power_weighted_dof : float
        Degrees of freedom of a sum of squares weighted as the plain least squares' (Satterthwaite,
        from the equal-weight fit's residual at its estimate: the strongest runs' samples count).
    speeds_m_s : ndarray
        Speeds of the runs fitted, m/s.
    """

    frequency_hz: float
    damping_ratio: float
    unexplained: float
    second_unexplained: float
    frequencies_hz: np.ndarray = field(repr=False)
    profile: np.ndarray = field(repr=False)
    jackknife_hz: np.ndarray = field(repr=False)
    fit_length_m: float = 0.0
    n_parameters: int = 0
    dof: float = 0.0
    speeds_m_s: np.ndarray = field(repr=False, default=None)
    shift_m: float = 0.0
    at_edge: bool = False
    grid_step: float = 0.0
    power_weighted_hz: float = float("nan")
    power_weighted_jackknife_hz: np.ndarray = field(repr=False, default=None)
    power_weighted_unexplained: float = float("nan")
    power_weighted_unexplained_at_estimate: float = float("nan")
    power_weighted_dof: float = 0.0
    curvature_rel_std: float = float("inf")
    place_rel_std: float = 0.0
    place_range_hz: tuple = (float("nan"), float("nan"))
    second_frequency_hz: float = float("nan")
    second_shift_m: float = float("nan")
    dynamic_loads: bool = False
    weight_only: "BridgeFit | None" = field(repr=False, default=None)
    bridge_response_m_s2: np.ndarray = field(repr=False, default=None)
    transmissibility: np.ndarray = field(repr=False, default=None)


def _effective_samples(y: np.ndarray) -> float:
    """Effective number of independent samples of a correlated series for its sum of squares.

    n / (1 + 2·Σ ρ(τ)²), ρ the sample autocorrelation, summed over lags up to
    twice the first lag where ρ ≤ 0 (at most n/4): beyond it the sample
    autocorrelation is noise, whose squares (≈ 1/n each) would bias the sum.
    """
    y = y - y.mean()
    n = y.size
    den = float(y @ y)
    if n < 8 or den <= 0:
        return 1.0
    r = np.correlate(y, y, "full")[n:n + n // 4] / den
    nonpos = np.flatnonzero(r <= 0)
    m = min(r.size, 2 * (int(nonpos[0]) + 1)) if nonpos.size else r.size
    return float(n / (1.0 + 2.0 * np.sum(r[:m] ** 2)))


def _sensor_geometry(c, wavenumbers) -> tuple:
    """How a crossing's train-mean bogie acceleration sees the rail under one axle: (e, G).

    Each instrumented bogie frame rides its axles as a rigid body on equal springs, so a sensor
    at p behind the bogie's first axle (its centre less the channel's offset, positive ahead)
    follows the least-squares line through the axles' inputs, with weights
    W_i = 1/n + (p − d̄)(d_i − d̄)/Σ(d_j − d̄)² on the axles at d_i behind the first (1 for a
    one-axle bogie, whose sensor reads its axle).  A rail profile met by every axle at the same
    place then reaches the train mean (over the channels, as :func:`ishm.crossrun.train_mean`
    averages them, read at the bogie's first-axle position x) as Σ_i W_i·r̈(x − d_i): read at
    x_a + e, e the channels' mean p, it is r̈ at the axle x_a through the filter
    G(κ) = mean over channels of Σ_i W_i·exp(2πiκ(e − d_i)) in wavenumber κ (cycles per m).
    For a pair of sensors either side of the centre G = cos(πκ·wheelbase): wavelengths of twice
    the wheelbase, and of two thirds of it, are invisible, and between them the bogie sees the
    rail with the sign reversed, while each wheelset's inertia still loads the deck.  Above the
    frame's pitch frequency the weights of a single off-centre sensor differ from these (a
    symmetric pair's do not: pitch cancels in the mean).  The inverse filter is long (for a pair on a
    2.5 m wheelbase, regularised at :data:`GEOMETRY_FLOOR`, its taps are 45 % of the peak 10 m away and
    9 % 30 m away): where a record starts or a run's prediction is missing, the step rings some tens
    of metres into the data (the simulator's records start span + 60 m before the bridge).  Returns e (m) and G at
    ``wavenumbers``; e = 0 and G = 1 without a bogie channel on a bogie with axles.
    """
    kap = np.asarray(wavenumbers, dtype=float)
    d = np.asarray(c.train.axle_distances_m, dtype=float)
    terms = []
    for ch in c.channels:
        if ch.body != "bogie" or ch.quantity != "acceleration" or ch.index is None:
            continue
        axles = c.train.axles_of_bogie(ch.index)
        if not axles.size:
            continue
        rel = d[axles] - d[axles[0]]
        mean = float(rel.mean())
        spread = float(np.sum((rel - mean) ** 2))
        if spread == 0.0:                  # one axle, or axles at one place: the frame rides them all alike
            terms.append((mean, np.full(rel.size, 1.0 / rel.size), rel))
            continue
        p = mean - float(ch.offset_m or 0.0)
        w = 1.0 / rel.size + (p - mean) * (rel - mean) / spread
        terms.append((p, w, rel))
    if not terms:
        return 0.0, np.ones(kap.size, dtype=complex)
    e = float(np.mean([t[0] for t in terms]))
    g = np.mean([np.sum(w[:, None] * np.exp(2j * np.pi * kap[None, :] * (e - rel[:, None])), axis=0)
                 for _, w, rel in terms], axis=0)
    return e, g


def _hats(log_knots: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Piecewise-linear hat functions in log f (constant beyond the end knots): shape (n_knots, f.size)."""
    t = np.clip(np.log(np.maximum(f, 1e-9)), log_knots[0], log_knots[-1])
    j = np.clip(np.searchsorted(log_knots, t) - 1, 0, log_knots.size - 2)
    a = (t - log_knots[j]) / (log_knots[j + 1] - log_knots[j])
    out = np.zeros((log_knots.size, f.size))
    cols = np.arange(f.size)
    out[j, cols] += 1.0 - a
    out[j + 1, cols] += a
    return out


class _Model:
    def __init__(self, cc, crossings, span_m: float, band_hz: tuple, n_knots: int, max_shift_m: float = 0.0,
                 axle_mass_ratio: float = 0.0, axle_mass_matrices=None, with_dynamic_loads: bool = True):
        x = cc.x_m
        dx = float(x[1] - x[0])
        runs = np.flatnonzero(cc.used)
        n = runs.size
        h = int(np.abs(cc.taps).max())
        edge = h * dx + 2.0 + max_shift_m
        region = (x >= cc.bridge_m[0] - edge) & (x <= cc.bridge_m[1] + edge)
        i0, i1 = np.flatnonzero(region)[[0, -1]]
        pad = h + int(np.ceil(5.0 / dx))
        lo, hi = max(0, i0 - pad), min(x.size, i1 + pad + 1)
        self.xs = x[lo:hi]
        self.n_x = self.xs.size
        self.nfft = _fast_length(self.n_x + 2 * h + 8)
        self.fit = slice(i0 - lo, i1 - lo + 1)
        self.span = float(span_m)
        self.axle_mass_ratio = float(axle_mass_ratio)      # each axle's moving mass over the modal mass
        self.dx = dx
        kap = np.fft.rfftfreq(self.nfft, dx)                       # cycles per m
        phase = np.exp(2j * np.pi * kap[None, :] * cc.taps[:, None] * dx)
        mix = np.eye(n)[:, :, None] - np.einsum("klt,tq->klq", cc.filters[np.ix_(runs, runs)], phase)
        log_knots = np.linspace(np.log(band_hz[0] / 2.0), np.log(band_hz[1] * 1.5), n_knots)
        self.log_knots = log_knots
        self.speeds = cc.speed_m_s[runs]
        # G[k, j, l, q]: residual of run k at wavenumber q from knot j of T acting on run l's contact input
        basis = np.array([-(2 * np.pi * v * kap) ** 2 * _hats(log_knots, v * kap) for v in self.speeds])
        G = np.einsum("klq,ljq->kjlq", mix, basis)
        # as (q, k·j, l): one batched product per wavenumber with the runs' contact spectra
        self.G_t = np.ascontiguousarray(G.transpose(3, 0, 1, 2).reshape(kap.size, n * log_knots.size, n))
        self.n_knots = log_knots.size
        self._basis = basis                                        # (run, knot, q): T without the cancellation
        self._bogie_gain = -(2 * np.pi * self.speeds[:, None] * kap) ** 2
        # each axle's dynamic load: the run's train-mean bogie acceleration as the other runs predict it
        # (the response to the track, without the run's own bridge-induced part, its residual), with the
        # bogies' geometric filter taken out and read where the sensors were over the axle
        # (:func:`_sensor_geometry`), scaled to the static loads' level; zero where a run's prediction is
        # missing (beyond the records' common stretch).  Its bridge response reaches the bogies through one
        # complex gain: contact displacement to bogie acceleration, T·gain taken as constant (the bridge
        # passes its response near its resonance).  None where there is nothing to predict (smooth rails:
        # no cancellation, the prediction is 0)
        self.accel_x = cc.x_m
        predicted = cc.mean[runs] - cc.residual[runs]
        self._missing = np.isnan(predicted)
        geometry = [_sensor_geometry(crossings[k], np.fft.rfftfreq(2 * x.size, dx)) for k in runs]
        self.sensor_lead = np.array([g[0] for g in geometry])        # per run: the sensors behind a bogie's first axle, m
        self._geometry = np.array([g[1] for g in geometry])           # (run, wavenumber of a 2·len(x) transform)
        self._predicted = self._deconvolved(np.nan_to_num(predicted))
        self._scale = float(np.sqrt(np.mean(self._predicted[:, lo:hi] ** 2)))
        with_dynamic_loads = with_dynamic_loads and self._scale > 0
        self.accel = self._predicted / self._scale if with_dynamic_loads else None
        self.G_dyn = np.ascontiguousarray(np.einsum("klq,lq->qkl", mix, self._bogie_gain)) if with_dynamic_loads else None
        self.use_dynamic = with_dynamic_loads        # False: the model of the weight alone (the term kept aside)
        self._filters, self._taps, self._lo = cc.filters[np.ix_(runs, runs)], np.rint(cc.taps).astype(int), lo
        self.data2 = np.nan_to_num(cc.residual[runs][:, lo:hi][:, self.fit])     # (n_run, n_fit)
        self.run_power = np.sum(self.data2 ** 2, axis=1)
        # the runs' weights in the fit, one row per weighting: every run counts equally (its residual
        # power normalised; a run without residual counts for nothing), and every run by its residual
        # power (the plain least squares)
        equal = np.where(self.run_power > 0, 1.0 / np.where(self.run_power > 0, self.run_power, 1.0), 0.0)
        self.weights = np.stack([equal, np.ones(n) / max(float(self.run_power.mean()), 1e-300)])
        self.n_fit = self.data2.shape[1]
        self.power = self.weights @ self.run_power                                 # per weighting
        # per run, fixed: the axles' positions at the first step of a time grid of step dx/v (the
        # modal load; an axle advances dx a step) and where each instrumented bogie's axles are when
        # its first axle is at each x of xs
        first_positions, n_steps, steps, gathers = [], [], [], []
        for k in runs:
            c = crossings[k]
            v = float(cc.speed_m_s[k])
            entry = c.entry_time_s + float(cc.offset_m[k]) / v
            d = c.train.axle_distances_m
            bogies = [int(ch.index) for ch in c.channels
                      if ch.body == "bogie" and ch.quantity == "acceleration" and ch.index is not None]
            bogies = [b for b in bogies if c.train.axles_of_bogie(b).size]
            # several channels on one bogie ride on the same contact: one term, weighted by their share
            ids, counts = np.unique(bogies, return_counts=True)
            bogie_axles = [c.train.axles_of_bogie(int(b)) for b in ids]
            dt = dx / v
            t0 = entry + (self.xs[0] - 5.0) / v
            nt = int(np.ceil((d[-1] + span_m + self.xs[-1] - self.xs[0] + 10.0) / dx)) + 2
            first_positions.append(v * (t0 - entry) - d)                              # (n_axles,)
            n_steps.append(nt)
            steps.append(dt)
            m = max(a.size for a in bogie_axles)
            # axle offsets in each bogie; a bogie with fewer axles is padded with an offset that
            # puts the axle far off the bridge (weight 0 in the mode shape)
            rel = np.full((len(bogie_axles), m), -1e9)
            first = np.zeros(len(bogie_axles))
            for b, axles in enumerate(bogie_axles):
                rel[b, :axles.size] = d[axles] - d[axles[0]]
                first[b] = d[axles[0]]
            pos = (entry + (first + self.xs[0]) / v - t0) / dt                     # fractional time index
            j0 = np.floor(pos).astype(int)
            xb = self.xs[None, None, :] - rel[:, :, None]                            # (n_bogie, m, n_x)
            n_axles = np.array([a.size for a in bogie_axles], dtype=float)
            gathers.append((j0, pos - j0, xb, n_axles, counts / counts.sum()))
        # the modal load of all runs on one padded time grid (zeros after a run's end change nothing
        # before it: the response is causal); runs with fewer axles or bogies are padded with axles
        # far off the bridge and bogies of zero weight
        n_b = max(g[0].size for g in gathers)
        n_m = max(g[2].shape[1] for g in gathers)
        n_a = max(p.size for p in first_positions)
        self.nt = max(n_steps)
        self.steps = np.array(steps)
        self.n_steps = np.array(n_steps)
        self.x_first = np.full((n, n_a), -1e9)                  # each axle's position at the first step, m
        j0 = np.zeros((n, n_b), dtype=int)
        self.frac = np.zeros((n, n_b))
        self.xb = np.full((n, n_b, n_m, self.n_x), -1e9)
        self.bogie_weight = np.zeros((n, n_b))
        for i, (p, (j, frac, xb, n_axles, share)) in enumerate(zip(first_positions, gathers)):
            self.x_first[i, :p.size] = p
            j0[i, :j.size], self.frac[i, :j.size] = j, frac
            self.xb[i, :j.size, :xb.shape[1]] = xb
            self.bogie_weight[i, :j.size] = share / n_axles
        # the sampler's pattern: row (run, x) takes each bogie's q at two neighbouring steps
        x = np.arange(self.n_x)
        cols = (np.arange(n) * self.nt)[:, None, None] + j0[:, None, :] + x[None, :, None]   # (run, x, bogie)
        self.sampler_cols = np.stack([cols, cols + 1], axis=-1).ravel()
        self.sampler_ptr = np.arange(0, self.sampler_cols.size + 1, 2 * n_b)
        self.added_nodes_hz = None
        self._static = {}              # the weight's contact response by (place, damping, frequency)
        if axle_mass_matrices is not None:
            self._added_at_nodes(axle_mass_matrices, [len(crossings[k].train.axle_distances_m) for k in runs],
                                 runs, band_hz, max_shift_m)
        self.set_shift(0.0)

    def _added_at_nodes(self, matrices, n_axles, runs, band_hz, max_shift_m) -> None:
        """The added modal mass a(t) = φ(t)ᵀ·A(f)·φ(t) at the bridge's place 0, with A each run's
        axle mass matrix over the modal mass, on frequency nodes and on a time grid wide enough for
        every place :meth:`set_shift` takes (a bridge k grid steps further on meets every axle k
        steps later).  The nodes reach from the band to where a loaded bridge vibrates
        (f/sqrt(1 + a) for −0.5 < a < 0.9), 5 % apart, and closer where linear interpolation
        between them would miss A by more than 1 % of its largest entry (a lightly damped
        suspension); a matrix that changes faster than nodes 0.3 % apart resolve, or that is not
        real and finite at every node, or an added mass outside (−0.5, 0.9) of the modal mass,
        is refused."""
        L, dx, nt = self.span, self.dx, self.nt
        lo, hi = band_hz[0] / 1.4, band_hz[1] * 1.5
        used = list({id(matrices[k]): matrices[k] for k in runs}.values())
        for i, k in enumerate(runs):
            A = np.asarray(matrices[k](float(np.sqrt(lo * hi))))
            if A.shape != (n_axles[i], n_axles[i]) or np.iscomplexobj(A) or not np.all(np.isfinite(A)):
                raise ParameterError(f"axle_mass_matrices[{k}] gives a {A.shape} {A.dtype} matrix for a train of "
                                     f"{n_axles[i]} axles: give a real, finite matrix over its axles")
        step = np.log(1.05)
        for _ in range(5):
            n = max(2, int(np.ceil(np.log(hi / lo) / step)) + 1)
            nodes_hz = np.exp(np.linspace(np.log(lo), np.log(hi), n))
            mids = np.sqrt(nodes_hz[:-1] * nodes_hz[1:])
            worst, at_nodes = 0.0, {}
            for fun in used:
                at = at_nodes[id(fun)] = np.array([fun(f) for f in nodes_hz])
                mid = np.array([fun(f) for f in mids])
                if np.iscomplexobj(at) or not (np.all(np.isfinite(at)) and np.all(np.isfinite(mid))):
                    raise ParameterError("the axles' mass matrices are not real and finite at every frequency "
                                         f"of {lo:.2f}-{hi:.2f} Hz: give real, finite matrices")
                scale = max(float(np.max(np.abs(at))), 1e-300)
                worst = max(worst, float(np.max(np.abs(mid - 0.5 * (at[:-1] + at[1:])))) / scale)
            if worst <= 0.01:
                break
            step /= 2.0
        else:
            raise ParameterError(f"the axles' mass matrices change too fast with frequency for nodes "
                                 f"{100 * (np.exp(2 * step) - 1):.1f} % apart (interpolation misses them by "
                                 f"{100 * worst:.0f} %): an undamped or very lightly damped suspension resonance "
                                 "in the band; give the suspension's damping")
        self.added_nodes_hz = nodes_hz
        self._pad = int(np.ceil((max_shift_m + 6.0) / dx)) + 3
        j = np.arange(-self._pad, nt + self._pad)
        nodes = np.zeros((nodes_hz.size, runs.size, j.size))
        for i, k in enumerate(runs):
            x = self.x_first[i, :n_axles[i]][None, :] + j[:, None] * dx                 # (t, axle)
            phi = np.where((x >= 0) & (x <= L), np.sin(np.pi / L * np.clip(x, 0.0, L)), 0.0)
            rows = np.flatnonzero(phi.any(axis=1))
            on = phi[rows]
            for n, A in enumerate(at_nodes[id(matrices[k])]):
                nodes[n, i, rows] = np.sum((on @ A) * on, axis=1)                          # φᵀ·A·φ per step
        if nodes.min() <= -0.5 or nodes.max() >= 0.9:
            n, i, _ = np.unravel_index(int(np.argmax(np.abs(nodes - 0.2))), nodes.shape)
            raise ParameterError(f"the axles' mass matrices add {100 * nodes[n, i].max():.0f} % and take "
                                 f"{100 * max(-nodes[n, i].min(), 0.0):.0f} % of the bridge's modal mass at "
                                 f"{nodes_hz[n]:.2f} Hz (run {runs[i] + 1}): outside the -50 % to 90 % the "
                                 "moving-mass model carries (a suspension resonance, or masses of another bridge)")
        self._added_nodes0 = nodes

    def _deconvolved(self, rows: np.ndarray) -> np.ndarray:
        """Rows on ``cc.x_m`` (run, x) with each run's bogie geometry filter (:func:`_sensor_geometry`)
        divided out, Wiener-regularised at :data:`GEOMETRY_FLOOR`; zero where the prediction is missing."""
        n = rows.shape[1]
        g = self._geometry
        spectrum = np.fft.rfft(rows, 2 * n, axis=1) * np.conj(g) / (np.abs(g) ** 2 + GEOMETRY_FLOOR ** 2)
        out = np.fft.irfft(spectrum, 2 * n, axis=1)[:, :n]
        out[self._missing] = 0.0
        return out

    def set_shift(self, shift_m: float) -> None:
        """Put the model's bridge at [shift_m, shift_m + span] in the campaign frame (m).

        The frame's origin is the mean of the runs' reported bridge positions; its error, common
        to all runs, is not seen by the cross-run alignment and is fitted here instead.
        """
        from scipy.sparse import csr_matrix

        self.shift_m = s = float(shift_m)
        L, dx, n_run, nt = self.span, self.dx, self.steps.size, self.nt

        def shape(x):
            return np.where((x >= 0) & (x <= L), np.sin(np.pi / L * x), 0.0)

        # modal load of unit forces: each axle is on the bridge for about L/dx steps (it advances dx a step)
        step = np.ceil((s - self.x_first) / dx)[..., None] + np.arange(int(L / dx) + 2)        # (run, axle, k)
        on = (step >= 0) & (step < self.n_steps[:, None, None])
        where = (step + (np.arange(n_run) * nt)[:, None, None])[on].astype(int)
        value = shape((self.x_first[..., None] + step * dx - s)[on])
        self.loads = np.bincount(where, value, minlength=n_run * nt).reshape(n_run, nt)
        # for the dynamic loads: where a bogie's first axle is when its sensors are over the axle at those
        # steps (fractional index into accel_x)
        self._dyn_cache = {}
        if self.G_dyn is not None:
            ahead = (self.x_first + self.sensor_lead[:, None])[..., None] + step * dx
            self._dyn_at = (where, value, ((ahead - self.accel_x[0]) / dx)[on], np.broadcast_to(
                np.arange(n_run)[:, None, None], step.shape)[on])
        # the axles' added modal mass, Σ m·φ², when they move with the deck; with mass matrices, at each
        # frequency node, the precomputed a(t) of place 0 read k steps later (k the place in whole steps)
        self.added = (self.axle_mass_ratio * np.bincount(where, value * value, minlength=n_run * nt).reshape(n_run, nt)
                      if self.axle_mass_ratio > 0 else None)
        if self.added_nodes_hz is not None:
            # a(t; s) = a(t − s/dx; 0), linear between the whole steps either side
            k = int(np.floor(s / dx))
            w = s / dx - k
            first = self._added_nodes0[:, :, self._pad - k:self._pad - k + nt]
            self.added_nodes = (1.0 - w) * first + w * self._added_nodes0[:, :, self._pad - k - 1:self._pad - k - 1 + nt]
        # the mode shape under each bogie's axles, averaged over its axles and weighted by its channels
        phi = shape(self.xb - s).sum(axis=2) * self.bogie_weight[..., None]                # (run, bogie, x)
        phi = phi.transpose(0, 2, 1)                                                        # (run, x, bogie)
        w1 = self.frac[:, None, :] * phi                # linear interpolation between the two steps
        data = np.stack([phi - w1, w1], axis=-1).ravel()
        # the train mean of every run's contact displacement as one sparse map of the flattened q
        self.sampler = csr_matrix((data, self.sampler_cols, self.sampler_ptr), shape=(n_run * self.n_x, n_run * nt))

    @property
    def n_dynamic(self) -> int:
        """Complex gains of the dynamic loads' term in the model (1, or 0 without it)."""
        return 1 if self.G_dyn is not None and self.use_dynamic else 0

    def fitted_response(self, f_hz: float, zeta: float) -> np.ndarray:
        """The bogies' train-mean bridge-induced acceleration, before the cancellation, of the
        equal-weight fit to all runs of the candidate at the current place: shape (run, x) on
        :attr:`xs`, in the units of the data (the fitted T applied to the contact displacement,
        with the dynamic loads' term when it is in the model)."""
        f = np.array([f_hz], dtype=float)
        full = self._columns(f, zeta)
        cols = self._columns_at(full, f, zeta, (0,))[0][0]                   # (column, run, sample)
        coef = self._all_runs_fit(cols[None])[0][0, 0]                     # every run counting equally
        parts = [self._columns(f, zeta, cancelled=False)[0]]
        if self.n_dynamic:
            parts.append(self._columns(f, zeta, self.dynamic_loads(0)[None], cancelled=False)[0, 0])
        return np.einsum("c,ckn->kn", coef, np.concatenate(parts, axis=0)[..., :self.n_x])

    def transmissibility(self, f_hz: float, zeta: float) -> np.ndarray:
        """The fitted T at ``f_hz`` of the equal-weight fit of the candidate (f, ζ) at the current place:
        complex, shape (1 + run,), fitted to all runs and with each run left out in turn.

        The model's loads are unit forces (N) on a unit modal mass (kg), so the fitted T carries the
        response's level: the vehicle's transmissibility from contact displacement to bogie
        acceleration over −ω², times the axles' load over the modal mass (N/kg; with moving forces at
        the loaded frequency, the loaded mode's: the bridge's and the train's added mass)."""
        f = np.array([f_hz], dtype=float)
        cols = self._columns_at(self._columns(f, zeta), f, zeta, (0,))[0]             # (1, column, run, sample)
        _, gram, rhs = self._normal_equations(cols)
        coef = self._leave_one_out_fits(gram, rhs)[0][0, 0]                           # equal weights: (1 + run, col)
        k = self.n_knots
        return (coef[:, :k] + 1j * coef[:, k:2 * k]) @ _hats(self.log_knots, f)[:, 0]

    def on_xs(self, rows: np.ndarray) -> np.ndarray:
        """Rows on the campaign's position grid (``cc.x_m``) cut to :attr:`xs`."""
        return rows[:, self._lo:self._lo + self.n_x]

    def on_campaign(self, rows: np.ndarray) -> np.ndarray:
        """Rows on :attr:`xs` put on the campaign's position grid (``cc.x_m``), 0 beyond."""
        full = np.zeros((rows.shape[0], self.accel_x.size))
        full[:, self._lo:self._lo + self.n_x] = rows
        return full

    def clean_dynamic_loads(self, response: np.ndarray) -> None:
        """Take the bridge out of the dynamic loads' stand-in: ``response`` (run, x on :attr:`xs`) is
        the bogies' bridge-induced acceleration (:meth:`fitted_response`); the other runs' share of it,
        through the cancellation's filters, leaves each run's prediction."""
        if self.G_dyn is None:
            return
        full = self.on_campaign(response)
        through = np.zeros_like(full)
        for t, tap in enumerate(self._taps):           # the filters read row l at i + tap, as in _cancel
            through += self._filters[:, :, t] @ _shifted(full, int(tap), 0.0)
        through[self._missing] = 0.0                    # no prediction there: nothing to clean
        self.accel = (self._predicted - self._deconvolved(through)) / self._scale
        self._dyn_cache = {}

    def dynamic_loads(self, k: int = 0) -> np.ndarray:
        """Modal load of the axles' dynamic loads, shape (run, t) on the time grid of :attr:`loads`.

        Each axle's load beyond its weight is the inertia of what it carries; the bogies' measured
        accelerations stand for it: the run's train-mean bogie acceleration as the other runs
        predict it (its response to the track, without the run's own bridge-induced part, and without
        the others' as fitted once :meth:`clean_dynamic_loads` is called), with the bogies' geometric
        filter divided out (:meth:`_deconvolved`), read where the sensors were over the axle (the
        bogie's first axle :attr:`sensor_lead` ahead of it, on ``accel_x``), the same for every axle of the train
        (the train's bogies on the same track at the same speed), times φ at the axle.  The track
        stays where it is when the bridge moves: with ``k`` the acceleration is read k grid steps
        further on, as a bridge k steps further on meets it (its columns then shifted k samples
        like the static loads', :meth:`_columns_at`).  In units of the static loads' level (the
        acceleration normalised by its rms over the modelled stretch); zero where the record ends.
        """
        if k not in self._dyn_cache:
            where, value, u, run = self._dyn_at
            u = u + k
            j = np.floor(u).astype(int)
            w = u - j
            n = self.accel.shape[1]
            inside = (j >= 0) & (j + 1 < n)
            jj = np.clip(j, 0, n - 2)
            a = np.where(inside, (1.0 - w) * self.accel[run, jj] + w * self.accel[run, jj + 1], 0.0)
            self._dyn_cache[k] = np.bincount(where, value * a, minlength=self.loads.size).reshape(self.loads.shape)
        return self._dyn_cache[k]

    def contact(self, f_hz, zeta: float, loads: np.ndarray | None = None) -> np.ndarray:
        """Train-mean contact displacement per run for a unit modal mass, on ``xs``.

        Shape (run, x) for one frequency, (frequency, run, x) for an array of them.  ``loads``
        (run, t): another modal load than the unit static forces' (:attr:`loads`), e.g.
        :meth:`dynamic_loads`, with the same moving masses; (place, run, t): several such, one
        response for all (the result then has a place axis after the frequency's).
        """
        freqs = np.atleast_1d(np.asarray(f_hz, dtype=float))
        if loads is None:
            # the weight's response depends on the place, the damping and the frequency alone: kept, as
            # the fits come back to the same candidates (the weight-only fit's are the dynamic one's too)
            keys = [(self.shift_m, float(zeta), float(f)) for f in freqs]
            missing = [j for j, key in enumerate(keys) if key not in self._static]
            if missing:
                for j, q in zip(missing, self._contact(freqs[missing], zeta, self.loads)):
                    self._static[keys[j]] = q
            out = np.array([self._static[key] for key in keys])
            return out if np.ndim(f_hz) else out[0]
        out = self._contact(freqs, zeta, np.asarray(loads))
        return out if np.ndim(f_hz) else out[0]

    def _contact(self, freqs: np.ndarray, zeta: float, loads: np.ndarray) -> np.ndarray:
        """:meth:`contact` for an array of frequencies, computed."""
        n_run = self.steps.size
        n_load = loads.size // (n_run * self.nt)
        flat = loads.reshape(n_load * n_run, self.nt)
        steps = np.tile(self.steps, n_load)
        if self.added_nodes_hz is not None:
            # a(t) with A taken where the loaded bridge vibrates, f/sqrt(1 + a(t)): one fixed-point step from
            # A at f (a is a few per cent and A smooth: the next step moves a by its square)
            log_f = np.broadcast_to(np.log(freqs)[:, None, None], (freqs.size,) + self.added_nodes.shape[1:])
            first = self._added_at(log_f)
            added = np.tile(self._added_at(log_f - 0.5 * np.log1p(first)), (1, n_load, 1))
            q = _moving_mass_response(flat, added, steps, freqs, zeta)
        elif self.added is None:
            q = _modal_response(flat, steps, freqs, zeta)                       # (f, load·run, t)
        else:
            q = _moving_mass_response(flat, np.tile(self.added, (n_load, 1)), steps, freqs, zeta)
        out = (self.sampler @ q.reshape(freqs.size * n_load, -1).T).T.reshape(freqs.size, n_load, n_run, self.n_x)
        return out[:, 0] if loads.ndim == 2 else out

    def _added_at(self, log_f: np.ndarray) -> np.ndarray:
        """a(t) of each run at the frequencies exp(``log_f``) (shape (f, run, t), one per sample), linear in
        log f between the nodes."""
        pos = np.interp(log_f, np.log(self.added_nodes_hz), np.arange(self.added_nodes_hz.size))
        j = np.minimum(pos.astype(int), self.added_nodes_hz.size - 2)
        w = pos - j
        run = np.arange(self.added_nodes.shape[1])[None, :, None]
        t = np.arange(self.added_nodes.shape[2])[None, None, :]
        return (1.0 - w) * self.added_nodes[j, run, t] + w * self.added_nodes[j + 1, run, t]

    def misfits(self, f_hz, zeta: float, residual: bool = False, leave_out: bool = True) -> np.ndarray:
        """Unexplained share of the residual power for the candidate, per weighting of the runs.

        Shape (weighting, 1 + run): [all runs, run 1 left out, …] for each row of
        :attr:`weights` (row 0: every run counts equally; row 1: every run by its residual
        power).  For an array of frequencies, one such block per frequency, computed in
        batches.  Without ``leave_out``, the fits to all runs only (last axis of size 1, the
        same numbers up to rounding, for less: what a search needs).  With ``residual`` (one
        frequency only): what the equal-weight fit to all runs leaves of each run's data instead.
        """
        if np.ndim(f_hz) and residual:
            raise ValueError("residual=True takes one frequency")
        if np.ndim(f_hz):
            return self.misfits_at_shifts(f_hz, zeta, [self.shift_m], leave_out=leave_out)[1][0]
        return self._misfits(np.array([f_hz], dtype=float), zeta, (0,), residual, leave_out)[0][0]

    def misfits_at_shifts(self, f_hz, zeta: float, shifts_m, leave_out: bool = True) -> tuple:
        """:meth:`misfits` for an array of frequencies at several places of the bridge.

        A place differing from the current one by k grid steps (k·dx, m) delays every axle's
        load by k time steps (an axle advances dx a step), so the whole contact field moves by
        k samples: one response of the axles' weight per frequency serves every place (the
        dynamic loads' response is computed per place: the track stays where it is, see
        :meth:`dynamic_loads`).  The places are rounded to
        the nearest such step (places rounding to one step count once) and must keep the
        contact field inside the modelled stretch (it reaches ``max_shift_m`` and 5 m beyond
        the fitted one, unless the record starts sooner).  Returns the places used (m, ascending,
        shape (n_shift,)) and the misfits, shape (n_shift, frequency, weighting, 1 + run); without
        ``leave_out``, the fits to all runs only (last axis of size 1, a fraction of the cost).
        """
        freqs = np.atleast_1d(np.asarray(f_hz, dtype=float))
        steps = self._steps(shifts_m)
        used = self.shift_m + steps * self.dx
        if not freqs.size:
            return used, np.zeros((steps.size, 0, self.weights.shape[0], 1 + self.steps.size if leave_out else 1))
        # in batches of four candidates, spread over the cores
        parts = thread_map(lambda s: self._misfits(freqs[s:s + 4], zeta, steps, leave_out=leave_out),
                           range(0, freqs.size, 4))
        return used, np.concatenate(parts, axis=1)

    def profile_and_rivals(self, f_hz, zeta: float, shifts_m, rival_every: int = 1) -> tuple:
        """:meth:`misfits` for an array of frequencies at the current place, and the fits to all runs
        at the places ``shifts_m`` (rounded as in :meth:`misfits_at_shifts`) on every
        ``rival_every``-th of those frequencies, from one response of the axles' weight per
        frequency (and one of their dynamic loads per place).  Returns the misfits here (frequency,
        weighting, 1 + run), the places used (m) and the equal-weight misfits there, shape
        (n_shift, n_frequency // rival_every rounded up)."""
        freqs = np.atleast_1d(np.asarray(f_hz, dtype=float))
        steps = self._steps(shifts_m)
        if not freqs.size:
            return (np.zeros((0, self.weights.shape[0], 1 + self.steps.size)), self.shift_m + steps * self.dx,
                    np.zeros((steps.size, 0)))
        size = 4 * rival_every

        def batch(s):
            f = freqs[s:s + size]
            full = self._columns(f, zeta)
            here = self._explain(self._columns_at(full, f, zeta, (0,))[0], False)
            sub = np.arange(0, f.size, rival_every)
            there = np.array([self._explain(cols, False, False)[:, 0, 0]
                              for cols in self._columns_at(full[sub], f[sub], zeta, steps)])
            return here, there

        parts = thread_map(batch, range(0, freqs.size, size))
        return (np.concatenate([h for h, _ in parts]), self.shift_m + steps * self.dx,
                np.concatenate([t for _, t in parts], axis=1))

    def _steps(self, shifts_m) -> np.ndarray:
        """Grid steps from the current place to the places ``shifts_m`` (m), rounded; places that
        round to the same step are one (ascending)."""
        return np.unique(np.rint((np.asarray(shifts_m, dtype=float) - self.shift_m) / self.dx).astype(int))

    def _misfits(self, freqs: np.ndarray, zeta: float, steps=(0,), residual: bool = False,
                 leave_out: bool = True) -> np.ndarray:
        full = self._columns(freqs, zeta)
        return np.array([self._explain(cols, residual, leave_out)
                         for cols in self._columns_at(full, freqs, zeta, steps)])

    def _columns(self, freqs: np.ndarray, zeta: float, loads: np.ndarray | None = None,
                 cancelled: bool = True) -> np.ndarray:
        """The model's columns (frequency, column, run, nfft samples): each knot's share of the
        bridge response seen through the vehicle and the cancellation, over the circular x grid;
        with ``loads`` (the dynamic loads at several places, (place, run, t)), the two columns of
        their complex gain instead, shape (frequency, place, column, run, nfft samples)."""
        om = np.fft.rfft(self.contact(freqs, zeta, loads), self.nfft, axis=-1)  # (f[, place], run l, q)
        n_run = om.shape[-2]
        om = om.reshape(-1, n_run, om.shape[-1])
        n_f = om.shape[0]
        if cancelled:
            G, n_knots = (self.G_t, self.n_knots) if loads is None else (self.G_dyn, 1)
            E = np.matmul(G, om.transpose(2, 1, 0))                            # (q, k·j, f)
            E = E.reshape(-1, n_run, n_knots, n_f).transpose(3, 2, 1, 0)       # (f, j, k, q)
        elif loads is None:                                                    # each run's own, uncancelled
            E = np.einsum("kjq,fkq->fjkq", self._basis, om)
        else:
            E = (self._bogie_gain[None] * om)[:, None]
        cols = np.fft.irfft(np.concatenate([E, 1j * E], axis=1), self.nfft, axis=3)
        return cols if loads is None else cols.reshape((freqs.size, -1) + cols.shape[1:])

    def _columns_at(self, full: np.ndarray, freqs: np.ndarray, zeta: float, steps) -> list:
        """All columns on the fitted stretch with the bridge k grid steps further on, for each k of
        ``steps``: the static loads' from their one response (``full``, :meth:`_shifted`), the
        dynamic loads' from the response to the acceleration the bridge meets there
        (:meth:`dynamic_loads`, all places in one response)."""
        if not self.n_dynamic:
            return [self._shifted(full, k) for k in steps]
        dyn = self._columns(freqs, zeta, np.array([self.dynamic_loads(int(k)) for k in steps]))
        return [np.concatenate([self._shifted(full, k), self._shifted(dyn[:, j], k)], axis=1)
                for j, k in enumerate(steps)]

    def _shifted(self, full: np.ndarray, k: int) -> np.ndarray:
        """The columns on the fitted stretch with the bridge k grid steps further on: the stretch
        reads the field k samples earlier.  The filtering is circular over nfft samples, so a
        shifted contact field gives exactly the circularly shifted output (the contact itself
        stays inside the modelled stretch xs)."""
        return full[..., (np.arange(self.fit.start, self.fit.stop) - int(k)) % self.nfft]

    def _all_runs_fit(self, cols: np.ndarray, gram: np.ndarray | None = None, rhs: np.ndarray | None = None) -> tuple:
        """The fits to all runs of the columns ``cols`` (frequency, column, run, sample), one per
        weighting of :attr:`weights`: the coefficients (frequency, weighting, column) and the normal
        equations' right-hand sides (the same shape); ``gram`` and ``rhs`` per run if already made."""
        if gram is None:
            _, gram, rhs = self._normal_equations(cols)
        A = np.einsum("wk,fkcd->fwcd", self.weights, gram)
        b = np.einsum("wk,fkc->fwc", self.weights, rhs)
        A = A + (1e-10 * np.trace(A, axis1=2, axis2=3) / A.shape[2])[..., None, None] * np.eye(A.shape[2])
        return np.linalg.solve(A, b[..., None])[..., 0], b

    def _normal_equations(self, cols: np.ndarray) -> tuple:
        """Each run's normal equations for the columns ``cols`` (frequency, column, run, sample): the
        columns per run (f, run, col, sample), their Gram matrices (f, run, col, col) and right-hand
        sides (f, run, col).  A weighted fit is the weighted sum of the runs' shares."""
        per_run = np.ascontiguousarray(cols.transpose(0, 2, 1, 3))
        gram = np.matmul(per_run, per_run.transpose(0, 1, 3, 2))
        rhs = np.matmul(per_run, self.data2[None, :, :, None])[..., 0]
        return per_run, gram, rhs

    def _leave_one_out_fits(self, gram: np.ndarray, rhs: np.ndarray) -> tuple:
        """For every weighting of :attr:`weights`, the fit to all runs and with each run left out (the sum
        of the runs' shares minus the run's): the coefficients and the right-hand sides, shapes
        (f, weighting, 1 + run, col)."""
        w = self.weights
        share_A = np.einsum("wk,fkcd->fwkcd", w, gram)                          # (f, weighting, run, col, col)
        share_b = np.einsum("wk,fkc->fwkc", w, rhs)
        A = share_A.sum(2, keepdims=True) - np.concatenate([np.zeros_like(share_A[:, :, :1]), share_A], axis=2)
        b = share_b.sum(2, keepdims=True) - np.concatenate([np.zeros_like(share_b[:, :, :1]), share_b], axis=2)
        ridge = 1e-10 * np.trace(A, axis1=3, axis2=4) / A.shape[3]
        A = A + ridge[..., None, None] * np.eye(A.shape[3])
        return np.linalg.solve(A, b[..., None])[..., 0], b

    def _explain(self, cols: np.ndarray, residual: bool, leave_out: bool = True) -> np.ndarray:
        """Misfits (or, with ``residual``, the residuals of the equal-weight fit to all runs) of the
        model columns ``cols`` (frequency, column, run, sample) on the fitted stretch; without
        ``leave_out`` only the fits to all runs (shape (frequency, weighting, 1))."""
        per_run, gram, rhs = self._normal_equations(cols)
        w = self.weights                                                       # (weighting, run)
        if not leave_out and not residual:
            coef, b = self._all_runs_fit(cols, gram, rhs)
            explained = np.sum(coef * b, axis=2)
            return (np.maximum(self.power[None] - explained, 0.0) / self.power[None])[..., None]
        leave = np.concatenate([np.zeros((w.shape[0], 1)), w], axis=1)         # what each fit leaves out
        yy = self.power[:, None] - leave * np.concatenate([[0.0], self.run_power])[None, :]   # (weighting, 1 + run)
        coef, b = self._leave_one_out_fits(gram, rhs)                           # (f, weighting, 1 + run, col)
        if residual:
            return self.data2[None] - np.einsum("fc,fkci->fki", coef[:, 0, 0], per_run)
        explained = np.sum(coef * b, axis=3)
        return np.maximum(yy[None] - explained, 0.0) / yy[None]


def _modal_response(loads: np.ndarray, steps_s: np.ndarray, freqs_hz: np.ndarray, zeta: float) -> np.ndarray:
    """Response of q'' + 2ζωq' + ω²q = p(t) from rest, for every run and frequency.

    ``loads`` (run, t) is p sampled at each run's step ``steps_s`` (s); the
    result is (frequency, run, t).  The impulse-invariant discretisation:
    q[n] = Σ_{m<n} dt·h((n−m)·dt)·p[m] with h(t) = exp(−ζωt)·sin(ω_d t)/ω_d
    the exact impulse response (poles exp(s·dt), so the frequency and damping
    are exact; the bridge fit's grid gives at least nine steps per period at
    the band's top, and the discretisation's small input delay is a smooth
    phase that the fitted T(f) absorbs).  The convolution is the complex
    first-order recursion s[n] = z·s[n−1] + p[n], z = exp((−ζω + iω_d)·dt),
    q = dt·Im(s)/ω_d, evaluated blockwise: a cumulative sum of p·z^(−i)
    within each block (short enough that |z|^(−i) stays below e²) and the
    carries between blocks by the recursion itself.
    """
    w = 2 * np.pi * np.asarray(freqs_hz, dtype=float)[:, None]
    wd = w * np.sqrt(1.0 - zeta * zeta)
    dt = np.asarray(steps_s, dtype=float)[None, :]
    log_z = (-zeta * w + 1j * wd) * dt                                          # (f, run)
    n_t = loads.shape[1]
    block = int(np.clip(2.0 / max(float(np.max(zeta * w * dt)), 1e-12), 1, 256))
    n_blocks = -(-n_t // block)
    p = np.zeros((loads.shape[0], n_blocks * block))
    p[:, :n_t] = loads
    p = p.reshape(loads.shape[0], n_blocks, block)
    i = np.arange(block)
    zi = np.exp(log_z[..., None] * i)                                           # z^i, (f, run, i)
    local = p[None] * (1.0 / zi)[:, :, None, :]
    np.cumsum(local, axis=3, out=local)
    local *= zi[:, :, None, :]                                                  # (f, run, block, i)
    zi1 = zi * np.exp(log_z)[..., None]
    carry = np.zeros(log_z.shape, dtype=complex)
    for j in range(n_blocks):                   # s in block j = local + z^(i+1)·(s at the end of block j−1)
        local[:, :, j] += zi1 * carry[..., None]
        carry = local[:, :, j, -1]
    s = local.reshape(log_z.shape + (n_blocks * block,))[..., :n_t]
    return s.imag * (dt / wd)[..., None]


def _moving_mass_response(loads: np.ndarray, added: np.ndarray, steps_s: np.ndarray, freqs_hz: np.ndarray,
                          zeta: float) -> np.ndarray:
    """Response of (1 + a(t))·q'' + 2ζωq' + ω²q = p(t) from rest: the first mode carrying moving masses.

    ``added`` (run, t) is a(t) = Σ_a m_a·φ²(x_a(t)) over the modal mass, the wheelsets' added
    modal mass at each step, or (frequency, run, t) one a(t) per frequency; ``loads``, ``steps_s`` and the result as in :func:`_modal_response`,
    which this equals for a = 0.  With the coefficients frozen over a step (the mass changes
    over an axle's passage, many steps), the pole of step n is z_n = exp((−σ_n + iω_n)·dt) with
    ω_n² + σ_n² = ω²/(1 + a_n), σ_n = ζω/(1 + a_n), and the load p_n/(1 + a_n); the recursion
    s[n] = z_n·s[n−1] + p_n/(1 + a_n), q = dt·Im(s)/ω_n, is evaluated blockwise with the
    cumulative sums of log z_n (within a block the damping's growth stays below e²).  Carrying
    s unchanged while ω_n changes is exact only for a constant mass: against an accurate ODE
    solution, one axle crossing in 1 s, the waveform is off by 0.4 % of its peak at a = 0.05 and
    1.5 % at a = 0.2, the frequency the fit finds by < 0.1 %.  The convective terms of a moving
    mass (a′·q′, m·v²·φ·φ″·q) are left out.
    """
    w = 2 * np.pi * np.asarray(freqs_hz, dtype=float)[:, None, None]
    added = np.asarray(added, dtype=float)
    one_a = 1.0 + (added if added.ndim == 3 else added[None])                   # (1 or f, run, t)
    sigma = zeta * w / one_a
    wd = np.sqrt(np.maximum(w * w / one_a - sigma * sigma, 0.0))                # (f, run, t)
    dt = np.asarray(steps_s, dtype=float)[None, :, None]
    n_t = loads.shape[1]
    block = int(np.clip(2.0 / max(float(np.max(zeta * w[:, :, 0] * dt[:, :, 0])), 1e-12), 1, 256))
    n_blocks = -(-n_t // block)
    pad = n_blocks * block - n_t
    log_z = np.pad((-sigma + 1j * wd) * dt, ((0, 0), (0, 0), (0, pad)))
    p = np.pad(loads[None] / one_a, ((0, 0), (0, 0), (0, pad)))
    shape = log_z.shape[:2] + (n_blocks, block)
    R = np.cumsum(log_z.reshape(shape), axis=3)                                 # Z_n − Z_(block start − 1)
    growth = np.exp(R)
    local = p.reshape(p.shape[:2] + (n_blocks, block)) / growth
    np.cumsum(local, axis=3, out=local)
    carry = np.zeros(shape[:2], dtype=complex)
    for j in range(n_blocks):                   # s = exp(R)·(s at the end of block j−1 + Σ exp(−R_m)·p_m)
        local[:, :, j] = growth[:, :, j] * (local[:, :, j] + carry[..., None])
        carry = local[:, :, j, -1]
    s = local.reshape(shape[:2] + (n_blocks * block,))[..., :n_t]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(wd > 0, s.imag * dt / wd, 0.0)


def fit_bridge(cc, crossings, span_m: float, band_hz: tuple, *, n_knots: int = 6, step: float = 0.015,
               damping=DAMPING_GRID, rel_tol: float = 2e-4, max_shift_m: float = 4.0,
               shift_step_m: float = 1.0, axle_mass_ratio: float = 0.0, axle_mass_matrices=None,
               scan_all_shifts: bool = False, dynamic_loads: bool = True,
               bridge_response_m_s2: np.ndarray | None = None, place_doubt: bool = True) -> BridgeFit:
    """Fit the first bending mode's frequency to the cross-run residuals of :func:`cancel_track`.

    Parameters
    ----------
    cc : CancelledCampaign
    crossings : sequence of Crossing
        The crossings ``cc`` was made from (for axle geometry and entry times).
    span_m : float
        Span, m.
    band_hz : (float, float)
        Frequencies searched, Hz.
    n_knots : int
        Knots of the vehicle transmissibility T(f) (log-spaced from half the
        band's lower limit to 1.5× its upper limit).
    step : float
        Relative step of the coarse frequency grid (0.015 = 1.5 %).
    damping : sequence of float
        Damping ratios tried at the coarse optimum.
    rel_tol : float
        Relative tolerance of the refined frequency.
    max_shift_m, shift_step_m : float
        The bridge's place in the campaign frame is searched within
        ±``max_shift_m`` in steps of ``shift_step_m`` (then refined): the
        frame's origin is the mean of the reported entry positions, whose
        common error the cross-run alignment cannot see (3 m of GPS error per
        run leaves about 1.2 m over 6 runs; 2 m moves a 17 m bridge's
        estimate by 7 %).
    axle_mass_ratio : float
        Each axle's unsprung mass over the first mode's modal mass μL/2.  If
        positive, the axles are moving masses as well as forces
        (:func:`_moving_mass_response`): the frequency fitted is then the
        unloaded one.  0 (moving forces): an effective loaded frequency.
    axle_mass_matrices : sequence of callable or None
        Instead of ``axle_mass_ratio``: for each crossing, a function of
        frequency (Hz) giving the real mass matrix over its axles (in the
        order of its train geometry) divided by the modal mass, e.g. the
        train's apparent mass (:func:`ishm.loading.axle_apparent_mass`).  The
        added modal mass at each step is then φᵀ·A·φ, A taken where the
        loaded bridge vibrates, f/sqrt(1 + a(t)) for a candidate f (the mass
        the suspended bodies add depends on the frequency).
    scan_all_shifts : bool
        Search the bridge's place and the frequency jointly over the whole
        shift grid (global), instead of the place at the frequency that fits
        best at the reported place (local, the default).  On the benchmark
        the global search helps the moving-mass model; the moving-force
        model's deepest valley on short spans can be the frequency with a
        bogie on the span, where the local search keeps to the reported place.
        Either search goes on from any lower misfit found within 10 % of the
        estimate at another place (:data:`PLACE_RESTARTS`): it ends at the
        least misfit near where it began.
    dynamic_loads : bool
        Drive the bridge by the axles' dynamic loads too (the run's train-mean bogie acceleration
        as the other runs predict it, at each axle, with a complex gain fitted; item 5 of the
        module's description).  Where that prediction is zero (smooth rails: no cancellation)
        the term is left out and :attr:`BridgeFit.n_parameters` counts T's knots alone.  False:
        the axles' weight alone, as constant moving forces (a comparison).
    bridge_response_m_s2 : ndarray or None
        With the dynamic loads: the bogies' bridge-induced acceleration to take out of their
        stand-in (another fit's :attr:`BridgeFit.bridge_response_m_s2` of the same campaign, e.g.
        the moving-force fit's for the moving-mass one).  None: the fit of the weight alone is
        made first for it (and returned as :attr:`BridgeFit.weight_only`).
    place_doubt : bool
        Scan the place's uncertainty (:attr:`BridgeFit.place_rel_std`; about 0.6 s of CPU per
        identification on nine of the benchmark's campaigns).  False when only the fit's misfit is
        needed: ``place_rel_std`` is then NaN and ``place_range_hz`` (NaN, NaN) (not computed), and
        the search goes on from lower misfits the rivals' scan and the place tuned again find, not
        from the scan's (a fit to compare with one made with it should be made with it too).
    """
    if cc.filters is None or np.count_nonzero(cc.used) < 2:
        raise ParameterError("the bridge fit needs a cross-run cancellation of at least 2 runs")
    if not (max_shift_m == 0 or (np.isfinite(max_shift_m) and np.isfinite(shift_step_m)
                                 and 0 < shift_step_m <= max_shift_m)):
        raise ParameterError(f"max_shift_m={max_shift_m!r} and shift_step_m={shift_step_m!r} (m): give max_shift_m = 0 "
                             "(no place search) or a step 0 < shift_step_m <= max_shift_m")
    if not (np.isfinite(axle_mass_ratio) and axle_mass_ratio >= 0):
        raise ParameterError(f"axle_mass_ratio={axle_mass_ratio!r} must be a finite ratio >= 0 (0: moving forces)")
    if axle_mass_matrices is not None and axle_mass_ratio > 0:
        raise ParameterError("give the axles' mass as axle_mass_ratio or as axle_mass_matrices, not both")
    if axle_mass_matrices is not None and len(axle_mass_matrices) != len(crossings):
        raise ParameterError(f"axle_mass_matrices has {len(axle_mass_matrices)} entries for {len(crossings)} crossings")
    model = _Model(cc, crossings, span_m, band_hz, n_knots, max_shift_m, axle_mass_ratio, axle_mass_matrices,
                   with_dynamic_loads=dynamic_loads)
    if model.run_power.sum() <= 0:
        raise ParameterError("the cross-run residual is zero on the bridge: nothing to fit")
    fit = functools.partial(_fit, model, band_hz, n_knots=n_knots, step=step, damping=damping, rel_tol=rel_tol,
                            max_shift_m=max_shift_m, shift_step_m=shift_step_m, scan_all_shifts=scan_all_shifts,
                            place_doubt=place_doubt)
    if bridge_response_m_s2 is not None:
        bridge_response_m_s2 = np.asarray(bridge_response_m_s2, dtype=float)
        if bridge_response_m_s2.shape != (model.steps.size, cc.x_m.size) or not np.all(np.isfinite(bridge_response_m_s2)):
            raise ParameterError(f"bridge_response_m_s2 must be finite, one row per run fitted on the campaign's "
                                 f"position grid: shape {(model.steps.size, cc.x_m.size)}, not "
                                 f"{bridge_response_m_s2.shape}")
    if not model.n_dynamic:
        return fit()                                     # (a given bridge response has nothing to clean)
    # the dynamic loads' stand-in (the other runs' prediction) holds their bridge responses too, as
    # filtered for the run: with a free gain that part acts as a mass on the deck and trades off with
    # the frequency (with 3 runs, 9 % low).  The fit of the weight alone models them (unless another
    # fit's response is given); the fitted bridge-induced response leaves the stand-in, and the fit
    # with the dynamic loads follows.
    weight_only = None
    if bridge_response_m_s2 is None:
        model.use_dynamic = False
        weight_only = fit()
        model.use_dynamic = True
        model.set_shift(0.0)
        bridge_response_m_s2 = weight_only.bridge_response_m_s2
    model.clean_dynamic_loads(model.on_xs(bridge_response_m_s2))
    return dataclasses.replace(fit(), weight_only=weight_only)


def _fit(model, band_hz, *, n_knots, step, damping, rel_tol, max_shift_m, shift_step_m, scan_all_shifts,
         place_doubt) -> BridgeFit:
    """The fit of :func:`fit_bridge` with the model as it stands (its place at 0)."""
    grid = np.exp(np.arange(np.log(band_hz[0]), np.log(band_hz[1]) + 1e-12, np.log1p(step)))
    zeta = float(np.median(damping))

    def profile(z, leave_out=True):
        return model.misfits(grid, z, leave_out=leave_out)   # (n_grid, weighting, 1 + n_run; 1 without leave_out)

    # The bridge's place in the campaign frame (the error all runs share) and the frequency are
    # coupled: a place 2 m off can favour a frequency 15 % off, in a valley of its own.  With
    # ``scan_all_shifts`` the profile at a middle damping ratio is computed at every place of the
    # shift grid (on every other frequency: the valleys are wider than two steps) and the joint least
    # misfit chosen; otherwise it is computed at the reported place (the centre of the GPS error)
    # and the place scanned at its optimum frequency only, a local search.  The place is refined
    # there, the profile redone, then the damping at the optimum, and the profile (which the
    # jackknife and the distinctness test use) at that damping with the rivals at every place (the
    # costly part; again only where the search starts again, below).  All with every run counting
    # equally (weighting 0).  The plain least squares (weighting 1) is a check on how much the
    # answer depends on the runs' strength: from the same start it gets its own place, damping,
    # frequency and profile.
    shifts = np.arange(-max_shift_m, max_shift_m + 1e-9, shift_step_m) if max_shift_m > 0 else np.zeros(1)
    # the places the model can take (whole steps of its grid; places rounding alike count once): a place
    # search narrower than half a step is none
    shifts = model.shift_m + model._steps(shifts) * model.dx
    if scan_all_shifts and shifts.size > 1:
        coarse = np.arange(0, grid.size, 2)
        shifts, by_shift = model.misfits_at_shifts(grid[coarse], zeta, shifts, leave_out=False)
        by_shift = by_shift[..., 0]                                          # (shift, n_coarse, weighting)
        (j_e, i), (j_p, ip) = (np.unravel_index(int(np.argmin(by_shift[:, :, w])), by_shift.shape[:2])
                               for w in (0, 1))
        i, ip = int(coarse[i]), int(coarse[ip])
    else:
        prof = profile(zeta, leave_out=False)                             # (only where to start)
        i, ip = int(np.argmin(prof[:, 0, 0])), int(np.argmin(prof[:, 1, 0]))
        # both weightings at their own optimum frequency
        shifts, scanned = model.misfits_at_shifts(np.array([grid[i], grid[ip]]), zeta, shifts, leave_out=False)
        j_e, j_p = int(np.argmin(scanned[:, 0, 0, 0])), int(np.argmin(scanned[:, 1, 1, 0]))

    def shift_search(fun, j, value=False):
        found = _bounded_min(fun, shifts[max(j - 1, 0)], shifts[min(j + 1, shifts.size - 1)], 0.05)
        return found if value else found[0]

    def at_shift(weighting, f, z):                        # the misfit at frequency f (Hz) as a function of the place
        def fun(sh):
            model.set_shift(sh)
            return model.misfits(f, z, leave_out=False)[weighting, 0]
        return fun

    def refine(weighting, k, z, half_width=1):
        return _bounded_min(lambda f: model.misfits(f, z, leave_out=False)[weighting, 0],
                            grid[max(k - half_width, 0)], grid[min(k + half_width, grid.size - 1)], rel_tol * grid[k])

    # the plain fit's place, damping and frequency (from its own start)
    shift_p = 0.0
    if shifts.size > 1:
        shift_p = shift_search(at_shift(1, grid[ip], zeta), int(j_p))
        model.set_shift(shift_p)
    trial_p = {z: model.misfits(grid[ip], z, leave_out=False)[1, 0] for z in damping}
    zeta_p = min(trial_p, key=trial_p.get)
    f_power, best_power = refine(1, ip, zeta_p, half_width=3)
    prof_p = profile(zeta_p)[:, 1]                        # the plain fit's own profile, for its jackknife

    # the profile at the estimate's place, with the fits to all runs at every place of the shift grid for
    # the distinctness test's rival (one response of the weight per frequency serves every place)
    def profile_and_rivals(z):
        prof, places, there = model.profile_and_rivals(grid, z, np.append(shifts, model.shift_m), RIVAL_EVERY)
        return prof, (places, there, grid[::RIVAL_EVERY])

    # The place is refined at the start's frequency and damping, then the frequency and the damping at
    # that place: one round of a coordinate search, which can stop short of the joint minimum (a place
    # tuned to the wrong frequency).  Where the scans that follow (the rivals' at every place, the
    # place's doubt within 10 % of the estimate) find a lower misfit within 10 % of the estimate, the
    # search starts again from there, the bridge put at that place (at most PLACE_RESTARTS times).  Of
    # the rounds, the one with the least misfit is the fit (a round can still end a little higher than
    # the point it started from: its damping and frequency are chosen on the grid), done again from
    # its start if a later round ended higher.
    zeta_start, place = zeta, None
    rounds = []                                           # (least misfit, the round's start)
    restart, again = 0, False
    while True:
        start = (i, j_e, zeta_start, place)
        if shifts.size > 1:                               # at the refined place (or the lower point's)
            model.set_shift(shift_search(at_shift(0, grid[i], zeta_start), int(j_e)) if place is None else place)
            prof = profile(zeta_start, leave_out=False)
            i = int(np.argmin(prof[:, 0, 0]))
        trial = {z: model.misfits(grid[i], z, leave_out=False)[0, 0] for z in damping}
        best_zeta = min(trial, key=trial.get)
        rivals = None
        zeta = best_zeta
        if shifts.size > 1:                               # at the damping chosen, with the rivals (the costly part)
            prof, rivals = profile_and_rivals(zeta)
        else:                                             # no place search: the profile at that damping
            prof = profile(zeta)
        i = int(np.argmin(prof[:, 0, 0]))
        f_hat, best = refine(0, i, zeta)
        # the best rival more than 10 % away, here or at any place the shift grid allows: a bridge elsewhere
        # within the GPS error at another frequency is as much a rival as one here
        second, second_f, second_shift = float("nan"), float("nan"), float("nan")
        if rivals is None:                                    # no place search: the rivals are here
            rivals = ([model.shift_m], prof[None, :, 0, 0], grid)
        places, there, rival_grid = rivals
        far_fine = np.abs(np.log(grid / f_hat)) > np.log(1.1)
        far = np.abs(np.log(rival_grid / f_hat)) > np.log(1.1)
        if far.any():
            j, k = np.unravel_index(int(np.argmin(there[:, far])), there[:, far].shape)
            second, second_f, second_shift = float(there[j, far][k]), float(rival_grid[far][k]), float(places[j])
            if rival_grid.size < grid.size:
                # the rivals were scanned on a coarser grid: the best one's valley is refined at its place, one
                # coarse step either side, within the grid's frequencies more than 10 % from the estimate (on the
                # rival's side of it: not up the estimate's own flank) and inside the band
                side = grid[far_fine & ((grid > f_hat) if second_f > f_hat else (grid < f_hat))]
                lo = max(second_f / (1.0 + step) ** RIVAL_EVERY, float(side.min()))
                hi = min(second_f * (1.0 + step) ** RIVAL_EVERY, float(side.max()))
                here = model.shift_m
                model.set_shift(second_shift)
                f_r, m_r = _bounded_min(lambda f: model.misfits(f, zeta, leave_out=False)[0, 0], lo, hi, 1e-3 * second_f)
                model.set_shift(here)
                if m_r < second:
                    second, second_f = float(m_r), float(f_r)
        if far_fine.any():
            # at the estimate's place the profile is on the whole grid
            k = int(np.argmin(prof[far_fine, 0, 0]))
            if not float(prof[far_fine, 0, 0][k]) >= second:
                second, second_f, second_shift = float(prof[far_fine, 0, 0][k]), float(grid[far_fine][k]), model.shift_m
        # the noise's degrees of freedom: the effective sample count of what the best fit leaves
        n_run = model.steps.size
        left = model.misfits(f_hat, zeta, residual=True)
        run_dof = np.array([_effective_samples(r) for r in left])
        dof = float(run_dof.sum())
        # the plain least squares' sum of squares is dominated by the strongest runs: its degrees of
        # freedom by Satterthwaite's approximation, (Σ Q_k)² / Σ (Q_k² / d_k), Q_k each run's sum of
        # squares (of this fit's residual at the estimate: the plain fit's own is close to it)
        q = np.sum(left ** 2, axis=1)

        def satterthwaite(keep):
            return float(q[keep].sum() ** 2 / np.sum(q[keep] ** 2 / np.maximum(run_dof[keep], 1.0))) if q[keep].sum() > 0 else 0.0

        dof_power = satterthwaite(np.ones(q.size, bool))
        # the noise's precision of the estimate from the misfit's curvature, as in non-linear least
        # squares: var(log f) = 2·s² / m'' with s² = m / (dof − p) (m the unexplained share)
        h = float(np.log1p(step))
        around = model.misfits(f_hat * np.exp(np.array([-h, 0.0, h])), zeta, leave_out=False)
        power_at_estimate = float(around[1, 1, 0])
        curvature = (around[0, 0, 0] - 2.0 * best + around[2, 0, 0]) / h ** 2
        n_parameters = 2 * (n_knots + model.n_dynamic)          # the complex knots of T and the dynamic loads' gain
        n_par = n_parameters + 2
        curvature_std = (float(np.sqrt(2.0 * best / (dof - n_par) / curvature)) if curvature > 0 and dof > n_par
                         else float("inf"))
        lowest = (float("inf"), float("nan"), float("nan"))   # (misfit, place m, frequency Hz) found near
        place_std, place_range = float("nan"), (float("nan"), float("nan"))
        if place_doubt:
            place_std, place_range, lowest = _place_doubt(model, band_hz, f_hat, zeta, best, shifts, h, n_par, dof)
        near = np.abs(np.log(rival_grid / f_hat)) <= np.log(1.1)
        if shifts.size > 1 and near.any():
            j, k = np.unravel_index(int(np.argmin(there[:, near])), there[:, near].shape)
            if there[:, near][j, k] < lowest[0]:
                lowest = (float(there[:, near][j, k]), float(places[j]), float(rival_grid[near][k]))
        if shifts.size > 1:
            # and the place itself, at the estimate's frequency and damping (the first round tuned it
            # at the start's), one step of the search either side
            here = model.shift_m
            s_near, m_near = shift_search(at_shift(0, f_hat, zeta), int(np.argmin(np.abs(shifts - here))), True)
            model.set_shift(here)
            if m_near < lowest[0]:
                lowest = (m_near, s_near, float(f_hat))
        rounds.append((best, start))
        if again:                                         # the best round, done again
            break
        if restart < PLACE_RESTARTS and lowest[0] < best * (1.0 - RESTART_GAIN):
            restart += 1
            j_e = int(np.argmin(np.abs(shifts - lowest[1])))
            i = int(np.argmin(np.abs(np.log(grid / lowest[2]))))
            zeta_start, place = zeta, lowest[1]
            continue
        least, first = min(rounds, key=lambda r: r[0])
        if not least < best:                              # this round is the best (or as good)
            break
        (i, j_e, zeta_start, place), again = first, True
    # jackknife: the best of the misfit with each run left out, refined by a parabola in log f
    # each weighting from its own minimum, on its own profile
    profiles = (prof[:, 0], prof_p)
    starts = (i, int(np.argmin(np.abs(np.log(grid / f_power)))))
    # what a run left out leaves: its effective samples fewer (the plain fit's by Satterthwaite)
    left_dof = [[dof - run_dof[k] for k in range(n_run)],
                [satterthwaite(np.arange(n_run) != k) for k in range(n_run)]]
    picks = [[_jackknife_pick(profiles[w][:, 1 + k], starts[w], n_par, left_dof[w][k]) for k in range(n_run)]
             for w in (0, 1)]
    jack, jack_power = (np.array([_parabolic_min(grid, profiles[w][:, 1 + k], j) for k, j in enumerate(picks[w])])
                        for w in (0, 1))
    ends = {0, grid.size - 1}
    at_edge = i in ends or starts[1] in ends or any(j in ends for j in picks[0])
    return BridgeFit(frequency_hz=float(f_hat), damping_ratio=float(zeta), unexplained=float(best),
                     second_unexplained=second, second_frequency_hz=second_f, second_shift_m=second_shift,
                     frequencies_hz=grid, profile=prof[:, 0, 0], jackknife_hz=jack,
                     fit_length_m=model.n_fit * model.dx, n_parameters=n_parameters, dof=dof,
                     speeds_m_s=model.speeds.copy(), shift_m=model.shift_m, at_edge=bool(at_edge),
                     grid_step=h, power_weighted_hz=float(f_power),
                     power_weighted_jackknife_hz=jack_power, power_weighted_unexplained=float(best_power),
                     power_weighted_unexplained_at_estimate=power_at_estimate, power_weighted_dof=dof_power,
                     curvature_rel_std=curvature_std, place_rel_std=place_std, place_range_hz=place_range,
                     dynamic_loads=model.n_dynamic > 0,
                     bridge_response_m_s2=model.on_campaign(model.fitted_response(f_hat, zeta)),
                     transmissibility=model.transmissibility(f_hat, zeta))


def _place_doubt(model, band_hz, f_hat: float, zeta: float, best: float, shifts, h: float, n_par: int,
                 dof: float) -> tuple:
    """The uncertainty the bridge's place adds to the estimate ``f_hat`` (:attr:`BridgeFit.place_rel_std`).

    The fit's misfit is scanned within 10 % of ``f_hat``, at the fitted place and at every place of
    the place search (its range ``shifts`` at half its step): at the search's step (log step ``h``)
    and the grid's two ends first, then three times finer beside where the ranges end and around
    every valley, at any place, that may reach into them (a grid of four fine steps or fewer is
    scanned whole).  That finds the ranges a scan of every fine step finds, but for valleys of
    half-width below about 1.25 search steps (1.0 for Gaussian dips), which it can miss.  The
    frequencies whose best fit is not significantly worse than the least misfit found (F test at
    :data:`PLACE_LEVEL`, all the ``n_par`` parameters in the numerator, as the distinctness test)
    span a range, its ends interpolated; with the place free the range can
    be wider (on a 35 m benchmark campaign a bridge 1.5 m back fits about as well 4 % lower: the
    place and the frequency trade off).  The farthest end of each range from ``f_hat`` taken as 2σ
    (the estimate need not lie in its middle), the excess sqrt(d_free² − d_here²)/2 is the place's
    part.  Returns it relative to ``f_hat``, the range with the place free (Hz), and the least misfit
    scanned with its place (m) and frequency (Hz); 0, (``f_hat``, ``f_hat``) and (inf, NaN, NaN)
    without a place search or with too few degrees of freedom for the test.

    How conservative: were the misfit's differences the noise alone, the ends of such a range at
    the fitted place would lie at sqrt(n_par·F) ≈ 5 of the curvature's standard errors, not 2
    (the F test counts all the fit's parameters, as the distinctness test does), and the place's
    part would be about 2.5 times a profile interval's.  The differences are mostly the model's
    error, not noise: without this part the answers covered their loaded reference at 2σ on only
    68-77 % of the benchmark's campaigns (seeds 1-3; 71-82 % against the train model's reference),
    with it 78-84 % (83-89 %), so it is kept as the distinctness test has it, measured rather than
    derived.
    """
    if shifts.size < 2 or dof <= n_par + 1:
        return 0.0, (float(f_hat), float(f_hat)), (float("inf"), float("nan"), float("nan"))
    # the fine grid's steps from f_hat, within 10 % and the band
    k = int(np.ceil(3 * np.log(1.1) / h))
    steps = np.arange(-k, k + 1)
    f = f_hat * np.exp(steps * h / 3)
    steps = steps[(np.abs(steps * h / 3) <= np.log(1.1)) & (f >= band_hz[0]) & (f <= band_hz[1])]
    here = model.shift_m
    step = 0.5 * float(shifts[1] - shifts[0])
    places = np.append(np.arange(shifts[0], shifts[-1] + 1e-9, step), here)
    level_factor = 1.0 + n_par * fdtri(n_par, dof - n_par, 1.0 - PLACE_LEVEL) / (dof - n_par)

    def scan(s):                                        # (place, frequency) at the fine steps s
        used, m = model.misfits_at_shifts(f_hat * np.exp(s * h / 3), zeta, places, leave_out=False)
        return used, m[:, :, 0, 0]

    def profiles(m):                                    # at the fitted place, the place free, the level
        free = m.min(axis=0)
        return m[i_here], free, min(float(free.min()), float(best)) * level_factor

    def floors(x, m):
        """Each point's valley floor at each place (rows of m): at a point lowest of its three, the
        least of the parabola through them; at an end lower than its neighbour, the lesser of its
        own value and the least of the parabola through it and the next two; elsewhere inf."""
        with np.errstate(invalid="ignore", divide="ignore"):
            d1 = np.diff(m[:, :-1], axis=1) / np.diff(x[:-1])
            d2 = np.diff(m[:, 1:], axis=1) / np.diff(x[1:])
            a = (d2 - d1) / (x[2:] - x[:-2])
            b = (d1 * (x[2:] - x[1:-1]) + d2 * (x[1:-1] - x[:-2])) / (x[2:] - x[:-2])
            vertex = np.where(a > 0, m[:, 1:-1] - b ** 2 / (4 * np.where(a > 0, a, 1.0)), np.inf)
        inner = np.where((d1 <= 0) & (d2 >= 0), vertex, np.inf)
        first = np.where(m[:, :1] < m[:, 1:2], np.minimum(m[:, :1], vertex[:, :1]), np.inf)
        last = np.where(m[:, -1:] < m[:, -2:-1], np.minimum(m[:, -1:], vertex[:, -1:]), np.inf)
        return np.concatenate([first, inner, last], axis=1)

    # the search's step first (every third fine step, and the grid's two ends; a grid of four steps
    # or fewer whole), then, until none is left, the fine steps beside where either range ends
    # (outside it: the ends are interpolated between the steps either side) and either side of
    # every valley low enough to reach the level between its points, at any place (a point there
    # can sit a·(h/2)² above the floor of a valley of curvature a in log f, nine times what the fine
    # grid's can: the floor is the parabola's through the valley's three points, low enough within
    # three F margins of the level, which also takes in valleys sharper than a parabola down to a
    # half-width of about a search step and a quarter)
    done = steps if steps.size <= 4 else steps[(steps % 3 == 0) | (steps == steps[0]) | (steps == steps[-1])]
    used, scanned = scan(done)
    i_here = int(np.argmin(np.abs(used - here)))
    low_enough = 1.0 + 3.0 * (level_factor - 1.0)
    while True:
        at_here, free, level = profiles(scanned)
        between = []                                    # (lo, hi) of the steps to add, exclusive
        for m in (at_here, free):
            inside = np.flatnonzero(m < level)
            if inside.size:
                a, b = inside[0], inside[-1]
                between += [(done[max(a - 1, 0)], done[a]), (done[b], done[min(b + 1, done.size - 1)])]
        if done.size > 2:                               # each place's valleys, not only the envelope's
            for i in np.flatnonzero((floors(done.astype(float), scanned) < level * low_enough).any(axis=0)):
                between.append((done[max(i - 1, 0)], done[min(i + 1, done.size - 1)]))
        more = np.setdiff1d(np.concatenate([steps[(steps > lo) & (steps < hi)] for lo, hi in between] or [[]]), done)
        if not more.size:
            break
        _, scanned_more = scan(more)
        done = np.concatenate([done, more])
        order = np.argsort(done)
        done, scanned = done[order], np.concatenate([scanned, scanned_more], axis=1)[:, order]
    fine = f_hat * np.exp(done * h / 3)

    def width(m):
        inside = np.flatnonzero(m < level)
        if not inside.size:
            return f_hat, f_hat
        a, b = inside[0], inside[-1]

        def end(i, j):                                  # between j (inside) and i (outside, if any)
            if i < 0 or i >= m.size:
                return float(fine[j])
            return float(fine[j] + (level - m[j]) / (m[i] - m[j]) * (fine[i] - fine[j]))
        return min(end(a - 1, a), f_hat), max(end(b + 1, b), f_hat)

    lo_h, hi_h = width(at_here)
    lo_f, hi_f = width(free)
    reach_here, reach_free = max(hi_h - f_hat, f_hat - lo_h), max(hi_f - f_hat, f_hat - lo_f)
    j, k = np.unravel_index(int(np.argmin(scanned)), scanned.shape)
    lowest = (float(scanned[j, k]), float(used[j]), float(fine[k]))
    return float(np.sqrt(max(0.0, reach_free ** 2 - reach_here ** 2)) / 2.0 / f_hat), (lo_f, hi_f), lowest


def _bounded_min(fun, a: float, b: float, tol: float) -> tuple:
    """The least value of ``fun`` in its valley on [a, b] (a local minimum: the callers bracket one
    valley), located to ``tol`` (in the unit of x: m for a place, Hz for a frequency) by Brent's
    bounded method (parabolic steps where the function is smooth, golden sections where not):
    (x, fun(x))."""
    from scipy.optimize import minimize_scalar

    res = minimize_scalar(fun, bounds=(a, b), method="bounded", options={"xatol": tol})
    return float(res.x), float(res.fun)


def better_fit_p_value(m_other: float, m_best: float, n_differ: int, n_parameters: int, dof: float) -> float:
    """p-value of the F test that a fit leaving the share ``m_best`` unexplained is better than one
    leaving ``m_other``: F = ((m_other − m_best)/n_differ) / (m_best/(dof − n_parameters)).

    ``n_differ`` is the number of parameters in which the two fits differ (the frequency alone:
    1), ``n_parameters`` the number each fits, ``dof`` the residual's effective samples.  1.0 when
    the other is not worse or the degrees of freedom do not allow a test.
    """
    if not (dof - n_parameters >= 1 and m_best > 0) or m_other <= m_best:
        return 1.0
    F = ((m_other - m_best) / n_differ) / (m_best / (dof - n_parameters))
    return float(fdtrc(n_differ, dof - n_parameters, F))


def _jackknife_pick(y: np.ndarray, i: int, n_parameters: int, dof: float) -> int:
    """Index of the minimum of a leave-one-out misfit ``y`` that the jackknife takes.

    The local minimum reached downhill from ``i`` (the estimate with every run), unless the
    global minimum elsewhere explains significantly more (F test at :data:`JACKKNIFE_LEVEL`,
    the two differing in the frequency alone, each with ``n_parameters``, ``dof`` effective
    samples): the runs left, if they cannot tell two minima apart, are no evidence against the
    one all runs chose.  The argmin of a misfit with near-equal minima is not a smooth
    statistic, and the jackknife assumes one.
    """
    j = int(i)
    while True:
        k = j - 1 if j > 0 and y[j - 1] < y[j] else j
        k = j + 1 if j + 1 < y.size and y[j + 1] < y[k] else k
        if k == j:
            break
        j = k
    g = int(np.argmin(y))
    if g == j or dof - n_parameters < 1 or y[g] <= 0:
        return g
    return g if better_fit_p_value(y[j], y[g], 1, n_parameters, dof) <= JACKKNIFE_LEVEL else j


def _parabolic_min(grid: np.ndarray, y: np.ndarray, i: int | None = None) -> float:
    """Location of the least value of ``y`` (or of its minimum at index ``i``) on the log-spaced
    ``grid``, refined by a parabola."""
    i = int(np.argmin(y)) if i is None else int(i)
    if 0 < i < grid.size - 1:
        y0, y1, y2 = y[i - 1], y[i], y[i + 1]
        den = y0 - 2 * y1 + y2
        if den > 0:
            shift = 0.5 * (y0 - y2) / den
            return float(np.exp(np.log(grid[i]) + shift * (np.log(grid[i + 1]) - np.log(grid[i]))))
    return float(grid[i])
