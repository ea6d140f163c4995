"""``ishm simulate``: crossings over a sweep of speeds; its parser, the simulation options and the run."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ishm.commands._common import float_pair, Progress, workers_option
from ishm.errors import IshmError
from ishm.outputs import FOLDER, check_output

__all__ = ["add_parser"]


def add_parser(sub) -> None:
    """The ``ishm simulate`` subcommand and its options."""
    s = sub.add_parser("simulate", help="simulate crossings over a sweep of speeds (one CSV per speed)",
                       description="Simulate a train crossing a bridge at each speed and write one crossing "
                                   "CSV per speed plus manifest.json.")
    s.add_argument("--speeds", required=True,
                   help="km/h: 135, a list 135,150,160, or a range START:STOP:STEP such as 60:420:1")
    _add_simulation_options(s)
    s.add_argument("--out", required=True, help="output folder (created, with its parents, if missing)")
    s.add_argument("--workers", type=workers_option, default=None, help="processes, >= 1 (default: all cores)")
    s.add_argument("--scheduler", default=None, help="address of a Dask scheduler to run on (pip install 'ishm[dask]')")
    s.add_argument("--precision", type=int, default=10, help="significant digits in the CSV (default 10)")
    s.add_argument("--format", dest="file_format", choices=("csv", "npz"), default="csv",
                   help="csv (default) or npz: compact binary for big sweeps, read back by every ishm command")
    s.add_argument("-q", "--quiet", action="store_true", help="no estimate, progress bar or summary")
    s.add_argument("--yes", action="store_true",
                   help="run a sweep even if it is estimated at more than 20000 crossings, 5 GB or 2 hours")
    s.set_defaults(func=_cmd_simulate)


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
    g.add_argument("--acceleration", default=None, metavar="M_S2",
                   help="constant acceleration along the track, m/s² (negative: braking), for every run or one "
                        "per speed as A1,A2,... (a list that starts with a minus as --acceleration=-1,-0.5); each "
                        "speed is then the speed at the bridge's first support and the crossing carries a speed "
                        "profile (default 0: constant speed)")
    g = p.add_argument_group("track and sensors")
    g.add_argument("--irregularity", default="german-low",
                   help="track PSD: german-low (default), german-high, fra-1..fra-6, or none")
    g.add_argument("--band", type=float_pair, default=(1.0, 80.0),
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
    g.add_argument("--payload", type=float_pair, default=None, metavar="MIN,MAX",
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


def _acceleration(text: str | None, n_speeds: int):
    """The --acceleration values, m/s²: 0.0, one float, or a tuple with one per speed."""
    if text is None:
        return 0.0
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        values = []
    if not values or not all(math.isfinite(a) for a in values):
        raise IshmError(f"--acceleration {text!r} must be one finite acceleration in m/s² (negative when braking) "
                        "or one per speed as A1,A2,...")
    if len(values) == 1:
        return values[0]
    if len(values) != n_speeds:
        raise IshmError(f"--acceleration has {len(values)} values but --speeds gives {n_speeds} speed(s); give one "
                        "acceleration for every run or one per speed, in the order of --speeds")
    return tuple(values)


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


def _build(args, n_speeds: int = 1):
    """Bridge, train and settings from parsed simulation options (``n_speeds``: how many speeds --speeds gives)."""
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
        acceleration_m_s2=_acceleration(args.acceleration, n_speeds),
    )
    return bridge, train, settings


def _cmd_simulate(args) -> int:
    from sim.simulate import parse_speeds, simulate_to_folder

    check_output(args.out, FOLDER, option="--out")
    speeds = parse_speeds(args.speeds)
    bridge, train, settings = _build(args, len(speeds))

    def announce(estimate):
        if not args.yes:
            estimate.check_limits()                   # a sweep over the limits needs --yes
        if not args.quiet:
            print(f"ishm: simulating {estimate.describe()}", file=sys.stderr, flush=True)

    bar = Progress("simulating", not args.quiet)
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

