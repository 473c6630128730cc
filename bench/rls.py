"""RLS with forgetting against the C++/Eigen periodic quaternion DMP's ``incrementalLearn``.

    python bench/rls.py

The peer benchmark's demonstrations (``../shared/peer-bench/make_demos.py``): pdmp's one-cycle
wiping demo, its 8-cycle noisy shaking demo, and a 4-cycle large-amplitude cycle about a mean
170 deg from the identity. Period given, N = 50, alpha_z = 48, beta_z = 12, one pass of RLS with
lambda = 0.994; the rollout starts 0.3 rad off the cycle; the figure is the largest geodesic
distance to the true motion over the last of 5 cycles. The C++ figures are those the peer
benchmark measured (``../shared/peer-bench/results.md``, library 7a1941f): they are quoted, not
re-run here. Also: an amplitude that switches from 0.3 to 0.6 rad halfway, replayed.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import pdmp_cli as pdmp  # noqa: E402
from pdmp_cli import synthetic  # noqa: E402
from pdmp_cli.core.rotations import quaternion as quat  # noqa: E402

CPP = {"wiping": 4.73e-2, "shaking": 3.47e-2, "synthetic": 4.55e-2}
"""C++ QuaternionPeriodicDmp, incrementalLearn, last-of-5 max (rad), from the peer benchmark."""

SYN_T, SYN_M = 1.3, 500
SYN_AXIS = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
SYN_MU = np.concatenate([[np.cos(np.radians(85.0))], np.sin(np.radians(85.0)) * SYN_AXIS])


def syn_zeta(t: np.ndarray) -> np.ndarray:
    th = 2 * np.pi * np.asarray(t) / SYN_T
    z = np.stack(
        [
            0.50 * np.sin(th) + 0.10 * np.sin(2 * th + 0.7),
            0.30 * np.cos(th) + 0.15 * np.cos(2 * th),
            0.12 * np.sin(th + 0.4) + 0.12 * np.sin(2 * th - 0.3),
        ],
        -1,
    )
    grid = np.linspace(0, SYN_T, 20001)
    th = 2 * np.pi * grid / SYN_T
    ref = np.stack(
        [
            0.50 * np.sin(th) + 0.10 * np.sin(2 * th + 0.7),
            0.30 * np.cos(th) + 0.15 * np.cos(2 * th),
            0.12 * np.sin(th + 0.4) + 0.12 * np.sin(2 * th - 0.3),
        ],
        -1,
    )
    return z * (0.6 / np.linalg.norm(ref, axis=1).max())


def demos():
    wiping = pdmp.read_trajectory(ROOT / "sample_data" / "wiping.csv")
    yield "wiping", wiping, 2.0, synthetic.wiping(period_s=2.0).q_wxyz
    shaking = pdmp.read_trajectory(ROOT / "sample_data" / "shaking.csv")
    yield "shaking", shaking, 0.8, synthetic.shaking(period_s=0.8).q_wxyz
    t = np.arange(4 * SYN_M) * SYN_T / SYN_M

    def syn(tt: np.ndarray) -> np.ndarray:
        return quat.multiply(quat.exp(syn_zeta(tt)), SYN_MU)

    yield "synthetic", (t, syn(t)), SYN_T, syn


def last_of_five(model, truth, period: float, rate: float) -> float:
    start = quat.multiply(quat.exp(np.array([0.15, 0.0, 0.0])), model.q0_)  # 0.3 rad off
    out = model.rollout(cycles=5, rate=rate, start=start)
    last = out.t_s >= 4 * period - 1e-9
    return float(quat.geodesic_distance(out.q_wxyz[last], truth(out.t_s[last])).max())


def switching(regression: str, forgetting: float) -> float:
    """Replay amplitude after a demonstration whose amplitude switches from 0.3 to 0.6 rad."""
    t = np.arange(8 * 200) / 200.0
    amp = np.where(t < 4.0, 0.3, 0.6)
    zeta = np.column_stack([amp * np.sin(2 * np.pi * t), 0.0 * t, 0.0 * t])
    q = quat.exp(zeta / 2.0)  # a rotation of amp rad about x
    model = pdmp.RmpDmp(regression=regression, forgetting=forgetting).fit((t, q), period=1.0)
    out = model.rollout(cycles=3, rate=200.0)
    return float(np.max(2 * np.linalg.norm(quat.log_mu(out.q_wxyz, model.mu_), axis=1)))


def main() -> None:
    common = dict(n_basis=50, alpha_z=48.0, beta_z=12.0)
    print("| demo | method | pdmp RLS, lambda 0.994 | pdmp lstsq | C++ incrementalLearn |")
    print("|---|---|---|---|---|")
    for name, demo, period, truth in demos():
        for method in ("rmp", "qp"):
            rls = pdmp.fit(
                demo, method=method, period=period, regression="rls", forgetting=0.994, **common
            )
            batch = pdmp.fit(demo, method=method, period=period, **common)
            rate = rls.rate_hz_
            print(
                f"| {name} | {method} | {last_of_five(rls, truth, period, rate):.3g} | "
                f"{last_of_five(batch, truth, period, rate):.3g} | {CPP[name]:.3g} |"
            )
    print()
    print("amplitude switching 0.3 -> 0.6 rad halfway (8 cycles), replayed amplitude (rad):")
    for regression, lam in (
        ("lstsq", 1.0),
        ("lwr", 1.0),
        ("rls", 1.0),
        ("rls", 0.994),
        ("rls", 0.9),
    ):
        print(f"  {regression} lambda {lam}: {switching(regression, lam):.4f}")


if __name__ == "__main__":
    main()
