"""``ishm simulate-journey``: journeys along a line past several bridges, as a logger records them."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ishm.commands.cut import number_type
from ishm.errors import IshmError
from ishm.outputs import FOLDER, check_output

__all__ = ["add_parser"]


def add_parser(sub) -> None:
    """The ``ishm simulate-journey`` subcommand and its options."""
    s = sub.add_parser("simulate-journey", help="simulate journeys along a line past several bridges, as a logger "
                                                "records them",
                       description="Simulate one or more journeys of a train along a line with several bridges and "
                                   "write what a train-borne logger and the infrastructure manager would give: each "
                                   "journey's recording (MDF4, TDMS or HDF5) with its GPS stream (or an NMEA/GPX log "
                                   "beside it), the bridge register (register.csv) and journeys.json (the truth), "
                                   "last.  Journey k runs on day k; ishm cut turns the recordings into crossings.")
    s.add_argument("--bridges", default="demo-line", metavar="PRESET|FILE",
                   help="the line: the preset demo-line (3 bridges on 3 km, default) or a line description "
                        "(.csv or .toml: id, chainage_m, span_m, frequency_hz, mass_kg_m, damping, speed_kmh, track)")
    s.add_argument("--journeys", type=int, default=1, help="number of journeys, one a day (default 1)")
    s.add_argument("--speed", default=None, metavar="KM/H",
                   help="100 (every bridge), one per bridge (90,110,100), or a range 80:130: the journeys' speeds "
                        "evenly spaced over it, each bridge passed once at each (default: the line's speed_kmh, "
                        "else 80:130)")
    s.add_argument("--train", default="articulated-004", help="train preset or train TOML file")
    s.add_argument("--scatter", type=float, default=0.0,
                   help="trainset scatter of masses and suspension per journey, relative std (default 0)")
    s.add_argument("--fs", type=number_type("Hz"), default=1000.0, help="accelerometer sampling rate, Hz (default 1000)")
    s.add_argument("--channels", default="bogies", help="channel names or groups as for ishm simulate (default bogies)")
    s.add_argument("--noise", type=float, default=0.0049, help="sensor noise, m/s² rms (default 0.0049)")
    s.add_argument("--irregularity", default="german-low", help="track PSD of the line, or none (default german-low)")
    s.add_argument("--gps-rate", type=number_type("Hz"), default=2.0, help="GPS fixes per second, Hz (default 2)")
    s.add_argument("--gps-sigma", type=number_type("m", inclusive=True), default=3.0, help="GPS error, 1 sigma in east and north, m (default 3)")
    s.add_argument("--dropout", type=_dropout, action="append", metavar="START:LENGTH",
                   help="a GPS dropout, s after each journey's start (repeat for more)")
    s.add_argument("--gps-log", choices=("nmea", "gpx"), default=None,
                   help="write the GPS stream as a log beside each recording instead of into it")
    s.add_argument("--start", type=_start_time, default=_start_time("2024-05-01T08:00:00Z"), metavar="ISO",
                   help="journey 1's start time, ISO 8601 with time zone (default 2024-05-01T08:00:00Z)")
    s.add_argument("--seed", type=int, default=0, help="seed of the irregularity, noise, GPS errors and scatter")
    s.add_argument("--format", dest="file_format", choices=("mf4", "tdms", "h5"), default="mf4",
                   help="recording format (default mf4)")
    s.add_argument("--out", required=True, metavar="FOLDER", help="output folder (created if missing)")
    s.add_argument("-q", "--quiet", action="store_true", help="no estimate or summary")
    s.set_defaults(func=_cmd_simulate_journey)


def _dropout(text: str) -> tuple:
    """``--dropout START:LENGTH``: a GPS dropout, s after the journey's start."""
    try:
        start, length = (float(x) for x in text.split(":"))
    except ValueError:
        start = length = float("nan")
    if not (math.isfinite(start) and math.isfinite(length) and start >= 0 and length > 0):
        raise argparse.ArgumentTypeError(f"{text!r} is not a dropout START:LENGTH in s, like 40:6 (START >= 0, "
                                         "LENGTH > 0)")
    return start, length


def _start_time(text: str):
    """``--start``: an ISO 8601 date and time with its time zone (Z for UTC)."""
    import datetime as dt

    try:
        t = dt.datetime.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError:
        t = None
    if t is None or t.tzinfo is None:
        raise argparse.ArgumentTypeError(f"{text!r} is not an ISO 8601 time with its time zone, like "
                                         "2024-05-01T08:00:00Z")
    return t


def _cmd_simulate_journey(args) -> int:
    import sim
    from sim.journey import JourneySettings
    from sim.journey_folder import simulate_journeys_to_folder
    from sim.line import journey_speeds, line_preset, read_line
    from sim.settings import Irregularity

    check_output(args.out, FOLDER, option="--out")
    line = line_preset(args.bridges) if not Path(args.bridges).suffix else read_line(args.bridges)
    speeds = journey_speeds(line, args.speed, args.journeys)
    train = sim.train_from(args.train)
    if not (math.isfinite(args.noise) and args.noise >= 0):
        raise IshmError(f"--noise {args.noise:g} must be a finite rms >= 0, m/s² (0 for none)")
    irregularity = None if args.irregularity.lower() == "none" else Irregularity(psd=args.irregularity,
                                                                                    seed=args.seed)
    settings = JourneySettings(fs_hz=args.fs, channels=tuple(c.strip() for c in args.channels.split(",") if c.strip()),
                               noise_rms_m_s2=args.noise, irregularity=irregularity, gps_rate_hz=args.gps_rate,
                               gps_sigma_m=args.gps_sigma, gps_dropouts_s=tuple(args.dropout or ()),
                               start_time=args.start, seed=args.seed)

    def announce(estimate):
        if not args.quiet:
            print(f"ishm: simulating {estimate.describe()}", file=sys.stderr, flush=True)

    simulate_journeys_to_folder(line, train, speeds, args.out, settings, file_format=args.file_format,
                                gps_log=args.gps_log, scatter=args.scatter, before_start=announce,
                                report=None if args.quiet else print)
    return 0

