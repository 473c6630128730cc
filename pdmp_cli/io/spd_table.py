"""SPD profiles as CSV: ``t`` plus a matrix's entries by name, read and written.

Columns ``k11,k12,...`` (one letter or word then the row and column, 1-based, e.g. ``k12``,
``d_23``): the upper (or lower) triangle, n (n + 1) / 2 columns in any order, or all n^2 entries
(checked symmetric within :data:`~pdmp_cli.core.methods.spd.SYMMETRY_TOL` relative, then
symmetrised). Time as the orientation reader takes it (seconds, or a declared unit such as
``t_ns``).
"""

from __future__ import annotations

import hashlib
import io
import re
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pdmp_cli.core.errors import InputError, Message, option
from pdmp_cli.core.methods.spd import (
    MAX_CONDITION,
    MAX_SIZE,
    SYMMETRY_TOL,
    SpdDemo,
    SpdRollout,
    check_spd,
)
from pdmp_cli.io.fastcsv import format_table
from pdmp_cli.io.tabular import display_name, normalise_name, read_bytes, time_unit_of

__all__ = [
    "MatrixTable",
    "is_spd_header",
    "matrices_from_columns",
    "matrix_and_quaternion_columns",
    "read_matrices",
    "read_spd",
    "spd_csv_piece",
]

_ENTRY = re.compile(r"^([a-z]+)_?([1-9])([1-9])$")
_TIMES = ("t", "time", "timestamp", "stamp", "t_s", "time_s")
_PER_SECOND = {"s": 1, "ms": 1_000, "us": 1_000_000, "ns": 1_000_000_000, "100us": 10_000}
MAX_BYTES = 1 << 30


def _entries(names: list[str]) -> dict[tuple[str, int, int], int]:
    found = {}
    for j, raw in enumerate(names):
        m = _ENTRY.match(normalise_name(raw)[0])
        if m:
            found[(m.group(1), int(m.group(2)), int(m.group(3)))] = j
    return found


def matrix_and_quaternion_columns(line: str) -> tuple[list[str], list[str]]:
    """The matrix-entry columns (``k11, k12, ...``; not the eigenvalues ``l1..``) and the
    quaternion columns (``qw, qx, qy, qz`` or ``w, x, y, z`` style) a CSV header names."""
    names = [c.strip() for c in line.split(",")]
    matrix = [names[j] for key, j in sorted(_entries(names).items()) if key[0] != "l"]
    quaternion = [c for c in names if normalise_name(c)[0] in {"qw", "qx", "qy", "qz"}]
    return matrix, quaternion


def is_spd_header(line: str) -> bool:
    """Whether a CSV header names matrix entries (``k11, k12, ...``) and no quaternion."""
    names = [c.strip() for c in line.split(",")]
    lowered = {normalise_name(c)[0] for c in names}
    return len(_entries(names)) >= 3 and not lowered & {"qw", "w", "qx", "x"}


