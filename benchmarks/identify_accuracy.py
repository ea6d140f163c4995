"""Benchmark: accuracy of blind bridge-frequency identification on realistic simulated campaigns.

    python benchmarks/identify_accuracy.py [--quick | --full] [--fs 500|1000] [--seed N]
                                           [--workers N] [--out results.json]

What it measures
----------------
For every method in ``ishm.identification.METHODS`` its answer as ``identify(crossings, method=M)`` gives
it; for the default method (``cross-run-model``) that is its **unloaded** estimate: the crossings
carry the nominal design of their train (the preset the campaign's scattered train was made from,
as ``ishm simulate`` writes it), so the default weighs the bridge from the level of its fitted
response and takes the train's apparent mass out: by the moving-mass fit where the loaded
frequency changes by more than 1 % over the passage, by the added-mass correction elsewhere (the
weighed mass against the simulated μ is printed too, and how often each way was taken); its
loaded answer is the row ``cross-run-model, loaded answer``.  Then the default
given more: the masses a user might know (``unloaded (masses)``: the nominal wheelset mass per axle
and the bridge's mass per length, ``identify(..., unsprung_mass_kg=, bridge_mass_kg_m=)``), and
the bridge's mass with the train's model (``unloaded (train model)``: whose apparent mass through
the suspension the axles carry, ``identify(..., train_model=, bridge_mass_kg_m=)``); plus a
**naive** baseline (the
method of reference 004: the highest peak of bogie b2's on-bridge amplitude
spectrum inside the EN 1991-2 band widened ×1.25, spectra averaged over the
runs; it always answers), the error of the identified frequency against the
**unloaded** first bending frequency n1 of the simulated bridge.  A campaign
is 6 crossings of one bridge by one train, simulated with all the realism:

* track irregularity ``german-low``, wavelengths 1-80 m, the same track under
  every run of a campaign (seeded per campaign), wheel-specific roughness 0.1;
* bogie scatter: every body mass, inertia and suspension constant ×(1 + 3 %·N(0,1)),
  seeded per campaign;
* 6 runs at random speeds in 80-200 km/h, each in a random direction;
* sensor noise 0.0049 m/s² rms, sampling 500 Hz (``--fs 1000`` for 1 kHz),
  bogie channels only;
* GPS-level metadata errors applied *after* simulation: entry position error
  e ~ N(0, 3 m) → entry_time_s += e / v, and speed_kmh ×(1 + 0.5 %·N(0,1)).

Grid of bridges (simply supported, 5 modes, ``Bridge.from_frequency``):

* spans 5, 8, 12, 17, 25, 35, 50 m;
* n1 at three levels of the EN 1991-2 band (``en1991_frequency_band``):
  ``low`` = 1.05 × lower limit, ``mid`` = geometric mean of the limits,
  ``high`` = 0.95 × upper limit;
* damping ζ = 0.5 %, 1.5 %, 2.5 % (the range of EN 1991-2 Table 6.6 lower
  limits, steel to reinforced concrete);
* mass per length μ = 8000 + 7000·(L − 5)/45 kg/m (8 t/m at 5 m rising
  linearly to 15 t/m at 50 m: deeper, heavier decks on longer spans);
* trains ``articulated-004`` and ``shinkansen-8``.

Plain-track campaigns: a "bridge" of span 20 m with n1 = 20 × the band's upper
limit (200 Hz) and μ = 1e6 kg/m — nothing of it reaches the search band; it
is modelled with 1 mode (its higher modes lie further out still, and 5 modes
would need 64 integration steps per output sample).  Any number returned
there counts as a confident wrong answer.

Modes (wall times measured on 2 cores with 500 Hz; 1 kHz costs more):

* ``--quick``: spans 5, 17, 50 m × 3 levels, one damping class per bridge
  (Latin square), trains alternating → 9 bridge campaigns + 2 plain-track
  (about 2½ minutes, estimated from the default run);
* default: 7 spans × 3 levels, one damping class per bridge (Latin square:
  every span and every level meets every class), both trains → 42 bridge
  campaigns + 4 plain-track (10-11 minutes: 594-636 s over seeds 1-3);
* ``--full``: 7 spans × 3 levels × 3 damping classes × 2 trains → 126 bridge
  campaigns + 6 plain-track (about 25 minutes, estimated from the default run).

A campaign's random draws depend only on ``--seed`` and the campaign's place in
the full grid, so a campaign of ``--quick`` is the same campaign in the default
and ``--full`` runs.

Figures (one row per method): median |error| (%, over answered cases), share
of the bridge campaigns answered within 1 %, 2 %, 5 %, share of nulls, number of
confident answers off by more than 5 % (any answer on plain track included),
share of plain-track campaigns answered.  Targets: median ≤ 1 %, ≥ 90 % within
2 %, no confident answer off by > 5 %, null on plain track.  All per-campaign
results go to a JSON file (``--out``; default in a new temporary folder).

The simulation uses all cores (``workers=None``; one lock-step batch per core).
Progress goes to stderr, the table to stdout.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

import sim
from ishm.errors import ParameterError
from ishm.identification import DEFAULT_METHOD, METHODS, en1991_frequency_band, identify
from ishm.spectral import amplitude_spectrum, peak_frequency
from ishm.windows import bogie_window
from sim.bridge import Bridge
from sim.simulate import Irregularity, SimulationSettings, simulate

SPANS_M = (5.0, 8.0, 12.0, 17.0, 25.0, 35.0, 50.0)
QUICK_SPANS_M = (5.0, 17.0, 50.0)
LEVELS = ("low", "mid", "high")
DAMPING = (0.005, 0.015, 0.025)
TRAINS = ("articulated-004", "shinkansen-8")
N_RUNS = 6
SPEED_RANGE_KMH = (80.0, 200.0)
N_MODES = 5
PLAIN_SPAN_M = 20.0
PLAIN_FACTOR = 20.0
PLAIN_MU_KG_M = 1.0e6
PLAIN_RUNS = {"quick": 1, "default": 2, "full": 3}   # plain-track campaigns per train

IRREGULARITY_PSD = "german-low"
IRREGULARITY_BAND_M = (1.0, 80.0)
WHEEL_ROUGHNESS = 0.1
SCATTER = 0.03
NOISE_RMS_M_S2 = 0.0049
ENTRY_POSITION_STD_M = 3.0
SPEED_REL_STD = 0.005
LEAD_OUT_S = 2.0

NAIVE = "naive"
#: The default method's answer turned into the unloaded estimate, with the masses a user would give.
UNLOADED = "unloaded (masses)"
UNLOADED_MODEL = "unloaded (train model)"
#: The default method's loaded answer (its top-level ``frequency_hz``), against the unloaded n1 too.
LOADED = f"{DEFAULT_METHOD}, loaded answer"
TOLERANCES_PCT = (1.0, 2.0, 5.0)
TARGETS = ("median |error| <= 1 %", ">= 90 % of bridge campaigns within 2 %",
           "no confident answer off by > 5 %", "null on plain track")


# ============================================================================ grid
def mass_per_length(span_m: float) -> float:
    """μ(L) = 8000 + 7000·(L − 5)/45 kg/m."""
    return 8000.0 + 7000.0 * (span_m - 5.0) / 45.0


def level_frequency(span_m: float, level: str) -> float:
    lo, hi = en1991_frequency_band(span_m)
    return {"low": 1.05 * lo, "mid": float(np.sqrt(lo * hi)), "high": 0.95 * hi}[level]


def campaign_grid(mode: str) -> list:
    """Campaign descriptions; ``key`` is the campaign's place in the full grid (its seed)."""
    out = []
    spans = QUICK_SPANS_M if mode == "quick" else SPANS_M
    for span in spans:
        i = SPANS_M.index(span)
        for j, level in enumerate(LEVELS):
            if mode == "full":
                damping_idx = range(len(DAMPING))
            else:
                damping_idx = [(i + j) % len(DAMPING)]          # Latin square over span × level
            if mode == "quick":
                train_idx = [(i + j) % len(TRAINS)]
            else:
                train_idx = range(len(TRAINS))
            for k in damping_idx:
                for t in train_idx:
                    out.append({"kind": "bridge", "key": [0, i, j, k, t], "span_m": span, "level": level,
                                "n1_hz": level_frequency(span, level), "mu_kg_m": mass_per_length(span),
                                "damping_ratio": DAMPING[k], "n_modes": N_MODES, "train": TRAINS[t]})
    upper = en1991_frequency_band(PLAIN_SPAN_M)[1]
    for rep in range(PLAIN_RUNS[mode]):
        for t, train in enumerate(TRAINS):
            out.append({"kind": "plain", "key": [1, rep, t], "span_m": PLAIN_SPAN_M, "level": "plain",
                        "n1_hz": PLAIN_FACTOR * upper, "mu_kg_m": PLAIN_MU_KG_M, "damping_ratio": 0.015,
                        "n_modes": 1, "train": train})
    return out


