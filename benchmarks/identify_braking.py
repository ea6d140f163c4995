"""Benchmark: the default identification on runs that brake or accelerate across the bridge.

    python benchmarks/identify_braking.py [--n 24] [--seed N] [--levels 0,3,10,25] [--workers 2]
                                            [--out results.json]

Why
---
A train in service brakes and accelerates: a passage cut from a journey carries a speed profile,
and the cross-run cancellation, the bogie windows and the bridge fit read each sample at its own
position (``docs/method.md``, "Crossings whose speed changes").  This benchmark measures how far
that holds: the same campaigns, run again with every run braking or accelerating so that its speed
changes by up to a given share over its record, identified with the profiles the crossings carry
and, for comparison, with each run's profile replaced by its mean speed on the bridge.  Its figures
set :data:`ishm.identification.validate.MAX_SPEED_VARIATION`, the largest variation ``identify``
takes; the benchmark lifts that limit to see beyond it.

Campaigns
---------
The ideal tier of ``identify_offgrid.py`` (its :func:`draw`; spans 5-50 m, n1 inside the EN 1991-2
band, three trains with a bogie scatter, four track spectra, 4-8 runs at 80-200 km/h, 250-1000 Hz,
sensor noise, bogie channels, one campaign in twelve plain track), with the GPS-level errors moved
onto the profile: the reported position is ``(1 + r)·x(t) − e`` with the campaign's entry error e
(m) and speed error r, so the reported speed is ``(1 + r)·v(t)``.

The speed change
----------------
At a level L (``--levels``, per cent), run k brakes or accelerates (a random sign per run) at a
constant ``a_k = ±u_k·L·v_k / T_k`` m/s², u_k uniform in 0.5-1, v_k its speed at the bridge and
T_k its constant-speed record's duration: its speed changes by up to L of its mean over the
record (the measured variation is printed).  25 % on a 10 s record at 150 km/h is about 1 m/s²,
a service braking.

What it prints
--------------
Per level and reading (``profile``: the crossings as simulated; ``mean speed``: each run taken at
its mean speed on the bridge): the median measured speed variation, the bridge campaigns answered,
the median |error| against the unloaded n1, the share within 2 %, the nulls, the answers off by
more than 5 %, the 2σ coverage, and the plain-track campaigns answered.  Per-campaign answers go
to a JSON file (``--out``).  Each point of a campaign is simulated and identified in a process of
its own, ``--workers`` at a time; the time is printed at the end.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

import sim
from identify_offgrid import campaign_settings, draw, train_source
from identify_robustness import answer, answer_text, figure_columns, figures, per_cent_levels, progress, report
from ishm.crossing import SpeedProfile
from sim import Bridge
from sim.execute import execute
from sim.simulate import simulate

LEVELS_PCT = (0.0, 3.0, 10.0, 25.0)
READINGS = ("profile", "mean speed")


def bridge_and_train(spec: dict) -> tuple:
    """The campaign's simulated bridge and (scattered) train."""
    bridge = Bridge.from_frequency(spec["span_m"], spec["n1_hz"], spec["mu_kg_m"], spec["damping_ratio"],
                                   n_modes=1 if spec["plain"] else 5)
    train = sim.train_from(train_source(spec["train"])).with_scatter(spec["scatter"], seed=spec["seeds"][0])
    return bridge, train


def accelerations_m_s2(spec: dict, level_pct: float, durations_s) -> tuple:
    """Each run's acceleration, m/s², for a speed change of up to ``level_pct`` of its speed over its record."""
    rng = np.random.default_rng([*spec["seeds"], 0xB4A])
    signs = rng.choice([-1.0, 1.0], size=len(spec["speeds_kmh"]))
    shares = rng.uniform(0.5, 1.0, size=len(spec["speeds_kmh"]))
    return tuple(float(s * u * level_pct / 100.0 * (v / 3.6) / t)
                 for s, u, v, t in zip(signs, shares, spec["speeds_kmh"], durations_s))


def with_gps_errors(c, entry_error_m: float, speed_error_rel: float):
    """Crossing ``c`` as a GPS would report it: position ``(1 + r)·x − e``, speed ``(1 + r)·v``."""
    note = f"benchmark: entry position {entry_error_m:+.2f} m, speed {100 * speed_error_rel:+.2f} %"
    scale = 1.0 + speed_error_rel
    if c.speed_profile is None:
        return c.replace(entry_time_s=c.entry_time_s + entry_error_m / (c.speed_kmh / 3.6),
                         speed_kmh=c.speed_kmh * scale, note=note)
    p = c.speed_profile
    profile = SpeedProfile(p.times_s, scale * p.position_m - entry_error_m, scale * p.speed_m_s)
    return c.replace(speed_profile=profile, entry_time_s=None, speed_kmh=c.speed_kmh * scale, note=note)


def at_mean_speed(c):
    """Crossing ``c`` with its profile replaced by its mean speed on the bridge and the profile's entry time."""
    return c.replace(speed_profile=None, entry_time_s=c.entry_time_s, note="benchmark: read at its mean speed")


