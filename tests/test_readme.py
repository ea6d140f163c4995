"""The README's commands do what the README says they do.

The convention (the README's *The examples are tested* states it for contributors):

- Every ```console block is part of one session.  Its lines that start with ``$ `` are
  commands, run in README order in one temporary folder that starts with a copy of the
  checkout's ``examples/``.
- A command may chain parts with `` && ``.  ``pip install ...`` and ``python -m pytest ...``
  parts are not run (this test runs inside the installed, tested environment); every other part
  must start with ``ishm `` and runs as ``sys.executable -m ishm.cli ...``.  Words are split as
  a POSIX shell splits them, glob patterns expand (sorted) in the folder, and a final
  ``> FILE`` writes the command's standard output to FILE.
- A trailing ``# ...`` comment states what the command does, in words this test checks:
  ``exit N`` (the exit status; 0 when not stated) and ``writes A, B`` (files that exist and
  are not empty afterwards), separated by ``;``.  Other words in the comment are for the
  reader.
- The lines after a command, up to the next ``$`` line or the block's end, are its output as
  the README shows it.  Each must match a line the command printed (standard output or error):
  ``...`` matches any text, runs of spaces match any spaces, a decimal number matches within
  3 % or one unit of its last digit, an integer exactly.
- Every ``--json`` output is validated against the schema of its command
  (``ishm/data/<name>.schema.json``).
- A code block right after ``<!-- readme-test: file NAME -->`` is written to NAME in the
  folder when the session reaches it (a file the README asks the reader to create).
- A ```console block right after ``<!-- readme-test: skip REASON -->`` is not run; only
  commands that need a cluster may be skipped, and REASON says so.
- Every ```python block runs, in README order within the same session, as a script in the
  folder (``sys.executable -c``); it must exit 0, and its ``# writes A, B`` comments are checked
  as a command's are.
"""

from __future__ import annotations

import dataclasses
import glob
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from importlib import resources
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
MAX_README_LINES = 500
#: Schemas of the commands whose ``--json`` output has one.
SCHEMAS = {"identify": "identification.schema.json", "speeds": "speeds.schema.json"}
NUMBER = r"[-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?"
#: A number on its own (not part of a word such as crossing_0135p00kmh).
_NUMBER_TOKEN = re.compile(rf"(?<![\w.]){NUMBER}(?![\w])")
REL_TOLERANCE = 0.03


@dataclasses.dataclass
class Command:
    line: int                 # 1-based line in README.md
    text: str                 # the command as written, without its comment
    parts: list               # argument lists of the ishm parts (after "ishm")
    exit_status: int
    writes: list
    output: list              # the output lines the README shows
    skip: str | None

    @property
    def id(self) -> str:
        return f"L{self.line}: {self.text[:70]}"


@dataclasses.dataclass
class File:
    line: int
    name: str
    text: str


@dataclasses.dataclass
class Script:
    line: int                 # 1-based line in README.md of its first line
    code: str

    @property
    def writes(self) -> list:
        return [w for row in self.code.splitlines() for w in _claims(_split_comment(row)[1])[1]]


def _claims(comment: str) -> tuple:
    exit_status, writes = 0, []
    for clause in (c.strip() for c in comment.split(";")):
        m = re.match(r"exits?\s+(\d+)\b", clause)
        if m:
            exit_status = int(m.group(1))
        m = re.match(r"writes\s+(.+)", clause)
        if m:
            writes += [item.split()[0] for item in m.group(1).split(",") if item.strip()]
    return exit_status, writes


def _split_comment(text: str) -> tuple:
    """A command line without its trailing comment (a ``#`` that starts a word outside quotes), and the comment."""
    for m in re.finditer(r"(?:^|\s)#\s?(.*)$", text):
        head = text[:m.start()]
        if head.count('"') % 2 == 0 and head.count("'") % 2 == 0:
            return head.rstrip(), m.group(1).strip()
    return text.rstrip(), ""


def _parts(command: str, line: int) -> list:
    parts = []
    for part in command.split(" && "):
        words = shlex.split(part)
        if words[:2] == ["pip", "install"] or words[:3] == ["python", "-m", "pytest"]:
            continue
        if not words or words[0] != "ishm":
            raise AssertionError(f"README line {line}: {part!r} is neither an ishm command nor pip/pytest; "
                                 "the README test cannot run it")
        parts.append(words[1:])
    return parts


