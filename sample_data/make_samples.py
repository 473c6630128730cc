"""Make the bundled sample demonstrations (run from the repository root).

    python sample_data/make_samples.py

- ``wiping.csv``: one closed cycle of a wiping-like tilt, 2 s at 200 Hz, columns
  ``time,qw,qx,qy,qz``.
- ``wiping.bag`` (ROS1) and ``wiping_mcap/`` (ROS2 bag, MCAP storage): the same wiping motion
  with a circling tool position, 3 cycles as ``geometry_msgs/PoseStamped`` on ``/ee_pose``
  (header stamps from 2026-01-01), plus the same orientation on ``/imu`` (``sensor_msgs/Imu``).
  Fit them with ``pdmp fit wiping.bag --topic /ee_pose --period 2``.
- ``shaking.csv``: 8 cycles of a shaking-like rotation, period 0.8 s at 250 Hz, with 0.004 rad
  orientation noise and random sign flips, columns ``t,qx,qy,qz,qw`` (ROS order). Fit it with
  ``--period 0.8``.
- ``stiffness.csv``: 4 cycles of a 3 x 3 stiffness profile (N/m, eigenvalues about 150-1950
  with principal axes turning with the phase), period 2 s at 100 Hz, columns
  ``t,k11,k12,k13,k22,k23,k33`` (the upper triangle). Fit it with ``--method spd``.

Deterministic (fixed seed); the files are exactly what this script writes.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from pdmp_cli import synthetic
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.io.bagwriter import Series, write_recording

HERE = Path(__file__).resolve().parent


def _write(path: Path, header: str, table: np.ndarray) -> None:
    np.savetxt(path, table, fmt="%.10f", delimiter=",", header=header, comments="")


def main() -> None:
    rng = np.random.default_rng(20201)
    wiping = synthetic.wiping(period_s=2.0)
    t = np.arange(400) / 200.0
    _write(HERE / "wiping.csv", "time,qw,qx,qy,qz", np.column_stack([t, wiping.q_wxyz(t)]))

    t = np.arange(3 * 400) / 200.0
    stamps = 1_767_225_600_000_000_000 + np.round(t * 1e9).astype(np.int64)
    circle = np.column_stack([0.4 + 0.1 * np.cos(np.pi * t), 0.1 * np.sin(np.pi * t), 0.2 + 0 * t])
    series = [
        Series(
            "/ee_pose",
            "geometry_msgs/msg/PoseStamped",
            stamps,
            wiping.q_wxyz(t),
            circle,
            frame_id="base_link",
        ),
        Series("/imu", "sensor_msgs/msg/Imu", stamps, wiping.q_wxyz(t), frame_id="imu_link"),
    ]
    for name, container in (("wiping.bag", "ros1"), ("wiping_mcap", "mcap")):
        target = HERE / name
        if target.is_dir():
            shutil.rmtree(target)
        elif target.exists():
            target.unlink()
        write_recording(target, container, series)

    shaking = synthetic.shaking(period_s=0.8)
    t = np.arange(8 * 200) / 250.0
    # 0.004 rad rms rotation angle: Exp(zeta) rotates by 2 |zeta|.
    noise = quat.exp(rng.normal(scale=0.002 / np.sqrt(3), size=(len(t), 3)))
    q = quat.multiply(noise, shaking.q_wxyz(t))
    q *= np.where(rng.random(len(t)) < 0.1, -1.0, 1.0)[:, None]
    _write(HERE / "shaking.csv", "t,qx,qy,qz,qw", np.column_stack([t, q[:, 1:], q[:, :1]]))

    t = np.arange(4 * 200) / 100.0
    k = synthetic.stiffness(period_s=2.0).k(t)
    rows, cols = np.triu_indices(3)
    header = "t," + ",".join(f"k{i + 1}{j + 1}" for i, j in zip(rows, cols, strict=True))
    _write(HERE / "stiffness.csv", header, np.column_stack([t, k[:, rows, cols]]))


if __name__ == "__main__":
    main()
