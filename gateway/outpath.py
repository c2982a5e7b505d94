"""The output file of a command that writes one (``replay -o``, ``import -o``, ``report -o``).

:func:`check_output` is called before anything is opened: an output that is a directory, that
lies in a directory that does not exist, or that is one of the command's inputs (the same file by
name, through a symlink or a hard link) is a :class:`UsageError` (exit status 2), never a
truncated input.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from gateway.errors import GatewayError

__all__ = ["UsageError", "check_output"]

PathLike = str | os.PathLike[str]


class UsageError(GatewayError):
    """Bad command-line usage found after parsing (an output path that cannot be used).

    The CLI maps it to exit status 2, like a bad config.
    """


def _same_file(a: Path, b: Path) -> bool:
    try:
        # Same inode: hard links and symlinks to the same file.
        if os.path.samefile(a, b):
            return True
    except OSError:
        pass  # one of them does not exist (yet): compare the names
    try:
        return a.resolve() == b.resolve()
    except (OSError, RuntimeError):  # a symlink loop
        return os.path.abspath(a) == os.path.abspath(b)


def check_output(out: PathLike, inputs: Iterable[PathLike], *, option: str = "-o") -> Path:
    """The output path, checked without opening or creating anything.

    Parameters
    ----------
    out : path
        The file the command will write (replaced when it exists).
    inputs : iterable of paths
        Every file the command reads (recordings, logs, the config).
    option : str
        How the output was given, for the message (``-o``).

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    UsageError
        ``out`` is a directory (or names one with a trailing ``/``), its directory does not
        exist, or it is the same file as one of ``inputs``.
    """
    text = os.fspath(out)
    path = Path(text)
    shown = f"{option} {text!r}" if not text or text != text.strip() else f"{option} {text}"
    if text.endswith(("/", os.sep)) or path.is_dir():
        raise UsageError(f"{shown}: is a directory; give the name of the file to write")
    parent = path.parent
    if not parent.is_dir():
        raise UsageError(f"{shown}: directory {parent} does not exist")
    for i in inputs:
        if _same_file(path, Path(i)):
            raise UsageError(f"{shown}: is also an input ({os.fspath(i)}); writing it would "
                             "destroy it")
    return path
