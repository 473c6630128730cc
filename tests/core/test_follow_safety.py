"""What a controller acts on: follow's output is continuous, bounded and honest whatever arrives.

Each input has a known truth (a synthetic motion, or none to match); the measures are the issue's:
speed within 1.5x the model's largest at the highest frequency followed (4x), q and omega agreeing
(omega within 5 % of q's finite difference), ``locked`` only when true, start-up, stop, cold start.
"""

from __future__ import annotations

import numpy as np
import pytest

from pdmp_cli import synthetic
from pdmp_cli.core.methods.qp import QpDmp
from pdmp_cli.core.methods.rmp import RmpDmp
from pdmp_cli.core.online.follow import Follower
from pdmp_cli.core.online.tuning import FREQUENCY_RANGE
from pdmp_cli.core.rotations import quaternion as quat

RATE = 100.0
PERIOD = 2.0
MOTION = synthetic.wiping(period_s=PERIOD)


def _model(cls):
    t = np.arange(400) / 200.0
    return cls().fit((t, MOTION.q_wxyz(t)), period=PERIOD)


MODELS = {"rmp": _model(RmpDmp), "qp": _model(QpDmp)}


def follow(model, t: np.ndarray, q: np.ndarray, **kwargs):
    follower = Follower(model, **kwargs)
    out = [follower.step(a, b) for a, b in zip(t.tolist(), q, strict=True)]
    return (
        follower,
        np.array([o.q_wxyz for o in out]),
        np.array([o.omega for o in out]),
        np.array([o.frequency_hz for o in out]),
        np.array([o.locked for o in out]),
        np.array([o.phase for o in out]),
    )


def assert_continuous(follower, t, q_out, w_out) -> None:
    """Unit norm, finite, the speed bound, and omega agreeing with q on every row at most a
    hundredth of a period long: the rotation from one row to the next, over the time between
    them (world frame), within 5 % of the speed of the omega the two rows report (their mean, give
    or take half the change between them: the rate may change within a row)."""
    assert np.all(np.isfinite(q_out)) and np.all(np.isfinite(w_out))
    np.testing.assert_allclose(np.linalg.norm(q_out, axis=1), 1.0, atol=1e-12)
    speed = np.linalg.norm(w_out, axis=1)
    assert speed.max() <= 1.5 * FREQUENCY_RANGE[1] * follower.max_speed
    dt = np.diff(t)
    turn = 2.0 * quat.log(quat.multiply(q_out[1:], quat.conjugate(q_out[:-1]))) / dt[:, None]
    mean = 0.5 * (w_out[1:] + w_out[:-1])
    change = np.linalg.norm(w_out[1:] - w_out[:-1], axis=1)
    floor = 0.01 * follower.max_speed  # at rest: an absolute floor
    allowed = 0.05 * np.maximum(np.maximum(speed[1:], speed[:-1]), floor) + 0.5 * change
    near = dt <= PERIOD / 100.0
    assert np.all(np.linalg.norm(turn - mean, axis=1)[near] <= allowed[near])


@pytest.mark.parametrize("method", ["rmp", "qp"])
@pytest.mark.parametrize("start", [0.0, 1.0, 2.5, 4.0, 5.5])
def test_the_model_s_own_cycle_is_followed_from_any_phase(method: str, start: float) -> None:
    model = MODELS[method]
    t = np.arange(int(12 * RATE)) / RATE
    q = MOTION.q_at_phase(2 * np.pi * t / PERIOD + start)
    follower, q_out, w_out, freq, locked, _ = follow(model, t, q)
    err = quat.geodesic_distance(q_out, q)
    assert err[0] < 1e-9  # the first row is the input
    # From the second cycle on (measured 1.1-1.5e-3 rad: the model's own fit error).
    assert err[t >= PERIOD].max() < 0.01
    assert np.max(np.abs(freq[t >= PERIOD] * PERIOD - 1.0)) < 0.01  # measured 0.4 %
    assert locked[t >= 2 * PERIOD].all() and follower.first_locked_s < 1.8 * PERIOD  # 1.75
    steps_out = quat.geodesic_distance(q_out[1:], q_out[:-1]).max()
    steps_in = quat.geodesic_distance(q[1:], q[:-1]).max()
    assert steps_out <= 1.2 * steps_in  # measured 1.00
    assert_continuous(follower, t, q_out, w_out)


