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

from ishm.distributions import f_sf
from ishm.errors import ParameterError

__all__ = ["MAX_EVALUATIONS", "golden_min", "bounded_min", "parabolic_min", "fast_length", "pow2_at_least", "shifted",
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


#: Brent's relative tolerance: the square root of the double's machine epsilon.
_SQRT_EPS = float(np.sqrt(2.2e-16))
#: The golden section's smaller share, (3 − √5)/2.
_GOLDEN = 0.5 * (3.0 - np.sqrt(5.0))
#: The most evaluations :func:`bounded_min` makes (scipy's bound too); Brent's method needs about
#: (log₂((b − a)/tol))² at worst, a few dozen for the bridge fit's searches.
MAX_EVALUATIONS = 500


def bounded_min(fun, a: float, b: float, tol: float) -> tuple:
    """The least value of ``fun`` in its valley on [a, b], located to ``tol``: (x, fun(x)).

    Brent's method (R. P. Brent, *Algorithms for Minimization without Derivatives*, 1973, ch. 5):
    a step to the vertex of the parabola through the three best points where that parabola is
    trusted, a golden section of the larger part of the bracket where not.  It stops when the
    bracket around the best point is within 2·(√ε·|x| + ``tol``/3) of it, as scipy's bounded
    ``minimize_scalar`` does with ``xatol=tol``.  A local minimum: the callers bracket one valley.
    ``tol`` is in the unit of x (m for a place, Hz for a frequency).

    Raises
    ------
    ParameterError
        For bounds that are not finite with a <= b, or a ``tol`` that is not finite and positive.
    ArithmeticError
        If :data:`MAX_EVALUATIONS` evaluations do not locate the minimum (not met on a bracket of
        finite width and a positive ``tol``).
    """
    if not (np.isfinite(a) and np.isfinite(b) and a <= b and np.isfinite(tol) and tol > 0):
        raise ParameterError(f"bounded_min needs finite bounds a <= b and a positive tolerance, not a={a!r}, "
                             f"b={b!r}, tol={tol!r}")
    x = w = v = a + _GOLDEN * (b - a)
    fx = fw = fv = fun(x)
    step = last_step = 0.0                    # this step and the one before it
    for _ in range(MAX_EVALUATIONS - 1):         # the first evaluation made above
        middle = 0.5 * (a + b)
        tol1 = _SQRT_EPS * abs(x) + tol / 3.0
        if abs(x - middle) <= 2.0 * tol1 - 0.5 * (b - a):
            return float(x), float(fx)
        parabolic = None
        if abs(last_step) > tol1:
            parabolic = _parabola_step(x, w, v, fx, fw, fv, a, b, last_step)
            last_step = step
        if parabolic is not None:
            step = parabolic
            if (x + step) - a < 2.0 * tol1 or b - (x + step) < 2.0 * tol1:   # no nearer an end than 2·tol1
                step = tol1 if middle >= x else -tol1
        else:                                     # golden section of the larger part
            last_step = (a if x >= middle else b) - x
            step = _GOLDEN * last_step
        u = x + (step if abs(step) >= tol1 else (tol1 if step >= 0 else -tol1))
        fu = fun(u)
        a, b, (x, fx), (w, fw), (v, fv) = _brent_update(a, b, (x, fx), (w, fw), (v, fv), (u, fu))
    raise ArithmeticError(f"bounded_min did not locate the minimum to {tol!r} in {MAX_EVALUATIONS} evaluations "
                          f"(bracket [{a!r}, {b!r}] left)")


def _parabola_step(x, w, v, fx, fw, fv, a, b, last_step):
    """The step from ``x`` to the vertex of the parabola through (x, fx), (w, fw), (v, fv), or None
    where it is not trusted: outside the bracket [a, b], or longer than half ``last_step`` (the
    step before the last one)."""
    r = (x - w) * (fx - fv)
    q = (x - v) * (fx - fw)
    p = (x - v) * q - (x - w) * r
    q = 2.0 * (q - r)
    if q > 0.0:
        p = -p
    q = abs(q)
    if abs(p) < abs(0.5 * q * last_step) and q * (a - x) < p < q * (b - x):
        return p / q
    return None


def _brent_update(a, b, best, second, third, new):
    """The bracket and the three best points (x, f(x)) after the point ``new``: the best, the
    second best and the one before it."""
    (x, fx), (w, fw), (u, fu) = best, second, new
    if fu <= fx:
        a, b = (x, b) if u >= x else (a, x)
        return a, b, new, best, second
    a, b = (u, b) if u < x else (a, u)
    if fu <= fw or w == x:
        return a, b, best, new, second
    if fu <= third[1] or third[0] == x or third[0] == w:
        return a, b, best, second, new
    return a, b, best, second, third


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
    return float(f_sf(n_differ, dof - n_parameters, F))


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
