"""The masses of the unloaded estimate: what carries the train's mass, and the bridge's.

One type, :class:`Masses`, for the four cases: no unloaded estimate (:data:`NONE`), the
unsprung mass per axle with the bridge's mass per length (:data:`UNSPRUNG`), the train's model
with the bridge's mass per length (:data:`TRAIN_MODEL`), and the train's model with the bridge
to be weighed from its fitted response (:data:`WEIGH`).

A campaign of several trains (a mixed fleet) carries each run's own train: the models are then
one per crossing, and every mass of the unloaded estimate is that run's train's.
"""

from __future__ import annotations

import json
import numbers
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ishm.errors import IshmError, ParameterError
from ishm.identification.spectra import bogie_channels
from ishm.messages import plain

__all__ = ["Masses", "resolve_masses", "crossings_model", "crossings_models", "train_name", "passage",
           "over_modal_mass",
           "NONE", "UNSPRUNG", "TRAIN_MODEL", "WEIGH", "FROM_CROSSINGS"]

#: ``identify(train_model=FROM_CROSSINGS)`` (the default): the train's model from the crossings' metadata.
FROM_CROSSINGS = "from-crossings"
#: The kinds of :class:`Masses`.
NONE, UNSPRUNG, TRAIN_MODEL, WEIGH = "none", "unsprung mass per axle", "train model", "weigh from response"


@dataclass(frozen=True)
class Masses:
    """The masses of the unloaded estimate.

    Attributes
    ----------
    kind : str
        :data:`NONE`, :data:`UNSPRUNG`, :data:`TRAIN_MODEL` or :data:`WEIGH`.
    axle_mass : float, list or None
        :data:`UNSPRUNG`: the unsprung mass per axle, kg.  :data:`TRAIN_MODEL`, :data:`WEIGH`: per
        crossing, a function of frequency (Hz) giving the axles' apparent mass matrix (kg).
    bridge_mass_kg_m : float or None
        The bridge's mass per length given, kg/m (None: none, or to be weighed).
    train : object, list or None
        The train's vehicle model (:func:`ishm.loading.vehicle_model`), for weighing; for a campaign of
        several trains, a list of the models, one per crossing (each run's own train).
    mass_model : str or None
        What carries the train's mass, as the result reports it ("wheelsets", "train model <name>",
        "train models <name> (<n> runs), <name> (<n> runs)" for several trains).
    mass_uncertainty : float
        The user's relative standard uncertainty of the masses' ratio (1σ).
    no_model_why : str or None
        Why the crossings' own train description gave no model (kind :data:`NONE`).
    """

    kind: str = NONE
    axle_mass: object = None
    bridge_mass_kg_m: float | None = None
    train: object = None
    mass_model: str | None = None
    mass_uncertainty: float = 0.0
    no_model_why: str | None = None

    def axle_mass_ratio(self, span_m: float):
        """Each axle's unsprung mass (or each crossing's axle mass matrix) over the first mode's modal
        mass μL/2: the moving-mass fit's ``axle_mass_ratio`` (a float) or ``axle_mass_matrices`` (a list)."""
        modal = self.bridge_mass_kg_m * span_m / 2.0
        if self.kind == TRAIN_MODEL:
            return over_modal_mass(self.axle_mass, modal)
        return self.axle_mass / (self.bridge_mass_kg_m * span_m / 2.0)

    def train_of_runs(self, used):
        """The train's model for the crossings ``used`` marks (booleans, one per crossing): the model,
        or for several trains the list of those crossings' own models, in order."""
        if isinstance(self.train, (list, tuple)):
            return [t for t, u in zip(self.train, used) if u]
        return self.train


def over_modal_mass(axle_mass, modal_kg: float) -> list:
    """Each crossing's axle mass function of frequency (kg) over the bridge's modal mass (kg): the moving-mass
    fit's ``axle_mass_matrices``."""
    return [lambda f, fun=fun: fun(f) / modal_kg for fun in axle_mass]


