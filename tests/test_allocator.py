"""The command line's allocator setting: taken on glibc, a no-op elsewhere."""

import platform
import subprocess
import sys

import pytest


def _keep_in_fresh_process() -> str:
    code = "from ishm._allocator import keep_freed_arrays; print(keep_freed_arrays())"
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="glibc's mallopt only")
def test_glibc_takes_the_thresholds():
    assert _keep_in_fresh_process() == "True"


def test_the_ishm_program_sets_it_before_running(monkeypatch, capsys):
    # the console script runs ishm.cli.run, which sets the allocator, then runs main
    import tomllib
    from pathlib import Path

    import ishm._allocator
    from ishm.cli import run

    project = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
    assert project["project"]["scripts"]["ishm"] == "ishm.cli:run"
    calls = []
    monkeypatch.setattr(ishm._allocator, "keep_freed_arrays", lambda: calls.append("set") or True)
    monkeypatch.setattr(sys, "argv", ["ishm", "--version"])
    assert run() == 0 and calls == ["set"]
    assert capsys.readouterr().out.startswith("ishm ")


def test_the_environments_own_malloc_setting_stands(monkeypatch):
    from ishm._allocator import keep_freed_arrays

    monkeypatch.setenv("MALLOC_MMAP_THRESHOLD_", "1048576")
    assert keep_freed_arrays() is False
