"""The ``ishm`` command line.

Thin by design: every subcommand parses its arguments and calls library
functions.  A bad argument or file prints one line on stderr and exits with
status 2 (the other statuses: :data:`EXIT_STATUSES`).  Every output path goes
through :mod:`ishm.outputs` before any work.  Tests call :func:`main` with an
argument list.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import sys
import time
from pathlib import Path

from ishm import __version__
from ishm.console import StatusLine, command_logging
from ishm.errors import IshmError
from ishm.interrupt import Interrupted, exit_status, raise_on_sigterm, restore_sigterm
from ishm.outputs import FILE, FOLDER, check_output, make_output

__all__ = ["main"]

log = logging.getLogger("ishm.cli")        # not __name__: that is "__main__" under python -m

#: The exit statuses, shown by ``ishm --help`` and ``ishm identify --help``.
EXIT_STATUSES = """exit status:
  0    done (identify: the bridge frequency was identified)
  1    identify refused: the evidence is insufficient; the summary (or JSON) is printed,
       its frequency null, with the reason (and the refused candidate, if there is one)
  2    bad input or usage: one line on stderr, nothing written; also a figure that could
       not be written after the answer was printed
  130  interrupted (Ctrl-C, SIGINT)
  143  terminated (SIGTERM)"""


#: The subcommands, as a bare ``ishm`` lists them.
COMMANDS = ("simulate", "identify", "map", "speeds", "coherence", "demo", "simulate-journey", "cut", "history")


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line (no usage block) and exit 2."""

    def error(self, message):
        raise _UsageError(f"{self.prog}: {message} (see '{self.prog} --help')")