def read_spd(
    source: str,
    *,
    drop_invalid: bool = False,
    data: bytes | None = None,
    time_unit: str | None = None,
) -> tuple[SpdDemo, list[Message]]:
    """An SPD profile from a CSV file (or ``-``; ``data``: its bytes, already read), and the
    notes to print.

    Raises
    ------
    InputError
        No time or matrix columns, a missing entry, a non-symmetric full matrix, a row that is
        not positive definite or whose condition number exceeds :data:`MAX_CONDITION` (the line
        and its smallest eigenvalue named; ``drop_invalid`` drops such rows with a note).
    """
    table = read_matrices(source, data=data, missing=drop_invalid, time_unit=time_unit)
    name, k, t, lines = table.name, table.k, table.t_s, table.lines
    notes: list[Message] = list(table.notes)
    finite = np.isfinite(t) & np.all(np.isfinite(k), axis=(1, 2))
    if not np.all(finite):  # (only read so with drop_invalid)
        notes.append(
            Message(
                f"{option('drop_invalid', True)}: dropped {int(np.sum(~finite))} of {len(t)} "
                f"rows with a missing or non-finite cell (line {int(lines[~finite][0])} first)"
            )
        )
        t, k, lines = t[finite], k[finite], lines[finite]
        t = t - t[0] if len(t) else t
        asymmetry = table.asymmetry[finite]
    else:
        asymmetry = table.asymmetry
    bad = ~(asymmetry <= SYMMETRY_TOL)
    if np.any(bad):
        row = int(np.argmax(bad))
        raise InputError(
            f"{name}: line {lines[row]}: the matrix is not symmetric (|K - K^T| / |K| = "
            f"{asymmetry[row]:.3g}, expected at most {SYMMETRY_TOL:g})"
        )
    k = 0.5 * (k + np.swapaxes(k, 1, 2))
    lam, ok = check_spd(k)
    if not np.all(ok):
        if not drop_invalid:
            row = int(np.argmin(ok))
            raise InputError(f"{name}: line {lines[row]}: {_why(lam[row])}; {_drop_hint()}")
        notes.append(
            Message(
                f"{option('drop_invalid', True)}: dropped {int(np.sum(~ok))} of {len(ok)} rows "
                "whose matrix is not positive definite or is ill-conditioned"
            )
        )
        k, t, lines, lam = k[ok], t[ok], lines[ok], lam[ok]
    far = _scale_outliers(lam)
    if np.any(far):
        row = int(np.argmax(far))
        size = float(np.exp(np.mean(np.log(lam[row]))))
        typical = float(np.exp(np.median(np.mean(np.log(lam), axis=1))))
        why = (
            f"the matrix's size (geometric mean of its eigenvalues) is {size:.3g}, "
            f"{max(size / typical, typical / size):.3g} times the profile's typical {typical:.3g}"
        )
        if not drop_invalid:
            raise InputError(
                f"{name}: line {lines[row]}: {why}: an outlier, which would pull the mean and "
                f"the cycle; {_drop_hint()}"
            )
        notes.append(
            Message(
                f"{option('drop_invalid', True)}: dropped {int(np.sum(far))} of {len(far)} rows "
                f"whose matrix is an outlier in size (line {lines[row]}: {why})"
            )
        )
        keep = ~far
        k, t, lines = k[keep], t[keep], lines[keep]
    if len(t) > 1 and not np.all(np.diff(t) > 0):
        row = int(np.argmin(np.diff(t) > 0)) + 1
        raise InputError(f"{name}: line {lines[row]}: time does not increase")
    return SpdDemo(t_s=t, k=k, source=name, sha256=table.sha256), notes


@dataclass(frozen=True)
class MatrixTable:
    """The matrices of an SPD CSV as written (before any check): ``k`` (m, n, n), ``t_s`` (m,)
    from the first row, the file line of each row, ``|K - K^T| / |K|`` per row (0 for a
    triangle), the eigenvalue columns ``l1..ln`` when present (m, n)."""

    name: str
    t_s: np.ndarray
    k: np.ndarray
    lines: np.ndarray
    asymmetry: np.ndarray
    eigenvalues: np.ndarray | None
    sha256: str
    notes: tuple = ()  # what the reader guessed (a time unit), with its override


def read_matrices(
    source: str,
    *,
    data: bytes | None = None,
    missing: bool = False,
    time_unit: str | None = None,
) -> MatrixTable:
    """Parse an SPD CSV's time and matrix columns (names as the module says); ``data``: the
    source's bytes when the caller has read them already. A cell that is no finite number is
    refused, naming it, or with ``missing`` read as NaN (its row dropped by the caller)."""
    import pandas as pd

    name = display_name(source)
    if data is None:
        data = read_bytes(source, limit=MAX_BYTES, what="SPD profile")
    try:
        frame = pd.read_csv(io.BytesIO(data), skipinitialspace=True)
    except (ValueError, pd.errors.ParserError) as exc:
        raise InputError(f"{name}: cannot read as CSV: {exc}") from None
    names = [str(c) for c in frame.columns]
    time_col = next((c for c in names if normalise_name(c)[0] in _TIMES or _is_unit_time(c)), None)
    if time_col is None:
        raise InputError(
            f"{name}: no time column: expected t (seconds) or t_ns, time [ms], ... beside the "
            f"matrix entries"
        )
    k, asymmetry, eigenvalues = _assemble(
        names, lambda j: _numbers(frame, j, name, missing), len(frame), name
    )
    notes: list = []
    return MatrixTable(
        name=name,
        t_s=_seconds(frame, names.index(time_col), name, missing, time_unit, notes),
        k=k,
        lines=np.arange(len(frame)) + 2,  # the header is line 1
        asymmetry=asymmetry,
        eigenvalues=eigenvalues,
        sha256=hashlib.sha256(data).hexdigest(),
        notes=tuple(notes),
    )


