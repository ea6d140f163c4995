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
