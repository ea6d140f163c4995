"""The ``ishm`` command line.

Thin by design: every subcommand parses its arguments and calls library
functions.  A bad argument or file prints one line on stderr and exits with
status 2 (the other statuses: :data:`EXIT_STATUSES`).  Every output path goes
through :mod:`ishm.outputs` before any work.  Tests call :func:`main` with an
argument list.  Each subcommand's parser and run function live in a module of
:mod:`ishm.commands`; this module builds the top-level parser and dispatches.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from ishm import __version__
from ishm.commands import coherence, cut, demo, history, identify, simulate, simulate_journey, speeds
from ishm.commands import map as map_command
from ishm.commands._common import EXIT_STATUSES, CommandParser, HelpFormatter, Parser, UsageError
from ishm.console import StatusLine, command_logging
from ishm.errors import IshmError
from ishm.interrupt import Interrupted, exit_status, raise_on_sigterm, restore_sigterm

__all__ = ["main", "run"]


#: The subcommands, as a bare ``ishm`` lists them.
COMMANDS = ("simulate", "identify", "map", "speeds", "coherence", "demo", "simulate-journey", "cut", "history")


def _parser() -> argparse.ArgumentParser:
    p = Parser(prog="ishm", description="Drive-by structural health monitoring of railway bridges.",
                epilog=EXIT_STATUSES, formatter_class=HelpFormatter)
    p.add_argument("-v", "--verbose", action="store_true",
                   help="log each stage with its time on stderr (also after the command)")
    p.add_argument("--version", action="version", version=f"ishm {__version__}")
    sub = p.add_subparsers(dest="command", parser_class=CommandParser, metavar="COMMAND")
    simulate.add_parser(sub)
    identify.add_parser(sub)
    map_command.add_parser(sub)
    coherence.add_parser(sub)
    speeds.add_parser(sub)
    demo.add_parser(sub)
    cut.add_parser(sub)
    simulate_journey.add_parser(sub)
    history.add_parser(sub)
    return p


def run() -> int:
    """The ``ishm`` program: :func:`main` on the process's arguments, the C allocator first set to
    keep the memory of freed arrays (:func:`ishm._allocator.keep_freed_arrays`; a library call
    leaves the process's allocator as it is)."""
    from ishm._allocator import keep_freed_arrays

    keep_freed_arrays()
    return main()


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
    except UsageError as exc:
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
    sys.exit(run())