# ====================================================================== simulation
def simulate_campaign(spec: dict, seed: int, fs_hz: float, workers) -> tuple:
    """The campaign's crossings (with GPS-level metadata errors) and a record of its draws."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, *spec["key"]]))
    speeds = set()
    while len(speeds) < N_RUNS:
        speeds.add(round(float(rng.uniform(*SPEED_RANGE_KMH)), 1))
    speeds = np.array(sorted(speeds))
    rng.shuffle(speeds)
    directions = np.where(rng.random(N_RUNS) < 0.5, "forward", "reverse")
    scatter_seed, track_seed, noise_seed = (int(s) for s in rng.integers(0, 2**31 - 1, 3))
    position_error_m = ENTRY_POSITION_STD_M * rng.standard_normal(N_RUNS)
    speed_error_rel = SPEED_REL_STD * rng.standard_normal(N_RUNS)

    bridge = Bridge.from_frequency(spec["span_m"], spec["n1_hz"], spec["mu_kg_m"], spec["damping_ratio"],
                                   n_modes=spec["n_modes"])
    train = sim.train_preset(spec["train"]).with_scatter(SCATTER, seed=scatter_seed)
    irregularity = Irregularity(IRREGULARITY_PSD, IRREGULARITY_BAND_M, wheel_roughness=WHEEL_ROUGHNESS,
                                seed=track_seed)
    base = SimulationSettings(fs_hz=fs_hz, irregularity=irregularity, channels=("bogies",),
                              noise_rms_m_s2=NOISE_RMS_M_S2, seed=noise_seed)
    n_cores = (os.cpu_count() or 1) if workers is None else max(1, int(workers))
    v_max = speeds.max()
    by_speed = {}
    for direction in ("forward", "reverse"):
        sel = speeds[directions == direction]
        if sel.size == 0:
            continue
        # the track profile's length (hence its realisation) follows from the fastest run's record:
        # stretch the lead-out so that both direction groups ride exactly the same track
        st = dataclasses.replace(base, direction=direction, lead_out_s=LEAD_OUT_S * v_max / sel.max())
        for c in simulate(bridge, train, sel, st, workers=workers, n_batches=min(n_cores, sel.size)):
            by_speed[c.speed_kmh] = c
    crossings, runs = [], []
    for s, d, e, r in zip(speeds, directions, position_error_m, speed_error_rel):
        c = by_speed[float(s)]
        t_err = float(e) / (c.speed_kmh / 3.6)
        reported_speed = c.speed_kmh * (1.0 + float(r))
        crossings.append(c.replace(entry_time_s=c.entry_time_s + t_err, speed_kmh=reported_speed,
                                   note=f"benchmark: GPS-level metadata errors, entry position {e:+.2f} m "
                                        f"({t_err * 1e3:+.1f} ms), speed {100 * r:+.2f} %"))
        runs.append({"speed_kmh": float(s), "reported_speed_kmh": reported_speed, "direction": str(d),
                     "entry_time_s": c.entry_time_s, "reported_entry_time_s": c.entry_time_s + t_err,
                     "entry_position_error_m": float(e), "speed_error_rel": float(r)})
    record = {"bridge": bridge.to_dict(), "bridge_frequencies_hz": [float(f) for f in bridge.frequencies_hz],
              "train_scatter_seed": scatter_seed, "track_seed": track_seed, "noise_seed": noise_seed,
              "runs": runs}
    return crossings, record


# ======================================================================== methods
def naive_identify(crossings, resolution_hz: float = 0.01) -> dict:
    """Reference 004's method: highest peak of bogie b2's on-bridge amplitude spectrum, runs averaged.

    Per run: the on-bridge window of bogie b2 (or of the first instrumented
    bogie if there is no b2), Hann amplitude spectrum of each of its sensors
    zero padded to ``resolution_hz``, sensors averaged; runs averaged on a
    common grid.  The answer is the highest local maximum inside the EN 1991-2
    band widened ×1.25 (the highest bin if there is none): it always answers.
    """
    span = crossings[0].span_m
    lo, hi = en1991_frequency_band(span)
    band = (lo / 1.25, hi * 1.25)
    f_grid = np.arange(0.0, band[1] * 1.2, resolution_hz)
    spectra = []
    for c in crossings:
        bogies = sorted({ch.index for ch in c.find_channels(body="bogie", quantity="acceleration")
                         if ch.index is not None})
        b = 2 if 2 in bogies else bogies[0]
        w = bogie_window(c, b)
        acc = 0.0
        names = [ch.name for ch in c.find_channels(body="bogie", index=b, quantity="acceleration")]
        for nm in names:
            f, a = amplitude_spectrum(c.samples(nm)[w.indices(c)], c.fs_hz, pad_to_resolution_hz=resolution_hz)
            acc = acc + np.interp(f_grid, f, a)
        spectra.append(acc / len(names))
    mean = np.mean(spectra, axis=0)
    idx = np.flatnonzero((f_grid >= band[0]) & (f_grid <= band[1]))
    y = mean[idx]
    inner = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])) + 1
    if inner.size:
        k = idx[inner[np.argmax(y[inner])]]
        f_hat = peak_frequency(f_grid, mean, f_grid[k - 1], f_grid[k + 1]).frequency_hz
    else:
        f_hat = peak_frequency(f_grid, mean, *band).frequency_hz
    return {"frequency_hz": float(f_hat), "uncertainty_hz": None, "reason": None, "bogie": b,
            "search_band_hz": list(band)}


def masses(spec: dict) -> dict:
    """What a user would give for the unloaded estimate: the unsprung mass per axle (the train's
    nominal wheelset mass, kg) and the bridge's mass per length (kg/m)."""
    wheelsets = sim.train_preset(spec["train"]).wheelsets
    return {"unsprung_mass_kg": float(np.mean([w.mass_kg for w in wheelsets])), "bridge_mass_kg_m": spec["mu_kg_m"]}


