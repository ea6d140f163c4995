"""Benchmark: blind identification on campaigns drawn off the accuracy benchmark's grid.

    python benchmarks/identify_offgrid.py [--n 60] [--seed N] [--tier ideal|field|both] [--out results.json]

Why
---
``identify_accuracy.py`` measures the method on a fixed grid (seven spans, three
frequency levels, a mass per length tied to the span, German low-interference
track, six runs, 500 Hz, two trains).  A user's campaign sits anywhere.  Here
every campaign's bridge, train, track, run count and recording are drawn at
random, so no choice of the grid can flatter the method:

* span log-uniform in 5-50 m; n1 log-uniform inside the EN 1991-2 band
  (``en1991_frequency_band``, 2 % in from either limit); mass per length uniform
  in 6-22 t/m, drawn apart from the span; damping uniform in 0.5-3 %; 5 modes;
* train ``articulated-004``, ``shinkansen-8`` or ``regional-4``
  (``benchmarks/trains/regional-4.toml``: a 4-coach regional EMU made up for
  this benchmark, never used in developing the method), bogie scatter uniform
  in 0-5 %;
* track ``german-low``, ``german-high``, ``fra-5`` or ``fra-6`` (wavelengths
  1-80 m), wheel roughness uniform in 0-0.2;
* 4-8 runs at distinct random speeds in 80-200 km/h, one direction per
  campaign; sampling 250, 500 or 1000 Hz; noise 0.0049 m/s² rms; bogie
  channels only;
* GPS-level metadata errors as in the grid benchmark: entry position
  N(0, 3 m), speed ×(1 + 0.5 %·N(0, 1));
* one campaign in twelve (on average) is plain track (a 20 m "bridge" at 20×
  the band's upper limit, μ = 1e6 kg/m, 1 mode): any number there is wrong.

Tiers
-----
``--tier ideal`` (the default) is the campaign above: every run meets the same
rails under the same wheels of the same train.  ``--tier field`` runs the same
campaigns (same bridges, trains, speeds and seeds) with the realism of a line in
service at its middle levels (:data:`FIELD`):

* a trainset of its own in every run: masses and suspension ×(1 + 3 %·N(0, 1))
  about the campaign's train, and its own wheel shapes;
* wheel out-of-roundness of orders 1-3, amplitudes log-uniform in
  0.01-0.1 mm per wheelset and order (:func:`out_of_round`);
* payload uniform in 0-15 t per car body and run;
* wheel roughness new in every run at 20 % of the shared profile's rms in the
  1-10 m wavelength band (in place of the ideal tier's fixed wheel roughness);
* the same GPS-level entry and speed errors.  The simulator has no speed
  drift within a run, so the field tier has none.

``--tier both`` runs each campaign in both tiers and prints a table per tier.  A field campaign
takes about as long as an ideal one: its simulation is 3-5 times longer (each run is integrated
on its own, with its own train), but the identification takes most of the time (on the first two
campaigns of ``--seed 1``: 72 s against 67 s).

What it prints
--------------
For the default with no masses (``train_model=None``: the loaded frequency; the crossings here
carry their train's description, so the default itself answers as the next row), the train's model alone
(the bridge weighed: the unloaded estimate) and the train's model with the
bridge's mass (the unloaded estimate): campaigns answered, median |error|
against the unloaded n1, shares within 1, 2 and 5 %, answers off by more than
5 %, the 2σ coverage of the stated uncertainty, and plain-track answers.  The
default is also compared with what it refers to, the loaded frequency
n1/sqrt(1 + r), r the train's mean added-mass ratio over the passage that the
third row reports (the train's apparent mass and the true μ, where the loaded
bridge vibrates: the model its correction uses, not a separate truth; as in
``identify_accuracy.py``), with the coverage of the default's stated
uncertainty against it (the table leaves that column empty for the default).
Then the refusals by reason, and every answer off by more than 2 %; with
``--tier both`` a last line gives the 2σ coverage per tier.  About 7½ minutes
on 2 cores for 60 campaigns of the ideal tier (454 s with ``--seed 1``).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import sim
from ishm.errors import ParameterError
from ishm.identification import en1991_frequency_band, identify
from sim.bridge import Bridge
from sim.simulate import Irregularity, SimulationSettings, WheelOutOfRound, simulate

HERE = Path(__file__).resolve().parent
#: presets by name; a train file of this folder by its stem (``train_source`` gives what to load)
TRAINS = ("articulated-004", "shinkansen-8", "regional-4")
TRAIN_FILES = {"regional-4": HERE / "trains" / "regional-4.toml"}
TRACKS = ("german-low", "german-high", "fra-5", "fra-6")
SAMPLING_HZ = (250.0, 500.0, 1000.0)
SPAN_RANGE_M = (5.0, 50.0)
MU_RANGE_KG_M = (6000.0, 22000.0)
DAMPING_RANGE = (0.005, 0.03)
RUNS_RANGE = (4, 8)
SPEED_RANGE_KMH = (80.0, 200.0)
SCATTER_MAX = 0.05
ROUGHNESS_MAX = 0.2
PLAIN_SHARE = 1.0 / 12.0
PLAIN_SPAN_M = 20.0
PLAIN_FACTOR = 20.0              # n1 = 20x the EN 1991-2 band's upper limit: nothing of it in the search band
PLAIN_MU_KG_M = 1.0e6
PLAIN_DAMPING = 0.015
NOISE_RMS_M_S2 = 0.0049
ENTRY_POSITION_STD_M = 3.0
SPEED_REL_STD = 0.005
ROWS = ("no masses (loaded)", "train model alone (weighed)", "train model + bridge mass")
OUT_OF_ROUND_ORDERS = (1, 2, 3)
OUT_OF_ROUND_RANGE_M = (1.0e-5, 1.0e-4)     # hundredths of a mm to 0.1 mm, log-uniform per wheelset and order
PAYLOAD_RANGE_KG = (0.0, 15000.0)           # per car body, uniform per run
LEVEL_BAND_M = (1.0, 10.0)                  # where the level of the wheels' per-run roughness is measured
TIERS = ("ideal", "field")


@dataclass(frozen=True)
class Realism:
    """What a campaign's runs meet beyond the shared rails of the ideal tier.

    Attributes
    ----------
    wheel_roughness_level : float
        Each wheel's roughness, drawn anew in every run: its rms in
        :data:`LEVEL_BAND_M` over the shared profile's (0.2 = 20 %); 0 for none.
    out_of_round : bool
        Out-of-round wheels (:func:`out_of_round`).
    payload_kg : (float, float) or None
        Payload per car body and run, kg, uniform in ``(min, max)``.
    trainset_scatter : float
        A trainset of its own in every run, scattered by this relative std; 0 for the same train.
    """

    wheel_roughness_level: float = 0.0
    out_of_round: bool = False
    payload_kg: tuple | None = None
    trainset_scatter: float = 0.0


#: The field tier: the realism of a line in service at its middle levels.
FIELD = Realism(wheel_roughness_level=0.2, out_of_round=True, payload_kg=PAYLOAD_RANGE_KG, trainset_scatter=0.03)


def train_source(name: str) -> str:
    """What :func:`sim.train_from` and ``identify(train_model=)`` load for a train of :data:`TRAINS`."""
    return str(TRAIN_FILES[name]) if name in TRAIN_FILES else name


def draw(seed: int, k: int) -> dict:
    """Campaign ``k``'s bridge, train, track and recording (its draws depend on ``seed`` and ``k`` only)."""
    rng = np.random.default_rng([seed, k])
    span = float(np.exp(rng.uniform(*np.log(SPAN_RANGE_M))))
    lo, hi = en1991_frequency_band(span)
    spec = {"k": k, "plain": bool(rng.random() < PLAIN_SHARE), "span_m": span,
            "n1_hz": float(np.exp(rng.uniform(np.log(1.02 * lo), np.log(0.98 * hi)))),
            "mu_kg_m": float(rng.uniform(*MU_RANGE_KG_M)), "damping_ratio": float(rng.uniform(*DAMPING_RANGE)),
            "train": TRAINS[int(rng.integers(len(TRAINS)))], "track": TRACKS[int(rng.integers(len(TRACKS)))],
            "scatter": float(rng.uniform(0.0, SCATTER_MAX)), "wheel_roughness": float(rng.uniform(0.0, ROUGHNESS_MAX)),
            "fs_hz": float(rng.choice(SAMPLING_HZ)), "direction": "forward" if rng.random() < 0.5 else "reverse"}
    n_runs = int(rng.integers(RUNS_RANGE[0], RUNS_RANGE[1] + 1))
    speeds = set()
    while len(speeds) < n_runs:
        speeds.add(round(float(rng.uniform(*SPEED_RANGE_KMH)), 1))
    spec["speeds_kmh"] = sorted(speeds)
    spec["seeds"] = [int(s) for s in rng.integers(0, 2**31 - 1, 3)]           # scatter, track, noise
    spec["entry_position_error_m"] = (ENTRY_POSITION_STD_M * rng.standard_normal(n_runs)).tolist()
    spec["speed_error_rel"] = (SPEED_REL_STD * rng.standard_normal(n_runs)).tolist()
    if spec["plain"]:               # what is simulated there (the draws above stay, so k's others do not move)
        spec.update(span_m=PLAIN_SPAN_M, n1_hz=PLAIN_FACTOR * en1991_frequency_band(PLAIN_SPAN_M)[1],
                    mu_kg_m=PLAIN_MU_KG_M, damping_ratio=PLAIN_DAMPING)
    return spec


