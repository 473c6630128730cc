"""CSV trajectories in and out.

Reading finds the columns by header name (case-insensitive, units in brackets ignored): a time
column (``t``, ``time``, ``time_s``, ``timestamp``, ... in seconds; ``t_ns``, ``timestamp [ns]``
... in nanoseconds) and one complete quaternion family ``<prefix>w, <prefix>x, <prefix>y,
<prefix>z`` in any order (``qw..qz``, ``w..z``, ``orientation.w..``, ``q_RS_w [] ..``). The
quaternion leaves this module as ``[w, x, y, z]``; times as given (int64 ns or float s) until
the trajectory subtracts.
"""

from __future__ import annotations

import hashlib
import io
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from pdmp_cli.core.errors import InputError
from pdmp_cli.core.trajectory import Trajectory, trajectory_from_samples

__all__ = [
    "RawSamples",
    "looks_like_json",
    "read_bytes",
    "read_samples",
    "read_trajectory",
    "rollout_csv_bytes",
]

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
_QUAT_HINTS = ("q", "quat", "orientation", "rot", "rotation", "attitude")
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
    row_offset : int, file line number of data row 0
    """

    name: str
    t: np.ndarray
    q_wxyz: np.ndarray
    sha256: str
    row_offset: int


def display_name(source: str) -> str:
    return "<stdin>" if source == "-" else source


def read_bytes(source: str) -> bytes:
    """All bytes of a file, or of stdin for ``-``; missing files raise :class:`InputError`."""
    if source == "-":
        return sys.stdin.buffer.read()
    try:
        return Path(source).read_bytes()
    except FileNotFoundError:
        raise InputError(f"{source}: no such file") from None
    except IsADirectoryError:
        raise InputError(f"{source}: is a directory, expected a file") from None
    except OSError as exc:
        raise InputError(f"{source}: cannot read: {exc.strerror}") from None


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


def _sniff_delimiter(header_line: str) -> str | None:
    for sep in (",", ";", "\t"):
        if sep in header_line:
            return sep
    return r"\s+" if len(header_line.split()) > 1 else None


def _find_columns(
    name: str, headers: list[str], columns: str | None
) -> tuple[str, list[str], bool]:
    """Time column, quaternion columns in w x y z order, and whether time is in nanoseconds."""
    norm = {h: _normalise(h) for h in headers}
    if columns is not None:
        wanted = [c.strip().lower() for c in columns.split(",")]
        if len(wanted) != 5:
            raise InputError(
                f"--columns: expected 5 names 'time,w,x,y,z', got {len(wanted)} ({columns!r})"
            )
        lookup = {h.strip().lower(): h for h in headers} | {n: h for h, (n, _) in norm.items()}
        missing = [c for c in wanted if c not in lookup]
        if missing:
            raise InputError(
                f"{name}: --columns names {', '.join(missing)} not in the header "
                f"({', '.join(headers)})"
            )
        t_col = lookup[wanted[0]]
        return t_col, [lookup[c] for c in wanted[1:]], norm[t_col][1] == "ns"

    time_cols = [h for h, (n, u) in norm.items() if n in TIME_SECONDS or n in TIME_NANOSECONDS]
    if not time_cols:
        raise InputError(
            f"{name}: no time column: expected a header named one of "
            f"{', '.join(TIME_SECONDS[:5])} (seconds) or t_ns (nanoseconds); got "
            f"{', '.join(headers)}; use --columns time,w,x,y,z"
        )
    if len(time_cols) > 1:
        raise InputError(
            f"{name}: ambiguous time column ({', '.join(time_cols)}); use --columns time,w,x,y,z"
        )
    t_col = time_cols[0]
    t_name, t_unit = norm[t_col]
    is_ns = t_unit == "ns" or t_name in TIME_NANOSECONDS

    families: dict[str, dict[str, str]] = {}
    for h, (n, _) in norm.items():
        if h == t_col or not n or n[-1] not in "wxyz":
            continue
        families.setdefault(n[:-1], {}).setdefault(n[-1], h)
    complete = {p: f for p, f in families.items() if len(f) == 4}
    if len(complete) > 1:
        hinted = {
            p: f
            for p, f in complete.items()
            if any(hint in p.strip("._- ") for hint in _QUAT_HINTS)
        }
        complete = hinted or complete
    if not complete:
        partial = [
            f"{p or '(no prefix)'}: {''.join(sorted(f))}" for p, f in families.items() if "w" in f
        ]
        found = f" (found partial sets {'; '.join(partial)})" if partial else ""
        raise InputError(
            f"{name}: no quaternion columns: expected qw,qx,qy,qz (any order), w,x,y,z or "
            f"orientation.w..z{found}; use --columns time,w,x,y,z"
        )
    if len(complete) > 1:
        sets = "; ".join(",".join(f[c] for c in "wxyz") for f in complete.values())
        raise InputError(
            f"{name}: ambiguous quaternion columns ({sets}); use --columns time,w,x,y,z"
        )
    fam = next(iter(complete.values()))
    return t_col, [fam[c] for c in "wxyz"], is_ns


def read_samples(
    source: str, *, columns: str | None = None, data: bytes | None = None
) -> RawSamples:
    """Read a CSV (or whitespace/semicolon separated) trajectory with a header row.

    Parameters
    ----------
    source : str, a path or ``-`` for stdin
    columns : str or None, ``"time,w,x,y,z"`` header names overriding detection
    data : bytes or None, the content when already read

    Raises
    ------
    InputError
        Empty input, no header, missing or ambiguous columns, a JSON model instead of a CSV.
    """
    name = display_name(source)
    if data is None:
        data = read_bytes(source)
    digest = hashlib.sha256(data).hexdigest()
    if not data.strip():
        raise InputError(f"{name}: empty file, expected a CSV trajectory with a header row")
    if looks_like_json(data):
        raise InputError(f"{name}: this is JSON (a pdmp model?), expected a CSV trajectory")
    if b"\x00" in data[:4096]:
        raise InputError(f"{name}: binary data, expected a CSV trajectory")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InputError(f"{name}: not UTF-8 text, expected a CSV trajectory") from None
    lines = text.splitlines()
    first = next(i for i, line in enumerate(lines) if line.strip())
    header_line = lines[first]
    sep = _sniff_delimiter(header_line)
    if sep is None:
        raise InputError(
            f"{name}: line {first + 1} has a single column; expected a header such as "
            "t,qw,qx,qy,qz (comma, semicolon, tab or space separated)"
        )
    cells = re.split(sep, header_line.strip()) if sep == r"\s+" else header_line.split(sep)
    if all(_is_number(c) for c in cells if c.strip()):
        raise InputError(
            f"{name}: no header row (line {first + 1} is numbers); expected column names such as "
            "t,qw,qx,qy,qz"
        )
    try:
        frame = pd.read_csv(
            io.StringIO(text),
            sep=sep,
            engine="c" if sep != r"\s+" else "python",
            skiprows=first,
            dtype=str,
            keep_default_na=False,
            skip_blank_lines=False,
        )
    except (pd.errors.ParserError, ValueError) as exc:
        raise InputError(f"{name}: cannot parse as CSV: {str(exc).splitlines()[0]}") from None
    frame.columns = [str(c) for c in frame.columns]
    if len(frame.columns) != len(set(frame.columns)):
        raise InputError(f"{name}: duplicate column names in the header")
    # Trailing blank lines are not samples; blank lines inside the data are (as missing rows).
    frame = frame.loc[: frame.index[(frame != "").any(axis=1)].max()] if len(frame) else frame
    t_col, q_cols, is_ns = _find_columns(name, list(frame.columns), columns)
    q = np.column_stack([pd.to_numeric(frame[c].str.strip(), errors="coerce") for c in q_cols])
    t_num = pd.to_numeric(frame[t_col].str.strip(), errors="coerce")
    # Integer stamps beyond 1e14 are nanoseconds whatever the header says (EuRoC's "#timestamp"):
    # seconds since 1970 are ~1.7e9, nanoseconds ~1.7e18.
    integral = t_num.dtype.kind in "iu"
    if integral and len(t_num) and float(np.median(np.abs(t_num))) > 1e14:
        is_ns = True
    if is_ns and integral:
        t = t_num.to_numpy(dtype=np.int64)
    elif is_ns:
        t = t_num.to_numpy(dtype=float) * 1e-9
    else:
        t = t_num.to_numpy(dtype=float)
    return RawSamples(name=name, t=t, q_wxyz=q.astype(float), sha256=digest, row_offset=first + 2)


def _is_number(cell: str) -> bool:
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
            raw.t, raw.q_wxyz, drop_invalid=drop_invalid, row_offset=raw.row_offset
        )
    except InputError as exc:
        raise InputError(f"{raw.name}: {exc}") from None
    return traj, raw


def rollout_csv_bytes(t_s: np.ndarray, q_wxyz: np.ndarray, omega: np.ndarray) -> bytes:
    """The generated trajectory as CSV ``t,qw,qx,qy,qz,wx,wy,wz`` (seconds, w x y z, rad/s)."""
    buf = io.BytesIO()
    buf.write(b"t,qw,qx,qy,qz,wx,wy,wz\n")
    table = np.column_stack([t_s, q_wxyz, omega])
    np.savetxt(buf, table, fmt=["%.12g"] + ["%.17g"] * 4 + ["%.12g"] * 3, delimiter=",")
    return buf.getvalue()
