"""Text trajectories parsed into raw columns: the compiled, the small and the pandas parser."""

from __future__ import annotations

import hashlib
import io
import re
import warnings
from collections.abc import Iterator

import numpy as np

from pdmp_cli.core.errors import InputError, option
from pdmp_cli.core.trajectory import Trajectory, trajectory_from_samples
from pdmp_cli.io.tabular.columns import (
    _position_columns,
    _quaternion_columns,
    is_number,
    normalise_name,
    sniff_delimiter,
)
from pdmp_cli.io.tabular.files import (
    MODEL_MAX_BYTES,
    _check_utf8,
    _lines,
    _open_binary,
    _Replay,
    _without_trailing_space,
    display_name,
    looks_like_json,
    read_bytes,
)
from pdmp_cli.io.tabular.plan import (
    RawSamples,
    _check_field_counts,
    _CsvPlan,
    _refuse_repeated_header,
    _time_notes,
    csv_plan,
    echo_layout_for,
)
from pdmp_cli.io.tabular.tum import _looks_like_tum, _read_tum, _says_tum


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
    norm = {h: normalise_name(h) for h in headers}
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


def read_text_trajectory(
    source: str,
    *,
    columns: str | None = None,
    drop_invalid: bool = False,
    data: bytes | None = None,
) -> tuple[Trajectory, RawSamples]:
    """A text file's demonstration, validated, and the columns it was read from; errors name the
    file. (Any input, recordings too, is :func:`pdmp_cli.read_trajectory`'s.)"""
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