class _CommandParser(_Parser):
    """A subcommand's parser: also takes ``-v/--verbose`` after the command (``ishm identify -v ...``)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                          help="log each stage with its time on stderr (also before the command)")


class _HelpFormatter(argparse.HelpFormatter):
    """Wraps paragraphs as argparse does, but keeps a text with line breaks (a table) as written."""

    def _fill_text(self, text, width, indent):
        if "\n" in text:
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)


# ----------------------------------------------------------------------- helpers
def _workers(text: str) -> int:
    """``--workers``: a whole number of processes >= 1."""
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of processes >= 1 (leave it out for all cores)")
    return n


def _float_pair(text: str) -> tuple:
    try:
        a, b = (float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not two numbers like 1,80") from None
    return a, b


class _Progress:
    """A one-line progress bar on stderr (only on a terminal)."""

    def __init__(self, label: str, enabled: bool):
        self.label = label
        self.enabled = enabled and sys.stderr.isatty()

    def __call__(self, done: int, total: int):
        if not self.enabled:
            return
        width = 30
        fill = int(width * done / max(total, 1))
        sys.stderr.write(f"\r{self.label} [{'#' * fill}{'.' * (width - fill)}] {done}/{total}")
        if done == total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def _add_simulation_options(p: argparse.ArgumentParser):
    g = p.add_argument_group("bridge (a preset, or span + EI or frequency + mass + damping)")
    g.add_argument("--bridge", default=None,
                   help="bridge preset: steel-33 (default), fictitious-11, fictitious-5")
    g.add_argument("--span", type=float, help="span L, m")
    g.add_argument("--ei", type=float, help="bending stiffness EI, N·m²")
    g.add_argument("--frequency", type=float, help="first bending frequency n1, Hz (instead of --ei)")
    g.add_argument("--mass", type=float, help="mass per length μ, kg/m")
    g.add_argument("--damping", type=float, help="damping ratio ζ (0.0188 = 1.88 %%)")
    g.add_argument("--modes", type=int, default=5, help="number of bending modes (default 5)")
    g = p.add_argument_group("train and run")
    g.add_argument("--train", default="articulated-004",
                   help="train preset (articulated-004, shinkansen-8, quarter-car) or a train TOML file")
    g.add_argument("--direction", choices=("forward", "reverse"), default="forward",
                   help="forward: the train's first end (b1) leads; reverse: its last bogie leads")
    g.add_argument("--scatter", type=float, default=0.0,
                   help="bogie-to-bogie scatter of masses and suspension, relative std (0.03 = 3 %%)")
    g = p.add_argument_group("track and sensors")
    g.add_argument("--irregularity", default="german-low",
                   help="track PSD: german-low (default), german-high, fra-1..fra-6, or none")
    g.add_argument("--band", type=_float_pair, default=(1.0, 80.0),
                   help="irregularity wavelength band, m, as MIN,MAX (default 1,80)")
    g.add_argument("--wheel-roughness", type=float, default=0.0,
                   help="independent roughness per wheel, relative to the shared profile (e.g. 0.1)")
    g.add_argument("--wheel-roughness-per-run", action="store_true",
                   help="draw each wheel's roughness anew for every run (default: the same in every run)")
    g.add_argument("--trainset-scatter-per-run", type=float, default=0.0, metavar="REL",
                   help="a trainset of its own in every run: masses and suspension scattered by REL (relative "
                        "std, 0.03 = 3 %%) and its own wheel out-of-roundness shapes (default 0: the same train)")
    g.add_argument("--wheel-out-of-round", default=None, metavar="MM",
                   help="wheel out-of-roundness of orders 1-3, mm: one amplitude for all three or A1,A2,A3 "
                        "(e.g. 0.05), at an angle drawn per run; default: round wheels")
    g.add_argument("--payload", type=_float_pair, default=None, metavar="MIN,MAX",
                   help="mass added to each car body, kg, drawn per run in [MIN, MAX] (default: none)")
    g.add_argument("--noise", type=float, default=0.0049,
                   help="sensor noise, m/s² rms (default 0.0049 = 0.0005 g); 0 for none")
    g.add_argument("--quantisation", type=float, default=None,
                   help="resolution (LSB) of the acceleration channels, m/s² (default: none)")
    g.add_argument("--bridge-points", default="0.25,0.5,0.75",
                   help="bridge sensor positions as fractions of the span (default 0.25,0.5,0.75)")
    g.add_argument("--fs", type=float, default=1000.0, help="output sampling rate, Hz (default 1000)")
    g.add_argument("--channels", default="default",
                   help="comma-separated channel names or groups: bogies, carbodies, masses, wheelsets, "
                        "bridge, forces, default, all")
    g.add_argument("--seed", type=int, default=0, help="seed of irregularity, scatter and noise")


def _fractions(text: str) -> tuple:
    try:
        return tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise IshmError(f"--bridge-points {text!r} must be fractions of the span like 0.25,0.5") from None


#: Simulation options checked by their own names before the library sees them:
#: (option, attribute, is the value valid, what it must be).
_SIMULATION_CHECKS = (
    ("--fs", "fs", lambda v: math.isfinite(v) and v > 0, "a finite, positive sampling rate, Hz"),
    ("--modes", "modes", lambda v: v >= 1, "a whole number of bending modes >= 1"),
    ("--scatter", "scatter", lambda v: 0 <= v <= 0.2, "a relative standard deviation in [0, 0.2] (0.03 = 3 %)"),
    ("--noise", "noise", lambda v: math.isfinite(v) and v >= 0, "a finite rms >= 0, m/s² (0 for none)"),
    ("--wheel-roughness", "wheel_roughness", lambda v: math.isfinite(v) and v >= 0,
     "a finite level >= 0, relative to the shared profile"),
    ("--quantisation", "quantisation", lambda v: v is None or (math.isfinite(v) and v > 0),
     "a finite, positive resolution, m/s²"),
)


def _check_simulation_options(args) -> None:
    """Refuse a simulation option outside its range, naming the option as the user typed it."""
    for option, attribute, valid, what in _SIMULATION_CHECKS:
        value = getattr(args, attribute)
        if not valid(value):
            raise IshmError(f"{option} {value:g} must be {what}")


def _out_of_round(text: str | None):
    """The --wheel-out-of-round amplitudes (mm) as a WheelOutOfRound of orders 1-3, or None."""
    if text is None:
        return None
    from sim.settings import WheelOutOfRound

    try:
        mm = [float(x) for x in text.split(",")]
    except ValueError:
        mm = []
    if len(mm) not in (1, 3) or not all(math.isfinite(a) and a >= 0 for a in mm):
        raise IshmError(f"--wheel-out-of-round {text!r} must be one amplitude >= 0 mm or three as A1,A2,A3 "
                        "(orders 1-3), e.g. 0.05")
    return WheelOutOfRound(amplitudes_m=tuple(a * 1e-3 for a in mm * (3 // len(mm))), orders=(1, 2, 3))


def _build(args):
    """Bridge, train and settings from parsed simulation options."""
    import sim
    from sim.simulate import Irregularity, SimulationSettings

    _check_simulation_options(args)

    custom = [args.span, args.ei, args.frequency, args.mass, args.damping]
    if any(v is not None for v in custom):
        if args.bridge is not None:
            raise IshmError("give either --bridge PRESET or custom values (--span, --ei/--frequency, --mass, --damping)")
        missing = [n for n, v in (("--span", args.span), ("--mass", args.mass), ("--damping", args.damping))
                   if v is None]
        if args.ei is None and args.frequency is None:
            missing.append("--ei or --frequency")
        if missing:
            raise IshmError(f"a custom bridge also needs {', '.join(missing)}")
        if args.ei is not None and args.frequency is not None:
            raise IshmError("give --ei or --frequency, not both")
        if args.ei is not None:
            bridge = sim.Bridge(args.span, args.ei, args.mass, args.damping, args.modes, name="custom")
        else:
            bridge = sim.Bridge.from_frequency(args.span, args.frequency, args.mass, args.damping,
                                               args.modes, name="custom")
    else:
        bridge = sim.bridge_preset(args.bridge or "steel-33", n_modes=args.modes)
    train = sim.train_from(args.train)
    if args.scatter:
        train = train.with_scatter(args.scatter, seed=args.seed)
    irregularity = None
    out_of_round = _out_of_round(args.wheel_out_of_round)
    if args.irregularity.lower() != "none":
        irregularity = Irregularity(psd=args.irregularity, wavelength_band_m=args.band,
                                    wheel_roughness=args.wheel_roughness, seed=args.seed,
                                    wheel_roughness_per_run=args.wheel_roughness_per_run, out_of_round=out_of_round)
    elif out_of_round is not None:      # smooth rails, out-of-round wheels
        irregularity = Irregularity(scale=0.0, seed=args.seed, out_of_round=out_of_round)
    settings = SimulationSettings(
        payload_kg=args.payload, trainset_scatter_per_run=args.trainset_scatter_per_run,
        fs_hz=args.fs, irregularity=irregularity,
        channels=tuple(c.strip() for c in args.channels.split(",") if c.strip()),
        noise_rms_m_s2=args.noise, direction=args.direction, seed=args.seed,
        quantisation_m_s2=args.quantisation, bridge_points=_fractions(args.bridge_points),
    )
    return bridge, train, settings


# ----------------------------------------------------------------------- commands
def _cmd_simulate(args) -> int:
    from sim.simulate import parse_speeds, simulate_to_folder

    check_output(args.out, FOLDER, option="--out")
    speeds = parse_speeds(args.speeds)
    bridge, train, settings = _build(args)

    def announce(estimate):
        if not args.yes:
            estimate.check_limits()                   # a sweep over the limits needs --yes
        if not args.quiet:
            print(f"ishm: simulating {estimate.describe()}", file=sys.stderr, flush=True)

    bar = _Progress("simulating", not args.quiet)
    try:
        manifest = simulate_to_folder(bridge, train, speeds, args.out, settings, workers=args.workers,
                                      scheduler=args.scheduler, precision=args.precision,
                                      file_format=args.file_format, progress=bar, before_start=announce)
    except KeyboardInterrupt:
        if bar.enabled:
            sys.stderr.write("\n")                  # end the progress bar's line before the message
        raise
    if not args.quiet:
        print(f"wrote {len(speeds)} crossing(s) and {manifest.name} to {Path(args.out)}")
    return 0


def _cmd_speeds(args) -> int:
    from ishm.speeds import speed_report

    runs = ()
    if args.runs:
        try:
            runs = tuple(float(x) for x in args.runs.split(","))
        except ValueError:
            raise IshmError(f"--runs {args.runs!r} must be speeds in km/h like 135,150") from None
        bad = [v for v in runs if not (math.isfinite(v) and v > 0)]
        if bad:
            raise IshmError(f"--runs {args.runs} holds {bad[0]:g}: run speeds must be positive, km/h")
    report = speed_report(args.frequency, args.span, args.spacing, run_speeds_kmh=runs,
                          max_speed_kmh=args.max_speed)
    if args.json:
        print(json.dumps(report.to_dict(), indent=1))
        return 0
    print(f"bridge n1 = {args.frequency:g} Hz, span L = {args.span:g} m, axle-group spacing s = {args.spacing:g} m")
    print("resonance speeds v_crit,i = s·n1/i:")
    for c in report.resonance:
        print(f"  i = {c.order:2d}: {c.speed_kmh:8.1f} km/h  ({c.speed_m_s:6.2f} m/s)")
    print("cancellation speeds v_canc,i = 2·L·n1/(2i+1), i >= 1:")
    for c in report.cancellation:
        print(f"  i = {c.order:2d}: {c.speed_kmh:8.1f} km/h  ({c.speed_m_s:6.2f} m/s)")
    for r in report.runs:
        d = r.to_dict()
        flags = [k for k in ("near_resonance", "near_cancellation") if d.get(k)]
        print(f"run {d['speed_kmh']:g} km/h: {', '.join(flags) if flags else 'clear of both'}")
    if report.recommended_speeds:
        print("best speeds for identification (near resonance, away from cancellation):")
        for rng in report.recommended_speeds:
            print(f"  {rng.low_kmh:.0f}-{rng.high_kmh:.0f} km/h (around v_crit,{rng.resonance_order} = "
                  f"{rng.resonance_speed_kmh:.1f} km/h)")
    return 0


def _add_input_options(p: argparse.ArgumentParser):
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


def _read_inputs(args) -> tuple:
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


def _cmd_identify(args) -> int:
    from ishm.identification import FROM_CROSSINGS, identify

    if not (args.max_uncertainty > 0):
        raise IshmError(f"--max-uncertainty {args.max_uncertainty!r} must be a positive fraction (0.05 = 5 %)")
    no_model = args.train_model is not None and args.train_model.lower() == "none"
    if args.unsprung_mass is not None and args.train_model is not None and not no_model:
        raise IshmError("give --unsprung-mass or --train-model for the unloaded estimate, not both")
    if args.unsprung_mass is not None and args.bridge_mass is None:
        raise IshmError("--unsprung-mass needs --bridge-mass KG_PER_M too; or drop it for the train model the "
                        "crossings describe (or --train-model PRESET|FILE), with which the bridge is weighed from its "
                        "response when --bridge-mass is not given")
    if not (0.0 <= args.mass_uncertainty < 1.0):
        raise IshmError(f"--mass-uncertainty {args.mass_uncertainty!r} must be a fraction in [0, 1) (0.1 = 10 %)")
    if no_model and args.unsprung_mass is None and (args.bridge_mass is not None or args.mass_uncertainty):
        raise IshmError("--bridge-mass and --mass-uncertainty are for the unloaded estimate, which --train-model none "
                        "turns off: give --unsprung-mass KG (per axle) with them, or drop --train-model none")
    if no_model:
        train_model = None
    elif args.train_model is not None:
        from ishm.loading import vehicle_model

        train_model = vehicle_model(args.train_model)         # an unknown preset or unreadable file fails first
    else:
        train_model = FROM_CROSSINGS                           # the crossings' own, if they describe their train
    for flag, value in (("--unsprung-mass", args.unsprung_mass), ("--bridge-mass", args.bridge_mass)):
        if value is not None and not (value > 0 and value < float("inf")):
            raise IshmError(f"{flag} {value!r} must be a positive mass (kg per axle, kg/m)")
    if args.plot:
        check_output(args.plot, FOLDER, option="--plot")
    crossings, files = _read_inputs(args)
    result = identify(crossings, band_hz=args.band, files=[Path(f).name for f in files], method=args.method,
                      max_rel_uncertainty=args.max_uncertainty, unsprung_mass_kg=args.unsprung_mass,
                      bridge_mass_kg_m=args.bridge_mass, train_model=train_model,
                      mass_uncertainty=args.mass_uncertainty)
    with StatusLine.paused():                # the answer stands whatever happens to the figures
        if args.json:
            print(json.dumps(result.to_dict(), indent=1, allow_nan=False))
        else:
            print(result.summary())
        sys.stdout.flush()
    status = 1 if result.frequency_hz is None else 0
    if args.plot:
        return _write_figures(result, crossings, files, args) or status
    return status


def _write_figures(result, crossings, files, args) -> int:
    """The identification's figures in ``--plot``; 0, or 2 after one line on stderr when they cannot be written."""
    from ishm.plotting import write_identification_figures

    log.info("writing figures to %s", args.plot)
    try:
        folder = make_output(args.plot, FOLDER, option="--plot")
        written = write_identification_figures(result, crossings, folder, files=files)
    except IshmError as exc:
        print(f"ishm: error: {exc} (the answer above stands)", file=sys.stderr)
        return 2
    except OSError as exc:
        where = exc.filename or args.plot
        print(f"ishm: error: cannot write figures to {args.plot}: {where}: {exc.strerror or exc} "
              "(the answer above stands)", file=sys.stderr)
        return 2
    log.info("wrote %d figure(s) to %s", len(written), folder)
    return 0


