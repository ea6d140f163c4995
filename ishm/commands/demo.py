"""``ishm demo``: a small campaign on the reference bridge, simulated and analysed; its parser and the run."""

from __future__ import annotations

from ishm.commands._common import Progress, workers_option
from ishm.outputs import FOLDER, check_output

__all__ = ["add_parser"]


def add_parser(sub) -> None:
    """The ``ishm demo`` subcommand and its options."""
    s = sub.add_parser("demo", help="simulate a small campaign on the reference bridge and analyse it",
                       description="Simulate 21 crossings of the 33.3 m reference bridge (track irregularity "
                                   "and sensor noise on), analyse them and write the figures.")
    s.add_argument("--out", default="ishm-demo",
                   help="output folder (default ./ishm-demo; created, with its parents, if missing)")
    s.add_argument("--workers", type=workers_option, default=None, help="processes, >= 1 (default: all cores)")
    s.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=_cmd_demo)


def _cmd_demo(args) -> int:
    from ishm.demo import run_demo

    check_output(args.out, FOLDER, option="--out")
    summary = run_demo(args.out, workers=args.workers, progress=Progress("demo", not args.quiet))
    print(summary)
    return 0

