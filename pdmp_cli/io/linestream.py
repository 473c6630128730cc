"""Reading a CSV trajectory row by row as it arrives (``pdmp fit - --online``).

The header is read first and its columns found as for a whole file; every later line is parsed on
arrival. :class:`RowStream` yields the samples so far whenever ``checkpoint_s`` seconds of data have
accumulated, and once more at the end of the input.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import BinaryIO

import numpy as np

from pdmp_cli.core.errors import InputError
from pdmp_cli.io.tabular import (
    TIME_UNITS,
    WRAPPING_TICKS,
    csv_plan,
    echo_layout_for,
    epoch_note,
    guess_time_unit,
    is_data_row,
)

NS_PER = {"ms": 10**6, "us": 10**3, "ns": 1, "100us": 10**5}
"""Nanoseconds per unit of an integer stamp (seconds stay floats, as the file reader keeps them)."""

__all__ = ["Row", "Snapshot", "iter_rows", "iter_snapshots"]


@dataclass(frozen=True)
class Snapshot:
    """All rows read so far: times (int64 ns when every stamp is an integer in ms, us or ns,
    else float seconds), quaternions w x y z, line numbers, final?"""

    t: np.ndarray
    q_wxyz: np.ndarray
    lines: np.ndarray
    final: bool


@dataclass(frozen=True)
class Row:
    """One parsed row: its line number, time (int nanoseconds for an integer stamp in ms, us or
    ns, else float seconds: the file reader's rule; NaN where unreadable), quaternion w x y z
    (NaN where unreadable), and what is wrong with its layout (None: nothing)."""

    line: int
    t: float | int
    q_wxyz: tuple[float, float, float, float]
    problem: str | None = None


def iter_rows(
    stream: BinaryIO,
    name: str,
    *,
    columns: str | None = None,
    msg_type: str | None = None,
    time_unit: str | None = None,
    notes: list | None = None,
) -> Iterator[Row]:
    """Read the header of a CSV stream, then its rows as they arrive: the file reader's rules
    applied row by row (:func:`pdmp_cli.io.tabular.csv_plan` finds the delimiter, a two-row
    header and the columns from the header and the line after it; the time unit is
    ``time_unit``, else the header's, else decided by the first stamp as for a file; a row whose
    field count differs from the header's is a bad row).

    Headerless ``ros2 topic echo --csv`` rows are read by the layout of ``msg_type``, or of the
    one known stamped type the first row fits (a note is appended to ``notes``); their times are
    integer nanoseconds."""
    from pdmp_cli.io import rostext

    lines = _decoded(stream, name)
    head: list[tuple[int, str]] = []
    for n, raw in lines:
        if raw.strip():
            head.append((n, raw))
            break
    if not head:
        raise InputError(f"{name}: empty input, expected a CSV header such as t,qw,qx,qy,qz")
    header = head[0][1].strip().lstrip("\ufeff")  # a byte-order mark, as the file reader takes
    layout = echo_layout_for([header], msg_type, "auto", columns)  # the file reader's rule
    if layout is not None and msg_type is None and notes is not None:
        notes.append(rostext.detected_note(layout))
    if layout is not None:
        return _echo_rows(name, layout, head[0][0], header, lines)
    # The lines up to the first row of numbers: a second header row, or an export's preamble
    # before the header (as the file reader finds them), at most PREAMBLE_LINES.
    if not is_data_row(header, leading=True):
        for n, raw in lines:
            head.append((n, raw))
            if is_data_row(raw, leading=True) or len(head) >= PREAMBLE_LINES:
                break
    text = "".join(raw if raw.endswith("\n") else raw + "\n" for _, raw in head)
    plan = csv_plan(name, text.lstrip("\ufeff").encode(), columns, "csv", "header", time_unit)
    if notes is not None:
        notes.extend(plan.notes)
    rest = [(n, raw) for n, raw in head[plan.first + plan.header_rows :] if raw.strip()]
    return _csv_rows(name, plan, rest, lines, notes)


PREAMBLE_LINES = 64
"""Most lines read before a stream's first row of numbers to find its header."""


def _csv_rows(
    name: str, plan, first: list[tuple[int, str]], lines, notes: list | None
) -> Iterator[Row]:
    import itertools

    sep = plan.sep
    split = (lambda s: s.split()) if sep == r"\s+" else (lambda s: s.rstrip("\r\n").split(sep))
    names = list(plan.names)
    idx_t = names.index(plan.t_col)
    idx_q = [names.index(c) for c in plan.q_cols]
    i0, i1, i2, i3 = idx_q
    want = plan.n_fields
    nan4 = (float("nan"),) * 4
    unit = plan.time_unit
    wraps, last_tick = 0, None  # a wrapping tick counter's turns so far
    for n, raw in itertools.chain(first, lines):
        if not raw.strip():
            continue
        cells = split(raw.strip()) if sep == r"\s+" else split(raw)
        if len(cells) != want and sep != r"\s+":
            yield Row(
                n,
                float("nan"),
                nan4,
                f"{len(cells)} fields, the header {want}: its values would land in the wrong "
                "columns",
            )
            continue
        # Plain lines (ASCII, no quotes or digit separators) take float() as it is.
        plain = raw.isascii() and "_" not in raw and '"' not in raw
        number = float if plain else _number
        cell = (
            (cells[idx_t].strip() if plain else _unquoted(cells[idx_t]))
            if idx_t < len(cells)
            else ""
        )
        is_int = cell.isascii() and (cell.isdigit() or (cell[:1] in "+-" and cell[1:].isdigit()))
        if unit is None and cell:
            try:
                value = int(cell) if is_int else number(cell)
            except ValueError:
                value = None
            if value is not None and value == value:
                unit = _first_unit(name, plan.t_col, value, is_int, notes)
        t: float | int
        try:
            if is_int and unit not in (None, "s"):
                tick = int(cell)
                if unit in WRAPPING_TICKS:  # the file reader's unwrapping, a row at a time
                    if last_tick is not None and tick + wraps - last_tick < -(
                        WRAPPING_TICKS[unit] // 2
                    ):
                        wraps += WRAPPING_TICKS[unit]
                    tick += wraps
                    last_tick = tick
                t = tick * NS_PER[unit]
            else:
                t = number(cell) * TIME_UNITS[unit or "s"] if cell else float("nan")
        except ValueError:
            what = f"{cell[:12]!r}... ({len(cell)} characters)" if len(cell) > 40 else repr(cell)
            yield Row(n, float("nan"), nan4, f"time {what} is not a number")
            continue
        except OverflowError:
            t = float("nan")
        if t in (math.inf, -math.inf) and cell.lstrip("+-").lower() not in ("inf", "infinity"):
            yield Row(
                n,
                float("nan"),
                nan4,
                f"time {cell[:12]!r}... ({len(cell)} characters) is too large for a number",
            )
            continue
        try:
            if plain:
                q = (float(cells[i0]), float(cells[i1]), float(cells[i2]), float(cells[i3]))
            else:
                raise ValueError
        except ValueError:
            try:
                q = tuple(  # type: ignore[assignment]
                    _number(_unquoted(cells[i])) if cells[i].strip() else float("nan")
                    for i in idx_q
                )
            except ValueError:
                bad = next(c for c in (cells[i] for i in idx_q) if not _is_number(c))
                yield Row(
                    n, float("nan"), nan4, f"quaternion value {bad.strip()[:40]!r} is not a number"
                )
                continue
        yield Row(n, t, q)  # type: ignore[arg-type]


def _unquoted(cell: str) -> str:
    """A cell without its spaces and one pair of double quotes (``"2.495"``, as the file reader
    reads it)."""
    cell = cell.strip()
    if len(cell) >= 2 and cell[0] == cell[-1] == '"':
        return cell[1:-1].strip()
    return cell


def _number(cell: str) -> float:
    """A decimal number as the file reader reads one: ASCII, no digit separators (Python's
    ``float`` alone takes ``1_0`` and full-width digits)."""
    if not cell.isascii() or "_" in cell:
        raise ValueError(cell)
    return float(cell)


def _is_number(cell: str) -> bool:
    try:
        _number(_unquoted(cell))
    except ValueError:
        return False
    return True


def _echo_rows(name: str, layout, first_line: int, first: str, lines) -> Iterator[Row]:
    """Rows of ``ros2 topic echo --csv`` output, the first one already read."""
    from pdmp_cli.io import rostext

    frame: str | None = None  # the first row's header.frame_id: every row must keep it

    def one(n: int, text: str) -> Row:
        nonlocal frame
        t, q, _, frame = rostext.parse_rows(name, [(n, text.split(","))], layout, frame)
        return Row(n, int(t[0]), tuple(float(v) for v in q[0]))  # type: ignore[arg-type]

    yield one(first_line, first)
    for n, raw in lines:
        if raw.strip():
            yield one(n, raw.strip())


MAX_LINE_BYTES = 1 << 20
"""Longest line a stream may send (1 MiB): a row of a trajectory is under a hundred bytes, and a
longer line is read no further than this."""


def _decoded(stream: BinaryIO, name: str) -> Iterator[tuple[int, str]]:
    """``(line number, text)`` of each line as it arrives; a line that is not UTF-8, or longer
    than :data:`MAX_LINE_BYTES`, is refused, naming it. A stream with a file descriptor is read
    in pieces of what has arrived (:class:`Arrivals` then says whether another line is waiting);
    others line by line."""
    lines = iter(stream if isinstance(stream, Arrivals) else Arrivals.of(stream))
    n = 0
    while True:
        try:
            raw = next(lines)
        except StopIteration:
            return
        except LineTooLong:
            raise InputError(
                f"{name}: line {n + 1} is longer than {MAX_LINE_BYTES >> 20} MiB; expected CSV "
                "rows t,qw,qx,qy,qz"
            ) from None
        n += 1
        try:
            yield n, raw.decode("utf-8")
        except UnicodeDecodeError:
            raise InputError(
                f"{name}: line {n} is not UTF-8 text; expected CSV rows t,qw,qx,qy,qz"
            ) from None


class Arrivals:
    """The lines of a byte stream as they arrive, and whether a whole line is already waiting
    (:meth:`waiting`): a writer may then hold its output until the input pauses, one flush for
    a burst instead of one per row, while a live row-by-row stream is still answered at once.
    Lines keep their ``\n``; one longer than :data:`MAX_LINE_BYTES` raises :class:`InputError`
    (as :class:`LineTooLong`) without being read further."""

    def __init__(self, fd: int | None, stream: BinaryIO, name: str = "input") -> None:
        self._fd, self._stream, self.name = fd, stream, name
        self._buf = bytearray()
        self._pos = 0
        self._eof = False

    @classmethod
    def of(cls, stream: BinaryIO, name: str = "input") -> Arrivals:
        """``stream``'s lines, read through its own buffer."""
        return cls(None, stream, name)

    @classmethod
    def direct(cls, stream: BinaryIO, name: str = "input") -> Arrivals:
        """Reading ``stream``'s file descriptor directly where it has one: only for a stream
        nothing has read from yet (its own buffer would hold what was read)."""
        try:
            fd = stream.fileno()
        except (AttributeError, OSError, ValueError):
            fd = None
        return cls(fd, stream, name)

    def waiting(self) -> bool:
        """Whether a whole line has arrived and not been taken yet."""
        return self._buf.find(b"\n", self._pos) >= 0

    def __iter__(self) -> Iterator[bytes]:
        if self._fd is None:
            while True:
                raw = self._stream.readline(MAX_LINE_BYTES + 1)
                if not raw:
                    return
                if len(raw) > MAX_LINE_BYTES:
                    raise LineTooLong()
                yield raw
        import os

        while True:
            end = self._buf.find(b"\n", self._pos)
            if end >= 0:
                line = bytes(self._buf[self._pos : end + 1])
                self._pos = end + 1
                if len(line) > MAX_LINE_BYTES:
                    raise LineTooLong()
                yield line
                continue
            if self._eof:
                if self._pos < len(self._buf):
                    line = bytes(self._buf[self._pos :])
                    self._pos = len(self._buf)
                    yield line
                return
            del self._buf[: self._pos]
            self._pos = 0
            if len(self._buf) > MAX_LINE_BYTES:
                raise LineTooLong()
            chunk = os.read(self._fd, 1 << 16)
            if chunk:
                self._buf += chunk
            else:
                self._eof = True


class LineTooLong(InputError):
    """A line longer than :data:`MAX_LINE_BYTES`."""

    def __init__(self) -> None:
        super().__init__(f"a line is longer than {MAX_LINE_BYTES >> 20} MiB")


def iter_snapshots(
    stream: BinaryIO,
    name: str,
    *,
    checkpoint_s: float | None,
    columns: str | None = None,
    msg_type: str | None = None,
    time_unit: str | None = None,
    notes: list | None = None,
) -> Iterator[Snapshot]:
    """Snapshots of a growing CSV: every ``checkpoint_s`` seconds of data, and at the end. A row
    with a bad layout is refused, naming its line."""
    rows = iter_rows(
        stream, name, columns=columns, msg_type=msg_type, time_unit=time_unit, notes=notes
    )
    ts: list[float | int] = []
    qs: list[list[float]] = []
    lines: list[int] = []
    next_at: float | None = None
    for row in rows:
        if row.problem is not None:
            raise InputError(
                f"{name}: line {row.line} has {row.problem}; fix the row or the header"
            )
        t = row.t
        ts.append(t)
        qs.append(list(row.q_wxyz))
        lines.append(row.line)
        if checkpoint_s is not None and t == t and abs(t) != float("inf"):
            t_rel = seconds_between(ts[0], t)
            if next_at is None:
                next_at = checkpoint_s
            if t_rel >= next_at:
                # The next checkpoint is checkpoint_s of data after this one: a time jump (or a
                # refused fit) does not turn every later row into a checkpoint.
                while next_at <= t_rel:
                    next_at += checkpoint_s
                yield _snapshot(ts, qs, lines, final=False)
    yield _snapshot(ts, qs, lines, final=True)


def _first_unit(name: str, column: str, value: float | int, is_int: bool, notes) -> str:
    """The unit of an undeclared time column from its first stamp, by the file reader's rule (an
    epoch 2000-2100 in exactly one unit, announced); other floats, and an integer that is no
    epoch (the column may go on in decimals), are seconds."""
    try:
        kind = np.int64 if is_int else float
        unit = guess_time_unit(name, column, np.array([value, value], dtype=kind))
    except (InputError, OverflowError):
        return "s"
    if (is_int or unit != "s") and notes is not None:
        notes.append(epoch_note(column, unit, is_int))
    return unit


def seconds_between(t0: float | int, t: float | int) -> float:
    """``t - t0`` in seconds, for two :attr:`Row.t` values (int nanoseconds subtracted exactly,
    as the file reader subtracts them)."""
    if isinstance(t0, int) and isinstance(t, int):
        return float(t - t0) * 1e-9
    return float(_seconds(t) - _seconds(t0))


def _seconds(t: float | int) -> float:
    return float(t) * 1e-9 if isinstance(t, int) else t


def _snapshot(
    ts: list[float | int], qs: list[list[float]], lines: list[int], *, final: bool
) -> Snapshot:
    if ts and all(isinstance(v, int) for v in ts):
        t = np.asarray(ts, dtype=np.int64)  # nanoseconds stay int64 until subtracted
    else:
        t = np.asarray([_seconds(v) for v in ts], dtype=float)
    return Snapshot(
        t=t,
        q_wxyz=np.asarray(qs, dtype=float).reshape(-1, 4),
        lines=np.asarray(lines, dtype=np.int64),
        final=final,
    )