def run_method(method: str, crossings, spec: dict) -> dict:
    t0 = time.perf_counter()
    if method == NAIVE:
        out = naive_identify(crossings)
    elif method in (UNLOADED, UNLOADED_MODEL):
        given = (masses(spec) if method == UNLOADED else
                 {"train_model": spec["train"], "bridge_mass_kg_m": spec["mu_kg_m"]})
        try:
            r = identify(crossings, **given)
            out = {"frequency_hz": r.unloaded_hz, "uncertainty_hz": r.unloaded_uncertainty_hz,
                   "reason": r.reason or r.unloaded_reason, "added_mass_ratio": r.added_mass_ratio,
                   "loaded_frequency_spread": r.loaded_frequency_spread, "bridge_mass_kg_m": r.bridge_mass_kg_m,
                   "bridge_mass_rel_uncertainty": r.bridge_mass_rel_uncertainty}
        except ParameterError as exc:   # as for the other methods: a refused input is a null
            out = {"frequency_hz": None, "uncertainty_hz": None, "reason": f"ParameterError: {exc}"}
    else:
        try:
            r = identify(crossings, method=method)
            out = {"frequency_hz": r.frequency_hz, "uncertainty_hz": r.uncertainty_hz, "reason": r.reason,
                   "n_evidence": r.n_evidence, "n_consistent": r.n_consistent,
                   "run_peaks_hz": [run.peak_hz for run in r.runs], "search_band_hz": list(r.band_hz),
                   "candidate_hz": r.candidate_hz, "candidate_uncertainty_hz": r.candidate_uncertainty_hz}
            if method == DEFAULT_METHOD:
                # its answer is the unloaded n1: the crossings carry their train's nominal design and the
                # bridge is weighed; its loaded answer is the LOADED row
                ld = r.loaded
                out.update(unloaded_method=r.unloaded_method,
                           loaded={"frequency_hz": ld["frequency_hz"], "uncertainty_hz": ld["uncertainty_hz"],
                                   "reason": ld["reason"], "candidate_hz": ld["candidate_hz"],
                                   "candidate_uncertainty_hz": ld["candidate_uncertainty_hz"]},
                           refers_to=r.refers_to, mass_model=r.unloaded_mass_model,
                           added_mass_ratio=r.added_mass_ratio, loaded_frequency_spread=r.loaded_frequency_spread,
                           bridge_mass_kg_m=r.bridge_mass_kg_m, bridge_mass_from=r.bridge_mass_from,
                           bridge_mass_rel_uncertainty=r.bridge_mass_rel_uncertainty)
                if r.unloaded_mass_model is None:
                    raise RuntimeError(f"the default found no train model in the crossings: {r.unloaded_reason}")
        except ParameterError as exc:   # a refusal of the input counts as a null (other errors are bugs: raise)
            out = {"frequency_hz": None, "uncertainty_hz": None, "reason": f"ParameterError: {exc}"}
    out["time_s"] = time.perf_counter() - t0
    return out


