"""Cut a journey recording into crossings: one per bridge passage, with the speed profile from the position stream.

:func:`cut_journey` finds every passage of every bridge of the register in
the train's path (:mod:`ishm.journey.track`), fits the leading axle's motion
through it, and cuts the accelerometer channels from the leading axle
``approach_m`` before the bridge to the last axle ``exit_m`` after it.  A
passage becomes a :class:`ishm.Crossing` — constant speed when the fixes show
no change of speed, else with its :class:`ishm.crossing.SpeedProfile` — or is
listed with the reason it was not cut: too slow, too fast, the train stops on
the bridge, its speed varies by more than ``ishm identify`` takes
(:data:`ishm.identification.validate.MAX_SPEED_VARIATION` over the record),
a dropout of the position stream over it, or no record of it.
:func:`write_cut` writes the crossings (one folder per bridge, each with a
``manifest.json`` that ``ishm identify FOLDER`` reads) and ``cut.json``,
the listing of every passage, last.  :func:`cut_recordings` cuts several
recordings (several days) into one result, the passages numbered per bridge,
so that a bridge's folder holds a campaign.
"""

from __future__ import annotations

import csv
import io
import json
import logging
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ishm.crossing import Crossing, SpeedProfile, TrainGeometry
from ishm.errors import ParameterError
from ishm.identification.validate import MAX_SPEED_VARIATION
from ishm.io.atomic import atomic_write
from ishm.journey.gps import Fixes, fixes_from_recording
from ishm.journey.odometer import OdometerError, StartChainage, chainage_path, distance_stream, gps_tie, tie_path
from ishm.journey.recording import Recording
from ishm.journey.register import BridgeRegister, RegisteredBridge
from ishm.journey.track import LinePath, fit_motion, line_path, support_passes

__all__ = ["CutOptions", "Passage", "CutResult", "cut_journey", "cut_recordings", "write_cut", "cancellation_track_m",
           "cut_folder_names", "check_cut_folder", "CUT_FORMAT"]

logger = logging.getLogger(__name__)

#: The ``format`` of ``cut.json``.
CUT_FORMAT = "ishm-cut"