def _cmd_map(args) -> int:
    from ishm.maps import speed_frequency_map
    from ishm.plotting import plot_speed_frequency_map, save_figure

    out = Path(args.out)
    if out.suffix.lower() not in (".png", ".pdf", ".svg"):
        raise IshmError(f"--out {out} must end in .png, .pdf or .svg (the map data goes beside it as .npz)")
    check_output(out, FILE, option="--out")
    crossings, _ = _read_inputs(args)
    fmap = speed_frequency_map(crossings, args.channel_name, window=args.window, bogie=args.bogie,
                               fmax_hz=args.fmax, resolution_hz=args.resolution, normalisation=args.normalise)
    fig = plot_speed_frequency_map(fmap, fmax_hz=args.fmax, log=args.log)
    make_output(out, FILE, option="--out")
    log.info("writing %s and its data %s", out, out.with_suffix(".npz").name)
    save_figure(fig, out, dpi=130)
    fmap.to_npz(out.with_suffix(".npz"))
    print(f"wrote {out} and {out.with_suffix('.npz').name} ({len(fmap.speeds_kmh)} speeds, channel {args.channel_name})")
    return 0


def _cmd_coherence(args) -> int:
    from ishm.coherence import campaign_coherence
    from ishm.maps import metadata_bridge_frequency

    if (args.channel_b is None) == (not args.excitation):
        raise IshmError("give -b CHANNEL or --excitation (the axle load on the bridge's first mode), one of them")
    out = None if args.out is None else Path(args.out)
    if out is not None and out.suffix.lower() not in (".png", ".pdf", ".svg"):
        raise IshmError(f"--out {out} must end in .png, .pdf or .svg")
    if out is not None:
        check_output(out, FILE, option="--out")
    if args.frequency is not None and not (0 < args.frequency < float("inf")):
        raise IshmError(f"--frequency {args.frequency!r} must be a positive frequency in Hz")
    crossings, files = _read_inputs(args)
    result = campaign_coherence(crossings, args.channel_a, args.channel_b, excitation=args.excitation,
                                window=args.window, bogie=args.bogie, alpha=args.alpha,
                                files=[Path(f).name for f in files])
    n1, n1_from = args.frequency, "given (--frequency)"
    if n1 is None:
        n1, n1_from = metadata_bridge_frequency(crossings), "the crossings' metadata"
    at = None
    if n1 is not None:
        value = result.at(n1)
        at = {"frequency_hz": float(n1), "from": n1_from, "coherence": value,
              "significant": bool(value > result.significance)}
    with StatusLine.paused():                # the answer stands whatever happens to the figure
        _print_coherence(result, at, n1, n1_from, as_json=args.json)
        sys.stdout.flush()
    if out is None:
        return 0
    from ishm.plotting import plot_coherence, save_figure

    fig = plot_coherence(result, frequency_hz=n1, frequency_label=None if n1 is None else f"n1 {n1:.2f} Hz")
    try:
        save_figure(fig, make_output(out, FILE, option="--out"))
    except IshmError as exc:
        print(f"ishm: error: {exc} (the answer above stands)", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"ishm: error: cannot write {out}: {exc.strerror or exc} (the answer above stands)", file=sys.stderr)
        return 2
    if not args.json:
        print(f"wrote {out}")
    return 0


