"""Online learning as in the paper (§III-B): no model yet, only the live rhythm.

Per input orientation ``q(t)``, with the first sample as the tangent centre ``mu``:

1. ``zeta = Log(q * conj(mu))``; its mean and covariance are followed over about a period, and the
   first principal direction ``d`` and spread ``sigma`` of that covariance give the oscillator's
   input ``u = <zeta - mean, d> / sigma``.
2. The :class:`~pdmp_cli.core.rhythm.phase.AdaptiveOscillator` (K, M, eta) runs on ``u`` from the
   given starting period, in units of that period.
3. The cycle itself is learned as a function of the oscillator's phase ``phi``: a truncated Fourier
   series per tangent axis, ``zeta_hat(phi) = Re sum_c Z_c e^{i c phi}``, adapted like the
   oscillator's own (``Z_c += eta dt (zeta - zeta_hat) e^{-i c phi}``); it gives the sample's phase
   derivatives exactly.
4. The forcing target at ``phi`` from those derivatives (the method's, as a batch fit computes it)
   updates the weights by recursive least squares with forgetting
   (:class:`~pdmp_cli.core.dmp.regression.RecursiveLeastSquares`).
5. The model as learned so far is stepped in phase along ``phi`` (as a
   :class:`~pdmp_cli.core.online.follow.Follower` steps a fitted one). The output tracks it at a
   bounded speed and acceleration (:class:`SpeedGovernor`): at most :data:`SPEED_MARGIN` times the
   learned cycle's own at the oscillator's frequency, so while the weights are still being
   overwritten (the first cycles, after a gap) the output does not jump. Unit quaternions by
   construction.

A gap in the input longer than the learned period runs the oscillator freely over it and holds
the learning for :data:`GAP_HOLD` periods while the oscillator finds the rhythm again.

:meth:`OnlineLearner.model` returns the learned model (a fitted estimator, ready to save).
"""

from __future__ import annotations

import collections
import hashlib
import math

import numpy as np

from pdmp_cli.core.dmp.demo import FitReport
from pdmp_cli.core.dmp.regression import RecursiveLeastSquares
from pdmp_cli.core.errors import InputError, option
from pdmp_cli.core.methods import DEFAULT_METHOD, METHODS, method_spec
from pdmp_cli.core.online.playback import FollowState
from pdmp_cli.core.online.tuning import FREQUENCY_RANGE, MAX_GAP_CYCLES, RATE_ROWS, phase_step_for
from pdmp_cli.core.rhythm.phase import AdaptiveOscillator
from pdmp_cli.core.rotations import quaternion as quat

__all__ = ["OnlineLearner", "SpeedGovernor"]

TWO_PI = 2.0 * math.pi

FORGET_STEPS = 200
"""The forgetting factor applies per this fraction of the rhythm's period, whatever the input
rate: 0.994 leaves a sample one cycle old 30 % of its weight (0.994 per sample at 100 Hz on a
2 s rhythm)."""

MAX_SPEED_CYCLES = 300.0
"""An output angular speed above this many times the oscillator's angular frequency (rad/s
per rad/s: 940 rad/s on a 2 s rhythm) is a divergence: the run stops instead of writing it."""

LEARN_SHORTEST_CYCLE = 32
"""Fewest rows a period online learning takes (a fit takes 16): measured on a 3-axis rhythm
with a second harmonic, the recursive weights run away at 19 to 24 rows a cycle and settle from
28 (0.018 rad RMS over the last cycles; 0.0054 at 32, 0.0031 at 40)."""

WARM_UP = 0.0
U_CLIP = 4.0
"""The oscillator hears the input after this many periods, its input clipped to this."""

OSCILLATOR_STEP = 0.0025
"""Largest oscillator Euler step, in model periods (4 per row at 100 Hz for a 1 s rhythm)."""

SERIES_RATE = 5.0
"""Learning rate of the cycle's Fourier series, per model period (measured on a clean 10-cycle
demo: 2 leaves 0.023 rad RMS over the last 3 cycles, 5 leaves 0.013, 10 leaves 0.022). A row
moves the series' value at its phase by ``1 - exp(-rate (M + 1) cycles)`` of the error: the same
learning per period at any input rate, and never past the sample at slow ones."""

GAP_HOLD = 2.0
"""Periods after a gap in which only the oscillator learns (its phase is stale after the gap)."""

