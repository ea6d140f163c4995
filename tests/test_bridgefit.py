"""Pieces of the bridge model fit against independent truths."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ishm.bridgefit import better_fit_p_value
from ishm.bridgefit.response import modal_response, moving_mass_response
from ishm.bridgefit.state import ModelState
from ishm.numerics import effective_samples, hat_functions, jackknife_pick


def test_hats_are_a_partition_of_unity():
    knots = np.log(np.array([1.0, 2.0, 4.0, 8.0]))
    f = np.array([0.5, 1.0, 1.5, 3.0, 7.9, 20.0])
    B = hat_functions(knots, f)
    np.testing.assert_allclose(B.sum(axis=0), 1.0, atol=1e-12)
    assert B[0, 0] == 1.0 and B[-1, -1] == 1.0                      # constant beyond the end knots
    np.testing.assert_allclose(B[:, 1], [1, 0, 0, 0], atol=1e-12)    # exactly 1 at a knot


def testeffective_samples():
    rng = np.random.default_rng(0)
    white = rng.standard_normal(4000)
    assert effective_samples(white) == pytest.approx(4000, rel=0.1)
    # AR(1) with coefficient a: n·(1 − a²)/(1 + a²) for the variance of the sum of squares
    a = 0.9
    x = np.zeros(4000)
    e = rng.standard_normal(4000)
    for i in range(1, x.size):
        x[i] = a * x[i - 1] + e[i]
    assert effective_samples(x) == pytest.approx(4000 * (1 - a * a) / (1 + a * a), rel=0.25)


def test_modal_response_matches_the_ode():
    # the model's impulse-invariant solution of q'' + 2ζωq' + ω²q = p(t) against an accurate ODE solution
    f, zeta, dt = 7.0, 0.02, 1.0e-3
    t = np.arange(0.0, 3.0, dt)
    p = np.where(t < 1.0, np.sin(np.pi * t), 0.0)                  # one axle crossing in 1 s
    q = modal_response(p[None, :], np.array([dt]), np.array([f]), zeta)[0, 0, :-1]
    w = 2 * np.pi * f

    def rhs(tt, y):
        return [y[1], np.interp(tt, t, p) - 2 * zeta * w * y[1] - w * w * y[0]]

    ref = solve_ivp(rhs, (0, t[-2]), [0.0, 0.0], t_eval=t[:-1], rtol=1e-10, atol=1e-14, max_step=dt).y[0]
    assert np.max(np.abs(q - ref)) < 0.01 * np.max(np.abs(ref))


def test_stacked_loads_and_kept_transfers_give_the_same_response_to_the_last_bit():
    # loads of several places stacked on the runs' steps, and the transfer functions kept between calls:
    # the very numbers of one load at a time, computed afresh
    rng = np.random.default_rng(5)
    steps = np.array([2e-3, 5e-3, 1.1e-2])
    loads = rng.standard_normal((2, 3, 700))
    freqs = np.array([2.0, 4.5, 9.0])
    kept = {}
    stacked = modal_response(loads.reshape(6, 700), steps, freqs, 0.02, kept)
    again = modal_response(loads.reshape(6, 700), steps, freqs[::-1], 0.02, kept)
    one_by_one = np.concatenate([modal_response(loads[j], steps, freqs, 0.02) for j in range(2)], axis=1)
    assert np.array_equal(stacked, one_by_one) and np.array_equal(again, stacked[::-1])


@pytest.mark.parametrize("zeta", [0.005, 0.04])
def test_fft_response_equals_the_convolution_with_the_impulse_response(zeta):
    # the FFT with the closed-form transfer function against its definition, q[n] = Σ_{m<n} dt·h((n−m)·dt)·p[m] with
    # h(t) = exp(−ζωt)·sin(ω_d t)/ω_d, summed directly
    rng = np.random.default_rng(3)
    loads = rng.standard_normal((4, 1500))
    steps = np.array([2e-3, 5e-3, 1.1e-2, 5e-3])
    freqs = np.array([2.0, 9.0, 30.0])
    q = modal_response(loads, steps, freqs, zeta)
    assert q.shape == (3, 4, 1500)
    for a, f in enumerate(freqs):
        w = 2 * np.pi * f
        wd = w * np.sqrt(1 - zeta ** 2)
        for k, dt in enumerate(steps):
            t = dt * np.arange(loads.shape[1])
            h = dt * np.exp(-zeta * w * t) * np.sin(wd * t) / wd
            ref = np.convolve(loads[k], h)[:loads.shape[1]]
            assert np.max(np.abs(q[a, k] - ref)) < 1e-11 * np.max(np.abs(ref))


def test_the_fft_response_keeps_its_accuracy_on_a_fine_grid():
    # a grid much finer than the mode's period puts the pole z and the low bins' w near 1: the
    # transfer function's denominator must not come from a difference of nearly equal numbers
    rng = np.random.default_rng(8)
    loads = rng.standard_normal((1, 3000))
    dt, zeta = 1e-3, 0.005
    for f in (0.1, 0.3, 1.0):                        # ω·dt from 6e-4 to 6e-3
        q = modal_response(loads, np.array([dt]), np.array([f]), zeta)[0, 0]
        w = 2 * np.pi * f
        wd = w * np.sqrt(1 - zeta ** 2)
        t = dt * np.arange(loads.shape[1])
        ref = np.convolve(loads[0], dt * np.exp(-zeta * w * t) * np.sin(wd * t) / wd)[:loads.shape[1]]
        assert np.max(np.abs(q - ref)) < 1e-11 * np.max(np.abs(ref))


def test_jackknife_keeps_the_estimates_minimum_unless_another_is_significantly_better():
    # a leave-one-out misfit with two minima: the estimate's at index 30, another at 10
    x = np.arange(60)
    y = np.minimum(0.30 + 1e-3 * (x - 30) ** 2, 0.30 + 1e-3 * (x - 10) ** 2)
    near_tie = y.copy()
    near_tie[10] -= 0.002                     # 0.7 % less misfit there: no evidence with 200 dof
    assert int(np.argmin(near_tie)) == 10
    assert jackknife_pick(near_tie, 30, 14, 200.0) == 30
    better = y.copy()
    better[10] -= 0.15                        # half the misfit: F = 0.15/(0.15/186) >> 1
    assert jackknife_pick(better, 30, 14, 200.0) == 10
    # from a start on a slope it walks down to the basin's minimum
    assert jackknife_pick(y, 24, 14, 200.0) == 30


def test_moving_mass_recursion_matches_the_ode():
    # (1 + a(t))·q'' + 2ζωq' + ω²q = p(t): one axle of 20 % of the modal mass crossing in 1 s, as a
    # force and a mass, against an accurate ODE solution; with a = 0 it is the moving-force response
    f, zeta, dt, A = 7.0, 0.02, 1.0e-3, 0.2
    t = np.arange(0.0, 3.0, dt)
    p = np.where(t < 1.0, np.sin(np.pi * t), 0.0)
    a = A * p ** 2                                                   # the mode shape squared under the axle
    q = moving_mass_response(p[None, :], a[None, :], np.array([dt]), np.array([f]), zeta)[0, 0, :-1]
    w = 2 * np.pi * f

    def rhs(tt, y):
        return [y[1], (np.interp(tt, t, p) - 2 * zeta * w * y[1] - w * w * y[0]) / (1.0 + np.interp(tt, t, a))]

    ref = solve_ivp(rhs, (0, t[-2]), [0.0, 0.0], t_eval=t[:-1], rtol=1e-10, atol=1e-14, max_step=dt).y[0]
    assert np.max(np.abs(q - ref)) < 0.02 * np.max(np.abs(ref))            # measured 1.5 % (frozen steps)
    small = moving_mass_response(p[None, :], 0.25 * a[None, :], np.array([dt]), np.array([f]), zeta)[0, 0, :-1]

    def rhs_small(tt, y):
        return [y[1], (np.interp(tt, t, p) - 2 * zeta * w * y[1] - w * w * y[0]) / (1.0 + 0.25 * np.interp(tt, t, a))]

    ref_small = solve_ivp(rhs_small, (0, t[-2]), [0.0, 0.0], t_eval=t[:-1], rtol=1e-10, atol=1e-14, max_step=dt).y[0]
    assert np.max(np.abs(small - ref_small)) < 0.006 * np.max(np.abs(ref_small))   # a = 0.05: measured 0.4 %
    # the free vibration after the axle has left rings at f, not at the loaded frequency
    force_only = modal_response(p[None, :], np.array([dt]), np.array([f]), zeta)[0, 0, :-1]
    assert np.max(np.abs(q - force_only)) > 0.05 * np.max(np.abs(ref))        # the mass matters
    tail = t[:-1] > 1.2
    zero_crossings = np.sum(np.diff(np.sign(q[tail])) != 0) / 2 / (t[:-1][tail][-1] - t[:-1][tail][0])
    assert zero_crossings == pytest.approx(f, rel=0.01)


def test_moving_mass_recursion_for_many_runs_and_frequencies():
    # without mass the moving-mass recursion is the moving-force one (several runs, steps and frequencies
    # at once), and one a(t) per frequency gives what each frequency's own call gives
    rng = np.random.default_rng(7)
    loads = rng.standard_normal((3, 900))
    steps = np.array([3e-3, 6e-3, 9e-3])
    freqs = np.array([3.0, 7.5, 12.0])
    for zeta in (0.01, 0.04):
        force = modal_response(loads, steps, freqs, zeta)
        np.testing.assert_allclose(moving_mass_response(loads, np.zeros_like(loads), steps, freqs, zeta), force,
                                   rtol=0, atol=1e-12 * np.abs(force).max())
        added = 0.05 * rng.random((freqs.size,) + loads.shape)
        each = np.concatenate([moving_mass_response(loads, added[i], steps, freqs[i:i + 1], zeta)
                               for i in range(freqs.size)])
        np.testing.assert_allclose(moving_mass_response(loads, added, steps, freqs, zeta), each,
                                   rtol=0, atol=1e-12 * np.abs(each).max())


def test_better_fit_p_value():
    # 1 % less misfit over 200 samples is noise for one differing parameter (p ≈ 0.17); 20 % less is not
    assert better_fit_p_value(0.101, 0.100, 1, 14, 200.0) > 0.1
    assert better_fit_p_value(0.120, 0.100, 1, 14, 200.0) < 1e-4
    assert better_fit_p_value(0.120, 0.100, 14, 14, 200.0) > better_fit_p_value(0.120, 0.100, 1, 14, 200.0)
    assert better_fit_p_value(0.090, 0.100, 1, 14, 200.0) == 1.0          # the other is better: no evidence
    assert better_fit_p_value(0.120, 0.100, 1, 14, 10.0) == 1.0           # no degrees of freedom left


@pytest.mark.parametrize("max_shift_m, shift_step_m", [(0.4, 1.0), (-1.0, 1.0), (4.0, 0.0), (float("nan"), 1.0)])
def test_a_place_search_needs_a_step_within_its_range(max_shift_m, shift_step_m):
    # a grid of one place off the origin would be searched at one damping ratio and not another
    from ishm.bridgefit import BridgeFitOptions
    from ishm.errors import ParameterError

    with pytest.raises(ParameterError, match="shift_step_m"):
        BridgeFitOptions(max_shift_m=max_shift_m, shift_step_m=shift_step_m)


#: The stub model's state: its bridge at 0 m.
HERE = ModelState(0.0)


def _two_valleys(f0, a, offset, back_at=0.96, a_back=None):
    """A stub model whose misfit has a valley at f0 at its place (0 m) and one at ``back_at``·f0
    (4 % lower), 1.5 m back, ``offset`` higher: m = 0.1 + a·log²(f/f_valley) (+ offset; the one back
    of curvature ``a_back``, default ``a``)."""
    import types

    a_back = a if a_back is None else a_back

    def misfits_at_shifts(state, f, zeta, places, leave_out=True):
        places = np.round(np.asarray(places, dtype=float) / 0.1) * 0.1         # a 0.1 m grid
        here = 0.1 + a * np.log(f / f0) ** 2
        back = 0.1 + offset + a_back * np.log(f / (back_at * f0)) ** 2
        m = np.array([here if abs(p) < 0.05 else back if abs(p + 1.5) < 0.05 else here + 1.0 for p in places])
        return places, m[:, :, None, None]

    return types.SimpleNamespace(misfits_at_shifts=misfits_at_shifts)


def test_the_place_adds_the_range_a_bridge_elsewhere_fits_as_well():
    # two parabolic valleys: at the fitted place around 5 Hz, 1.5 m back around 4.8 Hz.  The frequencies
    # not significantly worse than the least misfit (F test, 14 parameters, 400 effective samples) lie
    # where m < level; at the place alone one interval, with the place free the union of both.  Each
    # farthest end from the estimate as 2σ, the place adds sqrt(d_free² − d_here²)/2; the ends are
    # interpolated on a grid of 0.5 % steps (to 0.1 % here)
    from scipy.special import fdtri

    from ishm.bridgefit.place_doubt import place_doubt

    f0, a, p, dof = 5.0, 4.0, 14, 400.0
    shifts = np.arange(-4.0, 4.01, 1.0)
    level = 0.1 * (1 + p * fdtri(p, dof - p, 0.95) / (dof - p))
    assert better_fit_p_value(level, 0.1, p, p, dof) == pytest.approx(0.05, rel=1e-6)   # where the test rejects
    half = np.sqrt((level - 0.1) / a)                                     # each valley's half-width in log f
    std, (lo, hi), _ = place_doubt(_two_valleys(f0, a, 0.0), HERE, (2.0, 9.0), f0, 0.0, 0.1, shifts, np.log1p(0.015), p, dof)
    assert lo == pytest.approx(0.96 * f0 * np.exp(-half), rel=1e-3) and hi == pytest.approx(f0 * np.exp(half), rel=1e-3)
    reach_here = f0 * (np.exp(half) - 1)                                  # the farthest end from f0, here
    assert std == pytest.approx(np.sqrt((f0 - lo) ** 2 - reach_here ** 2) / 2 / f0, rel=0.01)
    assert 0.031 < std < 0.035                                            # about 3.3 % of the frequency
    # the valley back is significantly worse (its floor above the level): nothing added
    std, (lo, hi), _ = place_doubt(_two_valleys(f0, a, 2 * (level - 0.1)), HERE, (2.0, 9.0), f0, 0.0, 0.1, shifts,
                                 np.log1p(0.015), p, dof)
    assert std == 0.0 and lo == pytest.approx(f0 * np.exp(-half), rel=1e-3)
    # the valley back is lower: the scan returns its floor, place and frequency, where the fit's search
    # starts again (the fine steps are h/3 = 0.5 % apart: the floor found within a·(h/6)² of the truth)
    low = place_doubt(_two_valleys(f0, a, -0.005), HERE, (2.0, 9.0), f0, 0.0, 0.1, shifts, np.log1p(0.015), p,
                      dof).lowest
    assert low.shift_m == pytest.approx(-1.5) and low.frequency_hz == pytest.approx(0.96 * f0, rel=0.003)
    assert low.misfit == pytest.approx(0.095, abs=a * (np.log1p(0.015) / 6) ** 2)


def test_the_place_scan_finds_a_narrow_valley_between_the_searchs_steps_and_one_at_its_edge():
    # the scan starts at the search's step h and refines by three only where it can matter: a
    # narrow valley elsewhere, its floor below the level but half a step h from the nearest coarse
    # frequency (there 0.0055 above its floor), a valley reaching into the scan only at its lowest
    # frequency, and one between the first two coarse frequencies where the band cuts the scan, must
    # all still join the range with the place free, as a scan of every fine step has them
    from scipy.special import fdtri

    from ishm.bridgefit.place_doubt import place_doubt

    f0, p, dof, h = 5.0, 14, 400.0, np.log1p(0.015)
    shifts = np.arange(-4.0, 4.01, 1.0)
    level = 0.1 * (1 + p * fdtri(p, dof - p, 0.95) / (dof - p))
    reach_here = f0 * (np.exp(np.sqrt((level - 0.1) / 4.0)) - 1)        # the wide valley here, a = 4
    # narrow (a = 100), centred 4.5 search steps below f0 (6.5 %), its floor 80 % of the way to the level
    centre = np.exp(-4.5 * h)
    floor = 0.1 + 0.8 * (level - 0.1)
    std, (lo, hi), _ = place_doubt(_two_valleys(f0, 4.0, floor - 0.1, back_at=centre, a_back=100.0), HERE, (2.0, 9.0), f0,
                                 0.0, 0.1, shifts, h, p, dof)
    expected_lo = centre * f0 * np.exp(-np.sqrt((level - floor) / 100.0))
    assert lo == pytest.approx(expected_lo, rel=1e-3)
    assert std == pytest.approx(np.sqrt((f0 - expected_lo) ** 2 - reach_here ** 2) / 2 / f0, rel=0.02)
    # at the scan's edge: the scan reaches log(1.1) below log f0, its last fine step 19·h/3 below, the
    # last at the search's step 18·h/3; a valley centred at 0.905·f0 is inside the level only at the
    # last fine step, where the range with the place free then ends
    last = np.floor(3 * np.log(1.1) / h)
    std, (lo, hi), _ = place_doubt(_two_valleys(f0, 4.0, 0.0, back_at=0.905, a_back=100.0), HERE, (2.0, 9.0), f0, 0.0, 0.1,
                                 shifts, h, p, dof)
    assert lo == pytest.approx(f0 * np.exp(-last * h / 3), rel=1e-9)
    assert std == pytest.approx(np.sqrt((f0 - lo) ** 2 - reach_here ** 2) / 2 / f0, rel=2e-3)
    # where the band cuts the scan: its first fine step 17·h/3 below, the next at the search's step
    # 15·h/3; a narrow valley (a = 1000) centred 16.2·h/3 below is inside the level only at 16·h/3
    band = (f0 * np.exp(-17.2 * h / 3), 9.0)
    std, (lo, hi), _ = place_doubt(_two_valleys(f0, 4.0, floor - 0.1, back_at=np.exp(-16.2 * h / 3), a_back=1000.0), HERE,
                                 band, f0, 0.0, 0.1, shifts, h, p, dof)
    assert f0 * np.exp(-17 * h / 3) < lo < f0 * np.exp(-16 * h / 3) * (1 + 1e-9)
    assert std == pytest.approx(np.sqrt((f0 - lo) ** 2 - reach_here ** 2) / 2 / f0, rel=2e-3) and std > 0.03


def test_options_refuse_the_axles_mass_given_twice_or_negative():
    from ishm.bridgefit import BridgeFitOptions
    from ishm.errors import ParameterError

    with pytest.raises(ParameterError, match="not both"):
        BridgeFitOptions(axle_mass_ratio=0.05, axle_mass_matrices=[lambda f: np.eye(2)])
    for bad in (-0.1, float("nan")):
        with pytest.raises(ParameterError, match="axle_mass_ratio"):
            BridgeFitOptions(axle_mass_ratio=bad)
    assert BridgeFitOptions(damping=[0.01, 0.02]).damping == (0.01, 0.02)      # held as a tuple
    for bad in ((), (0.0, 0.02), (0.01, 1.0), (float("nan"),), ("low",)):
        with pytest.raises(ParameterError, match="damping"):
            BridgeFitOptions(damping=bad)


def test_the_contact_sampler_is_each_bogies_weighted_read_of_two_neighbouring_steps():
    # at the x-th position bogie b of run k reads q at steps[k, 2b + s] + x, weighted: a plain loop
    from ishm.bridgefit.placement import ContactSampler

    rng = np.random.default_rng(3)
    n_run, n_bogie, n_x, nt = 3, 2, 7, 20
    j0 = rng.integers(0, nt - n_x - 1, size=(n_run, n_bogie))
    steps = np.stack([j0, j0 + 1], axis=-1).reshape(n_run, -1)
    weights = rng.normal(size=(n_run, 2 * n_bogie, n_x))
    q = rng.normal(size=(4, n_run, nt))
    expected = np.zeros((4, n_run, n_x))
    for k in range(n_run):
        for c in range(2 * n_bogie):
            for x in range(n_x):
                expected[:, k, x] += weights[k, c, x] * q[:, k, steps[k, c] + x]
    np.testing.assert_allclose(ContactSampler(steps, weights)(q), expected, rtol=1e-12, atol=1e-12)


def test_a_placement_is_the_same_whether_the_steps_are_per_run_or_per_step():
    # runs whose speed changes carry one time step per step of each run, (run, t); a placement
    # depends on the axles' positions per step only, so constant steps given either way agree
    from ishm.bridgefit.placement import AxleTiming, placement

    n, nt, n_x, dx = 2, 120, 30, 0.25
    x_first = np.array([[-5.0, -7.5, -22.5, -25.0], [-4.0, -6.5, -21.5, -24.0]])
    j0 = np.array([[10], [12]])
    common = dict(x_first=x_first, n_steps=np.array([110, 120]), nt=nt, frac=np.array([[0.3], [0.6]]),
                  xb=np.zeros((n, 1, 2, n_x)) + np.arange(n_x) * dx - np.array([0.0, 2.5])[:, None],
                  bogie_weight=np.full((n, 1), 0.5), sampler_steps=np.stack([j0, j0 + 1], axis=-1))
    steps = np.array([dx / 30.0, dx / 40.0])
    kw = dict(span_m=6.0, dx=dx, n_x=n_x, axle_mass_ratio=0.01, nodes=None, sensor_lead=np.array([1.0, 1.0]),
              x0_m=-1.0)
    per_run = placement(AxleTiming(steps_s=steps, **common), 1.5, **kw)
    per_step = placement(AxleTiming(steps_s=np.repeat(steps[:, None], nt, axis=1), **common), 1.5, **kw)
    assert per_run.loads.shape == per_step.loads.shape == (n, nt) and per_run.loads.any()
    np.testing.assert_array_equal(per_run.loads, per_step.loads)
    np.testing.assert_array_equal(per_run.added, per_step.added)
    np.testing.assert_array_equal(per_run.sampler.steps, per_step.sampler.steps)
    np.testing.assert_array_equal(per_run.sampler.weights, per_step.sampler.weights)
