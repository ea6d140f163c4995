"""Fit a bridge model to the cross-run residuals: the frequency that explains what the bridge added.

After :func:`ishm.crossrun.cancel_track` each run's residual on the bridge is
what the bridge added at that run's speed, seen through the vehicle and
through the cancellation itself (each run's prediction used the other runs'
bridge responses too).  Both are linear, so a candidate bridge predicts the
residuals up to the vehicle's frequency response
(:class:`~ishm.bridgefit.model.BridgeModel`):

1. the first bending mode (frequency f, damping ratio ζ, unit modal mass)
   driven by the train's axles as moving forces, every axle the same load
   (the fitted amplitude absorbs the level): modal coordinate q(t) for every
   run from its axle geometry, speed and (refined) entry time
   (:mod:`~ishm.bridgefit.response`, :mod:`~ishm.bridgefit.placement`);
2. the contact displacement each bogie rides on, φ(x)·q(t) under each of its
   axles (φ the mode shape sin(πx/L)), averaged over the bogie's axles and
   over the instrumented bogies exactly as the train mean averages them;
3. the vehicle: contact displacement to bogie acceleration, −(2πf)²·T(f), with
   the transmissibility T(f) unknown — a complex piecewise-linear function
   of log f with ``n_knots`` knots, the same for all runs (the same bogies),
   fitted by linear least squares for every candidate (:mod:`~ishm.bridgefit.lsq`).
   T must be smooth compared with the bridge's resonance: a T free to vary as
   fast as the ratio of two bridge responses could turn any candidate into
   the true one.  Six knots over half the band's lower limit to 1.5× its
   upper limit (about ×1.6 apart) follow a suspension resonance of 10-30 %
   damping but not a bridge resonance of a few per cent;
4. the cancellation: the same filters that produced the residuals, applied
   to the predicted bogie responses (:attr:`CancelledCampaign.filters`), so
   the model's residual is compared with the data's residual;
5. the axles' dynamic loads: each axle presses on the deck with its weight
   plus the inertia of what it carries, and on irregular track the bridge's
   response to that part, near its resonance, can be nearly as large as its
   response to the weight.  The bogies measure it: each axle's dynamic load
   is taken as the run's train-mean bogie acceleration, with the bogies'
   geometric filter divided out and read where the sensors were over the
   axle (:func:`~ishm.bridgefit.geometry.sensor_geometry`), a second moving
   load (:meth:`~ishm.bridgefit.model.BridgeModel.dynamic_loads`) whose
   bridge response reaches the bogies through one complex gain fitted with
   T's knots (2 more real parameters; T times that gain taken as constant:
   the bridge passes its response near its resonance).  The train mean
   stands for every axle (the same track at the same speed), also for bogies
   without sensors.  Only what the other runs predict of it enters (the
   cancellation's prediction: the response to the track): the run's own
   bridge-induced part is the data being fitted, and with a free gain it
   would act as a mass on the bridge and trade off with the frequency.  The
   other runs' records on the bridge hold their bridge responses too, and
   these reach the prediction through the filters; so the fit of the weight
   alone is made first, and its fitted bridge-induced response, through the
   same filters, is taken out of the prediction
   (:meth:`~ishm.bridgefit.model.BridgeModel.cleaned`).
   The geometric filter: a bogie's frame rides its axles, so its sensors
   see the rail through them, a pair either side of the centre (the train
   mean) through cos(πκ·wheelbase) in wavenumber κ: nothing at twice the
   wheelbase or at two thirds of it, the sign reversed between, while each
   wheelset's inertia loads the deck wherever it is.  Where the bridge's
   frequency meets wavelengths of about the wheelbase (short spans: 18 Hz
   at 100-180 km/h is 1.5-2.8 m, the Shinkansen's 2.5 m) a stand-in read
   where each axle's bogie was, the filter left in, changes sign between
   runs, which one gain cannot follow: the filter is divided out
   (Wiener-regularised, :data:`GEOMETRY_FLOOR`).  Where a run meets the
   bridge's frequency at wavelengths its bogies barely see (near twice the
   wheelbase), the loads there are not measured at all: no stand-in can
   give them.

The quasi-static deflection is in the model (the forces' static response)
and cancels in both, like everything fixed in position.  For every
candidate the share of the residual power on the bridge that the best T(f)
leaves unexplained is the misfit; the frequency and damping with the least
misfit are the estimate, found by an explicit search over the bridge's place,
frequency and damping (:mod:`~ishm.bridgefit.search`).

6. the noise (``BridgeFitOptions(whiten=False)`` leaves it out): what the
   runs do not share (wheel roughness new in every run, out-of-roundness at a
   new angle, sensor noise) is the residual's floor,
   which the control window off the bridge measures, and it is far from
   white (the bogies' own modes carry most of it).  Each run's residual and
   the model's columns are divided, wavenumber by wavenumber, by the
   amplitude spectrum of its noise: the floor plus a flat share of what the
   run shows on the bridge for the model's own error
   (:mod:`~ishm.bridgefit.whiten`).  Where the floor is a small share of it,
   as on smooth rails, the weighing is flat.

Each run counts by its noise (:func:`~ishm.bridgefit.whiten.noise_weights`):
its floor plus the model's error, a share of what the bridge adds above the
floor.  Where the floor is small every run counts equally (its residual
normalised by its own power): what the model misses (interaction with the
vehicle, the train's mass) grows with the bridge response, so a plain least
squares would let the runs near a resonance speed, with 10-40× the residual
power of the others, decide alone — and they can place the "bridge" where
the bogies bounce.  Where the floor is not small, a run barely above it
counts for less than one the bridge rises far above.  The plain
least-squares estimate is fitted alongside (both weightings come out of
every evaluation; it gets its own bridge place and damping) as a check.  By
default the train's mass on the bridge is not in the model (moving forces),
so the estimate is an effective *loaded* frequency; given each axle's
unsprung mass over the modal mass (``axle_mass_ratio``), or the train's
apparent mass matrix over the axles at each frequency
(``axle_mass_matrices``, :func:`ishm.loading.apparent_mass`: the bodies'
share through the suspension), the axles are moving masses too and the
estimate is the unloaded frequency (:class:`BridgeFitOptions`).
Frequencies in Hz, lengths in m, speeds in m/s, times in s.
"""

from ishm.bridgefit.fit import fit_bridge
from ishm.bridgefit.geometry import GEOMETRY_FLOOR
from ishm.bridgefit.options import DAMPING_GRID, BridgeFitOptions
from ishm.bridgefit.place_doubt import PLACE_LEVEL, RIVAL_RATIO, is_rival
from ishm.bridgefit.result import BridgeFit
from ishm.bridgefit.search import JACKKNIFE_LEVEL, PLACE_RESTARTS, RESTART_GAIN, RIVAL_EVERY
from ishm.numerics import better_fit_p_value

__all__ = ["BridgeFit", "BridgeFitOptions", "fit_bridge", "better_fit_p_value", "is_rival", "DAMPING_GRID",
           "GEOMETRY_FLOOR", "JACKKNIFE_LEVEL", "PLACE_LEVEL", "PLACE_RESTARTS", "RESTART_GAIN", "RIVAL_EVERY",
           "RIVAL_RATIO"]
