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
from pdmp_cli.io.tabular import find_columns, sniff_delimiter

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
    stream: BinaryIO, name: str, *, columns: str | None = None
) -> tuple[bool, Iterator[Row]]:
    """Read the header of a CSV stream (columns found as for a whole file), then its rows as they
    arrive. Returns whether times are integer nanoseconds, and the row iterator."""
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
    stream: BinaryIO, name: str, *, checkpoint_s: float | None, columns: str | None = None
) -> Iterator[Snapshot]:
    """Snapshots of a growing CSV: every ``checkpoint_s`` seconds of data, and at the end."""
    is_ns, rows = iter_rows(stream, name, columns=columns)
    ts: list[float] = []
    qs: list[list[float]] = []
    lines: list[int] = []
    next_at: float | None = None
    for row in rows:
        t = float(row.t)
        ts.append(t)
        qs.append(list(row.q_wxyz))
        lines.append(row.line)
        if checkpoint_s is not None and np.isfinite(t):
            t_rel = (t - ts[0]) * (1e-9 if is_ns else 1.0)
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
    ts: list[float], qs: list[list[float]], lines: list[int], is_ns: bool, *, final: bool
) -> Snapshot:
    t = np.asarray(ts, dtype=float)
    if is_ns and np.all(np.isfinite(t)):
        t = t.astype(np.int64)
    return Snapshot(
        t=t,
        q_wxyz=np.asarray(qs, dtype=float).reshape(-1, 4),
        lines=np.asarray(lines, dtype=np.int64),
        final=final,
    )
