"""``ishm cut``: journey recordings cut into one crossing per bridge passage; its parser and the run."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ishm.errors import IshmError
from ishm.outputs import FOLDER, check_output, make_output

__all__ = ["add_parser", "number_type"]


def number_type(unit: str, *, minimum: float | None = 0.0, inclusive: bool = False):
    """An argparse ``type``: a finite float above ``minimum`` (at or above it with ``inclusive``; any with None).

    Its error names the value and the bound, in ``unit``; argparse adds the
    option (``argument --min-speed: -5 must be > 0 km/h``).
    """
    bound = "" if minimum is None else f" {'>=' if inclusive else '>'} {minimum:g} {unit}"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        ok = math.isfinite(value) and (minimum is None or value > minimum or (inclusive and value == minimum))
        if not ok:
            raise argparse.ArgumentTypeError(f"{text} must be a finite number{bound or f' ({unit})'}")
        return value

    parse.__name__ = f"number ({unit})"
    return parse


def add_parser(sub) -> None:
    """The ``ishm cut`` subcommand and its options."""
    s = sub.add_parser("cut", help="cut journey recordings into one crossing per bridge passage",
                       description="Find every passage of the register's bridges in one or more journey recordings "
                                   "(MDF4, TDMS, HDF5 or CSV) from their position streams (or GPS logs beside them), "
                                   "and write one crossing per passage (a folder per bridge, each with manifest.json for "
                                   "ishm identify) plus cut.json and passages.csv listing every passage, cut or not, "
                                   "with the reason.")
    s.add_argument("recordings", nargs="+", metavar="RECORDING",
                   help="journey recordings (.mf4, .tdms, .h5, .csv); the passages of all go into one folder, "
                        "numbered per bridge")
    s.add_argument("--register", required=True, metavar="REG", help="the bridge register (.csv or .toml)")
    s.add_argument("--gps", action="append", default=None, metavar="GPS_LOG",
                   help="NMEA (.nmea/.txt/.log) or GPX (.gpx) log beside the recording, once per recording in the "
                        "same order (default: the recordings' own GPS channels)")
    s.add_argument("--gps-sigma", type=number_type("m"), default=None, metavar="M",
                   help="1-sigma error of each fix, m (default: HDOP x 3 m where the log gives HDOP, else 5 m)")
    s.add_argument("--train", default=None, help="train preset or TOML file (default: the recording's own)")
    s.add_argument("--direction", choices=("forward", "reverse"), default="forward",
                   help="with --train: which end of the train leads")
    s.add_argument("--channels", default=None, help="comma-separated acceleration channels (default: all)")
    s.add_argument("--approach", type=number_type("m"), default=120.0, help="track before the bridge, m (default 120)")
    s.add_argument("--exit", type=number_type("m"), default=60.0, help="track after the last axle leaves, m (default 60)")
    s.add_argument("--min-speed", type=number_type("km/h"), default=20.0, help="slowest passage cut, km/h (default 20)")
    s.add_argument("--max-speed", type=number_type("km/h"), default=360.0, help="fastest passage cut, km/h (default 360)")
    s.add_argument("--max-gap", type=number_type("s"), default=3.0, help="longest gap between fixes, s (default 3)")
    s.add_argument("--antenna-offset", type=number_type("m", minimum=None), default=0.0,
                   help="GPS antenna's distance behind the leading axle, m (default 0)")
    s.add_argument("--start-chainage", type=number_type("km", minimum=None), action="append", default=None,
                   metavar="KM",
                   help="chainage at the first sample of the recording's travelled-distance stream, km (once per "
                        "recording, in the same order; with --chainage-direction and a register by chainage)")
    s.add_argument("--chainage-direction", choices=("up", "down"), action="append", default=None,
                   help="with --start-chainage: up if chainage increases as the train travels, down if it decreases "
                        "(once per recording)")
    s.add_argument("--odometer-sigma", type=number_type("m"), default=None, metavar="M",
                   help="with --start-chainage: its 1-sigma error, m (default 5)")
    s.add_argument("--odometer-scale-sigma", type=number_type("%", minimum=0.0, inclusive=True), default=None,
                   metavar="PCT",
                   help="with --start-chainage: the odometer's 1-sigma scale error, %% of the distance travelled "
                        "(default 0.3)")
    s.add_argument("--distance-channel", default=None, metavar="NAME",
                   help="take channel NAME (m or km) as the travelled distance, e.g. an 'odometer' that counts "
                        "travelled distance (a channel named odometer is chainage otherwise)")
    s.add_argument("--format", dest="file_format", choices=("npz", "csv"), default="npz",
                   help="crossing files: npz (default) or csv")
    s.add_argument("--out", required=True, metavar="FOLDER", help="output folder (created if missing)")
    s.set_defaults(func=_cmd_cut)


def _start_chainages(args) -> list:
    """The anchor of each recording's travelled distance (``--start-chainage``), or Nones; options checked."""
    from ishm.journey.odometer import DEFAULT_ODOMETER_SIGMA_M, DEFAULT_SCALE_SIGMA_PCT, StartChainage

    n = len(args.recordings)
    starts, directions = args.start_chainage or [], args.chainage_direction or []
    if not starts:
        for option, value in (("--chainage-direction", args.chainage_direction), ("--odometer-sigma", args.odometer_sigma),
                              ("--odometer-scale-sigma", args.odometer_scale_sigma)):
            if value is not None:
                raise IshmError(f"{option} applies to --start-chainage, which is not given (a travelled distance tied "
                                "to GPS fixes takes its uncertainty from the tie)")
        return [None] * n
    if args.gps or args.gps_sigma is not None:
        raise IshmError("--start-chainage places the travelled distance on a register by chainage; --gps and "
                        "--gps-sigma do not apply to it: leave them out")
    for option, values in (("--start-chainage", starts), ("--chainage-direction", directions)):
        if len(values) != n:
            raise IshmError(f"{option} is given {len(values)} time(s) for {n} recording(s); give it once per "
                            "recording, in the same order")
    sigma = DEFAULT_ODOMETER_SIGMA_M if args.odometer_sigma is None else args.odometer_sigma
    scale = DEFAULT_SCALE_SIGMA_PCT if args.odometer_scale_sigma is None else args.odometer_scale_sigma
    return [StartChainage(km, d, sigma, scale) for km, d in zip(starts, directions)]


