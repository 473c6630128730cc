"""The follower: a model played in step with a live input, continuous whatever arrives."""

from __future__ import annotations

import numpy as np
import pytest

from pdmp_cli import synthetic
from pdmp_cli.core.errors import InputError
from pdmp_cli.core.methods.qp import QpDmp
from pdmp_cli.core.methods.rmp import RmpDmp
from pdmp_cli.core.online.follow import Follower
from pdmp_cli.core.rotations import quaternion as quat

RATE = 100.0


def fitted(cls, period: float = 2.0, **kwargs):
    motion = synthetic.wiping(period_s=period)
    t = np.arange(int(200 * period)) / 200.0
    return motion, cls(**kwargs).fit((t, motion.q_wxyz(t)), period=period)


def follow(model, t: np.ndarray, q: np.ndarray, **kwargs):
    follower = Follower(model, **kwargs)
    return follower, [follower.step(a, b) for a, b in zip(t, q, strict=True)]


def drifting(motion, seconds: float = 60.0, f0: float = 0.5, offset: float = 1.3):
    """The motion with its speed drifting +-25 % (a 20 s sine), from a phase offset."""
    t = np.arange(int(seconds * RATE)) / RATE
    freq = f0 * (1.0 + 0.25 * np.sin(2.0 * np.pi * t / 20.0))
    phi = 2.0 * np.pi * np.cumsum(freq) / RATE + offset
    return t, motion.q_at_phase(phi)


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x**2)))


@pytest.mark.parametrize("cls", [RmpDmp, QpDmp])
def test_a_drifting_rhythm_is_followed_far_better_than_any_fixed_replay(cls) -> None:
    motion, model = fitted(cls)
    t, q = drifting(motion)
    follower, out = follow(model, t, q)
    got = np.array([o.q_wxyz for o in out])
    np.testing.assert_allclose(np.linalg.norm(got, axis=1), 1.0, atol=1e-12)
    after = t >= 5.0
    err = rms(quat.geodesic_distance(got[after], q[after]))
    # The best fixed-period replay of the true cycle (period and phase offset searched).
    best = min(
        rms(quat.geodesic_distance(motion.q_at_phase(2 * np.pi * t[after] / p + off), q[after]))
        for p in np.linspace(1.6, 2.4, 41)
        for off in np.linspace(0.0, 2 * np.pi, 48, endpoint=False)
    )
    assert err <= 0.2 * best  # measured 0.077 (0.045 / 0.59 rad) for both methods
    assert follower.first_locked_s is not None and follower.first_locked_s < 10.0


def test_a_chirp_s_frequency_is_tracked() -> None:
    motion, model = fitted(RmpDmp, period=1.0)
    t = np.arange(40 * 200) / 200.0
    freq = 0.8 + 0.4 * t / 40.0  # 0.8 -> 1.2 Hz
    q = motion.q_at_phase(2 * np.pi * np.cumsum(freq) / 200.0 + 0.7)
    _, out = follow(model, t, q)
    got = np.array([o.frequency_hz for o in out])
    late = t > 10.0
    assert np.max(np.abs(got[late] - freq[late]) / freq[late]) < 0.01  # measured 0.0035
    err = quat.geodesic_distance(np.array([o.q_wxyz for o in out])[late], q[late])
    assert err.max() < 0.05


@pytest.mark.parametrize("cls", [RmpDmp, QpDmp])
def test_a_steady_rhythm_is_played_in_phase_and_ahead_with_lead(cls) -> None:
    motion, model = fitted(cls)
    t = np.arange(int(40 * RATE)) / RATE
    q = motion.q_at_phase(2 * np.pi * t / 2.0 + 2.0)  # the model's speed, another phase
    _, out = follow(model, t, q)
    late = t > 30.0
    got = np.array([o.q_wxyz for o in out])
    # Measured at 30-40 s: 3.6e-3 rad, phase within 2.7e-3 rad (the model's own cycle is 1.1e-3
    # rad from the motion, and its mismatch moves the match's phase by a few mrad along the cycle).
    assert quat.geodesic_distance(got[late], q[late]).max() < 5e-3
    phase = np.array([o.phase for o in out])[late]
    want = (2 * np.pi * t[late] / 2.0 + 2.0) % (2 * np.pi)
    assert np.max(np.abs(np.angle(np.exp(1j * (phase - want))))) < 5e-3
    _, ahead = follow(model, t, q, lead_s=0.3)
    got = np.array([o.q_wxyz for o in ahead])[late]
    future = motion.q_at_phase(2 * np.pi * (t[late] + 0.3) / 2.0 + 2.0)
    assert quat.geodesic_distance(got, future).max() < 5e-3


