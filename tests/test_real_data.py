"""The real recordings in ../shared/real_data (see its PROVENANCE.md); skipped where absent."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pdmp_cli.core import quaternion as quat
from pdmp_cli.core.errors import InputError
from pdmp_cli.core.qp import QpDmp
from pdmp_cli.core.rmp import RmpDmp
from pdmp_cli.core.trajectory import trajectory_from_samples
from pdmp_cli.io.tabular import read_trajectory
from tests.conftest import rotate_by, write_csv

BROAD = "csv/derived_broad_07_undisturbed_fast_rotation_B_opt_quat.csv"
EUROC = "csv/euroc_V102_groundtruth.csv"


def test_broad_csv_empty_rows_are_refused_then_dropped(real_data: Path) -> None:
    path = str(real_data / BROAD)
    with pytest.raises(InputError, match=r"1594 row\(s\) with missing.*\(row 2, 3, 4, 5, 6 and"):
        read_trajectory(path)
    traj, raw = read_trajectory(path, drop_invalid=True)
    assert len(raw.t) == 52518 and len(traj) == 52518 - 1594
    assert traj.t_s[0] == 0.0  # time restarts at the first kept sample
    # Values are the file's, in w x y z order (its header is time_s,qw,qx,qy,qz,movement).
    first = np.flatnonzero(np.all(np.isfinite(raw.q_wxyz), axis=1))[0]
    np.testing.assert_allclose(
        traj.q_wxyz[0] * np.sign(traj.q_wxyz[0] @ raw.q_wxyz[first]),
        raw.q_wxyz[first] / np.linalg.norm(raw.q_wxyz[first]),
    )


def test_euroc_ground_truth_nanoseconds_and_sign_flips(real_data: Path) -> None:
    traj, raw = read_trajectory(str(real_data / EUROC))
    assert raw.t.dtype == np.int64 and len(traj) == 16702
    assert traj.duration_s == pytest.approx(83.5, abs=0.1)
    assert np.median(np.diff(traj.t_s)) == pytest.approx(0.005, rel=1e-4)  # 4999936 ns
    assert any("flipped the sign" in n for n in traj.notes)
    assert np.all(np.einsum("ij,ij->i", traj.q_wxyz[1:], traj.q_wxyz[:-1]) >= 0)


def one_real_cycle(real_data: Path, t0: float = 50.0):
    """One cycle of the hand-rotated IMU: from t0 to the best return within 0.3-0.6 s."""
    traj, _ = read_trajectory(str(real_data / BROAD), drop_invalid=True)
    t, q = traj.t_s, traj.q_wxyz
    i0 = int(np.searchsorted(t, t0))
    cand = np.flatnonzero((t > t0 + 0.3) & (t < t0 + 0.6))
    gaps = quat.geodesic_distance(q[cand], q[i0])
    i1 = int(cand[np.argmin(gaps)])
    return t[i0:i1] - t[i0], q[i0:i1], float(gaps.min())


@pytest.mark.parametrize("cls", [RmpDmp, QpDmp])
def test_one_real_cycle_is_reproduced_and_attracts(real_data: Path, cls) -> None:
    t, q, gap = one_real_cycle(real_data)
    assert gap < 0.02 and len(t) > 100
    swing = quat.geodesic_distance(q, quat.karcher_mean(q)).max()
    assert swing > 1.0  # a large movement: over 57 deg from its mean
    model = cls().fit(trajectory_from_samples(t, q))
    report = model.fit_report_
    assert report.max_error_rad < 0.02 and report.rms_error_rad < 0.003
    # From 0.3 rad off, the rollout settles on the learned cycle.
    n = len(t)
    dt = model.period_ / n
    ref = model.rollout(n_samples=4 * n, dt=dt)
    pert = model.rollout(n_samples=4 * n, dt=dt, start_q=rotate_by(q[0], 0.3))
    settled = quat.geodesic_distance(ref.q_wxyz[-n:], pert.q_wxyz[-n:]).max()
    assert settled < 1e-5
    assert np.abs(np.linalg.norm(pert.q_wxyz, axis=1) - 1).max() < 1e-12


def test_cli_fits_a_real_cycle(real_data: Path, tmp_path: Path) -> None:
    t, q, _ = one_real_cycle(real_data)
    demo = write_csv(tmp_path / "cycle.csv", t, q, "time_s,qx,qy,qz,qw")
    cmd = (
        f"{sys.executable} -m pdmp_cli fit {demo} --method qp | "
        f"{sys.executable} -m pdmp_cli generate - --cycles 10 | "
        f"{sys.executable} -m pdmp_cli check -"
    )
    res = subprocess.run(["bash", "-o", "pipefail", "-c", cmd], capture_output=True, timeout=300)
    assert res.returncode == 0, res.stderr.decode()
    assert res.stdout.decode().strip().endswith("PASS")