# ======================================================================== figures
def summarise(campaigns: list, methods: list) -> dict:
    table = {}
    bridges = [c for c in campaigns if c["kind"] == "bridge"]
    plains = [c for c in campaigns if c["kind"] == "plain"]
    for m in methods:
        errs = [abs(c["methods"][m]["error_pct"]) for c in bridges if c["methods"][m]["frequency_hz"] is not None]
        n = len(bridges)
        plain_answered = sum(c["methods"][m]["frequency_hz"] is not None for c in plains)
        wrong = sum(e > 5.0 for e in errs) + plain_answered
        row = {
            "n_bridge_campaigns": n,
            "n_answered": len(errs),
            "median_abs_error_pct": float(np.median(errs)) if errs else None,
            **{f"within_{t:g}_pct": (sum(e <= t for e in errs) / n if n else None) for t in TOLERANCES_PCT},
            "null_share": (n - len(errs)) / n if n else None,
            "confident_wrong": wrong,
            "n_plain_campaigns": len(plains),
            "plain_answered_share": plain_answered / len(plains) if plains else None,
        }
        row["targets_met"] = [
            row["median_abs_error_pct"] is not None and row["median_abs_error_pct"] <= 1.0,
            row["within_2_pct"] is not None and row["within_2_pct"] >= 0.9,
            wrong == 0,
            plain_answered == 0,
        ]
        table[m] = row
    return table


