"""Make the bundled sample demonstrations (run from the repository root).

    python sample_data/make_samples.py

- ``wiping.csv``: one closed cycle of a wiping-like tilt, 2 s at 200 Hz, columns
  ``time,qw,qx,qy,qz``.
- ``shaking.csv``: 8 cycles of a shaking-like rotation, period 0.8 s at 250 Hz, with 0.004 rad
  orientation noise and random sign flips, columns ``t,qx,qy,qz,qw`` (ROS order). Fit it with
  ``--period 0.8``.

Deterministic (fixed seed); the files are exactly what this script writes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pdmp_cli import synthetic
from pdmp_cli.core import quaternion as quat

HERE = Path(__file__).resolve().parent


def _write(path: Path, header: str, table: np.ndarray) -> None:
    np.savetxt(path, table, fmt="%.10f", delimiter=",", header=header, comments="")


def main() -> None:
    rng = np.random.default_rng(20201)
    wiping = synthetic.wiping(period_s=2.0)
    t = np.arange(400) / 200.0
    _write(HERE / "wiping.csv", "time,qw,qx,qy,qz", np.column_stack([t, wiping.q_wxyz(t)]))

    shaking = synthetic.shaking(period_s=0.8)
    t = np.arange(8 * 200) / 250.0
    # 0.004 rad rms rotation angle: Exp(zeta) rotates by 2 |zeta|.
    noise = quat.exp(rng.normal(scale=0.002 / np.sqrt(3), size=(len(t), 3)))
    q = quat.multiply(noise, shaking.q_wxyz(t))
    q *= np.where(rng.random(len(t)) < 0.1, -1.0, 1.0)[:, None]
    _write(HERE / "shaking.csv", "t,qx,qy,qz,qw", np.column_stack([t, q[:, 1:], q[:, :1]]))


if __name__ == "__main__":
    main()
