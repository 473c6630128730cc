"""The only place that writes to the terminal: data to stdout (or a file), messages to stderr."""

from __future__ import annotations

import os
import sys

import typer

__all__ = ["ClosedPipe", "emit", "error", "info"]


class ClosedPipe(Exception):
    """stdout was closed by the reader (``pdmp generate m.json | head``)."""


def info(message: str) -> None:
    """A message for the user on stderr, prefixed ``pdmp:``."""
    typer.echo(f"pdmp: {message}", err=True)


def error(message: str) -> None:
    """The one-line error report on stderr."""
    typer.echo(f"pdmp: error: {message}", err=True)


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
