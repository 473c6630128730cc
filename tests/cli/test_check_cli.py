"""``pdmp check`` checks every numeric column: NaN or inf in w or x,y,z fails too."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pdmp_cli import synthetic

PDMP = [sys.executable, "-m", "pdmp_cli"]


def generated(rows: int, pose: bool) -> list[str]:
    t = np.arange(rows) / 200.0
    q = synthetic.wiping(period_s=2.0).q_wxyz(t)
    cols = [t, *q.T, 0.1 * np.sin(t), 0.2 * np.cos(t), 0 * t]
    header = "t,qw,qx,qy,qz,wx,wy,wz"
    if pose:
        cols += [np.sin(t), np.cos(t), t]
        header += ",x,y,z"
    body = np.column_stack(cols)
    return [header, *(",".join(f"{v:.12f}" for v in row) for row in body), ""]


@pytest.mark.parametrize(
    ("rows", "pose", "column", "value"),
    [
        (400, False, "wy", "nan"),
        (400, True, "z", "inf"),
        (20000, True, "x", "-inf"),  # over 1 MB: read in pieces
        (400, False, "wx", "abc"),  # a cell that is not a number
    ],
)
def test_a_bad_value_in_any_numeric_column_fails(
    tmp_path: Path, rows: int, pose: bool, column: str, value: str
) -> None:
    lines = generated(rows, pose)
    path = tmp_path / "traj.csv"
    path.write_text("\n".join(lines))
    good = subprocess.run([*PDMP, "check", str(path)], capture_output=True, text=True)
    assert good.returncode == 0 and "ok   other columns finite" in good.stdout, good.stdout
    names = lines[0].split(",")
    at = rows - 7  # a data row near the end (the last piece of a large file)
    cells = lines[at].split(",")
    cells[names.index(column)] = value
    lines[at] = ",".join(cells)
    path.write_text("\n".join(lines))
    res = subprocess.run([*PDMP, "check", str(path)], capture_output=True, text=True)
    assert res.returncode == 1, res.stdout + res.stderr
    assert "FAIL other columns finite" in res.stdout and f"(bad: {column})" in res.stdout
    assert f"(worst at line {at + 1}: 1)" in res.stdout


def test_a_text_column_is_not_a_numeric_one(tmp_path: Path) -> None:
    lines = generated(400, False)
    lines = [lines[0] + ",frame"] + [ln + ",base_link" for ln in lines[1:-1]] + [""]
    path = tmp_path / "traj.csv"
    path.write_text("\n".join(lines))
    res = subprocess.run([*PDMP, "check", str(path)], capture_output=True, text=True)
    assert res.returncode == 0 and "in wx, wy, wz" in res.stdout, res.stdout


def test_generate_starts_output_passes_and_each_rollout_is_checked_alone(tmp_path: Path) -> None:
    """Each rollout of ``generate --starts`` restarts its clock and may start anywhere: time order
    and sign continuity are checked within a rollout, not across."""
    t = np.arange(400) / 200.0
    demo = tmp_path / "d.csv"
    q = synthetic.wiping(period_s=2.0).q_wxyz(t)
    demo.write_text(
        "t,qw,qx,qy,qz\n"
        + "".join(f"{a},{b[0]},{b[1]},{b[2]},{b[3]}\n" for a, b in zip(t, q, strict=True))
    )
    run = lambda *a: subprocess.run([*PDMP, *a], capture_output=True, timeout=300)  # noqa: E731
    assert run("fit", str(demo), "-o", str(tmp_path / "m.json")).returncode == 0
    starts = tmp_path / "s.csv"
    starts.write_text("qw,qx,qy,qz\n0.5,0,0,0.8660254037844386\n1,0,0,0\n")
    out = tmp_path / "r.csv"
    res = run("generate", str(tmp_path / "m.json"), "--starts", str(starts), "-o", str(out))
    assert res.returncode == 0, res.stderr.decode()
    good = run("check", str(out))
    assert good.returncode == 0 and b"PASS" in good.stdout, good.stdout.decode()
    lines = out.read_text().splitlines()
    lines[10], lines[11] = lines[11], lines[10]  # time goes back inside rollout 0
    out.write_text("\n".join(lines) + "\n")
    bad = run("check", str(out))
    assert bad.returncode == 1 and b"FAIL monotonic time" in bad.stdout


def test_a_header_without_rows_fails() -> None:
    res = subprocess.run(
        [*PDMP, "check", "-"], input=b"t,qw,qx,qy,qz\n", capture_output=True, timeout=120
    )
    assert res.returncode == 1 and b"FAIL samples: at least one row" in res.stdout
