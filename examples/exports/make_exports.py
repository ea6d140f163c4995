"""Write the example data-logger exports from one simulated crossing.

One crossing of the ``articulated-004`` train over the ``steel-33`` bridge at
135 km/h (400 Hz, seeded track irregularity and sensor noise) is cropped to
the passage of bogie b2 (0.5 s before its first axle reaches the bridge to
0.5 s after its last axle leaves it) and written as three logger styles, each
with the column-map sidecar that reads it back with :func:`ishm.io.read_any`:

* ``dewesoft.csv``: comma-delimited, a few preamble lines, ``Time (s)``,
  ``AI 1/AI 1 (m/s2)`` (b2 front), ``AI 2/AI 2 (m/s2)`` (b2 rear), 6 decimals;
* ``catman.txt``: HBM catman style, tab-delimited, decimal comma, Latin-1,
  a long header of key/value lines, then a channel-name row and a unit row,
  accelerations in g with 7 decimals;
* ``phyphox.csv``: phyphox style, ``;`` and decimal comma, quoted header,
  ``Time (s)`` and ``Acceleration z (m/s^2)`` (a phone on b2 front), 10
  significant digits in Java-style scientific notation.

Every export's clock starts at 0 at the first cropped sample; the sidecars'
``entry_time_s`` is on that clock.  Run from the repository root::

    .venv/bin/python examples/exports/make_exports.py
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import sim
from ishm.io.exports import STANDARD_GRAVITY_M_S2
from sim.simulate import Irregularity, SimulationSettings, simulate

HERE = Path(__file__).resolve().parent
SPEED_KMH = 135.0
FS_HZ = 400.0
CHANNELS = ("b2_front", "b2_rear", "bridge_mid")
MARGIN_S = 0.5


def simulate_source():
    """The simulated crossing the exports are cut from (all three channels, SI units)."""
    settings = SimulationSettings(fs_hz=FS_HZ, channels=CHANNELS, irregularity=Irregularity(seed=4),
                                  noise_rms_m_s2=0.0049, lead_in_m=20.0, lead_out_s=0.0, seed=4)
    return simulate(sim.bridge_preset("steel-33"), sim.train_preset("articulated-004"), SPEED_KMH, settings)[0]


def crop_b2(crossing):
    """Sample range [k0, k1) around bogie b2's passage, and the entry time on the cropped clock, s."""
    axles = crossing.train.axles_of_bogie(2)
    start = crossing.axle_entry_times_s()[axles].min() - MARGIN_S
    stop = crossing.axle_exit_times_s()[axles].max() + MARGIN_S
    k0 = max(0, int(math.floor((start - crossing.t0_s) * crossing.fs_hz)))
    k1 = min(crossing.n_samples, int(math.ceil((stop - crossing.t0_s) * crossing.fs_hz)) + 1)
    entry = crossing.entry_time_s - (crossing.t0_s + k0 / crossing.fs_hz)
    return k0, k1, entry


def _java_sci(v: float) -> str:
    """phyphox-style 1.234567890E-1 (10 significant digits, exponent without padding)."""
    mantissa, exponent = f"{v:.9E}".split("E")
    return f"{mantissa}E{int(exponent)}"


def _sidecar(time_column: str, entry_s: float, channels: dict, comment: str) -> str:
    lines = [f"# {comment}", "# Column map read by ishm.io.read_any (see its docstring).",
             f'time_column = "{time_column}"', f"speed_kmh = {SPEED_KMH!r}", f"entry_time_s = {entry_s!r}",
             "span_m = 33.3", 'train = "articulated-004"', 'direction = "forward"']
    for column, (position, offset) in channels.items():
        lines += ["", f'[channels."{column}"]', 'body = "bogie"', "index = 2", f'position = "{position}"',
                  f"offset_m = {offset!r}"]
    return "\n".join(lines) + "\n"


