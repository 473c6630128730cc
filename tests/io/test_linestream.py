"""Rows read as they arrive (``fit --online``, ``follow``)."""

from __future__ import annotations

import io

import numpy as np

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
    is_ns, rows = iter_rows(
        io.BytesIO(b"t,qw,qx,qy,qz\n\n0.5,1,0,0,0\nx,1,0,0,0\n1.5,1,0,0\n"), "s"
    )
    got = list(rows)
    assert not is_ns and [r.line for r in got] == [3, 4, 5]
    assert got[0].t == 0.5 and got[0].q_wxyz == (1.0, 0.0, 0.0, 0.0)
    assert np.isnan(got[1].t) and np.isnan(got[2].q_wxyz[0])
    is_ns, rows = iter_rows(io.BytesIO(b"t_ns,qw,qx,qy,qz\n1700000000000000001,1,0,0,0\n"), "s")
    assert is_ns and next(rows).t == 1700000000000000001  # exact: an int, not a float


def test_a_byte_order_mark_is_taken_and_non_utf8_refused_on_its_line() -> None:
    import pytest

    from pdmp_cli.core.errors import InputError

    _, rows = iter_rows(io.BytesIO(b"\xef\xbb\xbft,qw,qx,qy,qz\n0,1,0,0,0\n"), "s")
    assert next(rows).t == 0.0
    _, rows = iter_rows(io.BytesIO(b"t,qw,qx,qy,qz\n0,1,0,0,0\n0.1,\xe9,0,0,0\n"), "in.csv")
    next(rows)
    with pytest.raises(InputError, match=r"in.csv: line 3 is not UTF-8"):
        next(rows)
