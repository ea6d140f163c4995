"""Tail probabilities of the F and χ² distributions, for the analysis's significance tests.

The survival functions are the regularized incomplete beta and gamma functions, evaluated by
their power series and continued fractions (modified Lentz); the F distribution's upper quantile
is found by bisection of its survival function.  Scalars in, float out.  The tests
(tests/test_distributions.py) hold them within 1e-11 relative of scipy.special's for 1 to 4·10⁴
degrees of freedom, and of closed forms for arguments from 1e-300 to 1e300.  They are computed
here because importing scipy.special is a large share of a command-line identification's time
(docs/history.md).
"""

from __future__ import annotations

import math

__all__ = ["chi2_sf", "f_isf", "f_sf"]

#: Terms of a series or continued fraction before it is declared not to converge.
_MAX_TERMS = 100_000
#: The relative change of a series or continued fraction at which it has converged.
_EPS = 1e-16
#: What the continued fractions' denominators are raised to when they vanish (modified Lentz).
_TINY = 1e-300
_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)
#: Bisection steps of :func:`f_isf` at the most (each halves the bracket's logarithm).
_MAX_BISECTIONS = 400


def f_sf(dfn: float, dfd: float, x: float) -> float:
    """P(F > x) for F with ``dfn`` and ``dfd`` degrees of freedom (either may be fractional): 1 for
    x ≤ 0, 0 for x = inf; nan for degrees of freedom that are not positive or an argument that is nan."""
    if not (dfn > 0 and dfd > 0) or math.isnan(x):
        return float("nan")
    if x <= 0:
        return 1.0
    ratio = dfn * x / dfd                        # y = 1/(1 + ratio), 1 − y = ratio/(1 + ratio)
    if ratio <= 1.0:
        y, y_rest = 1.0 / (1.0 + ratio), ratio / (1.0 + ratio)
    else:
        inverse = dfd / (dfn * x)
        y, y_rest = inverse / (1.0 + inverse), 1.0 / (1.0 + inverse)
    return _betainc(0.5 * dfd, 0.5 * dfn, y, y_rest)


def f_isf(dfn: float, dfd: float, p: float) -> float:
    """The x with P(F > x) = ``p`` for F with ``dfn`` and ``dfd`` degrees of freedom, 0 < p < 1;
    nan outside those ranges.  Raises ArithmeticError where the x is beyond the floating-point range."""
    if not (dfn > 0 and dfd > 0 and 0.0 < p < 1.0):
        return float("nan")
    lo, hi = 1.0, 1.0
    while f_sf(dfn, dfd, lo) < p:                # P(F > x) falls with x: bracket the root within 3 decades
        lo, hi = lo * 1e-3, lo
        if lo == 0.0:
            raise ArithmeticError(f"the F({dfn}, {dfd}) quantile with tail {p} is below the floating-point range")
    while f_sf(dfn, dfd, hi) > p:
        lo, hi = hi, hi * 1e3
        if math.isinf(hi):
            raise ArithmeticError(f"the F({dfn}, {dfd}) quantile with tail {p} is above the floating-point range")
    for _ in range(_MAX_BISECTIONS):
        mid = lo * math.sqrt(hi / lo)                # the bracket may span decades: halve it in log x
        if not lo < mid < hi or hi - lo <= 1e-14 * hi:
            break
        if f_sf(dfn, dfd, mid) > p:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def chi2_sf(df: float, x: float) -> float:
    """P(χ² > x) for χ² with ``df`` degrees of freedom (may be fractional): 1 for x ≤ 0, 0 for
    x = inf; nan for degrees of freedom that are not positive or an argument that is nan."""
    if not df > 0 or math.isnan(x):
        return float("nan")
    if x <= 0:
        return 1.0
    if math.isinf(x):
        return 0.0
    a, y = 0.5 * df, 0.5 * x
    if y < a + 1.0:
        return 1.0 - _gamma_series(a, y)
    return _gamma_fraction(a, y)


def _stirling_rest(z: float) -> float:
    """ln Γ(z) − ((z − ½)·ln z − z + ½·ln 2π), z > 0: small, so that it adds no rounding of ln Γ's size."""
    if z < 10.0:
        return math.lgamma(z) - ((z - 0.5) * math.log(z) - z + _HALF_LOG_2PI)
    w = 1.0 / (z * z)
    return (1.0 / 12.0 - w * (1.0 / 360.0 - w * (1.0 / 1260.0 - w * (1.0 / 1680.0 - w / 1188.0)))) / z