def write_exports(folder=HERE, crossing=None) -> dict:
    """Write the three exports and their sidecars into ``folder``; return {name: path}."""
    folder = Path(folder)
    crossing = simulate_source() if crossing is None else crossing
    k0, k1, entry = crop_b2(crossing)
    n = k1 - k0
    t = np.arange(n) / crossing.fs_hz
    front = crossing.samples("b2_front")[k0:k1]
    rear = crossing.samples("b2_rear")[k0:k1]
    out = {}

    # ---- Dewesoft: comma, decimal point, m/s2
    rows = [
        "Dewesoft X3 SP9 - data export",
        "Setup file:,drive-by_b2.dxs",
        "Start time:,03.05.2024 10:15:02.000",
        f"Sample rate:,{crossing.fs_hz:g} Hz",
        "",
        "Time (s),AI 1/AI 1 (m/s2),AI 2/AI 2 (m/s2)",
    ]
    rows += [f"{ti:.4f},{a:.6f},{b:.6f}" for ti, a, b in zip(t, front, rear)]
    out["dewesoft.csv"] = folder / "dewesoft.csv"
    out["dewesoft.csv"].write_text("\n".join(rows) + "\n", encoding="utf-8", newline="\r\n")

    # ---- HBM catman: tab, decimal comma, g, Latin-1, long header, name row + unit row
    def dc(x: float, fmt: str) -> str:
        return (fmt % x).replace(".", ",")

    g = STANDARD_GRAVITY_M_S2
    rows = [
        "catman Easy - ASCII export",
        "File name:\tC:\\catmanEasy\\Data\\driveby_2024-05-03_run12.bin",
        "Date:\t03.05.2024",
        "Time:\t10:15:02",
        "Test:\tdrive-by run 12, steel-33, 135 km/h",
        "Number of channels:\t3",
        f"Number of values per channel:\t{n}",
        f"Sample rate:\t{dc(crossing.fs_hz, '%.1f')} Hz",
        "Channel 1 name:\tTime  1 - default sample rate\tUnit:\ts",
        "Channel 2 name:\tAI 1\tUnit:\tg\tComment:\tbogie b2 frame, front, vertical",
        "Channel 3 name:\tAI 2\tUnit:\tg\tComment:\tbogie b2 frame, rear, vertical",
        "Comment:\tambient 21 °C; sensors 1,05 m from the bogie centre",
        "",
        "Time  1 - default sample rate\tAI 1\tAI 2",
        "s\tg\tg",
    ]
    rows += [f"{dc(ti, '%.4f')}\t{dc(a / g, '%.7f')}\t{dc(b / g, '%.7f')}" for ti, a, b in zip(t, front, rear)]
    out["catman.txt"] = folder / "catman.txt"
    out["catman.txt"].write_text("\n".join(rows) + "\n", encoding="latin-1", newline="\r\n")

    # ---- phyphox: ';', decimal comma, quoted header, scientific notation
    rows = ['"Time (s)";"Acceleration z (m/s^2)"']
    rows += [f"{_java_sci(ti)};{_java_sci(a)}".replace(".", ",") for ti, a in zip(t, front)]
    out["phyphox.csv"] = folder / "phyphox.csv"
    out["phyphox.csv"].write_text("\n".join(rows) + "\n", encoding="utf-8")

    sides = {
        "dewesoft.toml": _sidecar("Time (s)", entry, {"AI 1/AI 1": ("front", 1.05), "AI 2/AI 2": ("rear", -1.05)},
                                  "dewesoft.csv: Dewesoft export of bogie b2's two accelerometers (m/s2)"),
        "catman.toml": _sidecar("Time  1 - default sample rate", entry,
                                {"AI 1": ("front", 1.05), "AI 2": ("rear", -1.05)},
                                "catman.txt: HBM catman export of bogie b2's two accelerometers (g)"),
        "phyphox.toml": _sidecar("Time (s)", entry, {"Acceleration z": ("front", 1.05)},
                                 "phyphox.csv: phone on bogie b2, front (m/s^2)"),
    }
    for name, text in sides.items():
        out[name] = folder / name
        out[name].write_text(text, encoding="utf-8")
    return out


if __name__ == "__main__":
    write_exports()
