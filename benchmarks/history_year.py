"""Benchmark: a simulated year of three bridges, stored, compensated for temperature and watched for change.

    python benchmarks/history_year.py [--days 365] [--every 3] [--workers 2] [--postgres URL] [--no-docs]

What it simulates
-----------------
Three bridges (15 m at 7.5 Hz, 20 m at 6.0 Hz, 25 m at 5.0 Hz; 10-12 t/m, 1.5 % damping, 3 modes),
one campaign a day at a random hour of the morning, 4-8 runs at distinct random speeds in
90-190 km/h, a random trainset per campaign (``articulated-004`` or ``benchmarks/trains/regional-4.toml``),
German low-interference track, 500 Hz, bogie channels, sensor noise 0.0049 m/s².  An hourly
temperature series with the seasons (9 ± 11 °C, coldest in late January), a daily cycle (± 4 °C)
and day-to-day weather (AR(1), 3 °C) has frost from December to March.  Each bridge's n1 follows it:
f(T) = f_ref·(1 + α(T − 10 °C) + (β − α)·min(T, 0)) with α = −0.3 %/°C and β = −1.5 %/°C below
0 °C (frozen ballast and bearings stiffen the bridge), made by the bridge's stiffness EI(T) (n1 ∝ √EI).
On the 20 m bridge a stiffness loss lowers n1 by 2 % from a known day (default day 240).

Run time
--------
Measured before choosing the defaults: one 5-run campaign took 1.5 s to simulate and 2.5 s to
identify on one idle core; on the shared 2-core machine under load a 4-run campaign took 4-5 s to
simulate per worker and the identification ran at about 6 campaigns a minute on 2 processes.
3 × 365 daily campaigns would take well over an hour, so by default a campaign is simulated every
third day (``--every 3``: 3 × 122 campaigns, 4-8 runs each) — about 25 minutes on 2 idle cores,
longer under load — plus the Dask throughput on ``--dask-campaigns`` campaigns.  ``--every 1``
gives the full daily year; each run prints its own times.

What it prints
--------------
The time per campaign; the identification throughput (campaigns per minute) on ``--workers`` local
processes and on a local Dask cluster of as many workers (one thread each); per bridge, the
temperature model fitted on the reference period (the first ``--reference-days`` days) against the
truth, the CUSUM's design and its stated false-alarm rate, and the alerts: on the damaged bridge the
detection delay in campaigns and the change's estimated size ± 1σ against the truth, on the other
two the alerts (there should be none).  With ``--postgres URL`` the same records go into a PostgreSQL
store too and the two stores' records and results are compared.
"""

from __future__ import annotations

import argparse
import datetime as dt
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
YEAR_START = dt.datetime(2025, 1, 1, tzinfo=dt.timezone.utc)
BRIDGES = (("B1-15m", 15.0, 7.5, 10000.0), ("B2-20m", 20.0, 6.0, 11000.0), ("B3-25m", 25.0, 5.0, 12000.0))
DAMAGED = "B2-20m"
ALPHA, BETA, T_REF_C, DAMAGE_REL = -0.003, -0.015, 10.0, -0.02
TRAINS = ("articulated-004", str(HERE / "trains" / "regional-4.toml"))


def temperature_series(days: int, seed: int) -> tuple:
    """Hourly times (datetimes) and temperatures (°C) with seasons, a daily cycle and weather."""
    rng = np.random.default_rng([seed, 99])
    hours = np.arange(24 * (days + 1))
    d = hours / 24.0
    weather = np.zeros(days + 2)
    for i in range(1, days + 2):
        weather[i] = 0.8 * weather[i - 1] + 3.0 * np.sqrt(1 - 0.64) * rng.standard_normal()
    t = (9.0 - 11.0 * np.cos(2 * np.pi * (d - 25.0) / 365.0) + 4.0 * np.sin(2 * np.pi * ((hours % 24) - 9.0) / 24.0)
         + np.interp(d, np.arange(days + 2), weather))
    return [YEAR_START + dt.timedelta(hours=int(h)) for h in hours], t


def frequency_at(f_ref: float, t_c: float, damaged: bool) -> float:
    f = f_ref * (1 + ALPHA * (t_c - T_REF_C) + (BETA - ALPHA) * min(t_c, 0.0))
    return f * (1 + DAMAGE_REL) if damaged else f


def campaign_specs(args, times, temps) -> list:
    specs = []
    hours = np.array([(t - YEAR_START).total_seconds() / 3600 for t in times])
    for b, (name, span, f_ref, mu) in enumerate(BRIDGES):
        for day in range(0, args.days, args.every):
            rng = np.random.default_rng([args.seed, b, day])
            start = YEAR_START + dt.timedelta(days=day, hours=float(rng.uniform(6, 11)))
            t_c = float(np.interp((start - YEAR_START).total_seconds() / 3600 + 0.5, hours, temps))
            n = int(rng.integers(args.runs[0], args.runs[1] + 1))
            speeds = sorted(set(round(float(v), 1) for v in rng.uniform(90, 190, 3 * n)))[:n]
            rng.shuffle(speeds)
            damaged = name == DAMAGED and day >= args.damage_day
            specs.append({"bridge": name, "day": day, "span_m": span, "mu": mu, "start": start, "t_c": t_c,
                          "f_hz": frequency_at(f_ref, t_c, damaged), "damaged": damaged,
                          "train": TRAINS[int(rng.integers(len(TRAINS)))], "speeds": sorted(speeds),
                          "seed": int(rng.integers(2**31 - 1)), "folder": str(args.data / f"{name}_{day:03d}")})
    return specs


