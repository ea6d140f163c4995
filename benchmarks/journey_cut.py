"""Journeys to crossings: simulate journeys past several bridges, write MDF4 and TDMS, cut, identify per bridge.

For each of ``--journeys`` journeys (a day each, its own trainset scatter and speeds, the same line and
its one irregularity profile) the script simulates the journey (:mod:`sim.journey`), writes it as MDF4
and TDMS, cuts both with the register (:func:`ishm.journey.cut.cut_journey`) and checks that every
passage is found with its entry time within the GPS error.  The speeds are those of
``ishm simulate-journey --speed 80:140`` (:func:`sim.line.journey_speeds`): ``--journeys`` evenly spaced
speeds from 80 to 140 km/h, journey k passing bridge i at the (k + i) mod n-th of them, so that each
bridge is passed once at each speed (a campaign of distinct speeds) and the train brakes or accelerates
between bridges.  It then identifies each bridge from the cut crossings (those cut from the MDF4 file)
and from the same bridges' crossings simulated one by one (the journeys' constant-speed stretches, with
the same sensor noise level), and prints both answers.  Last, it times reading and cutting one hour of
8 channels at 1 kHz with a 1 Hz GPS stream past 20 bridges.

The default run is the issue's demonstration: 10 journeys of 21 km past 6 bridges, accelerometers on
the bogies at 500 Hz; each bridge gets 10 passages at 80-140 km/h.  It takes about 10 minutes on a
loaded 2-core machine (each journey about 18 s to simulate, write, read back and cut in both formats;
the 12 identifications of 10 passages 4-8 minutes; the hour of throughput about 10 s), well under the
20 minutes that would call for a smaller default.

    python benchmarks/journey_cut.py                      # the full demonstration (20+ km, 6 bridges, 10 journeys)
    python benchmarks/journey_cut.py --journeys 2 --no-docs                    # the full line, 2 journeys
    python benchmarks/journey_cut.py --journeys 2 --bridges 2 --length-km 1.5 --throughput-s 60 --no-docs
"""

from __future__ import annotations

import argparse
import csv
import datetime as dt
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _bridges(n: int, length_m: float, seed: int):
    import sim
    from sim.journey import LineBridge

    spans = [33.3, 11.0, 20.0, 15.0, 25.0, 8.0, 30.0, 12.0]
    freqs = [4.52, 11.5, 6.5, 8.0, 5.5, 15.0, 4.8, 10.0]
    first, last = 400.0, length_m - 800.0
    places = np.linspace(first, last, n) if n > 1 else [first]
    return [LineBridge(f"BR{k + 1:02d}", sim.Bridge.from_frequency(spans[k % 8], freqs[k % 8], 8000.0, 0.02, 3),
                       float(x), 100.0) for k, x in enumerate(places)]


def _register(path: Path, rows) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def _journey(k: int, base_bridges, args):
    import dataclasses

    import sim
    from sim.journey import JourneySettings, simulate_journey
    from sim.line import Line, journey_speeds

    speeds = journey_speeds(Line(tuple(base_bridges)), "80:140", args.journeys)[k]
    bridges = [dataclasses.replace(b, speed_kmh=v) for b, v in zip(base_bridges, speeds)]
    train = sim.train_from("articulated-004").with_scatter(0.02, seed=k)
    settings = JourneySettings(fs_hz=args.fs, gps_rate_hz=2.0, gps_sigma_m=3.0, seed=k,
                               start_time=dt.datetime(2024, 5, 1 + k, 8, 0, tzinfo=dt.timezone.utc),
                               gps_dropouts_s=((1.0, 4.0),))
    return simulate_journey(bridges, train, settings), settings


def _cut_and_check(journey, settings, folder: Path, register, suffix: str):
    from ishm.journey.cut import cut_journey
    from ishm.journey.formats import read_recording, write_recording
    from ishm.journey.gps import fixes_from_recording

    path = write_recording(journey.recording, folder / f"journey.{suffix}")
    rec = read_recording(path)
    t0 = time.perf_counter()
    result = cut_journey(rec, register, fixes=fixes_from_recording(rec, sigma_m=settings.gps_sigma_m))
    wall = time.perf_counter() - t0
    errors = {}
    for p in result.passages:
        if p.crossing is None:
            continue
        start = dt.datetime.fromisoformat(p.crossing.extra["start_time"].replace("Z", "+00:00"))
        entry = (start - settings.start_time).total_seconds() + p.crossing.entry_time_s
        errors[p.bridge_id] = (entry - journey.entry_times_s[p.bridge_id]) * journey.speeds_kmh[p.bridge_id] / 3.6
    return result, errors, wall


def _answer(crossings) -> str:
    from ishm.errors import IshmError
    from ishm.identification import identify

    try:
        r = identify(crossings)
    except IshmError as exc:
        return f"bad input: {exc}"
    if r.frequency_hz is None:
        return f"refused ({r.to_dict().get('reason', '')})"
    return f"{r.frequency_hz:.3f} ± {r.uncertainty_hz:.3f} Hz"


def _noisy(crossing, seed: int, rms: float):
    rng = np.random.default_rng(seed)
    return crossing.replace(data=crossing.data + rms * rng.standard_normal(crossing.data.shape), note="noise added")


