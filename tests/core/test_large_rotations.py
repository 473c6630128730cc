"""Large back-and-forth rotations: centred on the continuous path, refused only past
what each method can hold."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from pdmp_cli.core.dmp.demo import MAX_REACH_DEG
from pdmp_cli.core.errors import InputError
from pdmp_cli.core.methods.qp import QpDmp
from pdmp_cli.core.methods.rmp import RmpDmp
from pdmp_cli.core.rotations import quaternion as quat
from tests.conftest import write_csv

AXIS = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
BASE = quat.exp(0.5 * np.array([2.0, 1.0, -1.5]))  # 154 deg from the identity


def valve(turn_deg: float, cycles: int = 4, period: float = 10.0, rate: float = 100.0):
    """A valve: turn ``turn_deg`` about a tilted axis and back along a minimum-jerk profile,
    dwelling 0.75 s at both ends, from ``BASE``; the sign-continuous truth."""
    t = np.arange(round(cycles * period * rate)) / rate
    s = (t % period) / period
    dwell = 0.15

    def min_jerk(x: np.ndarray) -> np.ndarray:
        return 10 * x**3 - 15 * x**4 + 6 * x**5

    up = np.clip((s - dwell / 2) / (0.5 - dwell), 0.0, 1.0)
    down = np.clip((s - 0.5 - dwell / 2) / (0.5 - dwell), 0.0, 1.0)
    theta = np.radians(turn_deg) * (min_jerk(up) - min_jerk(down))
    return t, quat.multiply(quat.exp(0.5 * theta[:, None] * AXIS), BASE)


def middle(turn_deg: float) -> np.ndarray:
    return quat.multiply(quat.exp(0.5 * np.radians(turn_deg / 2) * AXIS), BASE)


def last_cycle_error(model, t: np.ndarray, q: np.ndarray, cycles: int = 4) -> float:
    out = model.rollout(cycles=cycles, rate=100.0, start=q[0])
    n = len(t) // cycles
    return float(quat.geodesic_distance(out.q_wxyz[-n:], q[:n]).max())


@pytest.mark.parametrize("turn", [200.0, 257.0, 300.0, 350.0])
def test_the_path_mean_is_the_middle_of_a_back_and_forth(turn: float) -> None:
    _, q = valve(turn)
    mu = quat.path_mean(q)
    assert quat.geodesic_distance(mu, middle(turn)) < 1e-9
    reach = np.degrees(2 * np.linalg.norm(quat.log_mu(q, mu), axis=1).max())
    assert reach == pytest.approx(turn / 2, abs=1e-6)
    # Folding q and -q into one orientation puts the mean on the far side (the old centre).
    assert np.degrees(quat.geodesic_distance(quat.karcher_mean(q), middle(turn))) > 90


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    spread=st.floats(0.05, 2.0),
)
def test_the_path_mean_is_the_karcher_mean_within_a_hemisphere(seed: int, spread: float) -> None:
    # A smooth random path within 2 rad (115 deg) of rotation of its base: every sample in the
    # hemisphere of the mean, where folding signs changes nothing.
    rng = np.random.default_rng(seed)
    base = quat.wxyz_from_xyzw(Rotation.random(random_state=seed).as_quat())
    t = np.linspace(0.0, 2.0 * np.pi, 300)[:, None]
    a, b = rng.uniform(-1, 1, (2, 3, 3))
    path = sum(a[k] * np.sin((k + 1) * t) + b[k] * np.cos((k + 1) * t) for k in range(3))
    path *= spread / (2.0 * np.linalg.norm(path, axis=1).max())
    q = quat.multiply(quat.exp(path), base)
    np.testing.assert_allclose(quat.path_mean(q), quat.karcher_mean(q), atol=1e-12)
    # Equivariant: a fixed rotation of the path rotates its mean.
    r = quat.wxyz_from_xyzw(Rotation.random(random_state=seed + 1).as_quat())
    np.testing.assert_allclose(
        quat.path_mean(quat.multiply(r, q)), quat.multiply(r, quat.path_mean(q)), atol=1e-12
    )


@pytest.mark.parametrize("cls", [RmpDmp, QpDmp])
@pytest.mark.parametrize("turn", [200.0, 257.0, 300.0])
def test_a_valve_turned_far_and_back_fits_with_defaults(cls, turn: float) -> None:
    t, q = valve(turn)
    model = cls().fit((t, q))  # period estimated, centre / goal the path's mean
    assert model.period_ == pytest.approx(10.0, rel=1e-4)
    # Measured 1.5e-4 (200 deg) to 2.3e-4 rad (300 deg), training error and all.
    assert last_cycle_error(model, t, q) < 1e-3


@pytest.mark.parametrize("cls", [RmpDmp, QpDmp])
def test_more_kernels_reach_the_issue_target(cls) -> None:
    t, q = valve(257.0)
    assert last_cycle_error(cls(n_basis=100).fit((t, q)), t, q) < 1e-4  # measured 2.3e-5


def test_past_qp_dmp_s_spring_rmp_dmp_still_fits() -> None:
    t, q = valve(340.0)  # 170 deg from the middle of the path
    assert last_cycle_error(RmpDmp().fit((t, q)), t, q) < 1e-3  # measured 2.6e-4
    with pytest.raises(InputError, match=r"comes 170 deg from the goal.*use method='rmp'"):
        QpDmp().fit((t, q))


def test_an_rmp_centre_given_as_a_quaternion_is_used_on_the_path_s_side() -> None:
    t, q = valve(257.0)
    far = -middle(257.0)  # the same rotation, given with the other sign
    model = RmpDmp(centre=list(far)).fit((t, q))
    np.testing.assert_allclose(model.mu_, -far, atol=1e-12)
    assert last_cycle_error(model, t, q) < 1e-3
    first = RmpDmp(centre="first").fit((t, q))  # 257 deg from the first sample: in the chart
    assert last_cycle_error(first, t, q) < 1e-3


def test_the_chart_limit_is_the_reach_rule() -> None:
    # A one-way turn of 355 deg and back to the start in one cycle, centred on its first sample,
    # reaches 355 deg: past the chart's limit.
    t, q = valve(355.0, cycles=2)
    with pytest.raises(InputError, match=rf"turns 355 deg away.*up to {MAX_REACH_DEG:.0f} deg"):
        RmpDmp(centre="first").fit((t, q))
    assert last_cycle_error(RmpDmp().fit((t, q)), t, q, cycles=2) < 1e-3  # from its middle


def test_the_cli_fits_a_valve_with_defaults(tmp_path: Path) -> None:
    t, q = valve(257.0)
    demo = write_csv(tmp_path / "valve.csv", t, q)
    for method in ("rmp", "qp"):
        res = subprocess.run(
            [
                sys.executable,
                "-m",
                "pdmp_cli",
                "fit",
                str(demo),
                "--method",
                method,
                "-o",
                str(tmp_path / f"{method}.json"),
            ],
            capture_output=True,
            text=True,
        )
        assert res.returncode == 0, res.stderr
        assert "period 10 s" in res.stderr and "4 cycle(s)" in res.stderr
    centre = ",".join(f"{v:.12f}" for v in middle(257.0))
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "pdmp_cli",
            "fit",
            str(demo),
            "--centre",
            centre,
            "-o",
            str(tmp_path / "c.json"),
        ],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr
