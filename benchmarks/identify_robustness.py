"""Benchmark: how the default identification degrades as the wheels' input becomes new in every run.

    python benchmarks/identify_robustness.py [--n 20] [--seed N] [--levels 0,10,20,40,70] [--workers 2]
                                               [--out results.json]

Why
---
The default identification (``identify(crossings)``: cross-run cancellation and a bridge-model
fit, answering the unloaded n1 with the train's model the crossings carry) cancels what every run
meets alike: the shared rails under the same wheels.  What is new in every run does not cancel.
This benchmark draws that curve: the same campaigns, run again at rising levels of a wheel input
that is new in every run, so every point of the curve is the same bridges, trains, speeds and
seeds (the curve is paired).

Campaigns
---------
Drawn as in ``identify_offgrid.py`` (its :func:`draw` and :func:`crossings_of`): spans 5-50 m
log-uniform, n1 inside the EN 1991-2 band, mass per length 6-22 t/m, damping 0.5-3 %, trains
``articulated-004``, ``shinkansen-8`` or ``regional-4`` with a bogie scatter of 0-5 %, four track
spectra, 4-8 runs at 80-200 km/h, 250-1000 Hz, sensor noise, bogie channels, GPS-level entry
position and speed errors, and one campaign in twelve plain track (any answer there is wrong).
The ideal tier's fixed wheel roughness is replaced by the one below.

The input that is new in every run
----------------------------------
* level: each wheel's own roughness (the track's spectrum, wavelengths 1-80 m) drawn anew for
  every run, scaled so that its rms in the 1-10 m wavelength band over the shared profile's rms
  in the same band is the level (``--levels``, per cent; default 0, 10, 20, 40, 70);
* ``OOR+payload`` off: that roughness alone; on: with out-of-round wheels as well (orders 1-3,
  amplitudes log-uniform in 0.01-0.1 mm per wheelset and order, at an angle drawn per run) and a
  payload uniform in 0-15 t per car body and run (``identify_offgrid.FIELD``'s).  The train is the
  same in every run.

What it prints
--------------
Per level and OOR+payload off/on: the bridge campaigns answered, the median |error| of the
answers against the unloaded n1, the share of bridge campaigns within 2 % of it, the nulls, the
answers off by more than 5 %, the 2σ coverage of the stated uncertainty (over the answers) and
the plain-track campaigns answered.  Progress goes to stderr.  All per-campaign answers go to a
JSON file (``--out``; default in a new temporary folder).

Each point of a campaign (a level and a setting) is simulated and identified in a process of its
own, ``--workers`` (default 2) at a time; the answers do not depend on how many.  Time: about 11 s
of CPU per point on average (5 campaigns at 20 %, both settings; the runs with a payload are
integrated one by one), so about 110 s of CPU per campaign for the whole curve and about 20
minutes for the default ``--n 20`` on 2 otherwise idle cores; the time is printed at the end.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from identify_offgrid import FIELD, Realism, crossings_of, draw
from ishm.errors import ParameterError
from ishm.identification import identify
from sim.execute import execute

LEVELS_PCT = (0.0, 10.0, 20.0, 40.0, 70.0)
CONFIGS = ("off", "on")          # out-of-roundness and payload
WITHIN_PCT = 2.0
OFF_PCT = 5.0


def realism(level_pct: float, config: str) -> Realism:
    """The input new in every run at ``level_pct`` (per cent), with out-of-roundness and payload if ``config`` is on."""
    if config == "off":
        return Realism(wheel_roughness_level=level_pct / 100.0)
    return Realism(wheel_roughness_level=level_pct / 100.0, out_of_round=True, payload_kg=FIELD.payload_kg)


def answer(crossings) -> dict:
    """The default identification's answer (frequency and uncertainty in Hz, or None and the reason)."""
    try:
        r = identify(crossings)
    except ParameterError as exc:          # a refused input is a null, as in the other benchmarks
        return {"frequency_hz": None, "uncertainty_hz": None, "reason": f"ParameterError: {exc}"}
    return {"frequency_hz": r.frequency_hz, "uncertainty_hz": r.uncertainty_hz, "reason": r.reason,
            "refers_to": r.refers_to}


