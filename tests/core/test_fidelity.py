"""Acceptance: fit a known periodic orientation, reproduce it from a perturbed start."""

from __future__ import annotations

import numpy as np
import pytest

from pdmp_cli import synthetic
from pdmp_cli.core.errors import InputError, NotFittedError
from pdmp_cli.core.methods.qp import QpDmp
from pdmp_cli.core.methods.rmp import RmpDmp
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.core.trajectory import trajectory_from_samples
from tests.conftest import REPO, rotate_by

BASES = {
    "near-identity": quat.exp(np.array([0.05, -0.02, 0.01])),
    "generic": quat.exp(np.array([0.4, -0.9, 0.3])),
    "w=0 (pi from identity)": np.array([0.0, 1.0, 0.0, 0.0]),
    "near pi, w<0": quat.normalize(np.array([-0.01, 0.6, -0.5, 0.62])),
}
METHODS = {"rmp": RmpDmp, "qp": QpDmp}


def one_cycle(motion: synthetic.PeriodicMotion, samples: int):
    t = np.arange(samples) * motion.period_s / samples
    return t, motion.q_wxyz(t)


def last_cycle_error(model, motion, samples, start, cycles=5):
    dt = motion.period_s / samples
    roll = model.rollout(n_samples=cycles * samples, dt=dt, start=start)
    err = quat.geodesic_distance(roll.q_wxyz, motion.q_wxyz(roll.t_s))
    return roll, float(err[-samples:].max())


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("base", BASES)
@pytest.mark.parametrize("samples", [200, 1000])
def test_one_cycle_reproduction_from_perturbed_start(method: str, base: str, samples: int) -> None:
    motion = synthetic.wiping(BASES[base], period_s=2.0)
    t, q = one_cycle(motion, samples)
    model = METHODS[method]().fit(trajectory_from_samples(t, q))
    start = rotate_by(q[0], 0.3, seed=samples)
    assert quat.geodesic_distance(start, q[0]) == pytest.approx(0.3)
    roll, err = last_cycle_error(model, motion, samples, start)
    assert err <= 1e-4  # the bar is 3e-3 rad, its goal 1e-4
    assert np.max(np.abs(np.linalg.norm(roll.q_wxyz, axis=1) - 1.0)) <= 1e-9
    np.testing.assert_array_almost_equal(roll.q_wxyz[0], start, decimal=14)
    # The start really was off the cycle: the first cycle's error is large.
    first = quat.geodesic_distance(roll.q_wxyz[:samples], motion.q_wxyz(roll.t_s[:samples]))
    assert first[0] == pytest.approx(0.3, abs=1e-9)
    assert model.fit_report_.max_error_rad <= 1e-4


@pytest.mark.parametrize("method", METHODS)
def test_shaking_motion_with_sharper_turns(method: str) -> None:
    motion = synthetic.shaking(period_s=0.8)
    t, q = one_cycle(motion, 400)
    model = METHODS[method](n_basis=80).fit(trajectory_from_samples(t, q))
    _, err = last_cycle_error(model, motion, 400, rotate_by(q[0], 0.3))
    assert err <= 1e-4


@pytest.mark.parametrize("method", METHODS)
def test_noisy_multi_cycle_demo_with_sign_flips(method: str) -> None:
    rng = np.random.default_rng(7)
    motion = synthetic.wiping(BASES["generic"], period_s=1.5)
    t = np.arange(8 * 300) * motion.period_s / 300
    noise = quat.exp(rng.normal(scale=0.004 / 2, size=(len(t), 3)))  # 0.004 rad per axis
    q = quat.multiply(noise, motion.q_wxyz(t))
    q *= np.where(rng.random(len(t)) < 0.2, -1.0, 1.0)[:, None]
    traj = trajectory_from_samples(t, q)
    assert any("flipped" in n for n in traj.notes)
    model = METHODS[method]().fit(traj, period=motion.period_s)
    _, err = last_cycle_error(model, motion, 300, rotate_by(q[0], 0.3))
    assert err <= 1e-2
    # Averaging 8 cycles beats the per-sample noise.
    assert err < float(np.max(quat.geodesic_distance(noise, quat.IDENTITY)))


