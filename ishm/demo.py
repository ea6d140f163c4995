"""``ishm demo``: simulate a small campaign on the reference bridge and analyse it end to end.

21 crossings of the 33.3 m steel bridge of Reiterer et al. (2023) by the
articulated train at 100–200 km/h, running with its last bogie first as in the
paper's Salzburg direction, with track irregularity (German high-speed
spectrum, low interference), wheel roughness, 3 % bogie scatter and sensor
noise.  The crossings are written as crossing CSVs and read back as a user's
files would be; then the bridge frequency is identified blind from the bogie
channels as ``ishm identify`` does by default (the train's model from the
crossings, the deck weighed from its response: ``identification.json``) and
again with the deck's mass given (``identification_given_bridge_mass.json``),
the run speeds are checked against resonance and cancellation speeds, and the
figures are written.

This is the one module of :mod:`ishm` that imports the simulator :mod:`sim` (it
simulates the campaign it analyses); it does so inside :func:`run_demo`, so that
the analysis never depends on the simulator.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["run_demo", "DEMO_SPEEDS_KMH"]

DEMO_SPEEDS_KMH = tuple(float(v) for v in np.arange(100.0, 201.0, 5.0))


def run_demo(out, *, workers=None, progress=None) -> str:
    """Run the demo into folder ``out``; return a printable summary."""
    import sim
    from ishm.errors import ParameterError
    from ishm.identification import identify
    from ishm.io import read_crossing
    from ishm.maps import speed_frequency_map
    from ishm.plotting import (plot_identification, plot_scalogram, plot_spectra, plot_speed_frequency_map,
                               plot_time_history, save_figure)
    from ishm.spectral import amplitude_spectrum, scalogram
    from ishm.vehicle import TrainModel
    from ishm.windows import approach_window, bogie_window
    from sim.execute import worker_count
    from sim.simulate import Irregularity, SimulationSettings, simulate_to_folder

    worker_count(workers)                      # a bad count is refused before the folder is made
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ParameterError(f"cannot create demo folder {out}: {exc.strerror}") from None
    bridge = sim.bridge_preset("steel-33")
    train = sim.train_preset("articulated-004").with_scatter(0.03, seed=1)
    settings = SimulationSettings(
        fs_hz=500.0,
        irregularity=Irregularity("german-low", (1.0, 80.0), wheel_roughness=0.1, seed=1),
        channels=("bogies", "bridge"), noise_rms_m_s2=0.0049, direction="reverse", seed=1,
    )
    folder = out / "crossings"
    manifest = simulate_to_folder(bridge, train, DEMO_SPEEDS_KMH, folder, settings, workers=workers,
                                  progress=progress)
    files = [folder / c["file"] for c in json.loads(manifest.read_text())["crossings"]]
    crossings = [read_crossing(f) for f in files]

    # as `ishm identify` does by default: the train's model from the crossings (ishm simulate writes the
    # nominal design), the deck weighed from the level of its response to the train's weight
    default = identify(crossings, files=[f.name for f in files])
    _write_json(default.to_dict(), out / "identification.json")
    # and with what a user may have besides: the train's model from the rolling stock (the nominal
    # preset: the simulated train's bogies scatter about it) and the deck's mass per length from the
    # drawings (here: the simulated bridge's own)
    given_mass = identify(crossings, files=[f.name for f in files], train_model="articulated-004",
                          bridge_mass_kg_m=bridge.mass_per_length_kg_m)
    _write_json(given_mass.to_dict(), out / "identification_given_bridge_mass.json")
    save_figure(plot_identification(default), out / "identification.png", dpi=120)

    c135 = crossings[DEMO_SPEEDS_KMH.index(135.0)]
    w_on, w_app = bogie_window(c135, 2), approach_window(c135, 2)
    save_figure(plot_time_history(c135, ["b2_front", "bridge_mid"], [w_app, w_on],
                                  title="135 km/h: bogie b2 on the approach and on the bridge"),
                out / "time_history_135kmh.png", dpi=120)
    f, a_on = amplitude_spectrum(c135.samples("b2_front")[w_on.indices(c135)], c135.fs_hz, pad_to_resolution_hz=0.02)
    f2, a_app = amplitude_spectrum(c135.samples("b2_front")[w_app.indices(c135)], c135.fs_hz,
                                   pad_to_resolution_hz=0.02)
    nominal = TrainModel.preset("articulated-004").nominal_frequencies_hz()
    nb = [v for k, v in nominal.items() if k.startswith("b")]
    v = c135.speed_m_s
    excitation = [(i * v / 17.5, "v·i/s" if i == 1 else None, "tab:orange") for i in range(1, 6)]
    save_figure(plot_spectra([(f, a_on, "on the bridge", None), (f2, a_app, "approach", {"ls": ":"})], fmax_hz=12.0,
                             lines=[(bridge.frequency_hz, "n1 (unloaded)", "k")] + excitation,
                             bands=[(min(nb), max(nb), "bogie n_b (Eq. 9)", "tab:red")],
                             title="bogie b2 front at 135 km/h", ylabel="amplitude [m/s²]"),
                out / "spectra_b2.png", dpi=120)
    fmap = speed_frequency_map(crossings, "b2_front", fmax_hz=12.0, normalisation="per-speed",
                               bridge_frequency_hz=bridge.frequency_hz)
    fmap.to_npz(out / "map_b2_front.npz")
    save_figure(plot_speed_frequency_map(fmap, fmax_hz=12.0), out / "map_b2_front.png", dpi=120)
    scal = scalogram(c135.samples("b2_front"), c135.fs_hz, frequencies_hz=np.linspace(0.5, 12.0, 70))
    marks = [(f_hz, label) for f_hz, label in ((default.loaded["frequency_hz"], "identified (loaded)"),
                                               (default.frequency_hz, "identified n1")) if f_hz is not None]
    save_figure(plot_scalogram(scal, t0_s=c135.t0_s, windows=[w_app, w_on], frequencies=marks,
                               title="b2 front at 135 km/h: wavelet scalogram, b2's windows and the identified "
                                     "frequency"),
                out / "scalogram_b2_135kmh.png", dpi=120)

    lines = [f"demo: {len(crossings)} crossings of bridge steel-33 (n1 = {bridge.frequency_hz:.2f} Hz unloaded, "
             f"by design) at {DEMO_SPEEDS_KMH[0]:.0f}-{DEMO_SPEEDS_KMH[-1]:.0f} km/h, track irregularity, "
             f"wheel roughness, bogie scatter and noise on; files in {folder}", default.summary(),
             f"with the deck's mass given (its design {bridge.mass_per_length_kg_m:.0f} kg/m) and the train's model "
             "articulated-004: "
             + (f"unloaded estimate {given_mass.unloaded_hz:.3f} ± {given_mass.unloaded_uncertainty_hz:.3f} Hz"
                if given_mass.unloaded_hz is not None else f"no unloaded estimate ({given_mass.unloaded_reason})"),
             f"figures, identification.json (the default) and identification_given_bridge_mass.json in {out}"]
    return "\n".join(lines)


def _write_json(value, path) -> None:
    """Write ``value`` as indented JSON (no NaN or infinity) to ``path``, atomically."""
    from ishm.io.atomic import atomic_write

    with atomic_write(path, "w", encoding="utf-8") as fh:
        fh.write(json.dumps(value, indent=1, allow_nan=False) + "\n")
