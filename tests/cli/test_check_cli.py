"""``pdmp check`` checks every numeric column (issue 13): NaN or inf in w or x,y,z fails too."""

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