def _print_coherence(result, at, n1, n1_from, *, as_json: bool) -> None:
    """The coherence answer on stdout: one JSON object, or the summary lines."""
    if as_json:
        print(json.dumps({"format": "ishm-coherence", "version": 1, **result.to_dict(), "at_n1": at},
                         indent=1, allow_nan=False))
        return
    print(f"coherence of {result.channel_a} and {result.channel_b}, {result.window}"
          + ("" if result.bogie is None else f" (bogie b{result.bogie})")
          + f": {result.n_runs} runs, {result.n_segments} segments of {result.segment_s:.3g} s "
            f"(resolution {result.resolution_hz:.2g} Hz)")
    print(f"chance level ({100 * (1 - result.alpha):g} %): {result.significance:.3f}")
    if at is not None:
        print(f"at n1 = {n1:.3f} Hz ({n1_from}): {at['coherence']:.3f}, "
              + ("significant" if at["significant"] else "not significant"))
    for reason in result.skipped:
        print(f"left out: {reason}")


def _cmd_demo(args) -> int:
    from ishm.demo import run_demo

    check_output(args.out, FOLDER, option="--out")
    summary = run_demo(args.out, workers=args.workers, progress=_Progress("demo", not args.quiet))
    print(summary)
    return 0


# ----------------------------------------------------------------------- history
HISTORY_EXIT = """exit status:
  0    done (detect: no alert)
  1    detect: an alert was raised (printed with the bridge, the change's start, size and evidence)
  2    bad input or usage: one line on stderr, nothing stored or written"""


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
        return tuple(parse_utc(p, what="--reference") for p in parts)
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


