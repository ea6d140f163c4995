"""``ishm map``: the speed-frequency map of one channel over many runs; its parser and the run."""

from __future__ import annotations

from pathlib import Path

from ishm.commands._common import log
from ishm.commands._inputs import add_input_options, read_inputs
from ishm.errors import IshmError
from ishm.outputs import FILE, check_output, make_output

__all__ = ["add_parser"]


def add_parser(sub) -> None:
    """The ``ishm map`` subcommand and its options."""
    s = sub.add_parser("map", help="speed-frequency map of one channel over many runs",
                       description="Spectra of one channel over many crossings stacked over speed, with "
                                   "excitation lines v·i/s, bridge/bogie/car-body frequencies and resonance "
                                   "and cancellation speeds; writes an image and its data (.npz).")
    add_input_options(s)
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


def _cmd_map(args) -> int:
    from ishm.maps import speed_frequency_map
    from ishm.plotting import plot_speed_frequency_map, save_figure

    out = Path(args.out)
    if out.suffix.lower() not in (".png", ".pdf", ".svg"):
        raise IshmError(f"--out {out} must end in .png, .pdf or .svg (the map data goes beside it as .npz)")
    check_output(out, FILE, option="--out")
    crossings, _ = read_inputs(args)
    fmap = speed_frequency_map(crossings, args.channel_name, window=args.window, bogie=args.bogie,
                               fmax_hz=args.fmax, resolution_hz=args.resolution, normalisation=args.normalise)
    fig = plot_speed_frequency_map(fmap, fmax_hz=args.fmax, log=args.log)
    make_output(out, FILE, option="--out")
    log.info("writing %s and its data %s", out, out.with_suffix(".npz").name)
    save_figure(fig, out, dpi=130)
    fmap.to_npz(out.with_suffix(".npz"))
    print(f"wrote {out} and {out.with_suffix('.npz').name} ({len(fmap.speeds_kmh)} speeds, channel {args.channel_name})")
    return 0