@pytest.mark.parametrize("method", ["rmp", "qp"])
@pytest.mark.parametrize("speed", [0.5, 2.0])
def test_a_rhythm_at_half_or_twice_the_model_s_is_caught_from_cold(method, speed) -> None:
    t = np.arange(int(30 * RATE)) / RATE
    true = 2 * np.pi * speed * t / PERIOD + 1.0
    follower, q_out, w_out, freq, locked, phase = follow(MODELS[method], t, MOTION.q_at_phase(true))
    off = np.abs(freq * PERIOD / speed - 1.0) > 0.02
    settled = t[np.flatnonzero(off)[-1] + 1] * speed / PERIOD  # cycles until within 2 % for good
    assert settled < 2.0  # measured 1.75 (0.5x) and 1.74 (2x); the issue asks 3
    late = t > 20.0
    phase_error = np.angle(np.exp(1j * (phase - true)))[late]
    assert np.sqrt(np.mean(phase_error**2)) / (2 * np.pi) < 0.01  # RMS in % of the cycle
    assert locked[late].all()
    assert_continuous(follower, t, q_out, w_out)


@pytest.mark.parametrize("on_stop", ["hold", "continue"])
def test_when_the_rhythm_stops_the_output_comes_to_rest_and_the_lock_drops(on_stop) -> None:
    t = np.arange(int(40 * RATE)) / RATE
    # Moves until 15 s, still until 22 s, moves on from where it stopped.
    clock = np.where(t < 15.0, t, np.where(t < 22.0, 15.0, t - 7.0))
    q = MOTION.q_at_phase(2 * np.pi * clock / PERIOD + 1.0)
    follower, q_out, w_out, freq, locked, _ = follow(MODELS["rmp"], t, q, on_stop=on_stop)
    speed = np.linalg.norm(w_out, axis=1)
    still = (t > 15.0) & (t < 22.0)
    unlocked = t[still][np.argmax(~locked[still])]
    assert (unlocked - 15.0) / PERIOD <= 1.0  # measured 0.17 cycles
    assert not locked[still & (t > 15.0 + PERIOD)].any()
    if on_stop == "hold":
        moving = t[still][speed[still] > 1e-9]
        assert (moving.max() - 15.0) / PERIOD <= 1.0  # at rest after 0.80 cycles
        assert freq[still & (t > 17.0)].max() == 0.0
    else:
        assert speed[still & (t > 17.0)].min() > 0.1 * follower.max_speed  # keeps the rhythm
    err = quat.geodesic_distance(q_out, q)
    assert err[t > 22.0 + 2 * PERIOD].max() < 0.01 and locked[-1]  # re-acquired
    assert_continuous(follower, t, q_out, w_out)


NOT_A_MATCH = {
    "constant": lambda t, rng: np.tile(MOTION.q_wxyz(np.array([0.3])), (len(t), 1)),
    "noise": lambda t, rng: quat.normalize(rng.normal(size=(len(t), 4))),
    "jitter": lambda t, rng: quat.multiply(
        quat.exp(rng.normal(scale=0.05, size=(len(t), 3))),
        np.tile(MOTION.q_wxyz(np.array([0.3])), (len(t), 1)),
    ),
    "reversed": lambda t, rng: MOTION.q_at_phase(-2 * np.pi * t / PERIOD),
    "another motion": lambda t, rng: synthetic.shaking(period_s=PERIOD).q_wxyz(t),
}


@pytest.mark.parametrize("case", sorted(NOT_A_MATCH))
def test_an_input_that_is_not_the_model_s_rhythm_is_never_locked(case: str) -> None:
    t = np.arange(int(30 * RATE)) / RATE
    q = NOT_A_MATCH[case](t, np.random.default_rng(7))
    follower, q_out, w_out, _, locked, _ = follow(MODELS["qp"], t, q)
    assert not locked.any() and follower.first_locked_s is None
    assert_continuous(follower, t, q_out, w_out)


def test_too_few_samples_a_cycle_are_never_locked() -> None:
    # 5 rows a model period (followable), but a 2x rhythm gives 2.5 rows a cycle.
    t = np.arange(0.0, 60.0, 0.4)
    q = MOTION.q_at_phase(2 * np.pi * 2.0 * t / PERIOD)
    _follower, q_out, _, _, locked, _ = follow(MODELS["rmp"], t, q)
    assert not locked.any()
    assert np.all(np.isfinite(q_out))


def test_gaps_and_bursts_keep_the_output_continuous() -> None:
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.choice([0.005, 0.01, 0.02], size=3000))
    t[1500:] += 3.0  # a 3 s gap
    q = MOTION.q_at_phase(2 * np.pi * t / PERIOD + 0.4)
    follower, q_out, w_out, _, locked, _ = follow(MODELS["qp"], t, q)
    assert_continuous(follower, t, q_out, w_out)
    assert locked[-1] and quat.geodesic_distance(q_out[-200:], q[-200:]).max() < 0.01