def resolve_masses(crossings: list, files, *, unsprung_mass_kg, bridge_mass_kg_m, train_model,
                   mass_uncertainty) -> Masses:
    """The :class:`Masses` that :func:`ishm.identification.identify`'s mass arguments describe.

    Raises ParameterError for an inconsistent or invalid combination (masses in kg, kg/m).
    """
    if not (isinstance(mass_uncertainty, numbers.Real) and not isinstance(mass_uncertainty, bool)
            and 0.0 <= mass_uncertainty < 1.0):
        raise ParameterError(f"mass_uncertainty={plain(mass_uncertainty)} must be a fraction in [0, 1) (0.1 = 10 %)")
    no_model_why, from_crossings = None, False
    if isinstance(train_model, str) and train_model == FROM_CROSSINGS:
        train_model, no_model_why = (None, None) if unsprung_mass_kg is not None else _crossings_trains(crossings)
        from_crossings = train_model is not None
    _check_combination(unsprung_mass_kg, bridge_mass_kg_m, train_model, mass_uncertainty, no_model_why)
    if bridge_mass_kg_m is not None:
        masses = []
        for name, value in ((("unsprung_mass_kg", unsprung_mass_kg),) if train_model is None else ()) + (
                ("bridge_mass_kg_m", bridge_mass_kg_m),):
            masses.append(_positive_mass(name, value))
        bridge_mass_kg_m = masses[-1]
        if train_model is None:
            unsprung_mass_kg = masses[0]
    if train_model is not None:
        if not from_crossings:
            train_model = _given_trains(crossings, files, train_model)
        model, axle_mass = _train_axle_masses(crossings, files, train_model)
        mass_model = _mass_model(model) + (" from the crossings" if from_crossings else "")
        return Masses(TRAIN_MODEL if bridge_mass_kg_m is not None else WEIGH, axle_mass, bridge_mass_kg_m, model,
                      mass_model, mass_uncertainty)
    if unsprung_mass_kg is not None:
        return Masses(UNSPRUNG, unsprung_mass_kg, bridge_mass_kg_m, None, "wheelsets", mass_uncertainty)
    return Masses(NONE, mass_uncertainty=mass_uncertainty, no_model_why=no_model_why)


def _check_combination(unsprung_mass_kg, bridge_mass_kg_m, train_model, mass_uncertainty, no_model_why) -> None:
    """Raise ParameterError unless the masses given make one unloaded estimate (or none)."""
    if mass_uncertainty and unsprung_mass_kg is None and train_model is None:
        raise ParameterError("mass_uncertainty is the uncertainty of the masses of the unloaded estimate: give the "
                             "masses too (the train's model, or the unsprung mass with the bridge's mass per length)"
                             + (f" ({no_model_why})" if no_model_why else ""))
    if unsprung_mass_kg is not None and train_model is not None:
        raise ParameterError("give the unsprung mass per axle or the train's model for the unloaded estimate, not both")
    if unsprung_mass_kg is None and train_model is None and bridge_mass_kg_m is not None:
        raise ParameterError("the bridge's mass per length (kg/m) is for the unloaded estimate: give the unsprung mass "
                             "per axle (kg) or the train's model with it"
                             + (f" ({no_model_why})" if no_model_why else ""))
    if unsprung_mass_kg is not None and bridge_mass_kg_m is None:
        raise ParameterError("the unloaded estimate with the unsprung mass per axle (kg) needs the bridge's mass per "
                             "length (kg/m) too; give both, or the train's model instead (the bridge is then weighed "
                             "from its response)")


def _positive_mass(name: str, value) -> float:
    """``value`` as a positive finite float, or ParameterError naming ``name``."""
    try:
        v = float(value) if not isinstance(value, bool) else float("nan")
    except (TypeError, ValueError):
        v = float("nan")
    if not (np.isfinite(v) and v > 0):
        raise ParameterError(f"{name}={plain(value)} must be a positive mass (kg, kg/m)")
    return v


def _crossings_trains(crossings) -> tuple:
    """The train's model the crossings describe: one model, or a list of them, one per crossing, where
    they describe different trains; or None with why not: ``(model or list, None)`` or ``(None, reason)``."""
    from ishm.loading import vehicle_model

    descriptions, why = crossings_models(crossings)
    if descriptions is None:
        return None, why
    built = {}
    keys = [json.dumps(d, sort_keys=True, default=str) for d in descriptions]
    for key, description in zip(keys, descriptions):
        if key not in built:
            try:
                built[key] = vehicle_model(description)
            except ParameterError as exc:       # e.g. a column map's train file that gives the geometry alone
                return None, f"the crossings' train description is no full model of the train ({exc})"
    models = [built[key] for key in keys]
    return (models[0] if len(built) == 1 else models), None


def _given_trains(crossings, files, train_model):
    """The model ``train_model`` names for every crossing or, a mapping from train name to model
    (:func:`train_name`), the list of each crossing's train's model.

    Raises ParameterError where one model is given for crossings of different trains, or the
    mapping gives no model for a crossing's train.
    """
    from ishm.loading import vehicle_model

    names = [train_name(c) for c in crossings]
    known = sorted({n for n in names if n is not None})
    if isinstance(train_model, Mapping) and train_model and all(k in known for k in train_model):
        by_name = {k: vehicle_model(v) for k, v in train_model.items()}
        models = []
        for i, name in enumerate(names):
            if name not in by_name:
                run = files[i] if files is not None else f"run {i + 1}"
                raise ParameterError(f"{run}: the train models given per train name ({', '.join(sorted(by_name))}) "
                                     f"have none for its train ({name or 'not named'}): give one for every train "
                                     "of the crossings")
            models.append(by_name[name])
        return models
    model = vehicle_model(train_model)
    if len(known) > 1:
        raise ParameterError(f"the train model {model.name!r} is one train, but the crossings describe different "
                             f"trains ({', '.join(known)}): leave the train model out to use each crossing's own "
                             "description, or give one model per train name (in Python, train_model={"
                             + ", ".join(f"{n!r}: ..." for n in known) + "})")
    return model


