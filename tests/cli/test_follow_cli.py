"""``pdmp follow`` as a controller runs it: live rows through a real pipe, recordings replayed."""

from __future__ import annotations

import select
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from pdmp_cli import synthetic
from pdmp_cli.core.rotations import quaternion as quat
from tests.conftest import REPO

PDMP = [sys.executable, "-m", "pdmp_cli"]
HEADER = "t,phase,frequency_hz,qw,qx,qy,qz,wx,wy,wz,locked"


def run(*args: str, stdin: bytes | None = None, cwd: Path | None = None):
    return subprocess.run([*PDMP, *args], input=stdin, capture_output=True, cwd=cwd, timeout=300)


def drifting_rows(seconds: float = 40.0, rate: float = 100.0) -> tuple[np.ndarray, np.ndarray]:
    motion = synthetic.wiping(period_s=2.0)
    t = np.arange(int(seconds * rate)) / rate
    freq = 0.5 * (1.0 + 0.25 * np.sin(2.0 * np.pi * t / 20.0))
    return t, motion.q_at_phase(2.0 * np.pi * np.cumsum(freq) / rate + 1.3)


def csv_text(t: np.ndarray, q: np.ndarray) -> str:
    rows = [
        f"{a:.6f},{b[0]:.12f},{b[1]:.12f},{b[2]:.12f},{b[3]:.12f}"
        for a, b in zip(t, q, strict=True)
    ]
    return "t,qw,qx,qy,qz\n" + "\n".join(rows) + "\n"


def read_line(proc: subprocess.Popen, timeout: float = 20.0) -> bytes:
    ready, _, _ = select.select([proc.stdout], [], [], timeout)
    assert ready, "no output row within the timeout: the row was not flushed"
    return proc.stdout.readline()


def feed_row_by_row(args: list[str], text: str) -> tuple[list[str], str]:
    """Run ``pdmp`` with ``args``, writing ``text``'s rows into its stdin one at a time and
    reading each row's answer before writing the next (a live stream through a real pipe)."""
    lines = text.splitlines()
    proc = subprocess.Popen(
        [*PDMP, *args],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        bufsize=0,
    )
    out: list[str] = []
    try:
        proc.stdin.write((lines[0] + "\n").encode())
        for k, line in enumerate(lines[1:]):
            proc.stdin.write((line + "\n").encode())
            if k == 0:
                out.append(read_line(proc).decode().strip())  # the header, with the first row
            out.append(read_line(proc).decode().strip())
        proc.stdin.close()
        assert proc.wait(timeout=60) == 0
        return out, proc.stderr.read().decode()
    finally:
        proc.kill()


