"""The only place that writes to the terminal: data to stdout (or a file), messages to stderr."""

from __future__ import annotations

import os
import sys
from collections.abc import Iterable

import typer

__all__ = [
    "ClosedPipe",
    "emit",
    "emit_chunks",
    "error",
    "info",
    "refuse_overwrite",
    "writer_for",
]


class ClosedPipe(Exception):
    """stdout was closed by the reader (``pdmp generate m.json | head``)."""


def info(message: str) -> None:
    """A message for the user on stderr, prefixed ``pdmp:``."""
    typer.echo(f"pdmp: {message}", err=True)


def error(message: str) -> None:
    """The one-line error report on stderr."""
    typer.echo(f"pdmp: error: {message}", err=True)


def refuse_overwrite(path: str | None, *inputs: str | None) -> None:
    """Refuse an output path that is one of the command's input files (it would destroy it)."""
    if path in (None, "-"):
        return
    from pathlib import Path

    from pdmp_cli.core.errors import InputError

    target = Path(path).resolve()
    for source in inputs:
        if source not in (None, "-") and Path(source).resolve() == target:
            raise InputError(f"{path}: the output would overwrite the input {source}")


def writer_for(path: str | None):  # -> pdmp_cli.io.formats.Writer
    """The output format a path asks for; an unknown suffix is a usage error of ``-o``."""
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.io.formats import writer_for as lookup

    try:
        return lookup(path)
    except InputError as exc:
        raise typer.BadParameter(str(exc), param_hint="--output") from None


def emit(data: bytes, path: str | None) -> None:
    """Send a command's data to ``path`` atomically, or to stdout when ``path`` is None or ``-``."""
    if path is None or path == "-":
        try:
            sys.stdout.buffer.write(data)
            sys.stdout.buffer.flush()
        except BrokenPipeError:
            # Point stdout at /dev/null so the interpreter's final flush stays quiet too.
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            raise ClosedPipe from None
        return
    from pdmp_cli.io.atomic import write_atomic

    write_atomic(path, data)


def emit_chunks(chunks: Iterable[bytes], path: str | None) -> None:
    """Like :func:`emit` for data made piece by piece: stdout gets each piece as it comes; a
    file gets them all or, if making one fails, nothing (the temporary file is removed)."""
    if path is None or path == "-":
        for chunk in chunks:
            emit(chunk, None)
        return
    from pdmp_cli.io.atomic import write_atomic

    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            for chunk in chunks:
                fh.write(chunk)

    write_atomic(path, write)


class Progress:
    """A percentage on stderr, redrawn in place, only when stderr is a terminal.

    Call it as ``progress(done, total)``; :meth:`close` ends the line. ``force`` shows it anyway
    (for tests).
    """

    def __init__(self, label: str, *, force: bool = False) -> None:
        self.label = label
        self.enabled = force or sys.stderr.isatty()
        self._shown = -1

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled or total <= 0:
            return
        pct = int(100 * done / total)
        if pct != self._shown:
            self._shown = pct
            sys.stderr.write(f"\rpdmp: {self.label} {pct:3d}%")
            sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and self._shown >= 0:
            sys.stderr.write("\r\033[K")
            sys.stderr.flush()
