"""Rows read as they arrive (``fit --online``, ``follow``)."""

from __future__ import annotations

import io

import numpy as np
import pytest

from pdmp_cli.io.linestream import iter_rows, iter_snapshots


def _stream(t: np.ndarray) -> io.BytesIO:
    rows = "".join(f"{x!r},1,0,0,0\n" for x in t.tolist())
    return io.BytesIO(("t,qw,qx,qy,qz\n" + rows).encode())


def test_a_time_jump_does_not_turn_every_later_row_into_a_checkpoint() -> None:
    # 10 s of rows, a jump of 10,000 s, 10 s more: checkpoints every 2 s of data.
    t = np.concatenate([np.arange(1000) / 100.0, 1e4 + np.arange(1000) / 100.0])
    snaps = list(iter_snapshots(_stream(t), "<test>", checkpoint_s=2.0))
    assert len(snaps) == 10  # 2, 4, 6, 8 s; the jump; 4 more 2 s apart after it; the end (was 1000)
    assert snaps[-1].final and not any(s.final for s in snaps[:-1])
    assert [len(s.t) for s in snaps][:5] == [201, 401, 601, 801, 1001]


def test_rows_come_with_their_line_numbers_and_nan_where_unreadable() -> None:
    rows = iter_rows(io.BytesIO(b"t,qw,qx,qy,qz\n\n0.5,1,0,0,0\nx,1,0,0,0\n1.5,1,0,0\n"), "s")
    got = list(rows)
    assert [r.line for r in got] == [3, 4, 5]
    assert got[0].t == 0.5 and got[0].q_wxyz == (1.0, 0.0, 0.0, 0.0) and got[0].problem is None
    assert np.isnan(got[1].t) and got[1].problem == "time 'x' is not a number"
    assert got[2].problem.startswith("4 fields, the header 5")  # the file reader's rule
    rows = iter_rows(io.BytesIO(b"t_ns,qw,qx,qy,qz\n1700000000000000001,1,0,0,0\n"), "s")
    assert next(rows).t == 1700000000000000001  # exact: an int, not a float


@pytest.mark.parametrize(
    ("header", "cell", "unit", "want"),
    [
        ("t_ms", "1500", None, 1_500_000_000),  # integer ms: int nanoseconds
        ("t [ms]", "1500.5", None, 1.5005),  # decimal ms: float seconds
        ("time_us", "2000000", None, 2_000_000_000),
        ("t", "1500", "ms", 1_500_000_000),  # --time-unit
        ("t", "1700000000000", None, 1_700_000_000_000_000_000),  # an epoch in ms, guessed
        ("t", "0.25", None, 0.25),
    ],
)
def test_time_units_are_read_as_a_file_reads_them(header, cell, unit, want) -> None:
    notes: list = []
    text = f"{header},qw,qx,qy,qz\n{cell},1,0,0,0\n".encode()
    row = next(iter_rows(io.BytesIO(text), "s", time_unit=unit, notes=notes))
    assert row.t == want and type(row.t) is type(want)
    assert bool(notes) == (header == "t" and unit is None and "." not in cell)


def test_a_two_row_header_is_read_as_a_file_reads_it() -> None:
    text = (
        b"Time (s);Vicon Orientation;;;;IMU Acceleration;;\n;W;X;Y;Z;X;Y;Z\n0.5;1;0;0;0;0;0;9.8\n"
    )
    row = next(iter_rows(io.BytesIO(text), "s"))
    assert row.line == 3 and row.t == 0.5 and row.q_wxyz == (1.0, 0.0, 0.0, 0.0)


def test_a_byte_order_mark_is_taken_and_non_utf8_refused_on_its_line() -> None:
    from pdmp_cli.core.errors import InputError

    rows = iter_rows(io.BytesIO(b"\xef\xbb\xbft,qw,qx,qy,qz\n0,1,0,0,0\n"), "s")
    assert next(rows).t == 0.0
    rows = iter_rows(io.BytesIO(b"t,qw,qx,qy,qz\n0,1,0,0,0\n0.1,\xe9,0,0,0\n"), "in.csv")
    next(rows)
    with pytest.raises(InputError, match=r"in.csv: line 3 is not UTF-8"):
        next(rows)
