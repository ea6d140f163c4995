"""What the subcommands share: the parsers (one-line errors, exit 2), exit statuses, option types, progress bar."""

from __future__ import annotations

import argparse
import logging
import sys

#: The commands log as ``ishm.cli`` (``-v`` shows "cli:").
log = logging.getLogger("ishm.cli")


#: The exit statuses, shown by ``ishm --help`` and ``ishm identify --help``.
EXIT_STATUSES = """exit status:
  0    done (identify: the bridge frequency was identified)
  1    identify refused: the evidence is insufficient; the summary (or JSON) is printed,
       its frequency null, with the reason (and the refused candidate, if there is one)
  2    bad input or usage: one line on stderr, nothing written; also a figure that could
       not be written after the answer was printed
  130  interrupted (Ctrl-C, SIGINT)
  143  terminated (SIGTERM)"""


class UsageError(Exception):
    pass


class Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line (no usage block) and exit 2."""

    def error(self, message):
        raise UsageError(f"{self.prog}: {message} (see '{self.prog} --help')")


class CommandParser(Parser):
    """A subcommand's parser: also takes ``-v/--verbose`` after the command (``ishm identify -v ...``)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                          help="log each stage with its time on stderr (also before the command)")


class HelpFormatter(argparse.HelpFormatter):
    """Wraps paragraphs as argparse does, but keeps a text with line breaks (a table) as written."""

    def _fill_text(self, text, width, indent):
        if "\n" in text:
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)


def workers_option(text: str) -> int:
    """``--workers``: a whole number of processes >= 1."""
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of processes >= 1 (leave it out for all cores)")
    return n


def float_pair(text: str) -> tuple:
    try:
        a, b = (float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not two numbers like 1,80") from None
    return a, b


class Progress:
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

