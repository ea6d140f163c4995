"""The bridge fit's search: the bridge's place, frequency and damping with the least misfit.

The place of the bridge in the campaign frame (the error all runs share) and the frequency are
coupled: a place 2 m off can favour a frequency 15 % off, in a valley of its own.  The search is
a sequence of explicit rounds over immutable model states (:class:`~ishm.bridgefit.state.ModelState`):

1. **start** (:func:`_start`): the profile at a middle damping ratio, at every place of the shift
   grid on every other frequency (``scan_all_shifts``: the joint least misfit) or at the reported
   place (the centre of the GPS error) with the place scanned at its optimum frequency only;
2. **the plain least squares** (:func:`_plain_fit`, a check on how much the answer depends on the
   runs' strength): from the same start its own place, damping, frequency and profile;
3. **rounds** (:func:`_round`), each run by its noise: tune the place at the start's
   frequency and damping, then the frequency and the damping at that place, the profile at that
   damping with the rivals at every place (the costly part), the rival, the noise's degrees of
   freedom, the curvature, and the scans near the estimate at other places;
4. **restart** from a lower misfit those scans found within 10 % of the estimate at another place,
   the bridge put there (at most :data:`PLACE_RESTARTS` times);
5. **keep the best round** (a round can end a little higher than the point it started from: its
   damping and frequency are chosen on the grid), done again from its start if a later round
   ended higher; then the jackknife (:func:`_jackknife`) from its profile.

One round of a coordinate search can stop short of the joint minimum (a place tuned to the wrong
frequency): the restarts are what takes it there.  Frequencies in Hz, places in m.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ishm.bridgefit.model import BridgeModel
from ishm.bridgefit.options import BridgeFitOptions
from ishm.bridgefit.place_doubt import NO_POINT, MisfitPoint, is_rival, place_doubt
from ishm.bridgefit.result import BridgeFit
from ishm.bridgefit.state import ModelState
from ishm.numerics import bounded_min, effective_samples, jackknife_pick, parabolic_min

__all__ = ["JACKKNIFE_LEVEL", "RIVAL_EVERY", "PLACE_RESTARTS", "RESTART_GAIN", "search"]

#: Level of the F test by which a run left out moves the jackknife's estimate to another minimum.
JACKKNIFE_LEVEL = 0.05
#: The rivals of the distinctness test are scanned at every place on every RIVAL_EVERY-th frequency of the
#: grid (the best one's valley then refined): valleys are wider than two grid steps.
RIVAL_EVERY = 2
#: The fit's place-and-frequency search starts again (at most PLACE_RESTARTS times) from a misfit,
#: found within 10 % of the estimate at another place by the scans that follow it, lower than the
#: estimate's by more than the share RESTART_GAIN of it.
PLACE_RESTARTS = 2
RESTART_GAIN = 1e-3


@dataclass(frozen=True, eq=False)
class _Space:
    """What every step of the search shares: the model, the band (Hz), the options, the frequency
    grid (Hz) and the places the model can take (m)."""

    model: BridgeModel
    band_hz: tuple
    options: BridgeFitOptions
    grid: np.ndarray
    shifts: np.ndarray

    def profile(self, state: ModelState, zeta: float, leave_out: bool = True) -> np.ndarray:
        """The misfits over the grid: (n_grid, weighting, 1 + n_run; 1 without ``leave_out``)."""
        return self.model.misfits(state, self.grid, zeta, leave_out=leave_out)

    def misfit(self, state: ModelState, weighting: int, f_hz: float, zeta: float) -> float:
        """One weighting's misfit of the fit to all runs at one frequency."""
        return self.model.misfits(state, f_hz, zeta, leave_out=False)[weighting, 0]

    def tune_place(self, state: ModelState, weighting: int, f_hz: float, zeta: float, j: int) -> tuple:
        """The place (m) with the least misfit at ``f_hz`` between the places either side of place
        ``j`` of the shift grid, to 5 cm, and that misfit."""
        shifts = self.shifts
        return bounded_min(lambda sh: self.misfit(state.at(sh), weighting, f_hz, zeta),
                           shifts[max(j - 1, 0)], shifts[min(j + 1, shifts.size - 1)], 0.05)

    def tune_frequency(self, state: ModelState, weighting: int, k: int, zeta: float, half_width: int = 1) -> tuple:
        """The frequency (Hz) with the least misfit within ``half_width`` grid steps of grid point
        ``k``, to the options' ``rel_tol``, and that misfit."""
        grid = self.grid
        return bounded_min(lambda f: self.misfit(state, weighting, f, zeta), grid[max(k - half_width, 0)],
                           grid[min(k + half_width, grid.size - 1)], self.options.rel_tol * grid[k])

    def best_damping(self, state: ModelState, weighting: int, f_hz: float):
        """Of the options' damping ratios, the one with the least misfit at ``f_hz``."""
        trial = {z: self.misfit(state, weighting, f_hz, z) for z in self.options.damping}
        return min(trial, key=trial.get)


