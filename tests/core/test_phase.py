"""Period estimation, the adaptive oscillator, and fitting on the oscillator's phase."""

from __future__ import annotations

import numpy as np
import pytest

from pdmp_cli import synthetic
from pdmp_cli.core.errors import InputError
from pdmp_cli.core.methods.qp import QpDmp
from pdmp_cli.core.methods.rmp import RmpDmp
from pdmp_cli.core.rhythm.phase import adaptive_oscillator, estimate_period
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.core.trajectory import resample_uniform, trajectory_from_samples

MOTIONS = {"wiping": synthetic.wiping(period_s=1.37), "shaking": synthetic.shaking(period_s=0.8)}


def record(motion, cycles=8.3, rate=200.0, noise=0.0, jitter=0.0, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(int(cycles * motion.period_s * rate)) / rate
    if jitter:
        t = t + rng.uniform(-jitter, jitter, len(t)) / rate
        t[0] = 0.0
    q = motion.q_wxyz(t)
    if noise:
        q = quat.multiply(quat.exp(rng.normal(scale=noise / 2, size=(len(t), 3))), q)
        q *= np.where(rng.random(len(t)) < 0.1, -1.0, 1.0)[:, None]
    return trajectory_from_samples(t, q)


@pytest.mark.parametrize("name", MOTIONS)
@pytest.mark.parametrize(
    ("noise", "jitter", "bar"), [(0.0, 0.0, 1e-3), (0.004, 0.0, 5e-3), (0.004, 0.3, 5e-3)]
)
def test_period_within_the_bars(name: str, noise: float, jitter: float, bar: float) -> None:
    motion = MOTIONS[name]
    traj = resample_uniform(record(motion, noise=noise, jitter=jitter))
    est = estimate_period(traj.t_s, traj.q_wxyz)
    assert abs(est.period_s / motion.period_s - 1) <= bar
    assert est.confidence > 0.9 and est.cycles == pytest.approx(8.3, rel=0.01)


def test_strong_second_harmonic_does_not_halve_the_period() -> None:
    coef = np.zeros((2, 3, 2))
    coef[0, 0] = [0.1, 0.0]  # weak fundamental on one axis (6 % of the power)
    coef[1, 1] = [0.4, 0.0]  # strong second harmonic on another
    motion = synthetic.PeriodicMotion(quat.exp(np.array([0.1, 0.2, 0.3])), coef, 1.0)
    traj = record(motion, cycles=6.2)
    est = estimate_period(traj.t_s, traj.q_wxyz)
    assert est.period_s == pytest.approx(1.0, rel=1e-3)


def test_no_clear_period_is_said() -> None:
    rng = np.random.default_rng(1)
    t = np.arange(4000) / 200.0
    walk = quat.exp(np.cumsum(rng.normal(scale=0.01, size=(4000, 3)), axis=0))  # a drone's drift
    with pytest.raises(InputError, match="no clear period"):
        estimate_period(t, walk)
    with pytest.raises(InputError, match=r"no clear period.*neither repeats.*nor closes"):
        RmpDmp().fit(trajectory_from_samples(t, walk))
    still = np.tile(quat.exp(np.array([0.1, 0.0, 0.0])), (400, 1))
    with pytest.raises(InputError, match="no motion"):
        RmpDmp().fit(trajectory_from_samples(t[:400], still))


@pytest.mark.parametrize("cls", [RmpDmp, QpDmp])
def test_fit_estimates_the_period_of_a_multi_cycle_demo(cls) -> None:
    motion = MOTIONS["wiping"]
    traj = record(motion, noise=0.004)
    model = cls().fit(traj)
    assert model.fit_report_.period_source == "estimated"
    assert model.fit_report_.period_confidence > 0.9
    assert model.period_ == pytest.approx(motion.period_s, rel=5e-3)
    roll = model.rollout(n_samples=4 * 274, dt=1 / 200)
    err = quat.geodesic_distance(roll.q_wxyz, motion.q_wxyz(roll.t_s))
    assert err[-274:].max() < 1e-2


def test_oscillator_tracks_a_chirp() -> None:
    t = np.arange(40 * 100) / 100.0
    f = 0.8 + 0.4 * t / 40.0
    phase = 2 * np.pi * np.cumsum(f) / 100.0
    u = np.sin(phase) + 0.3 * np.sin(2 * phase + 0.5)
    track = adaptive_oscillator(t, u, omega0=2 * np.pi * 1.0)
    rel = np.abs(track.frequency_hz - f) / f
    assert rel[t > 10].max() <= 0.03
    assert np.all(np.diff(track.phase) > 0)


def test_oscillator_started_far_off_locks_onto_a_harmonic() -> None:
    # docs/equations.md: why pdmp starts the oscillator from the spectral estimate.
    t = np.arange(60 * 100) / 100.0
    u = np.sin(2 * np.pi * 2.0 * t)
    far = adaptive_oscillator(t, u, omega0=2 * np.pi * 0.8)
    near = adaptive_oscillator(t, u, omega0=2 * np.pi * 1.9)
    assert abs(near.frequency_hz[-1] - 2.0) < 0.02
    assert abs(far.frequency_hz[-1] - 2.0) > 0.5


@pytest.mark.parametrize(
    ("kwargs", "match"), [({"k": 0.0}, "K"), ({"eta": -1.0}, "eta"), ({"m": -1}, "M")]
)
def test_oscillator_refuses_bad_parameters(kwargs, match) -> None:
    t = np.arange(100) / 100.0
    with pytest.raises(InputError, match=match):
        adaptive_oscillator(t, np.sin(t), 1.0, **kwargs)


def drifting_demo():
    """A wiping motion whose speed drifts from 0.8 to 1.2 cycles per second over 20 s."""
    motion = synthetic.wiping(period_s=1.0)
    t = np.arange(20 * 200) / 200.0
    cycles = 0.8 * t + 0.01 * t**2  # instantaneous frequency 0.8 + 0.02 t
    q = motion.q_wxyz(cycles * motion.period_s)
    return motion, t, q, cycles


@pytest.mark.parametrize("cls", [RmpDmp, QpDmp])
def test_oscillator_phase_fits_a_drifting_demo_better_than_any_fixed_period(cls) -> None:
    from pdmp_cli.core.rhythm.phase import phase_signal

    _, t, q, _ = drifting_demo()
    traj = trajectory_from_samples(t, q)
    signal = phase_signal(traj.q_wxyz)
    u = signal @ np.linalg.svd(signal, full_matrices=False)[2][0]
    est = estimate_period(traj.t_s, traj.q_wxyz)
    track = adaptive_oscillator(traj.t_s, u, 2 * np.pi / est.period_s)
    locked = cls().fit(traj, sample_phase=track.phase)
    fixed = min(
        (cls().fit(traj, period=p) for p in est.period_s * np.array([0.97, 1.0, 1.03])),
        key=lambda m: m.fit_report_.rms_error_rad,
    )
    assert locked.fit_report_.period_source == "oscillator"
    assert locked.fit_report_.rms_error_rad < 0.5 * fixed.fit_report_.rms_error_rad


class TestThePeriodRule:
    """resolve_period, the one rule of ``pdmp phase`` and ``pdmp fit`` (README: Period rule),
    with the estimator's answer fixed so each branch is exercised."""

    @staticmethod
    def closed_cycle():
        from pdmp_cli.core.trajectory import trajectory_from_samples

        motion = synthetic.wiping()
        t = np.arange(400) * motion.period_s / 400
        return trajectory_from_samples(t, motion.q_wxyz(t))

    def rule(self, monkeypatch, outcome):
        from pdmp_cli.core.rhythm import phase, steady

        def fake(t_s, q_wxyz, **_):
            if isinstance(outcome, Exception):
                raise outcome
            return outcome

        monkeypatch.setattr(phase, "estimate_period", fake)
        return steady.resolve_period(self.closed_cycle())

    def test_many_cycles_at_low_confidence_are_the_period_with_a_note(self, monkeypatch) -> None:
        from pdmp_cli.core.rhythm.phase import PeriodEstimate

        choice = self.rule(monkeypatch, PeriodEstimate(0.1, 0.62, 20.0))
        assert (choice.source, choice.period_s) == ("estimated", 0.1)
        assert "autocorrelation only 0.62" in " ".join(choice.notes)

    def test_a_clear_estimate_of_two_cycles_is_the_period(self, monkeypatch) -> None:
        from pdmp_cli.core.rhythm.phase import PeriodEstimate

        choice = self.rule(monkeypatch, PeriodEstimate(1.0, 0.95, 2.0))
        assert choice.source == "estimated" and len(choice.notes) == 1

    def test_an_unclear_two_cycle_reading_of_a_closed_demo_is_one_cycle(self, monkeypatch) -> None:
        from pdmp_cli.core.rhythm.phase import PeriodEstimate

        choice = self.rule(monkeypatch, PeriodEstimate(1.0, 0.6, 2.0))
        assert choice.source == "one-cycle"
        assert "pass period=1.0 to fit those" in choice.notes[1]

    def test_a_many_cycle_peak_below_the_floor_is_refused_never_one_cycle(
        self, monkeypatch
    ) -> None:
        from pdmp_cli.core.rhythm.phase import NoClearPeriod

        failure = NoClearPeriod("no clear period: autocorrelation 0.31", 0.1, 0.31, 20.0)
        with pytest.raises(
            InputError, match=r"0\.31.*peak of 20 cycles the record is not fitted as one cycle"
        ):
            self.rule(monkeypatch, failure)

    def test_no_multi_cycle_evidence_and_a_closed_demo_is_one_cycle(self, monkeypatch) -> None:
        from pdmp_cli.core.rhythm.phase import NoClearPeriod

        choice = self.rule(monkeypatch, NoClearPeriod("no clear period: too short"))
        assert choice.source == "one-cycle" and choice.period_s == pytest.approx(2.0)

    def test_messages_name_the_number_that_failed(self) -> None:
        from pdmp_cli.core.rhythm.phase import estimate_period

        rng = np.random.default_rng(0)
        t = np.arange(2000) * 0.01
        q = quat.exp(0.2 * rng.normal(size=(2000, 3)))  # noise: no period
        with pytest.raises(InputError) as err:
            estimate_period(t, quat.make_continuous(q))
        assert "expected at least" not in str(err.value)


@pytest.mark.parametrize("n", [400, 1001, 5000])
def test_padded_power_from_lag_products_is_the_channels_spectrum(n: int) -> None:
    """The period rule's zero-padded power spectrum, summed over channels, comes from the lag
    products (one long transform of one channel): the direct transform of every channel to
    rounding relative to the peak, and the same peak."""
    from pdmp_cli.core.rhythm.phase import _padded_power

    rng = np.random.default_rng(n)
    t = np.arange(n)
    x = np.column_stack([np.sin(2 * np.pi * t / 97.3 + c) for c in range(9)])
    x = (x + 0.3 * rng.normal(size=x.shape)) * np.hanning(n)[:, None]
    size = 1 << int(np.ceil(np.log2(8 * n)))
    direct = (np.abs(np.fft.rfft(x, n=size, axis=0)) ** 2).sum(axis=1)
    got = _padded_power(x, size)
    assert np.abs(got - direct).max() <= 2e-15 * direct.max()
    assert int(np.argmax(got)) == int(np.argmax(direct))


@pytest.mark.parametrize(
    ("cycles", "per_cycle"), [(2.6, 300), (3.0, 200), (3.37, 200), (10.2, 100)]
)
def test_estimated_period_is_unbiased_by_the_detrend(cycles: float, per_cycle: int) -> None:
    """Detrending a record of a fractional number of cycles removes part of the cycle itself;
    the refinement fits the trend with the series, so a clean cycle's period comes out to 1e-7
    (it read 6e-3 off at 2.6 cycles and 1.4e-3 at 3.37 when the series ignored the trend)."""
    motion = synthetic.wiping(period_s=1.3)
    t = np.arange(int(cycles * per_cycle)) * motion.period_s / per_cycle
    est = estimate_period(t, motion.q_wxyz(t))
    assert abs(est.period_s - motion.period_s) < 1e-7 * motion.period_s


def test_oscillator_phase_for_fitting_starts_locked() -> None:
    """fit --phase oscillator runs the oscillator twice, the second pass from the first's end, so
    the first cycles are not fitted at the lock-in's wrong phases: on a wiping motion drifting
    from 2 s to 2.3 s over 20 cycles the training RMS is 0.031 rad (one pass: 0.13; the best
    fixed period: 0.29), and a clean 3-cycle record's limit cycle is 0.04 rad from the truth
    with its period 0.2 % short (one pass: 0.25 rad and 6 % short)."""
    from pdmp_cli.api import fit

    motion = synthetic.wiping(period_s=1.0)
    t = np.arange(4300) / 100.0
    cycles = t / 2.0 + (1 / 2.3 - 1 / 2.0) * t**2 / (2 * t[-1])
    drifting = (t, motion.q_wxyz(cycles))
    tracked = fit(drifting, phase="oscillator").fit_report_.rms_error_rad
    fixed = fit(drifting, period=2.15).fit_report_.rms_error_rad
    assert tracked < 0.2 * fixed, (tracked, fixed)
    clean = synthetic.wiping(period_s=2.0)
    t = np.arange(1200) / 200.0
    model = fit((t, clean.q_wxyz(t)), phase="oscillator")
    assert model.period_ == pytest.approx(2.0, rel=0.01)
    roll = model.rollout(n_samples=1001, dt=model.period_ / 1000)
    shifts = np.linspace(0.0, 2.0, 801)
    cycle = roll.t_s * 2.0 / model.period_
    off = min(
        float(np.max(quat.geodesic_distance(roll.q_wxyz, clean.q_wxyz(cycle + s)))) for s in shifts
    )
    assert off < 0.08, off


@pytest.mark.parametrize("samples_per_cycle", [3, 5, 7.5, 12])
def test_a_record_too_coarse_for_its_cycle_is_refused_not_aliased(samples_per_cycle) -> None:
    """A 5 s motion sampled at 1 Hz repeats every 5 samples; the spectrum, searched only down to
    8 samples a cycle, offered its 65 s alias at confidence 1.000."""
    from pdmp_cli import synthetic
    from pdmp_cli.core.rhythm.phase import Undersampled

    period = 5.0
    t = np.arange(400) * (period / samples_per_cycle)
    q = synthetic.wiping(period_s=period).q_wxyz(t)
    with pytest.raises(Undersampled, match=r"only \d+ samples a cycle"):
        estimate_period(t, q)


def test_a_well_sampled_noisy_motion_is_not_taken_for_an_undersampled_one() -> None:
    from pdmp_cli import synthetic
    from pdmp_cli.core.rotations import quaternion as quat

    rng = np.random.default_rng(5)
    for per_cycle in (16, 24, 200):
        t = np.arange(40 * per_cycle) * (2.0 / per_cycle)
        q = synthetic.wiping(period_s=2.0).q_wxyz(t)
        q = quat.multiply(quat.exp(rng.normal(scale=0.02, size=(len(t), 3))), q)
        assert estimate_period(t, q).period_s == pytest.approx(2.0, rel=0.01)
