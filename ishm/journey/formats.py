"""Journey recordings in the formats train-borne loggers write: ASAM MDF 4, NI TDMS, HDF5, and CSV exports.

Each format is read (and written) by the library made for it, installed as an
optional extra: ``asammdf`` (``pip install 'ishm[mdf]'``), ``npTDMS``
(``'ishm[tdms]'``), ``h5py`` (``'ishm[hdf5]'``).  :func:`read_recording`
picks the reader from the file's suffix; :func:`write_recording` writes a
:class:`~ishm.journey.Recording` so that reading it back gives the same
samples, time bases and units.

How each format carries what a recording needs
----------------------------------------------
MDF 4 (``.mf4``, ``.mdf``)
    The header's start time is t = 0; each channel group has its own time
    channel (s since the start), so GPS at 1–10 Hz and accelerometers at
    kHz rates sit in groups of their own; units are the channels' own.
TDMS (``.tdms``)
    A uniformly sampled channel is a waveform (``wf_start_time``,
    ``wf_start_offset``, ``wf_increment``); a stream with time stamps is a
    group with a channel ``time`` (s since the file's ``start_time``
    property); units in ``unit_string``.
HDF5 (``.h5``, ``.hdf5``)
    The file's attribute ``start_time`` (ISO 8601 with time zone) is t = 0;
    every dataset with a ``unit`` attribute is a channel, with either
    ``sampling_rate_hz`` (and optionally ``t0_s``) or ``time``, the path of
    a dataset of time stamps (s since the start).
CSV (``.csv`` and logger exports with a column map)
    A crossing CSV or logger export (:func:`ishm.io.read_any`) whose
    ``extra`` holds ``start_time``; its position comes from a GPS log
    beside it (``--gps``), or from a travelled-distance column (named as in
    :data:`ishm.journey.recording.DISTANCE_NAMES`, in m or km) sampled with
    the accelerometers.

In every format ishm also writes, where the format has room, a JSON
description of each channel (``ishm_channel``: quantity, body, index,
position, sampling rate) and of the recording (``ishm_recording``: train,
extra); files from other tools are read from names and units alone.
"""

from __future__ import annotations

import datetime as _dt
import json
import logging
import os
import secrets
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ishm.errors import CrossingFormatError, IshmError
from ishm.journey.recording import DISTANCE_NAMES, Recording, RecordedChannel, described_channel

__all__ = ["read_recording", "write_recording", "RECORDING_SUFFIXES", "require"]

logger = logging.getLogger(__name__)

#: File suffixes and the format each stands for.
RECORDING_SUFFIXES = {".mf4": "mdf", ".mdf": "mdf", ".tdms": "tdms", ".h5": "hdf5", ".hdf5": "hdf5", ".csv": "csv"}
_EXTRAS = {"asammdf": ("MDF4", "mdf"), "nptdms": ("TDMS", "tdms"), "h5py": ("HDF5", "hdf5"), "pyproj": ("", "gps")}
_UNIFORM_RTOL = 1e-9


def require(module: str):
    """Import an optional extra's library, or raise IshmError saying which extra to install."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        what, extra = _EXTRAS[module]
        raise IshmError(f"reading {what} needs {module}: pip install 'ishm[{extra}]'") from None


def _format_of(path: Path) -> str:
    fmt = RECORDING_SUFFIXES.get(path.suffix.lower())
    if fmt is None:
        raise CrossingFormatError(f"{path}: unknown recording format {path.suffix!r}; supported: "
                                  f"{', '.join(sorted(RECORDING_SUFFIXES))}")
    return fmt


def read_recording(path) -> Recording:
    """Read a journey recording (MDF4, TDMS, HDF5 or CSV, by suffix).

    Raises
    ------
    CrossingFormatError
        A file that is missing or cannot be read as a recording; a channel
        whose unit does not fit its quantity.
    IshmError
        The extra the format needs is not installed (the message says which).
    """
    path = Path(path)
    fmt = _format_of(path)
    if not path.is_file():
        raise CrossingFormatError(f"{path}: no such file")
    reader = {"mdf": _read_mdf, "tdms": _read_tdms, "hdf5": _read_hdf5, "csv": _read_csv}[fmt]
    try:
        return reader(path)
    except IshmError:
        raise
    except Exception as exc:          # the format libraries raise their own types for a damaged file
        raise CrossingFormatError(f"{path}: cannot read it as {fmt.upper()} ({type(exc).__name__}: "
                                  f"{str(exc).splitlines()[0] if str(exc) else 'no detail'})") from None


def write_recording(recording: Recording, path) -> Path:
    """Write ``recording`` as MDF4 (``.mf4``), TDMS (``.tdms``) or HDF5 (``.h5``), atomically.

    The file is written to a temporary name beside ``path`` and renamed into
    place, so an interrupted write leaves no file that looks complete.
    """
    path = Path(path)
    fmt = _format_of(path)
    writer = {"mdf": _write_mdf, "tdms": _write_tdms, "hdf5": _write_hdf5}.get(fmt)
    if writer is None:
        raise IshmError(f"{path}: recordings are written as .mf4, .tdms or .h5")
    if not path.parent.is_dir():
        raise IshmError(f"cannot write {path}: folder {path.parent} does not exist; create it first")
    # the libraries open files by name: write a hidden file of the same suffix beside it, then rename it
    tmp_path = path.with_name(f".{path.stem}.{secrets.token_hex(4)}.part{path.suffix}")
    try:
        writer(recording, tmp_path)
        os.replace(tmp_path, path)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    return path


# ------------------------------------------------------------------ shared pieces
def _recording_meta(recording: Recording) -> str:
    return json.dumps({"train": recording.train, "extra": recording.extra}, allow_nan=False)


def _json_dict(text) -> dict:
    """The JSON object ishm wrote into a file's comment or attribute; {} for none (a foreign file)."""
    if not text:
        return {}
    try:
        d = json.loads(text)
    except (TypeError, ValueError):
        return {}
    return d if isinstance(d, dict) else {}