def _cmd_history_add(args) -> int:
    from ishm.history import identify_campaigns, plan_campaigns
    from ishm.io import expand_inputs

    if not args.files and not args.identify:
        raise IshmError("give identification JSON files, or --identify FOLDER of crossings")
    records = _history_json_records(args)
    if args.identify:
        files = [str(p) for p in expand_inputs(args.identify)]
        jobs = plan_campaigns(files, bridge_id=args.bridge, window_h=args.window)
        records += identify_campaigns(jobs, workers=args.workers, scheduler=args.scheduler,
                                      progress=_Progress("identifying", not args.quiet))
    with _history_store(args, create=True) as store:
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
    from ishm.history import monitor_bridge, read_temperature_csv

    series = None if args.temperature is None else read_temperature_csv(args.temperature)
    with _history_store(args, create=False) as store:
        records = store.records()
        bridges = [args.bridge] if args.bridge else store.bridges()
    if args.bridge and args.bridge not in {r.bridge_id for r in records}:
        raise IshmError(f"--bridge {args.bridge!r} has no campaigns in the store (ishm history list shows them)")
    knee = "fit" if args.knee == "fit" else _float_option("--knee", args.knee, "°C or 'fit'")
    out = []
    for bridge in bridges:
        out.append(monitor_bridge(records, bridge, reference=args.reference, temperature=series, t0_c=args.t0,
                                  knee_c=knee, arl0=getattr(args, "arl0", 3652.5),
                                  shift_sigma=getattr(args, "shift", 1.0), side=getattr(args, "side", "down")))
    return records, series, out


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


def _add_history_parser(sub) -> None:
    """The ``ishm history`` subcommands: add, list, export, plot, compensate, detect."""
    h = sub.add_parser("history", help="a bridge's frequency history: store, compensate for temperature, detect change",
                       description="Store every identification (SQLite file by default, PostgreSQL by URL), list "
                                   "and export them, compensate for temperature and detect a change.",
                       epilog=HISTORY_EXIT, formatter_class=_HelpFormatter)
    hs = h.add_subparsers(dest="history_command", parser_class=_CommandParser, metavar="SUBCOMMAND")
    h.set_defaults(func=lambda args: h.error("a subcommand is required: add, list, export, plot, compensate, detect"))

    def common(p):
        p.add_argument("--db", default=None, metavar="PATH|URL",
                       help="the store: a SQLite file or postgresql://USER@HOST:PORT/DB (default ./ishm-history.sqlite)")

    a = hs.add_parser("add", help="store identifications (JSON files, or identify crossings)", epilog=HISTORY_EXIT,
                      formatter_class=_HelpFormatter)
    a.add_argument("files", nargs="*", metavar="JSON", help="an identification JSON (ishm identify --json)")
    a.add_argument("--identify", nargs="+", metavar="FOLDER", default=None,
                   help="crossing files or folders: grouped by bridge (metadata bridge_id) and campaign window "
                        "(metadata start_time, as ishm cut writes it), each campaign identified")
    a.add_argument("--bridge", default=None, help="bridge id of a JSON file, or of crossings that name none")
    a.add_argument("--start", default=None, help="a JSON file's first crossing, ISO 8601 UTC")
    a.add_argument("--end", default=None, help="its last crossing's end, ISO 8601 UTC (default: --start)")
    a.add_argument("--temperature-c", type=float, default=None, help="a JSON file's campaign temperature, °C")
    a.add_argument("--window", type=float, default=24.0, help="campaign window, hours (default 24)")
    a.add_argument("--workers", type=_workers, default=None, help="processes, >= 1 (default: all cores)")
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
        c = hs.add_parser(name, help=text, epilog=HISTORY_EXIT, formatter_class=_HelpFormatter)
        c.add_argument("--bridge", default=None, help="one bridge (default: every bridge in the store)")
        c.add_argument("--reference", type=_utc_pair, default=None, metavar="START,END",
                       help="reference period, ISO 8601 (default: each bridge's first 90 days)")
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


