"""CSV trajectories in and out.

Reading finds the columns by header name (case-insensitive, units in brackets ignored): a time
column (``t``, ``time``, ``time_s``, ``timestamp``, ... in seconds; ``t_ns``, ``timestamp [ns]``
... in nanoseconds) and one complete quaternion family ``<prefix>w, <prefix>x, <prefix>y,
<prefix>z`` in any order (``qw..qz``, ``w..z``, ``orientation.w..``, ``q_RS_w [] ..``). The
quaternion leaves this module as ``[w, x, y, z]``; times as given (int64 ns or float s) until
the trajectory subtracts.
"""

from __future__ import annotations

import codecs
import hashlib
import io
import math
import os
import re
import stat
import sys
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pdmp_cli.core import quaternion as quat
from pdmp_cli.core import stats
from pdmp_cli.core.errors import InputError, Message, option
from pdmp_cli.core.trajectory import Trajectory, trajectory_from_samples
from pdmp_cli.io.fastcsv import format_table

__all__ = [
    "RawSamples",
    "csv_piece",
    "looks_like_json",
    "read_bytes",
    "read_sample_chunks",
    "read_samples",
    "read_starts",
    "read_table",
    "read_trajectory",
    "rollout_csv_bytes",
    "rollouts_csv_bytes",
    "trajectory_csv_bytes",
    "tum_piece",
]

HEADER_STAMPS = ("field.header.stamp", "header.stamp")
LOG_STAMPS = ("%time",)
TIME_SECONDS = (
    "t",
    "time",
    "time_s",
    "t_s",
    "timestamp",
    "stamp",
    "sec",
    "secs",
    "seconds",
    "%time",
)
TIME_NANOSECONDS = ("t_ns", "time_ns", "timestamp_ns", "stamp_ns")
TIME_UNITS: dict[str, float] = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9, "100us": 1e-4}
"""Seconds per unit of a time column (``100us``: the 10 kHz ticks of Xsens' SampleTimeFine)."""

_TICK_COLUMNS = {"sampletimefine": "100us"}

WRAPPING_TICKS = {"100us": 1 << 32}
"""Tick counters that wrap around (SampleTimeFine is a 32-bit count: every 4.97 days)."""


