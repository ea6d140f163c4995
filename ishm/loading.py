"""From the loaded frequency the bogies see to the bridge's unloaded first frequency.

While a train is on the span, its wheelsets ride the deck in rigid contact and
add their mass to the bridge's first mode.  With the mode shape
φ(x) = sin(πx/L) and modal mass μL/2, the added modal mass of the axles at x_a
is Σ_a m_u·φ²(x_a); averaged over the passage it gives

    f_unloaded = f_loaded · sqrt(1 + r),   r = ⟨Σ_a m_u·φ²(x_a)⟩ / (μ·L/2).

The bogie frames and car bodies ride on suspensions and add what their
*apparent mass* at the frequency the loaded bridge vibrates at adds
(:func:`apparent_mass`): at
the wheelsets, the train's dynamic stiffness with its bodies condensed out,
over −ω², a matrix A(ω) over the axles, so that the added modal mass is
φᵀ·Re A(ω)·φ.  Below a bogie's bounce frequency its frame moves with the
wheelsets and adds about its mass; above, it stays behind and adds little or
a negative share; a car body far above its own frequency takes a small
negative share.  For a Shinkansen bogie (frame 3.3 t on 2.6 MN/m per axle,
6.3 Hz) the axle's apparent mass at 3-6 Hz is 2.6-2.8 t against its 2.0 t
wheelset; for the articulated train of reference 004 (bogie 4.7 Hz) it is
1.3-1.7 t against 1.8 t.  Given the train's model (a preset or train file),
the unloaded estimate uses A(ω); given only the unsprung mass per axle, it
uses m_u·I, the wheelsets alone.

Without the bridge's mass, the train's model weighs the bridge
(:func:`modal_mass_from_response`): the bridge fit drives the first mode by
unit forces on a unit modal mass and fits the vehicle's transmissibility
freely, so its fitted level at the estimate is the vehicle's own times
P/(M + m_a) (P the mean axle load, M the modal mass, m_a the train's added
modal mass: the moving-force fit is of the loaded mode); the train's model
gives the vehicle's own (:func:`bogie_transmissibility`) and m_a, hence M.  The
model's own error is shared by every run, so the weighed mass carries
:data:`WEIGHING_MODEL_STD` of model uncertainty besides its jackknife
(docs/history.md, "Weighing the bridge", has the benchmark that set it).  Where
the loaded fit refused, a moving-mass fit weighs the bridge from its own
level, P/M (``loaded=False``; :func:`ishm.identification.unloaded.self_weighed_moving_mass`).

The loaded frequency itself changes as axles come and go (on a 5 m span by
about 2 %, on a 50 m span by 0.2-0.3 %): a single fitted loaded frequency is
an average of it whose weights the fit does not state, so the spread of
sqrt(1 + r) over the passage (:func:`loaded_frequency_spread`) joins the
unloaded estimate's uncertainty.

The default method does better than this correction when the masses are given:
it fits the bridge model with the axles as moving masses
(:func:`ishm.bridgefit.fit_bridge` with ``axle_mass_ratio`` or
``axle_mass_matrices``), and uses the correction of its loaded answer, when it
gave one, as a second model of the same effect in its uncertainty.

Masses in kg, lengths in m, frequencies in Hz.
"""

from __future__ import annotations

import numpy as np

from ishm.errors import ParameterError
from ishm.vehicle import TrainModel

__all__ = ["added_mass_ratio", "apparent_mass", "axle_apparent_mass", "bogie_transmissibility",
           "loaded_frequency_spread", "modal_mass_from_response", "running_model", "unloaded_frequency",
           "vehicle_model"]

#: What the unloaded estimate assumes, for the JSON.
ASSUMES = ("the wheelsets' unsprung mass moves with the deck and the suspended masses add nothing; "
           "axle positions from the train geometry; the bridge's first mode sin(pi x/L) with modal mass mu L/2")
