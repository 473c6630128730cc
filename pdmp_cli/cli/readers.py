"""The shared input options of fit, ingest, inspect and plot, turned into one read."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from pdmp_cli.cli import output

if TYPE_CHECKING:
    from pdmp_cli.core.trajectory import Trajectory
    from pdmp_cli.io.sources import ReadOptions


def read_options(**kwargs: Any) -> ReadOptions:
    """:class:`ReadOptions` from the command's option values (enums to their values)."""
    from pdmp_cli.io.sources import ReadOptions

    clean = {k: getattr(v, "value", v) for k, v in kwargs.items()}
    return ReadOptions(**clean)


def load(source_arg: str, read: dict[str, Any]) -> Trajectory:
    """:func:`pdmp_cli.api.read_trajectory` with the command's input options (``READ_OPTIONS``)
    and a progress indicator on a terminal; the trajectory's ``source`` and ``sha256`` name the
    input."""
    from pdmp_cli.api import read_trajectory
    from pdmp_cli.cli.options import refuse_row_type

    refuse_row_type(read)
    progress = output.Progress("reading")
    try:
        return read_trajectory(source_arg, progress=progress, **read)
    finally:
        progress.close()


def first_line(source: str) -> str:
    """The header line of a file or of stdin (peeked, not consumed)."""
    import sys

    try:
        if source == "-":
            stream = getattr(sys.stdin, "buffer", None)  # None: stdin closed
            head = stream.peek(1 << 16) if hasattr(stream, "peek") else b""
        else:
            with open(source, "rb") as fh:
                head = fh.read(1 << 16)
    except (OSError, ValueError):
        return ""  # the trajectory reader names the problem
    return head.split(b"\n", 1)[0].decode("utf-8", "replace")


def may_name_matrix_entries(line: str) -> bool:
    """Whether a CSV header line may name matrix entries (``k11``, ``d_23``, ...): a cheap test
    so that commands reading orientations import the SPD reader only for such headers."""
    import re

    return re.search(r"(^|,)\s*[A-Za-z]+_?[1-9][1-9]\s*(,|$)", line) is not None