def _assemble(
    names: list[str], column: Callable[[int], np.ndarray], rows: int, name: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Matrices ``k`` (rows, n, n) from the entry columns among ``names`` (``column(j)`` gives
    column j's numbers), their ``|K - K^T| / |K|`` (0 for a triangle) and the eigenvalue
    columns ``l1..ln`` when all are present."""
    found = {key: j for key, j in _entries(names).items() if key[0] != "l"}
    seen: dict[tuple[str, int, int], str] = {}
    for raw in names:
        m = _ENTRY.match(normalise_name(raw)[0])
        if m:
            key = (m.group(1), int(m.group(2)), int(m.group(3)))
            if key in seen:
                raise InputError(
                    f"{name}: columns {seen[key]!r} and {raw!r} name the same matrix entry "
                    "(names are read without their case); rename or drop one"
                )
            seen[key] = raw
    letters = sorted({key[0] for key in found})
    if not letters:
        raise InputError(
            f"{name}: no matrix columns: expected entries named k11,k12,k13,k22,k23,k33 (the "
            "upper triangle) or k11..k33 (all of them)"
        )
    if len(letters) > 1:
        raise InputError(
            f"{name}: columns of {len(letters)} matrices ({', '.join(letters)}): one profile "
            "per file"
        )
    letter = letters[0]
    n = max(max(i, j) for _, i, j in found)
    if n > MAX_SIZE:
        raise InputError(f"{name}: a {n} x {n} matrix: at most {MAX_SIZE} x {MAX_SIZE}")
    if n < 2:
        raise InputError(f"{name}: a 1 x 1 matrix is a number, not an SPD profile")
    full = all((letter, i, j) in found for i in range(1, n + 1) for j in range(1, n + 1))
    k = np.empty((rows, n, n))
    for i in range(1, n + 1):
        for j in range(i, n + 1):
            key = (letter, i, j) if (letter, i, j) in found else (letter, j, i)
            if key not in found:
                expected = ",".join(
                    f"{letter}{a}{b}" for a in range(1, n + 1) for b in range(a, n + 1)
                )
                raise InputError(
                    f"{name}: column {letter}{i}{j} missing: expected {expected} (the upper "
                    f"triangle of the {n} x {n} matrix) or all {n * n} entries"
                )
            k[:, i - 1, j - 1] = k[:, j - 1, i - 1] = column(found[key])
            if i != j and (letter, i, j) in found and (letter, j, i) in found:
                k[:, j - 1, i - 1] = column(found[(letter, j, i)])  # both given: both checked
    asymmetry = np.zeros(rows)
    if full or any(
        (letter, i, j) in found and (letter, j, i) in found
        for i in range(1, n + 1)
        for j in range(i + 1, n + 1)
    ):
        norm = np.linalg.norm(k, axis=(1, 2))
        with np.errstate(invalid="ignore", divide="ignore"):
            asymmetry = np.linalg.norm(k - np.swapaxes(k, 1, 2), axis=(1, 2)) / norm
    normalised = [normalise_name(c)[0] for c in names]
    eigenvalues = None
    if all(f"l{i + 1}" in normalised for i in range(n)):
        eigenvalues = np.column_stack([column(normalised.index(f"l{i + 1}")) for i in range(n)])
    return k, asymmetry, eigenvalues


def matrices_from_columns(
    columns: dict[str, np.ndarray], name: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """The matrices, asymmetries and eigenvalue columns (as :func:`read_matrices`) of a piece
    whose columns were read by name (e.g. the other columns of an orientation file)."""
    names = list(columns)
    rows = len(next(iter(columns.values()))) if columns else 0
    return _assemble(names, lambda j: np.asarray(columns[names[j]], dtype=float), rows, name)


def _is_unit_time(column: str) -> bool:
    base, unit = normalise_name(column)
    return time_unit_of(base, unit) is not None


def _numbers(frame, j: int, name: str, missing: bool = False) -> np.ndarray:
    import pandas as pd

    series, column = frame.iloc[:, j], str(frame.columns[j])
    values = np.array(pd.to_numeric(series, errors="coerce"), dtype=float)  # (a writable copy)
    bad = ~np.isfinite(values)
    if missing:
        values[bad] = np.nan
    elif np.any(bad):
        row = int(np.argmax(bad))
        raise InputError(
            f"{name}: line {row + 2}: column {column}: expected a finite number, got "
            f"{_cell(series.iloc[row])}; {_drop_hint()}"
        )
    return values


def _cell(value) -> str:
    """A cell as the user wrote it, for a message (pandas reads empty and nan cells as NaN)."""
    if isinstance(value, str):
        return repr(value)
    if value != value:
        return "an empty or NaN cell"
    return repr(str(value))


def _seconds(
    frame, j: int, name: str, missing: bool = False, time_unit: str | None = None, notes=None
) -> np.ndarray:
    """Seconds from the first sample (the first with a time), in ``time_unit``, else the
    header's, else by the orientation reader's rule (an epoch 2000-2100 in exactly one unit,
    announced in ``notes``; other floats seconds; other integers refused); integer stamps stay
    exact integers until subtracted."""
    from pdmp_cli.io.tabular import epoch_note, guess_time_unit

    series, column = frame.iloc[:, j], str(frame.columns[j])
    base, unit = normalise_name(column)
    declared = time_unit or time_unit_of(base, unit)
    if declared is None:
        declared = guess_time_unit(name, column, series.to_numpy())
        if declared != "s" and notes is not None:
            notes.append(epoch_note(column, declared, series.dtype.kind in "iu"))
    if series.dtype.kind in "iu":
        ticks = series.to_numpy(dtype=np.int64)
        return (ticks - ticks[0]) / _PER_SECOND[declared]
    values = _numbers(frame, j, name, missing)
    finite = values[np.isfinite(values)]
    return (values - (finite[0] if len(finite) else 0.0)) / _PER_SECOND[declared]


OUTLIER_SPREAD = 10.0
OUTLIER_FACTOR = 100.0
"""A matrix whose size (the geometric mean of its eigenvalues) is more than
:data:`OUTLIER_FACTOR` times from the profile's median size, and more than
:data:`OUTLIER_SPREAD` times the sizes' median absolute deviation (in log), is an outlier."""


def _scale_outliers(lam: np.ndarray) -> np.ndarray:
    """Rows (m,) whose matrix is an outlier in size, of eigenvalues ``lam`` (m, n), all > 0."""
    if len(lam) < 8:
        return np.zeros(len(lam), dtype=bool)
    size = np.mean(np.log(lam), axis=1)
    middle = float(np.median(size))
    spread = float(np.median(np.abs(size - middle)))
    off = np.abs(size - middle)
    return (off > np.log(OUTLIER_FACTOR)) & (off > OUTLIER_SPREAD * spread)


def _why(lam: np.ndarray) -> str:
    if not np.all(np.isfinite(lam)):
        return "the matrix has non-finite entries"
    if lam[0] <= 0.0:
        return (
            f"the matrix is not positive definite (smallest eigenvalue {lam[0]:.6g}, largest "
            f"{lam[-1]:.6g})"
        )
    return (
        f"the matrix is ill-conditioned (condition number {lam[-1] / lam[0]:.3g}, at most "
        f"{MAX_CONDITION:.0e}; eigenvalues {lam[0]:.6g} to {lam[-1]:.6g})"
    )


def _drop_hint() -> str:
    return f"{option('drop_invalid', True)} drops such rows"


def spd_csv_piece(
    piece: SpdRollout, *, first: bool = True, digits: int = 9, letter: str = "k"
) -> bytes:
    """CSV of a reproduced profile: ``t`` (s, 9 decimals), the upper triangle ``k11,k12,...``
    and the eigenvalues ``l1..ln`` in ascending order (``digits`` decimals: 15 significant
    digits of the largest entry, chosen once per output so that every piece agrees); the
    header only on the ``first`` piece."""
    n = piece.k.shape[-1]
    rows, cols = np.triu_indices(n)
    names = ["t", *(f"{letter}{i + 1}{j + 1}" for i, j in zip(rows, cols, strict=True))]
    names += [f"l{i + 1}" for i in range(n)]
    columns = [piece.t_s, *(piece.k[:, i, j] for i, j in zip(rows, cols, strict=True))]
    columns += list(piece.eigenvalues.T)
    if digits > MAX_DECIMALS:
        # Entries so small that 15 significant digits need more decimals than a fixed-point
        # table writes: the matrices in exponent form (the times as always).
        body = "".join(
            f"{row[0]:.9f}".rstrip("0").rstrip(".") + "".join(f",{v:.15g}" for v in row[1:]) + "\n"
            for row in np.column_stack(columns).tolist()
        )
        return ((",".join(names) + "\n") if first else "").encode() + body.encode()
    decimals = [9] + [digits] * (len(columns) - 1)
    return format_table(columns, decimals, ",".join(names) if first else None)


MAX_DECIMALS = 15
"""Most decimals a reproduced profile is written with in fixed point."""