def test_each_row_written_into_a_pipe_gets_its_output_row_at_once(model: Path) -> None:
    t, q = drifting_rows(seconds=3.0)
    lines = csv_text(t, q).splitlines()
    proc = subprocess.Popen(
        [*PDMP, "follow", str(model), "-"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        bufsize=0,
    )
    try:
        proc.stdin.write((lines[0] + "\n").encode())
        proc.stdin.write((lines[1] + "\n").encode())
        assert read_line(proc).decode().strip() == HEADER
        first = read_line(proc).decode().split(",")
        assert float(first[0]) == pytest.approx(t[0])
        for k, line in enumerate(lines[2:60], start=1):
            proc.stdin.write((line + "\n").encode())  # one row, and wait for its answer
            row = read_line(proc).decode().split(",")
            assert float(row[0]) == pytest.approx(t[k], abs=1e-6)
            assert abs(np.linalg.norm([float(v) for v in row[3:7]]) - 1.0) < 1e-11
        proc.stdin.close()
        assert proc.wait(timeout=30) == 0
        assert b"followed 59 row(s)" in proc.stderr.read()
    finally:
        proc.kill()


def test_a_drifting_stream_is_followed_and_locked(model: Path, tmp_path: Path) -> None:
    t, q = drifting_rows()
    lines, log = feed_row_by_row(["follow", str(model), "-"], csv_text(t, q))
    assert lines[0] == HEADER and len(lines) == len(t) + 1
    out = np.loadtxt(lines[1:], delimiter=",")
    np.testing.assert_allclose(out[:, 0], np.round(t, 6), atol=1e-9)
    late = t > 10.0
    err = quat.geodesic_distance(out[late, 3:7], q[late])
    assert np.sqrt(np.mean(err**2)) < 0.1  # measured 0.058 rad (the best fixed replay: 0.59)
    assert (
        "% of the rows in 1 span(s), first gained at t = " in log and "the rhythm at the end" in log
    )
    # A file of the same rows, replayed, gives the same output.
    demo = tmp_path / "drift.csv"
    demo.write_text(csv_text(t, q))
    again = run("follow", str(model), str(demo), "-o", str(tmp_path / "f.csv"))
    assert again.returncode == 0, again.stderr.decode()
    replayed = np.loadtxt((tmp_path / "f.csv").read_text().splitlines()[1:], delimiter=",")
    np.testing.assert_allclose(replayed, out, atol=1e-6)  # normalised by numpy, not floats


def test_a_recording_is_replayed_and_exported(model: Path, tmp_path: Path) -> None:
    import pdmp_cli as pdmp

    bag = REPO / "sample_data" / "wiping.bag"
    for name in ("out.tum", "out.mcap"):
        res = run("follow", str(model), str(bag), "--topic", "/ee_pose", "-o", str(tmp_path / name))
        assert res.returncode == 0, res.stderr.decode()
        demo = pdmp.read_trajectory(bag, topic="/ee_pose")
        back = pdmp.read_trajectory(tmp_path / name)
        assert len(back.t_s) == len(demo.t_s)
        np.testing.assert_allclose(np.linalg.norm(back.q_wxyz, axis=1), 1.0, atol=1e-9)


def test_realtime_paces_a_recording_at_its_stamps(model: Path, tmp_path: Path) -> None:
    t, q = drifting_rows(seconds=1.5)
    demo = tmp_path / "short.csv"
    demo.write_text(csv_text(t, q))
    start = time.monotonic()
    res = run("follow", str(model), str(demo), "--realtime")
    assert res.returncode == 0, res.stderr.decode()
    assert time.monotonic() - start >= t[-1]  # the last row waits for its stamp
    assert res.stdout.decode().count("\n") == len(t) + 1


@pytest.mark.parametrize(
    ("rows", "args", "code", "message"),
    [
        ("", [], 3, "empty input"),
        ("t,qw,qx,qy,qz\n", [], 3, "no rows to follow"),
        ("t,qw,qx,qy,qz\n0,1,0,0,0\n0.01,nan,0,0,0\n", [], 3, "<stdin>: line 3: a missing"),
        ("t,qw,qx,qy,qz\n0,1,0,0,0\n0,1,0,0,0\n", [], 3, "line 3: time 0.0 s not after"),
        ("t,qw,qx,qy,qz\n0,1,0,0,0\n0.01,2,0,0,0\n", [], 3, "line 3: a quaternion norm of 2"),
        ("t,qw,qx,qy,qz\n1.7e14,1,0,0,0\n", [], 3, "too large for seconds"),
        ("t,qw,qx,qy,qz\n0,1,0,0,0\n", ["--topic", "/x"], 2, "applies to a recording"),
        ("t,qw,qx,qy,qz\n0,1,0,0,0\n", ["--realtime"], 2, "rows on stdin are followed"),
        ("t,qw,qx,qy,qz\n0,1,0,0,0\n", ["--lead", "5"], 2, "one model period"),
        ("t,qw,qx,qy,qz\n0,1,0,0,0\n", ["--m", "0"], 2, "--m: applies with --learn"),
    ],
    ids=[
        "empty",
        "header only",
        "nan",
        "time",
        "norm",
        "ns epoch",
        "topic",
        "realtime",
        "lead",
        "m",
    ],
)
def test_bad_input_is_refused_in_one_line(model: Path, rows, args, code, message) -> None:
    res = run("follow", str(model), *args, stdin=rows.encode())
    err = res.stderr.decode()
    assert res.returncode == code, err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_bad_rows_are_dropped_on_request(model: Path) -> None:
    t, q = drifting_rows(seconds=2.0)
    text = csv_text(t, q).splitlines()
    text.insert(5, "0.001,nan,0,0,0")
    res = run("follow", str(model), "--drop-invalid", stdin=("\n".join(text) + "\n").encode())
    assert res.returncode == 0, res.stderr.decode()
    assert b"1 bad row(s) dropped" in res.stderr
    assert res.stdout.decode().count("\n") == len(t) + 1


def test_milliseconds_read_as_seconds_are_refused_as_too_slow(model: Path) -> None:
    t, q = drifting_rows(seconds=2.0)
    res = run("follow", str(model), stdin=csv_text(t * 1000.0, q).encode())
    err = res.stderr.decode()
    assert res.returncode == 3, err
    assert "rows 10 s apart" in err and "too slow" in err and "--time-unit" in err
    assert "read the times as seconds: rows 10 s apart" in err  # announced at the second row
    ms = run("follow", str(model), "--time-unit", "ms", stdin=csv_text(t * 1000.0, q).encode())
    assert ms.returncode == 0 and b"--time-unit ms" not in ms.stderr


def test_generate_realtime_paces_rows_and_reports_lateness(model: Path, tmp_path: Path) -> None:
    start = time.monotonic()
    res = run("generate", str(model), "--duration", "1", "--rate", "200", "--realtime")
    assert res.returncode == 0, res.stderr.decode()
    assert time.monotonic() - start >= 0.99  # the last of 200 rows at 0.995 s
    lines = res.stdout.decode().splitlines()
    assert lines[0] == "t,qw,qx,qy,qz,wx,wy,wz" and len(lines) == 201
    free = run("generate", str(model), "--duration", "1", "--rate", "200")
    assert free.stdout == res.stdout  # the same rows, only paced
    err = res.stderr.decode()
    assert "paced 200 row(s) at 200 Hz: lateness median" in err and "later than one step" in err
    refused = run("generate", str(model), "--realtime", "-o", str(tmp_path / "x.csv"))
    assert refused.returncode == 2 and b"--realtime" in refused.stderr
    assert not (tmp_path / "x.csv").exists()


def test_learn_online_writes_rows_and_a_model_that_loads(tmp_path: Path) -> None:
    import json

    import pdmp_cli as pdmp

    motion = synthetic.wiping(period_s=2.0)
    t = np.arange(2000) / 100.0
    q = motion.q_wxyz(t)
    saved = tmp_path / "learned.json"
    args = ["follow", "--learn", "--period", "1.8", "--save-model", str(saved), "--checkpoint", "5"]
    lines, log = feed_row_by_row(args, csv_text(t, q))
    out = np.loadtxt(lines[1:], delimiter=",")
    assert len(out) == len(t)
    late = t >= 14.0
    err = quat.geodesic_distance(out[late, 3:7], q[late])
    assert np.sqrt(np.mean(err**2)) < 0.02
    assert "learned from 2000 row(s): period 2.0" in log
    model = pdmp.load_model(saved)
    assert model.period_ == pytest.approx(2.0, rel=0.01)
    assert json.loads(saved.read_text())["diagnostics"]["period_source"] == "oscillator"
    check = run("generate", str(saved), "--cycles", "2")
    assert check.returncode == 0


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ([], "give a model file, or --learn"),
        (["--learn", "--period", "1", "--lead", "0.1"], "not to --learn"),
        (["--learn", "--period", "1", "--checkpoint", "2"], "writes --save-model"),
    ],
)
def test_learn_options_are_checked(args: list[str], message: str) -> None:
    res = run("follow", *args, stdin=b"t,qw,qx,qy,qz\n0,1,0,0,0\n")
    assert res.returncode == 2 and message in res.stderr.decode()


def test_learn_only_options_need_learn(model: Path) -> None:
    res = run("follow", str(model), "--basis", "20", stdin=b"t,qw,qx,qy,qz\n0,1,0,0,0\n")
    assert res.returncode == 2 and "applies with --learn" in res.stderr.decode()


def test_a_followed_run_plots_as_the_paper_s_figure_4(model: Path, tmp_path: Path) -> None:
    t, q = drifting_rows(seconds=10.0)
    demo = tmp_path / "drift.csv"
    demo.write_text(csv_text(t, q))
    followed = tmp_path / "followed.csv"
    assert run("follow", str(model), str(demo), "-o", str(followed)).returncode == 0
    fig = tmp_path / "fig4.png"
    res = run("plot", str(followed), "--demo", str(demo), "-o", str(fig))
    assert res.returncode == 0, res.stderr.decode()
    data = fig.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
