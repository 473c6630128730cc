"""Reproduction accuracy of both methods and integrators on the synthetic wiping cycle.

    python bench/accuracy.py

One closed cycle (period 2 s) fitted with the defaults (N = 50); generation starts 0.3 rad off the
cycle; the figure is the maximum geodesic error against the exact motion over the last of 5 cycles.
Not a test: the fidelity tests in tests/core/test_fidelity.py assert the bars.
"""

from __future__ import annotations

import numpy as np

from pdmp_cli import synthetic
from pdmp_cli.core.methods.qp import QpDmp
from pdmp_cli.core.methods.rmp import RmpDmp
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.core.trajectory import trajectory_from_samples


def main() -> None:
    base = quat.exp(np.array([0.4, -0.9, 0.3]))
    motion = synthetic.wiping(base, period_s=2.0)
    axis = np.array([1.0, 2.0, -1.0]) / np.sqrt(6.0)
    print("| samples/cycle | method | integrator | substeps | max error, last of 5 cycles (rad) |")
    print("|---|---|---|---|---|")
    for samples in (200, 1000):
        t = np.arange(samples) * motion.period_s / samples
        traj = trajectory_from_samples(t, motion.q_wxyz(t))
        start = quat.multiply(quat.exp(0.15 * axis), motion.q_wxyz(t[:1])[0])
        for cls, integrators in ((RmpDmp, ("exact", "euler")), (QpDmp, ("rkmk4", "euler"))):
            for integrator in integrators:
                for substeps in (None, 1) if integrator == "euler" else (None,):
                    model = cls(integrator=integrator, substeps=substeps).fit(traj)
                    dt = motion.period_s / samples
                    roll = model.rollout(n_samples=5 * samples, dt=dt, start=start)
                    err = quat.geodesic_distance(roll.q_wxyz, motion.q_wxyz(roll.t_s))
                    used = model.substeps_for(dt)
                    print(
                        f"| {samples} | {cls.method} | {integrator} | {used} | "
                        f"{err[-samples:].max():.2e} |"
                    )


if __name__ == "__main__":
    main()