def candidate_rows(campaigns: list, methods: list) -> list:
    """Per method with candidates: the estimate it answered *or refused for too large an uncertainty*
    (the unloaded estimate: answered ones only, it keeps no candidate; the default's refusals keep the
    loaded fit's candidate when the bridge could not be weighed).

    Shows how far the refused estimates are from n1 and whether the stated
    uncertainty covers the error (|error| ≤ 2·uncertainty, against the
    unloaded n1): the calibration of the uncertainty behind the refusals.
    """
    lines = []
    bridges = [c for c in campaigns if c["kind"] == "bridge"]
    for m in methods:
        cands = []
        for c in bridges:
            r = c["methods"][m]
            f = r.get("frequency_hz") if r.get("frequency_hz") is not None else r.get("candidate_hz")
            u = r.get("uncertainty_hz") if r.get("frequency_hz") is not None else r.get("candidate_uncertainty_hz")
            if f is not None and u is not None:
                cands.append((abs(f - c["n1_hz"]) / c["n1_hz"], u / f, abs(f - c["n1_hz"]) <= 2 * u))
        if not cands:
            continue
        e = np.array([x[0] for x in cands])
        what = ("answered estimates" if m in (UNLOADED, UNLOADED_MODEL) else
                "estimates (answered: the unloaded n1; refused: the loaded fit's candidate)" if m == DEFAULT_METHOD
                else "estimates (answered or refused)")
        lines.append(f"{m}: {what} in {len(cands)} of {len(bridges)} bridge campaigns: "
                     f"median |error| {100 * np.median(e):.2f} %, within 2 % {100 * np.mean(e <= 0.02):.0f} %, "
                     f"within 5 % {100 * np.mean(e <= 0.05):.0f} %; median stated uncertainty "
                     f"{100 * np.median([x[1] for x in cands]):.1f} %; |error| ≤ 2·uncertainty in "
                     f"{100 * np.mean([x[2] for x in cands]):.0f} %")
    return lines