def _mass_model(model) -> str:
    """What carries the train's mass, as the result reports it: "train model <name>" for one model, "train
    models <name> (<n> runs), ..." for a list of them, one per crossing (with the number of distinct
    descriptions where runs of one name carry several)."""
    if not isinstance(model, list):
        return f"train model {model.name}"
    runs, distinct = {}, {}
    for m in model:
        runs[m.name] = runs.get(m.name, 0) + 1
        distinct.setdefault(m.name, set()).add(id(m))
    return "train models " + ", ".join(
        f"{name} ({n} run{'s' if n != 1 else ''}"
        + (f", {len(distinct[name])} descriptions)" if len(distinct[name]) > 1 else ")") for name, n in runs.items())


def _train_axle_masses(crossings: list, files, train_model) -> tuple:
    """The vehicle model (or the list of them, one per crossing) and, per crossing, its axles' apparent
    mass function (one per model and train layout)."""
    from ishm.loading import axle_apparent_mass, vehicle_model

    per_run = isinstance(train_model, list)
    model = [vehicle_model(t) for t in train_model] if per_run else vehicle_model(train_model)
    by_layout = {}
    axle_mass = []
    for i, c in enumerate(crossings):
        if c.train is None:
            name = files[i] if files is not None else f"run {i + 1}"
            raise ParameterError(f"{name}: no train geometry, so the train model's axles cannot be placed; give "
                                 "the train in its metadata or column map")
        own = model[i] if per_run else model
        key = (id(own), c.train.axle_distances_m.tobytes(), c.train.axle_bogies)
        if key not in by_layout:
            by_layout[key] = axle_apparent_mass(own, c.train)
        axle_mass.append(by_layout[key])
    return model, axle_mass


def train_name(crossing) -> str | None:
    """The name of a crossing's train: its description's (``TrainGeometry.model``) or else its geometry's,
    without the " (reversed)" of a train running the other way round; None when neither names it."""
    if crossing.train is None:
        return None
    name = (crossing.train.model or {}).get("name") or crossing.train.name
    if name is None:
        return None
    name = str(name)
    return name[:-len(" (reversed)")] if name.endswith(" (reversed)") else name


def crossings_models(crossings) -> tuple:
    """Each crossing's own train description (``TrainGeometry.model``), or None with why not:
    ``(list, None)`` or ``(None, reason)``."""
    models = [None if c.train is None else c.train.model for c in crossings]
    if not models or any(m is None for m in models):
        missing = sum(m is None for m in models)
        return None, ("the crossings do not describe their train" if missing == len(models) else
                      f"{missing} of {len(models)} crossings do not describe their train")
    return models, None


def crossings_model(crossings) -> tuple:
    """The train description every crossing's geometry carries (``TrainGeometry.model``), or None with
    why not (also where they describe different trains: :func:`crossings_models` gives each one's):
    ``(model, None)`` or ``(None, reason)``."""
    models, why = crossings_models(crossings)
    if models is None:
        return None, why
    first = json.dumps(models[0], sort_keys=True)
    if any(json.dumps(m, sort_keys=True) != first for m in models[1:]):
        names = sorted({str(m.get("name")) for m in models})
        return None, f"the crossings describe different trains ({', '.join(names)})"
    return models[0], None


def passage(crossings, axle_mass, bridge_mass_kg_m: float, f_hz: float) -> tuple:
    """Per crossing with an instrumented bogie, the added-mass ratio and the loaded frequency's spread
    over the passage (:func:`ishm.loading.added_mass_ratio`, :func:`ishm.loading.loaded_frequency_spread`)
    with the axles' mass ``axle_mass`` (kg per axle, or per crossing a function of frequency, Hz, taken
    at ``f_hz``) on a bridge of ``bridge_mass_kg_m`` (kg/m): two lists."""
    from ishm.loading import added_mass_ratio, loaded_frequency_spread

    ratios, spreads = [], []
    seen = {}                     # crossings of one layout, bogies, span and axle masses give the same pair
    for i, c in enumerate(crossings):
        firsts = []
        for b in bogie_channels(c):
            try:
                axles = c.train.axles_of_bogie(b)
            except IshmError:
                continue
            if axles.size:
                firsts.append(float(c.train.axle_distances_m[axles[0]]))
        if firsts:
            fun = axle_mass[i] if isinstance(axle_mass, list) else None
            key = (c.train.axle_distances_m.tobytes(), tuple(firsts), c.span_m, id(fun))
            if key not in seen:
                mass = fun(f_hz) if fun is not None else axle_mass
                geometry = (c.train.axle_distances_m, firsts, c.span_m, mass, bridge_mass_kg_m)
                seen[key] = (added_mass_ratio(*geometry), loaded_frequency_spread(*geometry))
            ratios.append(seen[key][0])
            spreads.append(seen[key][1])
    return ratios, spreads