@pytest.mark.parametrize("method", METHODS)
def test_jittered_timestamps_are_fitted_at_their_own_times(method: str) -> None:
    """Real IMUs jitter: each sample is fitted at the phase of its own stamp (the period found
    on a uniform copy), so +-30 % jitter costs nothing against uniform stamps (slerp to a
    uniform grid had left 1.7e-4 rad where uniform stamps give 1.4e-5)."""
    rng = np.random.default_rng(3)
    motion = synthetic.wiping(BASES["generic"], period_s=2.0)
    samples = 400
    dt = motion.period_s / samples
    uniform = np.arange(3 * samples) * dt
    t = uniform + rng.uniform(-0.3, 0.3, len(uniform)) * dt
    t[0] = 0.0
    start = rotate_by(motion.q_wxyz(t[:1])[0], 0.3)
    errs = []
    for stamps in (uniform, t):
        model = METHODS[method]().fit(trajectory_from_samples(stamps, motion.q_wxyz(stamps)))
        errs.append(last_cycle_error(model, motion, samples, start)[1])
        assert not model.fit_report_.resampled
        assert model.fit_report_.max_error_rad < 1e-4  # its own samples, not a slerp of them
    assert any("at its own time" in n for n in model.fit_report_.notes)
    assert model.period_ == pytest.approx(motion.period_s, rel=1e-4)
    assert errs[1] <= 1.5 * errs[0] + 1e-6


@pytest.mark.parametrize("method", METHODS)
def test_default_integrator_beats_explicit_euler(method: str) -> None:
    motion = synthetic.wiping(BASES["generic"])
    t, q = one_cycle(motion, 1000)
    traj = trajectory_from_samples(t, q)
    start = rotate_by(q[0], 0.3)
    errs = {}
    for integrator in (None, "euler"):
        model = METHODS[method](integrator=integrator, substeps=1).fit(traj)
        errs[integrator] = last_cycle_error(model, motion, 1000, start)[1]
    # docs/equations.md: explicit Euler at the demo's step is ~9e-4 rad.
    assert 3e-4 < errs["euler"] < 3e-3
    assert errs[None] < errs["euler"] / 20


def test_global_least_squares_beats_lwr() -> None:
    motion = synthetic.wiping(BASES["generic"])
    t, q = one_cycle(motion, 1000)
    traj = trajectory_from_samples(t, q)
    start = rotate_by(q[0], 0.3)
    lstsq = last_cycle_error(RmpDmp().fit(traj), motion, 1000, start)[1]
    lwr = last_cycle_error(RmpDmp(regression="lwr").fit(traj), motion, 1000, start)[1]
    assert lwr > 10 * lstsq
    ridge = last_cycle_error(RmpDmp(ridge=1e-6).fit(traj), motion, 1000, start)[1]
    assert ridge < 1e-3


def test_first_sample_centre_also_reproduces() -> None:
    motion = synthetic.wiping(BASES["generic"])
    t, q = one_cycle(motion, 500)
    model = RmpDmp(centre="first").fit(trajectory_from_samples(t, q))
    np.testing.assert_allclose(model.mu_, q[0])
    assert last_cycle_error(model, motion, 500, rotate_by(q[0], 0.3))[1] <= 1e-4


@pytest.mark.parametrize("goal", ["identity", "given"])
def test_qp_goal_choices_reproduce(goal) -> None:
    motion = synthetic.wiping(BASES["generic"])
    t, q = one_cycle(motion, 500)
    if goal == "given":
        goal = rotate_by(BASES["generic"], 2.0, seed=5).tolist()  # 2 rad from the movement
    model = QpDmp(goal=goal).fit(trajectory_from_samples(t, q))
    assert last_cycle_error(model, motion, 500, rotate_by(q[0], 0.3))[1] <= 1e-4


def test_qp_goal_too_far_from_the_movement_is_refused() -> None:
    motion = synthetic.wiping(BASES["generic"])
    t, q = one_cycle(motion, 500)
    far = rotate_by(BASES["generic"], 3.0, seed=5).tolist()
    with pytest.raises(InputError, match="within 169 deg"):
        QpDmp(goal=far).fit(trajectory_from_samples(t, q))


