"""The F and χ² tail probabilities of ishm.distributions: closed forms, and scipy.special as an
independent implementation."""

import math

import numpy as np
import pytest
from scipy.special import chdtrc, fdtrc, fdtri

from ishm.distributions import chi2_sf, f_isf, f_sf

DFN = (1, 2, 2.5, 7, 14, 26, 60.3, 300)
DFD = (1, 3, 9.7, 40, 200, 1234.5, 5000, 40000)
X = (1e-6, 0.01, 0.3, 0.9, 1.0, 1.1, 1.57, 2.2, 5.0, 30.0, 400.0)


def test_the_f_tail_with_two_numerator_degrees_of_freedom_is_its_closed_form():
    # F(2, d): P(F > x) = (1 + 2x/d)^(−d/2)
    for dfd in (1.0, 3.0, 40.0, 1234.5, 40000.0):
        for x in X:
            assert f_sf(2, dfd, x) == pytest.approx(math.exp(-dfd / 2 * math.log1p(2 * x / dfd)), rel=1e-12)


def test_the_chi2_tail_with_even_degrees_of_freedom_is_a_poisson_sum():
    # χ²(2n): P(χ² > x) = e^(−x/2) Σ_{k<n} (x/2)^k / k!
    for n in (1, 2, 5, 30, 300):
        for x in (0.1, 1.0, 2.0 * n, 3.0 * n + 5.0):
            y = x / 2
            expected = math.fsum(math.exp(-y + k * math.log(y) - math.lgamma(k + 1)) for k in range(n))
            assert chi2_sf(2 * n, x) == pytest.approx(expected, rel=1e-11)


def test_the_f_tail_agrees_with_scipy_to_1e_11():
    worst = max(abs(f_sf(a, b, x) - fdtrc(a, b, x)) / fdtrc(a, b, x)
                for a in DFN for b in DFD for x in X if fdtrc(a, b, x) > 1e-290)
    assert worst < 1e-11


def test_the_f_upper_quantile_inverts_the_tail_and_agrees_with_scipy():
    for a in (1, 2, 7, 26, 60.3):
        for b in (3, 9.7, 200, 5000, 40000):
            for p in (1e-6, 0.01, 0.05, 0.5, 0.95):
                x = f_isf(a, b, p)
                assert f_sf(a, b, x) == pytest.approx(p, rel=1e-10)
                assert x == pytest.approx(fdtri(a, b, 1 - p), rel=1e-10)


def test_the_chi2_tail_agrees_with_scipy_to_1e_11():
    worst = max(abs(chi2_sf(df, x) - chdtrc(df, x)) / chdtrc(df, x)
                for df in (1, 2, 3.5, 6, 12, 40, 200, 2000, 20000)
                for x in (0.01, 0.5, 1, 2, 5, 10, 30, 100, 1000, 3000, 25000) if chdtrc(df, x) > 1e-290)
    assert worst < 1e-11


def test_the_tails_at_their_ends_and_outside_their_ranges():
    assert f_sf(3, 10, 0.0) == 1.0 and f_sf(3, 10, -1.0) == 1.0 and f_sf(3, 10, math.inf) == 0.0
    assert chi2_sf(4, 0.0) == 1.0 and chi2_sf(4, math.inf) == 0.0
    for value in (f_sf(0, 10, 1.0), f_sf(3, -1, 1.0), f_sf(3, 10, math.nan), chi2_sf(0, 1.0),
                  f_isf(3, 10, 0.0), f_isf(3, 10, 1.0), f_isf(3, 0, 0.5)):
        assert np.isnan(value)



def test_the_f_tail_far_out_is_its_closed_form():
    # F(2, d) = (1 + 2x/d)^(−d/2) and F(1, 1): P(F > x) = (2/π)·atan(1/√x), from 1e-300 to 1e300
    for x in (1e-300, 1e-20, 1e-16, 1e-12, 1e8, 1e12, 1e16, 1e20, 1e100, 1e300):
        assert f_sf(1, 1, x) == pytest.approx(2 / math.pi * math.atan(1 / math.sqrt(x)), rel=1e-12)
        for dfd in (1.0, 3.0, 40.0, 40000.0):
            expected = math.exp(-dfd / 2 * math.log1p(2 * x / dfd))
            assert f_sf(2, dfd, x) == pytest.approx(expected, rel=1e-12, abs=1e-300)
    assert f_sf(3, 10, 1.7e308) == pytest.approx(0.0, abs=1e-300)


def test_the_f_upper_quantile_far_out_is_its_closed_form_and_beyond_the_range_an_error():
    # F(2, d): x = d/2·((1/p)^(2/d) − 1); near p = 1 the tail's own rounding limits the quantile
    for p in (1e-200, 1e-12, 1e-6, 0.05, 0.5, 1 - 1e-6):
        for dfd in (3.0, 40.0, 40000.0):
            expected = dfd / 2 * math.expm1(-2 / dfd * math.log(p))
            assert f_isf(2, dfd, p) == pytest.approx(expected, rel=1e-9)
    with pytest.raises(ArithmeticError, match="above the floating-point range"):
        f_isf(2, 1, 1e-300)
    with pytest.raises(ArithmeticError, match="below the floating-point range"):
        f_isf(0.05, 3, 1 - 1e-9)


def test_the_chi2_tail_far_out_is_its_closed_form():
    # χ²(2): P(χ² > x) = e^(−x/2), down to the smallest normal numbers
    for x in (1e-300, 1e-3, 1.0, 100.0, 1400.0):
        assert chi2_sf(2, x) == pytest.approx(math.exp(-x / 2), rel=1e-12)
