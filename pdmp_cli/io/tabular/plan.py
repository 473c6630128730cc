"""A text file's reading plan: delimiter, header rows, columns, time unit, field counts."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from pdmp_cli.core import stats
from pdmp_cli.core.errors import InputError, Message, option
from pdmp_cli.io.tabular.columns import (
    _DECIMAL_COMMA,
    _field_row,
    _groups_tell_apart,
    _has_groups,
    _joined_header,
    _preamble,
    _split,
    _text_columns,
    find_columns,
    is_number,
    sniff_delimiter,
)
from pdmp_cli.io.tabular.files import _lines
from pdmp_cli.io.tabular.timeunits import (
    TIME_UNITS,
    WRAPPING_TICKS,
    epoch_note,
    guess_time_unit,
    likely_unit,
    unwrapped,
)


@dataclass(frozen=True)
class RawSamples:
    """Columns as read, before validation.

    Attributes
    ----------
    name : str, the input's name for messages (``<stdin>`` for ``-``)
    t : ndarray, shape (n,), float seconds or int64 nanoseconds
    q_wxyz : ndarray, shape (n, 4), w x y z, not normalised
    sha256 : str, of the input bytes
    row_offset : int, file line number of data row 0, or the line number of every row
    p_xyz : ndarray, shape (n, 3), or None, positions where the file has one unambiguous set
    others : dict of column name to float array (n,), the file's other numeric columns (NaN where
        a cell is not a number), when asked for (``pdmp check`` checks them all); else None
    columns : the names of the columns read: time, w, x, y, z (and x, y, z of a position)
    header_rows : lines of header (2: group names over field names, joined as ``group.field``)
    layout : for a headerless file, what its columns were read as (``TUM``, or ``ros2 topic
        echo --csv of TYPE``)
    """

    name: str
    t: np.ndarray
    q_wxyz: np.ndarray
    sha256: str
    row_offset: int | np.ndarray
    p_xyz: np.ndarray | None = None
    notes: tuple[str, ...] = ()
    others: dict[str, np.ndarray] | None = None
    columns: tuple[str, ...] = ()
    header_rows: int = 1
    layout: str = ""  # a headerless layout: "TUM" or "CSV rows of ros2 topic echo, TYPE"

    @property
    def t_s(self) -> np.ndarray:
        """Float seconds from the first row (int64 nanoseconds subtracted before converting)."""
        return self.seconds_from(self.t[0] if len(self.t) else 0)

    def seconds_from(self, origin: float | int) -> np.ndarray:
        """Float seconds from ``origin`` (a raw time in ``t``'s unit, e.g. the first row of an
        earlier piece); int64 nanoseconds are subtracted before they become floats."""
        scale = 1e-9 if self.t.dtype.kind in "iu" else 1.0
        return (self.t - self.t.dtype.type(origin)).astype(float) * scale


def echo_layout_for(head: list[str], msg_type: str | None, fmt: str, columns: str | None):
    """The ``ros2 topic echo --csv`` layout to read a text input by (its first lines ``head``):
    ``msg_type``'s, or one detected from a headerless first row (auto format, no ``--columns``),
    or None. The whole-file and the line-by-line readers both decide by this."""
    from pdmp_cli.io import rostext

    if msg_type is not None:
        try:
            return rostext.echo_layout(msg_type)
        except InputError as exc:
            raise exc.prefixed(f"{option('msg_type', msg_type)}: ") from None
    if fmt != "auto" or columns is not None:
        return None
    first = next((ln for ln in head if ln.strip()), "")
    cells = first.strip().split(",")
    if len(cells) < 7 or first.lstrip().startswith("#"):
        return None
    if not is_number(cells[0]):  # a header row names its first column
        return None
    return rostext.detect_layout(cells)


def _refuse_repeated_header(name: str, data: bytes, plan: _CsvPlan) -> None:
    """Refuse the header line met again among the rows (files joined by ``cat``): its cells
    would read as a row of missing values."""
    lines = _lines(data, plan.data_line + 1)
    if len(lines) <= plan.first:
        return
    header = lines[plan.first].strip().encode()
    if not header:
        return
    start = 0
    for _ in range(plan.data_line):
        start = data.find(b"\n", start) + 1
        if start == 0:
            return
    at = data.find(b"\n" + header, start - 1)
    while at >= 0:
        end = at + 1 + len(header)
        if data[end : end + 1] in (b"", b"\n", b"\r") or data[end : end + 2] == b"\r\n":
            line = data.count(b"\n", 0, at + 1) + 1
            raise InputError(
                f"{name}: line {line} repeats the header (files joined one after another?): "
                "remove it, or split the file there"
            )
        at = data.find(b"\n" + header, at + 1)


def _check_field_counts(name: str, data: bytes, plan: _CsvPlan, block: int = 1 << 22) -> None:
    """Refuse a row whose field count differs from the header's: pandas would shift its values
    into the wrong columns without a word (``t,qw,0,qx,qy,qz`` under a 5-name header).

    Counts the separator per line over the bytes, vectorised, a block at a time; blank lines
    (rows of missing values) are left to the validation. Single-byte separators only.
    """
    if len(plan.sep) != 1:
        return
    sep, want = ord(plan.sep), plan.n_fields - 1
    start = 0
    for _ in range(plan.data_line):  # skip the header line(s)
        start = data.find(b"\n", start) + 1
        if start == 0:
            return
    line_no = plan.data_line + 1
    while start < len(data):
        stop = data.find(b"\n", min(len(data), start + block))
        stop = len(data) if stop < 0 else stop + 1
        chunk = np.frombuffer(data, dtype=np.uint8, count=stop - start, offset=start)
        ends = np.flatnonzero(chunk == 10)
        if len(ends) == 0 or ends[-1] != len(chunk) - 1:
            ends = np.append(ends, len(chunk))
        firsts = np.concatenate([[0], ends[:-1] + 1])
        at = np.flatnonzero(chunk == sep)  # separator positions: counted per line by bisection
        seps = np.searchsorted(at, ends) - np.searchsorted(at, firsts)
        blank = ends - firsts <= 1  # "" or a lone "\r"
        bad = np.flatnonzero((seps != want) & ~blank)
        if len(bad):
            k = int(bad[0])
            raise InputError(
                f"{name}: line {line_no + k} has {int(seps[k]) + 1} fields, the header "
                f"{plan.n_fields}: its values would land in the wrong columns; fix the row or "
                "the header"
            )
        line_no += len(ends)
        start = stop


def _time_notes(plan: _CsvPlan, frame: Any, t: np.ndarray, unit: str) -> tuple[str, ...]:
    """The note that announces a guessed time unit (``unit``), with how to override it."""
    if plan.time_unit is not None or len(t) < 2:
        return ()
    column = frame[plan.t_col]
    if column.dtype.kind in "iu" or unit != "s":
        return (epoch_note(plan.t_col, unit, column.dtype.kind in "iu"),)
    t_num = np.asarray(t, dtype=float)
    steps = np.diff(t_num[np.isfinite(t_num)])
    step = float(stats.median(steps)) if len(steps) else 0.0
    if step >= 0.5:
        return (
            Message(
                f"read column {plan.t_col!r} as seconds: samples {step:.6g} s apart; if the "
                f"times are another unit, pass {option('time_unit', likely_unit(step))}"
            ),
        )
    return ()


@dataclass(frozen=True)
class _CsvPlan:
    """Where the rows of a headed CSV are and which columns pdmp reads (from its first lines)."""

    first: int  # 0-based line index of the (first) header line
    sep: str
    n_fields: int
    t_col: str
    q_cols: list[str]
    p_cols: list[str] | None
    time_unit: str | None  # declared by the header or --time-unit; None: from the values
    name: str = ""
    others: tuple[str, ...] = ()  # the remaining columns, read when asked for
    names: tuple[str, ...] = ()  # every column's name (two header rows: joined)
    header_rows: int = 1
    notes: tuple[str, ...] = ()  # what the plan chose that the user must hear

    @property
    def data_line(self) -> int:
        """0-based line index of the first row of data."""
        return self.first + self.header_rows

    @property
    def wanted(self) -> list[str]:
        return [self.t_col, *self.q_cols, *(self.p_cols or []), *self.others]

    def other_columns(self, frame) -> dict[str, np.ndarray]:
        """The :attr:`others` that hold numbers, as floats (a cell that is not a number: NaN);
        a column of text (a frame id, a label) is left out."""
        out = {}
        for col in self.others:
            series = frame[col]
            if series.dtype.kind not in "iuf":
                import pandas as pd

                series = pd.to_numeric(series.astype(str).str.strip(), errors="coerce")
                if not series.notna().any():
                    continue
            out[col] = np.asarray(series, dtype=float)
        return out

    def samples(
        self, frame, unit: str | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """``t``, ``q`` (n, 4) and ``p`` (n, 3) or None from parsed rows: ``t`` int64
        nanoseconds for integer stamps in ms/us/ns, else float seconds. ``unit`` overrides the
        decision (a continued chunk keeps the first chunk's)."""

        def numeric(col: str):  # -> ndarray or pandas Series of numbers
            series = frame[col]
            if series.dtype.kind in "iuf":
                return series
            import pandas as pd

            text = series.astype(str).str.strip()
            values = pd.to_numeric(text, errors="coerce")
            failed = text[values.isna() & series.notna()]
            if len(failed) and failed.str.fullmatch(_DECIMAL_COMMA).mean() > 0.5:
                raise InputError(
                    f"{self.name}: column {col!r} holds numbers with a decimal comma (e.g. "
                    f"{failed.iloc[0]!r}); pdmp reads a decimal point: convert the file (e.g. "
                    "sed 's/,/./g' on a ';'-separated file)"
                )
            return values

        q = _stacked([numeric(c) for c in self.q_cols]).astype(float, copy=False)
        t_num = numeric(self.t_col)
        integral = t_num.dtype.kind in "iu"
        unit = unit or self.unit_of(t_num)
        if integral and unit != "s":
            ticks = np.asarray(t_num, dtype=np.int64)
            if unit in WRAPPING_TICKS:
                ticks = unwrapped(ticks, WRAPPING_TICKS[unit])
            t = ticks * np.int64(round(TIME_UNITS[unit] * 1e9))
        else:
            t = np.asarray(t_num, dtype=float) * TIME_UNITS[unit]
        p = None
        if self.p_cols is not None:
            p = _stacked([numeric(c) for c in self.p_cols]).astype(float, copy=False)
        return t, q, p

    def unit_of(self, t_num) -> str:
        """The time unit: the declared one, else :func:`guess_time_unit` from the values."""
        if self.time_unit is not None:
            return self.time_unit
        return guess_time_unit(self.name, self.t_col, t_num)


def csv_plan(
    name: str,
    data: bytes,
    columns: str | None,
    fmt: str,
    time: str,
    time_unit: str | None = None,
    others: bool = False,
) -> _CsvPlan:
    """Find the header line, the delimiter and the columns from the first lines of ``data``."""
    lines = _lines(data, 4096)
    first = next((i for i, line in enumerate(lines) if line.strip()), None)
    if first is None and len(lines) == 4096:
        lines = _lines(data)
        first = next((i for i, line in enumerate(lines) if line.strip()), None)
    if first is None:
        raise InputError(f"{name}: empty file, expected a CSV trajectory with a header row")
    preamble = _preamble(lines, first)
    notes: list = []
    if preamble is not None:
        skipped = lines[first].strip()
        notes.append(
            Message(
                f"skipped lines {first + 1}-{preamble[0]} before the header, an export's "
                f"preamble (line {first + 1}: {skipped[:40]!r}"
                f"{'...' if len(skipped) > 40 else ''})"
            )
        )
        first = preamble[0]
    header_line = lines[first]
    sep = sniff_delimiter(header_line)
    if sep is None:
        raise InputError(
            f"{name}: line {first + 1} has a single column; expected a header such as "
            "t,qw,qx,qy,qz (comma, semicolon, tab or space separated)"
        )
    cells = re.split(sep, header_line.strip()) if sep == r"\s+" else header_line.split(sep)
    if all(is_number(c) for c in cells if c.strip()):
        raise InputError(
            f"{name}: no header row (line {first + 1} is numbers); expected column names such as "
            "t,qw,qx,qy,qz"
        )
    header_names = [c.strip() if sep == r"\s+" else c for c in cells]
    header_rows = 1
    below = _field_row(lines, first + 1, sep, len(cells))
    if below is not None and (
        _has_groups(header_names, below)
        or _groups_tell_apart(header_names, below)
        or (preamble is not None and preamble[1] == 2)
    ):
        header_names, header_rows = _joined_header(header_names, below), 2
    n_fields = len(cells)
    data_cells = _split(lines[first + header_rows], sep) if first + header_rows < len(lines) else []
    if not header_names[-1].strip() and len(data_cells) == n_fields - 1:
        # The header ends with a separator the rows do not have (``...;X;Y;Z;``).
        header_names, n_fields = header_names[:-1], n_fields - 1
    if len(header_names) != len(set(header_names)):
        twice = sorted({h for h in header_names if header_names.count(h) > 1})
        fix = (
            "the export holds several sets under one name (rigid bodies or sensors?): export "
            "one per file"
            if header_rows == 2 or preamble is not None
            else f"rename them, or name the columns to read with "
            f"{option('columns', 'time,w,x,y,z')}"
        )
        raise InputError(
            f"{name}: duplicate column names in the header ({', '.join(map(repr, twice))}); {fix}"
        )
    text = _text_columns(header_names, lines[first + header_rows : first + header_rows + 8], sep)
    t_col, q_cols, unit, p_cols = find_columns(name, header_names, columns, time, text, notes)
    if fmt == "euroc":
        unit = "ns"
    if time_unit is not None:
        unit = time_unit
    used = {t_col, *q_cols, *(p_cols or [])}
    rest = tuple(h for h in header_names if h not in used) if others else ()
    return _CsvPlan(
        first,
        sep,
        n_fields,
        t_col,
        q_cols,
        p_cols,
        unit,
        name,
        rest,
        tuple(header_names),
        header_rows,
        tuple(notes),
    )


def _stacked(columns: list) -> np.ndarray:
    """``np.column_stack(columns)``; when the columns already are, in order, the columns of one
    array (as :func:`_parse_native` writes them), that array itself: no copy of a million rows."""
    base = getattr(columns[0], "base", None)
    if isinstance(base, np.ndarray) and base.ndim == 2 and base.shape[1] == len(columns):
        whole = base[: len(columns[0])]
        if all(
            isinstance(c, np.ndarray)
            and c.base is base
            and c.shape == whole[:, j].shape
            and c.strides == whole[:, j].strides
            and c.__array_interface__["data"][0] == whole[:, j].__array_interface__["data"][0]
            for j, c in enumerate(columns)
        ):
            return whole
    return np.column_stack(columns)
