"""sim.train: the presets' bogie and car-body frequencies against hand values and the published ranges."""

import numpy as np
import pytest
from scipy.linalg import eigh

import sim


def _mode_families(train):
    """Rigid-track eigenfrequencies grouped by the DOF family holding most kinetic energy."""
    m = train.matrices()
    N = m.n_body_dofs
    w2, V = eigh(m.stiffness[:N, :N], m.mass[:N, :N])
    f = np.sqrt(w2) / (2 * np.pi)
    E = np.diag(m.mass)[:N, None] * V**2
    E /= E.sum(axis=0)
    names = m.dof_names[:N]
    fam = {"bogie.bounce": [], "bogie.pitch": [], "carbody.bounce": [], "carbody.pitch": []}
    kind = {b.name: b.kind for b in train.bodies}
    groups = {key: [i for i, s in enumerate(names)
                    if kind[s.split(".")[0]] == key.split(".")[0] and s.endswith(key.split(".")[1])]
              for key in fam}
    for j in range(N):
        share = {key: E[idx, j].sum() for key, idx in groups.items()}
        best = max(share, key=share.get)
        assert share[best] > 0.9          # every mode is clearly of one family
        fam[best].append(f[j])
    return {k: np.array(v) for k, v in fam.items()}


def test_articulated_preset_frequencies():
    tr = sim.train_preset("articulated-004")
    nom = tr.nominal_frequencies_hz()
    bog = np.array([nom[b.name] for b in tr.bogies])
    car = np.array([nom[b.name] for b in tr.carbodies])
    assert len(bog) == 12 and len(car) == 11
    # Reiterer et al. (2023): n_b = 4.7–5.4 Hz, n_c = 0.76–1.0 Hz (Eqs. 9–10).
    assert bog.min() >= 4.7 and bog.max() <= 5.4, bog
    assert car.min() >= 0.76 and car.max() <= 1.0, car
    # hand values: end bogie √(2·1.455e6/3200)/2π, inner √(2·1.15e6/2600)/2π,
    # end car √(2·3.6e5/30000)/2π, inner car √(2·3.3e5/24000)/2π
    assert nom["b1"] == pytest.approx(np.sqrt(2 * 1.455e6 / 3200) / (2 * np.pi), rel=1e-12)
    assert nom["b5"] == pytest.approx(np.sqrt(2 * 1.15e6 / 2600) / (2 * np.pi), rel=1e-12)
    assert nom["c1"] == pytest.approx(np.sqrt(2 * 3.6e5 / 30000) / (2 * np.pi), rel=1e-12)
    assert nom["c5"] == pytest.approx(np.sqrt(2 * 3.3e5 / 24000) / (2 * np.pi), rel=1e-12)
    # Rigid-track eigenfrequencies: the 12 bogie-bounce modes lie in 4.7–5.5 Hz
    # (the secondary springs stiffen them to 5.10–5.43 Hz).
    fam = _mode_families(tr)
    assert fam["bogie.bounce"].size == 12
    assert fam["bogie.bounce"].min() >= 4.7 and fam["bogie.bounce"].max() <= 5.5, fam["bogie.bounce"]
    assert np.isclose(tr.rigid_track_frequencies_hz().max(), fam["bogie.pitch"].max())


def test_articulated_rigid_track_carbody_bounce_as_documented():
    # The preset documents its coupled car-body bounce eigenfrequencies on rigid track as
    # 0.72-0.83 Hz (the paper's 0.76-1.0 Hz range holds for the Eq. 10 estimates).
    fam = _mode_families(sim.train_preset("articulated-004"))
    cb = fam["carbody.bounce"]
    assert cb.size == 11
    assert cb.min() >= 0.71 and cb.max() <= 0.84, cb   # documented 0.72-0.83 Hz, 0.01 Hz rounding


def test_shinkansen_preset_frequencies():
    tr = sim.train_preset("shinkansen-8")
    nom = tr.nominal_frequencies_hz()
    # Source data (Sogabe et al. 2014): body 40 t, truck 3.3 t, 2.6e6 N/m per
    # wheelset (two per bogie), 6e5 N/m per bogie (two per body).
    nb = np.sqrt(2 * 2.6e6 / 3300) / (2 * np.pi)        # 6.318 Hz
    nc = np.sqrt(2 * 6.0e5 / 40000) / (2 * np.pi)       # 0.872 Hz
    assert nb == pytest.approx(6.3, abs=0.05) and nc == pytest.approx(0.87, abs=0.005)
    assert len(tr.bogies) == 16 and len(tr.carbodies) == 8
    for b in tr.bogies:
        assert b.mass_kg == 3300.0
        assert nom[b.name] == pytest.approx(nb, rel=1e-12)
    for b in tr.carbodies:
        assert b.mass_kg == 40000.0
        assert nom[b.name] == pytest.approx(nc, rel=1e-12)
