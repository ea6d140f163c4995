"""The crossing: one train passage over a bridge, recorded or simulated.

A :class:`Crossing` holds uniformly sampled channels (samples in SI units),
their sampling rate and the run metadata that the analysis needs to cut each
bogie's passage out of the record: the train speed, the time at which the
leading axle reaches the bridge, the span and the train's axle geometry.
Simulated crossings (:mod:`sim`) and recorded ones (:mod:`ishm.io`) are the
same type, so one pipeline serves both.

Conventions
-----------
* time in s, speed in km/h (``speed_kmh``; ``speed_m_s`` is derived),
  lengths in m, accelerations in m/s², displacements in m, forces in N.
* Positions along the track are measured in the direction of travel from the
  bridge's first support (x = 0) to its second (x = span_m).
* ``entry_time_s`` is the time, on the crossing's own clock, at which the
  *leading axle* reaches x = 0.
* Train geometry lists each axle's distance behind the leading axle, in the
  order the axles reach the bridge, so that axle j reaches x = 0 at
  ``entry_time_s + axle_distances_m[j] / speed_m_s``.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from typing import Iterable, Mapping

import numpy as np

from ishm.errors import CrossingFormatError, ParameterError
from ishm.messages import plain

__all__ = ["Channel", "TrainGeometry", "Crossing", "BODIES", "QUANTITY_UNITS"]

#: Bodies a channel may sit on.
BODIES = ("bogie", "carbody", "wheelset", "bridge", "other")

#: SI unit of each physical quantity a channel may carry.
QUANTITY_UNITS = {
    "acceleration": "m/s2",
    "velocity": "m/s",
    "displacement": "m",
    "force": "N",
    "other": "",
}


@dataclass(frozen=True)
class Channel:
    """Metadata of one measured or simulated channel.

    Parameters
    ----------
    name : str
        Column name, unique within a crossing (e.g. ``"b2_front"``).
    body : str
        One of :data:`BODIES`.
    index : int or None
        Label number of the body: bogie ``b<index>``, car body ``c<index>``,
        wheelset ``w<index>``, counted from the train's first end as in the
        train definition.  ``None`` for bridge and other channels.
    position : str or None
        Free label of the sensor on the body (``"front"``, ``"rear"``,
        ``"centre"``, ``"midspan"``, …).
    offset_m : float or None
        Longitudinal sensor position, m: on a vehicle body, the distance from
        the body's centre, positive towards the direction of travel; on the
        bridge, the distance x from the first support.
    quantity : str
        One of the keys of :data:`QUANTITY_UNITS`.
    units : str
        Units of the samples; always the SI unit of ``quantity`` inside a
        :class:`Crossing` (readers convert, e.g. from g).

    Examples
    --------
    >>> from ishm import Channel
    >>> ch = Channel("b2_front", "bogie", 2, "front")
    >>> ch.quantity, ch.units
    ('acceleration', 'm/s2')
    """

    name: str
    body: str = "other"
    index: int | None = None
    position: str | None = None
    offset_m: float | None = None
    quantity: str = "acceleration"
    units: str = "m/s2"

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.strip():
            raise ParameterError(f"channel name={self.name!r} must be a non-empty string")
        if self.body not in BODIES:
            raise ParameterError(
                f"channel {self.name!r}: body={self.body!r} is not one of {', '.join(BODIES)}"
            )
        if self.quantity not in QUANTITY_UNITS:
            raise ParameterError(
                f"channel {self.name!r}: quantity={self.quantity!r} is not one of "
                f"{', '.join(QUANTITY_UNITS)}"
            )
        if self.index is not None and not isinstance(self.index, (int, np.integer)):
            raise ParameterError(f"channel {plain(self.name)}: index={plain(self.index)} must be an integer or None")
        if self.offset_m is not None and (isinstance(self.offset_m, bool) or not isinstance(self.offset_m, (int, float, np.number))
                                          or not np.isfinite(self.offset_m)):
            raise ParameterError(f"channel {plain(self.name)}: offset_m={plain(self.offset_m)} must be a finite "
                                 "distance in m or None")

    def to_dict(self) -> dict:
        """Metadata as a JSON-ready dict (without the name)."""
        d = dataclasses.asdict(self)
        d.pop("name")
        if d["index"] is not None:
            d["index"] = int(d["index"])
        return d


@dataclass(frozen=True)
class TrainGeometry:
    """Axle layout of a train as it runs over the bridge.

    Parameters
    ----------
    axle_distances_m : sequence of float, m
        Distance of each axle behind the leading axle, in arrival order
        (first entry 0, non-decreasing).
    axle_bogies : sequence of int or None
        Label of the bogie each axle belongs to (``None`` for axles that belong
        to no bogie, e.g. a single-axle vehicle).
    bogie_spacing_m : float or None
        Characteristic bogie (or car) spacing s, m, that sets the excitation
        frequencies v·i/s; ``None`` if not defined.
    name : str or None
        Train name, for the record.
    model : dict or None
        The train's description in the train-file schema (README, "Train
        files"): its nominal design — masses, suspension, axle loads — as
        known to whoever ran it, not the particular vehicles' scattered
        values.  :func:`ishm.identification.identify` weighs the train's mass with it
        for the unloaded estimate when no other masses are given; ``None``
        when the crossing does not say.

    Examples
    --------
    Two bogies of two axles 2.5 m apart, 17.5 m between the bogies' first axles:

    >>> from ishm import TrainGeometry
    >>> t = TrainGeometry([0.0, 2.5, 17.5, 20.0], (1, 1, 2, 2), bogie_spacing_m=17.5)
    >>> t.n_axles, t.bogies, t.length_m
    (4, (1, 2), 20.0)
    """

    axle_distances_m: np.ndarray
    axle_bogies: tuple = ()
    bogie_spacing_m: float | None = None
    name: str | None = None
    model: dict | None = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        d = np.asarray(self.axle_distances_m, dtype=float)
        if d.ndim != 1 or d.size == 0:
            raise ParameterError("train geometry: axle_distances_m must be a non-empty 1-D list of distances in m")
        if not np.all(np.isfinite(d)) or abs(d[0]) > 1e-9 or np.any(np.diff(d) < 0):
            raise ParameterError(
                "train geometry: axle_distances_m must start at 0 (the leading axle) and not decrease"
            )
        object.__setattr__(self, "axle_distances_m", d)
        bogies = tuple(None if b is None else int(b) for b in self.axle_bogies) or (None,) * d.size
        if len(bogies) != d.size:
            raise ParameterError(
                f"train geometry: axle_bogies has {len(bogies)} entries but there are {d.size} axles"
            )
        object.__setattr__(self, "axle_bogies", bogies)
        if self.bogie_spacing_m is not None and not self.bogie_spacing_m > 0:
            raise ParameterError(f"train geometry: bogie_spacing_m={plain(self.bogie_spacing_m)} must be > 0")
        if self.model is not None:
            if not isinstance(self.model, Mapping):
                raise ParameterError("train geometry: model must be a train description (a table in the train-file "
                                     f"schema), not {type(self.model).__name__}")
            try:            # a JSON-ready copy: the metadata are written as JSON
                model = json.loads(json.dumps(dict(self.model), allow_nan=False))
            except (TypeError, ValueError) as exc:
                raise ParameterError(f"train geometry: model is not JSON-ready ({exc})") from None
            object.__setattr__(self, "model", model)

    @property
    def n_axles(self) -> int:
        return int(self.axle_distances_m.size)

    @property
    def length_m(self) -> float:
        """Distance from the leading to the trailing axle, m."""
        return float(self.axle_distances_m[-1])

    @property
    def bogies(self) -> tuple:
        """Bogie labels in order of arrival."""
        seen = []
        for b in self.axle_bogies:
            if b is not None and b not in seen:
                seen.append(b)
        return tuple(seen)

    def axles_of_bogie(self, bogie: int) -> np.ndarray:
        """Indices (arrival order) of the axles of ``bogie``."""
        idx = np.flatnonzero([b == bogie for b in self.axle_bogies])
        if idx.size == 0:
            raise ParameterError(
                f"bogie {plain(bogie)} is not in the train; its bogies are {list(self.bogies)}"
            )
        return idx

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "axle_distances_m": [float(x) for x in self.axle_distances_m],
            "axle_bogies": list(self.axle_bogies),
            "bogie_spacing_m": self.bogie_spacing_m,
            **({} if self.model is None else {"model": self.model}),
        }

    @classmethod
    def from_dict(cls, d: Mapping) -> "TrainGeometry":
        unknown = set(d) - {"name", "axle_distances_m", "axle_bogies", "bogie_spacing_m", "model"}
        if unknown:
            raise ParameterError(f"train geometry: unknown keys {sorted(unknown)}")
        return cls(
            axle_distances_m=d["axle_distances_m"],
            axle_bogies=tuple(d.get("axle_bogies") or ()),
            bogie_spacing_m=d.get("bogie_spacing_m"),
            name=d.get("name"),
            model=d.get("model"),
        )


@dataclass(frozen=True, eq=False)
class Crossing:
    """One train crossing: uniformly sampled channels plus run metadata.

    Parameters
    ----------
    data : ndarray, shape (n_samples, n_channels)
        Samples in SI units (see each channel's ``units``).
    fs_hz : float
        Sampling rate, Hz.
    channels : sequence of Channel
        One per column of ``data``.
    t0_s : float
        Time of the first sample, s.
    speed_kmh : float or None
        Train speed, km/h (constant over the crossing).
    entry_time_s : float or None
        Time at which the leading axle reaches the bridge's first support, s.
    span_m : float or None
        Bridge span, m.
    direction : str or None
        Free label of the running direction (e.g. ``"forward"`` when bogie b1
        leads, ``"reverse"`` when the last bogie leads).
    train : TrainGeometry or None
        Axle layout in arrival order.
    history : tuple of str
        Processing history, oldest first.
    extra : dict
        Any further metadata (bridge preset, seed, source file, …); must be
        JSON-serialisable to be written to a crossing CSV.

    Examples
    --------
    >>> import numpy as np
    >>> from ishm import Channel, Crossing
    >>> c = Crossing(np.zeros((500, 1)), 100.0, [Channel("b2_front", "bogie", 2, "front")],
    ...              speed_kmh=72.0, entry_time_s=1.0, span_m=33.3)
    >>> c.duration_s, c.speed_m_s, c.channel_names
    (4.99, 20.0, ('b2_front',))
    """

    data: np.ndarray
    fs_hz: float
    channels: tuple
    t0_s: float = 0.0
    speed_kmh: float | None = None
    entry_time_s: float | None = None
    span_m: float | None = None
    direction: str | None = None
    train: TrainGeometry | None = None
    history: tuple = ()
    extra: dict = field(default_factory=dict)

    def __post_init__(self):
        data = np.asarray(self.data, dtype=float)
        channels = tuple(self.channels)
        if data.ndim == 1:
            data = data[:, None]
        if data.ndim != 2:
            raise CrossingFormatError(f"crossing data must be 2-D (samples x channels), got shape {data.shape}")
        if data.shape[1] != len(channels):
            raise CrossingFormatError(
                f"crossing has {data.shape[1]} data columns but {len(channels)} channel descriptions"
            )
        if data.shape[1] == 0:
            raise CrossingFormatError("crossing has no channel: give at least one data column")
        if data.shape[0] < 2:
            raise CrossingFormatError(
                f"crossing has {data.shape[0]} sample(s); at least 2 are needed to define a sampling rate"
            )
        if not np.all(np.isfinite(data)):
            col = int(np.flatnonzero(~np.all(np.isfinite(data), axis=0))[0])
            row = int(np.flatnonzero(~np.isfinite(data[:, col]))[0])
            raise CrossingFormatError(
                f"channel {channels[col].name!r} has a non-finite value (NaN or inf) at sample {row}; "
                "remove or repair it before analysis"
            )
        names = [c.name for c in channels]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise CrossingFormatError(f"duplicate channel names {sorted(dup)}: channel names must be unique")
        if not (np.isfinite(self.fs_hz) and self.fs_hz > 0):
            raise ParameterError(f"fs_hz={plain(self.fs_hz)} must be a positive sampling rate in Hz")
        if self.speed_kmh is not None and not (np.isfinite(self.speed_kmh) and self.speed_kmh > 0):
            raise ParameterError(f"speed_kmh={plain(self.speed_kmh)} must be a positive speed in km/h")
        if self.span_m is not None and not (np.isfinite(self.span_m) and self.span_m > 0):
            raise ParameterError(f"span_m={plain(self.span_m)} must be a positive span in m")
        if self.entry_time_s is not None and not np.isfinite(self.entry_time_s):
            raise ParameterError(f"entry_time_s={plain(self.entry_time_s)} must be a finite time in s")
        data.setflags(write=False)
        object.__setattr__(self, "data", data)
        object.__setattr__(self, "channels", channels)
        object.__setattr__(self, "fs_hz", float(self.fs_hz))
        object.__setattr__(self, "t0_s", float(self.t0_s))
        object.__setattr__(self, "history", tuple(self.history))
        object.__setattr__(self, "extra", dict(self.extra))
        for name in ("speed_kmh", "entry_time_s", "span_m"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, float(value))

    # ---------------------------------------------------------------- derived
    @property
    def n_samples(self) -> int:
        return int(self.data.shape[0])

    @property
    def delta_s(self) -> float:
        """Sampling interval, s."""
        return 1.0 / self.fs_hz

    @property
    def times_s(self) -> np.ndarray:
        """Sample times, s."""
        return self.t0_s + np.arange(self.n_samples) / self.fs_hz

    @property
    def duration_s(self) -> float:
        return (self.n_samples - 1) / self.fs_hz

    @property
    def speed_m_s(self) -> float | None:
        """Train speed, m/s (derived from ``speed_kmh``)."""
        return None if self.speed_kmh is None else self.speed_kmh / 3.6

    @property
    def channel_names(self) -> tuple:
        return tuple(c.name for c in self.channels)

    def axle_entry_times_s(self) -> np.ndarray:
        """Time at which each axle reaches the bridge's first support, s."""
        self._require_run_geometry("axle entry times")
        return self.entry_time_s + self.train.axle_distances_m / self.speed_m_s

    def axle_exit_times_s(self) -> np.ndarray:
        """Time at which each axle leaves the bridge over its second support, s."""
        self._require_run_geometry("axle exit times")
        if self.span_m is None:
            raise ParameterError("axle exit times need the span: set span_m (m) for this crossing")
        return self.axle_entry_times_s() + self.span_m / self.speed_m_s

    def _require_run_geometry(self, what: str):
        missing = [n for n in ("speed_kmh", "entry_time_s", "train") if getattr(self, n) is None]
        if missing:
            raise ParameterError(f"{what} need {', '.join(missing)}: give them in the crossing metadata")

    # ---------------------------------------------------------------- access
    def channel_index(self, name: str) -> int:
        try:
            return self.channel_names.index(name)
        except ValueError:
            raise ParameterError(
                f"no channel named {name!r}; this crossing has {', '.join(self.channel_names)}"
            ) from None

    def channel(self, name: str) -> Channel:
        return self.channels[self.channel_index(name)]

    def samples(self, name: str) -> np.ndarray:
        """Samples of channel ``name`` (read-only view), in its SI units."""
        return self.data[:, self.channel_index(name)]

    def find_channels(self, *, body: str | None = None, index: int | None = None,
                      quantity: str | None = None) -> tuple:
        """Channels matching all given attributes."""
        return tuple(
            c for c in self.channels
            if (body is None or c.body == body)
            and (index is None or c.index == index)
            and (quantity is None or c.quantity == quantity)
        )

    def select(self, names: Iterable[str]) -> "Crossing":
        """A crossing with only the named channels, in the given order."""
        names = list(names)
        cols = [self.channel_index(n) for n in names]
        return self.replace(
            data=self.data[:, cols],
            channels=tuple(self.channels[i] for i in cols),
            note=f"selected channels {', '.join(names)}",
        )

    def replace(self, *, note: str | None = None, **changes) -> "Crossing":
        """A copy with some fields changed; ``note`` is appended to the history."""
        if note is not None:
            changes["history"] = tuple(changes.get("history", self.history)) + (note,)
        return dataclasses.replace(self, **changes)

    def metadata(self) -> dict:
        """Run metadata as a JSON-ready dict (no samples, no channels)."""
        return {
            "fs_hz": self.fs_hz,
            "t0_s": self.t0_s,
            "speed_kmh": self.speed_kmh,
            "entry_time_s": self.entry_time_s,
            "span_m": self.span_m,
            "direction": self.direction,
            "train": None if self.train is None else self.train.to_dict(),
            "history": list(self.history),
            "extra": dict(self.extra),
        }

    def equals(self, other: "Crossing", *, rtol: float = 0.0, atol: float = 0.0) -> bool:
        """True if samples (within tolerance), channels and metadata agree."""
        if not isinstance(other, Crossing) or self.data.shape != other.data.shape:
            return False
        if self.channels != other.channels:
            return False
        a, b = self.metadata(), other.metadata()
        ta, tb = a.pop("train"), b.pop("train")
        if a != b or (ta is None) != (tb is None):
            return False
        if ta is not None and ta != tb:
            return False
        return bool(np.allclose(self.data, other.data, rtol=rtol, atol=atol)) if (rtol or atol) \
            else bool(np.array_equal(self.data, other.data))

    def __repr__(self) -> str:
        parts = [f"{self.n_samples} samples at {self.fs_hz:g} Hz", f"{len(self.channels)} channels"]
        if self.speed_kmh is not None:
            parts.append(f"{self.speed_kmh:g} km/h")
        if self.span_m is not None:
            parts.append(f"span {self.span_m:g} m")
        return f"Crossing({', '.join(parts)})"

