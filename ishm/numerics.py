"""Small numerical helpers shared by the analysis modules.

One-dimensional minimisation (golden section, Brent's bounded method), the
minimum of a sampled curve refined by a parabola, FFT lengths, shifting rows
by whole samples, piecewise-linear hat functions, the effective sample count
of a correlated series and the F test between two least-squares fits.  Pure
functions of arrays; no units of their own (each caller's are documented
where it calls them).
"""

from __future__ import annotations

import numpy as np
from scipy.special import fdtrc

__all__ = ["golden_min", "bounded_min", "parabolic_min", "fast_length", "pow2_at_least", "shifted",
           "hat_functions", "effective_samples", "better_fit_p_value", "jackknife_pick"]


def golden_min(fun, a: float, b: float, tol: float) -> tuple:
    """Golden-section search for the least value of ``fun`` on [a, b] to ``tol``: (x, fun(x)).

    A local minimum: [a, b] should bracket one valley.  ``tol`` is in the unit of x.
    """
    g = (np.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = b - g * (b - a), a + g * (b - a)
    f1, f2 = fun(x1), fun(x2)
    while b - a > tol:
        if f1 <= f2:
            b, x2, f2 = x2, x1, f1
            x1 = b - g * (b - a)
            f1 = fun(x1)
        else:
            a, x1, f1 = x1, x2, f2
            x2 = a + g * (b - a)
            f2 = fun(x2)
    return (x1, f1) if f1 <= f2 else (x2, f2)


def bounded_min(fun, a: float, b: float, tol: float) -> tuple:
    """The least value of ``fun`` in its valley on [a, b], located to ``tol``: (x, fun(x)).

    Brent's bounded method (parabolic steps where the function is smooth, golden sections where
    not; :func:`scipy.optimize.minimize_scalar`).  A local minimum: the callers bracket one valley.
    ``tol`` is in the unit of x (m for a place, Hz for a frequency).
    """
    from scipy.optimize import minimize_scalar

    res = minimize_scalar(fun, bounds=(a, b), method="bounded", options={"xatol": tol})
    return float(res.x), float(res.fun)


def parabolic_min(grid: np.ndarray, y: np.ndarray, i: int | None = None) -> float:
    """Location of the least value of ``y`` (or of its minimum at index ``i``) on the log-spaced
    ``grid``, refined by a parabola in log(grid) through it and its two neighbours.

    At either end of the grid, or where the three points are not convex, the grid point itself.
    """
    i = int(np.argmin(y)) if i is None else int(i)
    if 0 < i < grid.size - 1:
        y0, y1, y2 = y[i - 1], y[i], y[i + 1]
        den = y0 - 2 * y1 + y2
        if den > 0:
            shift = 0.5 * (y0 - y2) / den
            return float(np.exp(np.log(grid[i]) + shift * (np.log(grid[i + 1]) - np.log(grid[i]))))
    return float(grid[i])


def fast_length(n: int) -> int:
    """The least 5-smooth number (2^a·3^b·5^c) ≥ n: an FFT length the FFT handles fast."""
    best = 1 << (n - 1).bit_length()
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            m = p35 * (1 << max(0, (-(-n // p35) - 1).bit_length()))    # times the least power of 2 that reaches n
            best = min(best, m)
            p35 *= 3
        p5 *= 5
    return best


def pow2_at_least(n: int) -> int:
    """The least power of two ≥ n, for n ≥ 1."""
    return 1 << max(0, int(n - 1).bit_length())


def shifted(x: np.ndarray, n: int, fill: float = np.nan) -> np.ndarray:
    """x[..., i + n] at i along the last axis (``fill`` beyond the ends); ``n`` in samples."""
    out = np.full_like(x, fill)
    m = x.shape[-1]
    if n >= 0:
        out[..., :m - n] = x[..., n:]
    else:
        out[..., -n:] = x[..., :m + n]
    return out


def hat_functions(log_knots: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Piecewise-linear hat functions in log f on the knots ``log_knots`` (ascending, in log of f's
    unit), constant beyond the end knots: shape (n_knots, f.size), a partition of unity."""
    t = np.clip(np.log(np.maximum(f, 1e-9)), log_knots[0], log_knots[-1])
    j = np.clip(np.searchsorted(log_knots, t) - 1, 0, log_knots.size - 2)
    a = (t - log_knots[j]) / (log_knots[j + 1] - log_knots[j])
    out = np.zeros((log_knots.size, f.size))
    cols = np.arange(f.size)
    out[j, cols] += 1.0 - a
    out[j + 1, cols] += a
    return out


def effective_samples(y: np.ndarray) -> float:
    """Effective number of independent samples of a correlated series for its sum of squares.

    n / (1 + 2·Σ ρ(τ)²), ρ the sample autocorrelation, summed over lags up to
    twice the first lag where ρ ≤ 0 (at most n/4): beyond it the sample
    autocorrelation is noise, whose squares (≈ 1/n each) would bias the sum.
    1.0 for fewer than 8 samples or a constant series.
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


def jackknife_pick(y: np.ndarray, i: int, n_parameters: int, dof: float, level: float = 0.05) -> int:
    """Index of the minimum of a leave-one-out misfit ``y`` that the jackknife takes.

    The local minimum reached downhill from ``i`` (the estimate with every run), unless the
    global minimum elsewhere explains significantly more (F test at ``level``, the two differing
    in one parameter, each with ``n_parameters``, ``dof`` effective samples): the runs left, if
    they cannot tell two minima apart, are no evidence against the one all runs chose.  The argmin
    of a misfit with near-equal minima is not a smooth statistic, and the jackknife assumes one.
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
    return g if better_fit_p_value(y[j], y[g], 1, n_parameters, dof) <= level else j
