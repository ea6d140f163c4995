"""The crossing inputs of identify, map and coherence: files or folders, and the options of plain logger exports."""

from __future__ import annotations

import argparse

from ishm.commands._common import log


def add_input_options(p: argparse.ArgumentParser):
    p.add_argument("files", nargs="+", metavar="FILE|FOLDER",
                   help="crossing files (.csv, .npz), data-logger exports, or folders of them")
    g = p.add_argument_group("plain logger exports (or a sidecar FILE.toml next to each export)")
    g.add_argument("--map", dest="map_file", help="column map TOML for every file")
    g.add_argument("--time-column", help="name of the time column")
    g.add_argument("--time-index", help="name of a sample-index column (with --fs)")
    g.add_argument("--fs", type=float, dest="fs_hz", help="sampling rate, Hz, with --time-index")
    g.add_argument("--channel", action="append", default=[],
                   help='COLUMN=BODY:INDEX[:POSITION[:OFFSET_M]], e.g. "AI 1/AI 1=bogie:2:front:1.05"')
    g.add_argument("--speed", help="train speed, km/h, or the name of a speed column")
    g.add_argument("--entry-time", help="time at which the leading axle reaches the bridge, s")
    g.add_argument("--units", action="append", default=[], help="UNIT for all channels or COLUMN=UNIT")
    g.add_argument("--span", type=float, dest="span_m", help="bridge span, m")
    g.add_argument("--train", help="train preset or train TOML file")
    g.add_argument("--direction", choices=("forward", "reverse"))


def read_inputs(args) -> tuple:
    """The crossings the command's paths stand for, and their files (a folder's crossing files, as read)."""
    from ishm.io import ColumnMap, expand_inputs, read_many

    options = dict(map_file=args.map_file, time_column=args.time_column, time_index=args.time_index,
                   fs_hz=args.fs_hz, channel=args.channel, speed=args.speed, entry_time=args.entry_time,
                   units=args.units, span_m=args.span_m, train=args.train, direction=args.direction)
    given = {k: v for k, v in options.items() if v not in (None, [], ())}
    column_map = ColumnMap.from_options(**given) if given else None
    files = [str(p) for p in expand_inputs(args.files)]
    crossings = read_many(files, column_map)
    log.info("read %d crossing(s) from %d path(s), %.1f s of records in all", len(crossings), len(args.files),
             sum(c.duration_s for c in crossings))
    return crossings, files

