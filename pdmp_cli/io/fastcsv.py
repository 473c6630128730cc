"""Fixed-point CSV formatting in numpy: whole columns to ASCII at once, no per-value Python.

CPython formats a float in about a microsecond, so ``numpy.savetxt`` spends over a second on a
200k-row trajectory. Here every column is scaled to an integer number of its last decimal, its
digits are extracted for all rows with integer arithmetic into a byte matrix, unused positions
(leading zeros, trailing fractional zeros, the sign of non-negative values) are marked 0 and
squeezed out at the end. The text is what ``"%.{d}f"`` prints, less trailing zeros. Columns
whose values are too large for exact integer scaling (``|v| * 10**d >= 2**53``) or not finite are
formatted with ``repr`` instead.

Where the compiled kernels are installed (:mod:`pdmp_cli.core.native`), a C twin writes the same
bytes row by row, several times faster; this NumPy path is its reference.
"""

from __future__ import annotations

import numpy as np

from pdmp_cli.core import native

__all__ = ["format_table"]

_LIMIT = float(2**53)


_TRIPLES = np.array([list(f"{i:03d}".encode()) for i in range(1000)], dtype=np.uint8)


def _digits(values: np.ndarray, out: np.ndarray, first: int, count: int) -> None:
    """Write the ``count`` lowest decimal digits of ``values`` (int64 >= 0) as ASCII into rows
    ``first .. first + count - 1`` of ``out``, three digits per table lookup."""
    rest = values
    end = first + count
    while count > 0:
        take = min(3, count)
        rest, group = np.divmod(rest, 1000)
        out[end - take : end] = _TRIPLES[group, 3 - take :].T
        end -= take
        count -= take


def _column(values: np.ndarray, decimals: int) -> np.ndarray:
    """(width, n) uint8 ASCII of one column (one row per character position), 0 where unused."""
    scale = 10.0**decimals
    scaled = np.rint(np.abs(values) * scale)
    if not np.all(np.isfinite(scaled)) or (len(scaled) and scaled.max() >= _LIMIT):
        text = [repr(float(v)) for v in values]
        width = max(len(s) for s in text)
        out = np.zeros((len(values), width), dtype=np.uint8)
        for i, s in enumerate(text):
            out[i, : len(s)] = np.frombuffer(s.encode(), dtype=np.uint8)
        return np.ascontiguousarray(out.T)
    total = scaled.astype(np.int64)
    ip, fp = np.divmod(total, 10**decimals)
    n = len(values)
    int_width = max(1, len(str(int(ip.max())))) if n else 1
    width = 1 + int_width + 1 + decimals
    out = np.empty((width, n), dtype=np.uint8)
    zero = ord("0")
    out[0] = np.where((values < 0) & (total > 0), ord("-"), 0)
    _digits(ip, out, 1, int_width)
    # Leading zeros of the integer part are unused, but the units digit always shows.
    leading = np.ones(n, dtype=bool)
    for k in range(1, int_width):
        leading &= out[k] == zero
        out[k][leading] = 0
    if decimals:
        _digits(fp, out, width - decimals, decimals)
        # Trailing zeros are unused; with no fractional digit left the point goes too.
        trailing = np.ones(n, dtype=bool)
        for k in range(width - 1, width - 1 - decimals, -1):
            trailing &= out[k] == zero
            out[k][trailing] = 0
        out[1 + int_width] = np.where(trailing, 0, ord("."))
    else:
        out[1 + int_width] = 0
    return out


def format_table(columns: list[np.ndarray], decimals: list[int], header: str | None) -> bytes:
    """CSV text of equal-length float columns with the given fractional digits per column.

    Parameters
    ----------
    columns : list of ndarray, shape (n,)
    decimals : list of int, digits after the point per column (trailing zeros dropped)
    header : str or None, the first line (without newline); None for rows only (a table
        continued in pieces)
    """
    lead = b"" if header is None else header.encode() + b"\n"
    n = len(columns[0])
    fast = native.kernels()
    if fast is not None and n:
        body = fast.format_rows(columns, decimals)
        if body is not None:
            return lead + body
    parts = []
    for j, (col, d) in enumerate(zip(columns, decimals, strict=True)):
        parts.append(_column(np.asarray(col, dtype=float), d))
        sep = np.full((1, n), ord("\n") if j == len(columns) - 1 else ord(","), dtype=np.uint8)
        parts.append(sep)
    body = np.concatenate(parts, axis=0).T.ravel() if n else np.zeros(0, dtype=np.uint8)
    return lead + body[body != 0].tobytes()