def out_of_round(spec: dict, n_wheelsets: int) -> WheelOutOfRound:
    """The campaign's wheel out-of-roundness: orders 1-3, an amplitude per wheelset and order (seeded by its seeds)."""
    rng = np.random.default_rng([*spec["seeds"], 0x0D0C])
    amplitudes = np.exp(rng.uniform(*np.log(OUT_OF_ROUND_RANGE_M), size=(n_wheelsets, len(OUT_OF_ROUND_ORDERS))))
    return WheelOutOfRound(amplitudes_m=amplitudes, orders=OUT_OF_ROUND_ORDERS)


def campaign_settings(spec: dict, train: sim.Train, realism: Realism | None = None) -> SimulationSettings:
    """The simulation settings of campaign ``spec``: the ideal tier's (``realism`` None) or with ``realism``."""
    _, track_seed, noise_seed = spec["seeds"]
    common = {"fs_hz": spec["fs_hz"], "channels": ("bogies",), "noise_rms_m_s2": NOISE_RMS_M_S2, "seed": noise_seed,
              "direction": spec["direction"]}
    if realism is None:
        irregularity = Irregularity(spec["track"], (1.0, 80.0), wheel_roughness=spec["wheel_roughness"],
                                    seed=track_seed)
        return SimulationSettings(irregularity=irregularity, **common)
    level = realism.wheel_roughness_level
    irregularity = Irregularity(spec["track"], (1.0, 80.0), wheel_roughness=level, wheel_roughness_per_run=True,
                                wheel_roughness_level_band_m=LEVEL_BAND_M if level else None, seed=track_seed,
                                out_of_round=out_of_round(spec, len(train.wheelsets)) if realism.out_of_round else None)
    return SimulationSettings(irregularity=irregularity, payload_kg=realism.payload_kg,
                              trainset_scatter_per_run=realism.trainset_scatter, **common)


