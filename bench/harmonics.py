"""The Fourier order chosen by generalised cross-validation against the fixed default.

    python bench/harmonics.py

Demonstrations with a known truth (``pdmp_cli.synthetic``): the wiping and shaking cycles, one
clean cycle and 8 cycles with 0.004 rad of noise per axis (seed 7), sampled at 300 / 200 samples
a cycle. Period given, N = 50, the rollout starts 0.3 rad off the cycle; the figure is the largest
geodesic distance to the clean truth over the last of 5 cycles. "max K" is the order pdmp used
before (min(N / 2, (samples per cycle - 1) / 2) = 25), "GCV" the order it chooses now.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pdmp_cli import synthetic  # noqa: E402
from pdmp_cli.core.methods.qp import QpDmp  # noqa: E402
from pdmp_cli.core.methods.rmp import RmpDmp  # noqa: E402
from pdmp_cli.core.rotations import quaternion as quat  # noqa: E402
from pdmp_cli.core.trajectory import trajectory_from_samples  # noqa: E402

BASE = quat.exp(np.array([0.4, -0.9, 0.3]))


def last_cycle_error(model, motion, per_cycle: int, start: np.ndarray) -> float:
    dt = motion.period_s / per_cycle
    roll = model.rollout(n_samples=5 * per_cycle, dt=dt, start=start)
    last = slice(4 * per_cycle, 5 * per_cycle)
    return float(quat.geodesic_distance(roll.q_wxyz[last], motion.q_wxyz(roll.t_s[last])).max())


def demo(name: str, cycles: int, noise: float):
    motion = synthetic.wiping(BASE, 1.5) if name == "wiping" else synthetic.shaking(BASE, 0.8)
    per_cycle = 300 if name == "wiping" else 200
    t = np.arange(cycles * per_cycle) * motion.period_s / per_cycle
    q = motion.q_wxyz(t)
    if noise:
        rng = np.random.default_rng(7)
        q = quat.multiply(quat.exp(rng.normal(scale=noise / 2, size=(len(t), 3))), q)
    return motion, per_cycle, trajectory_from_samples(t, q)


def main() -> None:
    print("| demo | method | max K: harmonics, error | GCV: harmonics, error |")
    print("|---|---|---|---|")
    for name in ("wiping", "shaking"):
        for cycles, noise in ((1, 0.0), (8, 0.004)):
            motion, per_cycle, traj = demo(name, cycles, noise)
            start = quat.multiply(quat.exp(np.array([0.15, 0.0, 0.0])), traj.q_wxyz[0])
            for cls in (RmpDmp, QpDmp):
                row = []
                for harmonics in (25, None):
                    model = cls(harmonics=harmonics).fit(traj, period=motion.period_s)
                    err = last_cycle_error(model, motion, per_cycle, start)
                    row.append(f"{model.fit_report_.harmonics}, {err:.2e}")
                label = f"{name}, {cycles} cycle{'s' * (cycles > 1)}, noise {noise:g} rad"
                print(f"| {label} | {cls.method} | {row[0]} | {row[1]} |")


if __name__ == "__main__":
    main()