def _channel_meta(ch: RecordedChannel) -> str:
    d = ch.to_meta()
    if ch.fs_hz is not None:
        d["fs_hz"] = ch.fs_hz
        d["t0_s"] = ch.t0_s
    else:
        d["timestamped"] = True
    return json.dumps(d, allow_nan=False)


def _file_values(ch: RecordedChannel) -> np.ndarray:
    """Samples as the file stores them: in the unit it states (accelerations written in m/s²)."""
    return ch.values


def _file_unit(ch: RecordedChannel) -> str:
    return {"acceleration": "m/s^2", "latitude": "deg", "longitude": "deg", "chainage": "m", "distance": "m",
            "temperature": "degC"}.get(ch.quantity, ch.unit)


def _time_base(times: np.ndarray, described: dict) -> dict:
    """``fs_hz``/``t0_s`` of a uniform time base (the rate ishm wrote, else derived), or its ``times_s``."""
    if "fs_hz" in described:
        return {"fs_hz": float(described.pop("fs_hz")), "t0_s": float(described.pop("t0_s", times[0]))}
    if described.pop("timestamped", False):
        return {"times_s": np.asarray(times, dtype=float)}
    if times.size >= 2:
        fs = (times.size - 1) / (times[-1] - times[0])
        grid = times[0] + np.arange(times.size) / fs
        if np.max(np.abs(times - grid)) <= _UNIFORM_RTOL * max(1.0, abs(times[-1])) + 1e-3 / fs:
            return {"fs_hz": float(fs), "t0_s": float(times[0])}
    return {"times_s": np.asarray(times, dtype=float)}


def _time_groups(recording: Recording) -> list:
    """Channels grouped by time base: [(times_s, [channels])], each group one MDF channel group or TDMS group."""
    groups: list = []
    for ch in recording.channels:
        key = ("u", ch.fs_hz, ch.t0_s, ch.n_samples) if ch.fs_hz is not None else None
        for g in groups:
            if (key is not None and g[0] == key) or (key is None and g[0] is None and g[2][0].times_s.shape
                                                      == ch.times_s.shape and np.array_equal(g[1], ch.times_s)):
                g[2].append(ch)
                break
        else:
            groups.append((key, ch.times(), [ch]))
    return [(t, chans) for _, t, chans in groups]


# ------------------------------------------------------------------ MDF 4
def _read_mdf(path: Path) -> Recording:
    asammdf = require("asammdf")
    mdf = asammdf.MDF(str(path))
    try:
        start = mdf.header.start_time
        if start.tzinfo is None:
            start = start.replace(tzinfo=_dt.timezone.utc)
        meta = _json_dict(_mdf_comment_text(mdf.header.comment))
        channels = []
        for gi, group in enumerate(mdf.groups):
            for ci, ch in enumerate(group.channels):
                if ch.name in ("time", "t") or getattr(ch, "channel_type", 0) == 2:     # the master (time) channel
                    continue
                sig = mdf.get(ch.name, gi, ci)
                described = _json_dict(sig.comment)
                channels.append(described_channel(ch.name, np.asarray(sig.samples), sig.unit or "",
                                                  **_time_base(np.asarray(sig.timestamps, dtype=float), described),
                                                  described=described, source=str(path)))
    finally:
        mdf.close()
    return Recording(start, channels, train=meta.get("train"), extra=meta.get("extra") or {}, source=str(path))