#: The same with the train's model given.
ASSUMES_MODEL = ("the wheelsets move with the deck and the train's bodies add their apparent mass at the "
                 "frequency (the real part of the train's dynamic stiffness at the wheelsets over -omega^2, "
                 "frozen positions); axle positions from the train geometry; the bridge's first mode "
                 "sin(pi x/L) with modal mass mu L/2")


#: Relative standard uncertainty (1σ) of the bridge's modal mass weighed from its fitted response
#: (:func:`modal_mass_from_response`) that every run shares: the fitted level is the model's, whose
#: errors (uniform axle loads, moving forces, a smooth T between knots) the spread over runs cannot show.
WEIGHING_MODEL_STD = 0.25


def added_mass_ratio(axle_distances_m, bogie_first_axles_m, span_m: float, unsprung_mass_kg: float,
                     bridge_mass_kg_m: float, n_positions: int = 2000) -> float:
    """Mean added modal mass of the axles over the bridge's modal mass (dimensionless).

    ``unsprung_mass_kg`` is the mass per axle (kg) or a real matrix over the axles (kg, in the
    order of ``axle_distances_m``: the train's apparent mass, :func:`axle_apparent_mass`); the
    added modal mass at a position is then φᵀ·A·φ.  The mean is over the leading axle's positions s (m past the bridge's
    start) while the instrumented bogies are on the span: from the first of
    ``bogie_first_axles_m`` (distances behind the leading axle, m) reaching the
    bridge to the last of them leaving it.
    """
    return float(_ratio_over_passage(axle_distances_m, bogie_first_axles_m, span_m, unsprung_mass_kg,
                                     bridge_mass_kg_m, n_positions).mean())


def loaded_frequency_spread(axle_distances_m, bogie_first_axles_m, span_m: float, unsprung_mass_kg: float,
                            bridge_mass_kg_m: float, n_positions: int = 2000) -> float:
    """Relative standard deviation of the instantaneous unloaded-to-loaded factor over the passage.

    While the axles move on and off the span the loaded frequency f_u/sqrt(1 + r(s)) changes
    with the added mass r(s); a single fitted loaded frequency is some average of it, so the
    unloaded estimate from it is uncertain by about std(sqrt(1 + r)) / mean(sqrt(1 + r)) over
    the same passage as :func:`added_mass_ratio` (dimensionless; 0.01 = 1 %).
    """
    g = np.sqrt(1.0 + _ratio_over_passage(axle_distances_m, bogie_first_axles_m, span_m, unsprung_mass_kg,
                                          bridge_mass_kg_m, n_positions))
    return float(g.std() / g.mean())


def _ratio_over_passage(axle_distances_m, bogie_first_axles_m, span_m, unsprung_mass_kg, bridge_mass_kg_m,
                        n_positions):
    """Added modal mass ratio r(s) at each leading-axle position s of the instrumented passage."""
    matrix = np.ndim(unsprung_mass_kg) == 2
    for name, value in (("span_m", span_m), ("bridge_mass_kg_m", bridge_mass_kg_m)) + (
            () if matrix else (("unsprung_mass_kg", unsprung_mass_kg),)):
        if not (np.isfinite(value) and value > 0):
            raise ParameterError(f"{name}={value!r} must be positive and finite")
    d = np.asarray(axle_distances_m, dtype=float)
    b = np.asarray(bogie_first_axles_m, dtype=float)
    if d.size == 0 or b.size == 0:
        raise ParameterError("the unloaded estimate needs the train's axle distances and its instrumented bogies")
    if matrix and np.shape(unsprung_mass_kg) != (d.size, d.size):
        raise ParameterError(f"the axles' mass matrix is {np.shape(unsprung_mass_kg)} for {d.size} axles")
    L = float(span_m)
    s = np.linspace(b.min(), b.max() + L, n_positions)
    x = s[:, None] - d[None, :]
    phi = np.where((x >= 0) & (x <= L), np.sin(np.pi * x / L), 0.0)
    added = (np.sum((phi @ np.asarray(unsprung_mass_kg, dtype=float)) * phi, axis=1) if matrix
             else unsprung_mass_kg * np.sum(phi * phi, axis=1))
    return added / (bridge_mass_kg_m * L / 2.0)


