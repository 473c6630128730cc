"""A fit's quality warnings are judged against the motion's own amplitude."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pdmp_cli.core.rotations import quaternion as quat
from tests.cli.test_follow_cli import run


def _wandering(path: Path, scale: float) -> Path:
    """A 2 s rhythm whose cycles wander slowly apart: their spread is ~35 % of the amplitude."""
    t = np.arange(2000) / 100.0
    phase = 2 * np.pi * t / 2.0
    rv = np.column_stack([0.1 * np.sin(phase), 0.05 * np.sin(2 * phase), 0 * t])
    rv += 0.06 * np.column_stack([np.sin(0.37 * t), np.cos(0.23 * t), np.sin(0.11 * t)])
    q = quat.exp(scale * rv)
    rows = "".join(
        f"{a:.4f}," + ",".join(f"{v:.12f}" for v in b) + "\n" for a, b in zip(t, q, strict=True)
    )
    path.write_text("t,qw,qx,qy,qz\n" + rows)
    return path


def test_a_spread_small_in_radians_but_large_for_the_motion_is_warned(tmp_path: Path) -> None:
    """Half the motion: the cycles spread ~0.06 rad, under the 0.1 rad floor, yet a third of the
    motion's own rotation; the wide version (0.12 rad) was warned already."""
    for scale in (1.0, 0.5):
        demo = _wandering(tmp_path / f"w{scale}.csv", scale)
        res = run("fit", str(demo), "-o", str(tmp_path / "m.json"))
        err = res.stderr.decode()
        assert res.returncode == 0, err
        assert "warning: the demonstration's 10 cycles spread" in err, err