class RoundStart(NamedTuple):
    """Where a round starts: grid index of the frequency, index of the place on the shift grid,
    damping ratio, and the place to put the bridge at (m; None: tune it)."""

    i: int
    j: int
    zeta: float
    place: float | None



@dataclass(frozen=True, eq=False)
class Round:
    """What one round of the search found (the noise-weighted fit)."""

    start: RoundStart
    state: ModelState
    i: int                       # grid index of the profile's least misfit
    zeta: float
    profile: np.ndarray          # (n_grid, weighting, 1 + run)
    f_hat: float
    best: float
    rival: MisfitPoint           # the best rival more than 10 % from the estimate
    run_dof: np.ndarray
    run_sum_sq: np.ndarray
    dof: float
    dof_power: float
    power_at_estimate: float
    curvature_std: float
    n_parameters: int
    place_std: float
    place_range: tuple
    lowest: MisfitPoint          # the least misfit within 10 % of the estimate at another place


class PlainFit(NamedTuple):
    """The plain least squares' estimate (Hz), its misfit and its profile (n_grid, 1 + run)."""

    f_hz: float
    misfit: float
    profile: np.ndarray


def _start(space: _Space, state: ModelState, zeta: float) -> tuple:
    """Where the rounds and the plain fit start: the shift grid used (m), the noise-weighted start
    (:class:`RoundStart`, the place to be tuned) and the plain fit's (grid index, place index)."""
    model, grid, shifts = space.model, space.grid, space.shifts
    if space.options.scan_all_shifts and shifts.size > 1:
        coarse = np.arange(0, grid.size, 2)
        shifts, by_shift = model.misfits_at_shifts(state, grid[coarse], zeta, shifts, leave_out=False)
        by_shift = by_shift[..., 0]                                          # (shift, n_coarse, weighting)
        (j_e, i), (j_p, ip) = (np.unravel_index(int(np.argmin(by_shift[:, :, w])), by_shift.shape[:2])
                               for w in (0, 1))
        i, ip = int(coarse[i]), int(coarse[ip])
    else:
        prof = space.profile(state, zeta, leave_out=False)                 # (only where to start)
        i, ip = int(np.argmin(prof[:, 0, 0])), int(np.argmin(prof[:, 1, 0]))
        # both weightings at their own optimum frequency
        shifts, scanned = model.misfits_at_shifts(state, np.array([grid[i], grid[ip]]), zeta, shifts, leave_out=False)
        j_e, j_p = int(np.argmin(scanned[:, 0, 0, 0])), int(np.argmin(scanned[:, 1, 1, 0]))
    return shifts, RoundStart(i, j_e, zeta, None), (ip, j_p)


def _plain_fit(space: _Space, state: ModelState, ip: int, j_p: int, zeta: float) -> PlainFit:
    """The plain least squares' place, damping, frequency and profile, from its own start."""
    if space.shifts.size > 1:
        state = state.at(space.tune_place(state, 1, space.grid[ip], zeta, int(j_p))[0])
    zeta_p = space.best_damping(state, 1, space.grid[ip])
    f_power, best_power = space.tune_frequency(state, 1, ip, zeta_p, half_width=3)
    return PlainFit(f_power, best_power, space.profile(state, zeta_p)[:, 1])


