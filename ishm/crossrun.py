"""Cross-run track cancellation: what the bridge adds to the bogies, with the track taken out.

Every run of a campaign rides the same track over the same bridge, and every
bogie of a run meets the same piece of track at the same place.  Written as a
function of position x along the track, the bogies' response to the track is
the same from run to run up to a *linear filter in x* (the vehicle responds in
time, and the time-to-position map changes with speed): with the vehicle's
frequency response H(f) and the profile's spectrum R(κ), run k's response is
H(v_k·κ)·R(κ) and run l's H(v_l·κ)·R(κ), so run k's follows from run l's by the
filter H(v_k·κ)/H(v_l·κ), whatever H and R are.  That filter can be learnt off
the bridge, where the track is all there is, and applied on the bridge: what
it cannot predict there is what differs between the runs on the bridge — the
bridge's speed-dependent dynamic response.  Whatever is fixed in position
(track profile, a rail joint, the static deflection bump of the train's
weight) cancels like the track.

The steps, per campaign (:func:`cancel_track`):

1. **Per-run speed** (:func:`refine_speed`): the bogies of one run meet the
   same track one after another, delayed by their axle distances divided by
   the speed; the speed that best superposes them (largest coherent share of
   the bogies' position-aligned responses) replaces the reported one, whose
   error (0.5 % is 1 m over a 200 m train) would blur the superposition.
2. **Train mean** (:func:`train_mean`): the mean over all bogie channels,
   each aligned by its bogie's first axle: the shared response of the train
   to the track and the bridge, with wheel-specific roughness and sensor
   noise averaged down.
3. **Cross-run offsets** (:func:`relative_offsets`): the runs' position
   frames come from reported entry times (GPS: metres of error); the
   correlation of each run's train mean with a reference run's, off the
   bridge, gives the relative offsets, which are applied with their mean
   removed (the bridge's place in the common frame is the mean of the
   reported places).
4. **Cancellation** (:func:`_cancel`): each run's train mean is predicted from
   the other runs' by a ridge least-squares FIR filter in position (taps
   every ``tap_m`` over ±``half_span_m``) fitted off the bridge, away from a
   held-out control window; the residual is the evidence.  The control
   window, never seen by the fit, measures the residual floor with the same
   fit that is applied on the bridge.

A crossing whose speed changes carries its speed profile: every sample is put at the position the
profile gives it (:func:`sample_index`), not at ``entry + distance/speed``; the refined speed then
scales the profile's positions.

All lengths are in m, speeds in m/s, times in s.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field

import numpy as np

from ishm._threads import thread_map
from ishm.crossing import Crossing
from ishm.errors import ParameterError
from ishm.numerics import fast_length, golden_min, shifted

__all__ = ["CancelledCampaign", "cancel_track", "refine_speed", "train_mean", "relative_offsets", "sample_index",
           "run_times_s", "slowest_speed_m_s"]


@dataclass(frozen=True)
class CancelledCampaign:
    """Result of :func:`cancel_track`.

    Attributes
    ----------
    x_m : ndarray
        Common position grid: position of each bogie's first axle relative to
        the bridge's first support in the campaign frame, m.
    residual : ndarray, shape (n_runs, n_x)
        Each run's train mean minus its prediction from the other runs, m/s².
    mean : ndarray, shape (n_runs, n_x)
        Each run's train mean, m/s².
    speed_m_s : ndarray
        Speeds used (refined), m/s.
    speed_correction : ndarray
        Relative correction of each reported speed (refined/reported − 1).
    offset_m : ndarray
        Position correction of each run's frame (added to its reported positions), m.
    match : ndarray
        Correlation of each run's train mean with the reference run's off the bridge.
    bridge_m, control_m : (float, float)
        The on-bridge window (where any axle of a bogie can be on the span,
        widened by the position margin) and the held-out control window, m.
    fit_mask : ndarray of bool
        Where the cancelling filter was fitted.
    used : ndarray of bool
        Runs that took part (a run that shares no track with the others is left out).
    notes : tuple of str
    filters : ndarray, shape (n_runs, n_runs, n_taps)
        The cancelling filters: run k's prediction is Σ_l Σ_t filters[k, l, t]·mean_l(x + taps[t]·dx).
    taps : ndarray of int
        Tap offsets in grid samples.
    max_frequency_hz : float or None
        The highest frequency of interest the cancellation was given, Hz: the bogie channels were
        low-passed there and the grid made fine enough for it (None: neither).
    """

    x_m: np.ndarray
    residual: np.ndarray
    mean: np.ndarray
    speed_m_s: np.ndarray
    speed_correction: np.ndarray
    offset_m: np.ndarray
    match: np.ndarray
    bridge_m: tuple
    control_m: tuple | None
    fit_mask: np.ndarray = field(repr=False)
    used: np.ndarray = field(repr=False)
    notes: tuple = ()
    filters: np.ndarray = field(repr=False, default=None)
    taps: np.ndarray = field(repr=False, default=None)
    max_frequency_hz: float | None = None


def _bogie_channels(c: Crossing) -> list:
    """(channel name, distance of its bogie's first axle behind the leading axle in m)."""
    geo = c.train
    out = []
    for ch in c.channels:
        if ch.body == "bogie" and ch.quantity == "acceleration" and ch.index is not None:
            axles = geo.axles_of_bogie(int(ch.index))
            if axles.size:
                out.append((ch.name, float(geo.axle_distances_m[axles[0]])))
    return out


def _stack(c: Crossing, speed_m_s: float, entry_s: float, x_m: np.ndarray, channels=None,
           rows: np.ndarray | None = None) -> np.ndarray:
    """Bogie channels as functions of their bogie's first-axle position ``x_m`` (NaN outside the record).

    Linear interpolation between samples, all channels in one gather.  ``rows``
    (optional) are the channels' samples already taken out as contiguous rows,
    in the order of ``channels``, for repeated calls.
    """
    chans = channels if channels is not None else _bogie_channels(c)
    if not chans:
        return np.empty((0, x_m.size))
    if rows is None:
        rows = _channel_rows(c, chans)
    a = np.array([d for _, d in chans])
    pos = sample_index(c, speed_m_s, entry_s, a[:, None] + x_m[None, :])
    inside = (pos >= 0) & (pos <= c.n_samples - 1)                  # (False where NaN: the record does not reach)
    pos = np.where(inside, pos, 0.0)
    i0 = np.clip(np.floor(pos).astype(int), 0, c.n_samples - 2)
    w = pos - i0
    flat = rows.ravel()
    i0 += (np.arange(len(chans)) * c.n_samples)[:, None]
    out = flat[i0] * (1.0 - w) + flat[i0 + 1] * w
    out[~inside] = np.nan
    return out


def sample_index(c: Crossing, speed_m_s: float, entry_s: float, positions_m) -> np.ndarray:
    """Fractional sample index at which the leading axle is at ``positions_m`` (m) in a run's frame.

    The frame is the crossing's reported one with the cancellation's corrections: speed
    ``speed_m_s`` (m/s) where ``c.speed_m_s`` was reported, and the bridge reached at ``entry_s``
    (s) where ``c.entry_time_s`` was.  At constant speed the index is that of
    ``entry_s + x/speed_m_s``.  With a speed profile, the reported positions of every sample
    (:meth:`Crossing.positions_m`) are scaled by ``speed_m_s/c.speed_m_s`` and shifted by
    ``(entry_s - c.entry_time_s)·speed_m_s``, and the index is interpolated linearly between the
    samples; NaN where the record does not reach.
    """
    x = np.asarray(positions_m, dtype=float)
    if c.speed_profile is None:
        return (entry_s + x / speed_m_s - c.t0_s) * c.fs_hz
    offset_m = (entry_s - c.entry_time_s) * speed_m_s
    reported = (x + offset_m) * (float(c.speed_m_s) / speed_m_s)
    at_samples = _sample_positions_m(c)
    return np.interp(reported, at_samples, np.arange(at_samples.size, dtype=float), left=np.nan, right=np.nan)


def run_times_s(c: Crossing, speed_m_s: float, entry_s: float, positions_m) -> np.ndarray:
    """Time (s, the crossing's clock) at which the leading axle is at ``positions_m`` (m) in a run's
    frame (:func:`sample_index`); NaN where the record does not reach (with a speed profile)."""
    return c.t0_s + sample_index(c, speed_m_s, entry_s, positions_m) / c.fs_hz


_SAMPLE_POSITIONS = weakref.WeakKeyDictionary()


def _sample_positions_m(c: Crossing) -> np.ndarray:
    """The leading axle's reported position at every sample of a crossing with a speed profile, m
    (kept while the crossing lives)."""
    found = _SAMPLE_POSITIONS.get(c)
    if found is None:
        found = _SAMPLE_POSITIONS[c] = np.maximum.accumulate(c.positions_m())
    return found


def slowest_speed_m_s(c: Crossing) -> float:
    """The crossing's lowest speed over its record, m/s (its speed at constant speed)."""
    if c.speed_profile is None:
        return float(c.speed_m_s)
    return float(np.min(c.speeds_m_s()))


def _channel_rows(c: Crossing, chans) -> np.ndarray:
    """The samples of ``chans`` as contiguous rows (channel, sample)."""
    index = {ch.name: i for i, ch in enumerate(c.channels)}
    return np.ascontiguousarray(c.data[:, [index[name] for name, _ in chans]].T)


def _coherent_share(stack: np.ndarray) -> float:
    """Power of the mean over rows as a share of the mean power of the rows (1 = identical rows)."""
    ok = ~np.isnan(stack).any(axis=0)
    if ok.sum() < 16:
        return 0.0
    s = stack[:, ok]
    s = s - s.mean(axis=1, keepdims=True)
    den = float(np.mean(s ** 2))
    return float(np.mean(s.mean(axis=0) ** 2) / den) if den > 0 else 0.0


def refine_speed(c: Crossing, x_m: np.ndarray, *, rel_range: float = 0.02, rel_tol: float = 5e-5) -> tuple:
    """The speed (m/s) that best superposes the bogies of one crossing, and its coherent share.

    Searches ``speed_m_s·(1 ± rel_range)``: a grid of steps of 0.25 % and a
    golden-section refinement to ``rel_tol``.  ``x_m`` is the position grid
    used for the comparison (first-axle positions relative to the bridge, m).
    """
    v0 = float(c.speed_m_s)
    chans = _bogie_channels(c)
    if len(chans) < 2 or len({a for _, a in chans}) < 2:
        return v0, float("nan")

    rows = _channel_rows(c, chans)

    def score(rel):
        v = v0 * (1.0 + rel)
        # the entry time is held at the leading axle: only the spacing between bogies changes with v
        return _coherent_share(_stack(c, v, c.entry_time_s, x_m, chans, rows))

    grid = np.arange(-rel_range, rel_range + 1e-12, 2.5e-3)
    scores = np.array([score(r) for r in grid])
    i = int(np.argmax(scores))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    rel, best = golden_min(lambda r: -score(r), lo, hi, rel_tol)
    return v0 * (1.0 + rel), -best


def train_mean(c: Crossing, speed_m_s: float, entry_s: float, x_m: np.ndarray) -> np.ndarray:
    """Mean over the bogie acceleration channels aligned by first-axle position (NaN where < half exist)."""
    s = _stack(c, speed_m_s, entry_s, x_m)
    m = np.full(x_m.size, np.nan)
    if not s.size:
        return m
    present = ~np.isnan(s)
    n_ok = np.sum(present, axis=0)
    enough = n_ok >= max(1, (s.shape[0] + 1) // 2)
    # the mean of the channels present, only where enough are (a mean of none is not computed, so not warned)
    m[enough] = np.sum(np.where(present, s, 0.0), axis=0)[enough] / n_ok[enough]
    return m


def relative_offsets(means: np.ndarray, x_m: np.ndarray, mask: np.ndarray, max_lag_m: float,
                     reference: int) -> tuple:
    """Offsets (m) that best superpose each row of ``means`` on the reference row, and the correlations.

    The signals are differenced (which whitens the steep spectra of track
    responses and sharpens the correlation peak) and correlated over ``mask``
    for lags within ±``max_lag_m`` (by FFT, normalised by the energies in the
    overlap of each lag); the peak is refined by a parabola.  Returns
    (offsets_m, correlation at the peak); offset d means that row k at x + d
    matches the reference at x.
    """
    dx = float(x_m[1] - x_m[0])
    n_lag = min(int(np.ceil(max_lag_m / dx)), means.shape[1] - 1)
    d = np.diff(means, axis=1, prepend=np.nan)
    ref = np.where(mask, d[reference], np.nan)
    ma = (~np.isnan(ref)).astype(float)
    a = np.nan_to_num(ref)
    n = a.size
    offsets, corr = np.zeros(len(means)), np.zeros(len(means))

    def xcorr(u, w):
        # c[L] = sum_i u[i] * w[i + L] for L in -n_lag..n_lag
        m = 2 * n - 1
        size = 1 << (m - 1).bit_length()
        full = np.fft.irfft(np.fft.rfft(w, size) * np.fft.rfft(u[::-1], size), size)[:m]   # index n-1 is lag 0
        return full[n - 1 - n_lag:n + n_lag]

    lags = np.arange(-n_lag, n_lag + 1)
    for k in range(len(means)):
        if k == reference:
            offsets[k], corr[k] = 0.0, 1.0
            continue
        mb = (~np.isnan(d[k])).astype(float)
        b = np.nan_to_num(d[k])
        num = xcorr(a, b)
        ea = xcorr(a * a, mb)
        eb = xcorr(ma, b * b)
        count = xcorr(ma, mb)
        with np.errstate(invalid="ignore", divide="ignore"):
            r = np.where((count >= 64) & (ea > 0) & (eb > 0), num / np.sqrt(ea * eb), -np.inf)
        j = int(np.argmax(r))
        corr[k] = r[j]
        shift = float(lags[j])
        if 0 < j < lags.size - 1 and np.isfinite(r[j - 1]) and np.isfinite(r[j + 1]):
            den = r[j - 1] - 2 * r[j] + r[j + 1]
            if den < 0:
                shift += 0.5 * (r[j - 1] - r[j + 1]) / den
        offsets[k] = shift * dx
    return offsets, corr


def _cancel(means: np.ndarray, fit: np.ndarray, taps: np.ndarray, ridge: float) -> tuple:
    """Each row minus its ridge least-squares FIR prediction from the other rows (fitted where ``fit``).

    Returns (residuals, filters): ``filters[k, l, t]`` weighs row l shifted by
    ``taps[t]`` samples (:func:`ishm.numerics.shifted`) in the prediction of row k (zero for l = k).
    """
    n = len(means)
    lagged = [np.array([shifted(means[k], int(t)) for t in taps]) for k in range(n)]
    out = np.full_like(means, np.nan)
    filters = np.zeros((n, n, taps.size))
    for k in range(n):
        others = [j for j in range(n) if j != k]
        X = np.vstack([lagged[j] for j in others]).T          # (n_x, n_regressors)
        y = means[k]
        ok = fit & ~np.isnan(y) & ~np.isnan(X).any(axis=1)
        A, b = X[ok], y[ok]
        G = A.T @ A
        G[np.diag_indices_from(G)] += ridge * np.trace(G) / G.shape[0]
        coef = np.linalg.solve(G, A.T @ b)
        filters[k, others] = coef.reshape(len(others), taps.size)
        pred = np.where(np.isnan(X).any(axis=1), np.nan, np.nan_to_num(X) @ coef)
        out[k] = y - pred
    return out, filters


def _control_window(x, bridge, guard, half_span_m):
    length = bridge[1] - bridge[0]
    if bridge[0] - 2 * guard - length - 4 * half_span_m > x[0]:
        return (bridge[0] - guard - length, bridge[0] - guard)
    if bridge[1] + 2 * guard + length + 4 * half_span_m < x[-1]:
        return (bridge[1] + guard, bridge[1] + guard + length)
    return None


def _smooth_campaign(x, means, speeds, span, wheelbase, margin_m, half_span_m, tap_m, step, dx, notes,
                     max_frequency_hz=None):
    """The campaign as it is when there is no shared track response to cancel (residual = train mean)."""
    bridge = (-margin_m, span + wheelbase + margin_m)
    guard = half_span_m + dx
    control = _control_window(x, bridge, guard, half_span_m)
    if control is None:
        notes = notes + ("no room for a control window: the residual floor is not measured",)
    n = len(means)
    n_half = max(1, int(round(half_span_m / (step * dx))))
    taps = np.arange(-n_half, n_half + 1) * step
    off = (x < bridge[0] - guard) | (x > bridge[1] + guard)
    return CancelledCampaign(x, means.copy(), means, speeds.copy(), np.zeros(n), np.zeros(n), np.full(n, np.nan),
                             bridge, control, off, np.ones(n, bool), notes, np.zeros((n, n, taps.size)), taps,
                             max_frequency_hz)


def _bogie_only(c: Crossing, max_frequency_hz: float | None) -> Crossing:
    """The crossing's bogie acceleration channels, low-passed below ``max_frequency_hz`` (zero phase)."""
    names = [name for name, _ in _bogie_channels(c)]
    sub = c.select(names) if len(names) < len(c.channels) else c
    if max_frequency_hz is None or max_frequency_hz >= 0.4 * c.fs_hz:
        return sub
    return sub.replace(data=lowpass_zero_phase(sub.data, c.fs_hz, max_frequency_hz),
                       note=f"low-passed at {max_frequency_hz:g} Hz")


def lowpass_zero_phase(data: np.ndarray, fs_hz: float, cutoff_hz: float, order: int = 6) -> np.ndarray:
    """Zero-phase low-pass of ``data`` (time along axis 0): a Butterworth filter run forwards and back.

    The gain is the squared magnitude of the digital (bilinear) Butterworth
    filter of ``order``, 1/(1 + (tan(πf/fs)/tan(πf_c/fs))^(2·order)), i.e.
    what ``scipy.signal.sosfiltfilt`` applies, here in the frequency domain
    after an odd extension of each end by three periods of the cutoff (so a
    trend passes without end effects), with the straight line through the
    extension's ends taken out and put back, and zero padding against
    wrap-around.
    """
    x = np.asarray(data, dtype=float)
    n = x.shape[0]
    pad = int(min(n - 1, np.ceil(3.0 * fs_hz / cutoff_hz)))
    head = 2.0 * x[:1] - x[pad:0:-1]
    tail = 2.0 * x[-1:] - x[-2:-pad - 2:-1]
    ext = np.concatenate([head, x, tail])
    # the straight line through the extension's ends passes unchanged; filtering the rest, which is
    # zero at both ends, the zero padding adds no step
    ramp = np.linspace(0.0, 1.0, ext.shape[0]).reshape((-1,) + (1,) * (x.ndim - 1))
    line = ext[:1] + (ext[-1:] - ext[:1]) * ramp
    ext = ext - line
    size = fast_length(ext.shape[0] + pad)
    f = np.fft.rfftfreq(size, 1.0 / fs_hz)
    ratio = np.tan(np.pi * np.minimum(f, 0.4999 * fs_hz) / fs_hz) / np.tan(np.pi * cutoff_hz / fs_hz)
    gain = 1.0 / (1.0 + ratio ** (2 * order))
    y = np.fft.irfft(np.fft.rfft(ext, size, axis=0) * gain.reshape((-1,) + (1,) * (x.ndim - 1)), size, axis=0)
    return (y[:ext.shape[0]] + line)[pad:pad + n]


def cancel_track(crossings, *, half_span_m: float = 1.5, tap_m: float = 0.1, ridge: float = 1e-5,
                 margin_m: float = 2.0, max_offset_m: float = 12.0, refine: bool = True,
                 min_match: float = 0.3, max_frequency_hz: float | None = None,
                 smooth_ratio: float = 10.0) -> CancelledCampaign:
    """Cancel the shared track (and all else fixed in position) across crossings of one bridge.

    Parameters
    ----------
    crossings : sequence of Crossing
        At least two crossings of the same bridge and track, each with speed,
        entry time, span, train geometry and bogie acceleration channels.
    half_span_m, tap_m : float
        The cancelling filter's half length and tap spacing, m.
    ridge : float
        Ridge regularisation, relative to the mean diagonal of the normal matrix.
    margin_m : float
        Widening of the on-bridge window on both sides for the uncertainty of
        the bridge's place, m.
    max_offset_m : float
        Largest error of a run's reported position searched, m: the first
        alignment searches twice that around the reference run (two runs off
        by it in opposite directions), the next ones that much around where
        the first put each run.
    refine : bool
        Refine speeds and offsets from the data (else use the metadata as given).
    min_match : float
        A run whose train mean correlates less than this with the reference
        run's off the bridge (another track, another direction) is left out.
        If fewer than half the runs match, there is no shared track response
        to cancel (smooth rails, noise only, or runs over different track):
        nothing is cancelled or refined, the residual is the train mean
        itself, and a note says so.
    smooth_ratio : float
        If the train mean's power on the bridge exceeds its power on the
        approach by more than this (median over runs), the rails are taken
        as smooth: nothing to cancel (the residual is the train mean), with a
        note.
    max_frequency_hz : float or None
        Highest frequency of interest, Hz: the bogie channels are low-passed
        there (zero-phase Butterworth, order 6) and the position grid is
        made just fine enough for it (three points per period at the slowest
        speed; taps every grid point if that is coarser than ``tap_m``).
        ``None``: no filter, the grid follows the sampling rate.
    """
    crossings = list(crossings)
    span, wheelbase, notes = _check_cancel(crossings, max_frequency_hz)
    crossings = thread_map(lambda c: _bogie_only(c, max_frequency_hz), crossings)
    v_rep = np.array([float(c.speed_m_s) for c in crossings])
    step, dx = _grid_step(crossings, max_frequency_hz, tap_m)
    bridge = (-margin_m, span + wheelbase + margin_m)
    first_x, last_x = _covered_range(crossings, v_rep, span, bridge)
    lo = first_x + max_offset_m + half_span_m
    hi = last_x - max_offset_m - half_span_m
    if not (lo < bridge[0] and hi > bridge[1]):
        raise ParameterError("the crossings' records do not reach far enough before and after the bridge "
                             "(they need track on both sides for the cancellation)")
    x = np.arange(np.floor(lo / dx) * dx, hi, dx)
    guard = half_span_m + dx
    off_bridge = (x < bridge[0] - guard) | (x > bridge[1] + guard)

    # speeds and offsets are read from the approach only: behind the bridge the bogies still ring from
    # it, alike in every run, which would align runs on the bridge's doing rather than the track's
    approach = x < bridge[0] - guard
    if approach.sum() * dx < 20.0:
        approach = off_bridge
    speeds = v_rep.copy()
    if refine:
        raw, ratio = _smooth_ratio(crossings, v_rep, x, bridge, approach)
        if np.nanmedian(ratio) > smooth_ratio:
            notes.append(f"the bogies' response on the bridge is {np.nanmedian(ratio):.0f}× their response on the "
                         f"approach (median power ratio > {smooth_ratio:g}): smooth rails, no track response to "
                         "cancel; the reported speeds and entry times are used as given and nothing is cancelled")
            return _smooth_campaign(x, raw, v_rep, span, wheelbase, margin_m, half_span_m, tap_m, step, dx,
                                    tuple(notes), max_frequency_hz)
        speeds = _refined_speeds(crossings, v_rep, x, approach, notes)
    means = np.array([train_mean(c, v, c.entry_time_s, x) for c, v in zip(crossings, speeds)])
    ref = int(np.argsort(speeds)[len(speeds) // 2])
    if refine and np.count_nonzero(approach) < 64:
        notes.append(f"the approach holds only {np.count_nonzero(approach)} grid points ({dx:.2f} m apart): "
                     "too few to align the runs on the track")
    if refine:
        offsets, match, ref = _align_runs(crossings, speeds, means, x, approach, dx, ref, max_offset_m, min_match,
                                          notes)
    else:
        offsets, match = np.zeros(len(crossings)), np.full(len(crossings), np.nan)
    used = ~(match < min_match)
    if refine and used.sum() < max(2, int(np.ceil(0.5 * len(crossings)))):
        notes.append(f"only {int(used.sum())} of {len(crossings)} runs share a response off the bridge (correlation "
                     f">= {min_match:g} with run {ref + 1}'s): no shared track to cancel (smooth rails, or runs "
                     "over different track); the reported speeds and entry times are used as given and nothing "
                     "is cancelled")
        means = np.array([train_mean(c, v, c.entry_time_s, x) for c, v in zip(crossings, v_rep)])
        return _smooth_campaign(x, means, v_rep, span, wheelbase, margin_m, half_span_m, tap_m, step, dx,
                                tuple(notes), max_frequency_hz)
    for k in np.flatnonzero(~used):
        notes.append(f"run {k + 1} left out: its response off the bridge correlates only {match[k]:.2f} with "
                     f"run {ref + 1}'s (another track or direction?)")
    if refine and used.sum() >= 1:
        offsets = np.where(used, offsets - np.mean(offsets[used]), 0.0)
        c_entry = [c.entry_time_s + o / v for c, o, v in zip(crossings, offsets, speeds)]
        means = np.array([train_mean(c, v, e, x) for c, v, e in zip(crossings, speeds, c_entry)])

    control, fit, residual, filters, taps = _fit_cancellation(x, bridge, guard, off_bridge, half_span_m, step, dx,
                                                              means, used, ridge, notes)
    return CancelledCampaign(x, residual, means, speeds, speeds / v_rep - 1.0, offsets, match, bridge, control,
                             fit, used, tuple(notes), filters, taps, max_frequency_hz)


def _check_cancel(crossings, max_frequency_hz) -> tuple:
    """Check the crossings of :func:`cancel_track` -> ``(span_m, longest wheelbase_m, notes)``."""
    if len(crossings) < 2:
        raise ParameterError("cross-run cancellation needs at least 2 crossings of the same bridge and track")
    span = float(crossings[0].span_m)
    notes = []
    geo_lengths = []
    for c in crossings:
        chans = _bogie_channels(c)
        if not chans:
            raise ParameterError("a crossing has no bogie acceleration channel with a bogie of the train geometry")
        geo = c.train
        for b in geo.bogies:
            ax = geo.axles_of_bogie(b)
            geo_lengths.append(float(geo.axle_distances_m[ax[-1]] - geo.axle_distances_m[ax[0]]))
    wheelbase = max(geo_lengths) if geo_lengths else 0.0
    if max_frequency_hz is not None and not (np.isfinite(max_frequency_hz) and max_frequency_hz > 0):
        raise ParameterError(f"max_frequency_hz={max_frequency_hz!r} must be a positive frequency in Hz or None")
    spans = {float(c.span_m) for c in crossings}
    if max(spans) - min(spans) > 1e-6 * max(spans):
        raise ParameterError(f"crossings of different spans {sorted(spans)} m: cancel one bridge at a time")
    if max_frequency_hz is not None and any(max_frequency_hz >= 0.4 * c.fs_hz for c in crossings):
        notes.append(f"runs sampled below {max_frequency_hz / 0.4:g} Hz are not low-passed at "
                     f"{max_frequency_hz:g} Hz (their own sampling rate limits them)")
    return span, wheelbase, notes


def _grid_step(crossings, max_frequency_hz, tap_m: float) -> tuple:
    """Position grid: ``(taps every step-th point, grid spacing dx in m)`` for the runs' slowest speeds."""
    fs = np.array([c.fs_hz for c in crossings])
    slowest = np.array([slowest_speed_m_s(c) for c in crossings])
    dx_native = float(np.min(slowest / fs))
    if max_frequency_hz is not None:
        dx_native = max(dx_native, float(np.min(slowest)) / (3.0 * max_frequency_hz))
    if dx_native >= tap_m:
        step, dx = 1, dx_native
    else:
        step = int(np.ceil(tap_m / dx_native))
        dx = tap_m / step
    return step, dx


def _covered_range(crossings, v_rep: np.ndarray, span: float, bridge: tuple) -> tuple:
    """First and last first-axle position (m) of the stretch around the bridge that every run covers.

    Covered means: with at least half its bogie channels; each channel covers its own interval of
    first-axle positions (its bogie's place in the train shifts it).
    """
    probe = np.arange(-2000.0, 2000.0 + span, 0.5)
    enough = np.ones(probe.size, bool)
    for c, v in zip(crossings, v_rep):
        a = np.array([d for _, d in _bogie_channels(c)])
        x_first = _record_start_m(c, v) - a                    # first-axle position at the record's start
        x_last = _record_end_m(c, v) - a
        count = np.sum((probe[None, :] >= x_first[:, None]) & (probe[None, :] <= x_last[:, None]), axis=0)
        enough &= count >= max(1, (a.size + 1) // 2)
    mid = np.flatnonzero(enough & (probe >= bridge[0]) & (probe <= bridge[1]))
    covered = mid.size > 0 and np.all(enough[mid[0]:mid[-1] + 1]) and probe[mid[0]] <= bridge[0] + 0.5 \
        and probe[mid[-1]] >= bridge[1] - 0.5
    if not covered:
        raise ParameterError("the records do not cover the bridge with at least half the bogie channels of every "
                             "run (a record shorter than the train's passage, or an entry time that is off): "
                             "record the whole passage")
    run_lo, run_hi = mid[0], mid[-1]
    while run_lo > 0 and enough[run_lo - 1]:
        run_lo -= 1
    while run_hi < probe.size - 1 and enough[run_hi + 1]:
        run_hi += 1
    return float(probe[run_lo]), float(probe[run_hi])


def _record_start_m(c: Crossing, v: float) -> float:
    """The leading axle's position at the record's first sample, m (at the reported speed ``v``, m/s)."""
    if c.speed_profile is None:
        return (c.t0_s - c.entry_time_s) * v
    return float(_sample_positions_m(c)[0])


def _record_end_m(c: Crossing, v: float) -> float:
    """The leading axle's position at the record's last sample, m (at the reported speed ``v``, m/s)."""
    if c.speed_profile is None:
        return (c.t0_s + (c.n_samples - 1) / c.fs_hz - c.entry_time_s) * v
    return float(_sample_positions_m(c)[-1])


def _smooth_ratio(crossings, v_rep: np.ndarray, x: np.ndarray, bridge: tuple, approach: np.ndarray) -> tuple:
    """Each run's train mean on ``x`` and its power on the bridge over its power on the approach."""
    # is there a track response to cancel?  On smooth rails the bogies' response on the bridge
    # dwarfs what they show on the approach (noise, and the bridge felt through the car bodies)
    raw = np.array([train_mean(c, v, c.entry_time_s, x) for c, v in zip(crossings, v_rep)])
    on = (x >= bridge[0]) & (x <= bridge[1])
    ratio = np.nanmean(raw[:, on] ** 2, axis=1) / np.nanmean(raw[:, approach] ** 2, axis=1)
    return raw, ratio


def _refined_speeds(crossings, v_rep: np.ndarray, x: np.ndarray, approach: np.ndarray, notes: list) -> np.ndarray:
    """Speeds (m/s) refined on the approach (:func:`refine_speed`); notes runs that could not be refined."""
    speeds = v_rep.copy()
    refined = thread_map(lambda c: refine_speed(c, x[approach][::2]), crossings)
    for k, (speeds[k], share) in enumerate(refined):
        if not np.isfinite(share):
            notes.append(f"run {k + 1}: fewer than two instrumented bogies, its speed is not refined")
        elif abs(speeds[k] / v_rep[k] - 1.0) > 0.02 - 1e-3:
            notes.append(f"run {k + 1}: the refined speed lies at the ±2 % limit of the search "
                         "(check the reported speed)")
    return speeds


def _align_runs(crossings, speeds, means, x, approach, dx: float, ref: int, max_offset_m: float,
                min_match: float, notes: list) -> tuple:
    """Offsets (m) that align each run's train mean on the approach with the others' -> ``(offsets, match, ref)``."""
    # two runs each up to max_offset_m off lie up to twice that apart: the first pass, relative to
    # the reference run, searches that far
    reach = 2.0 * max_offset_m
    offsets, match = relative_offsets(means, x, approach, reach, ref)
    if np.sum(match >= min_match) < len(crossings):
        # the reference itself may be the odd one out: take the run that most others match
        for cand in range(len(crossings)):
            if cand == ref:
                continue
            o2, m2 = relative_offsets(means, x, approach, reach, cand)
            if (np.sum(m2 >= min_match), np.nanmean(m2)) > (np.sum(match >= min_match), np.nanmean(match)):
                ref, offsets, match = cand, o2, m2
    # Align again with every run where the first alignment puts it (all in the frame of their mean
    # place), until the corrections settle (a quarter of a grid step; three passes at most).  A run
    # placed against the reference alone can land on a side peak of the correlation (docs/history.md,
    # "Aligning the runs").  The next pass searches ±max_offset_m around where the first put each
    # run, and reads every approach where the run really is.
    first = offsets.copy()
    for _ in range(3):
        centred = offsets - np.mean(offsets[match >= min_match])
        again = np.array([train_mean(c, v, c.entry_time_s + o / v, x) for c, o, v in zip(crossings, centred, speeds)])
        more, match = relative_offsets(again, x, approach, max_offset_m, ref)
        offsets = centred + more
        if np.max(np.abs(more[match >= min_match]), initial=0.0) <= dx / 4:
            break
    # at the search's limit: the last correction, or a first alignment at its limit that no pass moved
    moved = np.abs((offsets - offsets[ref]) - first)
    edge = (np.abs(more) > max_offset_m - 2 * dx) | ((np.abs(first) > reach - 2 * dx) & (moved < dx))
    for k in np.flatnonzero(edge & (match >= min_match)):
        notes.append(f"run {k + 1}: its best alignment lies at the limit of the search ({max_offset_m:g} m "
                     f"around its first place, {reach:g} m from run {ref + 1}'s)")
    return offsets, match, ref


def _fit_cancellation(x, bridge, guard, off_bridge, half_span_m, step, dx, means, used, ridge, notes) -> tuple:
    """Control window, fit mask and cancelling filters of the used runs -> ``(control, fit, residual, filters, taps)``."""
    # the control window: as long as the bridge window, held out of the fit, in the approach if it fits
    control = _control_window(x, bridge, guard, half_span_m)
    if control is None:
        notes.append("no room for a control window: the residual floor is not measured")
    fit = off_bridge.copy()
    if control is not None:
        fit &= (x < control[0] - guard) | (x > control[1] + guard)
    n_half = max(1, int(round(half_span_m / (step * dx))))
    taps = np.arange(-n_half, n_half + 1) * step
    residual = np.full_like(means, np.nan)
    filters = np.zeros((len(means), len(means), taps.size))
    idx = np.flatnonzero(used)
    if idx.size >= 2:
        n_param = (idx.size - 1) * taps.size
        if np.count_nonzero(fit) < 3 * n_param:
            raise ParameterError(f"too little track off the bridge to fit the cancellation ({fit.sum() * dx:.0f} m "
                                 f"for {n_param} filter taps): give longer records before and after the bridge")
        residual[idx], f_used = _cancel(means[idx], fit, taps, ridge)
        filters[np.ix_(idx, idx)] = f_used
    return control, fit, residual, filters, taps