def crossings_of(spec: dict, realism: Realism | None = None) -> list:
    """The campaign's simulated crossings, with the GPS-level errors in their metadata.

    ``realism`` None: the ideal tier (the same rails, wheels and train in every run); else the
    campaign with that realism (:class:`Realism`, e.g. :data:`FIELD`).
    """
    bridge = Bridge.from_frequency(spec["span_m"], spec["n1_hz"], spec["mu_kg_m"], spec["damping_ratio"],
                                   n_modes=1 if spec["plain"] else 5)
    train = sim.train_from(train_source(spec["train"])).with_scatter(spec["scatter"], seed=spec["seeds"][0])
    settings = campaign_settings(spec, train, realism)
    out = []
    for c, e, r in zip(simulate(bridge, train, spec["speeds_kmh"], settings), spec["entry_position_error_m"],
                       spec["speed_error_rel"]):
        out.append(c.replace(entry_time_s=c.entry_time_s + e / (c.speed_kmh / 3.6), speed_kmh=c.speed_kmh * (1.0 + r),
                             note=f"benchmark: entry position {e:+.2f} m, speed {100 * r:+.2f} %"))
    return out


def identify_rows(crossings, spec: dict) -> dict:
    model = train_source(spec["train"])
    given = {ROWS[0]: {"train_model": None}, ROWS[1]: {"train_model": model},
             ROWS[2]: {"train_model": model, "bridge_mass_kg_m": spec["mu_kg_m"]}}
    out = {}
    for row, kw in given.items():
        try:
            r = identify(crossings, **kw)
        except ParameterError as exc:          # a refused input is a null, as in the grid benchmark
            out[row] = {"frequency_hz": None, "uncertainty_hz": None, "reason": f"ParameterError: {exc}"}
            continue
        if row == ROWS[0]:
            out[row] = {"frequency_hz": r.frequency_hz, "uncertainty_hz": r.uncertainty_hz, "reason": r.reason}
        else:
            out[row] = {"frequency_hz": r.unloaded_hz, "uncertainty_hz": r.unloaded_uncertainty_hz,
                        "reason": r.unloaded_reason,
                        "added_mass_ratio": r.added_mass_ratio, "bridge_mass_kg_m": r.bridge_mass_kg_m}
    return out


