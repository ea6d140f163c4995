"""``ishm identify``: the bridge frequency from crossing files; its parser, the run and its figures."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ishm.commands._common import EXIT_STATUSES, float_pair, HelpFormatter, log
from ishm.commands._inputs import add_input_options, read_inputs
from ishm.console import StatusLine
from ishm.errors import IshmError
from ishm.outputs import FOLDER, check_output, make_output

__all__ = ["add_parser"]


def add_parser(sub) -> None:
    """The ``ishm identify`` subcommand and its options."""
    from ishm.methods import DEFAULT_METHOD, METHODS

    s = sub.add_parser("identify", help="identify the bridge frequency from crossing files",
                       description="Identify the bridge's first bending frequency from the bogie channels of "
                                   "one or more crossings; prints a summary, or one JSON object with --json.",
                       epilog=EXIT_STATUSES, formatter_class=HelpFormatter)
    add_input_options(s)
    s.add_argument("--band", type=float_pair, default=None,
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
    crossings, files = read_inputs(args)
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