@dataclass(frozen=True)
class CutOptions:
    """How passages are cut and judged (lengths in m, speeds in km/h, times in s).

    approach_m, exit_m
        Track recorded before the leading axle reaches the bridge and after
        the last axle leaves it.
    min_speed_kmh, max_speed_kmh
        Passages whose mean speed on the bridge is outside are listed, not cut.
    stop_speed_kmh
        A speed under this while any axle is on the bridge is a stop.
    max_gap_s
        A gap between fixes longer than this is a dropout; a passage with one
        is listed, not cut.
    max_jump_speed_kmh
        Fixes reached faster than this are jumps (:func:`ishm.journey.track.line_path`).
    max_lateral_m
        The path must come this close to a support for the train to pass it.
    antenna_offset_m
        Distance of the GPS antenna (or odometer reference) behind the leading axle.
    knot_step_s
        Spacing of a speed profile's knots.
    """

    approach_m: float = 120.0
    exit_m: float = 60.0
    min_speed_kmh: float = 20.0
    max_speed_kmh: float = 360.0
    stop_speed_kmh: float = 2.0
    max_gap_s: float = 3.0
    max_jump_speed_kmh: float = 400.0
    max_lateral_m: float = 30.0
    antenna_offset_m: float = 0.0
    knot_step_s: float = 0.5

    def __post_init__(self):
        for name in ("approach_m", "exit_m", "min_speed_kmh", "max_speed_kmh", "stop_speed_kmh", "max_gap_s",
                     "max_jump_speed_kmh", "max_lateral_m", "knot_step_s"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ParameterError(f"{name}={float(v):g} must be a finite number > 0")
        if not np.isfinite(self.antenna_offset_m):
            raise ParameterError(f"antenna_offset_m={float(self.antenna_offset_m):g} must be finite")
        if self.min_speed_kmh >= self.max_speed_kmh:
            raise ParameterError(f"min_speed_kmh={self.min_speed_kmh:g} must be below max_speed_kmh="
                                 f"{self.max_speed_kmh:g}")


@dataclass
class Passage:
    """One passage of a bridge: cut into ``crossing``, or not, with ``reason``."""

    bridge_id: str
    number: int
    entry_time: str | None
    speed_kmh: float | None
    crossing: Crossing | None = None
    reason: str | None = None
    notes: list = field(default_factory=list)
    file: str | None = None
    recording: str | None = None

    def to_dict(self) -> dict:
        return {"bridge_id": self.bridge_id, "passage": self.number, "status": "cut" if self.reason is None
                else "skipped", "entry_time": self.entry_time, "speed_kmh": self.speed_kmh, "reason": self.reason,
                "notes": list(self.notes), "file": self.file, "recording": self.recording,
                **({} if self.crossing is None else {
                    "entry_time_uncertainty_s": self.crossing.extra.get("entry_time_uncertainty_s"),
                    "position_uncertainty_m": self.crossing.extra.get("position_uncertainty_m"),
                    "speed_varies": self.crossing.speed_profile is not None})}


@dataclass
class CutResult:
    """Every passage found, in time order, and what was noted about the position stream.

    ``source`` names the recording; ``recordings`` lists every recording cut
    (one, or several for :func:`cut_recordings`, whose dropouts and notes
    then name the recording they belong to).
    """

    passages: list
    dropouts: list
    notes: list
    source: str
    recordings: tuple = ()

    @property
    def crossings(self) -> list:
        return [p.crossing for p in self.passages if p.crossing is not None]

    @property
    def skipped(self) -> list:
        return [p for p in self.passages if p.reason is not None]


def cancellation_track_m(span_m: float, train: TrainGeometry) -> tuple:
    """Track (m) the cross-run cancellation needs before the bridge and after it, for its default settings.

    Before: the leading axle ``span + wheelbase + 30`` m ahead of the bridge
    (a held-out control window as long as the bridge window, the filter's
    reach and the 12 m search for each run's position); after: every bogie's
    first axle ``wheelbase + 20`` m past the bridge's far support.
    """
    wheelbase = max((float(np.ptp(train.axle_distances_m[train.axles_of_bogie(b)])) for b in train.bogies),
                    default=0.0)
    return span_m + wheelbase + 30.0, wheelbase + 20.0


def cut_journey(recording: Recording, register: BridgeRegister, *, fixes: Fixes | None = None,
                train: TrainGeometry | None = None, channels=None, options: CutOptions | None = None,
                first_passage: dict | None = None, start_chainage: StartChainage | None = None) -> CutResult:
    """Every passage of every bridge of ``register`` in ``recording``, cut or listed with its reason.

    The position comes from GPS fixes or a chainage stream, or from a
    travelled-distance stream (:mod:`ishm.journey.odometer`) placed by
    ``start_chainage`` (a register by chainage) or tied to the GPS fixes (a
    register by coordinates; each passage's tie in its position fit).

    Parameters
    ----------
    recording : Recording
    register : BridgeRegister
    fixes : Fixes or None
        The position stream; ``None`` takes the recording's own (latitude and
        longitude, or chainage channels).
    start_chainage : StartChainage or None
        The anchor of the recording's travelled-distance stream by chainage.
    train : TrainGeometry or None
        The train as it runs; ``None`` takes the recording's.
    channels : sequence of str or None
        Acceleration channels to cut (default: all); they must share one
        sampling rate.
    options : CutOptions
    first_passage : dict or None
        Bridge id -> the number of its first passage here (default 1): for
        passages numbered on across several recordings.

    Raises
    ------
    ParameterError
        No position stream, no train, channels at different rates, a
        register whose positions are not of the stream's kind, a lasting jump
        of the position stream.
    OdometerError
        A travelled distance with no anchor (neither ``start_chainage`` nor
        GPS fixes with a register by coordinates), ``start_chainage`` with a
        register by coordinates or without a distance stream, a distance that
        runs backwards or jumps.
    """
    opts = options or CutOptions()
    stream = distance_stream(recording, max_gap_s=opts.max_gap_s, max_speed_kmh=opts.max_jump_speed_kmh)
    fixes = _position_fixes(recording, register, fixes, stream, start_chainage)
    train = train or _recording_train(recording)
    chans = _cut_channels(recording, channels)
    first = first_passage or {}
    passages = []
    if start_chainage is not None:
        path = chainage_path(stream, start_chainage)
        dropouts, notes = path.dropouts, []
        for bridge in register.bridges:
            for number, (t_pass, s_first, sign) in enumerate(_bridge_passes(path, bridge, opts),
                                                             start=int(first.get(bridge.id, 1))):
                passages.append(_passage(recording, chans, train, bridge, number, path, t_pass, s_first, sign, opts))
    else:
        if fixes.is_gps == register.by_chainage:
            raise ParameterError(f"{register.source} gives the supports by "
                                 f"{'chainage' if register.by_chainage else 'coordinates'} but the position stream of "
                                 f"{fixes.source} is {'GPS' if fixes.is_gps else 'chainage'}; give a register of the "
                                 "stream's kind")
        path = line_path(fixes, max_gap_s=opts.max_gap_s, max_speed_kmh=opts.max_jump_speed_kmh)
        tied = stream is not None and fixes.is_gps
        dropouts, notes = (stream.dropouts, path.notes + [
            f"GPS dropout of {b - a:.1f} s ({a:.1f}-{b:.1f} s after the start): bridged by the travelled distance"
            for a, b in path.dropouts]) if tied else (path.dropouts, path.notes)
        for bridge in register.bridges:
            for number, (t_pass, s_first, sign) in enumerate(_bridge_passes(path, bridge, opts),
                                                             start=int(first.get(bridge.id, 1))):
                if tied:
                    passages.append(_tied_passage(recording, chans, train, bridge, number, path, stream, t_pass,
                                                  s_first, opts))
                else:
                    passages.append(_passage(recording, chans, train, bridge, number, path, t_pass, s_first, sign,
                                             opts))
    passages.sort(key=lambda p: p.entry_time or "")
    for p in passages:
        p.recording = recording.source
    for p in passages:
        if p.reason is not None:
            logger.warning("%s passage %d (%s): not cut: %s", p.bridge_id, p.number, p.entry_time, p.reason)
    return CutResult(passages, dropouts, notes, recording.source, (recording.source,))


def _position_fixes(recording: Recording, register: BridgeRegister, fixes, stream, start_chainage):
    """The GPS or chainage fixes the cut places the train by (None when ``start_chainage`` anchors the distance),
    with every mismatch of stream, anchor and register refused."""
    if start_chainage is not None:
        if stream is None:
            raise OdometerError(f"{recording.source}: a start chainage (--start-chainage) is given but the recording "
                                "has no travelled-distance stream (a channel named distance, distance_m, travelled_m, "
                                "..., or one chosen with --distance-channel)")
        if not register.by_chainage:
            raise OdometerError(f"a start chainage (--start-chainage) places the travelled distance by chainage, but "
                                f"{register.source} gives the supports by coordinates; give a register by chainage "
                                "(support1_km, support2_km), or leave --start-chainage out to tie the distance to the "
                                "GPS fixes")
        if fixes is not None:
            raise OdometerError(f"{recording.source}: both a GPS log and a start chainage are given; the start chainage "
                                "places the travelled distance on a register by chainage: leave the GPS log out")
        return None
    pos = recording.position_channels()
    if fixes is None and (("latitude" in pos and "longitude" in pos) or "chainage" in pos or stream is None):
        fixes = fixes_from_recording(recording)
    if stream is None:
        return fixes
    if fixes is not None and fixes.is_gps and not register.by_chainage:
        return fixes                                        # the distance is tied to the GPS fixes
    if fixes is not None and not fixes.is_gps and register.by_chainage:
        logger.info("%s: the chainage channel places the train; the travelled distance (channel %r) is not used",
                    recording.source, stream.channel)
        return fixes
    raise OdometerError(f"{recording.source}: the position stream is a travelled distance (channel "
                        f"{stream.channel!r}) with no anchor on the line: give --start-chainage KM and "
                        "--chainage-direction up|down with a register by chainage, or GPS fixes (latitude/longitude "
                        "channels or --gps LOG) with a register by coordinates")


def _tied_passage(recording, chans, train, bridge, number, gps_path, stream, t_pass, s_first, opts) -> Passage:
    """One passage placed by the travelled distance tied to the GPS fixes around the bridge."""
    try:
        tie = gps_tie(stream, gps_path, s_first, t_pass)
    except OdometerError as exc:
        entry_text = recording.absolute_time(t_pass).isoformat().replace("+00:00", "Z")
        return Passage(bridge.id, number, entry_text, None, reason=str(exc))
    path = tie_path(stream, tie)
    t_odo = float(np.interp(s_first, np.maximum.accumulate(path.s_m), path.times_s))
    note = (f"placed by the travelled distance tied to {tie.n_fixes} GPS fixes: scale {tie.scale:.5f} "
            f"+- {float(np.sqrt(tie.cov[1, 1])):.5f}, residual {tie.residual_rms_m:.2f} m rms")
    gaps = [g for g in gps_path.dropouts if g[1] > t_odo - 30.0 and g[0] < t_odo + 30.0]
    notes = [f"GPS dropout of {b - a:.1f} s ({a:.1f}-{b:.1f} s after the start) near the bridge: bridged by "
             "the travelled distance" for a, b in gaps]
    return _passage(recording, chans, train, bridge, number, path, t_odo, s_first, 1, opts, notes=notes,
                    placement=note)


def cut_recordings(sources, register: BridgeRegister, *, train: TrainGeometry | None = None, channels=None,
                   options: CutOptions | None = None) -> CutResult:
    """The passages of several recordings in one result, numbered per bridge in the order of the recordings.

    Parameters
    ----------
    sources : iterable of (Recording, Fixes or None) or (Recording, Fixes or None, StartChainage or None)
        Each recording with its position stream (None: its own channels) and
        the anchor of its travelled distance by chainage, if any; taken one at
        a time, so a generator that reads each file when asked keeps one
        recording in memory.
    register, train, channels, options
        As for :func:`cut_journey`, for every recording.

    Returns
    -------
    CutResult
        Every passage of every recording in time order; the dropouts (s since
        their recording's start) and the notes of the position streams, each
        naming its recording when there are several.

    Raises
    ------
    ParameterError
        As :func:`cut_journey`, for the first recording that fails; nothing
        is returned (and so nothing written) then.
    """
    counts: dict = {}
    passages, results = [], []
    for source in sources:
        recording, fixes, start = (tuple(source) + (None,))[:3]
        result = cut_journey(recording, register, fixes=fixes, train=train, channels=channels, options=options,
                             first_passage={b: n + 1 for b, n in counts.items()}, start_chainage=start)
        for p in result.passages:
            counts[p.bridge_id] = max(counts.get(p.bridge_id, 0), p.number)
        passages += result.passages
        results.append(result)
    if not results:
        raise ParameterError("no recording to cut")
    if len(results) == 1:
        return results[0]
    passages.sort(key=lambda p: p.entry_time or "")
    dropouts = [(a, b, r.source) for r in results for a, b in r.dropouts]
    notes = [f"{r.source}: {n}" for r in results for n in r.notes]
    return CutResult(passages, dropouts, notes, f"{len(results)} recordings", tuple(r.source for r in results))


def _recording_train(recording: Recording) -> TrainGeometry:
    d = recording.train
    if isinstance(d, dict) and "axle_distances_m" in d:
        return TrainGeometry.from_dict(d)
    raise ParameterError(f"{recording.source} does not describe its train's axles; give the train with --train "
                         "PRESET|FILE.toml")


def _cut_channels(recording: Recording, names) -> list:
    chans = list(recording.acceleration_channels()) if names is None else [recording.channel(n) for n in names]
    if not chans:
        raise ParameterError(f"{recording.source} has no acceleration channel to cut")
    bad = [c.name for c in chans if c.quantity != "acceleration" or c.fs_hz is None]
    if bad:
        raise ParameterError(f"{recording.source}: channel(s) {bad} are not uniformly sampled accelerations")
    rates = {(c.fs_hz, c.t0_s, c.n_samples) for c in chans}
    if len(rates) > 1:
        raise ParameterError(f"{recording.source}: the channels to cut have different sampling rates or time bases "
                             f"({', '.join(sorted({f'{c.fs_hz:g} Hz' for c in chans}))}); choose channels of one "
                             "rate with --channels")
    return chans


def _bridge_passes(path: LinePath, bridge: RegisteredBridge, opts: CutOptions) -> list:
    """(time, position of the first support along the line, sign) of each passage of ``bridge``."""
    if bridge.by_chainage:
        p1, p2 = bridge.support1_km * 1000.0, bridge.support2_km * 1000.0
    else:
        p1, p2 = bridge.support1_latlon, bridge.support2_latlon
    first = support_passes(path, p1, max_lateral_m=opts.max_lateral_m)
    second = support_passes(path, p2, max_lateral_m=opts.max_lateral_m)
    out = []
    for t1, s1, sign1 in first:
        near = [(abs(t2 - t1), t2, s2, sign2) for t2, s2, sign2 in second if abs(t2 - t1) < 600.0 and sign2 == sign1]
        if not near:
            continue
        _, t2, s2, sign2 = min(near)
        out.append((t1, s1, sign1) if t1 <= t2 else (t2, s2, sign2))
    return out


def _passage(recording, chans, train, bridge, number, path, t_pass, s_first, sign, opts, *, notes=(),
             placement=None) -> Passage:
    """One passage: its motion fitted, judged, and cut (or its reason).

    ``notes`` (warnings) and ``placement`` (how a travelled distance was placed, logged as information) go into
    the crossing's notes.
    """
    span = bridge.span_m
    x_fix = sign * (path.s_m - s_first) + opts.antenna_offset_m
    if path.from_distance:                  # a travelled distance runs one way (checked): no turn to look for
        local = np.abs(path.times_s - t_pass) < 600.0
        margin_s = 2.0 * float(np.median(np.diff(path.times_s)))
    else:
        local = _forward_run(path, sign * (path.s_smooth_m - s_first), t_pass)
        margin_s = 3.0
    t_loc = path.times_s[local]
    x_loc = np.maximum.accumulate(sign * (path.s_smooth_m[local] - s_first) + opts.antenna_offset_m)
    x_end = span + train.length_m + opts.exit_m
    t_lo = float(np.interp(-opts.approach_m, x_loc, t_loc))
    t_hi = float(np.interp(x_end, x_loc, t_loc))
    entry_text = recording.absolute_time(t_pass).isoformat().replace("+00:00", "Z")
    skipped = Passage(bridge.id, number, entry_text, None)
    gap = [g for g in path.dropouts if g[1] > t_lo - 1.0 and g[0] < t_hi + 1.0]
    if gap:
        a, b = gap[0]
        stream = "travelled-distance" if path.from_distance else "GPS"
        skipped.reason = f"{stream} dropout of {b - a:.1f} s ({a:.1f}-{b:.1f} s after the start) over the passage"
        return skipped
    use = local & (path.times_s >= t_lo - margin_s) & (path.times_s <= t_hi + margin_s)
    if use.sum() < 4:
        skipped.reason = f"only {int(use.sum())} position fix(es) over the passage; at least 4 are needed"
        return skipped
    motion = fit_motion(path.times_s[use], x_fix[use], path.sigma_m[use])
    t_on = float(np.interp(0.0, x_loc, t_loc))
    t_off = float(np.interp(span + train.length_m, x_loc, t_loc))
    v_on = motion.speed_m_s(np.linspace(t_on, t_off, 50)) * 3.6
    skipped.speed_kmh = round(float(np.mean(v_on)), 3)
    reason = _speed_reason(v_on, opts)
    if reason is not None:
        skipped.reason = reason
        return skipped
    return _cut(recording, chans, train, bridge, number, motion, t_lo, t_hi, opts, entry_text, skipped.speed_kmh,
                path, list(notes), placement)


def _forward_run(path: LinePath, x_m: np.ndarray, t_pass: float, *, window_s: float = 600.0) -> np.ndarray:
    """Mask of the fixes of the run through a passage: within ``window_s`` of ``t_pass`` (s), from the turn
    before it to the turn after it, so that a train running back along the line (a shuttle) is not mixed in.

    ``x_m`` are the smoothed positions (m) counted in the passage's direction of travel; a turn is where
    they fall back by more than ``max(10 m, 4 sigma)`` from their extreme.
    """
    t = path.times_s
    near = np.flatnonzero(np.abs(t - t_pass) < window_s)
    tol = max(10.0, 4.0 * float(np.max(path.sigma_m[near])))
    k = int(near[np.argmin(np.abs(t[near] - t_pass))])
    low = k
    for i in range(k - 1, int(near[0]) - 1, -1):                # back in time: the positions fall to the turn
        if x_m[i] > x_m[low] + tol:
            break
        if x_m[i] <= x_m[low]:
            low = i
    high = k
    for i in range(k + 1, int(near[-1]) + 1):                    # on in time: they rise to the next turn
        if x_m[i] < x_m[high] - tol:
            break
        if x_m[i] >= x_m[high]:
            high = i
    mask = np.zeros(t.size, bool)
    mask[low:high + 1] = True
    return mask


def _speed_reason(v_on_kmh: np.ndarray, opts: CutOptions) -> str | None:
    if np.min(v_on_kmh) < opts.stop_speed_kmh:
        return f"the train stops on the bridge (speed down to {max(float(np.min(v_on_kmh)), 0.0):.1f} km/h)"
    mean = float(np.mean(v_on_kmh))
    if mean < opts.min_speed_kmh:
        return f"too slow: {mean:.1f} km/h on the bridge, under --min-speed {opts.min_speed_kmh:g} km/h"
    if mean > opts.max_speed_kmh:
        return f"too fast: {mean:.1f} km/h on the bridge, over --max-speed {opts.max_speed_kmh:g} km/h"
    return None


def _cut(recording, chans, train, bridge, number, motion, t_lo, t_hi, opts, entry_text, speed_kmh, path,
         notes, placement=None) -> Passage:
    """The crossing of one judged passage, with what is short of the cancellation's needs noted.

    The position's uncertainty is the motion fit's and, for a travelled distance, its anchor's, in quadrature.
    """
    ch0 = chans[0]
    i0 = max(0, int(np.ceil((t_lo - ch0.t0_s) * ch0.fs_hz)))
    i1 = min(ch0.n_samples - 1, int(np.floor((t_hi - ch0.t0_s) * ch0.fs_hz)))
    passage = Passage(bridge.id, number, entry_text, speed_kmh)
    if i1 - i0 < 2:
        passage.reason = "the accelerometer channels do not record this passage"
        return passage
    t_first = ch0.t0_s + i0 / ch0.fs_hz
    t_last = ch0.t0_s + i1 / ch0.fs_hz
    t_entry = _entry_time(motion, t_lo, t_hi)
    v_entry = float(motion.speed_m_s(t_entry))
    sigma_fit = float(motion.position_sigma_m(t_entry)[0])
    sigma_anchor = float(path.anchor_sigma_at(t_entry)[0])
    sigma_x = float(np.hypot(sigma_fit, sigma_anchor))
    notes = notes + _track_notes(motion, train, bridge.span_m, t_first, t_last)
    fit = {"degree": motion.degree, "n_fixes": motion.n_fixes, "residual_rms_m": round(motion.residual_rms_m, 3),
           "stated_sigma_scaled_by": round(motion.scaled_by, 3)}
    if path.anchor is not None:
        fit["anchor"] = {**path.anchor, "anchor_sigma_m": round(sigma_anchor, 4)}
        if path.anchor["kind"] == "start_chainage":
            travelled = float(np.interp(t_entry, path.times_s, np.abs(path.s_m - path.s_m[0])))
            placement = (f"placed by the travelled distance from --start-chainage {path.anchor['chainage_km']:g} km "
                         f"({path.anchor['direction']}): position error {sigma_anchor:.1f} m from "
                         f"{path.anchor['sigma_m']:g} m at the start (--odometer-sigma) and "
                         f"{path.anchor['scale_sigma_pct']:g} % of the {travelled:.0f} m travelled "
                         "(--odometer-scale-sigma)")
    if motion.scaled_by > 1.5:
        notes.append(f"the fixes scatter {motion.scaled_by:.1f}x more than their stated error: the position "
                     "uncertainty is scaled up to match")
    profile = None
    if motion.degree > 1:
        knots = np.unique(np.concatenate([np.arange(t_first, t_last, opts.knot_step_s), [t_last]]))
        profile = SpeedProfile(knots - t_first, motion.position_m(knots), motion.speed_m_s(knots),
                               np.hypot(motion.position_sigma_m(knots), path.anchor_sigma_at(knots)))
    extra = {"source": recording.source, "bridge_id": bridge.id, "bridge": bridge.to_dict(),
             "start_time": recording.absolute_time(t_first).isoformat().replace("+00:00", "Z"),
             "entry_time_uncertainty_s": round(sigma_x / v_entry, 6), "position_uncertainty_m": round(sigma_x, 4),
             "position_fit": fit, "cut_notes": ([placement] if placement else []) + notes}
    temperature = _passage_temperature(recording, t_first, t_last)
    if temperature is not None:
        extra["temperature_c"] = temperature
    crossing = Crossing(
        data=np.column_stack([c.values[i0:i1 + 1] for c in chans]), fs_hz=ch0.fs_hz,
        channels=[c.crossing_channel() for c in chans], t0_s=0.0, speed_kmh=speed_kmh if profile is not None
        else round(3.6 * v_entry, 9), entry_time_s=None if profile is not None else t_entry - t_first,
        span_m=bridge.span_m, train=train, extra=extra, speed_profile=profile,
        history=(f"cut from {recording.source} at {entry_text} (passage {number} of {bridge.id})",))
    variation = crossing.speed_variation()
    if variation > MAX_SPEED_VARIATION:
        passage.reason = (f"speed varies by {100 * variation:.1f} % over the passage: ishm identify refuses "
                          f"crossings above {100 * MAX_SPEED_VARIATION:g} %")
        return passage
    passage.crossing, passage.notes = crossing, ([placement] if placement else []) + notes
    if placement:
        logger.info("%s passage %d: %s", bridge.id, number, placement)
    for note in notes:
        logger.warning("%s passage %d: %s", bridge.id, number, note)
    return passage


def _entry_time(motion, t_lo: float, t_hi: float) -> float:
    """When the fitted leading-axle position is 0 (bisection; the motion is forward over the passage)."""
    lo, hi = t_lo, t_hi
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if motion.position_m(mid) < 0 else (lo, mid)
    return 0.5 * (lo + hi)


def _track_notes(motion, train: TrainGeometry, span_m: float, t_first: float, t_last: float) -> list:
    need_before, need_after = cancellation_track_m(span_m, train)
    have_before = -float(motion.position_m(t_first))
    last_bogie = max(float(train.axle_distances_m[train.axles_of_bogie(b)[0]]) for b in train.bogies) \
        if train.bogies else train.length_m
    have_after = float(motion.position_m(t_last)) - last_bogie - span_m
    notes = []
    if have_before < need_before:
        notes.append(f"approach track {have_before:.0f} m, under the {need_before:.0f} m the cross-run cancellation "
                     "needs: the record starts too late")
    if have_after < need_after:
        notes.append(f"exit track {have_after:.0f} m, under the {need_after:.0f} m the cross-run cancellation needs: "
                     "the record ends too early")
    return notes


# ------------------------------------------------------------------ writing
def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._") or "bridge"


def cut_folder_names(bridge_ids) -> dict:
    """Bridge id -> the name of its folder in a cut (characters other than letters, digits, ``.``, ``_``, ``-``
    become ``_``).

    Raises
    ------
    ParameterError
        Where two ids would share a folder (compared regardless of case, as
        on case-insensitive file systems), naming both.
    """
    names, seen = {}, {}
    for bid in dict.fromkeys(bridge_ids):
        name = _safe(bid)
        other = seen.setdefault(name.casefold(), bid)
        if other != bid:
            raise ParameterError(f"bridge ids {other!r} and {bid!r} would share the folder {name!r} of the cut; "
                                 "rename one in the register so that they differ in letters, digits, '.', '_' or '-'")
        names[bid] = name
    return names


def check_cut_folder(folder, *, named: str | None = None) -> None:
    """Refuse a folder that holds a cut already (its ``cut.json``): a new cut there would leave the crossings
    of bridges it does not cut beside the new ones.  ``named`` is how the message names the folder
    (default: its path)."""
    folder = Path(folder)
    if (folder / "cut.json").exists():
        raise ParameterError(f"{named or folder} already holds a cut; choose a new folder")


def write_cut(result: CutResult, folder, *, file_format: str = "npz") -> Path:
    """Write the crossings (``FOLDER/<bridge id>/``, each folder with its ``manifest.json``) and ``cut.json`` last.

    ``cut.json`` lists every passage (cut or skipped, with the reason) and
    the position stream's dropouts and rejected fixes; ``passages.csv`` the
    same passages as a table.  Every file is written to a temporary name and
    renamed, and ``cut.json`` comes last: a folder without it is unfinished.

    Raises
    ------
    ParameterError
        Before anything is written: ``folder`` holds a cut already
        (:func:`check_cut_folder`), or two bridge ids would share a folder
        (:func:`cut_folder_names`).
    """
    from ishm.io import write_crossing, write_crossing_npz
    from ishm.io.inputs import MANIFEST_FORMAT, MANIFEST_NAME

    if file_format not in ("csv", "npz"):
        raise ParameterError(f"file_format={file_format!r} must be 'csv' or 'npz'")
    folder = Path(folder)
    check_cut_folder(folder)
    folder_of = cut_folder_names(p.bridge_id for p in result.passages)
    folder.mkdir(parents=True, exist_ok=True)
    by_bridge: dict = {}
    for p in result.passages:
        if p.crossing is None:
            continue
        sub = folder / folder_of[p.bridge_id]
        sub.mkdir(exist_ok=True)
        stamp = p.crossing.extra["start_time"].replace(":", "").replace("-", "")
        name = f"crossing_{stamp}_{p.number:03d}.{file_format}"
        (write_crossing_npz if file_format == "npz" else write_crossing)(p.crossing, sub / name)
        p.file = f"{sub.name}/{name}"
        by_bridge.setdefault(sub, []).append({"file": name, "passage": p.number, "speed_kmh": p.speed_kmh,
                                              "entry_time": p.entry_time})
    for sub, entries in by_bridge.items():
        doc = {"format": MANIFEST_FORMAT, "version": 1, "source": "ishm cut", "crossings": entries}
        with atomic_write(sub / MANIFEST_NAME, "w", encoding="utf-8") as fh:
            fh.write(json.dumps(doc, indent=1))
    rows = [p.to_dict() for p in result.passages]
    table = io.StringIO()
    w = csv.DictWriter(table, ["bridge_id", "passage", "status", "entry_time", "speed_kmh", "reason", "file",
                               "recording"],
                       extrasaction="ignore")
    w.writeheader()
    w.writerows(rows)
    with atomic_write(folder / "passages.csv", "w", encoding="utf-8", newline="") as fh:
        fh.write(table.getvalue())
    doc = {"format": CUT_FORMAT, "version": 1, "recording": result.source,
           "recordings": list(result.recordings or (result.source,)), "passages": rows,
           "dropouts_s": [list(d) for d in result.dropouts], "position_notes": list(result.notes)}
    with atomic_write(folder / "cut.json", "w", encoding="utf-8") as fh:
        fh.write(json.dumps(doc, indent=1, allow_nan=False))
    return folder / "cut.json"


def _passage_temperature(recording: Recording, t_first_s: float, t_last_s: float) -> float | None:
    """The recording's temperature (°C) over a passage [t_first_s, t_last_s] (s): the mean of its samples
    there, or, with none inside, the value interpolated at the middle; None without a temperature channel
    or outside its samples."""
    ch = recording.temperature_channel()
    if ch is None:
        return None
    t = ch.times()
    inside = (t >= t_first_s) & (t <= t_last_s)
    if inside.any():
        return round(float(np.mean(ch.values[inside])), 3)
    middle = 0.5 * (t_first_s + t_last_s)
    if t.size == 0 or middle < t[0] or middle > t[-1]:
        return None
    return round(float(np.interp(middle, t, ch.values)), 3)
