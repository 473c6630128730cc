"""Exports of common IMU and motion-capture tools, as their documentation describes them, read
right by default (each guess announced) or refused in one line: Xsens MT Manager text exports,
the Sensor Logger app's Orientation.csv, OptiTrack Motive CSV. Shapes written here from the
tools' documented layouts, not copies of anyone's file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pdmp_cli import synthetic
from tests.cli.test_follow_cli import run

RATE = 100.0


def _motion() -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(1000) / RATE
    return t, synthetic.wiping(period_s=2.0).q_wxyz(t)


def xsens(path: Path) -> Path:
    """MT Manager: '//' comment lines, a tab-separated header, SampleTimeFine in 10 kHz ticks
    (wrapping 32-bit), Quat_q0..q3 scalar first."""
    t, q = _motion()
    lines = [
        "// General information:",
        "//  MT Manager version: 2022.2.0",
        "// Device information:",
        "//  DeviceId: 00B42D4F",
        "// Coordinate system: ENU",
        "PacketCounter\tSampleTimeFine\tQuat_q0\tQuat_q1\tQuat_q2\tQuat_q3\tAcc_X\tAcc_Y\tAcc_Z",
    ]
    for i, (ti, qi) in enumerate(zip(t, q, strict=True)):
        cells = [str(i), str(int(123456789 + round(ti * 10000))), *(f"{v:.6f}" for v in qi)]
        lines.append("\t".join([*cells, "0.1", "0.2", "9.8"]))
    path.write_text("\n".join(lines) + "\n")
    return path


def sensor_logger(path: Path) -> Path:
    """Orientation.csv: time in ns since 1970, seconds_elapsed, qz, qy, qx, qw, Euler angles."""
    t, q = _motion()
    rows = [
        f"{int(1.7e18 + round(ti * 1e9))},{ti:.6f},{w[3]:.9f},{w[2]:.9f},{w[1]:.9f},{w[0]:.9f},"
        "0.1,0.2,0.3"
        for ti, w in zip(t, q, strict=True)
    ]
    path.write_text("time,seconds_elapsed,qz,qy,qx,qw,roll,pitch,yaw\n" + "\n".join(rows) + "\n")
    return path


def motive(path: Path, bodies: int = 1) -> Path:
    """Motive CSV 1.23: a metadata line, a blank line, Type/Name/ID rows, a row of groups
    (Rotation, Position) over Frame,Time (Seconds),X,Y,Z,W,X,Y,Z; quaternions x y z w."""
    t, q = _motion()
    per = ["Rotation"] * 4 + ["Position"] * 3
    lines = [
        "Format Version,1.23,Take Name,Take 2024-05-01,Capture Frame Rate,100.000000,Export Frame "
        "Rate,100.000000,Total Frames in Take,1000,Total Exported Frames,1000,Rotation Type,"
        "Quaternion,Length Units,Meters,Coordinate Space,Global",
        "",
        ",," + ",".join(["Rigid Body"] * 7 * bodies),
        ",," + ",".join(f"RB{b + 1}" for b in range(bodies) for _ in range(7)),
        ",," + ",".join(str(b + 1) for b in range(bodies) for _ in range(7)),
        ",," + ",".join(per * bodies),
        "Frame,Time (Seconds)," + ",".join(["X", "Y", "Z", "W", "X", "Y", "Z"] * bodies),
    ]
    for i, (ti, w) in enumerate(zip(t, q, strict=True)):
        body = [f"{w[1]:.6f}", f"{w[2]:.6f}", f"{w[3]:.6f}", f"{w[0]:.6f}", "0.1", "0.2", "0.3"]
        lines.append(f"{i},{ti:.6f}," + ",".join(body * bodies))
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize(
    ("make", "notes"),
    [
        (
            xsens,
            [
                "skipped lines 1-5 before the header",
                "Quat_q0, Quat_q1, Quat_q2, Quat_q3 as w, x, y, z",
                "Xsens ticks of 100 us",
            ],
        ),
        (sensor_logger, ["as Unix ns"]),
        (motive, ["skipped lines 1-5 before the header"]),
    ],
    ids=["xsens", "sensor-logger", "motive"],
)
def test_an_export_is_read_right_by_default(make, notes: list[str], tmp_path: Path) -> None:
    demo = make(tmp_path / "export.txt")
    model = tmp_path / "m.json"
    res = run("fit", str(demo), "-o", str(model))
    err = res.stderr.decode()
    assert res.returncode == 0, err
    for note in notes:
        assert note in err
    fitted = json.loads(model.read_text())
    assert fitted["state"]["period"] == pytest.approx(2.0, rel=1e-4)
    assert fitted["diagnostics"]["train_rms_error_rad"] < 1e-4  # the motion, not a mix-up
    shown = run("inspect", str(demo)).stdout.decode()
    assert "1000 samples, 9.99 s" in shown and all(
        f"note: {n}" in shown or n in shown for n in notes[:1]
    )
    piped = run("follow", str(model), stdin=demo.read_bytes())
    assert piped.returncode == 0 and piped.stdout == run("follow", str(model), str(demo)).stdout


def test_a_motive_export_of_two_bodies_is_refused_in_one_line(tmp_path: Path) -> None:
    res = run("fit", str(motive(tmp_path / "two.csv", bodies=2)))
    err = res.stderr.decode()
    assert res.returncode == 3 and err.count("\n") == 1 and "duplicate column names" in err
    assert "export one per file" in err and "--columns" not in err


def test_an_xsens_counter_that_wraps_is_unwrapped(tmp_path: Path) -> None:
    """SampleTimeFine is a 32-bit count of 100 us ticks: it wraps every 4.97 days."""
    demo = xsens(tmp_path / "wrap.txt")
    lines = demo.read_text().splitlines()
    for i in range(6, len(lines)):
        cells = lines[i].split("\t")
        cells[1] = str((2**32 - 5000 + (i - 6) * 100) % 2**32)
        lines[i] = "\t".join(cells)
    demo.write_text("\n".join(lines) + "\n")
    shown = run("inspect", str(demo)).stdout.decode()
    assert "1000 samples, 9.99 s" in shown and "not after" not in shown
    model = tmp_path / "m.json"
    assert run("fit", str(demo), "-o", str(model)).returncode == 0
    piped = run("follow", str(model), stdin=demo.read_bytes())
    assert piped.returncode == 0 and piped.stdout == run("follow", str(model), str(demo)).stdout


def test_rows_that_end_in_a_separator_keep_their_last_field(tmp_path: Path) -> None:
    """A tab-separated export whose every row ends in a tab: its last row had one field less
    (the file's trailing tab was taken for trailing space) and was refused."""
    for rows in (1000, 60_000):
        t = np.arange(rows) / RATE
        q = synthetic.wiping(period_s=2.0).q_wxyz(t)
        body = "".join(
            "\t".join(f"{v:.9f}" for v in [a, *b]) + "\t\n" for a, b in zip(t, q, strict=True)
        )
        demo = tmp_path / f"tabs{rows}.tsv"
        demo.write_text("t\tqw\tqx\tqy\tqz\t\n" + body + "\n")
        res = run("fit", str(demo), "-o", str(tmp_path / "m.json"))
        assert res.returncode == 0, res.stderr.decode()
        assert f"{rows} samples".encode() in res.stderr