def unloaded_frequency(loaded_hz: float, ratio: float) -> float:
    """The unloaded first frequency, Hz, from the loaded one and :func:`added_mass_ratio`."""
    return float(loaded_hz * np.sqrt(1.0 + ratio))


def vehicle_model(train):
    """The train's multibody model (:class:`ishm.vehicle.TrainModel`) from a preset name, a train TOML
    file, a train description (a mapping in the train-file schema, as a crossing's
    ``train.model`` carries it) or the model itself: the model the simulator integrates, with the
    suspension that sets how much of the bodies' mass the bridge carries (:func:`apparent_mass`)."""
    return TrainModel.of(train)


def apparent_mass(train, f_hz: float) -> np.ndarray:
    """The train's apparent mass at its wheelsets at frequency ``f_hz`` (Hz), kg.

    With the wheelsets' vertical motion w prescribed (they ride the deck) at angular frequency
    ω and the bodies' motion u free, the train's dynamic stiffness D = K + iωC − ω²M over
    [u; w] condenses to S = D_ww − D_wu·D_uu⁻¹·D_uw at the wheelsets, and the forces they
    put on the rail are −S·w: the apparent mass is A = −S/ω², complex, in the order of the
    train's wheelsets (arrival order).  For wheelsets alone A is their mass; a body on a spring
    k and damper c adds m·(k + iωc)/(k − ω²m + iωc); at low frequency the sum of A over all
    axles tends to the train's mass.  Re A is what the bridge carries as mass, Im A what the
    suspension's dampers add to its damping.
    """
    f = float(f_hz)
    if not (np.isfinite(f) and f > 0):
        raise ParameterError(f"f_hz={f_hz!r} must be a positive frequency (Hz)")
    m = vehicle_model(train).matrices()
    N, w = m.n_body_dofs, 2.0 * np.pi * f
    D = m.stiffness + 1j * w * m.damping - w * w * m.mass
    S = D[N:, N:] - (D[N:, :N] @ np.linalg.solve(D[:N, :N], D[:N, N:]) if N else 0.0)
    return -S / (w * w)


def axle_apparent_mass(train, geometry):
    """A function of frequency (Hz) giving Re :func:`apparent_mass` (kg) in the axle order of a
    crossing's ``geometry`` (:class:`ishm.crossing.TrainGeometry`), which must be the train's own
    layout or the layout of the train running the other way round (last bogie first): the axle
    distances and, where the geometry names them, the bogie each axle belongs to.  A layout that
    reads the same both ways round is taken either way only if the two give the same masses."""
    running = running_model(train, geometry)
    return lambda f_hz: np.real(apparent_mass(running, f_hz))


def running_model(train, geometry):
    """The train's model (:func:`vehicle_model`) the way round it ran in a crossing of ``geometry``
    (:class:`ishm.crossing.TrainGeometry`): itself or reversed, whichever has the crossing's axle
    distances and bogie labels (see :func:`axle_apparent_mass`)."""
    model = vehicle_model(train)
    d = np.asarray(geometry.axle_distances_m, dtype=float)
    labelled = any(b is not None for b in geometry.axle_bogies)
    ways = [(c, c.geometry()) for c in (model, model.reverse())]
    spaced = [(c, g) for c, g in ways if g.axle_distances_m.size == d.size
              and np.allclose(g.axle_distances_m, d, rtol=0, atol=1e-6 + 1e-9 * d[-1])]
    matches = [c for c, g in spaced if not labelled or tuple(g.axle_bogies) == tuple(geometry.axle_bogies)]
    if not matches:
        g = ways[0][1]
        what = ("has the crossings' axle distances but other bogie labels either way round" if spaced else
                f"({g.axle_distances_m.size} axles over {g.axle_distances_m[-1]:.2f} m) does not have the axle "
                f"layout of the crossings' train ({d.size} axles over {d[-1]:.2f} m) either way round")
        raise ParameterError(f"the train model {model.name!r} {what}: give the model of the train that made the "
                             "crossings")
    if len(matches) == 2:
        probe = [np.real(apparent_mass(c, 1.0)) for c in matches]
        if not np.allclose(probe[0], probe[1], rtol=1e-9, atol=1e-9 * float(np.max(np.abs(probe[0])))):
            raise ParameterError(f"the crossings' axle layout is the train model {model.name!r}'s either way round, "
                                 "but its masses are not: label the axles' bogies in the crossings' train geometry "
                                 "so that the direction can be told")
    return matches[0]


