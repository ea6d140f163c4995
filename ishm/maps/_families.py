"""Excitation families of a train's axle pattern: the distances ``d`` whose lines ``i · v / d`` a map shows."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Distances of one kind (to this many m) that are counted as equal.
DISTANCE_DECIMALS = 2
#: A distance that makes up less than this share of its kind's occurrences forms no family of its own.
MIN_FAMILY_SHARE = 0.25


@dataclass(frozen=True)
class ExcitationFamily:
    """Frequencies ``i · v / d`` at which a distance ``d`` of the axle pattern excites (``i = 1, 2, ...``).

    Attributes
    ----------
    key : str
        ``"spacing"`` (the regular bogie spacing s), ``"centres"`` (a further
        distance between neighbouring bogie centres, e.g. within a coach and
        across the coupling of a conventional train), ``"wheelbase"`` (the
        axles of one bogie) or ``"gap"`` (a bogie's last axle to the next
        bogie's first).
    name : str
        What the distance is, for a legend.
    distance_m : float
        The distance d, m.
    count : int
        How often it occurs in the train (for the spacing: pairs of bogie
        centres s apart).
    """

    key: str
    name: str
    distance_m: float
    count: int

    @property
    def symbol(self) -> str:
        """Short name of the distance in labels: ``s`` for the spacing, else its value in m."""
        return "s" if self.key == "spacing" else f"{self.distance_m:g} m"

    def label(self, order: int) -> str:
        """``"v/s"``, ``"3·v/14.8 m"``: the line of this order."""
        return f"{'' if order == 1 else f'{order}·'}v/{self.symbol}"

    def to_dict(self) -> dict:
        return {"key": self.key, "name": self.name, "distance_m": float(self.distance_m), "count": int(self.count)}


def _frequent(values, share: float = MIN_FAMILY_SHARE) -> list:
    """``[(distance_m, count)]`` of the values (rounded to 1 cm) that make up at least ``share`` of them."""
    if not values:
        return []
    d, n = np.unique(np.round(np.asarray(values, float), DISTANCE_DECIMALS), return_counts=True)
    order = np.argsort(-n, kind="stable")
    return [(float(d[k]), int(n[k])) for k in order if n[k] >= share * len(values) and d[k] > 0]


def excitation_families(train) -> tuple:
    """The distances of a train's axle pattern, each a family of excitation lines ``i · v / d``.

    From the axle distances and the bogie each axle belongs to
    (:class:`ishm.crossing.TrainGeometry`): the regular bogie spacing s
    (``bogie_spacing_m``, else the most frequent distance between
    neighbouring bogie centres), the other distances between neighbouring
    bogie centres, the wheelbase (first to last axle of a bogie) and the gap
    from a bogie's last axle to the next bogie's first.  A distance is a
    family when it makes up at least :data:`MIN_FAMILY_SHARE` (25 %) of the
    distances of its kind, so that the irregular end bogies of a train (the
    16.7 m from b1 to b2 of the articulated train, 2 of its 11 spacings) do
    not add lines of their own; a distance already listed under an earlier
    kind is not repeated.

    Parameters
    ----------
    train : ishm.crossing.TrainGeometry

    Returns
    -------
    tuple of ExcitationFamily
        Spacing first, then centres, wheelbase, gap; empty for a train without
        bogies (e.g. single axles).
    """
    labels = list(train.axle_bogies)
    x = np.asarray(train.axle_distances_m, float)
    groups = []                                   # axle distances of each bogie, in arrival order
    for k, b in enumerate(labels):
        if b is None:
            continue
        if groups and groups[-1][0] == b:
            groups[-1][1].append(float(x[k]))
        else:
            groups.append((b, [float(x[k])]))
    centres = [0.5 * (g[1][0] + g[1][-1]) for g in groups]
    centre_gaps = list(np.diff(centres)) if len(centres) > 1 else []
    wheelbases = [g[1][-1] - g[1][0] for g in groups if len(g[1]) > 1]
    axle_gaps = [b[1][0] - a[1][-1] for a, b in zip(groups, groups[1:])]
    s = train.bogie_spacing_m
    c = np.asarray(centres)
    apart = int(np.count_nonzero(np.abs(c[None, :] - c[:, None] - s) < 0.005)) if s else 0   # pairs s apart
    kinds = [("spacing", "regular bogie spacing s", [(float(s), apart)] if s else _frequent(centre_gaps)[:1]),
             ("centres", "bogie centres", _frequent(centre_gaps)),
             ("wheelbase", "wheelbase", _frequent(wheelbases)),
             ("gap", "last axle of a bogie to the first of the next", _frequent(axle_gaps))]
    out = []
    for key, name, found in kinds:
        for d, n in found:
            if all(abs(d - f.distance_m) >= 0.005 for f in out):
                out.append(ExcitationFamily(key, name, round(d, DISTANCE_DECIMALS), int(n)))
    return tuple(out)

