"""Reading a CSV trajectory row by row as it arrives (``pdmp fit - --online``).

The header is read first and its columns found as for a whole file; every later line is parsed on
arrival. :class:`RowStream` yields the samples so far whenever ``checkpoint_s`` seconds of data have
accumulated, and once more at the end of the input.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import BinaryIO

import numpy as np

from pdmp_cli.core.errors import InputError
from pdmp_cli.io.tabular import echo_layout_for, find_columns, sniff_delimiter

__all__ = ["Row", "Snapshot", "iter_rows", "iter_snapshots"]


@dataclass(frozen=True)
class Snapshot:
    """All rows read so far: times (s, or int ns), quaternions w x y z, line numbers, final?"""

    t: np.ndarray
    q_wxyz: np.ndarray
    lines: np.ndarray
    final: bool


@dataclass(frozen=True)
class Row:
    """One parsed row: its line number, time (float seconds, or int nanoseconds when the header
    says ``ns``; NaN where unreadable) and quaternion w x y z (NaN where unreadable)."""

    line: int
    t: float | int
    q_wxyz: tuple[float, float, float, float]


def iter_rows(
    stream: BinaryIO,
    name: str,
    *,
    columns: str | None = None,
    msg_type: str | None = None,
    notes: list | None = None,
) -> tuple[bool, Iterator[Row]]:
    """Read the header of a CSV stream (columns found as for a whole file), then its rows as they
    arrive. Returns whether times are integer nanoseconds, and the row iterator.

    Headerless ``ros2 topic echo --csv`` rows are read by the layout of ``msg_type``, or of the
    one known stamped type the first row fits (a note is appended to ``notes``); their times are
    integer nanoseconds."""
    from pdmp_cli.io import rostext

    header = ""
    lines = _decoded(stream, name)
    line_no = 0
    for n, raw in lines:
        if raw.strip():
            header = raw.strip().lstrip("\ufeff")  # a byte-order mark, as the file reader takes
            line_no = n
            break
    if not header:
        raise InputError(f"{name}: empty input, expected a CSV header such as t,qw,qx,qy,qz")
    layout = echo_layout_for([header], msg_type, "auto", columns)  # the file reader's rule
    if layout is not None and msg_type is None and notes is not None:
        notes.append(rostext.detected_note(layout))
    if layout is not None:
        return True, _echo_rows(name, layout, line_no, header, lines)
    sep = sniff_delimiter(header)
    if sep is None:
        raise InputError(f"{name}: line {line_no} has a single column; expected a CSV header")
    split = (lambda s: s.split()) if sep == r"\s+" else (lambda s: s.split(sep))
    names = split(header)
    t_col, q_cols, unit, _ = find_columns(name, names, columns)
    is_ns = unit == "ns"
    idx_t = names.index(t_col)
    idx_q = [names.index(c) for c in q_cols]
    nan4 = (float("nan"),) * 4

    def rows() -> Iterator[Row]:
        for n, raw in lines:
            if not raw.strip():
                continue
            cells = split(raw.strip())
            try:
                cell = cells[idx_t]
                t: float | int = int(cell) if is_ns and cell.isdigit() else float(cell)
            except (ValueError, IndexError):
                t = float("nan")
            try:
                q = tuple(float(cells[i]) for i in idx_q)
            except (ValueError, IndexError):
                q = nan4
            yield Row(n, t, q)  # type: ignore[arg-type]

    return is_ns, rows()


def _echo_rows(name: str, layout, first_line: int, first: str, lines) -> Iterator[Row]:
    """Rows of ``ros2 topic echo --csv`` output, the first one already read."""
    from pdmp_cli.io import rostext

    def one(n: int, text: str) -> Row:
        t, q, _ = rostext.parse_rows(name, [(n, text.split(","))], layout)
        return Row(n, int(t[0]), tuple(float(v) for v in q[0]))  # type: ignore[arg-type]

    yield one(first_line, first)
    for n, raw in lines:
        if raw.strip():
            yield one(n, raw.strip())


def _decoded(stream: BinaryIO, name: str) -> Iterator[tuple[int, str]]:
    """``(line number, text)`` of each line as it arrives; a line that is not UTF-8 is refused,
    naming it."""
    for n, raw in enumerate(stream, start=1):
        try:
            yield n, raw.decode("utf-8")
        except UnicodeDecodeError:
            raise InputError(
                f"{name}: line {n} is not UTF-8 text; expected CSV rows t,qw,qx,qy,qz"
            ) from None


def iter_snapshots(
    stream: BinaryIO,
    name: str,
    *,
    checkpoint_s: float | None,
    columns: str | None = None,
    msg_type: str | None = None,
    notes: list | None = None,
) -> Iterator[Snapshot]:
    """Snapshots of a growing CSV: every ``checkpoint_s`` seconds of data, and at the end."""
    is_ns, rows = iter_rows(stream, name, columns=columns, msg_type=msg_type, notes=notes)
    ts: list[float | int] = []
    qs: list[list[float]] = []
    lines: list[int] = []
    next_at: float | None = None
    for row in rows:
        t = row.t
        ts.append(t)
        qs.append(list(row.q_wxyz))
        lines.append(row.line)
        if checkpoint_s is not None and np.isfinite(t):
            t_rel = float(t - ts[0]) * (1e-9 if is_ns else 1.0)  # ints: exact until subtracted
            if next_at is None:
                next_at = checkpoint_s
            if t_rel >= next_at:
                # The next checkpoint is checkpoint_s of data after this one: a time jump (or a
                # refused fit) does not turn every later row into a checkpoint.
                while next_at <= t_rel:
                    next_at += checkpoint_s
                yield _snapshot(ts, qs, lines, is_ns, final=False)
    yield _snapshot(ts, qs, lines, is_ns, final=True)


def _snapshot(
    ts: list[float | int], qs: list[list[float]], lines: list[int], is_ns: bool, *, final: bool
) -> Snapshot:
    if is_ns and all(isinstance(v, int) for v in ts):
        t = np.asarray(ts, dtype=np.int64)  # nanoseconds stay int64 until subtracted
    else:
        t = np.asarray(ts, dtype=float)
    return Snapshot(
        t=t,
        q_wxyz=np.asarray(qs, dtype=float).reshape(-1, 4),
        lines=np.asarray(lines, dtype=np.int64),
        final=final,
    )