def bogie_transmissibility(train, channels, f_hz: float) -> complex:
    """What the instrumented bogie frames' mean acceleration is of the rail's, at ``f_hz`` (Hz).

    ``train`` is the model the way round it runs (:func:`running_model`) and ``channels`` the
    crossing's bogie acceleration channels (:class:`ishm.crossing.Channel`: the bogie's label,
    the sensor's offset from its centre, m, positive ahead).  Each bogie's own axles are moved by
    a unit vertical displacement at angular frequency ω, every other axle held still, and the
    sensor follows the bodies' forced motion u = −D_uu⁻¹·D_uw·w (D = K + iωC − ω²M): its
    displacement per unit contact displacement, complex (the same as its acceleration per unit
    contact acceleration), averaged over the channels as the train mean averages them.  Below
    the bogie's bounce frequency about 1; a frame on a primary spring k and damper c alone gives
    (k + iωc)/(k − ω²m + iωc).
    """
    f = float(f_hz)
    if not (np.isfinite(f) and f > 0):
        raise ParameterError(f"f_hz={f_hz!r} must be a positive frequency (Hz)")
    if not channels:
        raise ParameterError("no bogie channel given: the bogie frames' transmissibility needs the sensors")
    m = train.matrices()
    N, w = m.n_body_dofs, 2.0 * np.pi * f
    D = m.stiffness + 1j * w * m.damping - w * w * m.mass
    bogies = {b.index: b for b in train.bogies}
    out = []
    for ch in channels:
        if ch.index not in bogies:
            raise ParameterError(f"channel {ch.name!r} is on bogie {ch.index!r}, which the train model "
                                 f"{train.name!r} does not have")
        moved = np.array([1.0 if ws.bogie == ch.index else 0.0 for ws in train.wheelsets])
        u = -np.linalg.solve(D[:N, :N], D[:N, N:] @ moved)
        # the model measures offsets behind the centre, the crossing ahead of it
        out.append(m.point_row(bogies[ch.index], -(ch.offset_m or 0.0)) @ u)
    return complex(np.mean(out))