SPEED_MARGIN = 1.25
"""The output's speed stays within this multiple of the learned cycle's top speed at the
oscillator's frequency, and of the input's top speed over about the last period (whichever is
less: early on the cycle's series overshoots, and noise makes a fast input look faster); its
acceleration within this multiple of the cycle's, at most :data:`ACCELERATION_HARMONIC` times that
speed's at the oscillator's frequency."""

ACCELERATION_HARMONIC = 4.0

SPEED_QUANTILE = 0.95
SPEED_MEMORY = 4096
"""The input's top speed is this quantile of its row speeds over the last period (at most
this many kept): a glitched row is one of many, and does not lift the output's bound."""

STILL = 0.05
STILL_WINDOW = 1.0 / 16.0
"""The input is still while its mean speed over this share of a period is below this share
of the learned cycle's top speed: the learning waits (the oscillator runs on at its frequency),
and the error the saved model is judged by is not counted."""

GOVERNOR_LAG = 0.02
"""The output closes its distance to the learned model's state in this share of a period."""

CYCLE_GRID = 64
"""Phases at which the learned cycle's speed and acceleration are evaluated."""


class SpeedGovernor:
    """An orientation that tracks a moving target at bounded speed and acceleration.

    Each step rotates the output by a constant world angular velocity ``omega`` over ``dt``,
    ``q <- Exp(omega dt / 2) * q``, so the ``omega`` it reports is exactly the motion of its
    ``q`` over the step. ``omega`` is the target's own plus a correction that closes what that
    leaves of the distance to the target in ``lag`` seconds (at most the speed from which the
    acceleration bound can still stop it there), then held within ``a_max`` of the last step's
    and ``v_max`` in norm. The target is where it is at the end of the step.

    Parameters
    ----------
    q0_wxyz : ndarray, shape (4,), the starting orientation (at rest)
    """

    def __init__(self, q0_wxyz: np.ndarray) -> None:
        self.q_wxyz = np.asarray(q0_wxyz, dtype=float).copy()
        self.omega = np.zeros(3)

    def step(
        self,
        q_target: np.ndarray,
        omega_target: np.ndarray,
        dt: float,
        *,
        v_max: float,
        a_max: float,
        lag: float,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Advance by ``dt`` (s) toward ``q_target`` (4,) moving at ``omega_target`` (3,) rad/s;
        return the new orientation (4,) and the angular velocity (3,) rad/s of the step."""
        relative = quat.multiply(q_target, quat.conjugate(self.q_wxyz))
        omega_target = np.asarray(omega_target, dtype=float)
        # What the target's own motion over the step leaves to close, then a share of it.
        error = 2.0 * quat.log(relative if relative[0] >= 0.0 else -relative) - omega_target * dt
        distance = float(np.linalg.norm(error))
        fix = error / max(lag, dt)
        closing = math.sqrt(2.0 * a_max * distance)
        if distance > 0.0 and float(np.linalg.norm(fix)) > closing:
            fix *= closing / float(np.linalg.norm(fix))
        change = omega_target + fix - self.omega
        size = float(np.linalg.norm(change))
        if size > a_max * dt:
            change *= a_max * dt / size
        omega = self.omega + change
        speed = float(np.linalg.norm(omega))
        if speed > v_max:
            omega *= v_max / speed
        self.q_wxyz = quat.normalize(quat.multiply(quat.exp(0.5 * dt * omega), self.q_wxyz))
        self.omega = omega
        return self.q_wxyz, omega


class OnlineLearner:
    """Learn a periodic DMP from a live orientation signal, sample by sample.

    Parameters
    ----------
    period_s : the rhythm's approximate period (s), where the oscillator starts
    method : a name of the method table (``"rmp"``, ``"qp"``)
    k, m, eta : the adaptive oscillator's gains (``m`` also the harmonics of the learned cycle)
    **hyperparameters : the method's (``n_basis``, ``forgetting``, ...); ``regression`` is RLS
    """

    def __init__(
        self,
        period_s: float,
        method: str = DEFAULT_METHOD,
        *,
        k: float = 10.0,
        m: int = 10,
        eta: float = 2.0,
        **hyperparameters,
    ) -> None:
        if not (math.isfinite(period_s) and period_s > 0):
            raise InputError(f"period: expected a positive number of seconds, got {period_s!r}")
        if int(m) != m or m < 1:
            raise InputError(f"m: learning needs at least one Fourier term (M >= 1), got {m!r}")
        hyperparameters.setdefault("regression", "rls")
        spec = method_spec(method)
        if not spec.learns_online():
            online = ", ".join(m.name for m in METHODS.values() if m.learns_online())
            raise InputError(
                f"method {method}: not learned row by row (methods that are: {online})"
            )
        est = spec.estimator_class()(**hyperparameters)
        est.hp_ = hp = est.resolved_hyperparameters()
        self.model_ = est
        self.period_s = float(period_s)
        self.oscillator = AdaptiveOscillator(TWO_PI, k=k, m=m, eta=eta)
        self._ik = 1j * np.arange(int(m) + 1)
        self._series = np.zeros((int(m) + 1, 3), dtype=complex)  # Z_c per axis
        self._rls = RecursiveLeastSquares(
            hp["n_basis"], hp["h"], 3, forgetting=hp["forgetting"], ridge=hp["ridge"]
        )
        self._forgetting = float(hp["forgetting"])
        est.weights_ = self._rls.weights  # the same array: the model is always the latest
        est.position_ = None
        est.period_ = self.period_s
        self._mu: np.ndarray | None = None
        self._mean = np.zeros(3)
        self._cov = np.eye(3) * 1e-12
        self._weight = 0.0
        self._direction = np.array([1.0, 0.0, 0.0])
        self._sigma = 1.0
        self._state: list[float] | None = None
        self._t_prev: float | None = None
        self._t_first = 0.0
        self._q_prev: np.ndarray | None = None
        self._since_pca = 0.0
        self._seen = 0.0  # periods of input
        self._phase_rate = 0.0  # rad/s of the DMP's phase over the last row
        self._sq_error = 0.0  # over about the last period
        self._governor: SpeedGovernor | None = None
        self._hold = 0.0  # periods of learning still held after a gap
        self._input_speed = 0.0  # rad/s, the input's top over about the last period
        self._speeds: collections.deque = collections.deque()  # (t, rad/s) over a period
        self._recent_speed = 0.0  # rad/s, over the last STILL_WINDOW of a period
        self._still = False
        self._history: collections.deque = collections.deque()  # (t, sq_error, Omega) moving
        self._first_steps: list[float] | None = []
        self._since_grid = math.inf
        self._bounds = (0.0, 0.0)  # the learned cycle's top speed, acceleration (rad/s, rad/s^2)
        grid = TWO_PI * np.arange(CYCLE_GRID) / CYCLE_GRID
        self._grid_wave = np.exp(np.outer(grid, self._ik))
        self.rows = 0

    def step(self, t_s: float, q_wxyz: np.ndarray) -> FollowState:
        """Learn from the orientation ``q_wxyz`` (4,) at ``t_s`` (s, increasing) and return the
        model's state as learned so far."""
        q = np.asarray(q_wxyz, dtype=float)
        est, osc = self.model_, self.oscillator
        if self._q_prev is not None and float(q @ self._q_prev) < 0.0:
            q = -q
        dt = 0.0
        if self._mu is None:
            self._mu = q.copy()
            est._online_set(self._mu, est._online_goal(self._mu, np.zeros(3)))
            est._online_start(self._mu, np.zeros(3), np.zeros(3))
            self._state = est.phase_state()
            self._t_first = t_s
            self._governor = SpeedGovernor(self._mu)
        else:
            dt = t_s - self._t_prev  # type: ignore[operator]
            if not dt > 0.0:
                raise InputError(
                    f"t = {t_s!r} s: expected a time after the previous row's {self._t_prev!r} s"
                )
            if self._first_steps is not None:
                self._check_rate(dt)
            speed = float(quat.geodesic_distance(q, self._q_prev)) / dt
            self._note_speed(float(t_s), speed, dt)
            self._learn(q, dt)
        self._t_before = self._t_prev if self._t_prev is not None else float(t_s)
        self._t_prev, self._q_prev = float(t_s), q
        self.rows += 1
        big_omega = osc.big_omega / self.period_s
        rate = big_omega if self.rows <= 1 else self._phase_rate
        q_out, omega, _ = est.phase_output(self._state, rate)  # type: ignore[arg-type]
        limit = MAX_SPEED_CYCLES * osc.big_omega / self.period_s
        if not (np.all(np.isfinite(q_out)) and float(np.abs(omega).max()) <= limit):
            raise InputError(
                f"t = {float(t_s)!r} s: the learning diverged (output angular speed "
                f"{float(np.linalg.norm(omega)):.3g} rad/s); the output stops before this row. "
                f"Try a smaller {option('eta')} or {option('k')}, or "
                f"{option('period')} nearer the rhythm's"
            )
        if self.rows > 1:
            q_out, omega = self._governed(q_out, omega, dt, rate)
            if not self._still:  # (how well the rhythm was learned: judged while it moves)
                a = min(1.0, (t_s - self._t_before) / self.period_s)
                error = float(quat.geodesic_distance(q_out, q)) ** 2
                self._sq_error += a * (error - self._sq_error)
        else:
            q_out, omega = self._governor.q_wxyz.copy(), np.zeros(3)  # type: ignore[union-attr]
        return FollowState(
            t_s=float(t_s),
            phase=osc.phi % TWO_PI,
            frequency_hz=big_omega / TWO_PI,
            q_wxyz=q_out,
            omega=omega,
            p_xyz=None,
            locked=False,
        )

    def _note_speed(self, t_s: float, speed: float, dt: float) -> None:
        """Keep the input's recent speeds: their top over the last period (robust: the
        :data:`SPEED_QUANTILE` quantile, which one glitched row does not move) bounds the
        output, and their mean over the last :data:`STILL_WINDOW` of a period says whether the
        input is still."""
        speeds = self._speeds
        speeds.append((t_s, speed))
        horizon = t_s - self.learned_period_s
        while speeds and speeds[0][0] < horizon:
            speeds.popleft()
        if len(speeds) > SPEED_MEMORY:  # (a fast input: every other one is enough)
            kept = list(speeds)[::2]
            speeds.clear()
            speeds.extend(kept)
        a = -math.expm1(-dt / (STILL_WINDOW * self.learned_period_s))
        self._recent_speed += a * (speed - self._recent_speed)
        top, _ = self._bounds
        cycle_speed = top * self.oscillator.big_omega / self.period_s
        was = self._still
        self._still = bool(
            self._seen >= 2.0 and cycle_speed > 0.0 and self._recent_speed < STILL * cycle_speed
        )
        history = self._history
        if not self._still:
            history.append((t_s, self._sq_error, self.oscillator.big_omega))
            while history and history[0][0] < horizon:
                history.popleft()
        elif not was:
            # The stop is seen a fraction of a period late: its rows already moved the
            # oscillator's frequency and the error. Both go back to before it.
            before = t_s - 4.0 * STILL_WINDOW * self.learned_period_s
            earlier = [h for h in history if h[0] <= before]
            if earlier:
                _, self._sq_error, self.oscillator.big_omega = earlier[-1]

    def _check_rate(self, dt: float) -> None:
        """Refuse rows too sparse to learn a cycle from: the median of the first
        :data:`RATE_ROWS` steps must give :data:`LEARN_SHORTEST_CYCLE` rows a period."""
        steps = self._first_steps
        steps.append(dt)  # type: ignore[union-attr]
        if len(steps) < RATE_ROWS:  # type: ignore[arg-type]
            return
        self._first_steps = None
        median = sorted(steps)[len(steps) // 2]  # type: ignore[arg-type]
        if median * LEARN_SHORTEST_CYCLE > self.period_s:
            raise InputError(
                f"input: rows {median:.3g} s apart (the median of the first {RATE_ROWS}) give "
                f"{self.period_s / median:.3g} a {self.period_s:.4g} s period: learning a cycle "
                f"needs at least {LEARN_SHORTEST_CYCLE} (a fit, 16); if the times are not seconds, "
                f"say their unit with {option('time_unit')}"
            )

    def _governed(
        self, q_model: np.ndarray, omega_model: np.ndarray, dt: float, rate: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The output: the governor's step toward the model's state, within the learned
        cycle's speed and acceleration at the oscillator's frequency (``rate``, rad/s)."""
        cycles = dt / self.period_s
        self._since_grid += cycles
        if self._since_grid >= 1.0 / CYCLE_GRID:
            self._bounds = self._cycle_bounds()
            self._since_grid = 0.0
        scale = self.oscillator.big_omega / self.period_s
        speed, acceleration = self._bounds
        if self._since_grid == 0.0 and self._speeds:  # (as often as the bounds)
            self._input_speed = float(np.quantile([v for _, v in self._speeds], SPEED_QUANTILE))
        v_max = SPEED_MARGIN * min(speed * scale, self._input_speed)
        a_max = min(
            SPEED_MARGIN * acceleration * scale * scale, ACCELERATION_HARMONIC * v_max * scale
        )
        return self._governor.step(  # type: ignore[union-attr]
            q_model, omega_model, dt, v_max=v_max, a_max=a_max, lag=GOVERNOR_LAG * TWO_PI / scale
        )

    def _cycle_bounds(self) -> tuple[float, float]:
        """The learned cycle's largest angular speed (rad per rad of phase) and acceleration
        (rad per rad of phase squared), from its Fourier series on :data:`CYCLE_GRID` phases."""
        wave, ik = self._grid_wave, self._ik
        z0 = (wave @ self._series).real
        z1 = ((wave * ik) @ self._series).real
        omega = quat.angular_velocity_from_tangent(z0, z1)
        step = TWO_PI / CYCLE_GRID
        change = (np.roll(omega, -1, axis=0) - np.roll(omega, 1, axis=0)) / (2.0 * step)
        return float(np.linalg.norm(omega, axis=1).max()), float(
            np.linalg.norm(change, axis=1).max()
        )

    def _learn(self, q: np.ndarray, dt: float) -> None:
        est, osc = self.model_, self.oscillator
        if self.rows >= 2 and dt > self.learned_period_s:
            self._across_gap(dt)
            return
        if self._still:  # the rhythm stopped: nothing to learn from, the cycle plays on
            self._free_run(dt)
            return
        zeta = quat.log_mu(q, self._mu)
        cycles = min(dt / self.period_s, MAX_GAP_CYCLES)
        a = min(1.0, cycles)
        # Exponential averages over about a period, divided by the weight they have gathered
        # (their zero start would otherwise shrink the spread of the first cycle).
        self._weight += a * (1.0 - self._weight)
        centred = zeta - self._mean / self._weight
        self._mean += a * (zeta - self._mean)
        self._cov += a * (np.outer(centred, centred) - self._cov)
        self._since_pca += cycles
        if self._since_pca >= 1.0 / 64.0 or self.rows < 3:
            values, vectors = np.linalg.eigh(self._cov / self._weight)
            d = vectors[:, -1]
            self._direction = d if float(d @ self._direction) >= 0.0 else -d
            self._sigma = math.sqrt(max(values[-1], 1e-24))
            self._since_pca = 0.0
        # The oscillator's input, of order one: nothing until the spread has been seen over a
        # quarter period (a spread built from a few samples would kick it by hundreds, and a
        # kick that hard sends it to another basin), then clipped to +-U_CLIP.
        self._seen += cycles
        u = 0.0
        if self._seen >= WARM_UP:
            u = min(max(float(centred @ self._direction) / self._sigma, -U_CLIP), U_CLIP)
        phi0 = osc.phi
        osc.step(u, cycles, max(1, math.ceil(cycles / OSCILLATOR_STEP)))
        lo, hi = FREQUENCY_RANGE
        osc.big_omega = min(max(osc.big_omega, lo * TWO_PI), hi * TWO_PI)
        # The cycle's series at the new phase, and its phase derivatives.
        wave = np.exp(self._ik * osc.phi)
        series = self._series
        terms = len(self._ik)
        if self._hold <= 0.0:
            estimate = (wave @ series).real
            gain = -math.expm1(-SERIES_RATE * cycles * terms) / terms
            series += gain * np.outer(wave.conj(), zeta - estimate)
        else:
            self._hold -= cycles
        z0 = (wave @ series).real
        z1 = ((self._ik * wave) @ series).real
        z2 = ((self._ik * self._ik * wave) @ series).real
        mean = series[0].real
        goal = est._online_goal(self._mu, mean)
        est._online_set(self._mu, goal)
        target = est._tangent_target(z0[None], z1[None], z2[None], self._mu, goal, est.hp_)[0]
        # Forgetting is a property of time: lambda per FORGET_STEPS-th of the rhythm's period.
        lam = self._forgetting ** (FORGET_STEPS * cycles * TWO_PI / osc.big_omega)
        if self._hold <= 0.0:
            self._rls.update(osc.phi % TWO_PI, target, lam)
        advance = osc.phi - phi0
        if not (math.isfinite(advance) and advance <= TWO_PI * (hi * cycles + 1.0)):
            raise InputError(
                f"the learning diverged (the oscillator's phase moved {advance:.3g} rad in one "
                f"row); the output stops before this row. Try a smaller {option('eta')} or "
                f"{option('k')}, or {option('period')} nearer the rhythm's"
            )
        # The output's angular velocity is the DMP's at the rate its phase actually moved over
        # the row (the coupling turns the oscillator's phase faster or slower than its Omega).
        self._phase_rate = max(advance, 0.0) / (cycles * self.period_s)
        self._step_model(phi0, advance)

    def _across_gap(self, dt: float) -> None:
        """No input for ``dt`` s, more than a period: the oscillator runs freely over it (its
        phase then stale), and the learning waits :data:`GAP_HOLD` periods for it to catch up."""
        self._free_run(dt)
        self._hold = GAP_HOLD * self.learned_period_s / self.period_s

    def _free_run(self, dt: float) -> None:
        """Advance the oscillator at its frequency over ``dt`` s and the model with it (whole
        cycles beyond :data:`MAX_GAP_CYCLES` left out: on its limit cycle they change nothing),
        learning nothing."""
        osc = self.oscillator
        phi0 = osc.phi
        advance = osc.big_omega * dt / self.period_s
        osc.phi = phi0 + advance
        self._phase_rate = advance / dt
        whole = math.floor(advance / TWO_PI)
        self._step_model(phi0, advance - TWO_PI * max(whole - MAX_GAP_CYCLES, 0.0))

    def _step_model(self, phi0: float, advance: float) -> None:
        """Step the model's state ``advance`` rad of phase from ``phi0``."""
        est = self.model_
        if advance <= 0.0:
            return
        n = max(1, math.ceil(advance / phase_step_for(est.hp_)))
        phases = phi0 + advance * np.arange(2 * n + 1) / (2 * n)
        forcing = est.phase_forcing(phases).tolist()
        self._state = est.phase_step(self._state, forcing, advance / n)  # type: ignore[arg-type]

    @property
    def learned_period_s(self) -> float:
        """The rhythm's period as the oscillator has it now (s)."""
        return self.period_s * TWO_PI / self.oscillator.big_omega

    @property
    def spread_rad(self) -> float:
        """The input's RMS rotation from its mean over about the last period (rad)."""
        return 2.0 * math.sqrt(max(float(np.trace(self._cov)) / max(self._weight, 1e-300), 0.0))

    @property
    def recent_error_rad(self) -> float:
        """RMS geodesic distance of the output to the input over about the last period."""
        return math.sqrt(self._sq_error)

    def model(self):  # -> PeriodicQuaternionDmp
        """The model learned so far: a fitted estimator (its phase-0 state taken on its own
        limit cycle, as a batch fit does), ready for ``rollout`` or ``save_model``."""
        if self._mu is None or self.rows < 2:
            raise InputError("no model learned yet: expected at least two samples")
        est = self.model_
        cls = type(est)
        period = self.learned_period_s
        series = self._series
        zeta0 = series.real.sum(axis=0)
        dzeta0 = (self._ik[:, None] * series).real.sum(axis=0)
        est._online_start(self._mu, zeta0, dzeta0)
        est.rate_hz_ = (self.rows - 1) / max(self._t_prev - self._t_first, 1e-12)
        state = {**est.learned_state(), "period": period, "weights": self._rls.weights.copy()}
        model = cls.from_learned_state(dict(est.hp_), state)
        model.position_ = None
        per = 256
        roll = model.rollout(n_samples=3 * per + 1, dt=period / per)
        if float(np.max(np.linalg.norm(roll.omega, axis=1))) < 1e-9:
            raise InputError(
                f"no rhythm learned from {self.rows} row(s): the input did not move, so the "
                "cycle is a point"
            )
        model.q0_, model.velocity0_ = roll.q_wxyz[2 * per].copy(), roll.velocity[2 * per].copy()
        rms = self.recent_error_rad
        model.fit_report_ = FitReport(
            samples=self.rows,
            duration_s=float(self._t_prev - self._t_first),
            step_s=1.0 / state["rate_hz"],
            harmonics=len(self._ik) - 1,
            resampled=False,
            max_error_rad=rms,
            rms_error_rad=rms,
            period_source="oscillator",
        )
        model.input_ = "<learned online>"
        model.input_sha256_ = hashlib.sha256(repr((self.rows, period)).encode()).hexdigest()
        model.rate_hz_ = state["rate_hz"]
        return model
