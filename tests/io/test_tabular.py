"""CSV reading: column detection by name, any order, units, delimiters, and clear refusals."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pdmp_cli.core.errors import InputError
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.io.tabular import read_samples, read_text_trajectory, rollout_csv_bytes
from tests.conftest import write_csv

T = np.arange(12) * 0.01
Q = quat.exp(np.column_stack([0.2 * np.sin(T * 9), 0.1 * np.cos(T * 7), 0.05 * T]))


@pytest.mark.parametrize(
    "header",
    [
        "t,qw,qx,qy,qz",
        "time,qx,qy,qz,qw",
        "TIME_S,QZ,QW,QY,QX",
        "timestamp,w,x,y,z",
        "t,orientation.x,orientation.y,orientation.z,orientation.w",
        "Time,q_w,q_z,q_x,q_y",
    ],
)
def test_columns_found_by_name_in_any_order(tmp_path: Path, header: str) -> None:
    raw = read_samples(str(write_csv(tmp_path / "d.csv", T, Q, header)))
    np.testing.assert_allclose(raw.q_wxyz, Q, atol=1e-15)
    np.testing.assert_allclose(raw.t, T)
    assert raw.row_offset == 2


def test_position_columns_next_to_a_quaternion(tmp_path: Path) -> None:
    path = tmp_path / "pose.csv"
    table = np.column_stack([T, T, 2 * T, 3 * T, Q[:, 1:], Q[:, 0]])
    np.savetxt(path, table, delimiter=",", header="t,x,y,z,qx,qy,qz,qw", comments="", fmt="%.17g")
    np.testing.assert_allclose(read_samples(str(path)).q_wxyz, Q, atol=1e-15)


def test_euroc_style_header_with_units_and_nanoseconds(tmp_path: Path) -> None:
    path = tmp_path / "gt.csv"
    t_ns = 1403715273262142976 + np.arange(12, dtype=np.int64) * 5_000_000
    lines = [
        "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], "
        "q_RS_y [], q_RS_z []"
    ]
    lines += [
        f"{a}, 0.5, 0.25, 1.0, " + ", ".join(repr(float(v)) for v in q)
        for a, q in zip(t_ns, Q, strict=True)
    ]
    path.write_text("\n".join(lines) + "\n")
    traj, raw = read_text_trajectory(str(path))
    np.testing.assert_array_equal(traj.p_xyz[0], [0.5, 0.25, 1.0])
    assert raw.t.dtype == np.int64
    np.testing.assert_allclose(traj.t_s, np.arange(12) * 0.005, atol=1e-15)


@pytest.mark.parametrize("sep", [";", "\t", " "])
def test_other_delimiters(tmp_path: Path, sep: str) -> None:
    path = tmp_path / "d.txt"
    rows = [sep.join(["t", "qw", "qx", "qy", "qz"])]
    rows += [sep.join(repr(float(v)) for v in (a, *q)) for a, q in zip(T, Q, strict=True)]
    path.write_text("\n".join(rows) + "\n")
    np.testing.assert_allclose(read_samples(str(path)).q_wxyz, Q)


def test_columns_override(tmp_path: Path) -> None:
    path = tmp_path / "odd.csv"
    table = np.column_stack([T, Q])
    np.savetxt(path, table, delimiter=",", header="clock,a,b,c,d", comments="", fmt="%.17g")
    with pytest.raises(InputError, match="no time column"):
        read_samples(str(path))
    raw = read_samples(str(path), columns="clock,a,b,c,d")
    np.testing.assert_allclose(raw.q_wxyz, Q)
    with pytest.raises(InputError, match=r"columns=\.\.\. names e not in the header"):
        read_samples(str(path), columns="clock,a,b,c,e")


@pytest.mark.parametrize(
    ("content", "match"),
    [
        (b"", "empty file"),
        (b"\n\n  \n", "empty file"),
        (b"0.0,1,0,0,0\n0.1,1,0,0,0\n", "no header row"),
        (b"t,qx,qy,qz\n0,0,0,0\n", r"no quaternion columns.*partial|no quaternion columns"),
        (b"t,qw,qx,qy\n0,1,0,0\n", r"no quaternion columns.*\(found partial sets q: wxy\)"),
        (
            b"t,qw,qx,qy,qz,orientation.w,orientation.x,orientation.y,orientation.z\n",
            "ambiguous quaternion columns",
        ),
        (b"t,time,qw,qx,qy,qz\n", "ambiguous time column"),
        (b"tqwqxqyqz\n1\n", "single column"),
        (b'{"format": "pdmp-model"}', "JSON"),
        (b"\x89PNG\r\n\x1a\n\x00\x00", "binary"),
    ],
)
def test_refusals_name_the_file(tmp_path: Path, content: bytes, match: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_bytes(content)
    with pytest.raises(InputError, match=match) as err:
        read_samples(str(path))
    assert str(err.value).startswith(str(path))


def test_missing_file() -> None:
    with pytest.raises(InputError, match=r"nope\.csv: no such file"):
        read_samples("nope.csv")


def test_non_numeric_and_empty_cells_are_rows_with_missing_values(tmp_path: Path) -> None:
    path = write_csv(tmp_path / "d.csv", T, Q)
    lines = path.read_text().splitlines()
    lines[3] = "0.02,abc,0,0,0"
    lines[6] = ",,,,"
    path.write_text("\n".join(lines) + "\n\n\n")  # trailing blank lines are not rows
    with pytest.raises(InputError, match=r"2 row\(s\) with missing.*row 4, 7"):
        read_text_trajectory(str(path))
    traj, _ = read_text_trajectory(str(path), drop_invalid=True)
    assert len(traj) == 10


def test_rollout_csv_round_trips_through_the_reader(tmp_path: Path) -> None:
    omega = np.random.default_rng(0).normal(size=(12, 3))
    path = tmp_path / "out.csv"
    path.write_bytes(rollout_csv_bytes(T, Q, omega))
    assert path.read_text().splitlines()[0] == "t,qw,qx,qy,qz,wx,wy,wz"
    raw = read_samples(str(path))
    np.testing.assert_allclose(raw.q_wxyz, Q, rtol=0, atol=5e-16)  # 15 decimals
    np.testing.assert_allclose(raw.t, T)


def test_tum_file_with_comments(tmp_path: Path) -> None:
    path = tmp_path / "gt.txt"
    lines = ["# ground truth", "# timestamp tx ty tz qx qy qz qw"]
    for i, (a, q) in enumerate(zip(T + 1305031102.175304, Q, strict=True)):
        a, q = float(a), [float(v) for v in q]
        lines.append(f"{a!r} {i * 0.1} 0.5 -1 {q[1]!r} {q[2]!r} {q[3]!r} {q[0]!r}")
        if i == 4:
            lines.append("# a comment in the middle")
    path.write_text("\n".join(lines) + "\n")
    traj, _ = read_text_trajectory(str(path))
    np.testing.assert_allclose(traj.q_wxyz, Q, atol=1e-15)
    np.testing.assert_allclose(traj.p_xyz[:, 0], np.arange(12) * 0.1)
    np.testing.assert_allclose(traj.t_s, T, atol=1e-6)
    # Rows are named by their line in the file, comments counted.
    lines[9] = lines[9].replace(lines[9].split()[4], "nan")
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=r"\(row 10\)"):
        read_text_trajectory(str(path))


def test_rostopic_echo_csv_header_or_log_time(tmp_path: Path) -> None:
    path = tmp_path / "echo.csv"
    stamp = 1_600_000_000_000_000_000 + np.arange(12, dtype=np.int64) * 10_000_000
    log = stamp + 3_000_000 + np.arange(12) * 1_000
    head = (
        "%time,field.header.seq,field.header.stamp,field.header.frame_id,"
        "field.pose.position.x,field.pose.position.y,field.pose.position.z,"
        "field.pose.orientation.x,field.pose.orientation.y,field.pose.orientation.z,"
        "field.pose.orientation.w"
    )
    rows = [head] + [
        f"{lt},{i},{st},map,{i * 0.5},0,0,{q[1]!r},{q[2]!r},{q[3]!r},{q[0]!r}"
        for i, (lt, st, q) in enumerate(zip(log, stamp, Q.tolist(), strict=True))
    ]
    path.write_text("\n".join(rows) + "\n")
    raw = read_samples(str(path))
    np.testing.assert_array_equal(raw.t, stamp)
    np.testing.assert_allclose(raw.q_wxyz, Q)
    np.testing.assert_allclose(raw.p_xyz[:, 0], np.arange(12) * 0.5)
    np.testing.assert_array_equal(read_samples(str(path), time="log").t, log)


def test_forced_formats(tmp_path: Path) -> None:
    path = tmp_path / "gt.csv"
    t_ns = np.arange(12, dtype=np.int64) * 5_000_000  # small ns stamps: not recognisable alone
    lines = ["#timestamp, q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z []"]
    lines += [f"{a}, " + ", ".join(repr(float(v)) for v in q) for a, q in zip(t_ns, Q, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match="without a unit"):  # seconds? ns? pdmp cannot tell
        read_samples(str(path))
    raw = read_samples(str(path), fmt="euroc")
    assert raw.t.dtype == np.int64 and raw.t[1] == 5_000_000


def test_position_columns_partly_present_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "pose.csv"
    np.savetxt(
        path,
        np.column_stack([T, Q, T, T]),
        delimiter=",",
        comments="",
        fmt="%.17g",
        header="t,qw,qx,qy,qz,x,y",
    )
    with pytest.raises(InputError, match=r"position columns partly present \(x, y; missing z\)"):
        read_samples(str(path))


def test_angular_velocity_columns_are_not_a_position(tmp_path: Path) -> None:
    path = tmp_path / "rollout.csv"
    path.write_bytes(rollout_csv_bytes(T, Q, np.ones((12, 3))))
    assert read_samples(str(path)).p_xyz is None


@pytest.mark.parametrize("newline", [b"\n", b"\r\n"])
@pytest.mark.parametrize("bom", [b"", b"\xef\xbb\xbf"])
def test_chunked_reading_equals_reading_whole(tmp_path: Path, newline: bytes, bom: bytes) -> None:
    """A file over the 1 MB head, read 7000 rows at a time: the same columns as read_samples,
    with interior blank lines as missing rows and trailing blank lines dropped."""
    from pdmp_cli.io.tabular import read_sample_chunks

    rng = np.random.default_rng(3)
    q = quat.normalize(rng.normal(size=(30_000, 4)))
    rows = [b"", b"time;qx;qy;qz;qw;x;y;z"]  # a blank line before the header
    for i, (w, x, y, z) in enumerate(q):
        rows.append(f"{i * 0.001:.3f};{x!r};{y!r};{z!r};{w!r};1;2;3".encode())
    rows[20_000] = b""  # a blank line inside the data: a row of missing values
    path = tmp_path / "big.csv"
    path.write_bytes(bom + newline.join(rows) + newline * 3 + b"  " + newline)
    assert path.stat().st_size > 1 << 20
    whole = read_samples(str(path))
    pieces = list(read_sample_chunks(str(path), rows=7000))
    assert [len(p.t) for p in pieces] == [7000] * 4 + [2000]
    assert [p.row_offset for p in pieces] == [whole.row_offset + 7000 * k for k in range(5)]
    np.testing.assert_array_equal(np.concatenate([p.t for p in pieces]), whole.t)
    np.testing.assert_array_equal(np.concatenate([p.q_wxyz for p in pieces]), whole.q_wxyz)
    np.testing.assert_array_equal(np.concatenate([p.p_xyz for p in pieces]), whole.p_xyz)
    assert np.isnan(whole.q_wxyz[20_000 - 2]).all() and len(whole.t) == 30_000


def test_chunked_reading_of_small_and_bad_inputs_is_read_samples(tmp_path: Path) -> None:
    from pdmp_cli.io.tabular import read_sample_chunks

    path = write_csv(tmp_path / "small.csv", np.arange(5) * 0.1, quat.normalize(np.ones((5, 4))))
    (piece,) = read_sample_chunks(str(path))
    np.testing.assert_array_equal(piece.q_wxyz, read_samples(str(path)).q_wxyz)
    bad = tmp_path / "bad.csv"
    bad.write_bytes(b"t,qw,qx,qy,qz\n" + b"0,1,0,0,0\n" * 200_000 + b"0,1,0,\xff,0\n")
    with pytest.raises(InputError, match="not UTF-8"):
        list(read_sample_chunks(str(bad)))


def _timed(tmp_path: Path, header: str, stamps: list[str]) -> Path:
    q = Q[: len(stamps)]
    rows = [f"{s},{w},{x},{y},{z}" for s, (w, x, y, z) in zip(stamps, q, strict=True)]
    path = tmp_path / "d.csv"
    path.write_text(f"{header},qw,qx,qy,qz\n" + "\n".join(rows) + "\n")
    return path


EPOCH_S = 1_700_000_000  # 2023-11-14


@pytest.mark.parametrize(
    ("header", "stamps", "unit", "note"),
    [
        ("t_ms", [str(5 * i) for i in range(12)], None, None),
        ("time [ms]", [f"{5.0 * i}" for i in range(12)], None, None),
        ("time (us)", [str(5000 * i) for i in range(12)], None, None),
        ("timestamp_us", [str(EPOCH_S * 10**6 + 5000 * i) for i in range(12)], None, None),
        ("stamp [µs]", [str(5000 * i) for i in range(12)], None, None),
        ("t", [str(EPOCH_S * 1000 + 5 * i) for i in range(12)], None, "as Unix ms"),
        ("t", [str(EPOCH_S * 10**6 + 5000 * i) for i in range(12)], None, "as Unix us"),
        ("t", [str(EPOCH_S * 10**9 + 5 * 10**6 * i) for i in range(12)], None, "as Unix ns"),
        ("t", [f"{0.005 * i:.3f}" for i in range(12)], None, None),
        ("t", [str(5 * 10**13 + 5 * 10**6 * i) for i in range(12)], "ns", None),
        ("t", [str(5 * i) for i in range(12)], "ms", None),
    ],
)
def test_time_units_from_the_header_the_values_or_the_option(
    tmp_path: Path, header: str, stamps: list[str], unit: str | None, note: str | None
) -> None:
    """A ``time [ms]``, ``t_ms`` or integer-epoch column is not read as seconds."""
    raw = read_samples(str(_timed(tmp_path, header, stamps)), time_unit=unit)
    np.testing.assert_allclose(np.diff(raw.t_s), 0.005, rtol=0, atol=1e-12)
    if note is None:
        assert not raw.notes
    else:
        assert note in raw.notes[0] and "time_unit=... overrides" in raw.notes[0]


@pytest.mark.parametrize(
    "stamps",
    [
        [str(5 * 10**13 + 5 * 10**6 * i) for i in range(12)],  # ns since boot
        [str(5 * i) for i in range(12)],  # an integer counter: ms? frames?
    ],
)
def test_integer_times_of_no_knowable_unit_are_refused(tmp_path: Path, stamps: list[str]) -> None:
    with pytest.raises(InputError, match=r"without a unit.*time_unit=\.\.\. \(s, ms, us or ns"):
        read_samples(str(_timed(tmp_path, "t", stamps)))


def test_float_times_seconds_apart_get_a_note(tmp_path: Path) -> None:
    raw = read_samples(str(_timed(tmp_path, "time", [f"{5.0 * i}" for i in range(12)])))
    assert "samples 5 s apart" in raw.notes[0] and "time_unit='ms'" in raw.notes[0]


@pytest.mark.parametrize("bad_row", [0, 5, 11])
def test_a_row_with_more_or_fewer_fields_than_the_header_is_refused(
    tmp_path: Path, bad_row: int
) -> None:
    """``t,qw,0,qx,qy,qz`` under a 5-name header shifted values into the wrong
    columns without a word (pandas takes the fields by position)."""
    rows = [f"{t},{w},{x},{y},{z}" for t, (w, x, y, z) in zip(T, Q, strict=True)]
    for extra in (
        f"{T[bad_row]},{Q[bad_row][0]},0,{Q[bad_row][1]},{Q[bad_row][2]},{Q[bad_row][3]}",
        f"{T[bad_row]},{Q[bad_row][0]},{Q[bad_row][1]},{Q[bad_row][2]}",
    ):
        shifted = list(rows)
        shifted[bad_row] = extra
        path = tmp_path / "d.csv"
        path.write_text("t,qw,qx,qy,qz\n" + "\n".join(shifted) + "\n")
        fields = extra.count(",") + 1
        with pytest.raises(
            InputError, match=rf"line {bad_row + 2} has {fields} fields, the header 5"
        ):
            read_samples(str(path))
    path.write_text("t,qw,qx,qy,qz\n" + "\n".join(rows) + "\n\n")  # blank lines stay rows
    assert len(read_samples(str(path)).t) == 12


def _write(tmp_path: Path, header: str, rows: list[str], name: str = "d.csv") -> Path:
    path = tmp_path / name
    path.write_text((header + "\n" if header else "") + "\n".join(rows) + "\n")
    return path


def _cells(i: int, layout: str) -> str:
    w, x, y, z = Q[i]
    return layout.format(t=T[i], w=w, x=x, y=y, z=z)


def test_two_quaternion_sets_are_ambiguous_and_never_positions(tmp_path: Path) -> None:
    rows = [_cells(i, "{t},{w},{x},{y},{z},{w},{x},{y},{z}") for i in range(12)]
    path = _write(tmp_path, "t,qw,qx,qy,qz,w,x,y,z", rows)
    with pytest.raises(InputError, match="ambiguous quaternion columns, 2 complete sets"):
        read_samples(str(path))
    raw = read_samples(str(path), columns="t,qw,qx,qy,qz")
    assert raw.p_xyz is None  # the other set's x, y, z are not a position


def test_one_component_in_two_cases_is_ambiguous(tmp_path: Path) -> None:
    rows = [_cells(i, "{t},{w},{x},{y},{z},{w}") for i in range(12)]
    with pytest.raises(InputError, match="'qw' and 'QW' name the same quaternion component"):
        read_samples(str(_write(tmp_path, "t,qw,qx,qy,qz,QW", rows)))


def test_a_headerless_file_is_tum_only_when_it_says_so(tmp_path: Path) -> None:
    """``t x y z qw qx qy qz`` without a header was read as TUM (``qx qy qz qw``):
    any order of a unit quaternion is unit, so only the name or a comment can tell."""
    rows = [_cells(i, "{t} 0.1 0.2 0.3 {w} {x} {y} {z}") for i in range(12)]
    with pytest.raises(InputError, match=r"8 numeric columns and no header.*format='tum'"):
        read_samples(str(_write(tmp_path, "", rows, "d.txt")))
    tum_rows = [_cells(i, "{t} 0.1 0.2 0.3 {x} {y} {z} {w}") for i in range(12)]
    for path in (
        _write(tmp_path, "", tum_rows, "d.tum"),
        _write(tmp_path, "# timestamp tx ty tz qx qy qz qw", tum_rows, "c.txt"),
    ):
        np.testing.assert_allclose(read_samples(str(path)).q_wxyz, Q)
    forced = read_samples(str(_write(tmp_path, "", tum_rows, "e.txt")), fmt="tum")
    np.testing.assert_allclose(forced.q_wxyz, Q)


def test_a_crop_counts_from_the_first_row_even_when_it_is_dropped(tmp_path: Path) -> None:
    """--start/--end counted from the first kept row, so a BROAD window with 2.77 s
    of empty leading rows landed 2.77 s late."""
    from pdmp_cli.io.sources import ReadOptions, load_trajectory, open_source

    t = np.arange(300) * 0.01
    q = quat.exp(np.column_stack([0.2 * np.sin(t * 9), 0.1 * np.cos(t * 7), 0.0 * t]))
    rows = [f"{a},{w},{x},{y},{z}" for a, (w, x, y, z) in zip(t, q, strict=True)]
    rows[:100] = [f"{a},,,," for a in t[:100]]  # the first second has no orientation
    path = tmp_path / "d.csv"
    path.write_text("t,qw,qx,qy,qz\n" + "\n".join(rows) + "\n")
    opts = ReadOptions(drop_invalid=True, start_s=1.5, end_s=2.0)
    src = open_source(str(path))
    traj = load_trajectory(src, opts)
    assert len(traj) == 51 and traj.t_s[0] == 0.0  # rows at 1.50 ... 2.00 s of the file
    np.testing.assert_allclose(traj.q_wxyz[0], q[150], atol=1e-12)


def _grouped_csv(path: Path, trailing: bool) -> Path:
    """RepoIMU's layout: ';', a row of group names over a row of fields, optional trailing ';'."""
    end = ";" if trailing else ""
    lines = [
        "Time (s);Vicon Orientation;;;;IMU Acceleration;;" + end,
        ";W;X;Y;Z;X;Y;Z" + end,
    ]
    for t, q in zip(T, Q, strict=True):
        lines.append(";".join(f"{v:.17g}" for v in [t, *q, 0.1, 0.2, 9.8]))
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("trailing", [False, True])
def test_two_header_rows_are_joined_as_group_dot_field(tmp_path: Path, trailing: bool) -> None:
    """The group row over the field row was refused as 'duplicate column names'. The
    joined names are 'Vicon Orientation.W', ...; the accelerations are never positions."""
    raw = read_samples(str(_grouped_csv(tmp_path / "g.csv", trailing)))
    assert raw.header_rows == 2
    assert raw.columns == (
        "Time (s)",
        "Vicon Orientation.W",
        "Vicon Orientation.X",
        "Vicon Orientation.Y",
        "Vicon Orientation.Z",
    )
    np.testing.assert_allclose(raw.q_wxyz, Q, rtol=0, atol=1e-15)
    np.testing.assert_allclose(raw.t, T, rtol=0, atol=1e-15)
    assert raw.p_xyz is None
    assert raw.row_offset == 3  # the first data row is line 3