def test_a_pose_model_follows_with_its_positions() -> None:
    motion = synthetic.wiping(period_s=2.0)
    t = np.arange(400) / 200.0
    p = np.column_stack(
        [0.1 * np.sin(np.pi * t), 0.05 * np.cos(np.pi * t), 0.02 * np.sin(2 * np.pi * t)]
    )
    model = RmpDmp().fit((t, motion.q_wxyz(t), p), period=2.0)
    tt = np.arange(int(40 * RATE)) / RATE
    _, out = follow(model, tt, motion.q_at_phase(2 * np.pi * tt / 2.0 + 1.0))
    late = tt > 30.0
    got = np.array([o.p_xyz for o in out])[late]
    s = tt[late] + 1.0 / np.pi  # the input's phase offset of 1 rad, in seconds of this cycle
    want = np.column_stack(
        [0.1 * np.sin(np.pi * s), 0.05 * np.cos(np.pi * s), 0.02 * np.sin(2 * np.pi * s)]
    )
    assert np.abs(got - want).max() < 2e-3


def test_a_long_gap_is_bridged_and_bad_rows_leave_the_follower_as_it_was() -> None:
    motion, model = fitted(RmpDmp)
    follower = Follower(model)
    t = np.arange(1000) / RATE
    for a, b in zip(t, motion.q_wxyz(t), strict=True):
        follower.step(a, b)
    out = follower.step(1000.0, motion.q_wxyz(np.array([1000.0]))[0])  # a 990 s gap
    assert abs(np.linalg.norm(out.q_wxyz) - 1.0) < 1e-12 and np.all(np.isfinite(out.omega))
    assert not out.locked and out.frequency_hz == 0.0  # no input for half a period: at rest
    good = motion.q_wxyz(np.array([1000.01]))[0]
    for t_bad, q_bad, message in [
        (1000.0, good, "expected a time after the previous row"),
        (float("nan"), good, "expected a finite time"),
        (float("inf"), good, "expected a finite time"),
        ("soon", good, "expected a time in seconds"),
        (1e300, good, "a bad time stamp"),
        (1000.01, [1.0, 0.0, 0.0], "expected 4 numbers"),
        (1000.01, [np.nan, 0.0, 0.0, 0.0], "expected a unit quaternion"),
        (1000.01, [0.0, 0.0, 0.0, 0.0], "expected a unit quaternion"),
        (1000.01, [2.0, 0.0, 0.0, 0.0], "expected a unit quaternion"),
        (1000.01, "wxyz", "expected 4 numbers"),
    ]:
        with pytest.raises(InputError, match=message):
            follower.step(t_bad, q_bad)
    after = follower.step(1000.01, good)  # none of the refused rows changed anything
    assert after.t_s == 1000.01 and follower.rows == 1002
    with pytest.raises(InputError, match="lead"):
        Follower(model, lead_s=5.0)
    for bad in (0, 10, 1.5, True, 10**9):
        with pytest.raises(InputError, match="cycle_samples"):
            Follower(model, cycle_samples=bad)
    with pytest.raises(InputError, match="on_stop"):
        Follower(model, on_stop="stop")


def test_an_input_too_slow_for_the_model_is_refused() -> None:
    motion, model = fitted(RmpDmp)  # a 2 s cycle
    follower = Follower(model)
    t = np.arange(40) * 0.7  # under 3 rows a period
    with pytest.raises(InputError, match=r"rows 0.7 s apart .* too slow"):
        for a, b in zip(t, motion.q_wxyz(t), strict=True):
            follower.step(a, b)
    assert follower.rows == 16 and not follower.locked


