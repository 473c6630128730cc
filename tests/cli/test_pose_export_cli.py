"""Pose models through the CLI, and reproductions exported as MCAP / ROS1 bag / ROS2 folder."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pdmp_cli.io.sources import ReadOptions, load_trajectory, open_source
from tests.conftest import REPO

PDMP = [sys.executable, "-m", "pdmp_cli"]
BAG = REPO / "sample_data" / "wiping.bag"


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*PDMP, *args], capture_output=True, timeout=300)


@pytest.fixture(scope="module")
def pose_model(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("m") / "pose.json"
    res = run("fit", str(BAG), "--topic", "/ee_pose", "--period", "2", "-o", str(out))
    assert res.returncode == 0, res.stderr.decode()
    assert b"position max" in res.stderr
    return out


def test_pose_model_file_and_generation(pose_model: Path, tmp_path: Path) -> None:
    model = json.loads(pose_model.read_text())
    assert np.shape(model["position"]["weights"]) == (50, 3)
    assert model["position"]["train_max_error_m"] < 1e-3
    out = run("generate", str(pose_model), "--start-position", "0.45,0.02,0.25").stdout.decode()
    lines = out.splitlines()
    assert lines[0] == "t,qw,qx,qy,qz,wx,wy,wz,x,y,z"
    table = np.loadtxt(lines[1:], delimiter=",")
    np.testing.assert_allclose(table[0, 8:], [0.45, 0.02, 0.25])
    bare = run("fit", str(BAG), "--topic", "/ee_pose", "--period", "2", "--orientation-only")
    assert "position" not in json.loads(bare.stdout) or json.loads(bare.stdout)["position"] is None


@pytest.mark.parametrize("target", ["out.mcap", "out.bag", "outdir/"])
def test_export_round_trips_sample_by_sample(pose_model: Path, tmp_path: Path, target: str) -> None:
    csv = np.loadtxt(
        run("generate", str(pose_model), "--cycles", "2").stdout.decode().splitlines()[1:],
        delimiter=",",
    )
    path = str(tmp_path / target.rstrip("/")) + ("/" if target.endswith("/") else "")
    res = run(
        "generate",
        str(pose_model),
        "--cycles",
        "2",
        "-o",
        path,
        "--topic",
        "/ee_target",
        "--frame-id",
        "base_link",
        "--stamp-start",
        "1700000000.5",
    )
    assert res.returncode == 0, res.stderr.decode()
    src = open_source(path)
    traj = load_trajectory(src, ReadOptions(topic="/ee_target"))
    assert len(traj) == len(csv)
    np.testing.assert_allclose(traj.t_s, csv[:, 0], atol=1e-9)
    np.testing.assert_allclose(np.abs(np.sum(traj.q_wxyz * csv[:, 1:5], axis=1)), 1.0, atol=1e-14)
    np.testing.assert_allclose(traj.p_xyz, csv[:, 8:], atol=1e-9)
    from pdmp_cli.io.recordings import open_recording

    with open_recording(src.path, path) as rec:
        stream = rec.stream("/ee_target")
        msg = rec.deserialize("/ee_target", next(rec.raw("/ee_target"))[1])
    assert stream.header_ns[0] == 1_700_000_000_500_000_000
    assert msg.header.frame_id == "base_link"
    assert sorted(p.name for p in tmp_path.iterdir()) == [target.rstrip("/")]  # no temp left


def test_export_errors(pose_model: Path, tmp_path: Path) -> None:
    res = run("generate", str(pose_model), "-o", str(tmp_path / "missing" / "out.mcap"))
    assert res.returncode == 3 and b"does not exist" in res.stderr
    (tmp_path / "taken").mkdir()
    res = run("generate", str(pose_model), "-o", str(tmp_path / "taken") + "/")
    assert res.returncode == 3 and b"already exists" in res.stderr


def test_many_rollouts_and_their_convergence_plot(pose_model: Path, tmp_path: Path) -> None:
    starts = tmp_path / "starts.csv"
    starts.write_text(
        "qx,qy,qz,qw,x,y,z\n1,0,0,0,0.5,0,0.2\n0,0,0,1,0.3,0.1,0.2\n"
        "0.2,0,0,0.9797958971132712,0.4,0,0.25\n"
    )
    out = tmp_path / "many.csv"
    res = run("generate", str(pose_model), "--starts", str(starts), "--cycles", "4", "-o", str(out))
    assert res.returncode == 0, res.stderr.decode()
    lines = out.read_text().splitlines()
    assert lines[0] == "rollout,t,qw,qx,qy,qz,wx,wy,wz,x,y,z"
    table = np.loadtxt(lines[1:], delimiter=",")
    assert sorted(set(table[:, 0])) == [0.0, 1.0, 2.0] and len(table) == 3 * 1600
    first = table[table[:, 1] == 0]
    np.testing.assert_allclose(
        first[:, 2:6], [[0, 1, 0, 0], [1, 0, 0, 0], [0.9797958971132712, 0.2, 0, 0]], atol=1e-12
    )
    np.testing.assert_allclose(first[:, 9:], [[0.5, 0, 0.2], [0.3, 0.1, 0.2], [0.4, 0, 0.25]])
    fig = tmp_path / "conv.svg"
    res = run("plot", str(out), "--model", str(pose_model), "-o", str(fig))
    assert res.returncode == 0 and b"3 rollouts" in res.stderr
    res = run("plot", str(out), "-o", str(fig))
    assert res.returncode == 3 and b"needs --model" in res.stderr


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("qw,qx,qy,qz\n2,0,0,0\n", "unit quaternion"),
        ("qw,qx,qy,qz\nnan,0,0,0\n", "NaN"),
        ("qw,qx,qy\n1,0,0\n", "no quaternion columns"),
        ("qw,qx,qy,qz\n", "no start rows"),
    ],
)
def test_bad_starts_files(pose_model: Path, tmp_path: Path, text: str, match: str) -> None:
    starts = tmp_path / "s.csv"
    starts.write_text(text)
    res = run("generate", str(pose_model), "--starts", str(starts), "-o", str(tmp_path / "o.csv"))
    assert res.returncode == 3 and match.encode() in res.stderr and b"Traceback" not in res.stderr
    assert not (tmp_path / "o.csv").exists()