def simulate_campaign(spec: dict, stop_event=None) -> float:
    """Simulate one campaign into its folder (one .npz per run, bridge id and time in the metadata); seconds."""
    import sim
    from ishm.io.native import write_crossing_npz
    from sim.bridge import Bridge
    from sim.simulate import Irregularity, SimulationSettings, simulate

    t0 = time.perf_counter()
    bridge = Bridge.from_frequency(spec["span_m"], spec["f_hz"], spec["mu"], 0.015, n_modes=3)
    settings = SimulationSettings(fs_hz=500.0, channels=("bogies",), seed=spec["seed"],
                                  irregularity=Irregularity("german-low", (1.0, 80.0), seed=spec["seed"] + 1))
    folder = Path(spec["folder"])
    folder.mkdir(parents=True, exist_ok=True)
    for i, c in enumerate(simulate(bridge, sim.train_from(spec["train"]), spec["speeds"], settings)):
        when = spec["start"] + dt.timedelta(minutes=20 * i)
        c = c.replace(extra={**c.extra, "bridge_id": spec["bridge"], "start_time": when.isoformat()})
        write_crossing_npz(c, folder / f"run_{i}.npz")
    return time.perf_counter() - t0


def write_temperature_csv(path: Path, times, temps, seed: int) -> None:
    noise = np.random.default_rng([seed, 7]).normal(0.0, 0.2, len(temps))       # a thermometer's 0.2 °C
    lines = ["time,temperature_c"] + [f"{t.isoformat()},{v:.2f}" for t, v in zip(times, temps + noise)]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def identify_throughput(jobs, **where) -> tuple:
    from ishm.history import identify_campaigns

    t0 = time.perf_counter()
    records = identify_campaigns(jobs, **where)
    return records, len(jobs) / ((time.perf_counter() - t0) / 60.0)


def same_answers(records, others) -> tuple:
    """Whether two runs' records answer alike (refusals alike, frequencies within 1e-9 relative; the
    floating-point sums of another process's BLAS may differ in the last bits) and the largest
    relative difference of their frequencies."""
    largest, same = 0.0, True
    for a, b in zip(records, others):
        if (a.frequency_hz is None) != (b.frequency_hz is None):
            same = False
        elif a.frequency_hz is not None:
            largest = max(largest, abs(a.frequency_hz - b.frequency_hz) / abs(a.frequency_hz))
    return same and largest <= 1e-9, largest


def dask_throughput(jobs, workers: int):
    try:
        from dask.distributed import LocalCluster
    except ImportError:
        return None, "Dask is not installed (pip install 'ishm[dask]')"
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        records, rate = identify_throughput(jobs, scheduler=cluster.scheduler_address)
    return records, rate


def report_bridge(monitoring, args, specs) -> list:
    name = monitoring.bridge_id
    co = monitoring.compensation.coefficients
    lines = [monitoring.summary(),
             f"  truth: alpha {100 * ALPHA:+.3f} %/°C, beta {100 * BETA:+.3f} %/°C, knee 0 °C"]
    alerts = monitoring.detection.alerts
    if name == DAMAGED:
        first = next((i for i, t in enumerate(monitoring.residuals.times_utc)
                      if t >= YEAR_START + dt.timedelta(days=args.damage_day)), None)
        drop = [a for a in alerts if a.direction == "drop"]
        if not drop:
            lines.append(f"  damaged bridge: NOT detected ({len(monitoring.residuals)} campaigns compensated)")
        else:
            a = drop[0]
            delay = None if first is None else a.alarm_index - first
            lines.append(f"  damaged bridge: change on day {args.damage_day}; alarm {delay} campaign(s) after the first "
                         f"damaged campaign; start estimated {a.start_index - first if first is not None else '?'} "
                         f"campaign(s) from it; size {100 * a.size_rel:+.2f} ± {100 * a.size_rel_uncertainty:.2f} % "
                         f"(truth {100 * DAMAGE_REL:+.2f} %, off by {abs(a.size_rel - DAMAGE_REL) / a.size_rel_uncertainty:.1f}σ)")
    else:
        lines.append(f"  undamaged bridge: {len(alerts)} alert(s) over the year")
    return lines