def test_the_sign_of_the_input_does_not_matter() -> None:
    motion, model = fitted(QpDmp)
    t, q = drifting(motion, seconds=20.0)
    flips = np.where(np.random.default_rng(1).random(len(q)) < 0.3, -1.0, 1.0)
    _, a = follow(model, t, q)
    _, b = follow(model, t, q * flips[:, None])
    np.testing.assert_allclose([o.q_wxyz for o in a], [o.q_wxyz for o in b], atol=1e-12)


@pytest.mark.parametrize("method", ["rmp", "qp"])
def test_online_learning_from_a_clean_rhythm(method: str) -> None:
    from pdmp_cli.core.online.learn import OnlineLearner

    motion = synthetic.wiping(period_s=2.0)
    t = np.arange(2000) / RATE  # 10 cycles
    q = motion.q_wxyz(t)
    learner = OnlineLearner(1.8, method)  # started 10 % off the true period
    out = np.array([learner.step(a, b).q_wxyz for a, b in zip(t, q, strict=True)])
    np.testing.assert_allclose(np.linalg.norm(out, axis=1), 1.0, atol=1e-12)
    last3 = t >= 14.0
    # Measured 0.0154 (RMP) rad RMS over the last 3 cycles (issue: must 0.02, goal 0.005).
    assert rms(quat.geodesic_distance(out[last3], q[last3])) < 0.02
    model = learner.model()
    assert model.period_ == pytest.approx(2.0, rel=0.01)
    cycle = model.rollout(cycles=1, rate=RATE).q_wxyz
    # Its cycle is the demonstrated one at some phase offset.
    truth = motion.q_wxyz(np.arange(200) / RATE)
    best = min(quat.geodesic_distance(np.roll(cycle, s, axis=0), truth).max() for s in range(200))
    assert best < 0.05


@pytest.mark.kernels
@pytest.mark.parametrize("kind", ["rmp", "qp", "pose"])
def test_the_compiled_follower_equals_the_reference(kind: str, monkeypatch) -> None:
    from pdmp_cli.core import native

    if native.kernels() is None:
        pytest.fail("the compiled kernels are not built (pip install -e .)")
    motion = synthetic.wiping(period_s=2.0)
    t0 = np.arange(400) / 200.0
    if kind == "pose":
        p = np.column_stack([0.1 * np.sin(np.pi * t0), 0.05 * np.cos(np.pi * t0), 0 * t0])
        model = RmpDmp().fit((t0, motion.q_wxyz(t0), p), period=2.0)
    else:
        model = (RmpDmp if kind == "rmp" else QpDmp)().fit((t0, motion.q_wxyz(t0)), period=2.0)
    t, q = drifting(motion, seconds=20.0)
    _, fast = follow(model, t, q)
    monkeypatch.setattr(native, "kernels", lambda: None)
    _, slow = follow(model, t, q)
    for a, b in zip(fast, slow, strict=True):
        np.testing.assert_allclose(a.q_wxyz, b.q_wxyz, atol=1e-11)
        np.testing.assert_allclose(a.omega, b.omega, atol=1e-9)
        assert abs(a.phase - b.phase) < 1e-11 or abs(abs(a.phase - b.phase) - 2 * np.pi) < 1e-11
        if kind == "pose":
            np.testing.assert_allclose(a.p_xyz, b.p_xyz, atol=1e-12)


@pytest.mark.parametrize("rate", [100.0, 1000.0, 5000.0])
def test_online_learning_is_the_same_at_any_fast_input_rate(rate: float) -> None:
    """Forgetting and the oscillator's input are properties of time: the same rhythm sampled 50x
    faster is learned as well (at 1-5 kHz the oscillator had collapsed to its 1/4 clamp)."""
    from pdmp_cli.core.online.learn import OnlineLearner

    motion = synthetic.wiping(period_s=2.0)
    t = np.arange(int(20 * rate)) / rate
    q = motion.q_wxyz(t)
    learner = OnlineLearner(1.8, "rmp")
    out = np.array([learner.step(a, b).q_wxyz for a, b in zip(t, q, strict=True)])
    last3 = t >= 14.0
    # Measured 0.0172 (100 Hz), 0.0206 (1 kHz), 0.0206 (5 kHz); period within 0.25 %.
    assert rms(quat.geodesic_distance(out[last3], q[last3])) < 0.025
    assert learner.learned_period_s == pytest.approx(2.0, rel=0.005)


