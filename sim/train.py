"""The simulator's trains: the multibody model of :mod:`ishm.vehicle` and what only the simulator adds.

:class:`Train` is :class:`ishm.vehicle.TrainModel` (bodies, wheelsets, suspensions, their
matrices; positions in m behind the train's front end, displacements positive downwards) with
the simulator's own parts: copies whose bodies scatter about the nominal design
(:meth:`Train.with_scatter`), copies carrying a payload (:meth:`Train.with_payload`) and the rigid-track body frequencies that bound the solver's time
step (:meth:`Train.rigid_track_frequencies_hz`).  Trains come from TOML files (format in the
README and in ``ishm/data/trains/*.toml``, read by :mod:`ishm.trains`) or from the builders
:func:`moving_forces` and :func:`quarter_car`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ishm.errors import ParameterError
from ishm.messages import plain
from ishm.trains import TRAIN_PRESETS
from ishm.vehicle import GRAVITY_M_S2, Body, Spring, TrainModel, VehicleMatrices, Wheelset

__all__ = [
    "Body", "Wheelset", "Spring", "Train", "VehicleMatrices", "GRAVITY_M_S2",
    "load_train", "train_preset", "train_from", "train_from_dict", "TRAIN_PRESETS", "moving_forces", "quarter_car",
]


@dataclass(frozen=True)
class Train(TrainModel):
    """A train the simulator runs: :class:`ishm.vehicle.TrainModel` with scattered copies and the
    solver's frequency bound."""

    def with_scatter(self, relative_std: float, seed=None) -> "Train":
        """Copy whose body masses, inertias and suspension constants vary randomly.

        Each body mass and pitch inertia and each spring's stiffness and damping
        is multiplied by an independent factor 1 + ``relative_std``·N(0, 1)
        (seeded), as the bogies of one real train differ by a few per cent.
        The copy keeps :attr:`spec`, the nominal design that the varied train was built to.
        """
        if not (0 <= relative_std <= 0.2):
            raise ParameterError(f"relative_std={plain(relative_std)} must be in [0, 0.2] (0.03 means 3 %)")
        rng = np.random.default_rng(seed)

        def f():
            return 1.0 + relative_std * rng.standard_normal()

        bodies = tuple(
            dataclasses.replace(b, mass_kg=b.mass_kg * f(),
                                pitch_inertia_kg_m2=None if b.pitch_inertia_kg_m2 is None
                                else b.pitch_inertia_kg_m2 * f())
            for b in self.bodies)
        springs = tuple(dataclasses.replace(s, stiffness_n_m=s.stiffness_n_m * f(),
                                            damping_ns_m=s.damping_ns_m * f()) for s in self.springs)
        return dataclasses.replace(self, bodies=bodies, springs=springs,
                                   name=self.name, _cache={})

    def with_payload(self, payload_kg) -> "Train":
        """Copy with a mass added to each car body, kg.

        ``payload_kg`` holds one mass >= 0 kg per car body (kind ``"carbody"``),
        in the order of :attr:`bodies`.  The payload is spread like the body's
        own mass, so its pitch inertia grows in the same proportion,
        I·(m + Δm)/m.  The copy keeps :attr:`spec`, the nominal design.
        """
        cars = [i for i, b in enumerate(self.bodies) if b.kind == "carbody"]
        load = np.atleast_1d(np.asarray(payload_kg, dtype=float))
        if load.ndim != 1 or load.size != len(cars) or not np.all(np.isfinite(load) & (load >= 0)):
            raise ParameterError(f"payload_kg must be {len(cars)} finite masses >= 0 kg, one per car body of "
                                 f"{self.name}; got {load.size}")
        bodies = list(self.bodies)
        for i, extra in zip(cars, load):
            b = bodies[i]
            grow = (b.mass_kg + extra) / b.mass_kg
            bodies[i] = dataclasses.replace(b, mass_kg=b.mass_kg + float(extra),
                                            pitch_inertia_kg_m2=None if b.pitch_inertia_kg_m2 is None
                                            else b.pitch_inertia_kg_m2 * grow)
        return dataclasses.replace(self, bodies=tuple(bodies), name=self.name, _cache={})

    def rigid_track_frequencies_hz(self) -> np.ndarray:
        """Undamped natural frequencies of the bodies with all wheelsets held fixed, Hz."""
        m = self.matrices()
        N = m.n_body_dofs
        if N == 0:
            return np.zeros(0)
        from scipy.linalg import eigh

        w2 = eigh(m.stiffness[:N, :N], m.mass[:N, :N], eigvals_only=True)
        return np.sqrt(np.clip(w2, 0, None)) / (2 * np.pi)


# ====================================================================== builders
def moving_forces(axle_distances_m, loads_n, *, name: str = "moving-forces",
                  bogie_spacing_m: float | None = None) -> Train:
    """A train of constant moving forces (massless axles), ``loads_n`` in N."""
    x = np.atleast_1d(np.asarray(axle_distances_m, dtype=float))
    p = np.broadcast_to(np.asarray(loads_n, dtype=float), x.shape)
    if x.size == 0 or np.any(np.diff(x) < 0) or x[0] < 0:
        raise ParameterError("axle_distances_m must be non-negative and non-decreasing")
    ws = [Wheelset(f"w{j + 1}", j + 1, float(xj), 0.0, None, float(pj)) for j, (xj, pj) in enumerate(zip(x, p))]
    return Train(name, (), ws, (), length_m=float(x[-1] + x[0]), bogie_spacing_m=bogie_spacing_m,
                 description="constant moving forces")


def quarter_car(mass_kg: float, stiffness_n_m: float, damping_ns_m: float = 0.0,
                wheelset_mass_kg: float = 0.0, *, name: str = "quarter-car") -> Train:
    """A single sprung mass on one wheelset (bounce only)."""
    body = Body("m1", "mass", 1, 0.0, float(mass_kg), None, (("centre", 0.0),))
    ws = Wheelset("w1", 1, 0.0, float(wheelset_mass_kg), None, 0.0)
    spring = Spring("m1", 0.0, "w1", 0.0, float(stiffness_n_m), float(damping_ns_m), "primary")
    return Train(name, (body,), (ws,), (spring,), length_m=0.0, description="quarter car")


# ====================================================================== train files
def train_from_dict(spec: dict, *, source: str = "<train>") -> Train:
    """Build a :class:`Train` from the TOML schema (see README, 'Train files')."""
    return Train.from_description(spec, source=source)


def load_train(path) -> Train:
    """Read a train TOML file (schema in the README, 'Train files')."""
    return Train.from_file(path)


def train_preset(name: str) -> Train:
    """A train shipped with the package: one of :data:`TRAIN_PRESETS`."""
    return Train.preset(name)


def train_from(train) -> Train:
    """``train`` itself if it is a :class:`Train`, else the same train as a :class:`Train`: from another
    :class:`ishm.vehicle.TrainModel`, a train description (a mapping in the train-file schema), the
    train TOML file it names (a ``.toml`` path or any existing file) or the preset of that name
    (:meth:`ishm.vehicle.TrainModel.of`)."""
    return Train.of(train)
