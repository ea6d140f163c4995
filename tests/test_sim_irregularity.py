"""Tests of sim.irregularity: track PSDs, profile generation, spline evaluation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.irregularity import (
    PSD_NAMES,
    TrackProfile,
    band_variance,
    fra_vertical_psd,
    generate_profile,
    german_vertical_psd,
    profile_psd,
    psd_function,
)

TWO_PI = 2.0 * math.pi


# ---------------------------------------------------------------------------
# PSD formulas
# ---------------------------------------------------------------------------


def test_german_low_hand_values():
    # At omega = Omega_c = 0.8246: S = A_v / (2 (Omega_c² + Omega_r²))
    #   = 4.032e-7 / (2 * (0.67996516 + 0.00042436)) = 2.963009e-7 m²/(rad/m).
    # At omega = 0: S = A_v / Omega_r² = 4.032e-7 / 0.00042436 = 9.501367e-4.
    # Tolerance: rel 1e-6 (hand values rounded to 7 digits).
    assert german_vertical_psd(0.8246, "low") == pytest.approx(2.963009e-7, rel=1e-6)
    assert german_vertical_psd(0.0, "low") == pytest.approx(9.501367e-4, rel=1e-6)
    # At lambda = 10 m (omega = 0.6283185 rad/m):
    #   4.032e-7 * 0.67996516 / ((0.39478418 + 0.00042436) * (0.39478418 + 0.67996516))
    #   = 2.741620e-7 / (0.39520854 * 1.07474934) = 6.454665e-7.  rel 1e-6 as above.
    assert german_vertical_psd(TWO_PI / 10.0) == pytest.approx(6.454665e-7, rel=1e-6)


def test_german_high_is_scaled_low():
    # Same shape, A_v ratio 1.080e-6 / 4.032e-7 = 2.6785714; rel 1e-12 (float rounding).
    w = np.geomspace(0.01, 10.0, 17)
    ratio = german_vertical_psd(w, "high") / german_vertical_psd(w, "low")
    np.testing.assert_allclose(ratio, 1.080e-6 / 4.032e-7, rtol=1e-12)


def test_fra_hand_values_and_units():
    # FRA class 6 at omega = Omega_c = 0.8245 rad/m:
    #   S = 0.25 * 0.0339 cm²·rad/m / (2 * 0.8245²) = 8.475e-3 / 1.3596005 cm²/(rad/m)
    #     = 6.233449e-3 cm²/(rad/m) = 6.233449e-7 m²/(rad/m) (1 cm² = 1e-4 m²).
    # Tolerance: rel 1e-6 (7-digit hand value).
    assert fra_vertical_psd(0.8245, 6) == pytest.approx(6.233449e-7, rel=1e-6)
    # Class 1 at omega = 0.1 rad/m:
    #   0.25 * 1.2107e-4 * 0.67980025 / (0.01 * (0.01 + 0.67980025))
    #   = 2.0575854e-5 / 6.8980025e-3 = 2.982871e-3 m²/(rad/m); rel 1e-6.
    assert fra_vertical_psd(0.1, 1) == pytest.approx(2.982871e-3, rel=1e-6)
    # Diverges at omega = 0 (1/omega²): inf, without a warning.
    assert np.isinf(fra_vertical_psd(0.0, 3))


def test_fra_classes_ordered():
    # Class 1 is the roughest, class 6 the smoothest: strictly decreasing PSD (exact).
    w = np.array([0.05, 0.5, 5.0])
    values = np.array([fra_vertical_psd(w, c) for c in range(1, 7)])
    assert np.all(np.diff(values, axis=0) < 0)


def test_registry_names_and_identity():
    # Registry functions equal the parametrised formulas exactly (same code path).
    w = np.geomspace(0.05, 6.0, 9)
    assert set(PSD_NAMES) == {"german-low", "german-high"} | {f"fra-{c}" for c in range(1, 7)}
    np.testing.assert_array_equal(psd_function("german-high")(w), german_vertical_psd(w, "high"))
    np.testing.assert_array_equal(psd_function("FRA-4 ")(w), fra_vertical_psd(w, 4))
    assert psd_function("fra-2").__name__ == "fra-2"


def test_registry_unknown_name_lists_valid_names():
    with pytest.raises(ValueError) as info:
        psd_function("german-medium")
    message = str(info.value)
    assert "\n" not in message
    assert "german-medium" in message
    for name in PSD_NAMES:
        assert name in message


@pytest.mark.parametrize(
    ("call", "word"),
    [
        (lambda: german_vertical_psd(1.0, "medium"), "level"),
        (lambda: fra_vertical_psd(1.0, 7), "track_class"),
        (lambda: fra_vertical_psd(-1.0, 6), "omega_rad_per_m"),
        (lambda: german_vertical_psd([0.1, np.nan]), "omega_rad_per_m"),
    ],
)
def test_psd_bad_arguments(call, word):
    with pytest.raises(ValueError, match=word):
        call()


def test_band_variance_matches_closed_form():
    # Partial fractions: S = A Wc²/(Wc²-Wr²) [1/(w²+Wr²) - 1/(w²+Wc²)], so
    # integral = A Wc²/(Wc²-Wr²) [atan(w/Wr)/Wr - atan(w/Wc)/Wc] between the limits.
    a, wc, wr = 4.032e-7, 0.8246, 0.0206
    lo, hi = TWO_PI / 80.0, TWO_PI / 1.0

    def prim(w):
        return a * wc**2 / (wc**2 - wr**2) * (math.atan(w / wr) / wr - math.atan(w / wc) / wc)

    # Tolerance rel 1e-8: quad is run at epsrel 1e-10.
    assert band_variance("german-low", (1.0, 80.0)) == pytest.approx(prim(hi) - prim(lo), rel=1e-8)
    # FRA: S = k A [1/w² - 1/(w²+Wc²)], integral = k A [-1/w - atan(w/Wc)/Wc].
    k, a6, wc6 = 0.25, 0.0339e-4, 0.8245
    lo, hi = TWO_PI / 300.0, TWO_PI / 1.5

    def prim6(w):
        return k * a6 * (-1.0 / w - math.atan(w / wc6) / wc6)

    assert band_variance("fra-6", (1.5, 300.0)) == pytest.approx(prim6(hi) - prim6(lo), rel=1e-8)


# ---------------------------------------------------------------------------
# Generated profile: statistics
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def long_profile():
    # 20 km at 5 cm: 400 001 samples, ~0.05 s.
    return generate_profile("german-low", 20_000.0, dx_m=0.05, wavelength_band_m=(1.0, 80.0), seed=2024)


def test_grid(long_profile):
    p = long_profile
    # Exact grid: x = 0.05 * arange(n); rounding tolerance 1e-9 m.
    assert p.x_m.size == 400_001
    assert p.dx_m == pytest.approx(0.05, abs=1e-12)
    np.testing.assert_allclose(p.x_m, 0.05 * np.arange(p.x_m.size), rtol=0, atol=1e-9)
    assert p.psd_name == "german-low"
    assert p.wavelength_band_m == (1.0, 80.0)
    assert p.seed == 2024
    assert not p.r_m.flags.writeable


def test_variance_equals_band_integral(long_profile):
    # The FFT period equals the profile (20 km >= 10 * 80 m), so the variance is
    # sum_k a_k²/2 = sum_k P_k = integral of S over the band *exactly*; a few %
    # would be the acceptance criterion, rel 1e-9 only allows for rounding.
    target = band_variance("german-low", (1.0, 80.0))
    assert np.var(long_profile.r_m) == pytest.approx(target, rel=1e-9)
    # Mean zero (no k = 0 bin): |mean| < 1e-12 * rms.
    assert abs(np.mean(long_profile.r_m)) < 1e-12 * math.sqrt(target)


def test_variance_short_profiles_in_expectation():
    # 100 m profiles are windows of a 800 m periodic realisation: variance is
    # right only on average.  200 realisations; one has ~43 % scatter, so the
    # mean has ~3 % standard error, plus a small negative bias from removing
    # each window's mean (80 m waves in a 100 m window).  Tolerance ±10 % (~3 σ).
    target = band_variance("german-low", (1.0, 80.0))
    ratios = [np.var(generate_profile("german-low", 100.0, seed=s).r_m) / target for s in range(200)]
    assert np.mean(ratios) == pytest.approx(1.0, abs=0.10)


def test_welch_psd_matches_target_in_octave_bands(long_profile):
    p = long_profile
    omega, s_est = profile_psd(p.r_m, p.dx_m, nperseg=8192)  # 409.6 m segments
    d_omega = omega[1] - omega[0]  # 0.01534 rad/m
    edges_m = [64.0, 32.0, 16.0, 8.0, 4.0, 2.0, 1.25]  # octaves inside 1-80 m
    for lam_hi, lam_lo in zip(edges_m[:-1], edges_m[1:]):
        m = (omega >= TWO_PI / lam_hi) & (omega < TWO_PI / lam_lo)
        estimate = np.sum(s_est[m]) * d_omega
        # Target: the PSD integrated over exactly the Welch bins used.
        w_lo, w_hi = omega[m][0] - d_omega / 2, omega[m][-1] + d_omega / 2
        target = band_variance("german-low", (TWO_PI / w_hi, TWO_PI / w_lo))
        # Tolerance ±15 %: Welch, Hann, 50 % overlap, 20 km / 409.6 m -> 96
        # segments (~90 independent); the lowest octave (64-32 m) has 6 bins
        # (~4 independent), ~700 degrees of freedom -> 5.3 % standard error
        # for a Gaussian process (the random-phase profile scatters less), so
        # 15 % is ~3 σ there and much more for the higher octaves.
        assert estimate == pytest.approx(target, rel=0.15), (lam_hi, lam_lo, estimate / target)


def test_no_energy_outside_band_exact(long_profile):
    # Full-length FFT (the generator's own period): bins outside the band carry
    # rounding noise only.  Tolerance: out-of-band power < 1e-20 of in-band.
    r = long_profile.r_m
    spec = np.abs(np.fft.rfft(r)) ** 2
    omega = TWO_PI * np.fft.rfftfreq(r.size, d=long_profile.dx_m)
    d_omega = omega[1]
    outside = (omega < TWO_PI / 80.0 - d_omega) | (omega > TWO_PI / 1.0 + d_omega)
    assert np.sum(spec[outside]) < 1e-20 * np.sum(spec[~outside])


def test_no_energy_outside_band_welch(long_profile):
    # Welch estimate above 1.25 x the upper band edge (lambda < 0.8 m) against the
    # smallest in-band value of the top octave (1-2 m): observed ~1e-11 (Hann
    # sidelobe leakage); tolerance 1e-6.
    omega, s_est = profile_psd(long_profile.r_m, long_profile.dx_m, nperseg=8192)
    top_octave = (omega > TWO_PI / 2.0) & (omega < TWO_PI / 1.0)
    above = omega > 1.25 * TWO_PI / 1.0
    assert np.max(s_est[above]) < 1e-6 * np.min(s_est[top_octave])


def test_fra_profile_variance():
    # FRA class 4, 1.5-300 m band, 3 km >= 10 * 300 m: exact variance (rel 1e-9, rounding).
    p = generate_profile("fra-4", 3000.0, dx_m=0.1, wavelength_band_m=(1.5, 300.0), seed=5)
    assert np.var(p.r_m) == pytest.approx(band_variance("fra-4", (1.5, 300.0)), rel=1e-9)


def test_callable_psd():
    # A flat PSD S = 1e-8 m²/(rad/m) on 2-20 m: variance 1e-8 * (2π/2 - 2π/20) m²; rel 1e-9.
    p = generate_profile(lambda w: np.full_like(w, 1e-8), 500.0, dx_m=0.1,
                         wavelength_band_m=(2.0, 20.0), seed=1)
    assert np.var(p.r_m) == pytest.approx(1e-8 * (TWO_PI / 2 - TWO_PI / 20), rel=1e-9)


# ---------------------------------------------------------------------------
# Seeds, scale, start position
# ---------------------------------------------------------------------------


def test_same_seed_identical_different_seed_different():
    a = generate_profile("german-high", 500.0, seed=11)
    b = generate_profile("german-high", 500.0, seed=11)
    c = generate_profile("german-high", 500.0, seed=12)
    np.testing.assert_array_equal(a.r_m, b.r_m)  # exact
    # Independent realisations: correlation ~ N(0, 1/sqrt(#independent waves)); |rho| < 0.5.
    assert not np.array_equal(a.r_m, c.r_m)
    assert abs(np.corrcoef(a.r_m, c.r_m)[0, 1]) < 0.5


def test_generator_seed():
    # A Generator with the same state as an int seed gives the same profile (exact).
    a = generate_profile("german-low", 300.0, seed=np.random.default_rng(3))
    b = generate_profile("german-low", 300.0, seed=3)
    np.testing.assert_array_equal(a.r_m, b.r_m)
    assert a.seed is None and b.seed == 3
    # Unseeded calls differ.
    assert not np.array_equal(generate_profile(length_m=300.0).r_m, generate_profile(length_m=300.0).r_m)


def test_scale_and_superposition():
    base = generate_profile("german-low", 1000.0, seed=8)
    small = generate_profile("german-low", 1000.0, seed=8, scale=0.1)
    # Same phases, amplitude x 0.1 -> PSD x 0.01 (atol 1e-12 * rms, rounding).
    np.testing.assert_allclose(small.r_m, 0.1 * base.r_m, rtol=0, atol=1e-12 * small.rms_m)
    assert np.var(small.r_m) == pytest.approx(0.01 * np.var(base.r_m), rel=1e-12)
    # Shared + wheel roughness: evaluating each and adding equals the spline of
    # the sum (spline interpolation is linear); rel 1e-10 of the rms values.
    rough = generate_profile("german-low", 1000.0, seed=9, scale=0.1)
    total = TrackProfile(base.x_m, base.r_m + rough.r_m)
    xq = np.linspace(3.0, 997.0, 1001)
    for part_sum, whole in zip(
        (a + b for a, b in zip(base.evaluate(xq), rough.evaluate(xq))), total.evaluate(xq)
    ):
        np.testing.assert_allclose(part_sum, whole, rtol=0, atol=1e-10 * np.std(whole))
    # Zero scale: a zero profile (exact).
    assert not np.any(generate_profile("german-low", 100.0, seed=1, scale=0.0).r_m)


def test_x_start():
    p = generate_profile("german-low", 99.99, dx_m=0.05, seed=1, x_start_m=-50.0)
    # Grid covers at least the requested length: ceil(99.99/0.05) + 1 = 2001 points (exact).
    assert p.x_m.size == 2001
    assert p.x_start_m == -50.0 and p.x_end_m == pytest.approx(50.0, abs=1e-9)
    assert p.evaluate(-50.0)[0] == pytest.approx(p.r_m[0], rel=1e-12)


# ---------------------------------------------------------------------------
# Spline evaluation
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def profile_2km():
    return generate_profile("german-low", 2000.0, seed=3)


def test_values_at_grid_points(profile_2km):
    p = profile_2km
    # Interpolating spline: exact at knots up to rounding; atol 1e-12 * rms.
    np.testing.assert_allclose(p.evaluate(p.x_m)[0], p.r_m, rtol=0, atol=1e-12 * p.rms_m)
    np.testing.assert_allclose(p(p.x_m[::7]), p.r_m[::7], rtol=0, atol=1e-12 * p.rms_m)
    np.testing.assert_array_equal(p.displacement(p.x_m[::7]), p(p.x_m[::7]))


def test_derivatives_match_finite_differences_of_spline(profile_2km):
    p = profile_2km
    # Queries at least 0.1 dx from a knot, so x ± h stays in one cubic piece
    # (r'' has kinks at the knots); there r' is quadratic and r cubic, so the
    # central differences are exact but for a tiny h² c0 term and rounding.
    rng = np.random.default_rng(0)
    i = rng.integers(20, p.x_m.size - 20, 2000)
    xq = p.x_m[i] + rng.uniform(0.1, 0.9, i.size) * p.dx_m
    h = 1e-4  # m
    r, dr, d2r = p.evaluate(xq)
    fd1 = (p(xq + h) - p(xq - h)) / (2 * h)
    fd2 = (p.evaluate(xq + h)[1] - p.evaluate(xq - h)[1]) / (2 * h)
    # Tolerance 1e-6 of the rms slope / curvature (truncation + cancellation 1e-12/h).
    np.testing.assert_allclose(fd1, dr, rtol=0, atol=1e-6 * np.std(dr))
    np.testing.assert_allclose(fd2, d2r, rtol=0, atol=1e-6 * np.std(d2r))
    # Curvature is continuous across knots: limits 1e-9 m either side agree to 1e-6 * rms.
    knots = p.x_m[100:110]
    left = p.evaluate(knots - 1e-9)[2]
    right = p.evaluate(knots + 1e-9)[2]
    np.testing.assert_allclose(left, right, rtol=0, atol=1e-6 * np.std(d2r))


def test_derivatives_consistent_with_grid_differences(profile_2km):
    # Spline slope vs central differences of the samples: 20 samples per shortest
    # wavelength -> FD error (omega dx)²/6 <= 1.6 % at 1 m; rms error < 2 % of rms slope.
    p = profile_2km
    _, dr, _ = p.evaluate(p.x_m[1:-1])
    fd = (p.r_m[2:] - p.r_m[:-2]) / (2 * p.dx_m)
    assert np.sqrt(np.mean((fd - dr) ** 2)) < 0.02 * np.std(dr)


def test_evaluate_shapes_and_scalars(profile_2km):
    p = profile_2km
    r, dr, d2r = p.evaluate(12.34)
    assert np.ndim(r) == np.ndim(dr) == np.ndim(d2r) == 0
    out = p.evaluate(np.full((3, 4), 5.0))
    assert all(o.shape == (3, 4) for o in out)
    # Ends are inside; rounding slack beyond the end is tolerated (clipped).
    p.evaluate([p.x_start_m, p.x_end_m, p.x_end_m * (1 + 1e-16)])


@pytest.mark.parametrize("x", [-0.01, 2000.01, np.nan])
def test_evaluate_outside_raises(profile_2km, x):
    with pytest.raises(ValueError, match="x_m"):
        profile_2km.evaluate([10.0, x])
    with pytest.raises(ValueError, match="x_m"):
        profile_2km(x)


def test_nonuniform_profile():
    # User-made profile on a non-uniform grid: same as scipy CubicSpline (atol 1e-12).
    from scipy.interpolate import CubicSpline

    rng = np.random.default_rng(4)
    x = np.sort(rng.uniform(0.0, 10.0, 40))
    r = np.sin(x)
    p = TrackProfile(x, r, psd_name="measured")
    xq = np.linspace(x[0], x[-1], 501)
    cs = CubicSpline(x, r)
    for d, value in enumerate(p.evaluate(xq)):
        np.testing.assert_allclose(value, cs(xq, d), rtol=0, atol=1e-12)


def test_profile_is_frozen(profile_2km):
    with pytest.raises(AttributeError):
        profile_2km.seed = 4  # type: ignore[misc]
    with pytest.raises(ValueError):
        profile_2km.r_m[0] = 1.0


# ---------------------------------------------------------------------------
# profile_psd units
# ---------------------------------------------------------------------------


def test_profile_psd_units_white_noise():
    # White noise, variance s², spacing dx: S_f = 2 s² dx per cycle/m, so
    # S_omega = s² dx / pi per rad/m, and sum(S) d_omega = variance.
    rng = np.random.default_rng(0)
    dx, sigma = 0.1, 2e-3
    r = sigma * rng.standard_normal(2**18)
    omega, s = profile_psd(r, dx, nperseg=1024)
    assert omega[-1] == pytest.approx(math.pi / dx, rel=1e-12)  # Nyquist, rounding
    # 511 averages x 511 bins: the mean level is within 1 % (std ~0.2 %).
    assert np.mean(s[1:-1]) == pytest.approx(sigma**2 * dx / math.pi, rel=0.01)
    # Parseval: 1 % for the same reason.
    assert np.sum(s) * (omega[1] - omega[0]) == pytest.approx(np.var(r), rel=0.01)


def test_profile_psd_default_nperseg():
    # Default segment: largest power of two <= n/8 -> 4096 for 40 001 samples (exact).
    omega, _ = profile_psd(np.random.default_rng(1).standard_normal(40_001), 0.05)
    assert omega.size == 4096 // 2 + 1


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"r_m": np.zeros(4), "dx_m": 0.1}, "r_m"),
        ({"r_m": np.zeros(100), "dx_m": 0.0}, "dx_m"),
        ({"r_m": np.zeros(100), "dx_m": 0.1, "nperseg": 101}, "nperseg"),
    ],
)
def test_profile_psd_bad_inputs(kwargs, word):
    with pytest.raises(ValueError, match=word):
        profile_psd(**kwargs)


# ---------------------------------------------------------------------------
# Input validation of generate_profile
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"length_m": 0.0}, "length_m"),
        ({"length_m": -5.0}, "length_m"),
        ({"length_m": math.inf}, "length_m"),
        ({"dx_m": 0.0}, "dx_m"),
        ({"dx_m": -0.05}, "dx_m"),
        ({"dx_m": math.nan}, "dx_m"),
        ({"wavelength_band_m": (80.0, 1.0)}, "wavelength_band_m"),
        ({"wavelength_band_m": (5.0, 5.0)}, "wavelength_band_m"),
        ({"wavelength_band_m": (0.0, 80.0)}, "wavelength_band_m"),
        ({"wavelength_band_m": (1.0,)}, "wavelength_band_m"),
        ({"wavelength_band_m": (0.05, 80.0)}, "Nyquist"),
        ({"scale": -1.0}, "scale"),
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"x_start_m": math.nan}, "x_start_m"),
        ({"psd": "german"}, "german-low"),
        ({"psd": 3}, "psd"),
    ],
)
def test_generate_bad_inputs(kwargs, word):
    args = {"psd": "german-low", "length_m": 100.0, "dx_m": 0.05, "seed": 1} | kwargs
    with pytest.raises(ValueError, match=word) as info:
        generate_profile(**args)
    assert "\n" not in str(info.value)  # one-line message


def test_coarse_grid_warns():
    # 1 m / 0.2 m = 5 samples per shortest wavelength (< 8): curvature warning.
    with pytest.warns(UserWarning, match="dx_m"):
        generate_profile("german-low", 200.0, dx_m=0.2, seed=1)


def test_track_profile_bad_inputs():
    with pytest.raises(ValueError, match="x_m"):
        TrackProfile(np.arange(3.0), np.zeros(3))
    with pytest.raises(ValueError, match="increasing"):
        TrackProfile(np.array([0.0, 1.0, 1.0, 2.0]), np.zeros(4))
    with pytest.raises(ValueError, match="finite"):
        TrackProfile(np.arange(5.0), np.array([0, 1, np.nan, 0, 0]))


@settings(max_examples=25, deadline=None)
@given(
    length_m=st.floats(1.0, 300.0),
    dx_m=st.sampled_from([0.02, 0.05, 0.1]),
    lam_min=st.floats(1.0, 5.0),
    ratio=st.floats(1.5, 40.0),
    seed=st.integers(0, 2**32 - 1),
)
def test_property_grid_covers_length(length_m, dx_m, lam_min, ratio, seed):
    # Any valid request: finite profile, uniform grid reaching x_start + length
    # (rounding slack 1e-9 m), and evaluation over the whole requested span.
    p = generate_profile("german-high", length_m, dx_m=dx_m,
                         wavelength_band_m=(lam_min, lam_min * ratio), seed=seed)
    assert np.all(np.isfinite(p.r_m))
    assert p.x_end_m >= length_m - 1e-9
    assert p.x_end_m < length_m + dx_m + 1e-9
    r, dr, d2r = p.evaluate(np.linspace(0.0, length_m, 50))
    assert np.all(np.isfinite(r)) and np.all(np.isfinite(dr)) and np.all(np.isfinite(d2r))
