"""``ishm coherence``: the coherence of two channels, or of a channel and the axle load; its parser and the run."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ishm.commands._inputs import add_input_options, read_inputs
from ishm.console import StatusLine
from ishm.errors import IshmError
from ishm.outputs import FILE, check_output, make_output

__all__ = ["add_parser"]


def add_parser(sub) -> None:
    """The ``ishm coherence`` subcommand and its options."""
    s = sub.add_parser("coherence", help="coherence of two channels, or of a channel and the axle load, across runs",
                       description="Magnitude-squared coherence of two channels, or of one channel and the axle "
                                   "load on the bridge's first mode (from the axle pattern, speed and entry time), "
                                   "averaged across the files, with its chance level; prints a summary or JSON and "
                                   "draws it with --out.")
    add_input_options(s)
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
    crossings, files = read_inputs(args)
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