def _mdf_comment_text(comment) -> str:
    text = str(comment or "")
    if text.lstrip().startswith("<"):
        try:
            tx = ET.fromstring(text).find("TX")
            return "" if tx is None or tx.text is None else tx.text
        except ET.ParseError:
            return ""
    return text


def _write_mdf(recording: Recording, path: Path) -> None:
    asammdf = require("asammdf")
    mdf = asammdf.MDF(version="4.10")
    mdf.header.start_time = recording.start_time
    mdf.header.comment = _recording_meta(recording)
    for times, chans in _time_groups(recording):
        signals = [asammdf.Signal(_file_values(c), times, name=c.name, unit=_file_unit(c), comment=_channel_meta(c))
                   for c in chans]
        mdf.append(signals, comment="ishm channel group")
    mdf.save(str(path), overwrite=True)
    mdf.close()


# ------------------------------------------------------------------ TDMS
def _datetime64(t: _dt.datetime) -> np.datetime64:
    return np.datetime64(t.astimezone(_dt.timezone.utc).replace(tzinfo=None), "us")


def _from_datetime64(t) -> _dt.datetime:
    us = np.datetime64(t, "us").astype("int64")
    return _dt.datetime(1970, 1, 1, tzinfo=_dt.timezone.utc) + _dt.timedelta(microseconds=int(us))


def _read_tdms(path: Path) -> Recording:
    nptdms = require("nptdms")
    f = nptdms.TdmsFile.read(str(path))
    props = f.properties
    meta = _json_dict(props.get("ishm_recording"))
    starts = [c.properties["wf_start_time"] for g in f.groups() for c in g.channels()
              if "wf_start_time" in c.properties]
    if "start_time" in props:
        start = _from_datetime64(props["start_time"])
    elif starts:
        start = min(_from_datetime64(s) for s in starts)
    else:
        raise CrossingFormatError(f"{path}: no absolute time (no 'start_time' property, no waveform start time); "
                                  "the logger must write time stamps in absolute time")
    channels = []
    for g in f.groups():
        names = [c.name for c in g.channels()]
        times = np.asarray(g["time"][:], dtype=float) if "time" in names else None
        for c in g.channels():
            if c.name == "time":
                continue
            described = _json_dict(c.properties.get("ishm_channel"))
            unit = str(c.properties.get("unit_string", ""))
            if "wf_increment" in c.properties:
                described.pop("timestamped", None)
            if "wf_increment" in c.properties:
                begin = _from_datetime64(c.properties.get("wf_start_time", _datetime64(start)))
                t0 = (begin - start).total_seconds() + float(c.properties.get("wf_start_offset", 0.0))
                fs = float(described.pop("fs_hz", 1.0 / float(c.properties["wf_increment"])))
                described.pop("t0_s", None)
                base = {"fs_hz": fs, "t0_s": float(described.get("t0_s", t0))}
            elif times is not None:
                base = _time_base(times, described)
            else:
                raise CrossingFormatError(f"{path}: channel {g.name}/{c.name} has neither waveform timing "
                                          "(wf_increment) nor a 'time' channel in its group")
            channels.append(described_channel(c.name, np.asarray(c[:]), unit, **base, described=described,
                                              source=str(path)))
    return Recording(start, channels, train=meta.get("train"), extra=meta.get("extra") or {}, source=str(path))


def _write_tdms(recording: Recording, path: Path) -> None:
    nptdms = require("nptdms")
    objects = [nptdms.RootObject(properties={"start_time": _datetime64(recording.start_time),
                                             "ishm_recording": _recording_meta(recording)})]
    for k, (times, chans) in enumerate(_time_groups(recording)):
        group = f"group{k + 1}"
        objects.append(nptdms.GroupObject(group))
        uniform = chans[0].fs_hz is not None
        if not uniform:
            objects.append(nptdms.ChannelObject(group, "time", times, properties={"unit_string": "s"}))
        for c in chans:
            props = {"unit_string": _file_unit(c), "ishm_channel": _channel_meta(c)}
            if uniform:
                props.update(wf_start_time=_datetime64(recording.start_time), wf_start_offset=float(c.t0_s),
                             wf_increment=1.0 / c.fs_hz)
            objects.append(nptdms.ChannelObject(group, c.name, _file_values(c), properties=props))
    with nptdms.TdmsWriter(str(path)) as w:
        w.write_segment(objects)