def test_online_learning_that_diverges_stops_instead_of_writing_it() -> None:
    from pdmp_cli.core.online.learn import OnlineLearner

    motion = synthetic.wiping(period_s=2.0)
    t = np.arange(2000) / RATE
    learner = OnlineLearner(1.8, "rmp", eta=1e4)  # a learning rate far past the stable one
    written = []
    with pytest.raises(InputError, match="the learning diverged"):
        for a, b in zip(t, motion.q_wxyz(t), strict=True):
            written.append(learner.step(a, b))
    assert written and all(np.all(np.isfinite(s.q_wxyz)) for s in written)
    assert max(float(np.linalg.norm(s.omega)) for s in written) <= 1e3


@pytest.mark.parametrize("rate", [2.0, 7.0, 12.0])
def test_online_learning_refuses_rows_too_sparse_for_a_cycle(rate: float) -> None:
    """Below 32 rows a period the recursive weights run away (19 to 24 rows a cycle diverged
    on a 3-axis rhythm, with or without a given period): refused on the first 16 steps."""
    from pdmp_cli.core.online.learn import OnlineLearner

    motion = synthetic.wiping(period_s=2.0)
    t = np.arange(int(20 * rate)) / rate
    learner = OnlineLearner(2.0, "rmp")
    with pytest.raises(InputError, match="needs at least 32"):
        for a, b in zip(t, motion.q_wxyz(t), strict=True):
            learner.step(a, b)
    assert learner.rows == 16  # judged on the first 16 steps


@pytest.mark.parametrize("rate", [25.0, 100.0, 1000.0])
def test_a_period_found_first_runs_the_learner_from_it(rate: float) -> None:
    from pdmp_cli.core.online.learn import OnlineLearner
    from pdmp_cli.core.online.period_first import FIND_SECONDS, PeriodFirstLearner

    motion = synthetic.wiping(period_s=1.6)
    t = np.arange(int(20 * rate)) / rate
    q = motion.q_wxyz(t)
    found = []
    late = PeriodFirstLearner("rmp", on_found=lambda est, rows: found.append((est, rows)))
    assert late.learned_period_s == FIND_SECONDS  # no gap is a gap while it looks
    out = [s for a, b in zip(t, q, strict=True) for s in late.step(a, b)]
    assert len(out) == len(t) and len(found) == 1
    est, held = found[0]
    assert est.period_s == pytest.approx(1.6, rel=1e-4) and 3.0 <= est.cycles <= 4.5
    assert 3 * 1.6 * rate < held <= 6 * 1.6 * rate  # found within six cycles
    direct = OnlineLearner(est.period_s, "rmp")
    for a, b, s in zip(t, q, out, strict=True):
        np.testing.assert_array_equal(direct.step(a, b).q_wxyz, s.q_wxyz)
    assert late.learned_period_s == direct.learned_period_s


def _input_top_speed(motion) -> float:
    t = np.arange(4000) / 1000.0
    return float(np.linalg.norm(quat.angular_velocity(t, motion.q_wxyz(t)), axis=1).max())


@pytest.mark.parametrize("rate", [20.0, 100.0, 1000.0])
@pytest.mark.parametrize("gap", [0.0, 0.7, 5.0, 60.0])
def test_online_learning_output_stays_within_the_rhythm_speed(rate: float, gap: float) -> None:
    """While the weights are still being written (the first cycles, after a gap) the output
    moves no faster than the input's rhythm, and its omega is its own motion (measured before the
    speed bound: 24 rad/s at 200 Hz, 456 at 10 Hz, 1000 after a 5 s gap, on a 3.1 rad/s cycle)."""
    from pdmp_cli.core.online.learn import OnlineLearner

    motion = synthetic.wiping(period_s=2.0)
    t = np.arange(int(16 * rate)) / rate
    t = np.where(t > 8.0, t + gap, t)
    learner = OnlineLearner(1.8, "rmp")
    out = [learner.step(a, b) for a, b in zip(t, motion.q_wxyz(t), strict=True)]
    q = np.array([o.q_wxyz for o in out])
    omega = np.array([o.omega for o in out])
    top = _input_top_speed(motion)
    assert np.linalg.norm(omega, axis=1).max() <= 1.5 * top
    # omega is the step's own: each row's q is the last one's turned by omega over the step.
    dt = np.diff(t)
    turned = quat.multiply(quat.exp(0.5 * dt[:, None] * omega[1:]), q[:-1])
    assert quat.geodesic_distance(turned, q[1:]).max() < 1e-9