def _rival(space: _Space, state: ModelState, prof: np.ndarray, rivals, f_hat: float, zeta: float) -> MisfitPoint:
    """The best rival more than 10 % from ``f_hat``, here or at any place the shift grid allows (a
    bridge elsewhere within the GPS error at another frequency is as much a rival as one here).

    ``rivals`` is (places, misfits there, their grid) from the profile's scan; a coarser grid's
    best is refined at its place, one coarse step either side, within the grid's frequencies more
    than 10 % from the estimate on the rival's side of it and inside the band.
    """
    grid, step = space.grid, space.options.step
    second = MisfitPoint(misfit=float("nan"), frequency_hz=float("nan"), shift_m=float("nan"))
    places, there, rival_grid = rivals
    far_fine, far = is_rival(grid, f_hat), is_rival(rival_grid, f_hat)
    if far.any():
        j, k = np.unravel_index(int(np.argmin(there[:, far])), there[:, far].shape)
        second = MisfitPoint(misfit=float(there[j, far][k]), frequency_hz=float(rival_grid[far][k]),
                             shift_m=float(places[j]))
        if rival_grid.size < grid.size:
            second_f = second.frequency_hz
            side = grid[far_fine & ((grid > f_hat) if second_f > f_hat else (grid < f_hat))]
            lo = max(second_f / (1.0 + step) ** RIVAL_EVERY, float(side.min()))
            hi = min(second_f * (1.0 + step) ** RIVAL_EVERY, float(side.max()))
            there_state = state.at(second.shift_m)
            f_r, m_r = bounded_min(lambda f: space.misfit(there_state, 0, f, zeta), lo, hi, 1e-3 * second_f)
            if m_r < second.misfit:
                second = MisfitPoint(misfit=float(m_r), frequency_hz=float(f_r), shift_m=second.shift_m)
    if far_fine.any():
        # at the estimate's place the profile is on the whole grid
        k = int(np.argmin(prof[far_fine, 0, 0]))
        if not float(prof[far_fine, 0, 0][k]) >= second.misfit:
            second = MisfitPoint(misfit=float(prof[far_fine, 0, 0][k]), frequency_hz=float(grid[far_fine][k]),
                             shift_m=state.shift_m)
    return second


def _satterthwaite(run_sum_sq: np.ndarray, run_dof: np.ndarray, keep: np.ndarray) -> float:
    """Degrees of freedom of the sum over the runs ``keep`` of the sums of squares ``run_sum_sq``
    (each with ``run_dof``) as the plain least squares weighs them: (Σ Q_k)² / Σ (Q_k² / d_k)."""
    q = run_sum_sq
    return float(q[keep].sum() ** 2 / np.sum(q[keep] ** 2 / np.maximum(run_dof[keep], 1.0))) if q[keep].sum() > 0 else 0.0


def _lower_point(space: _Space, state: ModelState, rivals, f_hat: float, zeta: float,
                 lowest: MisfitPoint) -> MisfitPoint:
    """The least misfit within 10 % of ``f_hat`` at another place: of ``lowest`` (the place's
    doubt scan's), the rivals' scan and the place tuned again at the estimate's frequency and
    damping (the round tuned it at the start's), one step of the search either side."""
    shifts = space.shifts
    places, there, rival_grid = rivals
    near = ~is_rival(rival_grid, f_hat)
    if shifts.size > 1 and near.any():
        j, k = np.unravel_index(int(np.argmin(there[:, near])), there[:, near].shape)
        if there[:, near][j, k] < lowest.misfit:
            lowest = MisfitPoint(misfit=float(there[:, near][j, k]), frequency_hz=float(rival_grid[near][k]),
                                  shift_m=float(places[j]))
    if shifts.size > 1:
        j_here = int(np.argmin(np.abs(shifts - state.shift_m)))
        s_near, m_near = space.tune_place(state, 0, f_hat, zeta, j_here)
        if m_near < lowest.misfit:
            lowest = MisfitPoint(misfit=m_near, frequency_hz=float(f_hat), shift_m=s_near)
    return lowest


