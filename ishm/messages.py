"""Values as they read in a message to a user.

Error messages quote the value that was wrong.  ``repr`` of a numpy scalar
reads ``np.float64(-100.0)`` (numpy >= 2), which is not what the user typed;
:func:`plain` gives ``-100.0`` for it, and the same for Python numbers, so one
message reads the same whichever kind of number reached it.
"""

from __future__ import annotations

import numpy as np

__all__ = ["plain"]

#: Arrays longer than this are shown by their first and last values and their length.
_MAX_SHOWN = 8


def plain(value) -> str:
    """``value`` written for a message: numbers plainly, strings quoted.

    Parameters
    ----------
    value : object
        Any value.  A numpy scalar is shown as the Python number (or string,
        or bool) it holds; a float in its shortest exact form (``0.0188``,
        ``-100.0``, ``nan``); a string quoted (``'b2_front'``); a list, tuple
        or 1-D array element by element, a long array by its ends and length.
        Anything else as ``repr`` gives it.

    Returns
    -------
    str
    """
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, np.ndarray):
        if value.ndim == 0:
            return plain(value.item())
        if value.size > _MAX_SHOWN:
            flat = value.ravel()
            return f"[{plain(flat[0])}, {plain(flat[1])}, …, {plain(flat[-1])}] ({value.size} values)"
        value = value.tolist()
    if isinstance(value, list):
        return "[" + ", ".join(plain(v) for v in value) + "]"
    if isinstance(value, tuple):
        return "(" + ", ".join(plain(v) for v in value) + ("," if len(value) == 1 else "") + ")"
    return repr(value)