def test_output_rate_other_than_the_demo() -> None:
    motion = synthetic.wiping(BASES["generic"], period_s=2.0)
    t, q = one_cycle(motion, 400)
    for cls in METHODS.values():
        model = cls().fit(trajectory_from_samples(t, q))
        roll = model.rollout(n_samples=3 * 2000, dt=1.0 / 1000)
        err = quat.geodesic_distance(roll.q_wxyz, motion.q_wxyz(roll.t_s))
        assert err[-2000:].max() <= 1e-4


def test_angular_velocity_output_matches_truth() -> None:
    motion = synthetic.wiping(BASES["generic"], period_s=2.0)
    t, q = one_cycle(motion, 1000)
    for cls in METHODS.values():
        roll = cls().fit(trajectory_from_samples(t, q)).rollout(n_samples=2000, dt=0.002)
        fine = np.arange(0, 4.0, 1e-5)
        truth = quat.angular_velocity(fine, motion.q_wxyz(fine))[::200]
        np.testing.assert_allclose(roll.omega[1000:], truth[1000:], atol=2e-3)


def test_unfitted_model_refuses_rollout() -> None:
    with pytest.raises(NotFittedError, match="not fitted"):
        RmpDmp().rollout(n_samples=10, dt=0.01)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"alpha_z": -1.0}, "alpha_z"),
        ({"n_basis": 0}, "n_basis"),
        ({"h": 0.0}, r"h: expected a number in \(0, "),
        ({"ridge": -1.0}, "ridge"),
        ({"integrator": "rkmk4"}, "integrator"),
        ({"substeps": 0}, "substeps"),
        ({"amplitude": 0.0}, "amplitude"),
    ],
)
def test_bad_hyperparameters_are_refused(kwargs, match) -> None:
    t, q = one_cycle(synthetic.wiping(), 100)
    with pytest.raises(InputError, match=match):
        RmpDmp(**kwargs).fit(trajectory_from_samples(t, q))


def test_too_few_samples_per_cycle_is_refused() -> None:
    t, q = one_cycle(synthetic.wiping(), 100)
    with pytest.raises(InputError, match="16 samples per cycle"):
        RmpDmp().fit(trajectory_from_samples(t, q), period=0.1)


def test_open_demo_without_a_period_is_refused() -> None:
    motion = synthetic.wiping()
    t = np.arange(300) * motion.period_s / 400  # three quarters of a cycle
    with pytest.raises(InputError, match=r"no clear period.*nor closes"):
        RmpDmp().fit(trajectory_from_samples(t, motion.q_wxyz(t)))
    model = RmpDmp().fit(trajectory_from_samples(t, motion.q_wxyz(t)), period=motion.period_s)
    assert model.period_ == motion.period_s


def test_closed_demo_is_one_cycle_and_says_so() -> None:
    motion = synthetic.wiping()
    t, q = one_cycle(motion, 400)
    model = RmpDmp().fit(trajectory_from_samples(t, q))
    assert model.period_ == pytest.approx(2.0, rel=1e-12)
    assert model.fit_report_.period_source == "one-cycle"
    assert any("one closed cycle" in n for n in model.fit_report_.notes)


@pytest.mark.parametrize("method", METHODS)
def test_rls_learner_reproduces_a_multi_cycle_demo(method: str) -> None:
    motion = synthetic.wiping(BASES["generic"], period_s=1.5)
    t = np.arange(10 * 300) * motion.period_s / 300
    traj = trajectory_from_samples(t, motion.q_wxyz(t))
    start = rotate_by(motion.q_wxyz(t[:1])[0], 0.3)

    def error(**kw):
        model = METHODS[method](**kw).fit(traj, period=motion.period_s)
        return last_cycle_error(model, motion, 300, start)[1]

    batch = error(regression="lstsq")
    # Stationary data: without forgetting the recursive learner is the batch least squares.
    assert error(regression="rls", forgetting=1.0) <= 1.05 * batch + 1e-6
    # With the paper's lambda = 0.994 (a memory of ~170 samples) from each sample's own target.
    assert error(regression="rls", forgetting=0.994) < 1e-3


SWITCH_T = np.arange(8 * 200) / 200.0


