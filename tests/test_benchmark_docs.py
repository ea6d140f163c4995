"""The benchmarks write their own section of docs/benchmarks.md (benchmarks/_docs.py)."""

import sys
from datetime import datetime, timezone
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

from _docs import documented, replace_section, section_key, write_section  # noqa: E402


def test_section_key_drops_the_output_path_and_no_docs():
    key = section_key("benchmarks/x.py", ["--seed", "2", "--out", "r.json", "--no-docs"])
    assert key == "benchmarks/x.py --seed 2"
    assert section_key("benchmarks/x.py", ["--out=r.json", "--quick"]) == "benchmarks/x.py --quick"


def test_replace_section_replaces_only_its_own_block_and_appends_new_ones():
    page = "# B\n\n<!-- begin a -->\nold a\n<!-- end a -->\n\n<!-- begin b -->\nold b\n<!-- end b -->\n"
    page = replace_section(page, "a", "new a")
    assert "new a" in page and "old a" not in page and "old b" in page
    page = replace_section(page, "c", "c's figures")
    assert page.index("old b") < page.index("c's figures")
    assert replace_section(page, "a", "new a") == page          # idempotent


def test_write_section_records_command_machine_and_output(tmp_path):
    page = tmp_path / "benchmarks.md"
    when = datetime(2026, 12, 24, 20, 0, tzinfo=timezone.utc)
    write_section("benchmarks/x.py --seed 1", "python benchmarks/x.py --seed 1", when, 12.3, "median 0.38 %\n",
                  page_path=page)
    text = page.read_text()
    assert text.startswith("# Benchmarks")
    assert "## `python benchmarks/x.py --seed 1`" in text
    assert "2026-12-24 20:00 UTC" in text and "cores" in text and "12 s wall time" in text
    assert "```text\nmedian 0.38 %\n```" in text


def test_documented_writes_nothing_when_the_run_fails(tmp_path, monkeypatch):
    import _docs

    page = tmp_path / "benchmarks.md"
    monkeypatch.setattr(_docs, "DOCS_PAGE", page)
    try:
        with documented("benchmarks/x.py", []):
            print("half a table")
            raise RuntimeError("stopped")
    except RuntimeError:
        pass
    assert not page.exists()


def test_documented_writes_the_printed_report_on_success(tmp_path, monkeypatch):
    import _docs

    page = tmp_path / "benchmarks.md"
    monkeypatch.setattr(_docs, "DOCS_PAGE", page)
    with documented("benchmarks/x.py", ["--seed", "3", "--out", "elsewhere.json"]):
        print("median 0.30 %")
    text = page.read_text()
    assert "<!-- begin benchmarks/x.py --seed 3 -->" in text
    assert "median 0.30 %" in text and "elsewhere.json" not in text
