"""Write a file so that it is either complete under its final name or absent.

:func:`atomic_write` writes to a hidden temporary file beside the target and
renames it into place when the block ends without an error; on any error or
interrupt the temporary file is removed.  The file gets the same permissions
as any other tool's output (0666 less the process's umask), not the 0600 of
:func:`tempfile.mkstemp`.

A process killed outright (SIGKILL) while writing leaves its temporary file
behind: :func:`remove_temporaries` finds and removes such leftovers of given
target names.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from pathlib import Path

from ishm.errors import IshmError

__all__ = ["atomic_write", "remove_temporaries", "TEMP_SUFFIX"]

#: Suffix of the temporary files; their names are ``.<target name>.<random>.part``.
TEMP_SUFFIX = ".part"
_FILE_MODE = 0o666                 # the kernel takes the umask off, as for open(path, "w")


def _temporary_name(target: str) -> str:
    return f".{target}.{secrets.token_hex(4)}{TEMP_SUFFIX}"


def _target_of(temporary: str) -> str | None:
    """The target name a temporary file was written for, or None if ``temporary`` is not one."""
    if not (temporary.startswith(".") and temporary.endswith(TEMP_SUFFIX)):
        return None
    stem = temporary[1:-len(TEMP_SUFFIX)]
    target, dot, token = stem.rpartition(".")
    return target if dot and len(token) == 8 else None


@contextlib.contextmanager
def atomic_write(path, mode: str = "wb", **open_kwargs):
    """Open a temporary file beside ``path`` for writing; rename it to ``path`` when the block succeeds.

    Parameters
    ----------
    path : str or Path
        The final file.  Its folder must exist.
    mode : str
        ``"wb"`` (default) or ``"w"`` (text; ``open_kwargs`` such as
        ``encoding`` go to :func:`open`).

    Yields
    ------
    file object

    Raises
    ------
    IshmError
        If the folder of ``path`` does not exist.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode={mode!r} must be 'w' or 'wb'")
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise IshmError(f"cannot write {path}: folder {folder} does not exist; create it first")
    while True:
        tmp = folder / _temporary_name(path.name)
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), _FILE_MODE)
            break
        except FileExistsError:                     # pragma: no cover - a 32-bit random name taken
            continue
    try:
        with open(fd, mode, **open_kwargs) as fh:
            yield fh
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def remove_temporaries(folder, names) -> int:
    """Remove the temporary files :func:`atomic_write` left in ``folder`` for any of ``names``.

    Returns the number of files removed.
    """
    wanted = set(names)
    removed = 0
    with os.scandir(folder) as entries:
        for entry in entries:
            if _target_of(entry.name) in wanted:
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(entry.path)
                    removed += 1
    return removed