def _switching_demo() -> tuple[np.ndarray, np.ndarray]:
    """A 1 s rotation about x whose amplitude switches from 0.3 to 0.6 rad halfway."""
    amp = np.where(SWITCH_T < 4.0, 0.3, 0.6)
    zeta = np.column_stack([amp * np.sin(2 * np.pi * SWITCH_T), 0 * SWITCH_T, 0 * SWITCH_T])
    return SWITCH_T, quat.exp(zeta / 2.0)


@pytest.mark.parametrize("method", METHODS)
def test_rls_forgets_an_amplitude_that_changed(method: str) -> None:
    t, q = _switching_demo()

    def replayed(**kw) -> float:
        model = METHODS[method](**kw).fit((t, q), period=1.0)
        out = model.rollout(cycles=3, rate=200.0)
        centre = quat.path_mean(q[len(q) // 2 :])
        return float(np.max(2 * np.linalg.norm(quat.log_mu(out.q_wxyz, centre), axis=1)))

    # The issue measured 0.450 (batch), 0.446 (lambda 0.994) and 0.446 (0.9): no forgetting.
    assert replayed(regression="lstsq") == pytest.approx(0.45, abs=0.01)
    assert replayed(regression="rls", forgetting=1.0) == pytest.approx(0.45, abs=0.01)
    assert replayed(regression="rls", forgetting=0.994) == pytest.approx(0.6, rel=0.05)  # 0.598


CRANK = r"crank turning full revolutions"
WOUND = r"turns 359 deg away from its centre along its path"


@pytest.mark.parametrize(
    ("turns", "period", "why"),
    [
        (4.0, 1.0, CRANK),
        (4.0, None, CRANK),
        (1.0, None, CRANK),
        (1.0, 1.0, CRANK),
        (2.5, None, CRANK),
        (3.0, 2.0, WOUND),  # a wrong period of two turns: each cycle meets -mu
    ],
    ids=[
        "4 turns, period given",
        "4 turns",
        "one turn",
        "one turn, period",
        "2.5 turns",
        "3 turns at 2T",
    ],
)
def test_full_revolutions_are_refused_unless_forced(
    turns: float, period: float | None, why: str
) -> None:
    # A crank: one-way rotation about a tilted axis (the quaternion cycle ends at -q), base far
    # from the identity; the period given, estimated (from the rotation matrices, in which a
    # crank repeats every turn), the record one turn, or a wrong period of two turns.
    t = np.arange(round(turns * 200)) / 200.0
    axis = np.array([0.2, -0.4, 0.9]) / np.linalg.norm([0.2, -0.4, 0.9])
    q = quat.multiply(quat.exp(np.pi * t[:, None] * axis), quat.exp(np.array([0.9, 0.4, -0.6])))
    traj = trajectory_from_samples(t, q)
    with pytest.raises(InputError, match=why + r".*; crop it, or force=True to fit anyway$"):
        RmpDmp().fit(traj, period=period)
    with pytest.raises(InputError, match=why):
        QpDmp().fit(traj, period=period)
    forced = RmpDmp().fit(traj, period=period, force=True)
    assert any(n.startswith("force=True: the demonstration") for n in forced.fit_report_.notes)


def _peer_synthetic(t: np.ndarray) -> np.ndarray:
    """The peer benchmark's large-amplitude cycle: two harmonics, 1.2 rad at most, period 1.3 s,
    about a mean 170 deg from the identity (``../shared/peer-bench/make_demos.py``)."""
    axis = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    mu = np.concatenate([[np.cos(np.radians(85.0))], np.sin(np.radians(85.0)) * axis])

    def zeta(tt: np.ndarray) -> np.ndarray:
        th = 2 * np.pi * tt / 1.3
        return np.stack(
            [
                0.50 * np.sin(th) + 0.10 * np.sin(2 * th + 0.7),
                0.30 * np.cos(th) + 0.15 * np.cos(2 * th),
                0.12 * np.sin(th + 0.4) + 0.12 * np.sin(2 * th - 0.3),
            ],
            -1,
        )

    scale = 0.6 / np.linalg.norm(zeta(np.linspace(0, 1.3, 20001)), axis=1).max()
    return quat.multiply(quat.exp(scale * zeta(np.asarray(t))), mu)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(
    ("demo", "cpp"),
    [("wiping", 4.73e-2), ("shaking", 3.47e-2), ("synthetic", 4.55e-2)],
)
def test_one_rls_pass_beats_the_cpp_library(method: str, demo: str, cpp: float) -> None:
    """N = 50, alpha_z = 48, lambda = 0.994, period given, a start 0.3 rad off, the
    last of 5 cycles against the true motion; ``cpp`` is the C++ library's incrementalLearn on
    the same demonstration (the peer benchmark, ../shared/peer-bench/results.md)."""
    import pdmp_cli as pdmp

    if demo == "synthetic":
        period = 1.3
        t = np.arange(2000) * period / 500
        data, truth = (t, _peer_synthetic(t)), _peer_synthetic
    else:
        period = {"wiping": 2.0, "shaking": 0.8}[demo]
        data = pdmp.read_trajectory(REPO / "sample_data" / f"{demo}.csv")
        truth = getattr(synthetic, demo)(period_s=period).q_wxyz
    model = pdmp.fit(
        data,
        method=method,
        period=period,
        regression="rls",
        forgetting=0.994,
        n_basis=50,
        alpha_z=48.0,
        beta_z=12.0,
    )
    start = quat.multiply(quat.exp(np.array([0.15, 0.0, 0.0])), model.q0_)
    out = model.rollout(cycles=5, rate=model.rate_hz_, start=start)
    last = out.t_s >= 4 * period - 1e-9
    error = quat.geodesic_distance(out.q_wxyz[last], truth(out.t_s[last])).max()
    # Measured (bench/rls.py): wiping 1.1e-5, shaking 3.2e-3, synthetic 3.3e-5 / 3.5e-5.
    assert error < 0.2 * cpp


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(("demo", "per_cycle", "order"), [("wiping", 300, 3), ("shaking", 200, 5)])
def test_harmonics_are_chosen_from_the_data(
    method: str, demo: str, per_cycle: int, order: int
) -> None:
    """With the fixed default order (25) the noise of an 8-cycle demo
    leaked into the cycle (2.0-2.2 mrad from the truth, bench/harmonics.py); generalised
    cross-validation picks the motion's own order (3 for wiping, 5 for shaking) and the
    reproduction comes within 2 mrad (measured 0.64 and 1.07). --harmonics still overrides."""
    rng = np.random.default_rng(7)
    motion = getattr(synthetic, demo)(BASES["generic"], period_s=1.0)
    t = np.arange(8 * per_cycle) * motion.period_s / per_cycle
    q = quat.multiply(quat.exp(rng.normal(scale=0.004 / 2, size=(len(t), 3))), motion.q_wxyz(t))
    traj = trajectory_from_samples(t, q)
    model = METHODS[method]().fit(traj, period=motion.period_s)
    assert model.fit_report_.harmonics == order
    assert any("chosen by generalised cross-validation" in n for n in model.fit_report_.notes)
    _, err = last_cycle_error(model, motion, per_cycle, rotate_by(q[0], 0.3))
    assert err <= 2e-3
    fixed = METHODS[method](harmonics=25).fit(traj, period=motion.period_s)
    assert fixed.fit_report_.harmonics == 25
    assert not any("cross-validation" in n for n in fixed.fit_report_.notes)
    _, err_fixed = last_cycle_error(fixed, motion, per_cycle, rotate_by(q[0], 0.3))
    assert err_fixed > 1.5 * err  # what the choice is for


def test_gcv_finds_the_order_of_a_noisy_series() -> None:
    from pdmp_cli.core.rhythm import fourier

    rng = np.random.default_rng(1)
    phi = np.linspace(0, 16 * np.pi, 4000, endpoint=False)
    clean = np.column_stack([np.sin(phi) + 0.3 * np.cos(4 * phi), 0.2 * np.sin(2 * phi)])
    gram, rhs, yy = fourier.normal_equations(phi, clean + rng.normal(0, 0.01, clean.shape), 20)
    order, gcv = fourier.select_harmonics(gram, rhs, yy, len(phi))
    assert order == 4 and len(gcv) == 20
    coef = fourier.fit_selected(gram, rhs, order)
    assert np.max(np.abs(fourier.evaluate(coef, phi) - clean)) < 5e-3
    # Noise-free: any order from 4 up reproduces the series; the one chosen does.
    gram, rhs, yy = fourier.normal_equations(phi, clean, 20)
    order, _ = fourier.select_harmonics(gram, rhs, yy, len(phi))
    assert order >= 4
    coef = fourier.fit_selected(gram, rhs, order)
    assert np.max(np.abs(fourier.evaluate(coef, phi) - clean)) < 1e-9


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(("alpha_z", "bound"), [(48.0, 1e-14), (3.0, 1e-10)])
def test_the_stored_phase_0_state_is_on_the_limit_cycle(
    method: str, alpha_z: float, bound: float
) -> None:
    """The fit rolls out two cycles, or three when the second did not start where the first
    did: with slow gains (alpha_z = 3 contracts by ~8e-5 a cycle) one settling cycle would
    leave the stored state ~1e-8 off its cycle. One more cycle from it returns to it."""
    motion = synthetic.wiping()
    t, q = one_cycle(motion, 400)
    model = METHODS[method](alpha_z=alpha_z).fit((t, q))
    roll = model.rollout(n_samples=401, dt=motion.period_s / 400)
    assert float(quat.geodesic_distance(roll.q_wxyz[-1], model.q0_)) < bound
    np.testing.assert_allclose(roll.velocity[-1], model.velocity0_, rtol=0, atol=10 * bound)


def test_bunched_stamps_weigh_the_time_they_cover() -> None:
    """Samples bunched at some phases (a sensor that bursts) pull an unweighted least-squares
    cycle toward those phases; weighed by the time each stands for, the fit is the one of
    evenly spread samples."""
    from pdmp_cli.core.dmp.demo import time_weights
    from pdmp_cli.core.rhythm import fourier

    even = np.arange(0.0, 8.0, 0.01)
    burst = np.arange(0.0, 8.0, 0.0025)
    t = np.unique(np.concatenate([even, burst[np.mod(burst, 2.0) < 0.5]]).round(9))
    phi = np.pi * t  # a 2 s cycle
    y = (np.sin(phi) + 0.3 * np.sin(5.0 * phi))[:, None]  # more than the one harmonic fitted

    def sine(weights):
        gram, rhs, _ = fourier.normal_equations(phi, y, 1, weights)
        return fourier.solve_normal(gram, rhs)[:, 0]

    gram, rhs, _ = fourier.normal_equations(
        np.pi * even, (np.sin(np.pi * even) + 0.3 * np.sin(5.0 * np.pi * even))[:, None], 1
    )
    spread = fourier.solve_normal(gram, rhs)[:, 0]
    # Measured: 4e-5 weighted, 0.024 unweighted.
    assert np.max(np.abs(sine(time_weights(t)) - spread)) < 1e-3
    assert np.max(np.abs(sine(None) - spread)) > 0.01  # what the weights are for


def test_a_gap_in_the_phases_is_not_left_to_the_harmonics() -> None:
    """A 1.7 Hz topic with a 9 s hole in its one 100 s cycle: fitted on its own stamps, 24
    harmonics swung through the hole (6.9 rad/s on a 1 rad/s motion, followed by steps of 3
    rad); such samples are resampled as before, so the cycle stays the motion's."""
    motion = synthetic.wiping(BASES["generic"], period_s=2.0)
    t = np.arange(200) * 0.01
    t = t[(t < 0.9) | (t > 1.25)]
    noise = quat.exp(np.random.default_rng(2).normal(scale=0.005, size=(len(t), 3)))
    q = quat.normalize(quat.multiply(noise, motion.q_wxyz(t)))
    # 24 harmonics, as cross-validation chose for the recording's rich cycle (on the samples
    # alone: 2e4 rad/s in the hole).
    model = METHODS["rmp"](harmonics=24).fit(trajectory_from_samples(t, q), period=2.0)
    assert any("resampled non-uniform timestamps" in n for n in model.fit_report_.notes)
    fine = np.arange(2000) * 0.001
    truth = float(np.linalg.norm(quat.angular_velocity(fine, motion.q_wxyz(fine)), axis=1).max())
    top = float(np.linalg.norm(model.rollout(cycles=1, rate=1000).omega, axis=1).max())
    assert top <= 1.5 * truth
