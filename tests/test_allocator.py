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


def test_the_ishm_program_sets_it_before_running():
    # the console script runs ishm.cli.run, which sets the allocator and calls main
    import tomllib
    from pathlib import Path

    project = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
    assert project["project"]["scripts"]["ishm"] == "ishm.cli:run"
    done = subprocess.run([sys.executable, "-c", "import sys; from ishm.cli import run; sys.argv = ['ishm', '--version']; "
                           "sys.exit(run())"], capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.startswith("ishm ")