def test_a_model_of_no_motion_is_not_learned_and_not_followed() -> None:
    from pdmp_cli.core.online.learn import OnlineLearner

    learner = OnlineLearner(2.0, "rmp")
    for i in range(300):
        learner.step(i / 100.0, np.array([1.0, 0.0, 0.0, 0.0]))
    with pytest.raises(InputError, match="the input did not move"):
        learner.model()
    _, model = fitted(RmpDmp)
    model.weights_ = np.zeros_like(model.weights_)
    model.q0_ = model._frame_reference().copy()  # at rest on its centre: a cycle of one point
    model.velocity0_ = np.zeros(3)
    with pytest.raises(InputError, match="its cycle does not move"):
        Follower(model)


def _three_axis(t: np.ndarray, period: float = 1.0) -> np.ndarray:
    """A rhythm on three axes with a second harmonic (rotation vector of 0.4 rad at most)."""
    ph = 2.0 * np.pi * t / period
    r = 0.4 * np.stack([np.sin(ph), 0.5 * np.sin(2 * ph + 0.3), 0.3 * np.cos(ph)], axis=1)
    return quat.exp(0.5 * r)


def test_online_learning_waits_while_the_input_is_still() -> None:
    """A stream that ends still: the oscillator's frequency had drifted (1.09 s on a 1 s
    rhythm) and the error of the still rows refused the model; the learning now waits."""
    from pdmp_cli.core.online.learn import OnlineLearner

    t = np.arange(2050) / RATE
    q = _three_axis(t)
    q[2000:] = q[2000]
    learner = OnlineLearner(1.0, "rmp")
    for a, b in zip(t, q, strict=True):
        learner.step(a, b)
    assert learner.learned_period_s == pytest.approx(1.0, rel=0.002)
    assert learner.recent_error_rad < 0.01  # judged on the rhythm, not on the stop


def test_a_glitched_row_does_not_lift_the_output_speed() -> None:
    """One row in 97 replaced by another orientation: the output's bound followed the
    glitches' finite-difference speed (195 rad/s on a 7 rad/s rhythm)."""
    from pdmp_cli.core.online.learn import OnlineLearner

    t = np.arange(6000) / RATE
    q = _three_axis(t)
    q[1500::97] = [0.0, 1.0, 0.0, 0.0]
    learner = OnlineLearner(1.0, "rmp")
    top = max(float(np.linalg.norm(learner.step(a, b).omega)) for a, b in zip(t, q, strict=True))
    clean = float(
        np.linalg.norm(quat.angular_velocity(t[:200], _three_axis(t[:200])), axis=1).max()
    )
    assert top <= 1.5 * clean


def test_a_period_is_found_after_a_noisy_head() -> None:
    """10 s of noise, then the rhythm: the whole held record has no clear period, its steady
    part does (it ended before a period was found)."""
    from pdmp_cli.core.online.period_first import PeriodFirstLearner

    t = np.arange(4000) / RATE
    q = _three_axis(t)
    noise = np.random.default_rng(0).normal(scale=0.3, size=(1000, 3))
    q[:1000] = quat.exp(0.5 * noise)
    found = []
    late = PeriodFirstLearner("rmp", on_found=lambda est, rows: found.append(est))
    out = [s for a, b in zip(t, q, strict=True) for s in late.step(a, b)]
    assert len(out) == len(t) and found and found[0].period_s == pytest.approx(1.0, rel=1e-3)
