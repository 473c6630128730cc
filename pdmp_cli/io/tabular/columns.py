"""Which columns of a header are the time, the quaternion and the position."""

from __future__ import annotations

import re

from pdmp_cli.core.errors import InputError, Message, option
from pdmp_cli.io.tabular.timeunits import (
    _TICK_COLUMNS,
    _UNIT,
    HEADER_STAMPS,
    LOG_STAMPS,
    TIME_SECONDS,
    _is_clock_name,
    _is_time_name,
    time_unit_of,
)

_POS_HINTS = ("p", "t", "pos", "position", "translation", "trans")

_DECIMAL_COMMA = r"[-+]?\d+,\d+(?:[eE][-+]?\d+)?"


def normalise_name(name: str) -> tuple[str, str | None]:
    """Lower-cased header name without unit suffix, and the unit (``"ns"`` or ``None``)."""
    name = name.strip().lstrip("#").strip().lower()
    unit = None
    m = _UNIT.search(name)
    if m:
        unit = m.group(1).strip() or None
        name = name[: m.start()].strip()
    return name, unit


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
    norm = {h: normalise_name(h) for h in headers}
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


def is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True
