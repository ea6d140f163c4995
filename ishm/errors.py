"""Exceptions raised by ishm and sim.

Every error a user can cause carries a one-line message that says what was
wrong, where, and how to fix it.  The command line prints that line to stderr
and exits with status 2; library callers catch the specific class.
"""

__all__ = ["IshmError", "CrossingFormatError", "ParameterError"]


class IshmError(ValueError):
    """Base class of all errors caused by bad input to ishm or sim.

    Examples
    --------
    >>> import ishm
    >>> issubclass(ishm.ParameterError, ishm.IshmError), issubclass(ishm.CrossingFormatError, ishm.IshmError)
    (True, True)
    """


class CrossingFormatError(IshmError):
    """A crossing file (or its sidecar/column map) cannot be read as a crossing.

    Examples
    --------
    >>> import ishm
    >>> try:
    ...     ishm.read_crossing("missing.csv")
    ... except ishm.CrossingFormatError as exc:
    ...     print(exc)
    missing.csv: no such file
    """


class ParameterError(IshmError):
    """A parameter (bridge, train, speed, option) is outside its valid range.

    Examples
    --------
    >>> import ishm
    >>> try:
    ...     ishm.identify([], resolution_hz=0)
    ... except ishm.ParameterError as exc:
    ...     print(exc)
    resolution_hz=0 must be a positive frequency step, Hz (default 0.05)
    """
