"""The bridge model of the cross-run residuals: a candidate bridge's misfit (items 1-5 of
:mod:`ishm.bridgefit`).

:class:`BridgeModel` holds what a campaign fixes (the runs' axles, the cancellation's filters,
the data, the dynamic loads' stand-in); where the bridge is and which loads drive it is a
:class:`~ishm.bridgefit.state.ModelState` every method takes.  Positions in m on the campaign's
grid, frequencies in Hz, accelerations in m/s².
"""

from __future__ import annotations

import copy
import json
from collections import OrderedDict

import numpy as np

from ishm._threads import thread_map, workers
from ishm.bridgefit import lsq
from ishm.bridgefit.placement import Placement, added_mass_nodes, axle_timing, placement
from ishm.bridgefit.response import modal_response, moving_mass_response
from ishm.bridgefit.standin import StandIn, stand_in
from ishm.bridgefit.state import ModelState
from ishm.bridgefit.whiten import floor_gains, noise_weights
from ishm.numerics import fast_length, hat_functions

__all__ = ["BridgeModel"]

#: Placements kept (the search comes back to a place it left a few evaluations, or a round, before).
_PLACEMENTS_KEPT = 16
#: Candidate frequencies computed together hold about this many samples of the runs' responses (time
#: step · run · frequency): fewer, larger batches where the runs are few and short.
_BATCH_SAMPLES = 2 ** 16


def _train_groups(crossings, runs) -> np.ndarray:
    """Per used run, the index of its train: each train's bogies have a transmissibility of their own.

    A train is its crossing's description (``TrainGeometry.model``, the nominal design, the same
    whichever way the train runs) where the crossing has one, else its name without the
    " (reversed)" the simulator adds for a train running backwards; runs of neither are one train."""
    keys = []
    for k in runs:
        train = crossings[k].train
        if train.model is not None:
            keys.append(json.dumps(train.model, sort_keys=True, default=str))
        else:
            keys.append((train.name or "").removesuffix(" (reversed)"))
    order = list(dict.fromkeys(keys))
    return np.array([order.index(key) for key in keys], dtype=int)


def _stretch(cancelled, max_shift_m: float) -> tuple:
    """The modelled stretch of the campaign grid: (lo, hi) of the slice modelled, and the fitted
    part (i0, i1, inclusive), reaching the filters' length, 2 m and ``max_shift_m`` beyond the
    bridge (fitted) and 5 m more (modelled)."""
    x = cancelled.x_m
    dx = float(x[1] - x[0])
    h = int(np.abs(cancelled.taps).max())
    edge = h * dx + 2.0 + max_shift_m
    region = (x >= cancelled.bridge_m[0] - edge) & (x <= cancelled.bridge_m[1] + edge)
    i0, i1 = np.flatnonzero(region)[[0, -1]]
    pad = h + int(np.ceil(5.0 / dx))
    return max(0, i0 - pad), min(x.size, i1 + pad + 1), i0, i1


