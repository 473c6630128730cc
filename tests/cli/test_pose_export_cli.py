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
