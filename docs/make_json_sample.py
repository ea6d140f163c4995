"""Regenerate the ``ishm identify --json`` sample in docs/json.md from a real run.

Simulates a small campaign (the reference bridge ``steel-33`` crossed by the
articulated train at six speeds, 100-200 km/h, 500 Hz, bogie channels, compact
format), identifies it with ``ishm identify --json`` and rewrites the part of
docs/json.md between the markers ``<!-- json-sample:begin -->`` and
``<!-- json-sample:end -->``: the output abridged to its first run and that
run's first bogie, numbers rounded to 4 significant digits.  The sample still
follows ``ishm/data/identification.schema.json`` (``tests/test_json_schema.py``
checks it).

Run it from a checkout, in about half a minute::

    python docs/make_json_sample.py
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "json.md"
BEGIN, END = "<!-- json-sample:begin -->", "<!-- json-sample:end -->"
SIMULATE = ["simulate", "--speeds", "100:200:20", "--fs", "500", "--channels", "bogies", "--format", "npz",
            "--out", "runs", "-q"]
IDENTIFY = ["identify", "runs/*.npz", "--json"]
SIGNIFICANT_DIGITS = 4
#: Lines of the sample's nested objects are joined while shorter than this (characters).
LINE_WIDTH = 110


def _ishm(args, cwd) -> str:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT)] + [p for p in [os.environ.get("PYTHONPATH")] if p]))
    proc = subprocess.run([sys.executable, "-m", "ishm.cli", *args], cwd=cwd, env=env, capture_output=True,
                          text=True)
    if proc.returncode not in (0, 1):                 # 1: refused, still a sample of the format
        raise SystemExit(f"ishm {' '.join(args)} failed ({proc.returncode}): {proc.stderr.strip()}")
    return proc.stdout


def _rounded(obj):
    if isinstance(obj, float):
        return float(f"{obj:.{SIGNIFICANT_DIGITS}g}")
    if isinstance(obj, dict):
        return {k: _rounded(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_rounded(v) for v in obj]
    return obj


def abridged(answer: dict) -> dict:
    """``answer`` with its first run only, that run with its first bogie only, numbers rounded."""
    out = dict(answer)
    out["runs"] = [dict(r, bogies=r["bogies"][:1]) for r in answer["runs"][:1]]
    return _rounded(out)


def compact(obj, indent: int = 0) -> str:
    """JSON with short values on one line and the items of longer ones packed into lines of
    :data:`LINE_WIDTH` characters."""
    flat = json.dumps(obj, ensure_ascii=False)
    if len(flat) + indent <= LINE_WIDTH or not isinstance(obj, (dict, list)) or not obj:
        return flat
    pad = " " * (indent + 1)
    if isinstance(obj, dict):
        items = [f"{json.dumps(k)}: {compact(v, indent + 1)}" for k, v in obj.items()]
        opening, closing = "{", "}"
    else:
        items = [compact(v, indent + 1) for v in obj]
        opening, closing = "[", "]"
    lines, line = [], ""
    for item in items:
        if line and "\n" not in item and "\n" not in line and len(pad + line + ", " + item) <= LINE_WIDTH:
            line += ", " + item
        else:
            if line:
                lines.append(line)
            line = item
    lines.append(line)
    return opening + "\n" + ",\n".join(pad + x for x in lines) + "\n" + " " * indent + closing


def sample_block() -> str:
    with tempfile.TemporaryDirectory() as folder:
        _ishm(SIMULATE, folder)
        files = sorted(p.relative_to(folder).as_posix() for p in Path(folder, "runs").glob("*.npz"))
        answer = json.loads(_ishm(IDENTIFY[:1] + files + IDENTIFY[2:], folder))
    n_runs, n_bogies = len(answer["runs"]), len(answer["runs"][0]["bogies"]) if answer["runs"] else 0
    return (f"`ishm {' '.join(SIMULATE[:-1])}` then `ishm {' '.join(IDENTIFY)}`, abridged to the first of its "
            f"{n_runs} runs and that run's first of {n_bogies} bogies, numbers rounded to {SIGNIFICANT_DIGITS} "
            "digits (`docs/make_json_sample.py` writes it):\n\n```json\n" + compact(abridged(answer)) + "\n```")


def main() -> int:
    text = PAGE.read_text(encoding="utf-8")
    if BEGIN not in text or END not in text:
        raise SystemExit(f"docs/json.md has no {BEGIN} ... {END} markers")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    PAGE.write_text(f"{head}{BEGIN}\n{sample_block()}\n{END}{tail}", encoding="utf-8")
    print("rewrote the JSON sample in docs/json.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