# ----------------------------------------------------------------------- parser
def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="ishm", description="Drive-by structural health monitoring of railway bridges.",
                epilog=EXIT_STATUSES, formatter_class=_HelpFormatter)
    p.add_argument("-v", "--verbose", action="store_true",
                   help="log each stage with its time on stderr (also after the command)")
    p.add_argument("--version", action="version", version=f"ishm {__version__}")
    sub = p.add_subparsers(dest="command", parser_class=_CommandParser, metavar="COMMAND")
    _add_simulate_parser(sub)
    _add_identify_parser(sub)
    _add_map_parser(sub)
    _add_coherence_parser(sub)
    _add_speeds_parser(sub)
    _add_demo_parser(sub)
    _add_cut_parser(sub)
    _add_simulate_journey_parser(sub)
    _add_history_parser(sub)
    return p


def _add_simulate_parser(sub) -> None:
    """The ``ishm simulate`` subcommand and its options."""
    s = sub.add_parser("simulate", help="simulate crossings over a sweep of speeds (one CSV per speed)",
                       description="Simulate a train crossing a bridge at each speed and write one crossing "
                                   "CSV per speed plus manifest.json.")
    s.add_argument("--speeds", required=True,
                   help="km/h: 135, a list 135,150,160, or a range START:STOP:STEP such as 60:420:1")
    _add_simulation_options(s)
    s.add_argument("--out", required=True, help="output folder (created, with its parents, if missing)")
    s.add_argument("--workers", type=_workers, default=None, help="processes, >= 1 (default: all cores)")
    s.add_argument("--scheduler", default=None, help="address of a Dask scheduler to run on (pip install 'ishm[dask]')")
    s.add_argument("--precision", type=int, default=10, help="significant digits in the CSV (default 10)")
    s.add_argument("--format", dest="file_format", choices=("csv", "npz"), default="csv",
                   help="csv (default) or npz: compact binary for big sweeps, read back by every ishm command")
    s.add_argument("-q", "--quiet", action="store_true", help="no estimate, progress bar or summary")
    s.add_argument("--yes", action="store_true",
                   help="run a sweep even if it is estimated at more than 20000 crossings, 5 GB or 2 hours")
    s.set_defaults(func=_cmd_simulate)


def _add_identify_parser(sub) -> None:
    """The ``ishm identify`` subcommand and its options."""
    from ishm.identification import DEFAULT_METHOD, METHODS

    s = sub.add_parser("identify", help="identify the bridge frequency from crossing files",
                       description="Identify the bridge's first bending frequency from the bogie channels of "
                                   "one or more crossings; prints a summary, or one JSON object with --json.",
                       epilog=EXIT_STATUSES, formatter_class=_HelpFormatter)
    _add_input_options(s)
    s.add_argument("--band", type=_float_pair, default=None,
                   help="search band, Hz, as LOW,HIGH (default: EN 1991-2 band for the span, widened x1.25)")
    s.add_argument("--method", default=DEFAULT_METHOD, choices=METHODS,
                   help=f"identification method (default {DEFAULT_METHOD})")
    s.add_argument("--max-uncertainty", type=float, default=0.025, metavar="FRACTION",
                   help="cross-run: refuse an estimate whose uncertainty exceeds this fraction of it "
                        "(default 0.025: the 2σ interval within ±5 %%); a refused estimate is still shown as "
                        "the candidate")
    s.add_argument("--unsprung-mass", type=float, default=None, metavar="KG",
                   help="unsprung mass per axle (a wheelset and what moves with it), kg; with --bridge-mass the "
                        "answer is the unloaded n1 with these masses (instead of the train model's)")
    s.add_argument("--train-model", default=None, metavar="PRESET|FILE|none",
                   help="instead of --unsprung-mass: the model of the train that made the crossings (a preset or "
                        "train TOML file; default: the train the crossings' metadata describe, as ishm simulate and "
                        "a column map's train or train_file give it; 'none': no model, no unloaded estimate "
                        "without --unsprung-mass); the unloaded estimate then carries the train's apparent mass through "
                        "its suspension (wheelsets, and the share of bogie frames and car bodies at the frequency); "
                        "without --bridge-mass the bridge is weighed from the level of its fitted response to the "
                        "train's weight (cross-run-model), to about 25 %% (1 sigma)")
    s.add_argument("--bridge-mass", type=float, default=None, metavar="KG_PER_M",
                   help="the bridge's mass per length, kg/m (with --unsprung-mass, or with the train's model, "
                        "the crossings' own or --train-model, instead of weighing the bridge)")
    s.add_argument("--mass-uncertainty", type=float, default=0.0, metavar="FRACTION",
                   help="with the masses: the relative uncertainty (1 sigma) of the train's mass against the "
                        "bridge's, e.g. 0.1 for a bridge mass known to 10 %%; it joins the unloaded estimate's "
                        "uncertainty (default 0: the masses taken as exact, and said so; a weighed bridge's own "
                        "uncertainty is always included, and this adds to it)")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.add_argument("--plot", metavar="DIR", default=None,
                   help="write figures to DIR (created, with its parents, if missing), after the answer is printed")
    s.add_argument("-q", "--quiet", action="store_true", help="no status line on a terminal")
    s.set_defaults(func=_cmd_identify, status_line="identify")