def results_of(db, args, series) -> tuple:
    from ishm.history import monitor_bridge, open_store

    with open_store(db) as store:
        records = store.records()
        bridges = store.bridges()
    monitored = [monitor_bridge(records, b, reference=(YEAR_START, YEAR_START + dt.timedelta(days=args.reference_days)),
                                temperature=series, knee_c=0.0, side="down") for b in bridges]
    return records, monitored


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--days", type=int, default=365)
    p.add_argument("--every", type=int, default=3, help="a campaign every N days (default 3; see Run time)")
    p.add_argument("--runs", type=lambda s: tuple(int(x) for x in s.split(",")), default=(4, 8), help="MIN,MAX runs")
    p.add_argument("--damage-day", type=int, default=240)
    p.add_argument("--reference-days", type=float, default=90.0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--dask-campaigns", type=int, default=100)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--postgres", default=None, metavar="URL", help="also store in this PostgreSQL database")
    p.add_argument("--no-docs", action="store_true", help="do not write this run into docs/benchmarks.md")
    args = p.parse_args(argv)
    from ishm.history import open_store, plan_campaigns, read_temperature_csv
    from ishm.history.schema import TABLE, VERSION_TABLE
    from sim.execute import execute

    work = Path(tempfile.mkdtemp(prefix="ishm-history-year-"))
    args.data = work / "crossings"
    times, temps = temperature_series(args.days, args.seed)
    specs = campaign_specs(args, times, temps)
    print(f"history year: {len(BRIDGES)} bridges, {args.days} days, a campaign every {args.every} day(s) "
          f"({len(specs)} campaigns), {args.runs[0]}-{args.runs[1]} runs, 500 Hz, bogie channels; "
          f"{DAMAGED} loses 2 % of n1 from day {args.damage_day}; seed {args.seed}")
    print(f"temperature: {temps.min():.1f} to {temps.max():.1f} °C, {100 * np.mean(temps < 0):.0f} % of hours below 0 °C")
    sys.stdout.flush()
    t0 = time.perf_counter()
    sim_s = execute(simulate_campaign, specs, workers=args.workers)
    print(f"simulated in {time.perf_counter() - t0:.0f} s ({np.mean(sim_s):.1f} s per campaign on one worker)")
    files = sorted(str(f) for f in args.data.rglob("*.npz"))
    jobs = plan_campaigns(files)
    records, rate = identify_throughput(jobs, workers=args.workers)
    print(f"identified {len(jobs)} campaigns on {args.workers} local processes: {rate:.1f} campaigns/min")
    n_dask = min(args.dask_campaigns, len(jobs))
    dask_records, dask_rate = dask_throughput(jobs[:n_dask], args.workers)
    if dask_records is None:
        print(f"Dask: not measured: {dask_rate}")
    else:
        same, largest = same_answers(records, dask_records)
        print(f"identified {n_dask} campaigns on a local Dask cluster ({args.workers} workers, 1 thread each): "
              f"{dask_rate:.1f} campaigns/min; the same answers as locally (to 1e-9 of each, the same refusals): "
              f"{same}, largest difference {largest:.1e} of the answer")
    write_temperature_csv(work / "temperature.csv", times, temps, args.seed)
    series = read_temperature_csv(work / "temperature.csv")
    stores = [("SQLite", str(work / "history.sqlite"))] + ([("PostgreSQL", args.postgres)] if args.postgres else [])
    results = {}
    for kind, db in stores:
        if kind == "PostgreSQL":
            import psycopg

            with psycopg.connect(db) as conn:
                conn.execute(f"DROP TABLE IF EXISTS {TABLE}, {VERSION_TABLE}")
        with open_store(db) as store:
            outcome = store.add(records)
            again = store.add(records[:3])
        print(f"{kind}: {outcome.summary().splitlines()[0]}; adding 3 again: {len(again.duplicates)} already stored")
        results[kind] = results_of(db, args, series)
    refused = sum(not r.answered for r in records)
    print(f"{len(records)} campaigns stored, {refused} refused")
    print()
    for m in results["SQLite"][1]:
        print("\n".join(report_bridge(m, args, specs)))
        print()
    if "PostgreSQL" in results:
        key = lambda recs: [(r.bridge_id, r.start_utc, r.frequency_hz, r.uncertainty_hz, r.reason) for r in recs]
        same_rows = key(results["SQLite"][0]) == key(results["PostgreSQL"][0])
        same_alerts = ([[a.to_dict() for a in m.detection.alerts] for m in results["SQLite"][1]]
                       == [[a.to_dict() for a in m.detection.alerts] for m in results["PostgreSQL"][1]])
        same_fit = all(np.array_equal(a.compensation.theta, b.compensation.theta)
                       for a, b in zip(results["SQLite"][1], results["PostgreSQL"][1]))
        print(f"SQLite and PostgreSQL: the same records {same_rows}, the same fits {same_fit}, the same alerts {same_alerts}")
    else:
        print("PostgreSQL: not run (give --postgres URL)")
    print(f"time: {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    from _docs import documented      # beside this script: its report goes into docs/benchmarks.md

    with documented(__file__):
        main()