def campaign_crossings(spec: dict, level_pct: float) -> list:
    """The campaign's crossings at ``level_pct`` (as simulated, before the GPS errors)."""
    bridge, train = bridge_and_train(spec)
    settings = campaign_settings(spec, train, None)
    if level_pct:
        steady = simulate(bridge, train, spec["speeds_kmh"], settings)
        durations = [c.times_s[-1] - c.times_s[0] for c in steady]
        settings = dataclasses.replace(settings, acceleration_m_s2=accelerations_m_s2(spec, level_pct, durations))
    return simulate(bridge, train, spec["speeds_kmh"], settings)


def run_point(job: tuple) -> dict:
    """One level of one campaign, ``(spec, level_pct)``: each reading's answer, the variations and CPU time."""
    import ishm.identification.validate as validate

    spec, level = job
    validate.MAX_SPEED_VARIATION = math.inf          # the benchmark measures beyond identify's limit
    t0 = time.process_time()
    with threadpool_limits(limits=1, user_api="blas"):
        simulated = campaign_crossings(spec, level)
        crossings = [with_gps_errors(c, e, r) for c, e, r in zip(simulated, spec["entry_position_error_m"],
                                                                 spec["speed_error_rel"])]
        answers = {"profile": answer(crossings)}
        if level:
            answers["mean speed"] = answer([at_mean_speed(c) for c in crossings])
    return {"answers": answers, "variation": [c.speed_variation() for c in simulated],
            "cpu_s": time.process_time() - t0}


def point_figures(campaigns: list, level: float, reading: str) -> dict:
    """Figures of one level and reading over ``campaigns`` (``identify_robustness.figures``) and the
    median measured speed variation, per cent."""
    key = f"{level:g}%"
    rows = [c for c in campaigns if reading in c["points"][key]["answers"]]
    f = figures([(c["points"][key]["answers"][reading], c["n1_hz"]) for c in rows if not c["plain"]],
                [c["points"][key]["answers"][reading] for c in rows if c["plain"]])
    variation = [v for c in rows for v in c["points"][key]["variation"]]
    return {**f, "variation_pct": 100.0 * float(np.median(variation)) if variation else None}


def summary_lines(campaigns: list, levels_pct) -> list:
    """The table: one line per level and reading."""
    n_plain = sum(c["plain"] for c in campaigns)
    lines = [f"{len(campaigns) - n_plain} bridge campaigns, {n_plain} plain-track, the same at every level; "
             "errors against the UNLOADED n1",
             f"{'level':>6s} {'reading':>10s} {'variation':>9s} {'answered':>9s} {'median':>7s} {'<=2 %':>6s} "
             f"{'nulls':>5s} {'off>5 %':>7s} {'2σ cover':>8s} {'plain answered':>14s}"]
    for level in levels_pct:
        for reading in READINGS if level else READINGS[:1]:
            f = point_figures(campaigns, level, reading)
            lines.append(f"{level:>5g}% {reading:>10s} {f['variation_pct']:>7.1f} % {figure_columns(f)}")
    return lines


def _levels(text: str) -> tuple:
    """``--levels`` as per cent values in [0, 60), distinct (a braking run must not stop)."""
    return per_cent_levels(text, below_pct=60.0)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=24, help="campaigns, the same at every level (default 24)")
    p.add_argument("--seed", type=int, default=1, help="seed of every random draw (default 1)")
    p.add_argument("--levels", type=_levels, default=LEVELS_PCT,
                   help="largest speed change over a run's record, per cent of its speed (default 0,3,10,25)")
    p.add_argument("--workers", type=int, default=2, help="processes, one point of a campaign each (default 2)")
    p.add_argument("--out", default=None, help="JSON of all per-campaign results (default: in a temporary folder)")
    p.add_argument("--no-docs", action="store_true", help="do not write this run into docs/benchmarks.md")
    args = p.parse_args(argv)
    if args.n < 1 or args.workers < 1:
        p.error("--n and --workers must be at least 1")
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="ishm-identify-braking-")) / "results.json"
    print(f"identify braking benchmark: {args.n} campaigns drawn as identify_offgrid.py's ideal tier, seed "
          f"{args.seed}, speed changes of up to {', '.join(f'{x:g}' for x in args.levels)} % over each record")
    sys.stdout.flush()
    campaigns, t_start = [], time.perf_counter()
    for k in range(args.n):
        spec, t0 = draw(args.seed, k), time.perf_counter()
        results = execute(run_point, [(spec, level) for level in args.levels], workers=args.workers)
        record = {**spec, "points": {f"{level:g}%": r for level, r in zip(args.levels, results)}}
        campaigns.append(record)
        shown = ", ".join(f"{key} {reading} {answer_text(a)}"
                          for key, r in record["points"].items() for reading, a in r["answers"].items())
        progress(k, args.n, spec, shown, f"{time.perf_counter() - t0:.0f} s")
    report(summary_lines(campaigns, args.levels), t_start, out,
           {"format": "ishm-identify-braking", "version": 1, "seed": args.seed, "levels_pct": list(args.levels),
            "campaigns": campaigns})

if __name__ == "__main__":
    from _docs import documented      # beside this script: its report goes into docs/benchmarks.md

    with documented(__file__):
        main()