def _add_map_parser(sub) -> None:
    """The ``ishm map`` subcommand and its options."""
    s = sub.add_parser("map", help="speed-frequency map of one channel over many runs",
                       description="Spectra of one channel over many crossings stacked over speed, with "
                                   "excitation lines v·i/s, bridge/bogie/car-body frequencies and resonance "
                                   "and cancellation speeds; writes an image and its data (.npz).")
    _add_input_options(s)
    s.add_argument("--channel-name", "-c", required=True, help="channel to map, e.g. b2_front")
    s.add_argument("--window", default="on-bridge", choices=("on-bridge", "approach", "whole", "free-decay"),
                   help="part of each record (default: the channel's bogie on the bridge)")
    s.add_argument("--bogie", type=int, default=None, help="bogie whose window to use (default: the channel's)")
    s.add_argument("--fmax", type=float, default=None, help="highest frequency shown, Hz")
    s.add_argument("--resolution", type=float, default=0.05, help="frequency step after zero padding, Hz")
    s.add_argument("--normalise", default="per-speed", choices=("none", "global", "per-speed"),
                   help="colour scale normalisation (default per-speed)")
    s.add_argument("--log", action="store_true", help="logarithmic colour scale")
    s.add_argument("--out", required=True,
                   help="image file (.png, .pdf or .svg; its folder is created if missing)")
    s.set_defaults(func=_cmd_map)


def _add_coherence_parser(sub) -> None:
    """The ``ishm coherence`` subcommand and its options."""
    s = sub.add_parser("coherence", help="coherence of two channels, or of a channel and the axle load, across runs",
                       description="Magnitude-squared coherence of two channels, or of one channel and the axle "
                                   "load on the bridge's first mode (from the axle pattern, speed and entry time), "
                                   "averaged across the files, with its chance level; prints a summary or JSON and "
                                   "draws it with --out.")
    _add_input_options(s)
    s.add_argument("-a", dest="channel_a", required=True, metavar="CHANNEL", help="first channel, e.g. b3_front")
    s.add_argument("-b", dest="channel_b", default=None, metavar="CHANNEL", help="second channel, e.g. b3_rear")
    s.add_argument("--excitation", action="store_true",
                   help="instead of -b: the axle load on the bridge's first bending mode")
    s.add_argument("--window", default="on-bridge", choices=("on-bridge", "approach", "whole"),
                   help="part of each record (default: the channel's bogie on the bridge)")
    s.add_argument("--bogie", type=int, default=None, help="bogie whose windows to use (default: -a's)")
    s.add_argument("--frequency", type=float, default=None,
                   help="n1 to mark and report, Hz (default: the crossings' metadata, if they state it)")
    s.add_argument("--alpha", type=float, default=0.05, help="significance level of the chance level (default 0.05)")
    s.add_argument("--out", default=None, metavar="FIG", help="figure file (.png, .pdf or .svg)")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.set_defaults(func=_cmd_coherence)


def _add_speeds_parser(sub) -> None:
    """The ``ishm speeds`` subcommand and its options."""
    s = sub.add_parser("speeds", help="resonance and cancellation speeds",
                       description="Resonance speeds s·n1/i and cancellation speeds 2·L·n1/(2i+1) (i >= 1).")
    s.add_argument("--frequency", type=float, required=True, help="bridge frequency n1, Hz")
    s.add_argument("--span", type=float, required=True, help="span L, m")
    s.add_argument("--spacing", type=float, required=True, help="regular axle-group (car) spacing s, m")
    s.add_argument("--max-speed", type=float, default=420.0, help="highest speed listed, km/h (default 420)")
    s.add_argument("--runs", default=None, help="run speeds to assess, km/h, e.g. 135,150,160")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.set_defaults(func=_cmd_speeds)


def _add_demo_parser(sub) -> None:
    """The ``ishm demo`` subcommand and its options."""
    s = sub.add_parser("demo", help="simulate a small campaign on the reference bridge and analyse it",
                       description="Simulate 21 crossings of the 33.3 m reference bridge (track irregularity "
                                   "and sensor noise on), analyse them and write the figures.")
    s.add_argument("--out", default="ishm-demo",
                   help="output folder (default ./ishm-demo; created, with its parents, if missing)")
    s.add_argument("--workers", type=_workers, default=None, help="processes, >= 1 (default: all cores)")
    s.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=_cmd_demo)


# ----------------------------------------------------------------------- cut (journeys)
def _cut_sources(args):
    """(recording, fixes) of each RECORDING, read when the cut asks for it (one recording in memory at a time)."""
    from ishm.journey.formats import read_recording
    from ishm.journey.gps import fixes_from_recording, read_position_log

    logs = args.gps or []
    if logs and len(logs) != len(args.recordings):
        raise IshmError(f"--gps is given {len(logs)} time(s) for {len(args.recordings)} recording(s); give one GPS log "
                        "per recording, in the same order, or none (the recordings' own GPS channels)")
    for k, path in enumerate(args.recordings):
        recording = read_recording(path)
        if logs:
            fixes = read_position_log(logs[k], recording.start_time, sigma_m=args.gps_sigma)
        elif args.gps_sigma is not None:
            fixes = fixes_from_recording(recording, sigma_m=args.gps_sigma)
        else:
            fixes = None
        yield recording, fixes