def point_key(level_pct: float, config: str) -> str:
    """The key of one point of the curve in a campaign's answers, e.g. ``20%/on``."""
    return f"{level_pct:g}%/{config}"


def figures(bridge_answers, plain_answers) -> dict:
    """Figures of answers: ``bridge_answers`` as (answer, unloaded n1 in Hz) pairs, ``plain_answers`` the
    plain-track campaigns' answers (errors in per cent of n1; any plain-track answer is wrong)."""
    errors, covered = [], []
    for a, n1 in bridge_answers:
        if a["frequency_hz"] is not None:
            errors.append(abs(100.0 * (a["frequency_hz"] / n1 - 1.0)))
            covered.append(abs(a["frequency_hz"] - n1) <= 2.0 * a["uncertainty_hz"])
    e, n = np.asarray(errors), len(bridge_answers)
    return {"bridges": n, "answered": int(e.size), "median_pct": float(np.median(e)) if e.size else None,
            "within_share": float(np.sum(e <= WITHIN_PCT) / n) if n else None, "nulls": n - int(e.size),
            "off": int(np.sum(e > OFF_PCT)), "coverage": float(np.mean(covered)) if covered else None,
            "plain": len(plain_answers), "plain_answered": sum(a["frequency_hz"] is not None for a in plain_answers)}


def point_figures(campaigns: list, key: str) -> dict:
    """The figures of one point of the curve over ``campaigns`` (:func:`figures`)."""
    return figures([(c["answers"][key], c["n1_hz"]) for c in campaigns if not c["plain"]],
                   [c["answers"][key] for c in campaigns if c["plain"]])


def figure_columns(f: dict) -> str:
    """A line's columns of :func:`figures`: answered, median, within 2 %, nulls, off, coverage, plain answered."""
    median = "—" if f["median_pct"] is None else f"{f['median_pct']:.2f} %"
    within = "—" if f["within_share"] is None else f"{100 * f['within_share']:.0f}%"
    cover = "—" if f["coverage"] is None else f"{100 * f['coverage']:.0f} %"
    return (f"{f['answered']:>5d}/{f['bridges']:<3d} {median:>7s} {within:>6s} {f['nulls']:>5d} {f['off']:>7d} "
            f"{cover:>8s} {f['plain_answered']:>8d}/{f['plain']}")


def progress(k: int, n: int, spec: dict, shown: str, took: str) -> None:
    """Campaign ``k`` of ``n``'s progress line on stderr: its bridge (or plain track), train and runs, the
    answers ``shown`` and the time it ``took``."""
    where = "plain track" if spec["plain"] else f"L {spec['span_m']:.1f} m, n1 {spec['n1_hz']:.2f} Hz"
    print(f"[{k + 1}/{n}] {where}, {spec['train']}, {len(spec['speeds_kmh'])} runs: {shown}; {took}", file=sys.stderr,
          flush=True)


def answer_text(a: dict) -> str:
    """An answer's frequency (Hz, 3 decimals) or — for a null."""
    return "—" if a["frequency_hz"] is None else format(a["frequency_hz"], ".3f")


def report(lines: list, t_start: float, out: Path, document: dict) -> None:
    """Print the summary ``lines`` and the time since ``t_start`` (s); write ``document`` with the time to ``out``."""
    print()
    for line in lines:
        print(line)
    total = time.perf_counter() - t_start
    print(f"time: {total:.0f} s")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({**document, "time_s": total}, indent=1))
    print(f"per-campaign results: {out}", file=sys.stderr)


def summary_lines(campaigns: list, levels_pct) -> list:
    """The table of the curve: one line per level and out-of-roundness/payload setting."""
    n_plain = sum(c["plain"] for c in campaigns)
    lines = [f"{len(campaigns) - n_plain} bridge campaigns, {n_plain} plain-track, the same at every level; "
             "errors against the UNLOADED n1",
             f"{'level':>6s} {'OOR+payload':>11s} {'answered':>9s} {'median':>7s} {'<=2 %':>6s} {'nulls':>5s} "
             f"{'off>5 %':>7s} {'2σ cover':>8s} {'plain answered':>14s}"]
    for level in levels_pct:
        for config in CONFIGS:
            f = point_figures(campaigns, point_key(level, config))
            lines.append(f"{level:>5g}% {config:>11s} {figure_columns(f)}")
    return lines


