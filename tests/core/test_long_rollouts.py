"""Numerical limits: ten million steps stay unit-norm and on the demonstrated cycle."""

from __future__ import annotations

import numpy as np
import pytest

from pdmp_cli import synthetic
from pdmp_cli.core import native
from pdmp_cli.core.methods.qp import QpDmp
from pdmp_cli.core.methods.rmp import RmpDmp
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.core.trajectory import trajectory_from_samples
from tests.conftest import rotate_by

PERIOD, PER_CYCLE = 2.0, 400
STEPS = 10_000_000  # 25 000 whole cycles at the demo's rate


@pytest.mark.kernels
@pytest.mark.parametrize("cls", [RmpDmp, QpDmp])
def test_ten_million_steps_keep_the_norm_and_the_cycle(cls) -> None:
    assert native.kernels() is not None, "pdmp_cli._kernels was not built"
    motion = synthetic.wiping(period_s=PERIOD)
    t = np.arange(PER_CYCLE) * PERIOD / PER_CYCLE
    model = cls().fit(trajectory_from_samples(t, motion.q_wxyz(t)))
    dt = PERIOD / PER_CYCLE
    # The limit cycle: the rollout's third cycle from the phase-0 state (converged to 1e-9).
    cycle = model.rollout(n_samples=4 * PER_CYCLE, dt=dt).q_wxyz[3 * PER_CYCLE :]
    worst_norm, seen, last = 0.0, 0, None
    start = rotate_by(model.q0_, 0.4, seed=1)  # start off the cycle: it must converge and stay
    for piece in model.rollout_stream(n_samples=STEPS, dt=dt, start=start, chunk_samples=1 << 18):
        worst_norm = max(worst_norm, float(np.abs(np.linalg.norm(piece.q_wxyz, axis=1) - 1).max()))
        seen += len(piece.t_s)
        last = piece
    assert seen == STEPS
    assert worst_norm <= 1e-12
    # The final whole cycle (samples STEPS - 400 .. STEPS - 1, phases 0 .. 2 pi) is the cycle.
    final = last.q_wxyz[-PER_CYCLE:]
    assert last.t_s[-1] == pytest.approx((STEPS - 1) * dt, rel=1e-12)
    assert quat.geodesic_distance(final, cycle).max() < 1e-8
