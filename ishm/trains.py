"""Train descriptions (TOML) and their axle geometry.

Train files describe bogies, car bodies, sprung masses and axles (schema in
the README, "Train files"); the presets ship in ``ishm/data/trains``.  This
module reads them (:func:`train_spec`, :func:`load_train_spec`) and tells where
the axles are and which bogie each belongs to (:func:`axle_layout`,
:func:`train_geometry`); the multibody model built from the same description and
the same layout is :class:`ishm.vehicle.TrainModel`.
"""

from __future__ import annotations

import sys
from importlib import resources
from pathlib import Path

import numpy as np

from ishm.crossing import TrainGeometry
from ishm.errors import ParameterError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["TRAIN_PRESETS", "train_spec", "load_train_spec", "axle_layout", "train_geometry"]


def _preset_names() -> tuple:
    folder = resources.files("ishm") / "data" / "trains"
    return tuple(sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml")))


#: Names of the train presets shipped with the package.
TRAIN_PRESETS = _preset_names()


def train_spec(name: str) -> tuple:
    """The parsed TOML of preset ``name`` and a label for messages."""
    if name not in TRAIN_PRESETS:
        raise ParameterError(
            f"unknown train preset {name!r}; choose one of {', '.join(TRAIN_PRESETS)} or give a train TOML file"
        )
    text = (resources.files("ishm") / "data" / "trains" / f"{name}.toml").read_text(encoding="utf-8")
    return tomllib.loads(text), f"preset {name}"


def load_train_spec(path) -> tuple:
    """The parsed TOML of a train file and its path as a label."""
    path = Path(path)
    if path.is_dir():
        raise ParameterError(f"{path} is a directory; give a train TOML file")
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ParameterError(f"train file {path} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"cannot read train file {path}: {exc}") from None
    try:
        return tomllib.loads(text), str(path)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"train file {path} is not valid TOML: {exc}") from None


def _number(d: dict, key: str, what: str, source: str) -> float:
    if key not in d:
        raise ParameterError(f"{source}: {what} needs '{key}'")
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
        raise ParameterError(f"{source}: {what} '{key}' = {v!r} must be a number")
    return float(v)


def axle_layout(spec: dict, source: str = "<train>") -> list:
    """Axles of a train description, sorted front to rear.

    Returns a list of dicts ``{"x_m", "bogie", "owner", "entry"}``: position
    behind the train's front end (m), bogie label (or None), the name of the
    body it hangs from (``b<i>``, ``m<i>``, or None for a plain axle) and the
    TOML entry (merged with its defaults) that defines it.
    """
    bogie_defaults = spec.get("defaults", {}).get("bogie", {})
    axles = []
    for entry in spec.get("bogies", []):
        e = dict(bogie_defaults)
        e.update(entry)
        idx = int(_number(e, "index", "a bogie", source))
        x = _number(e, "x_m", f"bogie {idx}", source)
        half = 0.5 * _number(e, "wheelbase_m", f"bogie {idx}", source)
        for xw in (x - half, x + half):
            axles.append({"x_m": xw, "bogie": idx, "owner": f"b{idx}", "entry": e})
    for entry in spec.get("sprung_masses", []):
        idx = int(_number(entry, "index", "a sprung mass", source))
        axles.append({"x_m": _number(entry, "x_m", f"sprung mass {idx}", source), "bogie": None,
                      "owner": f"m{idx}", "entry": entry})
    for entry in spec.get("axles", []):
        axles.append({"x_m": _number(entry, "x_m", "an axle", source), "bogie": None, "owner": None,
                      "entry": entry})
    if not axles:
        raise ParameterError(f"{source}: the train defines no bogies, sprung masses or axles")
    axles.sort(key=lambda a: a["x_m"])
    return axles


def train_geometry(train: str, *, direction: str = "forward") -> TrainGeometry:
    """Axle geometry of a preset name or train TOML file, in arrival order for ``direction``; it carries
    the train's description as its ``model`` (the unloaded estimate weighs the train with it)."""
    if direction not in ("forward", "reverse"):
        raise ParameterError(f"direction={direction!r} must be 'forward' or 'reverse'")
    spec, source = load_train_spec(train) if Path(str(train)).suffix.lower() == ".toml" else train_spec(train)
    axles = axle_layout(spec, source)
    x = np.array([a["x_m"] for a in axles])
    bogies = [a["bogie"] for a in axles]
    name = str(spec.get("name", Path(source).stem))
    model = {"name": name, **spec}                    # named as the train is, even where the file says not
    if direction == "reverse":
        length = float(spec.get("length_m", x.max() + x.min()))
        x = (length - x)[::-1]
        bogies = bogies[::-1]
        name += " (reversed)"
    return TrainGeometry(axle_distances_m=x - x[0], axle_bogies=tuple(bogies),
                         bogie_spacing_m=spec.get("bogie_spacing_m"), name=name, model=model)