def unwrapped(ticks: np.ndarray, modulus: int) -> np.ndarray:
    """A wrapping counter made monotonic: ``modulus`` added after each fall of more than half of
    it (a small step back stays one, refused later as such)."""
    if len(ticks) < 2:
        return ticks
    falls = np.diff(ticks) < -(modulus // 2)
    if not np.any(falls):
        return ticks
    return ticks + np.int64(modulus) * np.concatenate([[0], np.cumsum(falls)])


"""Time columns whose name fixes their unit: Xsens MT Manager exports count SampleTimeFine in
ticks of 100 us (its documented 10 kHz clock)."""
_UNIT_NAMES = {
    "s": "s",
    "sec": "s",
    "secs": "s",
    "seconds": "s",
    "ms": "ms",
    "msec": "ms",
    "milliseconds": "ms",
    "us": "us",
    "µs": "us",
    "μs": "us",
    "usec": "us",
    "microseconds": "us",
    "ns": "ns",
    "nsec": "ns",
    "nanoseconds": "ns",
}
_TIME_BASES = ("t", "time", "timestamp", "stamp")
_EPOCH_SECONDS = (9.466848e8, 4.1024448e9)
"""Unix seconds of 2000-01-01 and 2100-01-01: integer stamps in these bands, scaled by a unit,
are read as epochs of that unit; other integer stamps without a unit are refused."""
_POS_HINTS = ("p", "t", "pos", "position", "translation", "trans")
_DECIMAL_COMMA = r"[-+]?\d+,\d+(?:[eE][-+]?\d+)?"
_UNIT = re.compile(r"\s*[\[(]([^\])]*)[\])]\s*$")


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


def read_table(name: str, data: bytes, header: str, what: str) -> np.ndarray:
    """The numeric rows under the one-line ``header`` of a file pdmp wrote (a phase track, many
    rollouts), as an (n, columns) array; errors name the file and what it should be."""
    lines = _lines(data)
    columns = header.count(",") + 1
    try:
        table = np.loadtxt([ln for ln in lines[1:] if ln.strip()], delimiter=",", ndmin=2)
    except ValueError as exc:
        raise InputError(f"{name}: cannot read the {what}: {exc}") from None
    if table.shape[0] < 2 or table.shape[1] != columns:
        raise InputError(
            f"{name}: expected at least 2 rows {header}, got {table.shape[0]} x {table.shape[1]}"
        )
    return table


def display_name(source: str) -> str:
    return "<stdin>" if source == "-" else source


MODEL_MAX_BYTES = 64 << 20
"""Largest model file pdmp reads (a model of 1000 kernels is ~100 kB)."""
CONFIG_MAX_BYTES = 1 << 20
"""Largest YAML config pdmp reads."""


def read_bytes(source: str, *, limit: int | None = None, what: str = "file") -> bytes:
    """All bytes of a file, or of stdin for ``-``; missing files raise :class:`InputError`.

    With ``limit`` (models, configs, start files): only a regular file or stdin is read (a
    device such as /dev/zero or a FIFO would be read forever or block), and a larger one is
    refused before it is read whole, naming both sizes.
    """
    if limit is not None:
        return _read_bounded(source, limit, what)
    if source == "-":
        return stdin_bytes().read()
    try:
        return Path(source).read_bytes()
    except FileNotFoundError:
        raise InputError(f"{source}: no such file") from None
    except IsADirectoryError:
        raise InputError(f"{source}: is a directory, expected a file") from None
    except OSError as exc:
        raise InputError(f"{source}: cannot read: {exc.strerror}") from None


def _read_bounded(source: str, limit: int, what: str) -> bytes:
    def too_large(size: str) -> InputError:
        return InputError(
            f"{display_name(source)}: {size} bytes, more than a {what} can be ({limit} bytes)"
        )

    if source == "-":
        data = _read_upto(stdin_bytes(), limit + 1)
        if len(data) > limit:
            raise too_large(f"over {limit}")
        return data
    try:
        st = os.stat(source)
    except FileNotFoundError:
        raise InputError(f"{source}: no such file") from None
    except OSError as exc:
        raise InputError(f"{source}: cannot read: {exc.strerror}") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{source}: is a directory, expected a {what}")
    if not stat.S_ISREG(st.st_mode):
        raise InputError(
            f"{source}: not a regular file (a device or a pipe); expected a {what}, or - for stdin"
        )
    if st.st_size > limit:
        raise too_large(str(st.st_size))
    try:
        with open(source, "rb") as fh:
            data = _read_upto(fh, limit + 1)
    except OSError as exc:
        raise InputError(f"{source}: cannot read: {exc.strerror}") from None
    if len(data) > limit:  # it grew while we looked
        raise too_large(f"over {limit}")
    return data


def _read_upto(stream, most: int, piece: int = 1 << 22) -> bytes:
    """At most ``most`` bytes of ``stream``, read in pieces: ``read(most)`` reserves ``most``
    bytes at once, which a 4 GiB limit turns into a failure under a modest ``ulimit -v``."""
    parts, got = [], 0
    while got < most:
        chunk = stream.read(min(piece, most - got))
        if not chunk:
            break
        parts.append(chunk)
        got += len(chunk)
    return b"".join(parts)


def looks_like_json(data: bytes) -> bool:
    """Whether the content starts (after whitespace) like a JSON object."""
    return data.lstrip()[:1] == b"{"


def _normalise(name: str) -> tuple[str, str | None]:
    """Lower-cased header name without unit suffix, and the unit (``"ns"`` or ``None``)."""
    name = name.strip().lstrip("#").strip().lower()
    unit = None
    m = _UNIT.search(name)
    if m:
        unit = m.group(1).strip() or None
        name = name[: m.start()].strip()
    return name, unit


def time_unit_of(name: str, unit: str | None) -> str | None:
    """The unit a time column's header declares (``time [ms]``, ``t_us``, ``time_s``), or None
    when it does not (``t``, ``time``, ``timestamp``)."""
    if unit is not None and unit.lower() in _UNIT_NAMES:
        return _UNIT_NAMES[unit.lower()]
    if name in _TICK_COLUMNS:
        return _TICK_COLUMNS[name]
    base, _, suffix = name.rpartition("_")
    if base in _TIME_BASES and suffix in _UNIT_NAMES:
        return _UNIT_NAMES[suffix]
    if name in ("sec", "secs", "seconds"):
        return "s"
    return None


_CLOCK_NAMES = ("epoch", "elapsed", "elapsed_time", "time_elapsed", "unix_time", "unixtime")
"""Time columns that need their unit said: ``epoch (ms)``, ``elapsed (s)`` (IMU exports)."""


def _is_clock_name(name: str, unit: str | None) -> bool:
    return name in _CLOCK_NAMES and unit is not None and unit.lower() in _UNIT_NAMES


def _is_time_name(name: str) -> bool:
    base, _, suffix = name.rpartition("_")
    return (
        name in TIME_SECONDS
        or name in TIME_NANOSECONDS
        or name in _TICK_COLUMNS
        or (base in _TIME_BASES and suffix in _UNIT_NAMES)
    )


def likely_unit(step: float) -> str:
    """The unit (``ms``, ``us``, ``ns``) that makes a step of ``step`` "seconds" a sensor's
    (1 kHz to 0.1 Hz, nearest 10 ms), for a hint: a step of 1e7 is 10 ms in ns."""
    units = {"ms": 1e-3, "us": 1e-6, "ns": 1e-9}
    return min(units, key=lambda u: abs(math.log10(max(step * units[u], 1e-300)) + 2.0))


def epoch_unit(median: float) -> str | None:
    """The one unit (``s``, ``ms``, ``us``, ``ns``) whose Unix epoch of 2000-2100 holds a time
    of magnitude ``median``, or None (the four bands do not overlap)."""
    for unit, per_second in (("s", 1.0), ("ms", 1e3), ("us", 1e6), ("ns", 1e9)):
        lo, hi = _EPOCH_SECONDS[0] * per_second, _EPOCH_SECONDS[1] * per_second
        if lo <= median <= hi:
            return unit
    return None


def epoch_note(column: str, unit: str, integers: bool) -> Message:
    """The note of a time unit read off epoch values (:func:`epoch_unit`), with its override."""
    what = "integer times" if integers else "times"
    return Message(
        f"read the {what} of column {column!r} as Unix {unit} (they fall between 2000 and 2100 "
        f"only so); {option('time_unit')} overrides"
    )


def guess_time_unit(name: str, column: str, t_num: Any) -> str:
    """The unit of a time column that declares none: values that are a Unix epoch (2000-2100)
    in exactly one unit are in that unit (floats as integers: ``1.7e18`` is ns); other floats
    are seconds; other integers are refused."""
    kind = getattr(t_num, "dtype", np.dtype(object)).kind
    if len(t_num) < 2 or kind not in "iuf":
        return "s"  # too few samples to time anything, or text (each refused later as such)
    values = np.abs(np.asarray(t_num, dtype=float))
    values = values[np.isfinite(values)]
    median = float(stats.median(values)) if len(values) else 0.0
    unit = epoch_unit(median)
    if unit is not None:
        return unit
    if t_num.dtype.kind not in "iu":
        return "s"
    raise InputError(
        f"{name}: column {column!r} holds integer times around {median:.3g} without a unit: not "
        "seconds, ms, us or ns since 1970 (between 2000 and 2100), so pdmp cannot tell their "
        f"unit; say it with {option('time_unit')} (s, ms, us or ns; or a header such as "
        "'time [ms]' or t_ns)"
    )


def sniff_delimiter(header_line: str) -> str | None:
    """The separator of a header line: comma, semicolon, tab, else whitespace (or None)."""
    for sep in (",", ";", "\t"):
        if sep in header_line:
            return sep
    return r"\s+" if len(header_line.split()) > 1 else None


def find_columns(
    name: str,
    headers: list[str],
    columns: str | None,
    time: str = "header",
    text: frozenset[str] = frozenset(),
    notes: list | None = None,
) -> tuple[str, list[str], bool, list[str] | None]:
    """Time column, quaternion columns (w x y z), the time unit the header declares
    (``s``, ``ms``, ``us``, ``ns``, or None), and the position columns (x y z) when exactly one
    set is recognisable. ``text``: the columns whose first row holds text (a date, a label),
    never taken for time; where that leaves several time columns, the first that declares its
    unit is taken and ``notes`` gets a note naming the choice."""
    norm = {h: _normalise(h) for h in headers}
    if columns is not None:
        wanted = [c.strip().lower() for c in columns.split(",")]
        if len(wanted) != 5:
            raise InputError(
                f"{option('columns')}: expected 5 names 'time,w,x,y,z', got {len(wanted)} "
                f"({columns!r})"
            )
        lookup = {h.strip().lower(): h for h in headers} | {n: h for h, (n, _) in norm.items()}
        missing = [c for c in wanted if c not in lookup]
        if missing:
            raise InputError(
                f"{name}: {option('columns')} names {', '.join(missing)} not in the header "
                f"({', '.join(headers)})"
            )
        t_col = lookup[wanted[0]]
        q_cols = [lookup[c] for c in wanted[1:]]
        return (
            t_col,
            q_cols,
            time_unit_of(*norm[t_col]),
            _position_columns(norm, {t_col, *q_cols}, name),
        )

    named = [h for h, (n, u) in norm.items() if _is_time_name(n) or _is_clock_name(n, u)]
    time_cols = [h for h in named if h not in text]
    stamps = {
        kind: [h for h, (n, _) in norm.items() if n in names]
        for kind, names in (("header", HEADER_STAMPS), ("log", LOG_STAMPS))
    }
    if len(stamps["header"]) == 1 and len(stamps["log"]) == 1:
        # rostopic echo -p: the message's header stamp, or the log time with --time log.
        time_cols = stamps[time]
    elif stamps["header"] and not time_cols:
        time_cols = stamps["header"]
    if not time_cols and named:
        raise InputError(
            f"{name}: the time column{'s' if len(named) > 1 else ''} ({', '.join(named)}) "
            f"hold{'' if len(named) > 1 else 's'} text, not numbers; name a numeric one with "
            f"{option('columns', 'time,w,x,y,z')} or {option('time_unit')}"
        )
    if not time_cols:
        raise InputError(
            f"{name}: no time column: expected a header named one of "
            f"{', '.join(TIME_SECONDS[:5])} (seconds) or t_ns (nanoseconds); got "
            f"{', '.join(headers)}; use "
            f"{option('columns', 'time,w,x,y,z')}"
        )
    if len(time_cols) > 1:
        declared = [h for h in time_cols if time_unit_of(*norm[h]) is not None]
        if len(time_cols) == len(named) or not declared:
            raise InputError(
                f"{name}: ambiguous time column ({', '.join(time_cols)}); use "
                f"{option('columns', 'time,w,x,y,z')}"
            )
        time_cols = declared[:1]
        if notes is not None:
            skipped = [h for h in named if h in text]
            notes.append(
                Message(
                    f"time from column {declared[0]!r} (of {', '.join(map(repr, named))}; "
                    f"{', '.join(map(repr, skipped))} hold{'s' if len(skipped) == 1 else ''} "
                    f"text); {option('columns', 'time,w,x,y,z')} chooses another"
                )
            )
    t_col = time_cols[0]
    unit = time_unit_of(*norm[t_col])
    if norm[t_col][0] in HEADER_STAMPS + LOG_STAMPS:
        unit = "ns"  # rostopic echo -p stamps
    q_cols = _quaternion_columns(name, norm, {t_col}, notes)
    if norm[t_col][0] in _TICK_COLUMNS and notes is not None:
        notes.append(
            Message(
                f"read column {t_col!r} as Xsens ticks of 100 us (SampleTimeFine's 10 kHz "
                f"clock); {option('time_unit')} overrides"
            )
        )
    return t_col, q_cols, unit, _position_columns(norm, {t_col, *q_cols}, name)


def _numbered_families(
    norm: dict[str, tuple[str, str | None]], used: set[str]
) -> list[dict[str, str]]:
    """The complete ``<prefix>q0..q3`` families (``Quat_q0``, ``OriInc_q0``, ``q0``)."""
    families: dict[str, dict[str, str]] = {}
    for h, (n, _) in norm.items():
        m = re.fullmatch(r"(.*q)([0-3])", n) if h not in used else None
        if m:
            families.setdefault(m.group(1), {}).setdefault(m.group(2), h)
    return [f for f in families.values() if len(f) == 4]


def _numbered_quaternion(
    norm: dict[str, tuple[str, str | None]], used: set[str]
) -> list[str] | None:
    """The one ``<prefix>q0..q3`` family, in 0..3 order, or None."""
    complete = _numbered_families(norm, used)
    if len(complete) != 1:
        return None
    return [complete[0][c] for c in "0123"]


def _quaternion_columns(
    name: str,
    norm: dict[str, tuple[str, str | None]],
    used: set[str],
    notes: list | None = None,
) -> list[str]:
    """The one complete ``<prefix>w,x,y,z`` family (w x y z order), or a clear error."""
    families: dict[str, dict[str, str]] = {}
    twice: dict[str, tuple[str, str]] = {}  # prefix: the first pair of one name in two cases
    for h, (n, _) in norm.items():
        if h in used or not n or n[-1] not in "wxyz":
            continue
        family = families.setdefault(n[:-1], {})
        if n[-1] in family:  # qw and QW: one name in two cases
            twice.setdefault(n[:-1], (family[n[-1]], h))
            continue
        family[n[-1]] = h
    for prefix, (a, b) in twice.items():
        if "w" in families[prefix]:  # (x and X beside no w are positions: named there)
            raise InputError(
                f"{name}: columns {a!r} and {b!r} name the same quaternion component; "
                f"use {option('columns', 'time,w,x,y,z')}"
            )
    complete = {p: f for p, f in families.items() if len(f) == 4}
    numbered_sets = _numbered_families(norm, used)
    if len(complete) + len(numbered_sets) > 1:  # never guess between sets
        sets = [",".join(f[c] for c in "wxyz") for f in complete.values()]
        sets += [",".join(f[c] for c in "0123") for f in numbered_sets]
        raise InputError(
            f"{name}: ambiguous quaternion columns, {len(sets)} complete sets "
            f"({'; '.join(sets)}); use {option('columns', 'time,w,x,y,z')}"
        )
    if not complete:
        numbered = _numbered_quaternion(norm, used)
        if numbered is not None:
            if notes is not None:
                notes.append(
                    Message(
                        f"read {', '.join(numbered)} as w, x, y, z (q0 the scalar, as Xsens and "
                        f"the q0..q3 notation write it); {option('columns', 'time,w,x,y,z')} "
                        "reads another order"
                    )
                )
            return numbered
    if not complete:
        partial = [
            f"{p or '(no prefix)'}: {''.join(sorted(f))}" for p, f in families.items() if "w" in f
        ]
        found = f" (found partial sets {'; '.join(partial)})" if partial else ""
        if any(re.fullmatch(r"[a-z]+_?[1-9][1-9]", n) for n, _ in norm.values()):
            raise InputError(
                f"{name}: no quaternion columns, but matrix entries (k11, k12, ...): an SPD "
                f"profile; fit it with {option('method', 'spd')}"
            )
        raise InputError(
            f"{name}: no quaternion columns: expected qw,qx,qy,qz (any order), w,x,y,z or "
            f"orientation.w..z{found}; use {option('columns', 'time,w,x,y,z')}"
        )
    if len(complete) > 1:  # never guess, and never take a second set for positions
        sets = "; ".join(",".join(f[c] for c in "wxyz") for f in complete.values())
        raise InputError(
            f"{name}: ambiguous quaternion columns, {len(complete)} complete sets ({sets}); use "
            f"{option('columns', 'time,w,x,y,z')}"
        )
    fam = next(iter(complete.values()))
    return [fam[c] for c in "wxyz"]


def read_starts(source: str) -> tuple[np.ndarray, np.ndarray | None]:
    """Start states for many rollouts: a CSV with a quaternion per row (``qw,qx,qy,qz`` in any
    order, ...) and optionally ``x,y,z``. Rows must be finite unit quaternions (within 1e-6).

    Returns ``(q_wxyz (R, 4), p_xyz (R, 3) or None)``.
    """
    name = display_name(source)
    data = read_bytes(source, limit=MODEL_MAX_BYTES, what="starts file")
    text = data.decode("utf-8-sig", errors="replace").strip()
    if not text:
        raise InputError(f"{name}: empty starts file, expected a header such as qw,qx,qy,qz")
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    sep = sniff_delimiter(lines[0])
    split = (lambda ln: ln.split()) if sep in (None, r"\s+") else (lambda ln: ln.split(sep))
    headers = [h.strip() for h in split(lines[0])]
    if headers and all(is_number(h) for h in headers if h):
        raise InputError(
            f"{name}: no header row (line 1 is numbers); a starts file names its columns: "
            "qw,qx,qy,qz (any order), and x,y,z for a pose model"
        )
    norm = {h: _normalise(h) for h in headers}
    try:
        q_cols = _quaternion_columns(name, norm, set())
    except InputError:
        raise InputError(
            f"{name}: no quaternion columns in the header ({', '.join(headers)}); expected "
            "qw,qx,qy,qz (any order), w,x,y,z or orientation.w..z"
        ) from None
    p_cols = _position_columns(norm, set(q_cols), name)
    rows = []
    for i, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        cells = dict(zip(headers, (c.strip() for c in split(line)), strict=False))
        try:
            q = [float(cells[c]) for c in q_cols]
            p = [float(cells[c]) for c in p_cols] if p_cols else []
        except (KeyError, ValueError):
            raise InputError(f"{name}: line {i}: expected numbers in {', '.join(q_cols)}") from None
        if not all(np.isfinite(q + p)):
            raise InputError(f"{name}: line {i}: NaN or infinite value")
        norm_q = float(np.linalg.norm(q))
        if abs(norm_q - 1.0) > 1e-6:
            raise InputError(f"{name}: line {i}: expected a unit quaternion, got norm {norm_q:.6g}")
        rows.append([*(np.asarray(q) / norm_q), *p])
    if not rows:
        raise InputError(f"{name}: no start rows after the header")
    table = np.asarray(rows)
    return table[:, :4], (table[:, 4:7] if p_cols else None)


def _position_columns(
    norm: dict[str, tuple[str, str | None]], used: set[str], name: str = ""
) -> list[str] | None:
    """``x, y, z`` columns next to the quaternion: one family whose prefix names a position
    (none, ``p``, ``t``, ``pos``, ``position``, ``translation``), never e.g. ``wx, wy, wz``.

    Raises
    ------
    InputError
        A position family with some of its axes missing (``x, y`` without ``z``).
    """
    families: dict[str, dict[str, str]] = {}
    for h, (n, _) in norm.items():
        if h in used or not n or n[-1] not in "xyz":
            continue
        family = families.setdefault(n[:-1], {})
        if n[-1] in family and n[:-1] not in {m[:-1] for m, _ in norm.values() if m[-1:] == "w"}:
            raise InputError(
                f"{name}: columns {family[n[-1]]!r} and {h!r} name the same position axis; "
                "rename one (pdmp reads a header's names without their case)"
            )
        family.setdefault(n[-1], h)

    def is_position(prefix: str) -> bool:
        parts = [p for p in re.split(r"[._\- ]+", prefix) if p]
        return prefix == "" or any(part in _POS_HINTS for part in parts)

    # x, y, z beside a w of the same prefix are a quaternion's, never a position
    quaternions = {n[:-1] for n, _ in norm.values() if n and n[-1] == "w"}
    hinted = {p: f for p, f in families.items() if is_position(p) and p not in quaternions}
    partial = {p: f for p, f in hinted.items() if len(f) < 3}
    if partial:
        p, f = next(iter(partial.items()))
        missing = ", ".join(f"{p}{c}" for c in "xyz" if c not in f)
        raise InputError(
            f"{name}: position columns partly present ({', '.join(c.strip() for c in f.values())}; "
            f"missing "
            f"{missing}): give all three or none"
        )
    complete = {p: f for p, f in hinted.items() if len(f) == 3}
    if len(complete) != 1:
        return None
    fam = next(iter(complete.values()))
    return [fam[c] for c in "xyz"]


def read_samples(
    source: str,
    *,
    columns: str | None = None,
    data: bytes | None = None,
    fmt: str = "auto",
    time: str = "header",
    sha256: str | None = None,
    time_unit: str | None = None,
    others: bool = False,
    msg_type: str | None = None,
) -> RawSamples:
    """Read a CSV (or whitespace/semicolon separated) trajectory with a header row.

    Parameters
    ----------
    source : str, a path or ``-`` for stdin
    columns : str or None, ``"time,w,x,y,z"`` header names overriding detection
    data : bytes or None, the content when already read
    fmt : "auto", "csv", "tum" or "euroc"
    time : "header" or "log", which stamp of a ``rostopic echo -p`` file to use
    sha256 : str or None, the content's digest when already known (else computed here)
    time_unit : "s", "ms", "us", "ns" or None: the time column's unit, overriding the header's
        (``time [ms]``, ``t_us``) and the guess from the values (floats are seconds, integers
        an epoch between 2000 and 2100 in the unit that places them there, else refused)
    msg_type : the rows are headerless ``ros2 topic echo --csv`` of this message type
        (:mod:`pdmp_cli.io.rostext`); without it, a headerless first row that fits exactly one
        known stamped type is read so, with a note

    Raises
    ------
    InputError
        Empty input, no header, missing or ambiguous columns, a JSON model instead of a CSV.
    """
    name = display_name(source)
    if data is None:
        data = read_bytes(source)
    digest = hashlib.sha256(data).hexdigest() if sha256 is None else sha256
    if not data or data.isspace():  # (no stripped copy of a large file)
        raise InputError(f"{name}: empty file, expected a CSV trajectory with a header row")
    if looks_like_json(data):
        raise InputError(f"{name}: this is JSON (a pdmp model?), expected a CSV trajectory")
    if b"\x00" in data[:4096]:
        raise InputError(f"{name}: binary data, expected a CSV trajectory")
    _check_utf8(name, data)
    head = _lines(data, 64)
    echo = echo_layout_for(head, msg_type, fmt, columns)
    if echo is not None:
        return _read_echo(name, data, echo, digest, detected=msg_type is None)
    if fmt == "tum" or (fmt == "auto" and columns is None and _looks_like_tum(head)):
        if fmt != "tum" and not _says_tum(source, head):
            raise InputError(
                f"{name}: 8 numeric columns and no header: a TUM trajectory (timestamp tx ty tz "
                "qx qy qz qw) or another layout (t x y z qw qx qy qz)? pdmp cannot tell from the "
                f"values; pass {option('format', 'tum')}, name it .tum, or add a header row"
            )
        return _read_tum(name, _lines(data), digest)
    # Only the lines up to the header are split in Python; pandas reads the rest from the bytes
    # (a million-row file as str, lines and StringIO would cost several times its size).
    plan = csv_plan(name, data, columns, fmt, time, time_unit, others)
    _refuse_repeated_header(name, data, plan)
    body = _without_trailing_space(data)
    frame = _parse_native(plan, body) if len(body) > SMALL_CSV_BYTES else None
    if frame is None or isinstance(frame, str):  # (the compiled reader checks field counts)
        _check_field_counts(name, body, plan)
        frame = _parse_small(plan, body)
    if frame is None:
        frame = _parse(name, plan, io.BytesIO(body))
    unit = plan.unit_of(frame[plan.t_col])  # decided once, for the samples and the note
    t, q, p = plan.samples(frame, unit)
    return RawSamples(
        name=name,
        t=t,
        q_wxyz=q,
        sha256=digest,
        row_offset=plan.data_line + 1,
        p_xyz=p,
        notes=plan.notes + _time_notes(plan, frame, t, unit),
        others=plan.other_columns(frame) if others else None,
        columns=(plan.t_col, *plan.q_cols, *(plan.p_cols or [])),
        header_rows=plan.header_rows,
    )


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


def _read_echo(name: str, data: bytes, layout, digest: str, *, detected: bool) -> RawSamples:
    """Headerless ``ros2 topic echo --csv`` rows of one message type."""
    from pdmp_cli.io import rostext

    rows = [(i + 1, line.strip().split(",")) for i, line in enumerate(_lines(data)) if line.strip()]
    if not rows:
        raise InputError(f"{name}: no rows of {layout.msgtype}")
    t, q, p, _ = rostext.parse_rows(name, rows, layout)
    return RawSamples(
        name=name,
        t=t,
        q_wxyz=q,
        sha256=digest,
        row_offset=np.array([line for line, _ in rows]),
        p_xyz=p,
        notes=(rostext.detected_note(layout),) if detected else (),
        columns=(
            "header.stamp",
            *(layout.fields[i] for i in (layout.q_xyzw[3], *layout.q_xyzw[:3])),
            *(() if layout.p_xyz is None else (layout.fields[i] for i in layout.p_xyz)),
        ),
        header_rows=0,
        layout=f"CSV rows of ros2 topic echo, {layout.msgtype}",
    )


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


def is_data_row(line: str, *, leading: bool = False) -> bool:
    """Whether a line is a row of numbers (by its own delimiter): its first two cells numbers
    (a row of ids, ``,,1,1,1``, is not) and, unless ``leading``, no cell text."""
    sep = sniff_delimiter(line.strip()) if line.strip() else None
    if sep is None:
        return False
    cells = _split(line, sep)
    if not (len(cells) >= 2 and all(is_number(c) for c in cells[:2])):
        return False
    return leading or all(is_number(c) for c in cells if c.strip())


def _preamble(lines: list[str], first: int) -> tuple[int, int] | None:
    """Where the header starts when lines of another kind come before it, and its rows (1, or 2
    when a row of groups heads the names), or None.

    Exports of capture tools open with metadata (OptiTrack Motive: ``Format Version,1.23,...``,
    then a blank line and rows of types, names and ids above the column names) or comments
    (Xsens MT Manager: ``// General information:``). The header is then the line before the
    first row of numbers, joined with the line above it when that one groups its columns
    (Motive's ``Rotation,Rotation,...`` over ``Frame,Time (Seconds),X,Y,Z,W``). A file whose
    first line is its header (one line, or two grouped ones, before the numbers) has none.
    """
    data = None
    for i in range(first + 1, min(len(lines), first + 64)):
        if is_data_row(lines[i]):
            data = i
            break
    comment = lines[first].lstrip().startswith(("//", "# ", "#\t"))
    if data is None or data == first + 1:
        return None
    width = len(_split(lines[data], sniff_delimiter(lines[data].strip()) or ","))
    own = sniff_delimiter(lines[first].strip())
    if not comment and own is not None and len(_split(lines[first], own)) == width:
        return None  # the first line fits the rows: it is the header (blank or odd rows follow)
    start = data - 1
    cells = _split(lines[start], sniff_delimiter(lines[start].strip()) or ",")
    if all(is_number(c) for c in cells if c.strip()):
        return None
    above = lines[start - 1] if start - 1 > first or (start - 1 == first and not comment) else ""
    sep = sniff_delimiter(lines[start].strip())
    if above.strip() and sep is not None:
        groups = _split(above, sep)
        fields = _split(lines[start], sep)
        if len(groups) == len(fields) and (
            _has_groups(groups, fields) or _groups_tell_apart(groups, fields)
        ):
            start, rows = start - 1, 2
        else:
            rows = 1
    else:
        rows = 1
    if start <= first:
        return None  # nothing before the header: its rows are found as any file's
    return start, rows


def _groups_tell_apart(groups: list[str], fields: list[str]) -> bool:
    """Whether a row of repeated group names heads a row of field names that it makes one
    each (``Rotation,Rotation,Position`` over ``X,Y,X``)."""
    names = [f.strip() for f in fields]
    named = [g.strip() for g in groups if g.strip()]
    if len(set(named)) == len(named) or any(is_number(g) for g in named):
        return False  # a group heads several columns: some name is repeated
    if any(is_number(f) for f in names if f):
        return False  # a row of values, not of names
    joined = _joined_header(groups, fields)
    return len(set(joined)) == len(joined)


def _text_columns(names: list[str], rows: list[str], sep: str) -> frozenset[str]:
    """The columns that hold only text in the first data ``rows`` (a date, a label): no cell of
    theirs there is a number, and one at least is not empty."""
    cells = [_split(r, sep) for r in rows if r.strip()]
    cells = [c for c in cells if len(c) == len(names)]
    if not cells:
        return frozenset()
    return frozenset(
        h
        for i, h in enumerate(names)
        if any(row[i].strip() for row in cells)
        and not any(_is_numeric_text(row[i]) for row in cells if row[i].strip())
    )


def _is_numeric_text(cell: str) -> bool:
    """A number, quoted or not, or one with a decimal comma (refused later, as such)."""
    cell = cell.strip().strip('"')
    return is_number(cell) or re.fullmatch(_DECIMAL_COMMA, cell) is not None


def _split(line: str, sep: str) -> list[str]:
    return re.split(sep, line.strip()) if sep == r"\s+" else line.rstrip("\r\n").split(sep)


def _has_groups(names: list[str], fields: list[str] | None = None) -> bool:
    """Whether a header line is a row of group names over a row of fields: some name, then an
    empty cell before the last named one (``Time (s);Vicon Orientation;;;;IMU …``), or, with the
    row below given, empty cells after the last group that the row below names
    (``Time (s);Orientation;;;`` over ``;X;Y;Z;W``)."""
    named = [i for i, n in enumerate(names) if n.strip()]
    if len(named) >= 2 and any(not names[i].strip() for i in range(named[0], named[-1])):
        return True
    if fields is None or len(named) < 1:
        return False
    tail = range(named[-1] + 1, len(names))
    return len(tail) > 0 and all(not names[i].strip() and fields[i].strip() for i in tail)


def _field_row(lines: list[str], index: int, sep: str, n_cells: int) -> list[str] | None:
    """The line at ``index`` split into cells when it is a second header row (the same cell
    count, some name that is not a number), else None."""
    if index >= len(lines) or not lines[index].strip():
        return None
    cells = _split(lines[index], sep)
    if len(cells) != n_cells:
        return None
    if all(is_number(c) or not c.strip() for c in cells):
        return None
    return cells


def _joined_header(groups: list[str], fields: list[str]) -> list[str]:
    """One name per column from two header rows: the group (carried right over empty cells)
    and the field, ``Vicon Orientation.W``; a column with no field keeps the group's name."""
    names, group = [], ""
    for g, f in zip(groups, fields, strict=True):
        if g.strip():
            group = g.strip()
        field = f.strip()
        names.append(f"{group}.{field}" if group and field else field or (g.strip()))
    return names


SMALL_CSV_BYTES = 1 << 18
"""Text of at most this many bytes is parsed in Python (no pandas import: ~0.2 s of a small
fit); larger files, and any with a cell Python's float() does not read, go to pandas."""

_INT = re.compile(r"\s*[-+]?\d{1,19}\s*")
_INT64 = (-(2**63), 2**63 - 1)


def _parse_small(plan: _CsvPlan, body: bytes) -> dict[str, np.ndarray] | None:
    """The planned columns of a small CSV as numpy arrays, parsed as pandas would (blank lines
    are rows of NaN, a column of integers without gaps is int64, empty cells NaN), or None
    when pandas should parse it (a large file, quotes, a multi-character separator, a cell that
    is not a plain number, e.g. 'NA' or text)."""
    if len(body) > SMALL_CSV_BYTES or len(plan.sep) != 1 or b'"' in body:
        return None
    lines = _lines(body)[plan.data_line :]
    if lines and lines[-1] == "":  # the newline that ends the last row is not a row
        lines.pop()
    names = list(plan.names)
    index = {c: names.index(c) for c in plan.wanted}
    cells: dict[str, list[str]] = {c: [] for c in plan.wanted}
    for line in lines:
        if not line.strip():
            for c in cells:
                cells[c].append("")
            continue
        row = line.split(plan.sep)
        for c, i in index.items():
            cells[c].append(row[i] if i < len(row) else "")
    out = {}
    for c, values in cells.items():
        if values and all(_INT.fullmatch(v) for v in values):
            ints = [int(v) for v in values]
            if min(ints) < _INT64[0] or max(ints) > _INT64[1]:
                return None  # beyond int64: pandas decides
            out[c] = np.array(ints, dtype=np.int64)
            continue
        try:
            out[c] = np.array([float(v) if v.strip() else np.nan for v in values], dtype=float)
        except ValueError:
            return None
    return out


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


def _parse_native(plan: _CsvPlan, body: bytes) -> dict[str, np.ndarray] | str | None:
    """The planned columns of a larger CSV by the compiled parser (no pandas import, no frame:
    ~0.3 s and ~80 MB less for a million rows), with :func:`_parse_small`'s results (the
    values of ``float()``, int64 for a column of integers, NaN for blank lines and empty
    cells); None when it cannot say (no compiled kernels, quotes, a separator of more than one
    character, lone carriage returns, a cell that is not a plain number): pandas then."""
    from pdmp_cli.core import native

    fast = native.kernels()
    if fast is None or len(plan.sep) != 1 or b'"' in body:
        return None
    if b"\r" in body and body.count(b"\r") != body.count(b"\r\n"):
        return None
    offset = 0
    for _ in range(plan.data_line):  # past the lines before the data
        offset = body.find(b"\n", offset) + 1
        if offset == 0:
            return None
    names = list(plan.names)
    fields = [names.index(c) for c in plan.wanted]
    line_end = body.find(b"\n", offset)
    first = body[offset : len(body) if line_end < 0 else line_end]
    first = first.decode("utf-8", "replace").rstrip("\r").split(plan.sep)
    candidates = [i < len(first) and bool(_INT.fullmatch(first[i])) for i in fields]
    # The quaternion (and position) columns as the columns of one array each: no copy later.
    groups = [
        -1 if c in plan.q_cols else -2 if plan.p_cols and c in plan.p_cols else i
        for i, c in enumerate(plan.wanted)
    ]
    parsed = fast.parse_columns(
        body, offset, plan.sep, fields, candidates, groups, fields_per_line=plan.n_fields
    )
    if parsed is None or isinstance(parsed, str):
        return parsed  # "fields": a line with another number of fields (the caller names it)
    return dict(zip(plan.wanted, parsed[0], strict=True))


def _parse(name: str, plan: _CsvPlan, stream, chunksize: int | None = None):
    """pandas' C parser over ``stream`` (bytes): the planned columns, as one frame or, with
    ``chunksize``, an iterator of frames. Blank lines inside the data are rows (of missing
    values). pandas is imported here, not at module level: ingest and `--help` never need it."""
    import pandas as pd

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", pd.errors.ParserWarning)
            # Only the needed columns, parsed by the C engine (numbers stay numbers: no per-cell
            # Python strings for a million-row file).
            return pd.read_csv(
                stream,
                encoding="utf-8-sig",
                sep=plan.sep,
                engine="c" if plan.sep != r"\s+" else "python",
                skiprows=plan.data_line,
                header=None,
                names=list(plan.names),
                usecols=plan.wanted,
                skip_blank_lines=False,
                index_col=False,
                chunksize=chunksize,
            )
    except pd.errors.ParserWarning:
        raise InputError(
            f"{name}: some rows have more fields than the header's {plan.n_fields} columns"
        ) from None
    except (pd.errors.ParserError, ValueError, IndexError) as exc:
        raise InputError(f"{name}: cannot parse as CSV: {str(exc).splitlines()[0]}") from None


_HEAD = 1 << 20


def read_sample_chunks(
    source: str,
    *,
    columns: str | None = None,
    time: str = "header",
    rows: int = 1 << 18,
    others: bool = False,
) -> Iterator[RawSamples]:
    """:func:`read_samples` in pieces of at most ``rows`` rows, for inputs too large to hold (a
    long ``pdmp generate`` piped into ``pdmp check``): memory stays O(rows).

    Inputs of up to 1 MB, and TUM files, come whole as one piece (the same as
    :func:`read_samples`). Otherwise the header is found in the first MB and pandas parses the
    stream in chunks; trailing whitespace is dropped as :func:`read_samples` drops it. Each
    piece's ``row_offset`` is the file line of its first row; ``sha256`` is left empty.
    """

    name = display_name(source)
    stream = _open_binary(source)
    try:
        head = stream.read(_HEAD)
        if len(head) < _HEAD or head.isspace():
            yield read_samples(
                source, columns=columns, data=head + stream.read(), time=time, others=others
            )
            return
        if looks_like_json(head) or b"\x00" in head[:4096]:
            yield read_samples(source, columns=columns, data=head, time=time)  # its refusal
            return
        if columns is None and (
            _looks_like_tum(_lines(head, 64))
            or echo_layout_for(_lines(head, 64), None, "auto", None)
        ):  # headerless: TUM, or ros2 topic echo --csv rows (read whole, by line)
            yield read_samples(source, columns=columns, data=head + stream.read(), time=time)
            return
        import pandas as pd  # a file of over 1 MB: pandas' C parser, in chunks

        plan = csv_plan(name, head, columns, "csv", time, others=others)
        replay = io.BufferedReader(_Replay(head, stream), buffer_size=1 << 16)
        line, unit = plan.data_line + 1, None
        try:
            for frame in _parse(name, plan, replay, chunksize=rows):
                if unit is None:
                    unit = plan.unit_of(frame[plan.t_col])
                t, q, p = plan.samples(frame, unit)
                extra = plan.other_columns(frame) if others else None
                yield RawSamples(
                    name=name, t=t, q_wxyz=q, sha256="", row_offset=line, p_xyz=p, others=extra
                )
                line += len(frame)
        except UnicodeDecodeError:
            raise InputError(f"{name}: not UTF-8 text, expected a CSV trajectory") from None
        except pd.errors.ParserError as exc:
            raise InputError(f"{name}: cannot parse as CSV: {str(exc).splitlines()[0]}") from None
    finally:
        if source != "-":
            stream.close()


def stdin_bytes():  # -> BinaryIO
    """Standard input as bytes, or :class:`InputError` when it is closed (``pdmp fit - <&-``)."""
    if sys.stdin is None:
        raise InputError(
            "<stdin>: standard input is closed; give a file, or pipe the data in (... | pdmp ...)"
        )
    try:
        return sys.stdin.buffer
    except (AttributeError, ValueError):
        raise InputError("<stdin>: standard input is not readable as bytes") from None


def _open_binary(source: str):
    if source == "-":
        return stdin_bytes()
    try:
        return open(source, "rb")  # closed by the caller
    except FileNotFoundError:
        raise InputError(f"{source}: no such file") from None
    except IsADirectoryError:
        raise InputError(f"{source}: is a directory, expected a file") from None
    except OSError as exc:
        raise InputError(f"{source}: cannot read: {exc.strerror}") from None


class _Replay(io.RawIOBase):
    """``head`` then the rest of ``stream``, less the stream's trailing whitespace (held back
    until something else follows it, dropped at the end), as :func:`_without_trailing_space`."""

    def __init__(self, head: bytes, stream) -> None:
        self._stream = stream
        self._held = b""
        self._ready = self._release(head)

    def _release(self, data: bytes) -> bytes:
        data = self._held + data
        end = _content_end(data)
        self._held = data[end:]
        return data[:end]

    def readable(self) -> bool:
        return True

    def readinto(self, buffer) -> int:
        while not self._ready:
            chunk = self._stream.read(1 << 16)
            if not chunk:
                # The end: what is held is trailing whitespace; keep the last row's own
                # (its trailing separators, up to its line break) and one line break.
                held = self._held
                row_end = held.find(b"\n")
                own = held if row_end < 0 else held[:row_end].rstrip(b"\r")
                out, self._held = (own + b"\n" if held else b""), b""
                self._ready = out
                if not out:
                    return 0
                break
            self._ready = self._release(chunk)
        n = min(len(buffer), len(self._ready))
        buffer[:n] = self._ready[:n]
        self._ready = self._ready[n:]
        return n


def rollouts_csv_bytes(rolls: list) -> bytes:
    """Many rollouts as one CSV: ``rollout,t,qw,qx,qy,qz,wx,wy,wz[,x,y,z]``, rollout by rollout."""
    n = len(rolls[0].t_s)
    index = np.repeat(np.arange(len(rolls), dtype=float), n)
    t = np.concatenate([r.t_s for r in rolls])
    q = np.concatenate([r.q_wxyz for r in rolls])
    w = np.concatenate([r.omega for r in rolls])
    cols = [index, t, *q.T, *w.T]
    header = "rollout,t,qw,qx,qy,qz,wx,wy,wz"
    decimals = [0, 9, 15, 15, 15, 15, 9, 9, 9]
    if rolls[0].p_xyz is not None:
        cols += list(np.concatenate([r.p_xyz for r in rolls]).T)
        header += ",x,y,z"
        decimals += [9, 9, 9]
    return format_table(cols, decimals, header)


def _check_utf8(name: str, data: bytes) -> None:
    """Refuse non-UTF-8 input, decoding 1 MB at a time (not the whole file as one str)."""
    if data.isascii():  # the usual file: ASCII is UTF-8 (one fast pass)
        return
    decoder = codecs.getincrementaldecoder("utf-8")()
    step = 1 << 20
    try:
        for start in range(0, len(data), step):
            decoder.decode(data[start : start + step], final=start + step >= len(data))
    except UnicodeDecodeError:
        raise InputError(f"{name}: not UTF-8 text, expected a CSV trajectory") from None


def _lines(data: bytes, limit: int | None = None) -> list[str]:
    """The first ``limit`` lines (all when None) of UTF-8 ``data``, BOM removed.

    Only ``\\n``, ``\\r\\n`` and ``\\r`` end lines (as for pandas); str.splitlines would also split
    at ``\\x1c``-``\\x1e``, ``\\x85`` and ``\\u2028``.
    """
    size = len(data) if limit is None else 1 << 16
    while True:
        # A prefix holding more than `limit` lines: every one of the first `limit` is complete.
        text = data[:size].decode("utf-8-sig", errors="replace")
        lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
        if limit is None or size >= len(data):
            return lines if limit is None else lines[:limit]
        if len(lines) > limit:
            return lines[:limit]
        size *= 4


def _without_trailing_space(data: bytes) -> bytes:
    """``data`` less trailing whitespace (trailing blank lines are not samples).

    The usual file, ending in one line break after its last row, is returned as it is: pandas
    then reads it through a ``BytesIO`` that shares the bytes instead of copying them.
    """
    end = _content_end(data)
    if data[end:] in (b"", b"\n", b"\r\n", b"\r"):
        return data
    # Only blank lines go: the last row keeps its own trailing separators (a tab-separated
    # export whose every row ends in a tab has as many fields in its last row as in the others).
    row_end = data.find(b"\n", end)
    if row_end < 0:
        return data
    if data[row_end - 1 : row_end] == b"\r":
        row_end -= 1
    return data[:row_end]


def _content_end(data: bytes) -> int:
    """Index just after the last non-whitespace byte of ``data`` (0 if there is none)."""
    end = len(data)
    while end and data[end - 1] in b" \t\r\n\x0b\x0c":
        end -= 1
    return end


def _looks_like_tum(lines: list[str]) -> bool:
    """TUM layout: rows of 8 whitespace-separated numbers (``#`` comments allowed)."""
    for line in lines:
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        cells = s.split()
        return "," not in s and len(cells) == 8 and all(is_number(c) for c in cells)
    return False


def _says_tum(name: str, lines: list[str]) -> bool:
    """Whether a headerless 8-column file declares itself TUM (``timestamp tx ty tz qx qy qz
    qw``): a ``.tum`` name, or a ``#`` comment before the data (as the TUM benchmark's files and
    pdmp's own have). Column values cannot tell: any order of a unit quaternion is unit."""
    if name.lower().endswith(".tum"):
        return True
    for line in lines:
        s = line.strip()
        if not s:
            continue
        return s.startswith("#")
    return False


def _read_tum(name: str, lines: list[str], digest: str) -> RawSamples:
    """``timestamp tx ty tz qx qy qz qw`` (seconds; scalar last), ``#`` comment lines."""
    numbers = [i for i, ln in enumerate(lines) if ln.strip() and not ln.lstrip().startswith("#")]
    if not numbers:
        raise InputError(
            f"{name}: no data rows; expected TUM rows 'timestamp tx ty tz qx qy qz qw'"
        )
    rows = []
    for i in numbers:
        cells = lines[i].split()
        if len(cells) != 8:
            raise InputError(
                f"{name}: line {i + 1} has {len(cells)} fields, expected 8 "
                "(TUM: timestamp tx ty tz qx qy qz qw)"
            )
        rows.append([float(c) if is_number(c) else np.nan for c in cells])
    table = np.asarray(rows, dtype=float)
    return RawSamples(
        name=name,
        t=table[:, 0],
        q_wxyz=quat.wxyz_from_xyzw(table[:, 4:8]),
        sha256=digest,
        row_offset=np.asarray(numbers) + 1,
        p_xyz=table[:, 1:4],
        columns=(
            "timestamp",
            "qw",
            "qx",
            "qy",
            "qz",
            "tx",
            "ty",
            "tz",
        ),  # TUM's columns 1, 8, 5-7, 2-4
        header_rows=0,
        layout="TUM",
    )


def is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def read_trajectory(
    source: str,
    *,
    columns: str | None = None,
    drop_invalid: bool = False,
    data: bytes | None = None,
) -> tuple[Trajectory, RawSamples]:
    """Read and validate a demonstration; errors name the file."""
    raw = read_samples(source, columns=columns, data=data)
    try:
        traj = trajectory_from_samples(
            raw.t,
            raw.q_wxyz,
            drop_invalid=drop_invalid,
            row_offset=raw.row_offset,
            p_xyz=raw.p_xyz,
        )
    except InputError as exc:
        raise exc.prefixed(f"{raw.name}: ") from None
    return traj, raw


def rollout_csv_bytes(
    t_s: np.ndarray,
    q_wxyz: np.ndarray,
    omega: np.ndarray,
    p_xyz: np.ndarray | None = None,
    *,
    header: bool = True,
    stiffness: Any = None,
) -> bytes:
    """The generated trajectory as CSV ``t,qw,qx,qy,qz,wx,wy,wz[,x,y,z][,k11,...,l1..ln]``
    (seconds, w x y z, rad/s, metres, and a carried stiffness profile: the upper triangle and
    the eigenvalues ascending, from :class:`~pdmp_cli.core.spd.SpdRollout`); ``header=False``
    for the rows of a continued piece.

    Fixed point: 9 decimals for time (ns), angular velocity and positions, 15 for quaternion
    components (so ``| |q| - 1 |`` stays ~1e-15), 15 significant digits of the piece's largest
    eigenvalue for the stiffness columns, trailing zeros dropped.
    """
    cols = [t_s, *np.asarray(q_wxyz).T, *np.asarray(omega).T]
    names, decimals = "t,qw,qx,qy,qz,wx,wy,wz", [9, 15, 15, 15, 15, 9, 9, 9]
    if p_xyz is not None:
        cols += list(np.asarray(p_xyz).T)
        names += ",x,y,z"
        decimals += [9, 9, 9]
    if stiffness is not None:
        n = stiffness.k.shape[-1]
        rows, colidx = np.triu_indices(n)
        cols += [stiffness.k[:, i, j] for i, j in zip(rows, colidx, strict=True)]
        cols += list(stiffness.eigenvalues.T)
        names += "".join(f",k{i + 1}{j + 1}" for i, j in zip(rows, colidx, strict=True))
        names += "".join(f",l{i + 1}" for i in range(n))
        top = float(np.max(np.abs(stiffness.eigenvalues)))
        digits = int(np.clip(14 - np.floor(np.log10(top)), 0, 15))
        decimals += [digits] * (len(rows) + n)
    return format_table(cols, decimals, names if header else None)


def trajectory_csv_bytes(traj: Trajectory) -> bytes:
    """The canonical trajectory CSV ``t,qw,qx,qy,qz[,x,y,z]`` (seconds from the first sample;
    9 decimals for time and positions, 15 for quaternion components)."""
    return csv_piece(traj)


def csv_piece(piece: Any, *, first: bool = True, stamp_start_s: float = 0.0) -> bytes:
    """One piece of CSV output (the ``csv`` writer of :data:`pdmp_cli.io.formats.WRITERS`):
    a reproduction (anything with ``omega``) as :func:`rollout_csv_bytes`, a trajectory as
    :func:`trajectory_csv_bytes`; the header only on the ``first`` piece. ``t`` stays seconds
    from the start (``stamp_start_s`` is for the stamped formats)."""
    omega = getattr(piece, "omega", None)
    if omega is not None:
        return rollout_csv_bytes(
            piece.t_s,
            piece.q_wxyz,
            omega,
            piece.p_xyz,
            header=first,
            stiffness=getattr(piece, "stiffness", None),
        )
    cols = [piece.t_s, *piece.q_wxyz.T]
    header, decimals = "t,qw,qx,qy,qz", [9, 15, 15, 15, 15]
    if piece.p_xyz is not None:
        cols += list(piece.p_xyz.T)
        header += ",x,y,z"
        decimals += [9, 9, 9]
    return format_table(cols, decimals, header if first else None)


def tum_piece(piece: Any, *, first: bool = True, stamp_start_s: float = 0.0) -> bytes:
    """One piece of a TUM trajectory file (the ``tum`` writer): ``timestamp tx ty tz qx qy qz
    qw``, space separated, timestamps ``stamp_start_s + t`` in seconds, a ``#`` header line on
    the ``first`` piece; positions zero where the trajectory has none."""
    t = np.asarray(piece.t_s, dtype=float) + stamp_start_s
    q = np.asarray(piece.q_wxyz)
    p = np.zeros((len(t), 3)) if piece.p_xyz is None else np.asarray(piece.p_xyz)
    cols = [t, *p.T, *quat.xyzw_from_wxyz(q).T]
    header = "# timestamp tx ty tz qx qy qz qw" if first else None
    # fixed-point numbers hold no comma: the CSV rows become space separated by one replace
    return format_table(cols, [9, 9, 9, 9, 15, 15, 15, 15], header).replace(b",", b" ")