def test_a_data_row_under_a_header_is_not_a_second_header(tmp_path: Path) -> None:
    """A complete header over a row that is not numbers: the row is data (refused as missing
    values, by line), never joined into the names."""
    path = tmp_path / "h.csv"
    path.write_text("t,qw,qx,qy,qz\nstart,x,x,x,x\n0,1,0,0,0\n0.1,1,0,0,0\n")
    raw = read_samples(str(path))
    assert raw.header_rows == 1 and raw.columns[0] == "t"
    assert np.isnan(raw.q_wxyz[0]).all()


def test_duplicate_names_are_named(tmp_path: Path) -> None:
    path = tmp_path / "d.csv"
    path.write_text("t,qw,qx,qy,qz,qx\n0,1,0,0,0,0\n")
    with pytest.raises(InputError, match=r"duplicate column names in the header \('qx'\)"):
        read_samples(str(path))


@pytest.mark.parametrize(
    "text",
    [
        "t,qw,qx,qy,qz\n0,1,0,0,0\n1,0.5,0.5,0.5,0.5\n",
        "t,qw,qx,qy,qz\r\n0.0,1,0,0,0\r\n\r\n0.2, 1e-3 ,-0,+0.5,1E2\r\n",
        "t_ns;qw;qx;qy;qz\n1700000000000000000;1;0;0;0\n1700000000005000000;1;;0;0\n",
        "a,t,qw,qx,qy,qz,b\n7,-3,1,0,0,0,x1\n8,-2,nan,inf,-inf,0,2\n",
        "t\tqw\tqx\tqy\tqz\n0\t1\t0\t0\t0\n\n\n0.1\t1\t0\t0\t0\n",
    ],
)
def test_the_small_file_parser_reads_as_pandas_does(text: str) -> None:
    """Files under 256 KB are parsed in Python (no pandas import); the columns, their
    dtypes (int64 for a column of integers without gaps) and values equal pandas' reading, or
    the parser hands the file to pandas (a cell float() cannot read)."""
    import io

    from pdmp_cli.io import tabular
    from pdmp_cli.io.tabular import files, parse

    data = text.encode()
    plan = tabular.csv_plan("x", data, None, "auto", "header", None, True)
    body = files._without_trailing_space(data)
    small = parse._parse_small(plan, body)
    frame = parse._parse("x", plan, io.BytesIO(body))
    if small is None:
        assert any(frame[c].dtype.kind == "O" for c in plan.wanted)
        return
    for col in plan.wanted:
        want = frame[col].to_numpy()
        assert small[col].dtype == want.dtype, col
        np.testing.assert_array_equal(small[col], want)


