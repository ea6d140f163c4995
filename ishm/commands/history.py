"""``ishm history``: a bridge's frequency history (add, list, export, plot, compensate, detect): parsers, runs."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ishm.commands._common import CommandParser, HelpFormatter, Progress, workers_option
from ishm.errors import IshmError
from ishm.outputs import FILE, check_output, make_output

__all__ = ["add_parser"]


HISTORY_EXIT = """exit status:
  0    done (detect: no alert)
  1    detect: an alert was raised (printed with the bridge, the change's start, size and evidence)
  2    bad input or usage: one line on stderr, nothing stored or written"""

ANALYSIS_EXIT = """Every bridge of the store is analysed (or --bridge's); a bridge that cannot be (too few reference
answers, no temperatures) is named on stderr with the reason, and the others are analysed.

exit status:
  0    done (detect: no alert on any bridge analysed)
  1    detect: an alert was raised on a bridge (printed with the change's start, size and evidence)
  2    bad input or usage, an empty store, or no bridge could be analysed: one line on stderr"""


def add_parser(sub) -> None:
    """The ``ishm history`` subcommands: add, list, export, plot, compensate, detect."""
    h = sub.add_parser("history", help="a bridge's frequency history: store, compensate for temperature, detect change",
                       description="Store every identification (SQLite file by default, PostgreSQL by URL), list "
                                   "and export them, compensate for temperature and detect a change.",
                       epilog=HISTORY_EXIT, formatter_class=HelpFormatter)
    hs = h.add_subparsers(dest="history_command", parser_class=CommandParser, metavar="SUBCOMMAND")
    h.set_defaults(func=lambda args: h.error("a subcommand is required: add, list, export, plot, compensate, detect"))

    def common(p):
        p.add_argument("--db", default=None, metavar="PATH|URL",
                       help="the store: a SQLite file or postgresql://USER@HOST:PORT/DB (default ./ishm-history.sqlite)")

    a = hs.add_parser("add", help="store identifications (JSON files, or identify crossings)", epilog=HISTORY_EXIT,
                      formatter_class=HelpFormatter)
    a.add_argument("files", nargs="*", metavar="JSON", help="an identification JSON (ishm identify --json)")
    a.add_argument("--identify", nargs="+", metavar="FOLDER", default=None,
                   help="crossing files or folders: grouped by bridge (metadata bridge_id) and campaign window "
                        "(metadata start_time, as ishm cut writes it), each campaign identified; a campaign the "
                        "identification rejects is stored as a refusal with the reason")
    a.add_argument("--bridge", default=None, help="bridge id of a JSON file, or of crossings that name none")
    a.add_argument("--start", default=None, help="a JSON file's first crossing, ISO 8601 UTC (not with --identify)")
    a.add_argument("--end", default=None, help="its last crossing's end, ISO 8601 UTC (default: --start)")
    a.add_argument("--temperature-c", type=float, default=None,
                   help="a JSON file's campaign temperature, °C (not with --identify: the crossings' metadata)")
    a.add_argument("--window", type=float, default=24.0, help="campaign window, hours (default 24)")
    a.add_argument("--workers", type=workers_option, default=None, help="processes, >= 1 (default: all cores)")
    a.add_argument("--scheduler", default=None, help="address of a Dask scheduler to identify on")
    a.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    common(a)
    a.set_defaults(func=_cmd_history_add)

    li = hs.add_parser("list", help="list the stored campaigns")
    li.add_argument("--bridge", default=None)
    common(li)
    li.set_defaults(func=_cmd_history_list)

    e = hs.add_parser("export", help="write the stored campaigns as CSV (or Parquet, with pyarrow)")
    e.add_argument("--out", required=True, help="a .csv or .parquet file")
    e.add_argument("--bridge", default=None)
    common(e)
    e.set_defaults(func=_cmd_history_export)

    pl = hs.add_parser("plot", help="frequency against time (2σ), refusals marked, temperature beside it")
    pl.add_argument("--bridge", required=True)
    pl.add_argument("--out", required=True, help="figure file (.png, .pdf or .svg)")
    pl.add_argument("--temperature", default=None, metavar="CSV", help="temperature series: time,temperature_c[,bridge_id]")
    common(pl)
    pl.set_defaults(func=_cmd_history_plot)

    for name, func, text in (("compensate", _cmd_history_compensate, "fit the temperature model on a reference period"),
                             ("detect", _cmd_history_detect, "CUSUM change detection on the compensated residuals")):
        c = hs.add_parser(name, help=text, epilog=ANALYSIS_EXIT, formatter_class=HelpFormatter)
        c.add_argument("--bridge", default=None, help="one bridge (default: every bridge in the store)")
        c.add_argument("--reference", type=_utc_pair, default=None, metavar="START,END",
                       help="reference period, ISO 8601, ends included (a date-only END is the end of that day; "
                            "default: each bridge's first 90 days)")
        c.add_argument("--temperature", default=None, metavar="CSV",
                       help="temperature series: time,temperature_c[,bridge_id] (default: the records' own)")
        c.add_argument("--t0", type=float, default=10.0, help="reference temperature T0, °C (default 10)")
        c.add_argument("--knee", default="0", help="knee of the freezing branch, °C, or 'fit' (default 0)")
        if name == "detect":
            c.add_argument("--arl0", type=float, default=3652.5,
                           help="campaigns between false alarms (default 3652.5: one per 10 years of daily campaigns)")
            c.add_argument("--shift", type=float, default=1.0, help="shift to detect, σ of the residuals (default 1)")
            c.add_argument("--side", choices=("down", "up", "both"), default="down",
                           help="down: a frequency drop (damage; default), up, or both")
        c.add_argument("--json", action="store_true", help="print JSON")
        common(c)
        c.set_defaults(func=func)


def _history_store(args, *, create: bool):
    from ishm.history import DEFAULT_DB, open_store
    from ishm.history.store import describe_db

    if args.db is None:
        print(f"ishm: history store: {describe_db(DEFAULT_DB)} (the default; --db PATH|URL for another)",
              file=sys.stderr)
    return open_store(args.db or DEFAULT_DB, create=create)


def _utc_pair(text: str) -> tuple:
    from ishm.history import parse_utc

    parts = text.split(",")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"{text!r} must be START,END in ISO 8601 (e.g. 2024-01-01,2024-03-31)")
    try:
        return (parse_utc(parts[0], what="--reference"), parse_utc(parts[1], what="--reference", end_of_day=True))
    except IshmError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _history_json_records(args) -> list:
    from ishm.history import parse_utc, record_from_identification

    if not args.files:
        return []
    if args.bridge is None or args.start is None:
        raise IshmError("identification JSON files need --bridge ID and --start TIME (ISO 8601, UTC) of their "
                        "crossings; or use --identify FOLDER on crossings that carry both")
    if len(args.files) > 1:
        raise IshmError(f"{len(args.files)} JSON files share one --bridge and --start: add them one at a time")
    path = Path(args.files[0])
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise IshmError(f"{path}: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise IshmError(f"{path}: not JSON ({exc}); write it with ishm identify --json") from None
    start = parse_utc(args.start, what="--start")
    try:
        return [record_from_identification(data, bridge_id=args.bridge, start_utc=start,
                                           end_utc=parse_utc(args.end, what="--end") if args.end else start,
                                           temperature_c=args.temperature_c,
                                           temperature_from=None if args.temperature_c is None else "given")]
    except IshmError as exc:
        raise IshmError(f"{path}: {exc}") from None


def _check_add_options(args) -> None:
    if not args.files and not args.identify:
        raise IshmError("give identification JSON files, or --identify FOLDER of crossings")
    if args.identify:
        given = [option for option, value in (("JSON files", args.files or None), ("--start", args.start),
                                              ("--end", args.end), ("--temperature-c", args.temperature_c))
                 if value is not None]
        if given:
            raise IshmError(f"{', '.join(given)} cannot go with --identify: the crossings' metadata give each "
                            "campaign's bridge, time and temperature; add JSON files in a separate ishm history add")


def _cmd_history_add(args) -> int:
    from ishm.history import identify_campaigns, plan_campaigns
    from ishm.io import expand_inputs

    _check_add_options(args)
    if not args.identify:
        records = _history_json_records(args)          # checked before the store is opened or created
        with _history_store(args, create=True) as store:
            return _add_and_report(store, records)
    files = [str(p) for p in expand_inputs(args.identify)]
    jobs = plan_campaigns(files, bridge_id=args.bridge, window_h=args.window)
    with _history_store(args, create=True) as store:   # opened before the identifications take their time
        records = identify_campaigns(jobs, workers=args.workers, scheduler=args.scheduler,
                                     progress=Progress("identifying", not args.quiet))
        failed = sum(r.reason is not None and r.reason.startswith("not identified: ") for r in records)
        if failed:
            print(f"ishm: {failed} campaign(s) not identified, stored as refusals with the reason "
                  "(ishm history list shows them)", file=sys.stderr)
        return _add_and_report(store, records)


def _add_and_report(store, records) -> int:
    outcome = store.add(records)
    print(outcome.summary())
    print(f"stored in {store.name}")
    return 0


def _cmd_history_list(args) -> int:
    with _history_store(args, create=False) as store:
        records = store.records(args.bridge)
    for r in records:
        print(f"{r.record_id:6d}  {r.describe()}")
    print(f"{len(records)} campaign(s)" + ("" if args.bridge is None else f" of bridge {args.bridge}"))
    return 0


def _cmd_history_export(args) -> int:
    from ishm.history import export_records
    from ishm.history.export import check_export_path

    check_export_path(args.out)
    check_output(args.out, FILE, option="--out")
    with _history_store(args, create=False) as store:
        records = store.records(args.bridge)
    n = export_records(records, make_output(args.out, FILE, option="--out"))
    print(f"wrote {n} campaign(s) to {args.out}")
    return 0


def _history_monitoring(args):
    from ishm.history import monitor_bridges, read_temperature_csv

    series = None if args.temperature is None else read_temperature_csv(args.temperature)
    knee = "fit" if args.knee == "fit" else _float_option("--knee", args.knee, "°C or 'fit'")
    with _history_store(args, create=False) as store:
        records = store.records()
        bridges = [args.bridge] if args.bridge else store.bridges()
        name = store.name
    if not records:
        raise IshmError(f"the store {name} has no campaigns: add identifications first (ishm history add)")
    if args.bridge and args.bridge not in {r.bridge_id for r in records}:
        raise IshmError(f"--bridge {args.bridge!r} has no campaigns in the store (ishm history list shows them)")
    monitored, failures = monitor_bridges(records, bridges, reference=args.reference, temperature=series,
                                          t0_c=args.t0, knee_c=knee, arl0=getattr(args, "arl0", 3652.5),
                                          shift_sigma=getattr(args, "shift", 1.0),
                                          side=getattr(args, "side", "down"))
    if not monitored:
        if len(failures) == 1:
            raise IshmError(failures[0][1])
        raise IshmError("no bridge could be analysed: " + "; ".join(f"{b}: {why}" for b, why in failures))
    for bridge, why in failures:
        print(f"ishm: bridge {bridge} not analysed: {why}", file=sys.stderr)
    return records, series, monitored


def _float_option(option, text, what):
    try:
        return float(text)
    except ValueError:
        raise IshmError(f"{option} {text!r} must be a number ({what})") from None


def _cmd_history_compensate(args) -> int:
    _, _, monitored = _history_monitoring(args)
    if args.json:
        print(json.dumps([{k: v for k, v in m.to_dict().items() if k in ("bridge_id", "compensation", "residuals")}
                          for m in monitored], indent=1, allow_nan=False))
        return 0
    for m in monitored:
        print(m.compensation.summary())
        res = m.residuals
        if len(res):
            print(f"  residuals: {len(res)} campaigns, rms {1e3 * float((res.r_hz ** 2).mean()) ** 0.5:.2f} mHz, "
                  f"standardised rms {float((res.z ** 2).mean()) ** 0.5:.2f}")
    return 0


def _cmd_history_detect(args) -> int:
    _, _, monitored = _history_monitoring(args)
    if args.json:
        print(json.dumps([m.to_dict() for m in monitored], indent=1, allow_nan=False))
    else:
        print("\n".join(m.summary() for m in monitored))
    return 1 if any(m.detection.alerts for m in monitored) else 0


def _cmd_history_plot(args) -> int:
    from ishm.history import attach_temperatures, read_temperature_csv
    from ishm.history.plotting import plot_history
    from ishm.plotting import save_figure

    out = Path(args.out)
    if out.suffix.lower() not in (".png", ".pdf", ".svg"):
        raise IshmError(f"--out {out} must end in .png, .pdf or .svg")
    check_output(out, FILE, option="--out")
    series = None if args.temperature is None else read_temperature_csv(args.temperature)
    with _history_store(args, create=False) as store:
        records = store.records(args.bridge)
    if not records:
        raise IshmError(f"--bridge {args.bridge!r} has no campaigns in the store (ishm history list shows them)")
    records, _ = attach_temperatures(records, series)
    fig = plot_history(records, bridge_id=args.bridge)
    save_figure(fig, make_output(out, FILE, option="--out"))
    print(f"wrote {out} ({len(records)} campaigns of bridge {args.bridge})")
    return 0

