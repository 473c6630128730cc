"""Write outputs whole or not at all: a temporary file in the target's folder, then a rename.

What the output path is decides how it is written:

- a new path or a regular file: a temporary file next to it, renamed over it when complete (the
  old file, if any, keeps its permissions; a file without write permission is refused, as ``cp``
  refuses it for a user who may not write it);
- a symbolic link: the file it points to is replaced that way (the link stays a link);
- a character device, FIFO or socket (``/dev/null``, ``/dev/stdout``, a named pipe,
  ``/proc/self/fd/N``): written straight into, never replaced;
- a directory, ``""``, ``.``: refused.

Temporary files are removed when writing fails or the process is interrupted (SIGINT, SIGTERM,
SIGHUP: the CLI turns those into exceptions).
"""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

from pdmp_cli.core.errors import InputError, OutputError

__all__ = ["OutputTarget", "target_of", "write_all", "write_atomic"]

NAME_MAX = 255
"""Longest file name (bytes) on the file systems pdmp writes to."""


class OutputTarget:
    """Where an output goes: ``path`` (symlinks resolved) and whether it is written in place."""

    def __init__(self, path: Path, in_place: bool, mode: int | None) -> None:
        self.path, self.in_place, self.mode = path, in_place, mode


def target_of(path: str | Path) -> OutputTarget:
    """Classify an output path (see the module docstring); refusals are :class:`InputError`."""
    text = os.fspath(path)
    if text in ("", ".", ".."):
        raise InputError(f"{text!r}: expected a file name for the output")
    try:
        st = os.stat(text)  # follows symbolic links
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise InputError(f"{text}: cannot write: {exc.strerror}") from None
    # A link to a regular file (or a dangling one) replaces its target; devices, FIFOs and
    # /proc/self/fd/N are opened through the name as given.
    regular_or_new = st is None or stat.S_ISREG(st.st_mode)
    resolved = (
        Path(os.path.realpath(text)) if regular_or_new and os.path.islink(text) else Path(text)
    )
    if st is None:
        if len(os.fsencode(resolved.name)) > NAME_MAX:
            raise InputError(
                f"{text}: file name too long ({len(os.fsencode(resolved.name))} bytes, the limit "
                f"is {NAME_MAX})"
            )
        folder = resolved.parent if str(resolved.parent) else Path(".")
        if not folder.is_dir():
            raise InputError(f"{text}: folder {folder} does not exist")
        return OutputTarget(resolved, in_place=False, mode=None)
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{text}: is a directory; expected a file name for the output")
    if stat.S_ISREG(st.st_mode):
        if not st.st_mode & stat.S_IWUSR:
            raise InputError(
                f"{text}: the file is read-only (mode {stat.S_IMODE(st.st_mode):o}); pdmp does "
                "not replace it (chmod u+w it, or write elsewhere)"
            )
        return OutputTarget(resolved, in_place=False, mode=stat.S_IMODE(st.st_mode))
    return OutputTarget(resolved, in_place=True, mode=None)  # device, FIFO, socket


def write_all(
    fh: BinaryIO, data: bytes, *, piece: int | None = None, progress: list[int] | None = None
) -> None:
    """Write all of ``data`` or raise the operating system's error.

    A buffered file's ``write`` may take only part of a large block and return the short count
    (at a file-size limit Python ignores SIGXFSZ); writing the rest makes the OS say why
    (``EFBIG``, ``ENOSPC``), so a truncated file is never renamed into place. ``piece``: write at
    most this many bytes at a time; ``progress[0]``: the bytes written so far, kept current
    (so a caller interrupted by an error or a signal knows how much went out).
    """
    view = memoryview(data)
    done = [0] if progress is None else progress
    step = len(data) if piece is None else piece
    while done[0] < len(data):
        n = fh.write(view[done[0] : done[0] + step])
        if not n:
            raise OSError(errno.EIO, "the write was refused (0 bytes written)", fh.name)
        done[0] += n


def _temp_name(target: Path) -> tuple[str, str]:
    """``(prefix, suffix)`` for a temporary file beside ``target`` that fits ``NAME_MAX``."""
    prefix, suffix = f".{target.name}.", ".tmp" + target.suffix
    if len(os.fsencode(prefix + "xxxxxxxx" + suffix)) > NAME_MAX:
        prefix, suffix = ".pdmp-", ".tmp"
    return prefix, suffix


def write_atomic(path: str | Path, write: Callable[[str], None] | bytes) -> None:
    """:func:`_write_atomic`, with an operating-system error (disk full, file too large,
    read-only file system) reported as an ``OutputError`` naming the path."""
    try:
        _write_atomic(path, write)
    except OSError as exc:
        if isinstance(exc, OutputError):
            raise
        raise OutputError(f"{os.fspath(path)}: cannot write: {exc.strerror or exc}") from None


def _write_atomic(path: str | Path, write: Callable[[str], None] | bytes) -> None:
    """Create or replace ``path`` whole (see the module docstring).

    Parameters
    ----------
    path : the destination; its folder must exist
    write : bytes to store, or a function that writes the file at the path it is given (a
        temporary file, or the device itself)
    """
    target = target_of(path)
    if target.in_place:
        if isinstance(write, bytes):
            with open(target.path, "wb") as fh:
                write_all(fh, write)
        else:
            write(str(target.path))
        return
    folder = target.path.parent if str(target.path.parent) else Path(".")
    prefix, suffix = _temp_name(target.path)
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=folder)
    try:
        if target.mode is not None:
            os.chmod(tmp, target.mode)  # replacing a file keeps its permissions
        else:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual mode
        if isinstance(write, bytes):
            with os.fdopen(fd, "wb") as fh:
                write_all(fh, write)
        else:
            os.close(fd)
            write(tmp)
        os.replace(tmp, target.path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
