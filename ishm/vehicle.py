"""A train's multibody model: bodies, suspensions and wheelsets, and its matrices.

A :class:`TrainModel` is a set of rigid bodies (car bodies, bogie frames, sprung
masses) with bounce and, where a pitch inertia is given, pitch; wheelsets with
vertical motion only; and linear spring–dampers joining them.  Longitudinal
positions ``x_m`` are measured backwards from the train's front end (the end
that leads in the ``forward`` direction), in m.  Vertical displacements are
positive downwards; pitch θ is positive when the rear goes down, so a point at
``x_m`` on a body centred at ``xc`` moves by ``z + (x_m - xc)·θ``.

The model is built from a train description (the train-file schema; files and
presets are read by :mod:`ishm.trains`) and gives the mass, damping and
stiffness matrices over [body DOFs; wheelset DOFs] (:meth:`TrainModel.matrices`)
from which the analysis takes the train's apparent mass and its bogies'
transmissibility (:mod:`ishm.loading`).  The simulator (:mod:`sim.train`)
integrates the same model and adds what only it needs (scattered parameters,
moving forces, the solver's step bound).

Masses in kg, lengths in m, stiffness in N/m, damping in N·s/m, frequencies in Hz.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ishm.crossing import TrainGeometry
from ishm.errors import ParameterError
from ishm.messages import plain
from ishm.trains import axle_layout, load_train_spec, train_spec

__all__ = ["Body", "Wheelset", "Spring", "TrainModel", "VehicleMatrices", "GRAVITY_M_S2"]

#: Gravitational acceleration of the model's static load, m/s².
GRAVITY_M_S2 = 9.81


@dataclass(frozen=True)
class Body:
    """A rigid body: bounce, and pitch if ``pitch_inertia_kg_m2`` is given."""

    name: str
    kind: str                       # "carbody", "bogie" or "mass"
    index: int
    x_m: float                      # centre, m behind the train's front end
    mass_kg: float
    pitch_inertia_kg_m2: float | None = None
    sensors: tuple = ()             # ((label, offset_m behind the centre), ...)

    @property
    def has_pitch(self) -> bool:
        return self.pitch_inertia_kg_m2 is not None and self.pitch_inertia_kg_m2 > 0


@dataclass(frozen=True)
class Wheelset:
    """A wheelset in rigid contact with the rail (vertical motion only)."""

    name: str
    index: int
    x_m: float
    mass_kg: float
    bogie: int | None = None        # label of the bogie it belongs to
    load_n: float = 0.0             # constant extra downward force, N


@dataclass(frozen=True)
class Spring:
    """Linear spring–damper between a point of ``upper`` and a point of ``lower``."""

    upper: str
    upper_x_m: float
    lower: str
    lower_x_m: float
    stiffness_n_m: float
    damping_ns_m: float
    kind: str = "primary"


@dataclass(frozen=True)
class VehicleMatrices:
    """Mass, damping, stiffness and gravity load over [body DOFs u; wheelset DOFs w]."""

    n_body_dofs: int
    n_wheelsets: int
    mass: np.ndarray          # (N+m, N+m), diagonal
    damping: np.ndarray       # (N+m, N+m)
    stiffness: np.ndarray     # (N+m, N+m)
    load_n: np.ndarray        # (N+m,) gravity and applied loads, N (downward positive)
    dof_names: tuple
    body_dofs: dict           # body name -> (bounce index, pitch index or None)

    def point_row(self, body: Body, offset_m: float) -> np.ndarray:
        """Row mapping body DOFs u to the vertical motion of a point ``offset_m`` behind its centre."""
        row = np.zeros(self.n_body_dofs)
        zi, pi = self.body_dofs[body.name]
        row[zi] = 1.0
        if pi is not None:
            row[pi] = offset_m
        return row


@dataclass(frozen=True)
class TrainModel:
    """A train's multibody model: bodies, wheelsets and suspensions (see module docstring).

    Build one from a train description with :meth:`from_description`, :meth:`from_file`,
    :meth:`preset` or :meth:`of`; each returns an instance of the class it is called on, so a
    subclass (the simulator's :class:`sim.Train`) gets its own kind.
    """

    name: str
    bodies: tuple
    wheelsets: tuple
    springs: tuple = ()
    length_m: float | None = None
    bogie_spacing_m: float | None = None
    description: str = ""
    reversed: bool = False
    #: The train-file description the train was built from (:meth:`from_description`), or None.  It is the
    #: nominal design: a copy with scattered parameters keeps it, and :meth:`geometry` passes it on to the
    #: crossings.
    spec: dict | None = field(default=None, repr=False, compare=False)
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "bodies", tuple(self.bodies))
        ws = tuple(sorted(self.wheelsets, key=lambda w: w.x_m))
        object.__setattr__(self, "wheelsets", ws)
        object.__setattr__(self, "springs", tuple(self.springs))
        if not ws:
            raise ParameterError(f"train {self.name!r} has no wheelsets/axles")
        names = [b.name for b in self.bodies] + [w.name for w in ws]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ParameterError(f"train {self.name!r}: duplicate body/wheelset names {sorted(dup)}")
        known = set(names)
        for s in self.springs:
            for end in (s.upper, s.lower):
                if end not in known:
                    raise ParameterError(f"train {self.name!r}: a suspension refers to unknown body {end!r}")
            if s.stiffness_n_m < 0 or s.damping_ns_m < 0:
                raise ParameterError(f"train {self.name!r}: suspension stiffness and damping must be >= 0")
        for b in self.bodies:
            if not b.mass_kg > 0:
                raise ParameterError(f"train {self.name!r}: body {b.name} mass_kg={plain(b.mass_kg)} must be > 0")
        for w in ws:
            if w.mass_kg < 0:
                raise ParameterError(f"train {self.name!r}: wheelset {w.name} mass_kg={plain(w.mass_kg)} must be >= 0")
        if self.length_m is None:
            xs = [w.x_m for w in ws]
            object.__setattr__(self, "length_m", float(max(xs) + min(xs)))

    # ---------------------------------------------------------- geometry
    def body(self, name: str) -> Body:
        for b in self.bodies:
            if b.name == name:
                return b
        raise ParameterError(f"train {self.name!r} has no body {name!r}")

    @property
    def bogies(self) -> tuple:
        return tuple(b for b in self.bodies if b.kind == "bogie")

    @property
    def carbodies(self) -> tuple:
        return tuple(b for b in self.bodies if b.kind == "carbody")

    @property
    def axle_x_m(self) -> np.ndarray:
        """Axle positions behind the front end, m, in arrival order."""
        return np.array([w.x_m for w in self.wheelsets])

    def geometry(self) -> TrainGeometry:
        """Axle layout in arrival order, as stored in a crossing, with the train's nominal description
        (:attr:`spec`) as its ``model``."""
        x = self.axle_x_m
        return TrainGeometry(
            axle_distances_m=x - x[0],
            axle_bogies=tuple(w.bogie for w in self.wheelsets),
            bogie_spacing_m=self.bogie_spacing_m,
            name=self.name + (" (reversed)" if self.reversed else ""),
            model=self.spec,
        )

    def reverse(self) -> "TrainModel":
        """The same train running the other way round (last bogie leads)."""
        L = self.length_m

        def flip_body(b: Body) -> Body:
            return dataclasses.replace(b, x_m=L - b.x_m, sensors=tuple((lab, -off) for lab, off in b.sensors))

        return dataclasses.replace(
            self,
            bodies=tuple(flip_body(b) for b in self.bodies),
            wheelsets=tuple(dataclasses.replace(w, x_m=L - w.x_m) for w in self.wheelsets),
            springs=tuple(dataclasses.replace(s, upper_x_m=L - s.upper_x_m, lower_x_m=L - s.lower_x_m)
                          for s in self.springs),
            reversed=not self.reversed,
            _cache={},
        )

    # ---------------------------------------------------------- builders
    @classmethod
    def from_description(cls, spec: dict, *, source: str = "<train>"):
        """The model of the train description ``spec`` (a mapping in the train-file schema, see README,
        'Train files'); ``source`` names it in error messages."""
        return cls(**_model_fields(spec, source))

    @classmethod
    def from_file(cls, path):
        """The model of a train TOML file (schema in the README, 'Train files')."""
        spec, source = load_train_spec(path)
        return cls.from_description(spec, source=source)

    @classmethod
    def preset(cls, name: str):
        """The model of a train shipped with the package: one of :data:`ishm.trains.TRAIN_PRESETS`."""
        spec, source = train_spec(name)
        return cls.from_description(spec, source=source)

    @classmethod
    def of(cls, train):
        """The model of ``train``: itself if it is an instance of this class; the same train as this class
        if it is another :class:`TrainModel`; built from it if it is a train description (a mapping in the
        train-file schema, as a crossing's ``train.model`` carries it); else the train TOML file it names (a
        ``.toml`` path or any existing file) or the preset of that name."""
        if isinstance(train, cls):
            return train
        if isinstance(train, TrainModel):
            return cls(**{f.name: getattr(train, f.name) for f in dataclasses.fields(train) if f.name != "_cache"})
        if isinstance(train, Mapping):
            return cls.from_description(dict(train),
                                        source=f"train description {train.get('name', '')!s}".rstrip())
        path = Path(str(train))
        return cls.from_file(path) if path.suffix.lower() == ".toml" or path.exists() else cls.preset(str(train))

    # ---------------------------------------------------------- dynamics
    def matrices(self) -> VehicleMatrices:
        """Assemble M, C, K and the gravity load (cached)."""
        if "matrices" in self._cache:
            return self._cache["matrices"]
        body_dofs = {}
        names = []
        for b in self.bodies:
            zi = len(names)
            names.append(f"{b.name}.bounce")
            pi = None
            if b.has_pitch:
                pi = len(names)
                names.append(f"{b.name}.pitch")
            body_dofs[b.name] = (zi, pi)
        N = len(names)
        ws_index = {w.name: N + j for j, w in enumerate(self.wheelsets)}
        names += [f"{w.name}.bounce" for w in self.wheelsets]
        n = len(names)
        M = np.zeros((n, n))
        F = np.zeros(n)
        for b in self.bodies:
            zi, pi = body_dofs[b.name]
            M[zi, zi] = b.mass_kg
            F[zi] = b.mass_kg * GRAVITY_M_S2
            if pi is not None:
                M[pi, pi] = b.pitch_inertia_kg_m2
        for w in self.wheelsets:
            j = ws_index[w.name]
            M[j, j] = w.mass_kg
            F[j] = w.mass_kg * GRAVITY_M_S2 + w.load_n
        bodies = {b.name: b for b in self.bodies}

        def point(name, x):
            a = np.zeros(n)
            if name in ws_index:
                a[ws_index[name]] = 1.0
            else:
                zi, pi = body_dofs[name]
                a[zi] = 1.0
                if pi is not None:
                    a[pi] = x - bodies[name].x_m
            return a

        K = np.zeros((n, n))
        C = np.zeros((n, n))
        for s in self.springs:
            d = point(s.upper, s.upper_x_m) - point(s.lower, s.lower_x_m)
            K += s.stiffness_n_m * np.outer(d, d)
            C += s.damping_ns_m * np.outer(d, d)
        mats = VehicleMatrices(N, len(self.wheelsets), M, C, K, F, tuple(names), body_dofs)
        if N:
            try:
                np.linalg.cholesky(K[:N, :N])
            except np.linalg.LinAlgError:
                raise ParameterError(
                    f"train {self.name!r}: the suspension does not hold every body "
                    "(body stiffness matrix is singular); check the springs"
                ) from None
        self._cache["matrices"] = mats
        return mats

    def nominal_frequencies_hz(self) -> dict:
        """Rough body frequencies of Reiterer et al. (2023) Eqs. 9–10, Hz.

        Bogie: (1/2π)·√(Σk_p / m_b); car body: (1/2π)·√(Σk_s / m_c), summing the
        springs below each body (2 k_p for a two-axle bogie, 2 k_s for a car body
        on two ends).  For a Jacobs bogie only its own primary springs count.
        """
        out = {}
        for b in self.bodies:
            k = sum(s.stiffness_n_m for s in self.springs if s.upper == b.name)
            if k > 0:
                out[b.name] = float(np.sqrt(k / b.mass_kg) / (2 * np.pi))
        return out

    def to_dict(self) -> dict:
        return {"name": self.name, "n_bodies": len(self.bodies), "n_wheelsets": len(self.wheelsets),
                "length_m": self.length_m, "bogie_spacing_m": self.bogie_spacing_m,
                "reversed": self.reversed, "mass_kg": self.mass_kg}

    @property
    def mass_kg(self) -> float:
        return float(sum(b.mass_kg for b in self.bodies) + sum(w.mass_kg for w in self.wheelsets))


_BOGIE_KEYS = {"index", "x_m", "wheelbase_m", "mass_kg", "pitch_inertia_kg_m2", "wheelset_mass_kg",
               "primary_stiffness_n_m", "primary_damping_ns_m", "sensor_offset_m"}
_CAR_KEYS = {"index", "bogies", "x_m", "mass_kg", "pitch_inertia_kg_m2", "secondary_stiffness_n_m",
             "secondary_damping_ns_m", "sensor_inset_m"}
_AXLE_KEYS = {"x_m", "load_n", "mass_kg"}
_SPRUNG_KEYS = {"index", "x_m", "mass_kg", "stiffness_n_m", "damping_ns_m", "wheelset_mass_kg"}
_TOP_KEYS = {"name", "description", "length_m", "bogie_spacing_m", "defaults", "bogies", "carbodies",
             "axles", "sprung_masses"}


def _merged(entry: dict, defaults: dict, allowed: set, what: str, source: str) -> dict:
    bad = (set(entry) | set(defaults)) - allowed
    if bad:
        raise ParameterError(f"{source}: unknown {what} key(s) {sorted(bad)}; valid keys are {sorted(allowed)}")
    out = dict(defaults)
    out.update(entry)
    return out


def _need(d: dict, key: str, what: str, source: str) -> float:
    if key not in d:
        raise ParameterError(f"{source}: {what} needs '{key}'")
    v = d[key]
    if not isinstance(v, (int, float)) or not np.isfinite(v):
        raise ParameterError(f"{source}: {what} '{key}' = {plain(v)} must be a number")
    return float(v)


def _model_fields(spec: dict, source: str) -> dict:
    """The constructor arguments of :class:`TrainModel` for the train description ``spec`` (the
    train-file schema, see README, 'Train files'); ``source`` labels it in messages."""
    bad = set(spec) - _TOP_KEYS
    if bad:
        raise ParameterError(f"{source}: unknown key(s) {sorted(bad)}; valid keys are {sorted(_TOP_KEYS)}")
    defaults = spec.get("defaults", {})
    bd, cd = defaults.get("bogie", {}), defaults.get("carbody", {})
    bodies, springs = [], []
    bogie_x = {}
    for entry in spec.get("bogies", []):
        e = _merged(entry, bd, _BOGIE_KEYS, "bogie", source)
        idx = int(_need(e, "index", "a bogie", source))
        what = f"bogie {idx}"
        x = _need(e, "x_m", what, source)
        half = 0.5 * _need(e, "wheelbase_m", what, source)
        off = float(e.get("sensor_offset_m", half))
        bodies.append(Body(f"b{idx}", "bogie", idx, x, _need(e, "mass_kg", what, source),
                           _need(e, "pitch_inertia_kg_m2", what, source),
                           (("front", -off), ("rear", off))))
        bogie_x[idx] = x
    for entry in spec.get("carbodies", []):
        e = _merged(entry, cd, _CAR_KEYS, "car body", source)
        idx = int(_need(e, "index", "a car body", source))
        what = f"car body {idx}"
        pair = e.get("bogies")
        if not (isinstance(pair, list) and len(pair) == 2 and all(p in bogie_x for p in pair)):
            raise ParameterError(f"{source}: {what} needs bogies = [front, rear] naming two defined bogies")
        xf, xr = sorted(bogie_x[p] for p in pair)
        xc = float(e.get("x_m", 0.5 * (xf + xr)))
        inset = float(e.get("sensor_inset_m", 0.0))
        bodies.append(Body(f"c{idx}", "carbody", idx, xc, _need(e, "mass_kg", what, source),
                           _need(e, "pitch_inertia_kg_m2", what, source),
                           (("front", xf + inset - xc), ("rear", xr - inset - xc))))
        k = _need(e, "secondary_stiffness_n_m", what, source)
        c = float(e.get("secondary_damping_ns_m", 0.0))
        for p in pair:
            springs.append(Spring(f"c{idx}", bogie_x[p], f"b{p}", bogie_x[p], k, c, "secondary"))
    for entry in spec.get("sprung_masses", []):
        e = _merged(entry, {}, _SPRUNG_KEYS, "sprung mass", source)
        idx = int(_need(e, "index", "a sprung mass", source))
        what = f"sprung mass {idx}"
        x = _need(e, "x_m", what, source)
        bodies.append(Body(f"m{idx}", "mass", idx, x, _need(e, "mass_kg", what, source), None,
                           (("centre", 0.0),)))
    for entry in spec.get("axles", []):
        _merged(entry, {}, _AXLE_KEYS, "axle", source)
    # wheelsets where ishm's layout puts them, each hung from its body by its spring
    ws_objs = []
    for j, a in enumerate(axle_layout(spec, source)):
        e, owner = a["entry"], a["owner"]
        if owner is None:
            ws_objs.append(Wheelset(f"w{j + 1}", j + 1, a["x_m"], float(e.get("mass_kg", 0.0)), None,
                                    float(e.get("load_n", 0.0))))
            continue
        what = f"{'bogie' if owner[0] == 'b' else 'sprung mass'} {owner[1:]}"
        mass_key, k_key, c_key = (("wheelset_mass_kg", "primary_stiffness_n_m", "primary_damping_ns_m")
                                  if owner[0] == "b" else ("wheelset_mass_kg", "stiffness_n_m", "damping_ns_m"))
        mass = _need(e, mass_key, what, source) if owner[0] == "b" else float(e.get(mass_key, 0.0))
        ws = Wheelset(f"w{j + 1}", j + 1, a["x_m"], mass, a["bogie"], 0.0)
        ws_objs.append(ws)
        springs.append(Spring(owner, a["x_m"], ws.name, a["x_m"], _need(e, k_key, what, source),
                              float(e.get(c_key, 0.0)), "primary"))
    name = str(spec.get("name", Path(source).stem))
    return dict(name=name, bodies=tuple(bodies), wheelsets=tuple(ws_objs), springs=tuple(springs),
                length_m=spec.get("length_m"), bogie_spacing_m=spec.get("bogie_spacing_m"),
                description=str(spec.get("description", "")), spec={"name": name, **spec})