def loaded_reference_rows(campaigns: list, method: str = LOADED, reference: str = UNLOADED) -> list:
    """The loaded answer of ``method`` against what it refers to: the loaded frequency.

    The reference is n1/sqrt(1 + r), r the added modal mass over μL/2 averaged over the instrumented
    bogies' passage that the unloaded estimate ``reference`` reports (:func:`ishm.loading.added_mass_ratio`;
    ``unloaded (masses)``: the nominal wheelsets alone, ``unloaded (train model)``: the train's apparent
    mass where the loaded bridge vibrates; the model the unloaded estimate's correction uses, not a separate
    truth), reported with the loaded frequency's spread over the passage: where that spread is large
    (short spans, a bogie of 10 % of the modal mass) one loaded frequency does not describe the crossing.
    """
    rows = []
    for c in campaigns:
        ratio = c["methods"][reference].get("added_mass_ratio")
        if c["kind"] != "bridge" or ratio is None:
            continue
        loaded = c["n1_hz"] / np.sqrt(1.0 + ratio)
        f, u = c["methods"][method]["frequency_hz"], c["methods"][method]["uncertainty_hz"]
        rows.append((c["span_m"], None if f is None else abs(f - loaded) / loaded,
                     c["methods"][reference].get("loaded_frequency_spread"),
                     None if f is None or u is None else abs(f - loaded) <= 2 * u))
    if not rows:
        return []
    n = len(rows)
    errs = np.array([r[1] for r in rows if r[1] is not None])
    if not errs.size:
        return [f"{method} against the loaded reference: no answers"]
    covered = [r[3] for r in rows if r[3] is not None]
    whose = ("the wheelsets' mean added-mass ratio" if reference == UNLOADED else
             "the mean ratio of the train model's apparent mass")
    lines = [f"{method} against the loaded reference n1/sqrt(1 + r) (r {whose}, "
             f"nominal masses), {errs.size} answers of {n}: median |error| {100 * np.median(errs):.2f} %, "
             f"within 1 % {100 * np.sum(errs <= 0.01) / n:.0f} %, within 2 % {100 * np.sum(errs <= 0.02) / n:.0f} %, "
             f"off by > 5 % {int(np.sum(errs > 0.05))}"
             + (f"; |error| ≤ 2·uncertainty in {100 * np.mean(covered):.0f} %" if covered else "")]
    by_span = {}
    for span, e, spread, _ in rows:
        by_span.setdefault(span, []).append((e, spread))
    lines.append("  per span, median |error| against it / the loaded frequency's spread over the passage (1σ): " +
                 ", ".join(f"{s:g} m {_median_pct([e for e, _ in v])} / {_median_pct([x for _, x in v])}"
                           for s, v in sorted(by_span.items())))
    return lines


def weighing_rows(campaigns: list, method: str = DEFAULT_METHOD) -> list:
    """How well the default weighed the bridge: the weighed mass per length against the simulated μ,
    and how often its stated uncertainty (1σ, relative) covers that at 2σ in log; by the loaded fit
    (where it answered) and by the moving-mass fit itself (where the loaded fit refused) apart, and
    for the campaigns whose unloaded answer stood."""
    from ishm.identification import WEIGHED_BY_FIT

    weighed = [c for c in campaigns if c["kind"] == "bridge" and c["methods"][method].get("bridge_mass_kg_m") is not None]
    if not weighed:
        return []

    def by_fit(c):
        r = c["methods"][method]
        return (r["bridge_mass_from"] == WEIGHED_BY_FIT if "bridge_mass_from" in r   # older results: from the loaded answer
                else r["loaded"]["frequency_hz"] is None)

    def figures(group):
        q = np.log([c["methods"][method]["bridge_mass_kg_m"] / c["mu_kg_m"] for c in group])
        u = np.array([c["methods"][method]["bridge_mass_rel_uncertainty"] for c in group])
        mad = 1.4826 * float(np.median(np.abs(q - np.median(q))))
        return (f"weighed/true mass per length median {np.exp(np.median(q)):.2f}, spread of its log {q.std():.2f} "
                f"(1σ; {mad:.2f} robust), largest ×{np.exp(np.abs(q).max()):.2f}; within 2σ of the stated "
                f"uncertainty in {100 * np.mean(np.abs(q) <= 2 * u):.0f} %")

    ways = Counter(c["methods"][method].get("unloaded_method") for c in weighed)
    n_bridge = sum(c["kind"] == "bridge" for c in campaigns)
    lines = [f"{method}: unloaded by " + ", ".join(f"the {w} in {n}" for w, n in sorted(ways.items(), key=str)),
             f"{method}: the bridge weighed in {len(weighed)} of {n_bridge} bridge campaigns; {figures(weighed)}"]
    for label, group in (("by the loaded fit", [c for c in weighed if not by_fit(c)]),
                         ("by the moving-mass fit (the loaded fit refused)", [c for c in weighed if by_fit(c)])):
        if group:
            answered = [c for c in group if c["methods"][method]["frequency_hz"] is not None]
            lines.append(f"  {label}: {len(group)}, {len(answered)} of them answered; {figures(group)}"
                         + (f"; answered: {figures(answered)}" if answered else ""))
    return lines