def parse_readme(text: str) -> list:
    """The session's steps in README order: :class:`Command` and :class:`File`."""
    lines = text.splitlines()
    steps, marker, i = [], None, 0
    while i < len(lines):
        raw = lines[i]
        m = re.fullmatch(r"\s*<!--\s*readme-test:\s*(file|skip)\s+(.*?)\s*-->\s*", raw)
        if m:
            marker = (m.group(1), m.group(2))
            i += 1
            continue
        fence = re.fullmatch(r"```(\w*).*", raw)
        if not fence:
            if raw.strip():
                marker = None
            i += 1
            continue
        lang, start = fence.group(1), i + 1
        end = start
        while end < len(lines) and not lines[end].startswith("```"):
            end += 1
        body = lines[start:end]
        if marker and marker[0] == "file":
            steps.append(File(start, marker[1], "\n".join(body) + "\n"))
        elif lang == "python":
            steps.append(Script(start + 1, "\n".join(body) + "\n"))
        elif lang == "console":
            skip = marker[1] if marker and marker[0] == "skip" else None
            current = None
            for k, row in enumerate(body):
                if row.startswith("$ "):
                    command, comment = _split_comment(row[2:])
                    exit_status, writes = _claims(comment)
                    current = Command(start + k + 1, command, _parts(command, start + k + 1), exit_status,
                                      writes, [], skip)
                    steps.append(current)
                elif current is not None and row.strip():
                    current.output.append(row)
        marker = None
        i = end + 1
    return steps


STEPS = parse_readme(README.read_text(encoding="utf-8"))
COMMANDS = [s for s in STEPS if isinstance(s, Command)]
SCRIPTS = [s for s in STEPS if isinstance(s, Script)]


def _line_pattern(shown: str):
    """A regex for one shown output line and the numbers it shows (as text)."""
    pieces, numbers = [], []
    for j, chunk in enumerate(shown.strip().split("...")):
        if j:
            pieces.append(".*?")
        pos = 0
        for m in _NUMBER_TOKEN.finditer(chunk):
            pieces.append(_text_pattern(chunk[pos:m.start()]))
            pieces.append(f"({NUMBER})")
            numbers.append(m.group(0))
            pos = m.end()
        pieces.append(_text_pattern(chunk[pos:]))
    return re.compile("".join(pieces)), numbers


def _text_pattern(text: str) -> str:
    return r"\s+".join(re.escape(w) for w in re.split(r"\s+", text)) if text.strip() else (
        r"\s*" if text else "")


def _number_matches(shown: str, printed: str) -> bool:
    a, b = float(shown), float(printed)
    if re.fullmatch(r"[-+]?\d+", shown):
        return a == b
    decimals = len(shown.split(".")[1].split("e")[0].split("E")[0]) if "." in shown else 0
    return abs(a - b) <= max(REL_TOLERANCE * abs(a), 10.0 ** -decimals) * (1 + 1e-9)


def line_shown(shown: str, printed_lines) -> bool:
    """Whether a README output line matches one of the printed lines (module docstring)."""
    pattern, numbers = _line_pattern(shown)
    for printed in printed_lines:
        m = pattern.fullmatch(printed.strip())
        if m and all(_number_matches(s, p) for s, p in zip(numbers, m.groups())):
            return True
    return False


# ----------------------------------------------------------------------- the session
class Session:
    def __init__(self, folder: Path):
        self.folder = folder
        self.done = 0
        self.results = {}
        shutil.copytree(ROOT / "examples", folder / "examples")
        self.env = dict(os.environ, MPLBACKEND="Agg",
                        PYTHONPATH=os.pathsep.join([str(ROOT)] + [p for p in [os.environ.get("PYTHONPATH")] if p]))

    def result(self, command: Command):
        while command.line not in self.results:
            step = STEPS[self.done]
            self.done += 1
            if isinstance(step, File):
                (self.folder / step.name).write_text(step.text, encoding="utf-8")
            elif isinstance(step, Script):
                self.results[step.line] = subprocess.run([sys.executable, "-c", step.code], cwd=self.folder,
                                                         env=self.env, capture_output=True, text=True, timeout=900)
            else:
                self.results[step.line] = self._run(step)
        return self.results[command.line]

    def _run(self, command: Command):
        if command.skip is not None:
            return None
        outputs = []
        for words in command.parts:
            target = None
            if len(words) >= 2 and words[-2] == ">":
                words, target = words[:-2], words[-1]
            argv = []
            for w in words:
                hits = sorted(glob.glob(w, root_dir=self.folder)) if any(ch in w for ch in "*?[") else []
                argv += hits or [w]
            proc = subprocess.run([sys.executable, "-m", "ishm.cli", *argv], cwd=self.folder, env=self.env,
                                  capture_output=True, text=True, timeout=900)
            if target is not None:
                (self.folder / target).write_text(proc.stdout, encoding="utf-8")
            outputs.append((argv, proc, target))
            if proc.returncode != 0:
                break
        return outputs


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    return Session(tmp_path_factory.mktemp("readme"))


def _schema(name: str):
    jsonschema = pytest.importorskip("jsonschema")
    text = resources.files("ishm").joinpath("data", name).read_text(encoding="utf-8")
    return jsonschema.Draft202012Validator(json.loads(text))


