"""Pose models: position learned on the orientation's phase, in step under generation changes."""

from __future__ import annotations

import numpy as np
import pytest

from pdmp_cli import synthetic
from pdmp_cli.core.methods.qp import QpDmp
from pdmp_cli.core.methods.rmp import RmpDmp
from pdmp_cli.core.trajectory import trajectory_from_samples

MOTION = synthetic.wiping(period_s=2.0)
T = np.arange(400) * 2.0 / 400


def path(t: np.ndarray) -> np.ndarray:
    ph = 2 * np.pi * t / 2.0
    return np.column_stack(
        [
            0.4 + 0.1 * np.cos(ph),
            0.1 * np.sin(ph) + 0.02 * np.sin(2 * ph),
            0.2 + 0.01 * np.cos(3 * ph),
        ]
    )


@pytest.fixture(params=[RmpDmp, QpDmp], ids=["rmp", "qp"])
def model(request):
    return request.param().fit(trajectory_from_samples(T, MOTION.q_wxyz(T), p_xyz=path(T)))


def test_position_reproduced_from_a_perturbed_start(model) -> None:
    start = np.array([0.5, 0.0, 0.25])
    roll = model.rollout(n_samples=2000, dt=0.005, start_position=start)
    np.testing.assert_array_equal(roll.p_xyz[0], start)
    err = np.linalg.norm(roll.p_xyz - path(roll.t_s), axis=1)
    assert err[0] > 0.03 and err[-400:].max() < 1e-5
    assert model.fit_report_.position_max_error_m < 1e-5


def test_position_follows_speed_and_amplitude(model) -> None:
    fast = model.rollout(n_samples=800, dt=0.005, frequency_scale=2.0)
    err = np.linalg.norm(fast.p_xyz - path(2 * fast.t_s), axis=1)
    assert err.max() < 5e-4
    wide = model.rollout(n_samples=800, dt=0.005, amplitude=1.5)
    plain = model.rollout(n_samples=800, dt=0.005)
    goal = model.position_.goal
    np.testing.assert_allclose(wide.p_xyz - goal, 1.5 * (plain.p_xyz - goal), atol=1e-12)


def test_orientation_only_opt_out() -> None:
    traj = trajectory_from_samples(T, MOTION.q_wxyz(T), p_xyz=path(T))
    model = RmpDmp().fit(traj, position=False)
    assert model.position_ is None
    assert model.rollout(n_samples=10, dt=0.01).p_xyz is None