def test_a_two_row_header_whose_last_group_spans_the_trailing_cells(tmp_path: Path) -> None:
    """``Time (s);Orientation;;;`` over ``;X;Y;Z;W``: one group carried over the cells after it."""
    lines = ["Time (s);Orientation;;;", ";X;Y;Z;W"]
    for t, q in zip(T, Q, strict=True):
        lines.append(";".join(f"{v:.17g}" for v in [t, q[1], q[2], q[3], q[0]]))
    path = tmp_path / "g.csv"
    path.write_text("\n".join(lines) + "\n")
    traj, _ = read_text_trajectory(str(path))
    np.testing.assert_allclose(np.abs(np.sum(traj.q_wxyz * Q, axis=1)), 1.0, atol=1e-12)


def test_an_imu_export_with_a_text_time_column_reads_its_numeric_epoch(tmp_path: Path) -> None:
    """Columns ``epoch (ms)``, a date-time text ``time (01:00)``, ``elapsed (s)``, ``w (number)``
    ...: a text column is never time; the epoch column, whose unit the header says, is taken and
    named in a note (it had read the text as time: every row 'missing', inspect exit 70)."""
    import datetime

    lines = ["epoch (ms),time (01:00),elapsed (s),w (number),x (number),y (number),z (number)"]
    for t, q in zip(T, Q, strict=True):
        ms = 1_700_000_000_000 + round(t * 1000)
        when = datetime.datetime.fromtimestamp(ms / 1000, datetime.UTC).strftime("%H.%M.%S.%f")
        lines.append(",".join([str(ms), when, f"{t:.3f}", *(f"{v:.9f}" for v in q)]))
    path = tmp_path / "imu.csv"
    path.write_text("\n".join(lines) + "\n")
    traj, raw = read_text_trajectory(str(path))
    assert raw.t.dtype == np.int64  # integer milliseconds, kept as nanoseconds
    np.testing.assert_allclose(traj.t_s, T - T[0], atol=1e-9)
    assert any("time from column 'epoch (ms)'" in n and "holds text" in n for n in raw.notes)
    only_text = tmp_path / "text.csv"
    only_text.write_text("time,qw,qx,qy,qz\nnoon,1,0,0,0\n")
    with pytest.raises(InputError, match="holds text, not numbers"):
        read_text_trajectory(str(only_text))
