"""sim.simulate: what a simulated crossing records, and the messages of bad speeds and settings."""

import json

import numpy as np
import pytest

import sim
from ishm import TrainGeometry, read_crossing, write_crossing
from ishm.errors import ParameterError
from ishm.cli import main
from sim.simulate import Irregularity, SimulationSettings, check_speeds, parse_speeds, simulate


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.slow
def test_a_simulated_crossing_carries_its_trains_nominal_design(tmp_path):
    # the train's description rides in the train metadata, through CSV and .npz; with scatter it is the
    # nominal design (what whoever ran the train knows), not the scattered bogies
    from ishm.io import write_crossing_npz
    from ishm.trains import train_spec

    nominal = sim.train_preset("shinkansen-8")
    scattered = nominal.with_scatter(0.05, seed=2)
    assert scattered.bodies[0].mass_kg != nominal.bodies[0].mass_kg
    st = SimulationSettings(fs_hz=100.0, channels=("bogies",), lead_out_s=0.2)
    c = simulate(sim.bridge_preset("fictitious-11"), scattered, [150.0], st)[0]
    spec = train_spec("shinkansen-8")[0]
    assert c.train.model == json.loads(json.dumps(spec))
    for back in (read_crossing(write_crossing(c, tmp_path / "c.csv")),
                 read_crossing(write_crossing_npz(c, tmp_path / "c.npz"))):
        assert back.train.model == c.train.model
        assert sim.train.train_from_dict(back.train.model).bodies[0].mass_kg == nominal.bodies[0].mass_kg
    # a train built without a description (moving forces) says nothing, and the header has no model
    forces = sim.train.moving_forces([0.0, 2.5], 1e5)
    bare = simulate(sim.bridge_preset("fictitious-11"), forces, [150.0],
                    SimulationSettings(fs_hz=100.0, channels=("bridge",), lead_out_s=0.2))[0]
    assert bare.train.model is None and "model" not in bare.train.to_dict()
    with pytest.raises(ParameterError, match="model must be a train description"):
        TrainGeometry([0.0, 2.5], model=[1, 2])


def test_bad_speed_messages_show_plain_numbers(capsys, tmp_path):
    code, _, err = run(capsys, "simulate", "--speeds", "-100", "--out", str(tmp_path / "o"))
    assert code == 2
    assert err == "ishm: error: speed -100 km/h is not valid: speeds must be > 0 km/h\n"
    for bad in (lambda: parse_speeds("120,-2.5"), lambda: check_speeds(np.array([np.float64(-1.5)])),
                lambda: SimulationSettings(fs_hz=np.float64(-1.0)), lambda: Irregularity(scale=np.float32(-1))):
        with pytest.raises(ParameterError) as caught:
            bad()
        assert "np." not in str(caught.value) and "float64" not in str(caught.value), caught.value


@pytest.mark.parametrize("option, value, setting", [
    ("--noise", "nan", "noise_rms_m_s2"), ("--noise", "inf", "noise_rms_m_s2"), ("--noise", "-1", "noise_rms_m_s2"),
    ("--quantisation", "inf", "quantisation_m_s2"), ("--quantisation", "nan", "quantisation_m_s2"),
    ("--fs", "inf", "fs_hz"), ("--wheel-roughness", "nan", "wheel_roughness"),
    ("--band", "1,inf", "wavelength_band_m"), ("--band", "nan,80", "wavelength_band_m"),
])
def test_simulate_refuses_a_non_finite_setting_with_one_line(capsys, tmp_path, option, value, setting):
    out = tmp_path / "o"
    code, stdout, err = run(capsys, "simulate", "--speeds", "100", "--fs", "500", "--channels", "bogies",
                            "--format", "npz", "--workers", "1", "--out", str(out), option, value)
    assert code == 2
    assert err.count("\n") == 1 and "finite" in err, err
    assert f"{option} {value}" in err or setting in err, err      # the option as typed, or the library's setting
    assert "Traceback" not in err and stdout == ""
    assert not out.exists()


@pytest.mark.parametrize("kwargs, setting", [
    ({"lead_out_s": float("inf")}, "lead_out_s"), ({"lead_out_s": float("nan")}, "lead_out_s"),
    ({"lead_in_m": float("inf")}, "lead_in_m"), ({"max_step_s": float("inf")}, "max_step_s"),
    ({"noise_rms_m_s2": np.float64("nan")}, "noise_rms_m_s2"), ({"quantisation_m_s2": float("inf")}, "quantisation_m_s2"),
])
def test_settings_refuse_non_finite_values(kwargs, setting):
    with pytest.raises(ParameterError, match=setting) as caught:
        SimulationSettings(**kwargs)
    assert "finite" in str(caught.value) and "np." not in str(caught.value)


@pytest.mark.parametrize("kwargs, setting", [
    ({"scale": float("inf")}, "scale"), ({"fade_m": float("inf")}, "fade_m"), ({"dx_m": float("nan")}, "dx_m"),
    ({"wavelength_band_m": (1.0,)}, "wavelength_band_m"),
])
def test_irregularity_refuses_non_finite_values(kwargs, setting):
    with pytest.raises(ParameterError, match=setting):
        Irregularity(**kwargs)


@pytest.mark.slow
def test_on_dask_the_crossings_are_written_by_the_caller_not_the_workers(tmp_path, monkeypatch):
    # a worker's disk is not the user's: the workers return the crossings and the calling process
    # writes them (with an in-process cluster the workers are threads, so who wrote shows as the thread)
    import threading

    import sim.simulate as simulate_module

    distributed = pytest.importorskip("dask.distributed")
    writers = []
    original = simulate_module._write

    def recording_write(crossing, job):
        writers.append(threading.current_thread() is threading.main_thread())
        return original(crossing, job)

    monkeypatch.setattr(simulate_module, "_write", recording_write)
    bridge = sim.bridge_preset("fictitious-5")
    with distributed.LocalCluster(processes=False, n_workers=1, threads_per_worker=1,
                                  dashboard_address=None) as cluster:
        manifest = simulate_module.simulate_to_folder(
            bridge, sim.train_preset("quarter-car"), [80.0, 90.0, 100.0], tmp_path,
            SimulationSettings(fs_hz=200.0, noise_rms_m_s2=0.0), scheduler=cluster.scheduler_address)
    assert len(writers) == 3 and all(writers)
    assert len(json.loads(manifest.read_text())["crossings"]) == 3