def summary_lines(campaigns: list) -> list:
    bridges = [c for c in campaigns if not c["plain"]]
    plains = [c for c in campaigns if c["plain"]]
    n = len(bridges)
    if n == 0:
        return [f"no bridge campaigns; plain track answered in "
                f"{', '.join(str(sum(c['rows'][row]['frequency_hz'] is not None for c in plains)) for row in ROWS)} "
                f"of {len(plains)} ({', '.join(ROWS)})"]
    lines = [f"{n} bridge campaigns, {len(plains)} plain-track; errors against the UNLOADED n1",
             f"{'row':30s} {'answered':>9s} {'median':>7s} {'<=1 %':>6s} {'<=2 %':>6s} {'<=5 %':>6s} "
             f"{'off>5 %':>7s} {'2σ cover':>8s} {'plain answered':>14s}"]
    for row in ROWS:
        errors, covered = [], []
        for c in bridges:
            r = c["rows"][row]
            if r["frequency_hz"] is not None:
                errors.append(100.0 * (r["frequency_hz"] / c["n1_hz"] - 1.0))
                covered.append(abs(r["frequency_hz"] - c["n1_hz"]) <= 2.0 * r["uncertainty_hz"])
        e = np.abs(errors)
        plain = sum(c["rows"][row]["frequency_hz"] is not None for c in plains)
        median = f"{np.median(e):.2f} %" if e.size else "—"
        # the loaded answer is below n1 by design: its coverage is the loaded reference's, below
        cover = f"{100 * np.mean(covered):.0f} %" if covered and row != ROWS[0] else "—"
        lines.append(f"{row:30s} {e.size:>5d}/{n:<3d} {median:>7s} {100 * np.sum(e <= 1) / n:>5.0f}% "
                     f"{100 * np.sum(e <= 2) / n:>5.0f}% {100 * np.sum(e <= 5) / n:>5.0f}% {int(np.sum(e > 5)):>7d} "
                     f"{cover:>8s} {plain:>8d}/{len(plains)}")
    errors, covered = [], []
    for c in bridges:
        d, ratio = c["rows"][ROWS[0]], c["rows"][ROWS[2]].get("added_mass_ratio")
        if d["frequency_hz"] is not None and ratio is not None:
            ref = c["n1_hz"] / np.sqrt(1.0 + ratio)
            errors.append(100.0 * (d["frequency_hz"] / ref - 1.0))
            covered.append(abs(d["frequency_hz"] - ref) <= 2.0 * d["uncertainty_hz"])
    if errors:
        e = np.abs(errors)
        lines.append(f"{ROWS[0]} against the loaded frequency n1/sqrt(1 + r) (r from the train's model): "
                     f"{e.size} campaigns, median {np.median(e):.2f} %, {100 * np.mean(e <= 2):.0f} % within 2 %, "
                     f"{int(np.sum(e > 5))} off by > 5 %, 2σ coverage {100 * np.mean(covered):.0f} %")
    tally = Counter(c["rows"][ROWS[0]]["reason"].split(":")[0] for c in bridges
                    if c["rows"][ROWS[0]]["frequency_hz"] is None)
    lines.append(f"{ROWS[0]} refusals: " + ("; ".join(f"{k}× {r}" for r, k in tally.most_common()) or "none"))
    for c in bridges:
        for row in ROWS:
            r = c["rows"][row]
            if r["frequency_hz"] is not None and abs(r["frequency_hz"] / c["n1_hz"] - 1.0) > 0.02:
                lines.append(f"  off by > 2 %: #{c['k']} {row}: {100 * (r['frequency_hz'] / c['n1_hz'] - 1):+.1f} % "
                             f"± {100 * r['uncertainty_hz'] / c['n1_hz']:.1f} % (L {c['span_m']:.1f} m, n1 "
                             f"{c['n1_hz']:.2f} Hz, μ {c['mu_kg_m']:.0f} kg/m, {c['train']}, {c['track']}, "
                             f"{len(c['speeds_kmh'])} runs, {c['fs_hz']:g} Hz)")
    return lines