def _log_ratio(x: float, x_over_share_minus_one: float, share: float) -> float:
    """ln(x/share) for x, share > 0, given also x/share − 1 (computed without cancellation): its
    log1p near 1, where that is the accurate form, and the difference of logarithms elsewhere."""
    if abs(x_over_share_minus_one) < 0.5:
        return math.log1p(x_over_share_minus_one)
    return math.log(x) - math.log(share)


def _log_beta_front(a: float, b: float, x: float, x_rest: float) -> float:
    """ln(x^a·(1 − x)^b / B(a, b)), ``x_rest`` = 1 − x, both > 0: with the ln Γ's as Stirling's
    series and its small remainder, so that many degrees of freedom add no rounding of their size."""
    n = a + b
    return (a * _log_ratio(x, (x * b - x_rest * a) / a, a / n) + b * _log_ratio(x_rest, (x_rest * a - x * b) / b, b / n)
            + 0.5 * math.log(a * b / n) - _HALF_LOG_2PI + _stirling_rest(n) - _stirling_rest(a) - _stirling_rest(b))


def _betainc(a: float, b: float, x: float, x_rest: float) -> float:
    """The regularized incomplete beta function I_x(a, b), a, b > 0, 0 ≤ x ≤ 1, ``x_rest`` = 1 − x
    (given, as it is the more accurate of the two where x is near 1)."""
    if x <= 0.0:
        return 0.0
    if x_rest <= 0.0:
        return 1.0
    log_front = _log_beta_front(a, b, x, x_rest)
    if x < (a + 1.0) / (a + b + 2.0):
        return math.exp(log_front) * _beta_fraction(a, b, x) / a
    return 1.0 - math.exp(log_front) * _beta_fraction(b, a, x_rest) / b


def _beta_fraction(a: float, b: float, x: float) -> float:
    """The continued fraction of I_x(a, b) (it converges fast for x < (a + 1)/(a + b + 2))."""
    c, d = 1.0, 1.0 - (a + b) * x / (a + 1.0)
    d = 1.0 / (d if abs(d) > _TINY else _TINY)
    result = d
    for m in range(1, _MAX_TERMS):
        for numerator in (m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m)),
                          -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1))):
            d = 1.0 + numerator * d
            d = 1.0 / (d if abs(d) > _TINY else _TINY)
            c = 1.0 + numerator / c
            c = c if abs(c) > _TINY else _TINY
            result *= c * d
        if abs(c * d - 1.0) < _EPS:
            return result
    raise ArithmeticError(f"the incomplete beta function's continued fraction did not converge (a={a}, b={b}, x={x})")


def _log_gamma_front(a: float, y: float) -> float:
    """ln(y^a·e^(−y) / Γ(a)), y > 0, with ln Γ(a) as Stirling's series and its small remainder."""
    return (a * _log_ratio(y, (y - a) / a, a) - (y - a) + 0.5 * math.log(a) - _HALF_LOG_2PI - _stirling_rest(a))


def _gamma_series(a: float, y: float) -> float:
    """The regularized lower incomplete gamma function P(a, y) by its power series (y < a + 1)."""
    term = total = 1.0 / a
    for n in range(1, _MAX_TERMS):
        term *= y / (a + n)
        total += term
        if abs(term) < abs(total) * _EPS:
            return total * math.exp(_log_gamma_front(a, y))
    raise ArithmeticError(f"the incomplete gamma function's series did not converge (a={a}, y={y})")


def _gamma_fraction(a: float, y: float) -> float:
    """The regularized upper incomplete gamma function Q(a, y) by its continued fraction (y ≥ a + 1)."""
    b = y + 1.0 - a
    c, d = 1.0 / _TINY, 1.0 / b
    result = d
    for n in range(1, _MAX_TERMS):
        numerator = -n * (n - a)
        b += 2.0
        d = numerator * d + b
        d = 1.0 / (d if abs(d) > _TINY else _TINY)
        c = b + numerator / c
        c = c if abs(c) > _TINY else _TINY
        result *= c * d
        if abs(c * d - 1.0) < _EPS:
            return result * math.exp(_log_gamma_front(a, y))
    raise ArithmeticError(f"the incomplete gamma function's continued fraction did not converge (a={a}, y={y})")
