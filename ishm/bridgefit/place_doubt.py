"""The uncertainty the bridge's place adds to a bridge fit's estimate (:attr:`BridgeFit.place_rel_std`).

The place of the bridge in the campaign frame is an error all runs share, so the jackknife over
runs cannot see it.  :func:`place_doubt` scans the misfit within 10 % of the estimate at every
place of the place search and measures how much farther from the estimate a bridge elsewhere
fits as well.  Frequencies in Hz, places in m.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ishm.distributions import f_isf

__all__ = ["PLACE_LEVEL", "RIVAL_RATIO", "is_rival", "MisfitPoint", "NO_POINT", "PlaceDoubt", "place_doubt"]

#: Level of the F test by which a bridge elsewhere within the place search, at another frequency within
#: 10 %, fits as well as the estimate (:attr:`BridgeFit.place_rel_std`): the distinctness test's.
PLACE_LEVEL = 0.05
#: The distinctness test's rivals lie more than this factor from the estimate (10 %); a bridge within
#: it, here or elsewhere within the place search, is the estimate's doubt instead.
RIVAL_RATIO = 1.1


def is_rival(f_hz, f_hat_hz):
    """Whether the frequency ``f_hz`` (Hz, or an array of them) lies among the distinctness test's rivals of
    the estimate ``f_hat_hz`` (Hz): more than a factor :data:`RIVAL_RATIO` from it either way."""
    return np.abs(np.log(np.asarray(f_hz) / f_hat_hz)) > np.log(RIVAL_RATIO)


class MisfitPoint(NamedTuple):
    """A point a misfit scan found: its misfit (share of the residual power), frequency (Hz) and place (m).

    The least misfit near the estimate (:attr:`PlaceDoubt.lowest`) and the best rival far from it.
    """

    misfit: float
    frequency_hz: float
    shift_m: float


#: No point found (no scan made).
NO_POINT = MisfitPoint(misfit=float("inf"), frequency_hz=float("nan"), shift_m=float("nan"))


class PlaceDoubt(NamedTuple):
    """What :func:`place_doubt` finds.

    Attributes
    ----------
    rel_std : float
        The place's part of the estimate's uncertainty, relative to it.
    range_hz : (float, float)
        From the lowest to the highest frequency a bridge at any place fits not significantly
        worse than the least misfit found, Hz.
    lowest : MisfitPoint
        The least misfit scanned, with its place and frequency.
    """

    rel_std: float
    range_hz: tuple
    lowest: MisfitPoint


def _valley_floors(x: np.ndarray, m: np.ndarray) -> np.ndarray:
    """Each point's valley floor at each place (rows of m, columns at x): at a point lowest of its
    three, the least of the parabola through them; at an end lower than its neighbour, the lesser of
    its own value and the least of the parabola through it and the next two; elsewhere inf."""
    with np.errstate(invalid="ignore", divide="ignore"):
        d1 = np.diff(m[:, :-1], axis=1) / np.diff(x[:-1])
        d2 = np.diff(m[:, 1:], axis=1) / np.diff(x[1:])
        a = (d2 - d1) / (x[2:] - x[:-2])
        b = (d1 * (x[2:] - x[1:-1]) + d2 * (x[1:-1] - x[:-2])) / (x[2:] - x[:-2])
        vertex = np.where(a > 0, m[:, 1:-1] - b ** 2 / (4 * np.where(a > 0, a, 1.0)), np.inf)
    inner = np.where((d1 <= 0) & (d2 >= 0), vertex, np.inf)
    first = np.where(m[:, :1] < m[:, 1:2], np.minimum(m[:, :1], vertex[:, :1]), np.inf)
    last = np.where(m[:, -1:] < m[:, -2:-1], np.minimum(m[:, -1:], vertex[:, -1:]), np.inf)
    return np.concatenate([first, inner, last], axis=1)


def _range(m: np.ndarray, level: float, fine: np.ndarray, f_hat: float) -> tuple:
    """From the lowest to the highest frequency of ``fine`` (Hz) where the misfit ``m`` is below
    ``level``, the ends interpolated towards the neighbours outside; always reaching ``f_hat``."""
    inside = np.flatnonzero(m < level)
    if not inside.size:
        return f_hat, f_hat
    a, b = inside[0], inside[-1]

    def end(i, j):                                  # between j (inside) and i (outside, if any)
        if i < 0 or i >= m.size:
            return float(fine[j])
        return float(fine[j] + (level - m[j]) / (m[i] - m[j]) * (fine[i] - fine[j]))
    return min(end(a - 1, a), f_hat), max(end(b + 1, b), f_hat)


def _steps_to_add(done, scanned, steps, i_here: int, best: float, level_factor: float, low_enough: float):
    """The fine steps (of ``steps``) not yet scanned beside where either range ends and either side
    of every valley low enough to reach the level, at any place (rows of ``scanned``)."""
    free = scanned.min(axis=0)
    level = min(float(free.min()), float(best)) * level_factor
    between = []                                    # (lo, hi) of the steps to add, exclusive
    for m in (scanned[i_here], free):
        inside = np.flatnonzero(m < level)
        if inside.size:
            a, b = inside[0], inside[-1]
            between += [(done[max(a - 1, 0)], done[a]), (done[b], done[min(b + 1, done.size - 1)])]
    if done.size > 2:                               # each place's valleys, not only the envelope's
        for i in np.flatnonzero((_valley_floors(done.astype(float), scanned) < level * low_enough).any(axis=0)):
            between.append((done[max(i - 1, 0)], done[min(i + 1, done.size - 1)]))
    return np.setdiff1d(np.concatenate([steps[(steps > lo) & (steps < hi)] for lo, hi in between] or [[]]), done)


def place_doubt(model, state, band_hz, f_hat: float, zeta: float, best: float, shifts, h: float, n_par: int,
                dof: float) -> PlaceDoubt:
    """The uncertainty the bridge's place adds to the estimate ``f_hat`` (Hz).

    The misfit of ``model`` (a :class:`~ishm.bridgefit.model.BridgeModel`, in ``state``) is scanned
    within 10 % of ``f_hat`` and inside ``band_hz``, at the fitted place and at every place of the
    place search (its range ``shifts``, m, at half its step): at the search's step (log step ``h``)
    and the grid's two ends first, then three times finer beside where the ranges end and around
    every valley, at any place, that may reach into them (a grid of four fine steps or fewer is
    scanned whole).  That finds the ranges a scan of every fine step finds, but for valleys of
    half-width below about 1.25 search steps (1.0 for Gaussian dips), which it can miss.  The
    frequencies whose best fit is not significantly worse than the least misfit found (F test at
    :data:`PLACE_LEVEL`, all the ``n_par`` parameters in the numerator, as the distinctness test,
    ``dof`` effective samples; ``best`` the estimate's misfit) span a range, its ends
    interpolated; with the place free the range can be wider (the place and the frequency trade
    off).  The farthest end of each range from ``f_hat`` taken as 2σ (the estimate need not lie in
    its middle), the excess sqrt(d_free² − d_here²)/2 is the place's part.

    Returns a :class:`PlaceDoubt`: that part relative to ``f_hat``, the range with the place free
    (Hz), and the least misfit scanned with its place and frequency; 0, (``f_hat``, ``f_hat``) and
    no point without a place search or with too few degrees of freedom for the test.

    How conservative: were the misfit's differences the noise alone, the ends of such a range at
    the fitted place would lie at sqrt(n_par·F) ≈ 5 of the curvature's standard errors, not 2 (the
    F test counts all the fit's parameters, as the distinctness test does), and the place's part
    would be about 2.5 times a profile interval's.  The differences are mostly the model's error,
    not noise, so the level is kept as the distinctness test has it, set by measured coverage
    rather than derived.
    """
    if shifts.size < 2 or dof <= n_par + 1:
        return PlaceDoubt(0.0, (float(f_hat), float(f_hat)), NO_POINT)
    # the fine grid's steps from f_hat, within 10 % and the band
    k = int(np.ceil(3 * np.log(RIVAL_RATIO) / h))
    steps = np.arange(-k, k + 1)
    f = f_hat * np.exp(steps * h / 3)
    steps = steps[(np.abs(steps * h / 3) <= np.log(RIVAL_RATIO)) & (f >= band_hz[0]) & (f <= band_hz[1])]
    here = state.shift_m
    step = 0.5 * float(shifts[1] - shifts[0])
    places = np.append(np.arange(shifts[0], shifts[-1] + 1e-9, step), here)
    level_factor = 1.0 + n_par * f_isf(n_par, dof - n_par, PLACE_LEVEL) / (dof - n_par)

    def scan(s):                                        # (place, frequency) at the fine steps s
        used, m = model.misfits_at_shifts(state, f_hat * np.exp(s * h / 3), zeta, places, leave_out=False)
        return used, m[:, :, 0, 0]

    # the search's step first (every third fine step, and the grid's two ends; a grid of four steps
    # or fewer whole), then, until none is left, the fine steps beside where either range ends
    # (outside it: the ends are interpolated between the steps either side) and either side of
    # every valley low enough to reach the level between its points, at any place (a point there
    # can sit a·(h/2)² above the floor of a valley of curvature a in log f, nine times what the fine
    # grid's can: the floor is the parabola's through the valley's three points, low enough within
    # three F margins of the level, which also takes in valleys sharper than a parabola down to a
    # half-width of about a search step and a quarter)
    done = steps if steps.size <= 4 else steps[(steps % 3 == 0) | (steps == steps[0]) | (steps == steps[-1])]
    used, scanned = scan(done)
    i_here = int(np.argmin(np.abs(used - here)))
    low_enough = 1.0 + 3.0 * (level_factor - 1.0)
    more = _steps_to_add(done, scanned, steps, i_here, best, level_factor, low_enough)
    while more.size:
        _, scanned_more = scan(more)
        done = np.concatenate([done, more])
        order = np.argsort(done)
        done, scanned = done[order], np.concatenate([scanned, scanned_more], axis=1)[:, order]
        more = _steps_to_add(done, scanned, steps, i_here, best, level_factor, low_enough)
    fine = f_hat * np.exp(done * h / 3)
    free = scanned.min(axis=0)
    level = min(float(free.min()), float(best)) * level_factor
    lo_h, hi_h = _range(scanned[i_here], level, fine, f_hat)
    lo_f, hi_f = _range(free, level, fine, f_hat)
    reach_here, reach_free = max(hi_h - f_hat, f_hat - lo_h), max(hi_f - f_hat, f_hat - lo_f)
    j, k = np.unravel_index(int(np.argmin(scanned)), scanned.shape)
    lowest = MisfitPoint(misfit=float(scanned[j, k]), frequency_hz=float(fine[k]), shift_m=float(used[j]))
    return PlaceDoubt(float(np.sqrt(max(0.0, reach_free ** 2 - reach_here ** 2)) / 2.0 / f_hat), (lo_f, hi_f), lowest)