# ------------------------------------------------------------------ HDF5
def _read_hdf5(path: Path) -> Recording:
    h5py = require("h5py")
    with h5py.File(str(path), "r") as f:
        text = f.attrs.get("start_time")
        if text is None:
            raise CrossingFormatError(f"{path}: no 'start_time' attribute (ISO 8601 with time zone) on the file")
        start = _iso_time(text.decode() if isinstance(text, bytes) else str(text), str(path))
        meta = _json_dict(_text(f.attrs.get("ishm_recording")))
        datasets = []
        f.visititems(lambda name, obj: datasets.append(name) if isinstance(obj, h5py.Dataset) else None)
        time_paths = {_text(f[n].attrs["time"]).lstrip("/") for n in datasets if "time" in f[n].attrs}
        channels = []
        for name in datasets:
            ds = f[name]
            if name in time_paths or "unit" not in ds.attrs:
                continue
            described = _json_dict(_text(ds.attrs.get("ishm_channel")))
            described.pop("timestamped", None)
            if "sampling_rate_hz" in ds.attrs:
                described.pop("fs_hz", None)
                described.pop("t0_s", None)
                base = {"fs_hz": float(ds.attrs["sampling_rate_hz"]), "t0_s": float(ds.attrs.get("t0_s", 0.0))}
            elif "time" in ds.attrs:
                base = {"times_s": np.asarray(f[_text(ds.attrs["time"])][()], dtype=float)}
                described.pop("fs_hz", None)
            else:
                raise CrossingFormatError(f"{path}: dataset {name} has neither 'sampling_rate_hz' nor 'time' "
                                          "(the path of its time stamps, s since start_time)")
            channels.append(described_channel(name.rsplit("/", 1)[-1], ds[()], _text(ds.attrs["unit"]), **base,
                                              described=described, source=str(path)))
    return Recording(start, channels, train=meta.get("train"), extra=meta.get("extra") or {}, source=str(path))


def _text(value) -> str:
    if value is None:
        return ""
    return value.decode() if isinstance(value, bytes) else str(value)


def _iso_time(text: str, source: str) -> _dt.datetime:
    try:
        t = _dt.datetime.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError:
        raise CrossingFormatError(f"{source}: start_time {text!r} is not an ISO 8601 date and time") from None
    if t.tzinfo is None:
        raise CrossingFormatError(f"{source}: start_time {text!r} has no time zone; give it as UTC, e.g. "
                                  "2024-05-03T08:15:00Z")
    return t


def _write_hdf5(recording: Recording, path: Path) -> None:
    h5py = require("h5py")
    with h5py.File(str(path), "w") as f:
        f.attrs["start_time"] = recording.start_time.isoformat()
        f.attrs["ishm_recording"] = _recording_meta(recording)
        for k, (times, chans) in enumerate(_time_groups(recording)):
            group = f.create_group(f"group{k + 1}")
            if chans[0].fs_hz is None:
                group.create_dataset("time", data=times)
            for c in chans:
                ds = group.create_dataset(c.name, data=_file_values(c))
                ds.attrs["unit"] = _file_unit(c)
                ds.attrs["ishm_channel"] = _channel_meta(c)
                if c.fs_hz is not None:
                    ds.attrs["sampling_rate_hz"] = c.fs_hz
                    ds.attrs["t0_s"] = c.t0_s
                else:
                    ds.attrs["time"] = f"/group{k + 1}/time"


# ------------------------------------------------------------------ CSV
def _read_csv(path: Path) -> Recording:
    from ishm.io import read_any

    crossing = read_any(path)
    text = crossing.extra.get("start_time")
    if not isinstance(text, str):
        raise CrossingFormatError(f"{path}: a CSV recording needs its absolute start time: put \"start_time\" "
                                  "(ISO 8601 with time zone) into its extra metadata")
    start = _iso_time(text, str(path))
    channels = [described_channel(ch.name, crossing.data[:, i], ch.units, fs_hz=crossing.fs_hz,
                                  t0_s=crossing.t0_s, described={"quantity": "distance"}, source=str(path))
                if ch.quantity != "acceleration" and ch.name.strip().lower() in DISTANCE_NAMES else
                RecordedChannel(ch.name, crossing.data[:, i], ch.quantity if ch.quantity == "acceleration"
                                else "other", ch.units, fs_hz=crossing.fs_hz, t0_s=crossing.t0_s,
                                meta={k: v for k, v in ch.to_dict().items()
                                      if k in ("body", "index", "position", "offset_m")})
                for i, ch in enumerate(crossing.channels)]
    train = crossing.train.model if crossing.train is not None else None
    return Recording(start, channels, train=train, extra={k: v for k, v in crossing.extra.items()
                                                          if k != "start_time"}, source=str(path))