def _tuned(space: _Space, start: RoundStart, state: ModelState) -> tuple:
    """A round's place (the start's, tuned, or the lower point's), damping, and its profile with the
    rivals: (state, grid index, damping, profile, rivals)."""
    model, grid, shifts = space.model, space.grid, space.shifts
    i = start.i
    if shifts.size > 1:                               # at the refined place (or the lower point's)
        place = space.tune_place(state, 0, grid[i], start.zeta, int(start.j))[0] if start.place is None else start.place
        state = state.at(place)
        i = int(np.argmin(space.profile(state, start.zeta, leave_out=False)[:, 0, 0]))
    zeta = space.best_damping(state, 0, grid[i])
    if shifts.size > 1:                               # at the damping chosen, with the rivals (the costly part)
        prof, places, there = model.profile_and_rivals(state, grid, zeta, np.append(shifts, state.shift_m),
                                                       RIVAL_EVERY)
        rivals = (places, there, grid[::RIVAL_EVERY])
    else:                                             # no place search: the profile at that damping, rivals here
        prof = space.profile(state, zeta)
        rivals = ([state.shift_m], prof[None, :, 0, 0], grid)
    return state, int(np.argmin(prof[:, 0, 0])), zeta, prof, rivals


def _round(space: _Space, start: RoundStart, state: ModelState) -> Round:
    """One round of the search from ``start`` (the bridge at ``state``'s place without a place search)."""
    model, options = space.model, space.options
    state, i, zeta, prof, rivals = _tuned(space, start, state)
    f_hat, best = space.tune_frequency(state, 0, i, zeta)
    second = _rival(space, state, prof, rivals, f_hat, zeta)
    # the noise's degrees of freedom: the effective sample count of what the best fit leaves; the plain
    # least squares' sum of squares is dominated by the strongest runs: its degrees of freedom by
    # Satterthwaite's approximation (of this fit's residual at the estimate: the plain fit's is close to it)
    left = model.fit_residuals(state, f_hat, zeta)
    run_dof = np.array([effective_samples(r) for r in left])
    dof = float(run_dof.sum())
    q = np.sum(left ** 2, axis=1)
    dof_power = _satterthwaite(q, run_dof, np.ones(q.size, bool))
    # the noise's precision of the estimate from the misfit's curvature, as in non-linear least
    # squares: var(log f) = 2·s² / m'' with s² = m / (dof − p) (m the unexplained share)
    h = float(np.log1p(options.step))
    around = model.misfits(state, f_hat * np.exp(np.array([-h, 0.0, h])), zeta, leave_out=False)
    curvature = (around[0, 0, 0] - 2.0 * best + around[2, 0, 0]) / h ** 2
    # the complex knots of T and the dynamic gain, one set per train
    n_parameters = 2 * model.n_groups * (options.n_knots + model.n_dynamic(state))
    n_par = n_parameters + 2
    curvature_std = (float(np.sqrt(2.0 * best / (dof - n_par) / curvature)) if curvature > 0 and dof > n_par
                     else float("inf"))
    lowest, place_std, place_range = NO_POINT, float("nan"), (float("nan"), float("nan"))
    if options.place_doubt:
        place_std, place_range, lowest = place_doubt(model, state, space.band_hz, f_hat, zeta, best, space.shifts, h,
                                                     n_par, dof)
    lowest = _lower_point(space, state, rivals, f_hat, zeta, lowest)
    return Round(start=start, state=state, i=i, zeta=zeta, profile=prof, f_hat=f_hat, best=best, rival=second,
                 run_dof=run_dof, run_sum_sq=q, dof=dof, dof_power=dof_power, power_at_estimate=float(around[1, 1, 0]),
                 curvature_std=curvature_std, n_parameters=n_parameters, place_std=place_std,
                 place_range=place_range, lowest=lowest)


def _restart_from(space: _Space, rnd: Round) -> RoundStart:
    """The next round's start at the round's lower point: its place and frequency, the round's damping."""
    lowest = rnd.lowest
    j = int(np.argmin(np.abs(space.shifts - lowest.shift_m)))
    i = int(np.argmin(np.abs(np.log(space.grid / lowest.frequency_hz))))
    return RoundStart(i, j, rnd.zeta, lowest.shift_m)


def _rounds(space: _Space, start: RoundStart, state: ModelState) -> Round:
    """The rounds: from ``start``, restarted from each lower point found (at most PLACE_RESTARTS
    times); the round with the least misfit, done again from its start if a later one ended higher."""
    rounds = []
    for restart in range(PLACE_RESTARTS + 1):
        rnd = _round(space, start, state)
        rounds.append(rnd)
        if not (restart < PLACE_RESTARTS and rnd.lowest.misfit < rnd.best * (1.0 - RESTART_GAIN)):
            break
        start = _restart_from(space, rnd)
    least = min(rounds, key=lambda r: r.best)        # the first of equal ones
    if least.best < rounds[-1].best:                  # an earlier round is the best: done again
        return _round(space, least.start, state)
    return rounds[-1]