def _throughput(duration_s: float) -> str:
    """Time to cut ``duration_s`` of 8 channels at 1 kHz with 1 Hz GPS past 20 bridges (read from MDF4)."""
    from ishm.crossing import TrainGeometry
    from ishm.journey.cut import cut_journey
    from ishm.journey.formats import read_recording, write_recording
    from ishm.journey.gps import fixes_from_recording, from_local_m
    from ishm.journey.recording import Recording, RecordedChannel
    from ishm.journey.register import BridgeRegister, RegisteredBridge

    rng = np.random.default_rng(1)
    n = int(duration_s * 1000)
    v = 30.0
    chans = [RecordedChannel(f"b{k // 2 + 1}_{'front' if k % 2 == 0 else 'rear'}", rng.standard_normal(n).astype(float),
                             fs_hz=1000.0, meta={"body": "bogie", "index": k // 2 + 1}) for k in range(8)]
    t = np.arange(0.5, duration_s, 1.0)
    lat, lon = from_local_m(v * t + 3 * rng.standard_normal(t.size), 3 * rng.standard_normal(t.size), (47.0, 8.0))
    chans += [RecordedChannel("lat", lat, "latitude", "deg", times_s=t),
              RecordedChannel("lon", lon, "longitude", "deg", times_s=t)]
    geo = TrainGeometry([0.0, 2.5, 17.5, 20.0, 35.0, 37.5, 52.5, 55.0], (1, 1, 2, 2, 3, 3, 4, 4))
    rec = Recording(dt.datetime(2024, 6, 1, tzinfo=dt.timezone.utc), chans, train=geo.to_dict())
    places = np.linspace(0.05, 0.95, 20) * v * duration_s
    bridges = []
    for k, x in enumerate(places):
        la, lo = from_local_m(np.array([x, x + 20.0]), np.zeros(2), (47.0, 8.0))
        bridges.append(RegisteredBridge(f"T{k}", 20.0, support1_latlon=(la[0], lo[0]), support2_latlon=(la[1], lo[1])))
    register = BridgeRegister(tuple(bridges))
    with tempfile.TemporaryDirectory() as tmp:
        path = write_recording(rec, Path(tmp) / "hour.mf4")
        t0 = time.perf_counter()
        back = read_recording(path)
        t_read = time.perf_counter() - t0
        result = cut_journey(back, register, fixes=fixes_from_recording(back, sigma_m=3.0))
        t_all = time.perf_counter() - t0
    return (f"cutting {duration_s / 3600:.2f} h of 8 channels at 1 kHz (MDF4, 1 Hz GPS, 20 bridges): read "
            f"{t_read:.2f} s, read + cut {t_all:.2f} s, {len(result.crossings)} crossings")


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--journeys", type=int, default=10)
    p.add_argument("--bridges", type=int, default=6)
    p.add_argument("--length-km", type=float, default=21.0)
    p.add_argument("--fs", type=float, default=500.0)
    p.add_argument("--throughput-s", type=float, default=3600.0, help="length of the throughput recording, s")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-docs", action="store_true", help="do not write this run into docs/benchmarks.md")
    args = p.parse_args(argv)
    from ishm.journey.register import read_register
    from sim.journey import register_rows

    started = time.perf_counter()
    base = _bridges(args.bridges, args.length_km * 1000.0, args.seed)
    print(f"{args.journeys} journeys of {args.length_km:g} km past {len(base)} bridges, {args.fs:g} Hz, bogie channels")
    cut_by_bridge: dict = {b.id: [] for b in base}
    single_by_bridge: dict = {b.id: [] for b in base}
    worst = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for k in range(args.journeys):
            t0 = time.perf_counter()
            journey, settings = _journey(k, base, args)
            _register(folder / "register.csv", register_rows(journey, settings))
            register = read_register(folder / "register.csv")
            sim_s = time.perf_counter() - t0
            for suffix in ("mf4", "tdms"):
                result, errors, wall = _cut_and_check(journey, settings, folder, register, suffix)
                found = sorted(errors)
                skipped = [f"{q.bridge_id}: {q.reason}" for q in result.skipped]
                worst = max([worst] + [abs(e) for e in errors.values()])
                print(f"journey {k + 1} ({suffix}): simulated in {sim_s:.0f} s, cut in {wall:.2f} s; found "
                      f"{len(found)}/{len(base)}; entry errors " + ", ".join(f"{b} {errors[b]:+.1f} m" for b in found)
                      + (f"; not cut: {'; '.join(skipped)}" if skipped else ""))
                if suffix == "mf4":
                    for q in result.passages:
                        if q.crossing is not None:
                            cut_by_bridge[q.bridge_id].append(q.crossing)
            for bid, c in journey.crossings.items():
                single_by_bridge[bid].append(_noisy(c, 1000 + k, 0.0049))
    print(f"largest entry-time error: {worst:.1f} m (GPS error 3 m, 1 sigma per coordinate)")
    t0 = time.perf_counter()
    for b in base:
        speeds = sorted(round(c.speed_kmh) for c in cut_by_bridge[b.id])
        print(f"{b.id} (span {b.bridge.span_m:g} m, n1 {b.bridge.frequencies_hz[0]:.2f} Hz, {len(speeds)} passages at "
              f"{', '.join(map(str, speeds))} km/h): cut {_answer(cut_by_bridge[b.id])}; simulated one by one "
              f"{_answer(single_by_bridge[b.id])}")
    print(f"identified {2 * len(base)} campaigns in {time.perf_counter() - t0:.0f} s")
    print(_throughput(args.throughput_s))
    print(f"total {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _docs import documented      # beside this script: its report goes into docs/benchmarks.md

    with documented(__file__):
        main()
