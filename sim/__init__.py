"""sim: a 2-D train–bridge interaction simulator.

A multibody train (car bodies and bogie frames with bounce and pitch,
wheelsets in rigid contact with the rail) runs over a simply supported modal
Euler–Bernoulli beam between approach tracks, with track irregularities and
sensor noise.  Results are :class:`ishm.Crossing` objects, written in the same
crossing CSV as real recordings.  ``sim`` depends on ``ishm``'s data types and
its train model (:mod:`ishm.vehicle`), never the other way round: in ``ishm``
only the commands that simulate (``ishm demo``, ``ishm simulate``) import it.
"""

from sim.bridge import BRIDGE_PRESETS, Bridge, bridge_preset
from sim.train import TRAIN_PRESETS, Train, load_train, moving_forces, quarter_car, train_from, train_preset

__all__ = [
    "Bridge", "BRIDGE_PRESETS", "bridge_preset",
    "Train", "TRAIN_PRESETS", "train_preset", "train_from", "load_train", "moving_forces", "quarter_car",
]