def _jackknife(space: _Space, rnd: Round, plain: PlainFit) -> tuple:
    """The estimate with each run left out, per weighting: the best of its misfit
    (:func:`~ishm.numerics.jackknife_pick`, from each weighting's own minimum on its own profile),
    refined by a parabola in log f.  Returns (noise-weighted, plain) estimates (Hz) and whether any
    minimum taken lies at the grid's ends."""
    grid = space.grid
    n_run = rnd.run_dof.size
    n_par = rnd.n_parameters + 2
    profiles = (rnd.profile[:, 0], plain.profile)
    starts = (rnd.i, int(np.argmin(np.abs(np.log(grid / plain.f_hz)))))
    # what a run left out leaves: its effective samples fewer (the plain fit's by Satterthwaite)
    left_dof = [[rnd.dof - rnd.run_dof[k] for k in range(n_run)],
                [_satterthwaite(rnd.run_sum_sq, rnd.run_dof, np.arange(n_run) != k) for k in range(n_run)]]
    picks = [[jackknife_pick(profiles[w][:, 1 + k], starts[w], n_par, left_dof[w][k], JACKKNIFE_LEVEL)
              for k in range(n_run)] for w in (0, 1)]
    jack, jack_power = (np.array([parabolic_min(grid, profiles[w][:, 1 + k], j) for k, j in enumerate(picks[w])])
                        for w in (0, 1))
    ends = {0, grid.size - 1}
    at_edge = rnd.i in ends or starts[1] in ends or any(j in ends for j in picks[0])
    return jack, jack_power, at_edge


def search(model: BridgeModel, state: ModelState, band_hz: tuple, options: BridgeFitOptions) -> BridgeFit:
    """The bridge fit of ``model`` from ``state`` (the bridge at the frame's origin; its dynamic
    loads or not) over ``band_hz`` (Hz), as ``options`` asks: the explicit rounds of this module."""
    grid = np.exp(np.arange(np.log(band_hz[0]), np.log(band_hz[1]) + 1e-12, np.log1p(options.step)))
    zeta = float(np.median(options.damping))
    # the places the model can take (whole steps of its grid; places rounding alike count once): a place
    # search narrower than half a step is none
    space = _Space(model, band_hz, options, grid, model.places(state, options.shift_grid_m))
    shifts, start, (ip, j_p) = _start(space, state, zeta)
    space = _Space(model, band_hz, options, grid, shifts)
    plain = _plain_fit(space, state, ip, j_p, zeta)
    rnd = _rounds(space, start, state)
    jack, jack_power, at_edge = _jackknife(space, rnd, plain)
    f_hat, zeta, final = rnd.f_hat, rnd.zeta, rnd.state
    return BridgeFit(frequency_hz=float(f_hat), damping_ratio=float(zeta), unexplained=float(rnd.best),
                     second_unexplained=rnd.rival.misfit, second_frequency_hz=rnd.rival.frequency_hz,
                     second_shift_m=rnd.rival.shift_m, frequencies_hz=grid, profile=rnd.profile[:, 0, 0],
                     jackknife_hz=jack, fit_length_m=model.n_fit * model.dx, n_parameters=rnd.n_parameters,
                     dof=rnd.dof, speeds_m_s=model.speeds.copy(), shift_m=final.shift_m, at_edge=bool(at_edge),
                     grid_step=float(np.log1p(options.step)), power_weighted_hz=float(plain.f_hz),
                     power_weighted_jackknife_hz=jack_power, power_weighted_unexplained=float(plain.misfit),
                     power_weighted_unexplained_at_estimate=rnd.power_at_estimate, power_weighted_dof=rnd.dof_power,
                     curvature_rel_std=rnd.curvature_std, place_rel_std=rnd.place_std, place_range_hz=rnd.place_range,
                     dynamic_loads=model.n_dynamic(final) > 0,
                     bridge_response_m_s2=model.on_campaign(model.fitted_response(final, f_hat, zeta)),
                     transmissibility=model.transmissibility(final, f_hat, zeta))