def coverage_line(by_tier: dict) -> str:
    """The 2σ coverage of the rows with an unloaded answer, per tier, as one line."""
    parts = []
    for tier, campaigns in by_tier.items():
        covers = []
        for row in ROWS[1:]:
            answers = [(c["n1_hz"], c["rows"][row]) for c in campaigns if not c["plain"]]
            hits = [abs(r["frequency_hz"] - n1) <= 2.0 * r["uncertainty_hz"] for n1, r in answers
                    if r["frequency_hz"] is not None]
            covers.append(f"{row.split(' (')[0]} " + (f"{100 * np.mean(hits):.0f} %" if hits else "—"))
        parts.append(f"{tier}: " + ", ".join(covers))
    return "2σ coverage against the unloaded n1 per tier: " + "; ".join(parts)


def run_campaign(spec: dict, tier: str) -> dict:
    """Simulate and identify campaign ``spec`` in ``tier`` (:data:`TIERS`); the record of its results."""
    t0 = time.perf_counter()
    crossings = crossings_of(spec, None if tier == "ideal" else FIELD)
    t1 = time.perf_counter()
    rows = identify_rows(crossings, spec)
    return {**spec, "tier": tier, "rows": rows, "simulation_s": t1 - t0, "identification_s": time.perf_counter() - t1}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=60, help="number of campaigns (default 60)")
    p.add_argument("--seed", type=int, default=1, help="seed of every random draw (default 1)")
    p.add_argument("--tier", choices=(*TIERS, "both"), default="ideal",
                   help="ideal (default): the same rails, wheels and train in every run; field: the realism of a "
                        "line in service (see the module's docstring); both: each campaign in both")
    p.add_argument("--out", default=None, help="JSON of all per-campaign results (default: in a temporary folder)")
    p.add_argument("--no-docs", action="store_true", help="do not write this run into docs/benchmarks.md")
    args = p.parse_args(argv)
    if args.n < 1:
        p.error("--n must be at least 1")
    tiers = TIERS if args.tier == "both" else (args.tier,)
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="ishm-identify-offgrid-")) / "results.json"
    shown = "" if tiers == ("ideal",) else f", tier{'s' * (len(tiers) > 1)} {' and '.join(tiers)}"
    print(f"identify off-grid benchmark: {args.n} campaigns drawn at random, seed {args.seed}{shown}")
    sys.stdout.flush()
    by_tier, t_start = {tier: [] for tier in tiers}, time.perf_counter()
    for k in range(args.n):
        spec = draw(args.seed, k)
        for tier in tiers:
            t0 = time.perf_counter()
            record = run_campaign(spec, tier)
            by_tier[tier].append(record)
            label = ("plain track" if spec["plain"] else
                     f"L {spec['span_m']:.1f} m, n1 {spec['n1_hz']:.2f} Hz, μ {spec['mu_kg_m']:.0f} kg/m")
            answers = ", ".join(f"{row.split(' (')[0]} "
                                f"{'—' if r['frequency_hz'] is None else format(r['frequency_hz'], '.3f')}"
                                for row, r in record["rows"].items())
            where = "" if len(tiers) == 1 else f" {tier}:"
            print(f"[{k + 1}/{args.n}]{where} {label}, {spec['train']}, {spec['track']}, {len(spec['speeds_kmh'])} "
                  f"runs, {spec['fs_hz']:g} Hz: {answers}; {time.perf_counter() - t0:.1f} s", file=sys.stderr,
                  flush=True)
    for tier, campaigns in by_tier.items():
        print()
        if len(tiers) > 1:
            print(f"tier {tier}:")
        for line in summary_lines(campaigns):
            print(line)
    if len(tiers) > 1:
        print()
        print(coverage_line(by_tier))
    total = time.perf_counter() - t_start
    print(f"time: {total:.0f} s")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"format": "ishm-identify-offgrid", "version": 1, "seed": args.seed, "tiers": list(tiers),
                               "time_s": total, "campaigns": [c for cs in by_tier.values() for c in cs]}, indent=1))
    print(f"per-campaign results: {out}", file=sys.stderr)


if __name__ == "__main__":
    from _docs import documented      # beside this script: its report goes into docs/benchmarks.md

    with documented(__file__):
        main()
