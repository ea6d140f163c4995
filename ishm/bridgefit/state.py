"""What the bridge fit's search varies in the model: an immutable state the model's methods take."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

__all__ = ["ModelState"]


@dataclass(frozen=True)
class ModelState:
    """The bridge model's variable part: where the bridge is and which loads drive it.

    Attributes
    ----------
    shift_m : float
        Place of the bridge's first support in the campaign frame, m (the frame's origin is the
        mean of the runs' reported bridge positions; the search fits the error they share).
    dynamic_loads : bool
        The axles' dynamic loads are in the model (one complex gain more); False: their weight
        alone, as constant moving forces.  Only a model built with the dynamic loads' term
        (:attr:`ishm.bridgefit.model.BridgeModel.has_dynamic_loads`) can use them.
    """

    shift_m: float = 0.0
    dynamic_loads: bool = False

    def at(self, shift_m: float) -> "ModelState":
        """This state with the bridge at ``shift_m`` (m)."""
        return dataclasses.replace(self, shift_m=float(shift_m))
