"""``pdmp inspect`` and ``pdmp ingest`` (and ``pdmp fit`` on recordings), as processes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pdmp_cli import synthetic
from pdmp_cli.io.bagwriter import Series, write_recording
from tests.mcap_json import write_json_mcap

PDMP = [sys.executable, "-m", "pdmp_cli"]
MOTION = synthetic.wiping(period_s=2.0)
T = np.arange(400) / 200.0
STAMPS = 1_650_000_000_000_000_000 + (T * 1e9).astype(np.int64)
Q = MOTION.q_wxyz(T)
P = np.column_stack([0.1 * np.cos(np.pi * T), 0.1 * np.sin(np.pi * T), np.full(400, 0.3)])


def run(*args: str, stdin: bytes | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([*PDMP, *args], input=stdin, capture_output=True, timeout=300)


@pytest.fixture
def bag(tmp_path: Path) -> Path:
    return write_recording(
        tmp_path / "wipe.bag",
        "ros1",
        [
            Series("/ee_pose", "geometry_msgs/msg/PoseStamped", STAMPS, Q, P),
            Series("/imu", "sensor_msgs/msg/Imu", STAMPS, Q),
            Series(
                "/tf",
                "tf2_msgs/msg/TFMessage",
                STAMPS,
                Q,
                P,
                frame_id="base",
                child_frame_id="tool",
            ),
        ],
    )


def test_inspect_table_and_json(bag: Path) -> None:
    res = run("inspect", str(bag))
    assert res.returncode == 0
    text = res.stdout.decode()
    assert "/ee_pose" in text and "geometry_msgs/msg/PoseStamped" in text and "400" in text
    assert "/tf: base -> tool" in text
    report = json.loads(run("inspect", str(bag), "--json").stdout)
    topics = {t["topic"]: t for t in report["topics"]}
    assert topics["/ee_pose"]["count"] == 400
    assert topics["/ee_pose"]["rate_hz"] == pytest.approx(200.0)
    assert topics["/ee_pose"]["duration_s"] == pytest.approx(1.995)
    assert topics["/tf"]["tf_pairs"] == [["base", "tool"]]
    assert all(t["orientation"] for t in report["topics"])


def test_ingest_writes_the_canonical_csv(bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "demo.csv"
    res = run("ingest", str(bag), "--topic", "/ee_pose", "-o", str(out))
    assert res.returncode == 0, res.stderr.decode()
    lines = out.read_text().splitlines()
    assert lines[0] == "t,qw,qx,qy,qz,x,y,z"
    table = np.loadtxt(lines[1:], delimiter=",")
    np.testing.assert_allclose(table[:, 0], T, atol=1e-9)
    np.testing.assert_allclose(table[:, 1:5], Q, atol=1e-15)
    np.testing.assert_allclose(table[:, 5:], P, atol=1e-9)
    assert b"ingested 400 samples with positions" in res.stderr
    imu = run("ingest", str(bag), "--topic", "/imu").stdout.decode().splitlines()
    assert imu[0] == "t,qw,qx,qy,qz"
    tool = run("ingest", str(bag), "--frame", "tool").stdout.decode().splitlines()
    assert len(tool) == 401


def test_ingest_crop_and_log_time(bag: Path) -> None:
    lines = (
        run(
            "ingest", str(bag), "--topic", "/imu", "--start", "0.5", "--end", "1.0", "--time", "log"
        )
        .stdout.decode()
        .splitlines()
    )
    table = np.loadtxt(lines[1:], delimiter=",")
    assert len(table) == 101 and table[0, 0] == 0.0
    np.testing.assert_allclose(table[:, 1:5], Q[100:201], atol=1e-15)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ([], "several orientation topics, choose one with --topic: /ee_pose"),
        (["--topic", "/nope"], "no topic '/nope'; topics: /ee_pose, /imu, /tf"),
        (["--topic", "/tf"], r"choose a child frame with --frame \(pairs: base->tool\)"),
        (["--frame", "gripper"], "frame 'gripper' is not in the TF tree; frames: base, tool"),
        (["--topic", "/imu", "--start", "5"], "keeps 0 samples"),
    ],
)
def test_ingest_errors_are_one_line(bag: Path, args: list[str], match: str) -> None:
    import re

    res = run("ingest", str(bag), *args)
    assert res.returncode == 3
    err = res.stderr.decode().strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"pdmp: error: {bag}")
    assert re.search(match, err[0]), err[0]
    assert b"Traceback" not in res.stderr and res.stdout == b""


def test_fit_reads_a_bag_and_an_mcap_from_stdin(bag: Path, tmp_path: Path) -> None:
    model = json.loads(run("fit", str(bag), "--topic", "/ee_pose", "--method", "qp").stdout)
    assert model["provenance"]["samples"] == 400
    assert model["diagnostics"]["train_max_error_rad"] < 1e-4
    folder = write_recording(
        tmp_path / "m", "mcap", [Series("/ee_pose", "geometry_msgs/msg/PoseStamped", STAMPS, Q, P)]
    )
    mcap_bytes = next(folder.glob("*.mcap")).read_bytes()
    res = run("ingest", "-", stdin=mcap_bytes)
    assert res.returncode == 0, res.stderr.decode()
    table = np.loadtxt(res.stdout.decode().splitlines()[1:], delimiter=",")
    np.testing.assert_allclose(table[:, 1:5], Q, atol=1e-15)
    res = run("fit", "-", stdin=mcap_bytes)
    assert res.returncode == 0 and json.loads(res.stdout)["provenance"]["input"] == "<stdin>"


def test_json_mcap_and_truncated_files(tmp_path: Path) -> None:
    path = write_json_mcap(
        tmp_path / "fox.mcap", [Series("/pose", "foxglove.PoseInFrame", STAMPS, Q, P)]
    )
    res = run("ingest", str(path))
    assert res.returncode == 0
    table = np.loadtxt(res.stdout.decode().splitlines()[1:], delimiter=",")
    np.testing.assert_allclose(table[:, 1:5], Q, atol=1e-15)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[:300])
    res = run("ingest", str(cut), "-o", str(tmp_path / "out.csv"))
    assert res.returncode == 3 and b"Traceback" not in res.stderr
    assert not (tmp_path / "out.csv").exists()


def test_text_formats_through_ingest(tmp_path: Path) -> None:
    tum = tmp_path / "gt.txt"
    rows = ["# timestamp tx ty tz qx qy qz qw"] + [
        " ".join(repr(float(v)) for v in (t, *p, q[1], q[2], q[3], q[0]))
        for t, p, q in zip(T + 1e9, P, Q, strict=True)
    ]
    tum.write_text("\n".join(rows) + "\n")
    lines = run("ingest", str(tum)).stdout.decode().splitlines()
    assert lines[0] == "t,qw,qx,qy,qz,x,y,z" and len(lines) == 401
    res = run("ingest", str(tum), "--format", "mcap")
    assert res.returncode == 3 and b"not an MCAP file" in res.stderr
