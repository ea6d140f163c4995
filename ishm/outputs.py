"""Where a command writes: one rule for every output path.

Missing parent folders are created.  A path that exists as the wrong kind (a
file where a folder is to be written, a folder where a file is to be
written), or that cannot be created, is refused with one line naming the path
and what was expected -- before any work is done, so nothing is written.

:func:`check_output` only looks (call it before the work); :func:`make_output`
checks again and creates the folders (call it just before writing).
"""

from __future__ import annotations

import os
from pathlib import Path

from ishm.errors import IshmError

__all__ = ["FILE", "FOLDER", "check_output", "make_output"]

FILE = "file"
FOLDER = "folder"


def check_output(path, kind: str, *, option: str = "output") -> Path:
    """Refuse an output path that cannot be written as ``kind``; nothing is created.

    Parameters
    ----------
    path : str or path-like
        The file or folder to write.
    kind : {"file", "folder"}
        What is written there.  A folder may exist already (its contents are
        the writer's business); a file may exist and is then replaced.
    option : str
        How the user gave the path (``"--out"``), named in the message.

    Returns
    -------
    Path
        ``path`` as a :class:`~pathlib.Path`.

    Raises
    ------
    IshmError
        One line: the path, what it is, and what was expected there.
    """
    if kind not in (FILE, FOLDER):
        raise ValueError(f"kind={kind!r} must be {FILE!r} or {FOLDER!r}")
    path = Path(path)
    expected = "a file" if kind == FILE else "a folder"
    if path.exists():
        if kind == FILE and path.is_dir():
            raise IshmError(f"{option} {path} is a folder; expected a file name to write here")
        if kind == FOLDER and not path.is_dir():
            raise IshmError(f"{option} {path} is a file; expected a folder (or a new name) to write into")
        if not os.access(path if kind == FOLDER else path.parent, os.W_OK):
            raise IshmError(f"{option} {path}: no permission to write there; choose another {kind}")
        return path
    ancestor = path.parent
    while not ancestor.exists():                 # the nearest existing ancestor decides
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise IshmError(f"{option} {path}: {ancestor} is a file, so {expected} cannot be made under it")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise IshmError(f"{option} {path}: no permission to create folders in {ancestor}; choose another {kind}")
    return path


def make_output(path, kind: str, *, option: str = "output") -> Path:
    """:func:`check_output`, then create the missing folders: the parents of a file, or the folder itself.

    Returns
    -------
    Path
        ``path``, now writable as ``kind``.

    Raises
    ------
    IshmError
        As :func:`check_output`, or when the folders cannot be created (the
        system's reason in the message).
    """
    path = check_output(path, kind, option=option)
    folder = path if kind == FOLDER else path.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise IshmError(f"{option} {path}: cannot create folder {folder}: {exc.strerror or exc}") from None
    return path
