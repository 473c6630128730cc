"""Generation changes: speed, amplitude and goal."""

from __future__ import annotations

import numpy as np
import pytest

from pdmp_cli import synthetic
from pdmp_cli.core.errors import InputError
from pdmp_cli.core.methods.qp import QpDmp
from pdmp_cli.core.methods.rmp import RmpDmp
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.core.trajectory import trajectory_from_samples

MOTION = synthetic.wiping(quat.exp(np.array([0.4, -0.9, 0.3])), period_s=2.0)
T = np.arange(400) * 2.0 / 400


@pytest.fixture(params=[RmpDmp, QpDmp], ids=["rmp", "qp"])
def model(request):
    return request.param().fit(trajectory_from_samples(T, MOTION.q_wxyz(T)))


@pytest.mark.parametrize("k", [2.0, 0.5, 1.7])
def test_frequency_scale_replays_the_cycle_faster(model, k: float) -> None:
    dt = 0.0025
    fast = model.rollout(n_samples=int(3 * 2.0 / k / dt), dt=dt, frequency_scale=k)
    truth = MOTION.q_wxyz(k * fast.t_s)
    assert quat.geodesic_distance(fast.q_wxyz, truth).max() <= 5e-3
    slow_ref = model.rollout(n_samples=len(fast.t_s), dt=dt * k)
    assert quat.geodesic_distance(fast.q_wxyz, slow_ref.q_wxyz).max() <= 1e-4
    # Angular velocity scales with the speed.
    np.testing.assert_allclose(fast.omega, k * slow_ref.omega, atol=1e-2 * k)


def test_goal_moves_the_whole_cycle(model) -> None:
    r = quat.exp(np.array([0.0, 0.5, 0.2]))
    new_goal = quat.multiply(r, model._frame_reference())
    moved = model.rollout(n_samples=800, dt=0.005, goal=new_goal)
    plain = model.rollout(n_samples=800, dt=0.005)
    np.testing.assert_allclose(
        np.abs(np.sum(moved.q_wxyz * quat.multiply(r, plain.q_wxyz), axis=1)), 1.0, atol=1e-12
    )
    # From a start near the moved cycle it converges to the moved cycle.
    start = quat.multiply(quat.exp(np.array([0.1, 0.0, 0.0])), moved.q_wxyz[0])
    conv = model.rollout(n_samples=1600, dt=0.005, goal=new_goal, start=start)
    np.testing.assert_allclose(conv.q_wxyz[0], start, atol=1e-15)
    target = quat.multiply(r, model.rollout(n_samples=1600, dt=0.005).q_wxyz)
    assert quat.geodesic_distance(conv.q_wxyz[-400:], target[-400:]).max() < 1e-4


def test_amplitude_scales_the_excursion(model) -> None:
    plain = model.rollout(n_samples=1600, dt=0.005)
    big = model.rollout(n_samples=1600, dt=0.005, amplitude=1.5)
    centre = model._frame_reference()
    spread = quat.geodesic_distance(plain.q_wxyz[-400:], centre).max()
    wide = quat.geodesic_distance(big.q_wxyz[-400:], centre).max()
    assert wide == pytest.approx(1.5 * spread, rel=0.1)
    if isinstance(model, RmpDmp):  # exact for the linear tangent-space DMP
        zp = quat.log_mu(plain.q_wxyz, model.mu_) - model.goal_
        zb = quat.log_mu(big.q_wxyz, model.mu_) - model.goal_
        np.testing.assert_allclose(zb, 1.5 * zp, atol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"frequency_scale": 0.0}, r"frequency_scale: expected a number in \[0.001, 1000\]"),
        ({"frequency_scale": -2.0}, r"frequency_scale: expected a number in \[0.001, 1000\]"),
        ({"amplitude": 0.0}, "amplitude"),
    ],
)
def test_bad_modulations_are_refused(model, kwargs, match) -> None:
    with pytest.raises(InputError, match=match):
        model.rollout(n_samples=10, dt=0.01, **kwargs)


@pytest.mark.parametrize(
    ("cls", "integrator"), [(RmpDmp, "euler"), (QpDmp, "rkmk4"), (QpDmp, "euler")]
)
def test_rate_too_low_for_fixed_substeps_is_refused(cls, integrator) -> None:
    model = cls(integrator=integrator, substeps=1).fit(trajectory_from_samples(T, MOTION.q_wxyz(T)))
    with pytest.raises(InputError, match=r"rate too low for the stiffness.*use rate=\d"):
        model.rollout(n_samples=20, dt=0.2)  # 5 Hz for a 2 s cycle: Omega sqrt(ab) h = 15
    model.rollout(n_samples=20, dt=0.005)  # the demonstration's rate is fine


def test_exact_rmp_step_is_stable_at_any_rate() -> None:
    model = RmpDmp(substeps=1).fit(trajectory_from_samples(T, MOTION.q_wxyz(T)))
    roll = model.rollout(n_samples=40, dt=0.25)  # 4 samples per cycle
    assert np.all(np.isfinite(roll.q_wxyz))


@pytest.mark.parametrize("amplitude", [0.5, 1.5, 2.0])
def test_qp_amplitude_starts_on_the_scaled_cycle(amplitude: float) -> None:
    """QP-DMP started from the unscaled phase-0 state, its first cycle 0.30
    rad off the scaled one. The default start is now the limit cycle's own phase-0 state."""
    model = QpDmp().fit(trajectory_from_samples(T, MOTION.q_wxyz(T)))
    n = 400
    roll = model.rollout(n_samples=6 * n + 1, dt=model.period_ / n, amplitude=amplitude)
    first, settled = roll.q_wxyz[:n], roll.q_wxyz[5 * n : 6 * n]
    assert quat.geodesic_distance(first, settled).max() <= 1e-5  # measured 5e-7 (1.5)
    # Streamed in pieces, the same start and the same motion.
    pieces = model.rollout_stream(
        n_samples=2 * n, dt=model.period_ / n, chunk_samples=333, amplitude=amplitude
    )
    joined = np.concatenate([p.q_wxyz for p in pieces])
    assert quat.geodesic_distance(joined, roll.q_wxyz[: 2 * n]).max() <= 1e-12


def test_qp_amplitude_past_the_spring_is_refused_with_the_largest_safe_one() -> None:
    """The spring 2 Log(g * conj(q)) loses its stiffness near 180 deg: an amplitude whose cycle
    comes past MAX_GOAL_ANGLE from the goal is refused, naming the largest that is not."""
    from pdmp_cli.core.methods.qp import MAX_GOAL_ANGLE

    model = QpDmp().fit(trajectory_from_samples(T, MOTION.q_wxyz(T)))
    with pytest.raises(InputError, match=r"amplitude=20.0: .* the largest safe amplitude is") as e:
        model.rollout(n_samples=10, dt=0.01, amplitude=20.0)
    safe = float(str(e.value).rsplit(" ", 1)[-1])
    assert 1.0 < safe < 20.0
    ok = model.rollout(n_samples=801, dt=model.period_ / 400, amplitude=safe * 0.99)
    assert quat.geodesic_distance(ok.q_wxyz, model.goal_).max() <= MAX_GOAL_ANGLE
    with pytest.raises(InputError, match="largest safe amplitude"):
        model.rollout(n_samples=10, dt=0.01, amplitude=safe * 1.02)
    with pytest.raises(InputError, match="largest safe amplitude"):
        model.rollout_many(np.tile(model.q0_, (2, 1)), n_samples=10, dt=0.01, amplitude=20.0)
