"""The options of a bridge fit (:func:`ishm.bridgefit.fit_bridge`), in one frozen dataclass."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ishm.errors import ParameterError

__all__ = ["DAMPING_GRID", "BridgeFitOptions"]

#: Damping ratios searched (the misfit is flat in ζ compared with f; a coarse set suffices).
DAMPING_GRID = (0.005, 0.01, 0.02, 0.04)


@dataclass(frozen=True)
class BridgeFitOptions:
    """How :func:`ishm.bridgefit.fit_bridge` fits: the model, its search and what it computes.

    Attributes
    ----------
    n_knots : int
        Knots of the vehicle transmissibility T(f) (log-spaced from half the band's lower limit
        to 1.5× its upper limit).
    step : float
        Relative step of the coarse frequency grid (0.015 = 1.5 %).
    damping : sequence of float
        Damping ratios tried at the coarse optimum, each between 0 and 1 exclusive (the search
        starts at their median).
    rel_tol : float
        Relative tolerance of the refined frequency.
    max_shift_m, shift_step_m : float
        The bridge's place in the campaign frame is searched within ±``max_shift_m`` (m) in steps
        of ``shift_step_m`` (m), then refined: the frame's origin is the mean of the reported entry
        positions, whose common error the cross-run alignment cannot see (3 m of GPS error per run
        leaves about 1.2 m over 6 runs; 2 m moves a 17 m bridge's estimate by 7 %).
        ``max_shift_m`` = 0: no place search; otherwise 0 < ``shift_step_m`` ≤ ``max_shift_m``.
        Places are whole steps of the campaign's position grid: a search narrower than half a
        step is none.
    axle_mass_ratio : float
        Each axle's unsprung mass over the first mode's modal mass μL/2 (≥ 0).  If positive, the
        axles are moving masses as well as forces
        (:func:`~ishm.bridgefit.response.moving_mass_response`): the frequency fitted is then the
        unloaded one.  0 (moving forces): an effective loaded frequency.
    axle_mass_matrices : sequence of callable or None
        Instead of ``axle_mass_ratio``: for each crossing, a function of frequency (Hz) giving the
        real mass matrix over its axles (in the order of its train geometry) divided by the modal
        mass, e.g. the train's apparent mass (:func:`ishm.loading.axle_apparent_mass`).  The added
        modal mass at each step is then φᵀ·A·φ, A taken where the loaded bridge vibrates,
        f/sqrt(1 + a(t)) for a candidate f (the mass the suspended bodies add depends on the
        frequency).
    scan_all_shifts : bool
        Search the bridge's place and the frequency jointly over the whole shift grid (global),
        instead of the place at the frequency that fits best at the reported place (local, the
        default).  The moving-force model's deepest valley on short spans can be the frequency
        with a bogie on the span, where the local search keeps to the reported place.  Either
        search goes on from any lower misfit found within 10 % of the estimate at another place
        (:data:`~ishm.bridgefit.search.PLACE_RESTARTS`): it ends at the least misfit near where it
        began.
    dynamic_loads : bool
        Drive the bridge by the axles' dynamic loads too (the run's train-mean bogie acceleration
        as the other runs predict it, at each axle, with a complex gain fitted; item 5 of
        :mod:`ishm.bridgefit`).  Where that prediction is zero (smooth rails: no cancellation)
        the term is left out and :attr:`BridgeFit.n_parameters` counts T's knots alone.  False:
        the axles' weight alone, as constant moving forces (a comparison).
    bridge_response_m_s2 : ndarray or None
        With the dynamic loads: the bogies' bridge-induced acceleration (run fitted, campaign
        position), m/s², to take out of their stand-in (another fit's
        :attr:`BridgeFit.bridge_response_m_s2` of the same campaign, e.g. the moving-force fit's
        for the moving-mass one).  None: the fit of the weight alone is made first for it (and
        returned as :attr:`BridgeFit.weight_only`).
    whiten : bool
        Weigh each run's residual and the model's columns by the inverse of its noise's amplitude
        spectrum (the floor measured in the control window plus the model's error) and each run by
        its noise (:mod:`ishm.bridgefit.whiten`): least squares with the floor and the model's error
        as the noise (the default).  False: every wavenumber alike and every run counting equally.
    place_doubt : bool
        Scan the place's uncertainty (:attr:`BridgeFit.place_rel_std`).  False when only the
        fit's misfit is needed: ``place_rel_std`` is then NaN and ``place_range_hz`` (NaN, NaN)
        (not computed), and the search goes on from lower misfits the rivals' scan and the place
        tuned again find, not from the scan's (a fit to compare with one made with it should be
        made with it too).

    Raises
    ------
    ParameterError
        For a place search whose step is not within its range, no damping ratio or one not
        between 0 and 1, a negative or non-finite ``axle_mass_ratio``, or both ways of giving the
        axles' mass at once.
    """

    n_knots: int = 6
    step: float = 0.015
    damping: tuple = DAMPING_GRID
    rel_tol: float = 2e-4
    max_shift_m: float = 4.0
    shift_step_m: float = 1.0
    axle_mass_ratio: float = 0.0
    axle_mass_matrices: tuple | None = None
    scan_all_shifts: bool = False
    dynamic_loads: bool = True
    bridge_response_m_s2: np.ndarray | None = dataclasses.field(default=None, repr=False)
    place_doubt: bool = True
    whiten: bool = True

    def __post_init__(self):
        try:
            damping = tuple(float(z) for z in self.damping)
        except (TypeError, ValueError):
            damping = ()
        if not damping or not all(0 < z < 1 for z in damping):
            raise ParameterError(f"damping={self.damping!r}: give one or more damping ratios between 0 and 1, "
                                 "exclusive (the modal response is that of a damped, underdamped mode)")
        object.__setattr__(self, "damping", damping)
        if self.axle_mass_matrices is not None:
            object.__setattr__(self, "axle_mass_matrices", tuple(self.axle_mass_matrices))
        max_shift_m, shift_step_m = self.max_shift_m, self.shift_step_m
        if not (max_shift_m == 0 or (np.isfinite(max_shift_m) and np.isfinite(shift_step_m)
                                     and 0 < shift_step_m <= max_shift_m)):
            raise ParameterError(f"max_shift_m={float(max_shift_m)!r} and shift_step_m={float(shift_step_m)!r} (m): give "
                                 "max_shift_m = 0 (no place search) or a step 0 < shift_step_m <= max_shift_m")
        if not (np.isfinite(self.axle_mass_ratio) and self.axle_mass_ratio >= 0):
            raise ParameterError(f"axle_mass_ratio={float(self.axle_mass_ratio)!r} must be a finite ratio >= 0 "
                                 "(0: moving forces)")
        if self.axle_mass_matrices is not None and self.axle_mass_ratio > 0:
            raise ParameterError("give the axles' mass as axle_mass_ratio or as axle_mass_matrices, not both")

    @property
    def shift_grid_m(self) -> np.ndarray:
        """The places of the place search before rounding to the model's grid, m (0 alone without one)."""
        if self.max_shift_m > 0:
            return np.arange(-self.max_shift_m, self.max_shift_m + 1e-9, self.shift_step_m)
        return np.zeros(1)