class BridgeModel:
    """The first mode of a candidate bridge predicting the cross-run residuals of a campaign.

    Parameters
    ----------
    cancelled : CancelledCampaign
        The cross-run cancellation (:func:`ishm.crossrun.cancel_track`).
    crossings : sequence of Crossing
        The crossings it was made from (axle geometry, entry times, channels).
    span_m : float
        Span, m.
    band_hz : (float, float)
        Frequencies searched, Hz (the transmissibility's knots reach half its lower limit to 1.5×
        its upper one).
    n_knots : int
        Knots of the vehicle transmissibility T(f).
    max_shift_m : float
        Farthest place of the bridge searched, m (the modelled stretch reaches it).
    axle_mass_ratio : float
        Each axle's moving mass over the modal mass (0: moving forces).
    axle_mass_matrices : sequence of callable or None
        Per crossing, the axles' mass matrix over the modal mass as a function of frequency (Hz).
    with_dynamic_loads : bool
        Build the dynamic loads' term (left out where the prediction is zero everywhere).
    whiten : bool
        Weigh each run's residual and columns by the inverse of its noise's amplitude spectrum and
        each run by its noise (:mod:`ishm.bridgefit.whiten`; nothing is weighed by wavenumber
        without a control window).  False: every wavenumber alike, every run counting equally.

    Attributes
    ----------
    xs : ndarray
        The modelled stretch of the campaign grid, m; :attr:`fit` the fitted part of it (a slice).
    fitted_data : ndarray
        The cross-run residual on the fitted stretch (run, sample), m/s², whitened with :attr:`gains`.
    gains : ndarray or None
        Per run, the gain that whitens its noise on the model's FFT grid (run, rfft bin); None: not weighed.
    run_power : ndarray
        Each run's sum of squares of :attr:`fitted_data`.
    weights : ndarray
        The runs' weights (weighting, run): row 0 each run by its noise (every run counting equally
        where the floor is small), row 1 by its power.
    stand_in : ndarray or None
        The dynamic loads' stand-in on the campaign grid (run, x) in units of the static loads'
        level (:meth:`dynamic_loads`); None without the term.
    stand_in_scale : float
        Its unit: the rms of the deconvolved prediction over the modelled stretch, m/s².
    sensor_lead : ndarray
        Per run, where the sensors are behind a bogie's first axle, m.
    """

    def __init__(self, cancelled, crossings, span_m: float, band_hz: tuple, n_knots: int, max_shift_m: float = 0.0,
                 axle_mass_ratio: float = 0.0, axle_mass_matrices=None, with_dynamic_loads: bool = True,
                 whiten: bool = True):
        x = cancelled.x_m
        dx = float(x[1] - x[0])
        runs = np.flatnonzero(cancelled.used)
        h = int(np.abs(cancelled.taps).max())
        lo, hi, i0, i1 = _stretch(cancelled, max_shift_m)
        self.xs = x[lo:hi]
        self.n_x = self.xs.size
        self.nfft = fast_length(self.n_x + 2 * h + 8)
        self.fit = slice(i0 - lo, i1 - lo + 1)
        self.span = float(span_m)
        self.axle_mass_ratio = float(axle_mass_ratio)      # each axle's moving mass over the modal mass
        self.dx = dx
        self.speeds = cancelled.speed_m_s[runs]
        self.n_run = runs.size
        self.campaign_x = cancelled.x_m
        self._lo = lo
        self.run_groups = _train_groups(crossings, runs)
        self.n_groups = int(self.run_groups.max()) + 1
        rows = np.nan_to_num(cancelled.residual[runs][:, lo:hi])                  # the modelled stretch
        # a fitted sample is weighed with the cancelled residual no farther than the stretch's margin less
        # the filters' reach: data and model columns alike hold what the modelled stretch holds there
        reach = max(0, min(self.fit.start, self.n_x - self.fit.stop) - h)
        self.gains, floor = (floor_gains(cancelled, runs, rows[:, self.fit], self.nfft, dx, reach) if whiten
                             else (None, None))
        mix = self._transfer(cancelled, runs, band_hz, n_knots)
        self.dynamic_stand_in = stand_in(cancelled, crossings, runs, slice(lo, hi), with_dynamic_loads)
        self._dynamic_columns(mix)
        self._weights_of(rows, floor)
        self.timing = axle_timing(cancelled, crossings, runs, self.xs, dx, span_m)
        self.steps = self.timing.steps_s
        self.nt = self.timing.nt
        self.added_nodes = None
        if axle_mass_matrices is not None:
            self.added_nodes = added_mass_nodes(axle_mass_matrices, self.timing,
                                                [len(crossings[k].train.axle_distances_m) for k in runs], runs,
                                                band_hz, max_shift_m, self.span, dx)
        self._static = {}              # the weight's contact response by (place, damping, frequency)
        self._placements = OrderedDict()
        self._dynamic = {}             # the dynamic loads' modal loads by place and read-ahead
        self._transfers = {}           # the mode's transfer functions by frequency (modal_response)

    def _transfer(self, cancelled, runs, band_hz, n_knots) -> np.ndarray:
        """The knots' columns through the cancellation (:attr:`G_t`); returns the cancellation's
        mix (run k, run l, wavenumber): the residual of run k from run l's bogie response."""
        n = runs.size
        kap = np.fft.rfftfreq(self.nfft, self.dx)                       # cycles per m
        phase = np.exp(2j * np.pi * kap[None, :] * cancelled.taps[:, None] * self.dx)
        mix = np.eye(n)[:, :, None] - np.einsum("klt,tq->klq", cancelled.filters[np.ix_(runs, runs)], phase)
        log_knots = np.linspace(np.log(band_hz[0] / 2.0), np.log(band_hz[1] * 1.5), n_knots)
        self.log_knots = log_knots
        # G[k, j, l, q]: residual of run k at wavenumber q from knot j of T acting on run l's contact input
        basis = np.array([-(2 * np.pi * v * kap) ** 2 * hat_functions(log_knots, v * kap) for v in self.speeds])
        G = np.einsum("klq,ljq->kjlq", mix, basis)
        # as (q, k·j, l): one batched product per wavenumber with the runs' contact spectra
        self.G_t = np.ascontiguousarray(G.transpose(3, 0, 1, 2).reshape(kap.size, n * log_knots.size, n))
        self.n_knots = log_knots.size
        self._basis = basis                                        # (run, knot, q): T without the cancellation
        self._bogie_gain = -(2 * np.pi * self.speeds[:, None] * kap) ** 2
        return mix

    def _dynamic_columns(self, mix) -> None:
        """The dynamic loads' columns through the cancellation (:attr:`G_dyn`; None without the term):
        the stand-in's bridge response reaches the bogies through one complex gain (contact
        displacement to bogie acceleration, T·gain taken as constant: the bridge passes its
        response near its resonance)."""
        self.G_dyn = (np.ascontiguousarray(np.einsum("klq,lq->qkl", mix, self._bogie_gain))
                      if self.dynamic_stand_in.rows is not None else None)

    def _weights_of(self, rows, floor) -> None:
        """The data on the fitted stretch (from ``rows``, the residual on the modelled stretch (run,
        sample), m/s², weighed by :attr:`gains`), each run's power and the runs' weights: each run by
        its noise (:func:`~ishm.bridgefit.whiten.noise_weights`, ``floor`` the weighed floor's power
        per sample or None), and every run by its weighed residual power (the plain least squares)."""
        if self.gains is not None:
            rows = np.fft.irfft(np.fft.rfft(rows, self.nfft, axis=1) * self.gains, self.nfft, axis=1)[:, :self.n_x]
        self.fitted_data = rows[:, self.fit]                                                   # (n_run, n_fit)
        self.run_power = np.sum(self.fitted_data ** 2, axis=1)
        self.n_fit = self.fitted_data.shape[1]
        by_noise = noise_weights(self.run_power, None if floor is None else floor * self.n_fit)
        self.weights = np.stack([by_noise, np.ones(self.n_run) / max(float(self.run_power.mean()), 1e-300)])

    # -- states and places ----------------------------------------------------------------------

    @property
    def has_dynamic_loads(self) -> bool:
        """The model carries the dynamic loads' term (False: nothing was predicted, or not asked for)."""
        return self.G_dyn is not None

    def initial_state(self, dynamic_loads: bool = True) -> ModelState:
        """The bridge at the frame's origin (0 m), with the dynamic loads if asked for and available."""
        return ModelState(0.0, bool(dynamic_loads) and self.has_dynamic_loads)

    def n_dynamic(self, state: ModelState) -> int:
        """Complex gains of the dynamic loads' term in the model in ``state`` (1, or 0 without it)."""
        return 1 if self.G_dyn is not None and state.dynamic_loads else 0

    def placement(self, shift_m: float) -> Placement:
        """The loads and contact sampler with the bridge at ``shift_m`` (m), kept for a few places."""
        s = float(shift_m)
        if s not in self._placements:
            self._placements[s] = placement(
                self.timing, s, span_m=self.span, dx=self.dx, n_x=self.n_x, axle_mass_ratio=self.axle_mass_ratio,
                nodes=self.added_nodes, sensor_lead=self.sensor_lead if self.G_dyn is not None else None,
                x0_m=float(self.campaign_x[0]))
            self._dynamic_cache_for(s).clear()
            while len(self._placements) > _PLACEMENTS_KEPT:
                old, _ = self._placements.popitem(last=False)
                self._dynamic.pop(old, None)
        return self._placements[s]

    def places(self, state: ModelState, shifts_m) -> np.ndarray:
        """The places the model takes for ``shifts_m`` (m): whole grid steps from the state's place,
        places rounding to one step counted once (ascending), m."""
        return state.shift_m + self._steps(state, shifts_m) * self.dx

    def _steps(self, state: ModelState, shifts_m) -> np.ndarray:
        """Grid steps from the state's place to the places ``shifts_m`` (m), rounded; places that
        round to the same step are one (ascending)."""
        return np.unique(np.rint((np.asarray(shifts_m, dtype=float) - state.shift_m) / self.dx).astype(int))

    # -- the dynamic loads' stand-in ---------------------------------------------------------------

    @property
    def stand_in(self) -> np.ndarray | None:
        """The dynamic loads' stand-in (run, x on the campaign grid) in units of :attr:`stand_in_scale`."""
        return self.dynamic_stand_in.rows

    @property
    def stand_in_scale(self) -> float:
        """The stand-in's unit: the rms of the deconvolved prediction over the modelled stretch, m/s²."""
        return self.dynamic_stand_in.scale

    @property
    def sensor_lead(self) -> np.ndarray:
        """Per run, where the sensors are behind a bogie's first axle, m."""
        return self.dynamic_stand_in.sensor_lead

    def deconvolved(self, rows: np.ndarray) -> np.ndarray:
        """Rows on the campaign grid (run, x) with each run's bogie geometry filter divided out; zero
        where the prediction is missing (:meth:`ishm.bridgefit.standin.StandIn.deconvolved`)."""
        return self.dynamic_stand_in.deconvolved(rows)

    def with_stand_in(self, rows: np.ndarray) -> "BridgeModel":
        """A model like this one with another dynamic loads' stand-in (run, x on the campaign grid,
        in units of :attr:`stand_in_scale`); this model is left as it is."""
        return self._with(self.dynamic_stand_in.with_rows(rows))

    def cleaned(self, response: np.ndarray) -> "BridgeModel":
        """A model with the bridge taken out of the dynamic loads' stand-in (this one unchanged).

        ``response`` (run, x on :attr:`xs`) is the bogies' bridge-induced acceleration
        (:meth:`fitted_response`), m/s²; the other runs' share of it, through the cancellation's
        filters, leaves each run's prediction (:meth:`ishm.bridgefit.standin.StandIn.cleaned`).
        Without the dynamic loads' term, this model.
        """
        if self.G_dyn is None:
            return self
        return self._with(self.dynamic_stand_in.cleaned(self.on_campaign(response)))

    def _with(self, dynamic_stand_in: StandIn) -> "BridgeModel":
        """A shallow copy with another stand-in: its own placements and dynamic loads kept, the
        weight's responses (which do not depend on the stand-in) shared."""
        other = copy.copy(self)
        other.dynamic_stand_in = dynamic_stand_in
        other._placements = OrderedDict()
        other._dynamic = {}
        return other

    def _dynamic_cache_for(self, shift_m: float) -> dict:
        """The dynamic loads' modal loads kept for the place ``shift_m`` (m), by read-ahead k."""
        return self._dynamic.setdefault(shift_m, {})

    def dynamic_loads(self, state: ModelState, k: int = 0) -> np.ndarray:
        """Modal load of the axles' dynamic loads, shape (run, t) on the time grid of the static loads.

        Each axle's load beyond its weight is the inertia of what it carries; the bogies' measured
        accelerations stand for it (:attr:`stand_in`): read where the sensors were over the axle
        (the bogie's first axle :attr:`sensor_lead` ahead of it), the same for every axle of the
        train (the train's bogies on the same track at the same speed), times φ at the axle.  The
        track stays where it is when the bridge moves: with ``k`` the stand-in is read k grid steps
        further on, as a bridge k steps further on meets it.  In units of the static loads' level;
        zero where the record ends.
        """
        p = self.placement(state.shift_m)
        cache = self._dynamic_cache_for(p.shift_m)
        if k not in cache:
            cache[k] = self.dynamic_stand_in.modal_loads(p.dynamic_at, k, p.loads.shape)
        return cache[k]

    # -- grids -----------------------------------------------------------------------------------

    def on_xs(self, rows: np.ndarray) -> np.ndarray:
        """Rows on the campaign's position grid cut to :attr:`xs`."""
        return rows[:, self._lo:self._lo + self.n_x]

    def on_campaign(self, rows: np.ndarray) -> np.ndarray:
        """Rows on :attr:`xs` put on the campaign's position grid, 0 beyond."""
        full = np.zeros((rows.shape[0], self.campaign_x.size))
        full[:, self._lo:self._lo + self.n_x] = rows
        return full

    # -- the bridge's response at the bogies ---------------------------------------------------------

    def contact(self, state: ModelState, f_hz, zeta: float, loads: np.ndarray | None = None) -> np.ndarray:
        """Train-mean contact displacement per run for a unit modal mass, on :attr:`xs`, m per N.

        Shape (run, x) for one frequency (Hz), (frequency, run, x) for an array of them.  ``loads``
        (run, t): another modal load than the unit static forces', e.g. :meth:`dynamic_loads`, with
        the same moving masses; (place, run, t): several such, one response for all (the result then
        has a place axis after the frequency's).
        """
        freqs = np.atleast_1d(np.asarray(f_hz, dtype=float))
        p = self.placement(state.shift_m)
        if loads is None:
            # the weight's response depends on the place, the damping and the frequency alone: kept, as
            # the fits come back to the same candidates (the weight-only fit's are the dynamic one's too)
            keys = [(p.shift_m, float(zeta), float(f)) for f in freqs]
            missing = [j for j, key in enumerate(keys) if key not in self._static]
            if missing:
                for j, q in zip(missing, self._contact(p, freqs[missing], zeta, p.loads)):
                    self._static[keys[j]] = q
            out = np.array([self._static[key] for key in keys])
            return out if np.ndim(f_hz) else out[0]
        out = self._contact(p, freqs, zeta, np.asarray(loads))
        return out if np.ndim(f_hz) else out[0]

    def _contact(self, p: Placement, freqs: np.ndarray, zeta: float, loads: np.ndarray) -> np.ndarray:
        """:meth:`contact` for an array of frequencies, computed."""
        n_run = self.n_run
        n_load = loads.size // (n_run * self.nt)
        flat = loads.reshape(n_load * n_run, self.nt)
        steps = np.tile(self.steps, (n_load, 1) if self.steps.ndim == 2 else n_load)
        if p.added_nodes is not None:
            # a(t) with A taken where the loaded bridge vibrates, f/sqrt(1 + a(t)): one fixed-point step from
            # A at f (a is a few per cent and A smooth: the next step moves a by its square)
            log_f = np.broadcast_to(np.log(freqs)[:, None, None], (freqs.size,) + p.added_nodes.shape[1:])
            first = self._added_at(p, log_f)
            added = np.tile(self._added_at(p, log_f - 0.5 * np.log1p(first)), (1, n_load, 1))
            q = moving_mass_response(flat, added, steps, freqs, zeta)
        elif p.added is None:
            q = modal_response(flat, self.steps, freqs, zeta, self._transfers)   # (f, load·run, t)
        else:
            q = moving_mass_response(flat, np.tile(p.added, (n_load, 1)), steps, freqs, zeta)
        out = p.sampler(q.reshape(freqs.size, n_load, n_run, -1))                   # (f, load, run, x)
        return out[:, 0] if loads.ndim == 2 else out

    def _added_at(self, p: Placement, log_f: np.ndarray) -> np.ndarray:
        """a(t) of each run at the frequencies exp(``log_f``) (shape (f, run, t), one per sample), linear in
        log f between the nodes."""
        nodes_hz, at = self.added_nodes.nodes_hz, p.added_nodes
        pos = np.interp(log_f, np.log(nodes_hz), np.arange(nodes_hz.size))
        j = np.minimum(pos.astype(int), nodes_hz.size - 2)
        w = pos - j
        run = np.arange(at.shape[1])[None, :, None]
        t = np.arange(at.shape[2])[None, None, :]
        return (1.0 - w) * at[j, run, t] + w * at[j + 1, run, t]

    # -- misfits ---------------------------------------------------------------------------------

    def misfits(self, state: ModelState, f_hz, zeta: float, leave_out: bool = True) -> np.ndarray:
        """Unexplained share of the residual power for the candidate (f Hz, ζ), per weighting of the runs.

        Shape (weighting, 1 + run): [all runs, run 1 left out, …] for each row of :attr:`weights`.
        For an array of frequencies, one such block per frequency, computed in batches.  Without
        ``leave_out``, the fits to all runs only (last axis of size 1, the same numbers up to
        rounding, for less: what a search needs).
        """
        if np.ndim(f_hz):
            return self.misfits_at_shifts(state, f_hz, zeta, [state.shift_m], leave_out=leave_out)[1][0]
        return self._misfits(state, np.array([f_hz], dtype=float), zeta, (0,), False, leave_out)[0][0]

    def fit_residuals(self, state: ModelState, f_hz: float, zeta: float) -> np.ndarray:
        """What the noise-weighted fit to all runs of the candidate (f Hz, ζ) leaves of each run's
        data on the fitted stretch: (run, sample), m/s²."""
        return self._misfits(state, np.array([f_hz], dtype=float), zeta, (0,), True, True)[0][0]

    def misfits_at_shifts(self, state: ModelState, f_hz, zeta: float, shifts_m, leave_out: bool = True) -> tuple:
        """:meth:`misfits` for an array of frequencies at several places of the bridge.

        A place differing from the state's by k grid steps (k·dx, m) delays every axle's load by k
        time steps, so the whole contact field moves by k samples: one response of the axles' weight
        per frequency serves every place (the dynamic loads' response is computed per place: the
        track stays where it is).  The places are rounded to the nearest such step (places rounding
        to one step count once) and must keep the contact field inside the modelled stretch.
        Returns the places used (m, ascending, shape (n_shift,)) and the misfits, shape (n_shift,
        frequency, weighting, 1 + run); without ``leave_out`` the last axis has size 1.
        """
        freqs = np.atleast_1d(np.asarray(f_hz, dtype=float))
        steps = self._steps(state, shifts_m)
        used = state.shift_m + steps * self.dx
        if not freqs.size:
            return used, np.zeros((steps.size, 0, self.weights.shape[0], 1 + self.n_run if leave_out else 1))
        self.placement(state.shift_m)                   # made here, not in the threads
        # in batches of candidates, spread over the cores
        size = self._batch_size(freqs.size)
        parts = thread_map(lambda s: self._misfits(state, freqs[s:s + size], zeta, steps, leave_out=leave_out),
                           range(0, freqs.size, size))
        return used, np.concatenate(parts, axis=1)

    def _batch_size(self, n_freqs: int, multiple: int = 1) -> int:
        """Candidate frequencies per batch: about 2¹⁶ samples of the runs' responses, but no fewer
        batches than cores for ``n_freqs`` frequencies; a multiple of ``multiple``."""
        by_size = int(np.clip(_BATCH_SAMPLES // (self.n_run * self.nt), 4, 32))
        per_core = -(-n_freqs // (multiple * workers()))
        return multiple * max(1, min(by_size, per_core))

    def profile_and_rivals(self, state: ModelState, f_hz, zeta: float, shifts_m, rival_every: int = 1) -> tuple:
        """:meth:`misfits` for an array of frequencies at the state's place, and the fits to all runs
        at the places ``shifts_m`` (rounded as in :meth:`misfits_at_shifts`) on every
        ``rival_every``-th of those frequencies, from one response of the axles' weight per frequency
        (and one of their dynamic loads per place).  Returns the misfits here (frequency, weighting,
        1 + run), the places used (m) and the noise-weighted misfits there, shape (n_shift, n_frequency
        // rival_every rounded up)."""
        freqs = np.atleast_1d(np.asarray(f_hz, dtype=float))
        steps = self._steps(state, shifts_m)
        if not freqs.size:
            return (np.zeros((0, self.weights.shape[0], 1 + self.n_run)), state.shift_m + steps * self.dx,
                    np.zeros((steps.size, 0)))
        size = self._batch_size(freqs.size, rival_every)
        self.placement(state.shift_m)                   # made here, not in the threads
        parts = thread_map(lambda s: self._here_and_there(state, freqs[s:s + size], zeta, steps, rival_every),
                           range(0, freqs.size, size))
        return (np.concatenate([h for h, _ in parts]), state.shift_m + steps * self.dx,
                np.concatenate([t for _, t in parts], axis=1))

    def _here_and_there(self, state: ModelState, f: np.ndarray, zeta: float, steps, rival_every: int) -> tuple:
        """One batch of :meth:`profile_and_rivals`."""
        full = self._columns(state, f, zeta)
        here = self._explain(self._columns_at(state, full, f, zeta, (0,))[0], False)
        sub = np.arange(0, f.size, rival_every)
        there = np.array([self._explain(cols, False, False)[:, 0, 0]
                          for cols in self._columns_at(state, full[sub], f[sub], zeta, steps)])
        return here, there

    def _misfits(self, state: ModelState, freqs: np.ndarray, zeta: float, steps=(0,), residual: bool = False,
                 leave_out: bool = True) -> np.ndarray:
        full = self._columns(state, freqs, zeta)
        return np.array([self._explain(cols, residual, leave_out)
                         for cols in self._columns_at(state, full, freqs, zeta, steps)])

    def _explain(self, cols: np.ndarray, residual: bool, leave_out: bool = True) -> np.ndarray:
        return lsq.explain(cols, self.fitted_data, self.weights, self.run_power, residual, leave_out)

    def _columns(self, state: ModelState, freqs: np.ndarray, zeta: float, loads: np.ndarray | None = None,
                 cancelled: bool = True) -> np.ndarray:
        """The model's columns run by run (frequency, run, column, nfft samples): each knot's share
        of the bridge response seen through the vehicle and the cancellation, over the circular x
        grid; with ``loads`` (the dynamic loads at several places, (place, run, t)), the two columns
        of their complex gain instead, shape (frequency, place, run, column, nfft samples).  Without
        ``cancelled``, each run's own columns, uncancelled, column by column instead (frequency,
        column, run, nfft samples; with ``loads`` (frequency, place, column, run, nfft samples))."""
        om = np.fft.rfft(self.contact(state, freqs, zeta, loads), self.nfft, axis=-1)  # (f[, place], run l, q)
        n_run = om.shape[-2]
        om = om.reshape(-1, n_run, om.shape[-1])
        if self.n_groups == 1:
            cols = self._group_columns(om, loads is not None, cancelled)
        else:                                    # each train's T (and gain) acts on its own runs' contact
            cols = np.concatenate([self._group_columns(om * (self.run_groups == g)[None, :, None], loads is not None,
                                                       cancelled) for g in range(self.n_groups)],
                                  axis=2 if cancelled else 1)
        return cols if loads is None else cols.reshape((freqs.size, -1) + cols.shape[1:])

    def _group_columns(self, om: np.ndarray, loads: bool, cancelled: bool) -> np.ndarray:
        """:meth:`_columns` of the contact spectra ``om`` (frequency·place, run, wavenumber) for one
        transmissibility: cancelled (frequency·place, run, column, nfft) or not (…, column, run, nfft)."""
        n_run, n_f = om.shape[1], om.shape[0]
        if cancelled:
            G, n_knots = (self.G_t, self.n_knots) if not loads else (self.G_dyn, 1)
            E = np.matmul(G, om.transpose(2, 1, 0))                            # (q, k·j, f)
            E = E.reshape(-1, n_run, n_knots, n_f).transpose(3, 1, 2, 0)       # (f, k, j, q)
            if self.gains is not None:                                         # run k's floor whitened
                E = E * self.gains[None, :, None, :]
            cols = np.fft.irfft(np.concatenate([E, 1j * E], axis=2), self.nfft, axis=3)
        else:
            if not loads:                                                      # each run's own, uncancelled
                E = np.einsum("kjq,fkq->fjkq", self._basis, om)
            else:
                E = (self._bogie_gain[None] * om)[:, None]
            cols = np.fft.irfft(np.concatenate([E, 1j * E], axis=1), self.nfft, axis=3)
        return cols

    def _columns_at(self, state: ModelState, full: np.ndarray, freqs: np.ndarray, zeta: float, steps) -> list:
        """All columns on the fitted stretch with the bridge k grid steps further on, for each k of
        ``steps``: the static loads' from their one response (``full``, :meth:`_shifted`), the
        dynamic loads' from the response to the stand-in the bridge meets there (all places in one
        response)."""
        if not self.n_dynamic(state):
            return [self._shifted(full, k) for k in steps]
        dyn = self._columns(state, freqs, zeta, np.array([self.dynamic_loads(state, int(k)) for k in steps]))
        return [np.concatenate([self._shifted(full, k), self._shifted(dyn[:, j], k)], axis=2)
                for j, k in enumerate(steps)]

    def _shifted(self, full: np.ndarray, k: int) -> np.ndarray:
        """The columns on the fitted stretch with the bridge k grid steps further on: the stretch
        reads the field k samples earlier.  The filtering is circular over nfft samples, so a
        shifted contact field gives exactly the circularly shifted output (the contact itself
        stays inside the modelled stretch xs).  For a run whose speed changes (steps per step) the
        shifted mode keeps the time steps of the fitted place: exact in position, approximate in
        time by the relative change of speed over k steps."""
        start, stop = self.fit.start - int(k), self.fit.stop - int(k)
        if 0 <= start and stop <= self.nfft:                 # no wrap-around: a view
            return full[..., start:stop]
        return full[..., (np.arange(self.fit.start, self.fit.stop) - int(k)) % self.nfft]

    # -- what a fit says -------------------------------------------------------------------------

    def fitted_response(self, state: ModelState, f_hz: float, zeta: float) -> np.ndarray:
        """The bogies' train-mean bridge-induced acceleration, before the cancellation, of the
        noise-weighted fit to all runs of the candidate (f Hz, ζ): shape (run, x) on :attr:`xs`, m/s²
        (the fitted T applied to the contact displacement, with the dynamic loads' term when the
        state has it)."""
        f = np.array([f_hz], dtype=float)
        full = self._columns(state, f, zeta)
        cols = self._columns_at(state, full, f, zeta, (0,))[0][0]              # (run, column, sample)
        _, gram, rhs = lsq.normal_equations(cols[None], self.fitted_data)
        coef = lsq.all_runs_fit(self.weights, gram, rhs)[0][0, 0]             # each run by its noise
        parts = [self._columns(state, f, zeta, cancelled=False)[0]]
        if self.n_dynamic(state):
            parts.append(self._columns(state, f, zeta, self.dynamic_loads(state, 0)[None], cancelled=False)[0, 0])
        return np.einsum("c,ckn->kn", coef, np.concatenate(parts, axis=0)[..., :self.n_x])

    def transmissibility(self, state: ModelState, f_hz: float, zeta: float) -> np.ndarray:
        """The fitted T at ``f_hz`` of the noise-weighted fit of the candidate (f Hz, ζ): complex,
        shape (1 + run,), fitted to all runs and with each run left out in turn, N/kg.

        The model's loads are unit forces (N) on a unit modal mass (kg), so the fitted T carries the
        response's level: the vehicle's transmissibility from contact displacement to bogie
        acceleration over −ω², times the axles' load over the modal mass (with moving forces at
        the loaded frequency, the loaded mode's: the bridge's and the train's added mass)."""
        f = np.array([f_hz], dtype=float)
        if self.n_groups > 1:              # one T per train: none that every run shares (weigh each train alone)
            return np.full(1 + self.speeds.size, np.nan + 0j)
        cols = self._columns_at(state, self._columns(state, f, zeta), f, zeta, (0,))[0]   # (1, run, column, sample)
        _, gram, rhs = lsq.normal_equations(cols, self.fitted_data)
        coef = lsq.leave_one_out_fits(self.weights, gram, rhs)[0][0, 0]              # weighed by noise: (1 + run, col)
        k = self.n_knots
        return (coef[:, :k] + 1j * coef[:, k:2 * k]) @ hat_functions(self.log_knots, f)[:, 0]