def _cut_sources(args, anchors):
    """(recording, fixes, start chainage) of each RECORDING, read when the cut asks for it (one recording in memory
    at a time)."""
    from ishm.journey.formats import read_recording
    from ishm.journey.gps import fixes_from_recording, read_position_log
    from ishm.journey.recording import with_distance_channel

    logs = args.gps or []
    if logs and len(logs) != len(args.recordings):
        raise IshmError(f"--gps is given {len(logs)} time(s) for {len(args.recordings)} recording(s); give one GPS log "
                        "per recording, in the same order, or none (the recordings' own GPS channels)")
    for k, path in enumerate(args.recordings):
        recording = read_recording(path)
        if args.distance_channel is not None:
            recording = with_distance_channel(recording, args.distance_channel)
        if logs:
            fixes = read_position_log(logs[k], recording.start_time, sigma_m=args.gps_sigma)
        elif args.gps_sigma is not None:
            pos = recording.position_channels()
            if not (("latitude" in pos and "longitude" in pos) or "chainage" in pos) and "distance" in pos:
                raise IshmError(f"--gps-sigma is given but {recording.source} has no GPS fixes to apply it to (its "
                                "position stream is a travelled distance); leave it out or give --gps LOG")
            fixes = fixes_from_recording(recording, sigma_m=args.gps_sigma)
        else:
            fixes = None
        yield recording, fixes, anchors[k]


def _cmd_cut(args) -> int:
    from ishm.journey.cut import CutOptions, check_cut_folder, cut_folder_names, cut_recordings, write_cut
    from ishm.journey.register import read_register

    check_output(args.out, FOLDER, option="--out")
    check_cut_folder(args.out, named=f"--out {args.out}")
    if args.min_speed >= args.max_speed:
        raise IshmError(f"--min-speed {args.min_speed:g} km/h must be below --max-speed {args.max_speed:g} km/h")
    options = CutOptions(approach_m=args.approach, exit_m=args.exit, min_speed_kmh=args.min_speed,
                         max_speed_kmh=args.max_speed, max_gap_s=args.max_gap, antenna_offset_m=args.antenna_offset)
    register = read_register(args.register)
    cut_folder_names(b.id for b in register.bridges)
    train = None
    if args.train is not None:
        from ishm.trains import train_geometry

        train = train_geometry(args.train, direction=args.direction)
    channels = None if args.channels is None else [c.strip() for c in args.channels.split(",") if c.strip()]
    anchors = _start_chainages(args)
    result = cut_recordings(_cut_sources(args, anchors), register, train=train, channels=channels, options=options)
    make_output(args.out, FOLDER, option="--out")
    listing = write_cut(result, args.out, file_format=args.file_format)   # the cut logged each skip and note
    bridges = sorted({p.bridge_id for p in result.passages if p.crossing is not None})
    print(f"cut {len(result.crossings)} crossing(s) of {len(result.passages)} passage(s) from "
          f"{len(result.recordings)} recording(s) into {Path(args.out)} ({len(result.skipped)} not cut, listed in "
          f"{listing.name})")
    for b in bridges:
        speeds = sorted(p.speed_kmh for p in result.passages if p.bridge_id == b and p.crossing is not None)
        print(f"  {b}: {len(speeds)} crossing(s) at {', '.join(f'{v:.0f}' for v in speeds)} km/h")
    return 0

