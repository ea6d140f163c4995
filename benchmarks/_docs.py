"""Benchmark results into ``docs/benchmarks.md``, written by the benchmarks themselves.

Every benchmark runs its ``main`` inside :func:`documented`: what it prints to stdout is shown as
usual and, when the run completes, becomes the benchmark's section of ``docs/benchmarks.md``
(between ``<!-- begin KEY -->`` and ``<!-- end KEY -->``, KEY the script and its arguments), with
the command, the date, the machine and the code it ran. A run that fails or is interrupted
leaves the page as it was. Figures in the docs are never typed by hand.
"""

from __future__ import annotations

import contextlib
import datetime
import io
import os
import platform
import re
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: The page's place in the repository, which the benchmarks themselves write.
PAGE_IN_REPOSITORY = "docs/benchmarks.md"
DOCS_PAGE = Path(__file__).resolve().parents[1] / PAGE_IN_REPOSITORY
PAGE_HEAD = ("# Benchmarks\n\n"
             "Each section below is written by the benchmark script it names, at the end of a complete run\n"
             "(`benchmarks/_docs.py`); rerun the command to refresh it. Nothing here is typed by hand.\n")


class _Tee(io.TextIOBase):
    """A text stream that writes to ``stream`` and keeps a copy."""

    def __init__(self, stream):
        self.stream = stream
        self.copy = io.StringIO()

    def write(self, text):
        self.copy.write(text)
        return self.stream.write(text)

    def flush(self):
        self.stream.flush()


def machine_line() -> str:
    """The machine a benchmark ran on: processor, cores, load at the start, Python and numpy."""
    import numpy

    cpu = platform.processor() or platform.machine()
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "unknown"
    return (f"{cpu}, {os.cpu_count()} cores, load average at the start {load}; "
            f"Python {platform.python_version()}, numpy {numpy.__version__}")


def code_version() -> str:
    """The commit the benchmark ran (with ``+changes`` when the work tree differs from it outside the
    benchmarks' own page, which an earlier benchmark of the same session may have written)."""
    top = Path(__file__).resolve().parents[1]
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=top, capture_output=True,
                              text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", ".",
                                f":(exclude){PAGE_IN_REPOSITORY}"], cwd=top,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"
    return head + ("+changes" if dirty else "")


def section_key(script: str, argv: list) -> str:
    """The key of a benchmark's section: its script name and its arguments (without --out PATH)."""
    kept, skip = [], False
    for arg in argv:
        if skip:
            skip = False
            continue
        if arg in ("--out", "--no-docs"):
            skip = arg == "--out"
            continue
        if arg.startswith("--out="):
            continue
        # a database URL names this machine's server (host, port, user): the section keeps its scheme only
        kept.append(re.sub(r"^(postgres(?:ql)?://).*$", r"\1URL", arg))
    return " ".join([script, *kept])


def replace_section(page: str, key: str, body: str) -> str:
    """``page`` with the section of ``key`` replaced by ``body`` (appended when new)."""
    begin, end = f"<!-- begin {key} -->", f"<!-- end {key} -->"
    block = f"{begin}\n{body.rstrip()}\n{end}"
    pattern = re.compile(re.escape(begin) + r".*?" + re.escape(end), re.S)
    if pattern.search(page):
        return pattern.sub(lambda _: block, page, count=1)
    return page.rstrip() + "\n\n" + block + "\n"


def write_section(key: str, command: str, started: datetime.datetime, wall_s: float, output: str,
                  page_path: Path = DOCS_PAGE) -> None:
    """Write one benchmark's section into ``page_path`` atomically (a temporary file renamed)."""
    body = (f"## `{command}`\n\n"
            f"Run {started:%Y-%m-%d %H:%M} UTC on {machine_line()}; code {code_version()}; "
            f"{wall_s:.0f} s wall time.\n\n```text\n{output.rstrip()}\n```")
    page = page_path.read_text(encoding="utf-8") if page_path.exists() else PAGE_HEAD
    text = replace_section(page, key, body)
    page_path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=page_path.parent, prefix=".benchmarks-", suffix=".md")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, page_path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def documented(script_path: str, argv: list | None = None):
    """Run the body with stdout copied; on success write it as the script's section of the docs.

    ``--no-docs`` among the arguments leaves the docs alone (for trial runs).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    script = f"benchmarks/{Path(script_path).name}"
    started = datetime.datetime.now(datetime.timezone.utc)
    t0 = time.perf_counter()
    tee = _Tee(sys.stdout)
    with contextlib.redirect_stdout(tee):
        yield
    if "--no-docs" in argv:
        return
    key = section_key(script, argv)
    command = " ".join(["python", *(shlex.quote(a) for a in key.split(" "))])
    write_section(key, command, started, time.perf_counter() - t0, tee.copy.getvalue(), page_path=DOCS_PAGE)
    print(f"wrote its section of {DOCS_PAGE}", file=sys.stderr)
