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
   the model's residual is compared with the data's residual.

The quasi-static deflection is in the model (the forces' static response)
and cancels in both, like everything fixed in position.  For every
candidate the share of the residual power on the bridge that the best T(f)
leaves unexplained is the misfit; the frequency and damping with the least
misfit are the estimate.  The train's mass on the bridge is not in the model
(moving forces), so the estimate is an effective *loaded* frequency.
Frequencies in Hz, lengths in m, speeds in m/s, times in s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.signal import lfilter

from ishm.crossrun import golden_min
from ishm.errors import ParameterError

__all__ = ["BridgeFit", "fit_bridge"]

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
    second_unexplained : float
        The least misfit of candidates more than 10 % away from the estimate.
    jackknife_hz : ndarray
        The estimate with each run's residual left out of the fit in turn.
    fit_length_m : float
        Length of track per run over which the residuals are fitted, m.
    n_parameters : int
        Real parameters fitted per candidate (the transmissibility's knots).
    dof : float
        Effective number of independent samples in what the best fit leaves
        (:func:`_effective_samples`, summed over runs).
    shift_m : float
        Fitted place of the bridge's first support in the campaign frame, m.
    at_edge : bool
        The least misfit (with all runs, or with one left out) lies at the
        first or last frequency searched: no minimum inside the band.
    grid_step : float
        Step of the frequency grid in log f.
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
    def __init__(self, cc, crossings, span_m: float, band_hz: tuple, n_knots: int, max_shift_m: float = 0.0):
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
        self.nfft = int(2 ** np.ceil(np.log2(self.n_x + 2 * h + 8)))
        self.fit = slice(i0 - lo, i1 - lo + 1)
        self.span = float(span_m)
        self.dx = dx
        kap = np.fft.rfftfreq(self.nfft, dx)                       # cycles per m
        phase = np.exp(2j * np.pi * kap[None, :] * cc.taps[:, None] * dx)
        mix = np.eye(n)[:, :, None] - np.einsum("klt,tq->klq", cc.filters[np.ix_(runs, runs)], phase)
        log_knots = np.linspace(np.log(band_hz[0] / 2.0), np.log(band_hz[1] * 1.5), n_knots)
        self.speeds = cc.speed_m_s[runs]
        # G[k, j, l, q]: residual of run k at wavenumber q from knot j of T acting on run l's contact input
        basis = np.array([-(2 * np.pi * v * kap) ** 2 * _hats(log_knots, v * kap) for v in self.speeds])
        G = np.einsum("klq,ljq->kjlq", mix, basis)
        # as (q, k·j, l): one batched product per wavenumber with the runs' contact spectra
        self.G_t = np.ascontiguousarray(G.transpose(3, 0, 1, 2).reshape(kap.size, n * log_knots.size, n))
        self.n_knots = log_knots.size
        self.data2 = np.nan_to_num(cc.residual[runs][:, lo:hi][:, self.fit])     # (n_run, n_fit)
        self.run_power = np.sum(self.data2 ** 2, axis=1)
        self.n_fit = self.data2.shape[1]
        self.power = float(self.run_power.sum())
        # per run, fixed: the axles' positions on a time grid of step dx/v (for the modal load) and
        # where each instrumented bogie's axles are when its first axle is at each x of xs
        self.geometry = []
        for k in runs:
            c = crossings[k]
            v = float(cc.speed_m_s[k])
            entry = c.entry_time_s + float(cc.offset_m[k]) / v
            d = c.train.axle_distances_m
            bogie_axles = [c.train.axles_of_bogie(int(ch.index)) for ch in c.channels
                           if ch.body == "bogie" and ch.quantity == "acceleration" and ch.index is not None]
            bogie_axles = [a for a in bogie_axles if a.size]
            dt = dx / v
            t0 = entry + (self.xs[0] - 5.0) / v
            nt = int(np.ceil((d[-1] + span_m + self.xs[-1] - self.xs[0] + 10.0) / dx)) + 2
            xa = v * (t0 + dt * np.arange(nt) - entry)[:, None] - d[None, :]      # (nt, n_axles)
            m = max(a.size for a in bogie_axles)
            rel = np.full((len(bogie_axles), m), np.nan)                           # axle offsets in bogie
            first = np.zeros(len(bogie_axles))
            for b, axles in enumerate(bogie_axles):
                rel[b, :axles.size] = d[axles] - d[axles[0]]
                first[b] = d[axles[0]]
            pos = (entry + (first + self.xs[0]) / v - t0) / dt                     # fractional time index
            j0 = np.floor(pos).astype(int)
            idx = j0[:, None] + np.arange(self.n_x)[None, :]
            xb = self.xs[None, None, :] - rel[:, :, None]                            # (n_bogie, m, n_x)
            self.geometry.append((dt, xa, idx, pos - j0, xb, np.sum(~np.isnan(rel), axis=1)))
        self.set_shift(0.0)

    def set_shift(self, shift_m: float) -> None:
        """Put the model's bridge at [shift_m, shift_m + span] in the campaign frame (m).

        The frame's origin is the mean of the runs' reported bridge positions; its error, common
        to all runs, is not seen by the cross-run alignment and is fitted here instead.
        """
        self.shift_m = float(shift_m)
        L = self.span

        def shape(x):
            with np.errstate(invalid="ignore"):
                return np.where((x >= 0) & (x <= L), np.sin(np.pi * np.nan_to_num(x) / L), 0.0)

        from scipy.sparse import csr_matrix

        self.runs = []
        rows = np.arange(self.n_x)
        for dt, xa, idx, frac, xb, n_axles in self.geometry:
            p = shape(xa - shift_m).sum(axis=1)                                      # modal load, unit forces
            phi = shape(xb - shift_m).sum(axis=1) / n_axles[:, None]                  # mean over each bogie's axles
            n_b = phi.shape[0]
            w0, w1 = (1 - frac)[:, None] * phi / n_b, frac[:, None] * phi / n_b
            # the train mean of the contact displacement as one sparse map from q on the time grid
            sampler = csr_matrix((np.concatenate([w0.ravel(), w1.ravel()]),
                                  (np.tile(rows, 2 * n_b), np.concatenate([idx.ravel(), (idx + 1).ravel()]))),
                                 shape=(self.n_x, p.size))
            self.runs.append((dt, p, sampler))

    def contact(self, f_hz: float, zeta: float) -> np.ndarray:
        """Train-mean contact displacement per run for a unit modal mass, on ``xs``.

        The modal equation q'' + 2ζωq' + ω²q = p(t) is stepped by its exact
        impulse-invariant recursion (poles exp(s·dt), so the frequency and
        damping are exact; the grid gives at least nine steps per period at
        the band's top, and the recursion's small input delay is a smooth
        phase that the fitted T(f) absorbs).
        """
        w = 2 * np.pi * f_hz
        wd = w * np.sqrt(1.0 - zeta * zeta)
        out = np.zeros((len(self.runs), self.n_x))
        for i, (dt, p, sampler) in enumerate(self.runs):
            r = np.exp(-zeta * w * dt)
            b = [0.0, dt * r * np.sin(wd * dt) / wd]
            a = [1.0, -2.0 * r * np.cos(wd * dt), r * r]
            out[i] = sampler @ lfilter(b, a, p)
        return out

    def misfits(self, f_hz: float, zeta: float, residual: bool = False) -> np.ndarray:
        """Unexplained share of the residual power for the candidate: [all runs, run 1 left out, …].

        With ``residual``: what the candidate fitted to all runs leaves of each run's data instead.
        """
        om = np.fft.rfft(self.contact(f_hz, zeta), self.nfft, axis=1)           # (run l, q)
        n_run = om.shape[0]
        E = np.matmul(self.G_t, om.T[:, :, None])[..., 0]                      # (q, k·j)
        E = E.reshape(-1, n_run, self.n_knots).transpose(2, 1, 0)              # (j, k, q)
        cols = np.fft.irfft(np.concatenate([E, 1j * E]), self.nfft, axis=2)[:, :, :self.n_x][:, :, self.fit]
        # per-run normal equations: the fit with a run left out is the total minus that run's share
        per_run = np.ascontiguousarray(cols.transpose(1, 0, 2))                # (run, col, sample)
        gram = np.matmul(per_run, per_run.transpose(0, 2, 1))                  # (run, col, col)
        rhs = np.matmul(per_run, self.data2[:, :, None])[..., 0]               # (run, col)
        A = gram.sum(0)[None] - np.concatenate([np.zeros_like(gram[:1]), gram])
        b = rhs.sum(0)[None] - np.concatenate([np.zeros_like(rhs[:1]), rhs])
        yy = self.power - np.concatenate([[0.0], self.run_power])
        A = A + (1e-10 * np.trace(A, axis1=1, axis2=2) / A.shape[1])[:, None, None] * np.eye(A.shape[1])[None]
        coef = np.linalg.solve(A, b[..., None])[..., 0]
        if residual:
            return self.data2 - np.einsum("c,kci->ki", coef[0], per_run)
        explained = np.sum(coef * b, axis=1)
        return np.maximum(yy - explained, 0.0) / yy


def fit_bridge(cc, crossings, span_m: float, band_hz: tuple, *, n_knots: int = 6, step: float = 0.015,
               damping=DAMPING_GRID, rel_tol: float = 2e-4, max_shift_m: float = 4.0,
               shift_step_m: float = 1.0) -> BridgeFit:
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
    """
    if cc.filters is None or np.count_nonzero(cc.used) < 2:
        raise ParameterError("the bridge fit needs a cross-run cancellation of at least 2 runs")
    model = _Model(cc, crossings, span_m, band_hz, n_knots, max_shift_m)
    if model.power <= 0:
        raise ParameterError("the cross-run residual is zero on the bridge: nothing to fit")
    grid = np.exp(np.arange(np.log(band_hz[0]), np.log(band_hz[1]) + 1e-12, np.log1p(step)))
    zeta = float(np.median(damping))

    def profile(z, g=grid):
        return np.array([model.misfits(f, z) for f in g])              # (n_grid, 1 + n_run)

    # the profile at a middle damping ratio; at its optimum the bridge's place in the campaign frame
    # (the error all runs share) is fitted and the profile redone there; then the damping at the
    # optimum, and the profile (which the jackknife and the distinctness test use) once more if it
    # changed
    prof = profile(zeta)
    i = int(np.argmin(prof[:, 0]))
    shifts = np.arange(-max_shift_m, max_shift_m + 1e-9, shift_step_m) if max_shift_m > 0 else np.zeros(1)
    if shifts.size > 1:
        def at_shift(sh):
            model.set_shift(sh)
            return model.misfits(grid[i], zeta)[0]

        j = int(np.argmin([at_shift(sh) for sh in shifts]))
        sh, _ = golden_min(at_shift, shifts[max(j - 1, 0)], shifts[min(j + 1, shifts.size - 1)], 0.05)
        model.set_shift(sh)
        prof = profile(zeta)
        i = int(np.argmin(prof[:, 0]))
    trial = {z: model.misfits(grid[i], z)[0] for z in damping}
    best_zeta = min(trial, key=trial.get)
    if best_zeta != zeta:
        zeta = best_zeta
        prof = profile(zeta)
        i = int(np.argmin(prof[:, 0]))
    f_hat, best = golden_min(lambda f: model.misfits(f, zeta)[0], grid[max(i - 1, 0)],
                          grid[min(i + 1, grid.size - 1)], rel_tol * grid[i])
    far = np.abs(np.log(grid / f_hat)) > np.log(1.1)
    second = float(prof[far, 0].min()) if far.any() else float("nan")
    # jackknife: the global best of the misfit with each run left out, refined by a parabola in log f
    jack = np.array([_parabolic_min(grid, prof[:, 1 + k]) for k in range(len(model.runs))])
    ends = {0, grid.size - 1}
    at_edge = i in ends or any(int(np.argmin(prof[:, 1 + k])) in ends for k in range(len(model.runs)))
    # the noise's degrees of freedom: the effective sample count of what the best fit leaves
    dof = float(sum(_effective_samples(r) for r in model.misfits(f_hat, zeta, residual=True)))
    return BridgeFit(float(f_hat), float(zeta), float(best), second, grid, prof[:, 0], jack,
                     model.n_fit * model.dx, 2 * n_knots, dof, model.speeds.copy(), model.shift_m,
                     bool(at_edge), float(np.log1p(step)))


def _parabolic_min(grid: np.ndarray, y: np.ndarray) -> float:
    """Location of the least value of ``y`` on the log-spaced ``grid``, refined by a parabola."""
    i = int(np.argmin(y))
    if 0 < i < grid.size - 1:
        y0, y1, y2 = y[i - 1], y[i], y[i + 1]
        den = y0 - 2 * y1 + y2
        if den > 0:
            shift = 0.5 * (y0 - y2) / den
            return float(np.exp(np.log(grid[i]) + shift * (np.log(grid[i + 1]) - np.log(grid[i]))))
    return float(grid[i])