def _cmd_cut(args) -> int:
    from ishm.journey.cut import CutOptions, cut_recordings, write_cut
    from ishm.journey.register import read_register

    check_output(args.out, FOLDER, option="--out")
    options = CutOptions(approach_m=args.approach, exit_m=args.exit, min_speed_kmh=args.min_speed,
                         max_speed_kmh=args.max_speed, max_gap_s=args.max_gap, antenna_offset_m=args.antenna_offset)
    register = read_register(args.register)
    train = None
    if args.train is not None:
        from ishm.trains import train_geometry

        train = train_geometry(args.train, direction=args.direction)
    channels = None if args.channels is None else [c.strip() for c in args.channels.split(",") if c.strip()]
    result = cut_recordings(_cut_sources(args), register, train=train, channels=channels, options=options)
    make_output(args.out, FOLDER, option="--out")
    listing = write_cut(result, args.out, file_format=args.file_format)
    for p in result.skipped:
        print(f"ishm: {p.bridge_id} passage {p.number} at {p.entry_time}: not cut: {p.reason}", file=sys.stderr)
    for p in result.passages:
        for note in p.notes:
            print(f"ishm: {p.bridge_id} passage {p.number}: {note}", file=sys.stderr)
    bridges = sorted({p.bridge_id for p in result.passages if p.crossing is not None})
    print(f"cut {len(result.crossings)} crossing(s) of {len(result.passages)} passage(s) from "
          f"{len(result.recordings)} recording(s) into {Path(args.out)} ({len(result.skipped)} not cut, listed in "
          f"{listing.name})")
    for b in bridges:
        speeds = sorted(p.speed_kmh for p in result.passages if p.bridge_id == b and p.crossing is not None)
        print(f"  {b}: {len(speeds)} crossing(s) at {', '.join(f'{v:.0f}' for v in speeds)} km/h")
    return 0


def _add_cut_parser(sub) -> None:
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
    s.add_argument("--gps-sigma", type=float, default=None, metavar="M",
                   help="1-sigma error of each fix, m (default: HDOP x 3 m where the log gives HDOP, else 5 m)")
    s.add_argument("--train", default=None, help="train preset or TOML file (default: the recording's own)")
    s.add_argument("--direction", choices=("forward", "reverse"), default="forward",
                   help="with --train: which end of the train leads")
    s.add_argument("--channels", default=None, help="comma-separated acceleration channels (default: all)")
    s.add_argument("--approach", type=float, default=120.0, help="track before the bridge, m (default 120)")
    s.add_argument("--exit", type=float, default=60.0, help="track after the last axle leaves, m (default 60)")
    s.add_argument("--min-speed", type=float, default=20.0, help="slowest passage cut, km/h (default 20)")
    s.add_argument("--max-speed", type=float, default=360.0, help="fastest passage cut, km/h (default 360)")
    s.add_argument("--max-gap", type=float, default=3.0, help="longest gap between fixes, s (default 3)")
    s.add_argument("--antenna-offset", type=float, default=0.0,
                   help="GPS antenna's distance behind the leading axle, m (default 0)")
    s.add_argument("--format", dest="file_format", choices=("npz", "csv"), default="npz",
                   help="crossing files: npz (default) or csv")
    s.add_argument("--out", required=True, metavar="FOLDER", help="output folder (created if missing)")
    s.set_defaults(func=_cmd_cut)


# ----------------------------------------------------------------------- simulate-journey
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


def _add_simulate_journey_parser(sub) -> None:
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
    s.add_argument("--fs", type=float, default=1000.0, help="accelerometer sampling rate, Hz (default 1000)")
    s.add_argument("--channels", default="bogies", help="channel names or groups as for ishm simulate (default bogies)")
    s.add_argument("--noise", type=float, default=0.0049, help="sensor noise, m/s² rms (default 0.0049)")
    s.add_argument("--irregularity", default="german-low", help="track PSD of the line, or none (default german-low)")
    s.add_argument("--gps-rate", type=float, default=2.0, help="GPS fixes per second, Hz (default 2)")
    s.add_argument("--gps-sigma", type=float, default=3.0, help="GPS error, 1 sigma in east and north, m (default 3)")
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


def main(argv=None) -> int:
    """Run the command line; returns the exit status (see ``EXIT_STATUSES``)."""
    started = time.time()
    parser = _parser()
    previous_sigterm = raise_on_sigterm()          # SIGTERM stops every command as Ctrl-C does
    try:
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:      # --help and --version: printed, and done
            return int(exc.code or 0)
        if args.command is None:
            parser.error(f"a command is required: {', '.join(COMMANDS)}")
        with command_logging(verbose=args.verbose, status=_status_line(args), start=started):
            return int(args.func(args) or 0)
    except _UsageError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    except IshmError as exc:
        print(f"ishm: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:            # the reader stopped (`ishm ... | head`): not an error of ours
        try:                           # and no second complaint when Python flushes stdout at exit
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return 0
    except OSError as exc:
        where = f" {exc.filename}" if getattr(exc, "filename", None) else ""
        print(f"ishm: error:{where} {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:           # SIGINT, or SIGTERM as ishm.interrupt.Interrupted
        print(f"ishm: {exc if isinstance(exc, Interrupted) else Interrupted()}", file=sys.stderr)
        return exit_status(exc)                # 130 for SIGINT, 143 for SIGTERM
    finally:
        restore_sigterm(previous_sigterm)


def _status_line(args):
    """The status line of a command that has one (``status_line``), unless --verbose or --quiet."""
    label = getattr(args, "status_line", None)
    if label is None or args.verbose or getattr(args, "quiet", False):
        return None
    return StatusLine(label, sys.stderr)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
