"""The shared numerical helpers against closed-form truths."""

import numpy as np
import pytest

from ishm.numerics import bounded_min, golden_min, parabolic_min, pow2_at_least, shifted


@pytest.mark.parametrize("search", [golden_min, bounded_min])
def test_one_dimensional_searches_find_a_parabolas_vertex(search):
    # (x − 1.3)² + 0.2 on [0, 4]: the vertex to the tolerance asked, and the value there
    x, fx = search(lambda x: (x - 1.3) ** 2 + 0.2, 0.0, 4.0, 1e-6)
    assert x == pytest.approx(1.3, abs=1e-5) and fx == pytest.approx(0.2, abs=1e-9)


def test_parabolic_min_is_exact_for_a_parabola_in_log_f():
    grid = np.exp(np.arange(np.log(2.0), np.log(20.0), np.log1p(0.015)))
    truth = 7.77
    y = 0.1 + 3.0 * np.log(grid / truth) ** 2
    assert parabolic_min(grid, y) == pytest.approx(truth, rel=1e-12)
    # at the grid's end there is no parabola: the grid point itself
    assert parabolic_min(grid, -np.log(grid)) == grid[-1]


def test_shifted_rows_and_powers_of_two():
    x = np.arange(6.0)[None, :] * np.ones((2, 1))
    np.testing.assert_array_equal(shifted(x, 2, 0.0)[0], [2, 3, 4, 5, 0, 0])
    np.testing.assert_array_equal(shifted(x, -1, -1.0)[1], [-1, 0, 1, 2, 3, 4])
    assert [pow2_at_least(n) for n in (1, 2, 3, 1000, 1024, 1025)] == [1, 2, 4, 1024, 1024, 2048]


def test_bounded_min_takes_the_steps_of_scipys_bounded_brent():
    # Brent's method as scipy's minimize_scalar(method="bounded") runs it: the same points tried,
    # so the same minimum, on smooth valleys, kinked ones, flat stretches and a minimum at an end
    from scipy.optimize import minimize_scalar

    rng = np.random.default_rng(3)
    functions = [lambda x: (x - 1.3) ** 2 + 0.2, lambda x: abs(x - 0.7) + 0.1 * np.sin(7 * x),
                 lambda x: np.cos(3 * x), lambda x: x, lambda x: np.round(4 * (x - 1.1) ** 2, 2)]
    for fun in functions:
        for _ in range(20):
            a = rng.uniform(-2, 1)
            b = a + rng.uniform(0.1, 4)
            tol = 10 ** rng.uniform(-8, -2)
            tried, theirs = [], []
            ours = bounded_min(lambda x: tried.append(x) or fun(x), a, b, tol)
            ref = minimize_scalar(lambda x: theirs.append(x) or fun(x), bounds=(a, b), method="bounded",
                                  options={"xatol": tol})
            assert tried == theirs
            assert ours == (ref.x, ref.fun)


def test_bounded_min_refuses_what_it_cannot_bracket():
    from ishm.errors import ParameterError

    # a point bracket is its own answer; reversed, infinite or NaN bounds and a zero or NaN tolerance are refused
    assert bounded_min(lambda x: (x - 2.0) ** 2, 1.5, 1.5, 1e-6) == (1.5, 0.25)
    for a, b, tol in ((1.0, 0.0, 1e-6), (0.0, np.inf, 1e-6), (np.nan, 1.0, 1e-6), (0.0, 1.0, 0.0),
                      (0.0, 1.0, np.nan)):
        with pytest.raises(ParameterError, match="finite bounds"):
            bounded_min(lambda x: x * x, a, b, tol)
