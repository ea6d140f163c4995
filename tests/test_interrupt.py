"""Interrupting `ishm simulate`: the whole run stops, leaves nothing that looks complete, and says so.

The process tests start a real run (`python -m ishm.cli simulate`) in its own
session, wait for its first crossing file, send the signal and check what
is left: the exit status, one line on stderr, no manifest, no temporary file,
every crossing file readable, and no process of the run's group alive.
"""

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import sim
from ishm import read_crossing
from ishm.interrupt import Interrupted
from sim.simulate import SimulationSettings, crossing_filename, simulate_to_folder

ROOT = Path(__file__).resolve().parents[1]
# 151 crossings on two workers take well over 10 s; the run is stopped long before
RUN = ["simulate", "--speeds", "150:300:1", "--fs", "500", "--channels", "bogies", "--format", "npz",
       "--workers", "2", "-q"]


def _start(out: Path) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p))
    # the run gets Ctrl-C as a foreground command does, whatever this process inherited (a shell
    # started it in the background: SIGINT ignored, which a child would inherit)
    return subprocess.Popen([sys.executable, "-m", "ishm.cli", *RUN, "--out", str(out)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=_default_sigint)


def _default_sigint():
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _wait_for_first_crossing(proc: subprocess.Popen, out: Path, timeout_s: float = 300.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if out.is_dir() and any(out.glob("crossing_*.npz")):
            return
        assert proc.poll() is None, f"the run ended before writing a crossing: {proc.communicate()}"
        time.sleep(0.05)
    proc.kill()
    pytest.fail("no crossing file appeared")


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def _group_ends(pgid: int, grace_s: float = 2.0) -> bool:
    deadline = time.monotonic() + grace_s
    while _group_alive(pgid):
        if time.monotonic() > deadline:
            os.killpg(pgid, signal.SIGKILL)          # do not leave the workers running after a failure
            return False
        time.sleep(0.05)
    return True


def _check_stopped(proc, out: Path, signame: str, status: int):
    pgid = proc.pid                                  # start_new_session: the parent leads its group
    try:
        stdout, stderr = proc.communicate(timeout=5.0)
    except subprocess.TimeoutExpired:
        os.killpg(pgid, signal.SIGKILL)
        pytest.fail(f"the run did not end within 5 s of {signame}")
    assert proc.returncode == status, stderr
    lines = stderr.splitlines()
    assert len(lines) == 1, stderr
    m = re.fullmatch(rf"ishm: interrupted \({signame}\): (\d+) of 151 crossings written to (.+), no manifest",
                     lines[0])
    assert m, lines[0]
    assert _group_ends(pgid), "a worker process survived the run"
    assert not (out / "manifest.json").exists()
    names = sorted(p.name for p in out.iterdir())
    assert not [n for n in names if n.startswith(".") or n.endswith(".part")], names
    files = sorted(out.glob("crossing_*.npz"))
    assert len(files) == int(m.group(1)) == len(names) >= 1
    for f in files:                                  # each is complete under its final name
        c = read_crossing(f)
        assert c.n_samples > 1000 and c.channel_names[0] == "b1_front"
    # nothing is written after the run ended
    time.sleep(1.0)
    assert sorted(p.name for p in out.iterdir()) == names


@pytest.mark.slow
def test_ctrl_c_stops_the_whole_run(tmp_path):
    out = tmp_path / "t"
    proc = _start(out)
    _wait_for_first_crossing(proc, out)
    os.killpg(proc.pid, signal.SIGINT)               # as a terminal's Ctrl-C: the whole group
    _check_stopped(proc, out, "SIGINT", 130)


@pytest.mark.slow
def test_sigterm_of_the_parent_stops_the_whole_run(tmp_path):
    out = tmp_path / "t"
    proc = _start(out)
    _wait_for_first_crossing(proc, out)
    proc.send_signal(signal.SIGTERM)                 # as `kill -TERM PID`: the parent only
    _check_stopped(proc, out, "SIGTERM", 143)


@pytest.mark.slow
def test_workers_die_when_the_parent_is_killed_outright(tmp_path):
    out = tmp_path / "t"
    proc = _start(out)
    _wait_for_first_crossing(proc, out)
    proc.kill()                                      # SIGKILL: the parent cleans up nothing
    proc.communicate()
    assert _group_ends(proc.pid, grace_s=3.0), "worker processes outlived their killed parent"


@pytest.mark.slow
def test_interrupt_cancels_the_dask_futures(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    bridge, train = sim.bridge_preset("fictitious-5", n_modes=1), sim.train_preset("quarter-car")
    settings = SimulationSettings(fs_hz=200, noise_rms_m_s2=0.0)
    speeds = np.arange(100.0, 180.0, 10.0)

    def ctrl_c_after_the_first_batch(done, total):
        if done:
            raise KeyboardInterrupt

    with distributed.LocalCluster(processes=False, n_workers=1, threads_per_worker=1,
                                  dashboard_address=None) as cluster:
        with pytest.raises(Interrupted) as caught:
            simulate_to_folder(bridge, train, speeds, tmp_path, settings, scheduler=cluster.scheduler_address,
                               n_batches=8, file_format="npz", progress=ctrl_c_after_the_first_batch)
        with distributed.Client(cluster.scheduler_address) as client:
            deadline = time.monotonic() + 20.0
            while client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks)):
                assert time.monotonic() < deadline, "the cancelled tasks are still on the scheduler"
                time.sleep(0.05)
    assert caught.value.signum == signal.SIGINT
    written = int(re.match(r"(\d+) of 8 crossings written", caught.value.detail).group(1))
    files = sorted(tmp_path.iterdir())
    assert [f.name for f in files] == [f.name for f in tmp_path.glob("crossing_*.npz")]   # no temporaries
    assert len(files) == written
    # the workers return their crossings and this process writes them once all are back: an
    # interrupted run on a cluster writes none (and says so)
    assert written == 0
    assert not (tmp_path / "manifest.json").exists()


def test_interrupt_in_process_leaves_the_written_crossings_and_no_manifest(tmp_path):
    bridge, train = sim.bridge_preset("fictitious-5", n_modes=1), sim.train_preset("quarter-car")
    speeds = np.arange(100.0, 180.0, 10.0)

    def ctrl_c_after_the_first_batch(done, total):
        if done:
            raise KeyboardInterrupt

    with pytest.raises(Interrupted) as caught:
        simulate_to_folder(bridge, train, speeds, tmp_path, SimulationSettings(fs_hz=100), workers=1, n_batches=4,
                           progress=ctrl_c_after_the_first_batch)
    written = sorted(p.name for p in tmp_path.iterdir())
    # the first batch holds the slowest speeds; nothing of the three batches after it, no manifest
    assert 1 <= len(written) < speeds.size
    assert written == [crossing_filename(v) for v in speeds[:len(written)]]
    assert caught.value.detail == f"{len(written)} of 8 crossings written to {tmp_path}{os.sep}, no manifest"
    assert str(caught.value) == f"interrupted (SIGINT): {caught.value.detail}"