def run_point(job: tuple) -> tuple:
    """One point of one campaign, ``(spec, level_pct, config)``: its answer and the CPU time it took, s."""
    spec, level, config = job
    t0 = time.process_time()
    with threadpool_limits(limits=1, user_api="blas"):     # one core per worker process
        result = answer(crossings_of(spec, realism(level, config)))
    return result, time.process_time() - t0


def run_campaign(spec: dict, levels_pct, workers: int) -> dict:
    """Campaign ``spec`` at every level and setting (on ``workers`` processes): its answers and CPU times."""
    points = [(level, config) for level in levels_pct for config in CONFIGS]
    results = execute(run_point, [(spec, level, config) for level, config in points], workers=workers)
    keys = [point_key(level, config) for level, config in points]
    return {**spec, "answers": {k: r[0] for k, r in zip(keys, results)},
            "cpu_s": {k: r[1] for k, r in zip(keys, results)}}


def per_cent_levels(text: str, below_pct: float = float("inf")) -> tuple:
    """``--levels`` as per cent values: comma-separated numbers >= 0 and below ``below_pct``, distinct."""
    bound = "" if below_pct == float("inf") else f" and below {below_pct:g}"
    try:
        levels = tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"cannot read levels {text!r}; give per cent values such as 0,10,20") from None
    if not levels or any(not (0 <= x < below_pct) for x in levels) or len(set(levels)) != len(levels):
        raise argparse.ArgumentTypeError(f"levels {text!r} must be distinct per cent values >= 0{bound}, "
                                         "such as 0,10,20")
    return levels


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=20, help="campaigns, the same at every level (default 20)")
    p.add_argument("--seed", type=int, default=1, help="seed of every random draw (default 1)")
    p.add_argument("--levels", type=per_cent_levels, default=LEVELS_PCT,
                   help="levels of the per-run wheel roughness, per cent of the shared profile's 1-10 m rms "
                        "(default 0,10,20,40,70)")
    p.add_argument("--workers", type=int, default=2,
                   help="processes, each simulating and identifying one point of a campaign (default 2)")
    p.add_argument("--out", default=None, help="JSON of all per-campaign results (default: in a temporary folder)")
    p.add_argument("--no-docs", action="store_true", help="do not write this run into docs/benchmarks.md")
    args = p.parse_args(argv)
    if args.n < 1:
        p.error("--n must be at least 1")
    if args.workers < 1:
        p.error("--workers must be at least 1")
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="ishm-identify-robustness-")) / "results.json"
    print(f"identify robustness benchmark: {args.n} campaigns drawn as identify_offgrid.py's, seed {args.seed}, "
          f"levels {', '.join(f'{x:g}' for x in args.levels)} % of the shared profile's 1-10 m rms, new in every run")
    sys.stdout.flush()
    campaigns, t_start = [], time.perf_counter()
    for k in range(args.n):
        spec, t0 = draw(args.seed, k), time.perf_counter()
        record = run_campaign(spec, args.levels, args.workers)
        campaigns.append(record)
        shown = ", ".join(f"{key} {answer_text(a)}" for key, a in record["answers"].items())
        took = f"{time.perf_counter() - t0:.0f} s ({sum(record['cpu_s'].values()):.0f} s CPU)"
        progress(k, args.n, spec, shown, took)
    report(summary_lines(campaigns, args.levels), t_start, out,
           {"format": "ishm-identify-robustness", "version": 1, "seed": args.seed, "levels_pct": list(args.levels),
            "campaigns": campaigns})

if __name__ == "__main__":
    from _docs import documented      # beside this script: its report goes into docs/benchmarks.md

    with documented(__file__):
        main()
