"""``pdmp follow`` reads a stream as it reads a file, and never lets one bad row or option spoil
the run: same bytes from a pipe and a file, gaps announced, bad stamps contained, outputs checked
before the first row."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from pdmp_cli import synthetic
from tests.cli.test_follow_cli import PDMP, run

MOTION = synthetic.wiping(period_s=2.0)
T = np.arange(600) / 100.0
Q = MOTION.q_wxyz(T)


def _rows(stamps: list[str], sep: str = ",", extra: str = "") -> str:
    return "\n".join(
        sep.join([s, *(f"{v:.12f}" for v in q)]) + extra for s, q in zip(stamps, Q, strict=True)
    )


LAYOUTS = {
    "seconds": "t,qw,qx,qy,qz\n" + _rows([f"{v:.6f}" for v in T]),
    "t_ms": "t_ms,qw,qx,qy,qz\n" + _rows([f"{v:.3f}" for v in 1e3 * T]),
    "t [ms] integer": "t [ms],qw,qx,qy,qz\n" + _rows([str(round(v)) for v in 1e3 * T]),
    "time_us": "time_us,qw,qx,qy,qz\n" + _rows([str(round(v)) for v in 1e6 * T]),
    "two-row header": "Time (s);Orientation;;;;Extra\n;W;X;Y;Z;e\n"
    + _rows([f"{v:.6f}" for v in T], ";", ";0"),
    "epoch ns": "t,qw,qx,qy,qz\n"
    + _rows([str(1_700_000_000_123_456_789 + round(v * 1e9)) for v in T]),
    "epoch s decimals": "t,qw,qx,qy,qz\n" + _rows([f"{1.7e9 + v:.6f}" for v in T]),
}


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
def test_a_pipe_and_a_file_give_the_same_bytes(model: Path, tmp_path: Path, layout: str) -> None:
    path = tmp_path / "in.csv"
    path.write_text(LAYOUTS[layout] + "\n")
    from_file = run("follow", str(model), str(path))
    with open(path, "rb") as fh:
        from_pipe = subprocess.run(
            [*PDMP, "follow", str(model), "-"], stdin=fh, capture_output=True, timeout=300
        )
    assert from_file.returncode == 0, from_file.stderr.decode()
    assert from_pipe.returncode == 0, from_pipe.stderr.decode()
    assert from_file.stdout == from_pipe.stdout
    times = np.loadtxt(from_file.stdout.decode().splitlines()[1:], delimiter=",")[:, 0]
    # Seconds from the first row in any unit; decimal epoch seconds are floats, as a file's are
    # (2.4e-7 s apart at 1.7e9 s), integer stamps exact.
    atol = 3e-7 if layout == "epoch s decimals" else 1e-9
    np.testing.assert_allclose(times, T, atol=atol)


def test_fit_online_fits_the_model_fit_fits(tmp_path: Path) -> None:
    path = tmp_path / "in.csv"
    path.write_text(LAYOUTS["t_ms"] + "\n")
    batch = run("fit", str(path), "-o", str(tmp_path / "a.json"))
    with open(path, "rb") as fh:
        online = subprocess.run(
            [*PDMP, "fit", "-", "--online", "-o", str(tmp_path / "b.json")],
            stdin=fh,
            capture_output=True,
            timeout=300,
        )
    assert batch.returncode == 0 and online.returncode == 0, online.stderr.decode()
    import json

    a = json.loads((tmp_path / "a.json").read_text())
    b = json.loads((tmp_path / "b.json").read_text())
    assert a["state"] == b["state"] and a["state"]["period"] == pytest.approx(2.0, rel=1e-3)


def test_a_gap_is_announced_at_its_row_and_a_bad_stamp_spoils_nothing(model: Path) -> None:
    stamps = [f"{v:.6f}" for v in T]
    lines = ["t,qw,qx,qy,qz", *_rows(stamps).splitlines()]
    gap = [f"{float(x.split(',')[0]) + 3.0:.6f}," + x.split(",", 1)[1] for x in lines[301:]]
    text = "\n".join([*lines[:301], *gap]) + "\n"
    res = run("follow", str(model), stdin=text.encode())
    err = res.stderr.decode()
    assert res.returncode == 0, err
    assert "<stdin>: line 302: no input for 3.01 s" in err and "1 gap(s)" in err
    bad = [*lines[:200], "1e300," + lines[200].split(",", 1)[1], *lines[201:]]
    refused = run("follow", str(model), stdin=("\n".join(bad) + "\n").encode())
    assert refused.returncode == 3
    assert "line 201: time 1e+300 s is" in refused.stderr.decode()  # the bad row, not the next
    dropped = run("follow", str(model), "--drop-invalid", stdin=("\n".join(bad) + "\n").encode())
    assert dropped.returncode == 0 and b"1 bad row(s) dropped" in dropped.stderr
    assert dropped.stdout.decode().count("\n") == len(T)  # header + every row but one


@pytest.mark.parametrize(
    ("row", "message"),
    [
        ("inf,1,0,0,0", "line 3: a missing or non-finite time"),
        ("0.01,1,0,0,0,5", "line 3: 6 fields, the header 5"),
        ("0.01,1,0,0", "line 3: 4 fields, the header 5"),
    ],
)
def test_bad_rows_are_refused_naming_them(model: Path, row: str, message: str) -> None:
    res = run("follow", str(model), stdin=f"t,qw,qx,qy,qz\n0,1,0,0,0\n{row}\n".encode())
    err = res.stderr.decode()
    assert res.returncode == 3 and message in err, err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_a_line_too_long_is_refused_without_reading_it_all(model: Path) -> None:
    text = b"t,qw,qx,qy,qz\n0,1,0,0,0\n" + b"0" * (3 << 20) + b"\n"
    res = run("follow", str(model), stdin=text)
    assert res.returncode == 3 and b"line 3 is longer than 1 MiB" in res.stderr


def test_save_model_is_checked_before_the_first_row(tmp_path: Path) -> None:
    rows = b"t,qw,qx,qy,qz\n0,1,0,0,0\n"
    learn = ["follow", "--learn", "--period", "2"]
    out = str(tmp_path / "x.csv")
    for args, message in [
        (["--save-model", str(tmp_path) + "/"], "is a folder"),
        (["--save-model", str(tmp_path / "m.txt")], "ending in .json"),
        (["--save-model", str(tmp_path / "no" / "m.json")], "does not exist"),
        (
            ["--save-model", out.replace(".csv", ".json"), "-o", out.replace(".csv", ".json")],
            "is also -o",
        ),
        (["--method", "spd"], "'spd' is not one of"),
    ]:
        res = run(*learn, *args, stdin=rows)
        assert res.returncode == 2 and message in res.stderr.decode(), res.stderr.decode()
    assert list(tmp_path.iterdir()) == []


def test_a_closed_stdout_ends_the_run_quietly(model: Path) -> None:
    text = LAYOUTS["seconds"] + "\n"
    for target in ("-", "/dev/stdout"):
        proc = subprocess.Popen(
            [*PDMP, "follow", str(model), "-", "-o", target],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )
        proc.stdout.close()  # the reader went away (as `| head -1` does)
        _, err = proc.communicate(text.encode(), timeout=120)
        assert proc.returncode == 141 and err == b"", err


def test_learn_saves_no_model_of_a_rhythm_it_did_not_learn(tmp_path: Path) -> None:
    one_cycle = tmp_path / "one.csv"
    one_cycle.write_text("\n".join(LAYOUTS["seconds"].splitlines()[:201]) + "\n")  # 2 s: a cycle
    saved = tmp_path / "m.json"
    res = run("follow", "--learn", "--period", "1.4", "--save-model", str(saved), str(one_cycle))
    err = res.stderr.decode()
    assert res.returncode == 3 and "this rhythm was not learned" in err, err
    assert "the model is not saved" in err and not saved.exists()


def test_a_fifo_is_read_once_as_a_stream(model: Path, tmp_path: Path) -> None:
    import os
    import threading

    fifo = tmp_path / "rows"
    os.mkfifo(fifo)
    text = (LAYOUTS["seconds"] + "\n").encode()

    def feed() -> None:
        with open(fifo, "wb") as fh:
            fh.write(text)

    writer = threading.Thread(target=feed)
    writer.start()
    res = run("follow", str(model), str(fifo))
    writer.join(timeout=60)
    assert res.returncode == 0, res.stderr.decode()
    assert res.stdout.decode().count("\n") == len(T) + 1


def test_save_model_in_a_folder_nobody_may_write_is_refused_first() -> None:
    res = run("follow", "--learn", "--period", "2", "--save-model", "/proc/m.json", stdin=b"")
    assert res.returncode == 2 and b"cannot write in folder '/proc'" in res.stderr


def test_odd_cells_are_named_and_quoted_numbers_read(model: Path) -> None:
    for row, message in [
        ("0x1,1,0,0,0", "line 3: time '0x1' is not a number"),
        ("0.01,1_0,0,0,0", "line 3: quaternion value '1_0' is not a number"),
        ("t,qw,qx,qy,qz", "line 3: time 't' is not a number"),  # a repeated header
    ]:
        res = run("follow", str(model), stdin=f"t,qw,qx,qy,qz\n0,1,0,0,0\n{row}\n".encode())
        assert res.returncode == 3 and message.encode() in res.stderr, res.stderr
    quoted = 't,qw,qx,qy,qz\n"0","1","0","0","0"\n"0.01","1","0","0","0"\n'
    res = run("follow", str(model), stdin=quoted.encode())
    assert res.returncode == 0, res.stderr.decode()


def test_learn_checkpoints_cross_a_long_gap_at_once(tmp_path: Path) -> None:
    lines = LAYOUTS["seconds"].splitlines()
    later = [f"{float(x.split(',')[0]) + 10800:.6f}," + x.split(",", 1)[1] for x in lines[301:]]
    text = "\n".join([*lines[:301], *later]) + "\n"
    saved = tmp_path / "m.json"
    args = ["follow", "--learn", "--period", "2", "--save-model", str(saved)]
    res = run(*args, "--checkpoint", "0.01", stdin=text.encode())  # 1e6 checkpoints in the gap
    # Learning across a 3 h gap may end in a divergence (exit 3); it must end, not hang.
    assert res.returncode in (0, 3), res.stderr.decode()


def _clean_rows(seconds: float, rate: float = 100.0, period: float = 2.0) -> bytes:
    t = np.arange(int(seconds * rate)) / rate
    q = synthetic.wiping(period_s=period).q_wxyz(t)
    body = "".join(
        f"{a:.6f},{b[0]:.9f},{b[1]:.9f},{b[2]:.9f},{b[3]:.9f}\n" for a, b in zip(t, q, strict=True)
    )
    return ("t,qw,qx,qy,qz\n" + body).encode()


def test_learn_without_a_period_finds_it_first_and_says_so(tmp_path: Path) -> None:
    rows = _clean_rows(30.0, period=1.6)
    demo = tmp_path / "rhythm.csv"
    demo.write_bytes(rows)
    piped = run("follow", "--learn", "-", stdin=rows)
    assert piped.returncode == 0, piped.stderr.decode()
    note = piped.stderr.decode()
    assert "estimated period 1.6 s from the first" in note and "pass --period" in note
    assert "learned from 3000 row(s): period 1.6" in note
    assert piped.stdout.count(b"\n") == 3001  # every row has its output row
    read = run("follow", "--learn", str(demo))
    assert read.returncode == 0 and read.stdout == piped.stdout
    given = run("follow", "--learn", "--period", "1.6", "-", stdin=rows)
    assert given.stdout != piped.stdout  # a period of its own, not the one given


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        (_clean_rows(3.5), "the input ended before its period was found (350 rows"),
        (b"t,qw,qx,qy,qz\n" + b"".join(b"%d,1,0,0,0\n" % i for i in range(200)), "no motion"),
    ],
)
def test_learn_without_a_period_refuses_what_has_none(rows: bytes, message: str) -> None:
    res = run("follow", "--learn", "-", stdin=rows)
    err = res.stderr.decode()
    assert res.returncode == 3 and message in err and "--period" in err, err
    assert res.stdout == b""
