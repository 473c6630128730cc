"""Bad input: one line naming the file, exit code 3, no traceback, nothing written."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pdmp_cli.core.rotations import quaternion as quat
from tests.conftest import REPO, write_csv

PDMP = [sys.executable, "-m", "pdmp_cli"]


def demo_rows(n: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """One closed cycle of n samples at 100 Hz."""
    t = np.arange(n) * 0.01
    phi = 2 * np.pi * t / (n * 0.01)
    return t, quat.exp(np.column_stack([0.2 * np.sin(phi), 0.1 * np.cos(phi), 0 * t]))


def csv_with(tmp_path: Path, edit) -> Path:
    t, q = demo_rows()
    edit(t, q)
    return write_csv(tmp_path / "demo.csv", t, q)


def nan_row(t, q):
    q[7, 2] = np.nan


def zero_row(t, q):
    q[8] = 0.0


def far_row(t, q):
    q[9] *= 3.0


def dup_time(t, q):
    t[10] = t[9]


def back_time(t, q):
    t[11] = t[2]


CASES = {
    "empty": (lambda p: p.write_bytes(b""), "empty file"),
    "no header": (lambda p: p.write_text("0,1,0,0,0\n1,1,0,0,0\n"), "no header row"),
    "missing quaternion": (lambda p: p.write_text("t,a,b\n0,1,2\n"), "no quaternion columns"),
    "ambiguous": (
        lambda p: p.write_text("t,qw,qx,qy,qz,w,x,y,z,quat_w,quat_x,quat_y,quat_z\n"),
        "ambiguous quaternion columns",
    ),
    "too few": (
        lambda p: p.write_text("t,qw,qx,qy,qz\n0,1,0,0,0\n0.1,1,0,0,0\n"),
        "too few samples",
    ),
    "model given": (lambda p: p.write_text('{"format": "pdmp-model"}'), "JSON"),
    "binary": (lambda p: p.write_bytes(b"\x00\x01\x02\x03" * 10), "binary"),
}
ROW_CASES = {
    "nan": (nan_row, r"1 row\(s\) with missing, NaN or infinite values \(row 9\)"),
    "zero norm": (zero_row, r"zero-norm quaternion \(row 10\)"),
    "far non-unit": (far_row, r"norm farther than 0.01 from 1 \(row 11\)"),
    "duplicate time": (dup_time, r"non-monotonic or duplicate\) \(row 12\)"),
    "backwards time": (back_time, r"non-monotonic or duplicate\) \(row 13\)"),
}


def assert_clean_failure(res: subprocess.CompletedProcess, match: str, path: Path) -> None:
    err = res.stderr.decode()
    assert res.returncode == 3, err
    assert b"Traceback" not in res.stderr
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"pdmp: error: {path}")
    import re

    assert re.search(match, lines[0]), lines[0]
    assert res.stdout == b""


@pytest.mark.parametrize("case", CASES)
def test_fit_refuses_bad_files(tmp_path: Path, case: str) -> None:
    make, match = CASES[case]
    path = tmp_path / "demo.csv"
    make(path)
    out = tmp_path / "model.json"
    out.write_text("keep me")
    res = subprocess.run([*PDMP, "fit", str(path), "-o", str(out)], capture_output=True)
    assert_clean_failure(res, match, path)
    assert out.read_text() == "keep me"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demo.csv", "model.json"]


@pytest.mark.parametrize("case", ROW_CASES)
def test_fit_refuses_bad_rows_and_drops_them_on_request(tmp_path: Path, case: str) -> None:
    edit, match = ROW_CASES[case]
    path = csv_with(tmp_path, edit)
    res = subprocess.run([*PDMP, "fit", str(path)], capture_output=True)
    assert_clean_failure(res, match, path)
    assert b"--drop-invalid" in res.stderr
    res = subprocess.run([*PDMP, "fit", str(path), "--drop-invalid"], capture_output=True)
    assert res.returncode == 0, res.stderr.decode()
    assert b"dropped 1 row(s)" in res.stderr
    assert b'"samples": 39' in res.stdout


def test_near_unit_norms_are_normalised_and_said(tmp_path: Path) -> None:
    path = csv_with(tmp_path, lambda t, q: q.__setitem__(5, q[5] * 1.004))
    res = subprocess.run([*PDMP, "fit", str(path)], capture_output=True)
    assert res.returncode == 0
    assert b"normalised 1 quaternion(s)" in res.stderr


def test_generate_refuses_a_trajectory(tmp_path: Path) -> None:
    path = csv_with(tmp_path, lambda t, q: None)
    res = subprocess.run([*PDMP, "generate", str(path)], capture_output=True)
    assert_clean_failure(res, "not a pdmp model .this looks like a CSV trajectory", path)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ('{"format": "pdmp-model", "version": 9}', "version 9 is newer"),
        ('{"format": "pdmp-model", "version": 1, "method"', "invalid JSON"),
        ("", "invalid JSON|not a pdmp model"),
    ],
)
def test_generate_refuses_broken_models(tmp_path: Path, text: str, match: str) -> None:
    path = tmp_path / "m.json"
    path.write_text(text)
    out = tmp_path / "out.csv"
    res = subprocess.run([*PDMP, "generate", str(path), "-o", str(out)], capture_output=True)
    assert_clean_failure(res, match, path)
    assert not out.exists()


def test_missing_input_file(tmp_path: Path) -> None:
    res = subprocess.run([*PDMP, "fit", str(tmp_path / "nope.csv")], capture_output=True)
    assert_clean_failure(res, "no such file", tmp_path / "nope.csv")


@pytest.mark.parametrize("command", ["fit", "ingest", "phase", "generate", "plot"])
def test_output_equal_to_input_is_refused(tmp_path: Path, command: str) -> None:
    demo = csv_with(tmp_path, lambda t, q: None)
    model = tmp_path / "m.json"
    subprocess.run([*PDMP, "fit", str(demo), "-o", str(model)], check=True, capture_output=True)
    target = {"generate": model, "plot": tmp_path / "d.png"}.get(command, demo)
    args = {
        "generate": [str(model)],
        "plot": [str(model), "--demo", str(target)],
    }.get(command, [str(demo)])
    if command == "plot":
        target.write_bytes(b"not a png, the demo of this plot")
    before = target.read_bytes()
    res = subprocess.run([*PDMP, command, *args, "-o", str(target)], capture_output=True)
    assert_clean_failure(res, "overwrite the input", target)
    assert target.read_bytes() == before


def test_closed_pipe_is_silent(tmp_path: Path) -> None:
    t, q = demo_rows(200)
    demo = write_csv(tmp_path / "d.csv", t, q)
    model = tmp_path / "m.json"
    subprocess.run(
        [*PDMP, "fit", str(demo), "--period", "0.3141592653589793", "-o", str(model)],
        check=True,
        capture_output=True,
    )
    cmd = f"{sys.executable} -m pdmp_cli generate {model} --cycles 3000 | head -n 2"
    res = subprocess.run(
        ["bash", "-c", f'{cmd}; echo "status=${{PIPESTATUS[0]}}" >&2'],
        capture_output=True,
        timeout=300,
    )
    assert res.stdout.decode().splitlines()[0] == "t,qw,qx,qy,qz,wx,wy,wz"
    status = res.stderr.decode().strip().splitlines()[-1]
    assert status in ("status=0", "status=141")
    assert b"Traceback" not in res.stderr and b"Error" not in res.stderr


def test_bad_config_is_named(tmp_path: Path) -> None:
    path = csv_with(tmp_path, lambda t, q: None)
    cfg = tmp_path / "c.yaml"
    cfg.write_text("n_basis: -3\n")
    res = subprocess.run([*PDMP, "fit", str(path), "--config", str(cfg)], capture_output=True)
    assert_clean_failure(res, "key n_basis", cfg)


def test_ctrl_c_during_a_long_rollout_writes_nothing(tmp_path: Path) -> None:
    import signal
    import time

    t, q = demo_rows(200)
    demo = write_csv(tmp_path / "d.csv", t, q)
    model = tmp_path / "m.json"
    subprocess.run(
        [*PDMP, "fit", str(demo), "--method", "qp", "-o", str(model)],
        check=True,
        capture_output=True,
    )
    out = tmp_path / "out.csv"
    proc = subprocess.Popen(
        [*PDMP, "generate", str(model), "--cycles", "100000", "-o", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    time.sleep(3.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err.decode()
    assert b"interrupted; no output written" in err and b"Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.csv", "m.json"]


def test_ctrl_c_during_ingest_from_a_stalled_pipe_writes_nothing(tmp_path: Path) -> None:
    """``ssh robot cat run.mcap | pdmp ingest - -o demo.csv``, interrupted mid-transfer."""
    import signal
    import time

    from pdmp_cli.io.bagwriter import Series, write_recording

    t = np.arange(2000, dtype=np.int64) * 5_000_000 + 1_700_000_000_000_000_000
    phi = np.arange(2000) / 200 * 2 * np.pi
    q = quat.exp(np.column_stack([0.2 * np.sin(phi), 0.1 * np.cos(phi), 0 * phi]))
    bag = write_recording(
        tmp_path / "run.bag", "ros1", [Series("/pose", "geometry_msgs/msg/PoseStamped", t, q, None)]
    )
    data = bag.read_bytes()
    out = tmp_path / "demo.csv"
    proc = subprocess.Popen(
        [*PDMP, "ingest", "-", "-o", str(out)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=tmp_path,
    )
    proc.stdin.write(data[: len(data) // 2])  # half the bag, then the sender stalls
    proc.stdin.flush()
    time.sleep(2.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err.decode()
    assert b"interrupted; no output written" in err and b"Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.bag"]


def test_a_starts_file_without_a_header_says_so(tmp_path: Path) -> None:
    """A headerless starts file is named as such, never answered with --columns, an option
    generate lacks."""
    model = tmp_path / "m.json"
    model.write_bytes((REPO / "tests" / "data" / "wiping_rmp_v1.json").read_bytes())
    starts = tmp_path / "starts.csv"
    starts.write_text("1,0,0,0\n0.9,0.1,0,0\n")
    res = subprocess.run(
        [*PDMP, "generate", str(model), "--starts", str(starts)], capture_output=True, text=True
    )
    assert res.returncode == 3
    assert "no header row (line 1 is numbers); a starts file names its columns" in res.stderr
    assert "--columns" not in res.stderr


def test_config_and_demo_both_from_stdin_is_a_usage_error(wiping_csv: Path) -> None:
    """A usage error, not the CSV read as YAML ('expected a mapping of hyperparameters')."""
    res = subprocess.run(
        [*PDMP, "fit", "-", "--config", "-"],
        input=wiping_csv.read_bytes(),
        capture_output=True,
    )
    assert res.returncode == 2
    assert b"both read standard input" in res.stderr and res.stdout == b""