def modal_mass_from_response(transmissibility, crossings, train, f_hz: float, loaded: bool = True) -> tuple:
    """The bridge's modal mass (kg) from the level of its fitted response to the train's weight.

    The bridge fit (:func:`ishm.bridgefit.fit_bridge`) drives the first mode by unit forces on a
    unit modal mass and fits the vehicle's transmissibility T freely, so the fitted T at the
    estimate, ``transmissibility`` (N/kg; complex, fitted to all runs and with each run left out,
    :attr:`ishm.bridgefit.BridgeFit.transmissibility`), is the vehicle's own times P/(M + m_a):
    P the mean static axle load (the train's weight and any applied axle loads over its axles, N),
    M the modal mass and m_a the train's mean added modal mass (a moving-force fit at the loaded
    frequency is the loaded mode, (M + m_a)·q'' + … = P·φ, divided by M + m_a).  The train's model
    gives the vehicle's own (:func:`bogie_transmissibility`, averaged over the runs' instrumented
    bogies the way round each ran) and m_a (its apparent mass at ``f_hz``, Hz, averaged over the
    instrumented bogies' passage as :func:`added_mass_ratio` does), so
    M = P·|T_train|/|T_fitted| − m_a; magnitudes only (the fitted phase trades with the bridge's
    place and the cancellation).  With ``loaded=False`` the fit is a moving-mass fit (the axles'
    apparent mass over a modal mass M in its model), whose mode is the unloaded one,
    (M + m_a(t))·q'' + … = P·φ divided by M: its T is the vehicle's own times P/M, and
    M = P·|T_train|/|T_fitted|.

    ``crossings`` (the runs fitted) supply the train's geometry, its instrumented bogies and the
    span; the levels' entries after the first are the leave-one-out fits, however many.  ``train``
    is the train's model, or for a campaign of several trains a sequence of models, one per
    crossing: the fit's one T is then of every run's train, and P·|T_train| and m_a are the means
    over the runs of each run's own.  Returns the modal mass (kg) and the jackknife standard error
    of its logarithm over the runs left out (the spread of independent evidence; the model's own
    error, which every run shares, is not in it: see :data:`WEIGHING_MODEL_STD`).
    """
    t = np.abs(np.asarray(transmissibility))
    models = _per_crossing_models(train, crossings)
    own, added = [], []
    seen = {}                     # crossings of one model, layout, sensors and span give the same two numbers
    for c, model in zip(crossings, models):
        chans = [ch for ch in c.find_channels(body="bogie", quantity="acceleration") if ch.index is not None]
        if not chans:
            continue
        key = (id(model), c.train.axle_distances_m.tobytes(), c.train.axle_bogies, c.span_m,
               tuple(sorted((ch.index, ch.offset_m or 0.0) for ch in chans)))
        if key not in seen:
            m = model.matrices()
            running = running_model(model, c.train)
            firsts = [float(c.train.axle_distances_m[c.train.axles_of_bogie(b)[0]])
                      for b in {ch.index for ch in chans}]
            # the mean static axle load times the frames' transmissibility; with a unit mass per length over
            # 2/L the ratio is the added modal mass itself, kg (none to take off a moving-mass fit's level)
            seen[key] = (float(m.load_n.sum()) / m.n_wheelsets * abs(bogie_transmissibility(running, chans, f_hz)),
                         added_mass_ratio(c.train.axle_distances_m, firsts, c.span_m,
                                          np.real(apparent_mass(running, f_hz)), 2.0 / c.span_m) if loaded else 0.0)
        own.append(seen[key][0])
        added.append(seen[key][1])
    if not own:
        raise ParameterError("no crossing has a bogie acceleration channel: the bridge cannot be weighed")
    masses = float(np.mean(own)) / np.where(t > 0, t, np.nan) - float(np.mean(added))
    if not np.all(np.isfinite(masses) & (masses > 0)):
        raise ParameterError("the fitted response's level gives no positive modal mass (with every run or with one "
                             "left out): the bridge cannot be weighed")
    logs = np.log(masses[1:])
    n = logs.size
    jack = float(np.sqrt((n - 1) / n * np.sum((logs - logs.mean()) ** 2))) if n > 1 else float("inf")
    return float(masses[0]), jack


def _per_crossing_models(train, crossings) -> list:
    """The train's model (:func:`vehicle_model`) for each of ``crossings``: ``train`` for every one, or
    ``train`` itself where it is a sequence of models, one per crossing."""
    if not isinstance(train, (list, tuple)):
        return [vehicle_model(train)] * len(crossings)
    if len(train) != len(crossings):
        raise ParameterError(f"{len(train)} train models for {len(crossings)} crossings: give one model, or one "
                             "per crossing")
    built = {}
    for t in train:
        if id(t) not in built:
            built[id(t)] = vehicle_model(t)
    return [built[id(t)] for t in train]
