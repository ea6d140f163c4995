"""The ``.npz`` file of a speed–frequency map: its arrays plus a JSON string ``parameters``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ishm.errors import ParameterError
from ishm.io.atomic import atomic_write
from ishm.messages import plain

#: Version of the ``to_npz`` / ``from_npz`` layout.
FORMAT_VERSION = 1
_NPZ_ARRAYS = ("speeds_kmh", "frequencies_hz", "amplitude", "scale", "n_averaged")


def _write_npz(fmap, path) -> Path:
    """Write ``fmap`` (a :class:`ishm.maps.SpeedFrequencyMap`) to ``path``; see its ``to_npz``."""
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    arrays = {name: np.asarray(getattr(fmap, name)) for name in _NPZ_ARRAYS}
    try:
        with atomic_write(path) as fh:
            np.savez(fh, parameters=np.array(json.dumps(fmap.parameters())), **arrays)
    except OSError as exc:
        raise ParameterError(f"cannot write speed-frequency map {path}: {exc.strerror or exc}") from None
    return path


def _read_npz(cls, path):
    """Read a map written by :func:`_write_npz` as an instance of ``cls``; see ``SpeedFrequencyMap.from_npz``."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in ("parameters",) + _NPZ_ARRAYS if k not in z.files]
            if missing:
                raise ParameterError(f"{path}: not a speed-frequency map (missing {', '.join(missing)})")
            params = json.loads(str(z["parameters"]))
            arrays = {k: np.array(z[k]) for k in _NPZ_ARRAYS}
    except (OSError, ValueError) as exc:
        if isinstance(exc, ParameterError):
            raise
        raise ParameterError(f"cannot read speed-frequency map {path}: {exc}") from None
    version = params.pop("format_version", None)
    if version != FORMAT_VERSION:
        raise ParameterError(
            f"{path}: speed-frequency map format_version={plain(version)}; this ishm reads version {FORMAT_VERSION}"
        )
    try:
        return cls(**arrays, **params)
    except TypeError as exc:
        raise ParameterError(f"{path}: not a speed-frequency map of format_version {FORMAT_VERSION} ({exc})") from None