def _median_pct(values) -> str:
    v = [x for x in values if x is not None]
    return "—" if not v else f"{100 * np.median(v):.1f} %"


def format_table(table: dict) -> str:
    def pct(x):
        return "   —" if x is None else f"{100 * x:4.0f}"

    w = max([20] + [len(m) for m in table])
    head = (f"{'method':<{w}} {'median|err|':>11} {'≤1%':>5} {'≤2%':>5} {'≤5%':>5} {'null':>5} "
            f"{'wrong>5%':>8} {'plain ans.':>10}  targets")
    lines = [head, "-" * len(head)]
    for m, r in table.items():
        med = "—" if r["median_abs_error_pct"] is None else f"{r['median_abs_error_pct']:.2f} %"
        met = "".join("✓" if ok else "✗" for ok in r["targets_met"])
        lines.append(f"{m:<{w}} {med:>11} {pct(r['within_1_pct']):>5} {pct(r['within_2_pct']):>5} "
                     f"{pct(r['within_5_pct']):>5} {pct(r['null_share']):>5} {r['confident_wrong']:>8d} "
                     f"{pct(r['plain_answered_share']):>10}  {met}")
    lines.append("(shares in % of the bridge campaigns; median over answered bridge campaigns; wrong>5% counts "
                 "answers off by > 5 % plus any answer on plain track;")
    lines.append(" targets ✓/✗ in order: " + "; ".join(TARGETS) + ")")
    return "\n".join(lines)


def reason_tally(campaigns: list, method: str, top: int = 3) -> list:
    reasons = Counter()
    for c in campaigns:
        r = c["methods"][method]["reason"]
        if r is not None:
            reasons[re.sub(r"\d+(\.\d+)?", "#", r)] += 1
    return reasons.most_common(top)