@pytest.mark.slow
@pytest.mark.parametrize("command", COMMANDS, ids=[c.id for c in COMMANDS])
def test_readme_command(session, command):
    if command.skip is not None:
        assert "cluster" in command.skip, f"README line {command.line}: only cluster commands may be skipped"
        pytest.skip(command.skip)
    outputs = session.result(command)
    if not outputs:
        return                                           # pip/pytest only: nothing of ours to run
    argv, proc, _ = outputs[-1]
    said = f"README line {command.line}: `ishm {' '.join(argv)}`"
    assert proc.returncode == command.exit_status, (
        f"{said} exited {proc.returncode}, the README says {command.exit_status}; stderr: {proc.stderr[-2000:]}")
    for path in command.writes:
        f = session.folder / path
        assert f.exists() and f.stat().st_size > 0, f"{said} should write {path}"
    printed = (proc.stdout + "\n" + proc.stderr).splitlines()
    for shown in command.output:
        assert line_shown(shown, printed), f"{said} should print a line like\n  {shown}\nbut printed:\n" + \
            "\n".join(printed[:40])
    for argv, proc, _ in outputs:
        if "--json" in argv:
            name = SCHEMAS.get(argv[0])
            assert name, f"{said}: no schema for `ishm {argv[0]} --json`"
            errors = [e.message for e in _schema(name).iter_errors(json.loads(proc.stdout))]
            assert not errors, f"{said}: its JSON does not follow {name}: {errors[:3]}"


@pytest.mark.slow
@pytest.mark.parametrize("script", SCRIPTS, ids=[f"L{s.line}: python" for s in SCRIPTS])
def test_readme_python(session, script):
    proc = session.result(script)
    assert proc.returncode == 0, f"README line {script.line}: the Python example failed:\n{proc.stderr[-2000:]}"
    for path in script.writes:
        f = session.folder / path
        assert f.exists() and f.stat().st_size > 0, f"README line {script.line}: the example should write {path}"


# ----------------------------------------------------------------------- fast checks of the README itself
def test_readme_is_short_and_links_the_docs():
    text = README.read_text(encoding="utf-8")
    assert len(text.splitlines()) <= MAX_README_LINES
    for doc in ("docs/method.md", "docs/history.md", "docs/benchmarks.md"):
        assert f"]({doc})" in text, f"the README should link {doc}"
    for doc in ("docs/method.md", "docs/history.md"):
        assert (ROOT / doc).is_file()


def test_readme_links_resolve():
    text = README.read_text(encoding="utf-8")
    for target in re.findall(r"\]\(([^)#\s]+)\)", text):
        if "://" in target or target == "docs/benchmarks.md":      # written by the benchmark scripts
            continue
        assert (ROOT / target).exists(), f"the README links {target}, which does not exist"


def test_readme_has_commands_of_every_kind():
    ran = {parts[0] for c in COMMANDS for parts in c.parts if parts}
    assert {"simulate", "identify", "map", "speeds", "coherence", "demo"} <= ran
    assert any(c.exit_status == 1 for c in COMMANDS), "the README should show a refusal"
    assert any(c.exit_status == 2 for c in COMMANDS), "the README should show a bad input"
    assert any("ishm.read(" in s.code and "ishm.identify(" in s.code and ".savefig(" in s.code for s in SCRIPTS), \
        "the README's Python section should run a read -> identify -> plot flow"


def test_output_lines_match_as_documented():
    printed = ["bridge frequency: 4.516 ± 0.023 Hz (unloaded first bending frequency n1: the train's added mass)",
               "wrote 6 crossing(s) and manifest.json to runs"]
    assert line_shown("bridge frequency: 4.52 ± 0.023 Hz (unloaded ...", printed)
    assert line_shown("bridge frequency: 4.6 ± 0.02 Hz ...", printed)            # 3 % of 4.6, one unit of 0.02
    assert not line_shown("bridge frequency: 4.70 ± 0.023 Hz ...", printed)      # 4 % off
    assert not line_shown("wrote 7 crossing(s) and manifest.json to runs", printed)
    assert line_shown("wrote 6   crossing(s) and manifest.json to runs", printed)
    assert not line_shown("bridge frequency: not identified ...", printed)


def test_claims_are_parsed():
    steps = parse_readme("<!-- readme-test: file t.toml -->\n```toml\na = 1\n```\n\n```console\n"
                         "$ ishm identify runs/*.npz --json > a.json   # exit 1 (refused); writes a.json, b.png too\n"
                         "bridge frequency: not identified ...\n$ pip install . && ishm demo\n```\n")
    f, c1, c2 = steps
    assert (f.name, f.text) == ("t.toml", "a = 1\n")
    assert (c1.exit_status, c1.writes, c1.parts) == (1, ["a.json", "b.png"], [["identify", "runs/*.npz", "--json",
                                                                               ">", "a.json"]])
    assert c1.output == ["bridge frequency: not identified ..."]
    assert (c2.exit_status, c2.parts) == (0, [["demo"]])
