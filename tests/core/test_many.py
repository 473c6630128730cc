"""Many rollouts at once: the same as one by one, from every start onto the cycle."""

from __future__ import annotations

import numpy as np
import pytest

from pdmp_cli import synthetic
from pdmp_cli.core.methods.qp import QpDmp
from pdmp_cli.core.methods.rmp import RmpDmp
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.core.trajectory import trajectory_from_samples
from tests.conftest import rotate_by

MOTION = synthetic.wiping(period_s=2.0)
T = np.arange(400) * 2.0 / 400


@pytest.mark.parametrize("cls", [RmpDmp, QpDmp])
@pytest.mark.parametrize("goal", [False, True])
def test_rollout_many_equals_one_by_one(cls, goal: bool) -> None:
    model = cls().fit(trajectory_from_samples(T, MOTION.q_wxyz(T)))
    starts = np.array([rotate_by(model.q0_, a, seed=i) for i, a in enumerate((0.1, 0.4, 0.8))])
    starts[1] *= -1  # a start in the other hemisphere is the same orientation
    g = (
        quat.multiply(quat.exp(np.array([0.0, 0.2, 0.1])), model._frame_reference())
        if goal
        else None
    )
    many = model.rollout_many(starts, n_samples=1200, dt=0.005, frequency_scale=1.3, goal=g)
    for start, roll in zip(starts, many, strict=True):
        one = model.rollout(n_samples=1200, dt=0.005, start=start, frequency_scale=1.3, goal=g)
        np.testing.assert_allclose(roll.q_wxyz, one.q_wxyz, atol=1e-12)
        np.testing.assert_allclose(roll.omega, one.omega, atol=1e-10)
        np.testing.assert_allclose(roll.q_wxyz[0], start, atol=1e-15)
    ref = model.rollout(n_samples=1200, dt=0.005, frequency_scale=1.3, goal=g)
    for roll in many:  # every start converges to the cycle
        assert quat.geodesic_distance(roll.q_wxyz[-200:], ref.q_wxyz[-200:]).max() < 1e-4


@pytest.mark.kernels
@pytest.mark.parametrize("cls", [RmpDmp, QpDmp])
@pytest.mark.parametrize("integrator", ["default", "euler"])
def test_compiled_kernels_give_the_reference_rollouts(cls, integrator: str, monkeypatch) -> None:
    from pdmp_cli.core import native

    assert native.kernels() is not None, "pdmp_cli._kernels was not built"
    kwargs = {} if integrator == "default" else {"integrator": "euler"}
    model = cls(**kwargs).fit(trajectory_from_samples(T, MOTION.q_wxyz(T)))
    starts = np.array([rotate_by(model.q0_, a, seed=i) for i, a in enumerate((0.2, 0.6))])
    run = {
        "one": lambda: [model.rollout(n_samples=900, dt=0.004, start=starts[0], amplitude=0.9)],
        "many": lambda: model.rollout_many(starts, n_samples=900, dt=0.004, amplitude=0.9),
    }
    for kind, go in run.items():
        compiled = go()
        monkeypatch.setenv("PDMP_KERNELS", "python")
        reference = go()
        monkeypatch.delenv("PDMP_KERNELS")
        for c, r in zip(compiled, reference, strict=True):
            np.testing.assert_allclose(c.q_wxyz, r.q_wxyz, atol=1e-13, err_msg=kind)
            np.testing.assert_allclose(c.omega, r.omega, atol=1e-11, err_msg=kind)


@pytest.mark.parametrize("cls", [RmpDmp, QpDmp])
@pytest.mark.parametrize("pose", [False, True])
def test_streamed_pieces_join_to_the_one_long_rollout(cls, pose: bool) -> None:
    p = np.column_stack([0.1 * np.sin(2 * np.pi * T / 2.0), np.cos(2 * np.pi * T / 2.0), T * 0])
    model = cls().fit(trajectory_from_samples(T, MOTION.q_wxyz(T), p_xyz=p if pose else None))
    start = rotate_by(model.q0_, 0.5, seed=3)
    goal = quat.multiply(quat.exp(np.array([0.0, 0.3, 0.1])), model._frame_reference())
    kwargs = dict(n_samples=2500, dt=0.003, start=start, frequency_scale=1.2, goal=goal)
    one = model.rollout(**kwargs)
    pieces = list(model.rollout_stream(chunk_samples=777, **kwargs))
    assert [len(x.t_s) for x in pieces] == [777, 777, 777, 169]
    for name in ("t_s", "q_wxyz", "omega", "velocity", "p_xyz"):
        if getattr(one, name) is None:
            assert all(getattr(x, name) is None for x in pieces)
            continue
        joined = np.concatenate([getattr(x, name) for x in pieces])
        np.testing.assert_allclose(joined, getattr(one, name), rtol=0, atol=1e-12, err_msg=name)