# =========================================================================== main
def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    size = p.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true", help="~1 minute subset: 9 bridge + 2 plain-track campaigns")
    size.add_argument("--full", action="store_true", help="the whole grid: 126 bridge + 6 plain-track campaigns")
    p.add_argument("--fs", type=float, default=500.0, choices=(500.0, 1000.0), help="sampling rate, Hz")
    p.add_argument("--seed", type=int, default=1, help="seed of every random draw (default 1)")
    p.add_argument("--workers", type=int, default=None, help="simulation processes (default: all cores)")
    p.add_argument("--out", default=None, help="JSON of all per-campaign results (default: in a temporary folder)")
    p.add_argument("--no-docs", action="store_true", help="do not write this run into docs/benchmarks.md")
    args = p.parse_args(argv)
    mode = "quick" if args.quick else "full" if args.full else "default"
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="ishm-identify-accuracy-")) / "results.json"
    methods = list(METHODS) + [LOADED, UNLOADED, UNLOADED_MODEL, NAIVE]
    grid = campaign_grid(mode)
    n_bridge = sum(c["kind"] == "bridge" for c in grid)

    print(f"identify accuracy benchmark ({mode}): {n_bridge} bridge campaigns + {len(grid) - n_bridge} "
          f"plain-track campaigns, {N_RUNS} runs each, seed {args.seed}")
    print(f"  realism: track {IRREGULARITY_PSD} {IRREGULARITY_BAND_M[0]:g}-{IRREGULARITY_BAND_M[1]:g} m, "
          f"wheel roughness {WHEEL_ROUGHNESS:g}, bogie scatter {100 * SCATTER:g} %, noise {NOISE_RMS_M_S2:g} m/s² "
          f"rms, {args.fs:g} Hz, bogie channels; speeds {SPEED_RANGE_KMH[0]:g}-{SPEED_RANGE_KMH[1]:g} km/h, "
          f"random directions; GPS errors entry {ENTRY_POSITION_STD_M:g} m, speed {100 * SPEED_REL_STD:g} % (1σ)")
    spans = sorted({c["span_m"] for c in grid if c["kind"] == "bridge"})
    print(f"  bridges: spans {', '.join(f'{s:g}' for s in spans)} m; n1 low/mid/high of the EN 1991-2 band; "
          f"ζ {', '.join(f'{100 * z:g}' for z in DAMPING)} %; "
          f"μ = 8000 + 7000·(L−5)/45 kg/m; {N_MODES} modes; trains {', '.join(TRAINS)}")
    print(f"  plain track: span {PLAIN_SPAN_M:g} m, n1 = {PLAIN_FACTOR:g}× the band's upper limit, "
          f"μ = {PLAIN_MU_KG_M:g} kg/m")
    print("  error against the UNLOADED n1; targets: " + "; ".join(TARGETS))
    sys.stdout.flush()

    campaigns = []
    t_start = time.perf_counter()
    t_sim = t_id = 0.0
    for i, spec in enumerate(grid):
        t0 = time.perf_counter()
        crossings, record = simulate_campaign(spec, args.seed, args.fs, args.workers)
        t1 = time.perf_counter()
        results = {m: run_method(m, crossings, spec) for m in methods if m != LOADED}
        results[LOADED] = results[DEFAULT_METHOD].get("loaded") or dict(results[DEFAULT_METHOD])
        results = {m: results[m] for m in methods}
        t2 = time.perf_counter()
        t_sim += t1 - t0
        t_id += t2 - t1
        n1 = spec["n1_hz"]
        for r in results.values():
            f = r["frequency_hz"]
            # on plain track there is no frequency to be near: any answer is wrong, no error is defined
            r["error_pct"] = None if f is None or spec["kind"] == "plain" else 100.0 * (f - n1) / n1
        campaigns.append({**spec, **record, "simulation_s": t1 - t0, "methods": results})
        elapsed = t2 - t_start
        eta = elapsed / (i + 1) * (len(grid) - i - 1)
        label = ("plain track" if spec["kind"] == "plain" else
                 f"L {spec['span_m']:g} m, n1 {n1:.2f} Hz ({spec['level']}), ζ {100 * spec['damping_ratio']:g} %")
        naive = results[NAIVE]
        answers = ", ".join(f"{m} {'—' if r['frequency_hz'] is None else format(r['frequency_hz'], '.2f')}"
                            for m, r in results.items() if m != NAIVE)
        naive_err = "any answer is wrong" if naive["error_pct"] is None else f"{naive['error_pct']:+.1f} %"
        print(f"[{i + 1}/{len(grid)}] {label}, {spec['train']}: naive {naive['frequency_hz']:.2f} Hz "
              f"({naive_err}), {answers}; sim {t1 - t0:.1f} s, identify {t2 - t1:.1f} s; "
              f"elapsed {elapsed:.0f} s, ETA {eta:.0f} s", file=sys.stderr, flush=True)

    table = summarise(campaigns, methods)
    total = time.perf_counter() - t_start
    print()
    print(format_table(table))
    for line in candidate_rows(campaigns, list(METHODS) + [UNLOADED, UNLOADED_MODEL]):
        print(line)
    for line in weighing_rows(campaigns):
        print(line)
    for reference in (UNLOADED, UNLOADED_MODEL):
        for line in loaded_reference_rows(campaigns, reference=reference):
            print(line)
    for m in METHODS:
        tally = reason_tally(campaigns, m)
        if tally:
            print(f"{m} refusals, most common: " + "; ".join(f"{n}× {r[:150]}" for r, n in tally))
    print(f"time: {total:.0f} s ({t_sim:.0f} s simulation on {args.workers or os.cpu_count()} workers, "
          f"{t_id:.0f} s identification)")
    doc = {"format": "ishm-identify-accuracy", "version": 1, "mode": mode, "seed": args.seed, "fs_hz": args.fs,
           "settings": {"irregularity": {"psd": IRREGULARITY_PSD, "wavelength_band_m": list(IRREGULARITY_BAND_M),
                                         "wheel_roughness": WHEEL_ROUGHNESS},
                        "scatter": SCATTER, "noise_rms_m_s2": NOISE_RMS_M_S2, "runs": N_RUNS,
                        "speed_range_kmh": list(SPEED_RANGE_KMH), "entry_position_std_m": ENTRY_POSITION_STD_M,
                        "speed_rel_std": SPEED_REL_STD, "channels": ["bogies"]},
           "targets": list(TARGETS), "summary": table, "time_s": {"total": total, "simulation": t_sim,
                                                                 "identification": t_id},
           "campaigns": campaigns}
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1))
    print(f"per-campaign results: {out}", file=sys.stderr)


if __name__ == "__main__":
    from _docs import documented      # beside this script: its report goes into docs/benchmarks.md

    with documented(__file__):
        main()
