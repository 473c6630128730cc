"""The reader of text trajectories (CSV, TUM, EuRoC, ``ros2 topic echo --csv`` rows): the
``read`` and ``inspect`` functions of the ``text`` entry of
:data:`pdmp_cli.io.formats.CONTAINERS`; the parsing is :mod:`pdmp_cli.io.tabular`'s.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pdmp_cli.core import stats
from pdmp_cli.io.sources import ReadOptions, Samples, Source

__all__ = ["inspect_text", "read_text"]


def read_text(
    source: Source, opts: ReadOptions, progress: Callable[[int, int], None] | None = None
) -> Samples:
    """The samples of a text input, as :func:`~pdmp_cli.io.tabular.read_samples` parses them
    (the time column in its own unit, with the notes on how it was read)."""
    raw = _read_text(source, opts)
    # Parsed: let a large file's bytes go before validation allocates its own arrays. (A
    # source is read once; its name and sha256 stay.)
    source.data = None
    return Samples(raw.t, raw.q_wxyz, raw.p_xyz, row_offset=raw.row_offset, notes=list(raw.notes))


def _read_text(source: Source, opts: ReadOptions):
    """The raw columns of a text input, as :func:`~pdmp_cli.io.tabular.read_samples` reads them."""
    from pdmp_cli.io.tabular import read_samples

    return read_samples(
        source.name if source.path is None else str(source.path),
        columns=opts.columns,
        data=source.data,
        fmt=opts.format,
        time=opts.time,
        sha256=source.sha256 or None,
        time_unit=opts.time_unit,
        msg_type=opts.msg_type,
    )


def inspect_text(source: Source, opts: ReadOptions) -> dict:
    """What a text input holds: the detected columns, rows pdmp would drop, span and rate; an
    SPD profile's matrices, sizes and refused rows."""
    if opts.columns is None and _spd_header(source):
        return _inspect_spd(source)
    raw = _read_text(source, opts)
    t = raw.t
    usable = np.all(np.isfinite(raw.q_wxyz), axis=1)
    if t.dtype.kind == "f":
        usable &= np.isfinite(t)
    if raw.p_xyz is not None:
        usable &= np.all(np.isfinite(raw.p_xyz), axis=1)
    kept = raw.seconds_from(t[usable][0]) if usable.any() else np.zeros(0)
    kept = kept[usable]
    span = float(kept[-1] - kept[0]) if len(kept) else 0.0
    steps = np.diff(kept)
    backwards = int(np.count_nonzero(kept[1:] <= np.maximum.accumulate(kept)[:-1]))
    median = float(stats.median(steps)) if len(steps) else 0.0
    return {
        "file": source.name,
        "format": "text",
        "samples": len(t),
        "incomplete_rows": int(len(t) - usable.sum()),
        "unordered_rows": backwards,
        "notes": list(raw.notes),
        "duration_s": span,
        "rate_hz": (len(kept) - 1) / span if span > 0 else 0.0,
        "median_step_s": median,
        "median_rate_hz": 1.0 / median if median > 0 else 0.0,
        "columns": list(raw.columns),
        "header_rows": raw.header_rows,
        "layout": raw.layout or None,
        "position": raw.p_xyz is not None,
    }


def _spd_header(source: Source) -> bool:
    """Whether a text input's first line names an SPD profile's matrix entries."""

    if source.data is not None:
        head = source.data[:65536]
    else:
        with open(source.path, "rb") as fh:  # type: ignore[arg-type]
            head = fh.read(65536)
    first = head.decode("utf-8-sig", errors="replace").lstrip().split("\n", 1)[0]
    import re

    if not re.search(r"(^|[,;\t ])[A-Za-z]+_?[1-9][1-9]\s*($|[,;\t ])", first):
        return False  # no matrix entry named: the SPD reader is not even imported
    from pdmp_cli.io.spd_table import is_spd_header

    return is_spd_header(first)


def _inspect_spd(source: Source) -> dict:
    """What an SPD profile CSV holds: its rows, span, matrix size and how many rows a fit
    would refuse (a missing cell, not symmetric, not positive definite or ill-conditioned)."""
    from pdmp_cli.core.methods.spd import MAX_CONDITION, SYMMETRY_TOL, check_spd
    from pdmp_cli.io.spd_table import read_matrices

    table = read_matrices(
        source.name if source.path is None else str(source.path), data=source.data, missing=True
    )
    t, k = table.t_s, table.k
    finite = np.isfinite(t) & np.all(np.isfinite(k), axis=(1, 2))
    _, ok = check_spd(0.5 * (k + np.swapaxes(k, 1, 2)))
    kept = t[finite]
    steps = np.diff(kept)
    median = float(stats.median(steps)) if len(steps) else 0.0
    span = float(kept[-1] - kept[0]) if len(kept) else 0.0
    return {
        "file": source.name,
        "format": "spd profile",
        "samples": len(t),
        "size": int(k.shape[-1]),
        "duration_s": span,
        "rate_hz": (len(kept) - 1) / span if span > 0 else 0.0,
        "median_step_s": median,
        "median_rate_hz": 1.0 / median if median > 0 else 0.0,
        "incomplete_rows": int(np.sum(~finite)),
        "unordered_rows": int(np.count_nonzero(steps <= 0)),
        "asymmetric_rows": int(np.sum(finite & ~(table.asymmetry <= SYMMETRY_TOL))),
        "not_spd_rows": int(np.sum(finite & ~ok)),
        "max_condition": MAX_CONDITION,
        "notes": [],
    }
