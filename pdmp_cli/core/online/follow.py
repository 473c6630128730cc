"""Following a live rhythm: a fitted model played in step with an input, one row at a time.

Three parts, each bounded so that what a controller receives is continuous whatever arrives:

1. **Estimate** (:class:`~pdmp_cli.core.rhythm.cycle_match.CycleMatcher`): the input's phase and
   frequency in the model's terms, by matching its last cycle with the model's own cycle (tangent
   coordinates at the model's centre: RMP ``mu``, QP goal ``g``), about 32 times a cycle. The
   match also says how well the input looks like the model (explained share ``R^2``, amplitude
   gain, residual relative to the model's spread).
2. **Play**: the played phase ``psi`` is a state that integrates a rate ``Omega_p``, never reset.
   ``Omega_p`` is slewed towards ``Omega_est + K wrap(psi_est - psi)`` (a phase-locked loop with a
   time constant of a sixth of a cycle, the correction at most the estimate itself), held within
   ``[0, 4 Omega_model]``, and changes by at most ``0.5 Omega^2`` per second. When the input is
   still for half a period (or silent in a gap) the rate slews to 0 (``on_stop="hold"``: the
   output comes to rest) or keeps the last good rhythm (``"continue"``).
3. **Output**: the DMP integrated *in phase* along ``psi`` (every DMP term is proportional to
   Omega: the same system at any speed; RMP ``Exp(y) * mu``, QP RKMK4 on S^3, unit quaternions by
   construction), started on its limit cycle at the phase nearest the first input sample; its
   angular velocity is the state's, at the rate ``Omega_p`` of that instant. The first row is the
   input itself: a rotation offset from the input to the cycle decays along a smoothstep over
   at least half a model period, slowly enough to add at most half the model's largest speed.

So the output's speed stays within ``4.5`` times the model's own largest speed (the model's
speed at the highest frequency followed, 4x, plus the start's blend), q and omega agree at every
row, and ``locked`` is true only while the last cycle matches the model (R^2 >= 0.9, amplitude
0.5-2x, residual <= 0.35 of the model's spread, at least 8 samples a cycle), the frequency has
been steady (5 %) for half a cycle, the input is moving, and the played phase is within 0.1 rad
of the estimate.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import replace

import numpy as np

from pdmp_cli.core.dmp.quaternion_dmp import PeriodicQuaternionDmp
from pdmp_cli.core.dmp.stepping import PhaseStepping
from pdmp_cli.core.errors import InputError, option
from pdmp_cli.core.methods import METHODS, ORIENTATION
from pdmp_cli.core.online.lock import LockTracking
from pdmp_cli.core.online.playback import FollowState, Playback
from pdmp_cli.core.online.tuning import (
    BLEND_MIN_CYCLES,
    BLEND_SPEED,
    DRIVE_GAIN,
    FORCING_TABLE,
    FREQUENCY_RANGE,
    GLOBAL_EVERY,
    LOCK_GAIN,
    LOCK_R2,
    LOCK_RESIDUAL,
    LOCK_SAMPLES,
    LOCK_STEADY,
    LOOP_GAIN,
    MAX_GAP_CYCLES,
    MAX_STEP_S,
    MIN_ROWS_PER_PERIOD,
    NORM_TOLERANCE,
    ON_STOP,
    PLAY_SUBSTEPS,
    RATE_ROWS,
    SLEW,
    START_CYCLES,
    START_RESIDUAL,
    STIFFNESS_TABLE,
    STILL,
    TREND_PHASE,
    TREND_SCATTER,
    TWO_PI,
    UPDATES_PER_CYCLE,
    USE_R2,
    phase_step_for,
)
from pdmp_cli.core.rhythm.cycle_match import CycleMatch, CycleMatcher
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.core.rotations import scalar

__all__ = ["ON_STOP", "FollowState", "Follower"]


def _followable() -> str:
    """The methods whose models a :class:`Follower` drives, for messages."""
    return ", ".join(
        m.name for m in METHODS.values() if m.kind == ORIENTATION and m.steps_in_phase()
    )


class Follower(Playback, LockTracking):
    """Drive a fitted model from a live orientation signal.

    Parameters
    ----------
    model : a fitted ``RmpDmp`` or ``QpDmp`` (any :class:`PeriodicQuaternionDmp`)
    lead_s : seconds ahead to output (0: the current state), at most one model period
    on_stop : ``"hold"`` (the output comes to rest when the input stops) or ``"continue"``
    cycle_samples : samples of the model's cycle kept for the match and the lead (64 to 65536)

    Examples
    --------
    >>> follower = Follower(model)                      # doctest: +SKIP
    >>> for t, q in stream:                             # doctest: +SKIP
    ...     out = follower.step(t, q)                   # out.q_wxyz, out.phase, out.locked
    """

    def __init__(
        self,
        model: PeriodicQuaternionDmp,
        *,
        lead_s: float = 0.0,
        on_stop: str = "hold",
        cycle_samples: int = 1024,
    ) -> None:
        if not (isinstance(model, PeriodicQuaternionDmp) and isinstance(model, PhaseStepping)):
            raise InputError(
                f"model: expected an orientation model stepped in phase ({_followable()}) to "
                "follow, got "
                f"{getattr(model, 'method', type(model).__name__)}"
            )
        model._check_fitted()
        period = float(model.period_)
        if not (isinstance(lead_s, (int, float)) and math.isfinite(lead_s)) or not (
            0.0 <= lead_s <= period
        ):
            raise InputError(
                f"lead: expected 0 to one model period ({period:.6g} s) of seconds, got {lead_s!r}"
            )
        if on_stop not in ON_STOP:
            raise InputError(f"on_stop: expected one of {', '.join(ON_STOP)}, got {on_stop!r}")
        if (
            isinstance(cycle_samples, bool)
            or not isinstance(cycle_samples, (int, np.integer))
            or not 64 <= cycle_samples <= 65536
        ):
            raise InputError(
                f"cycle_samples: expected an integer from 64 to 65536, got {cycle_samples!r}"
            )
        self.model = model
        self.period_s = period
        self.lead_s = float(lead_s)
        self.on_stop = on_stop
        self._omega_m = TWO_PI / period
        self._cap = FREQUENCY_RANGE[1] * self._omega_m
        cycle = model.rollout(n_samples=int(cycle_samples), dt=period / int(cycle_samples))
        self._cycle_q = cycle.q_wxyz
        self._cycle_w = cycle.omega * (period / TWO_PI)  # per radian of phase
        self._cycle_p = cycle.p_xyz
        self.max_speed = float(np.max(np.linalg.norm(cycle.omega, axis=1)))  # rad/s
        if not self.max_speed > 1e-9:
            raise InputError(
                "model: its cycle does not move (largest angular speed "
                f"{self.max_speed:.3g} rad/s): there is no rhythm to follow"
            )
        self._stiffness_xi: np.ndarray | None = None
        carried = getattr(model, "stiffness_", None)
        if carried is not None:
            (piece,) = carried.rollout_stream(
                n_samples=STIFFNESS_TABLE + 1, dt=period / STIFFNESS_TABLE, chunk_samples=1 << 20
            )
            self._stiffness_xi = piece.xi  # phase 0 .. 2 pi inclusive
            self._stiffness_root = carried.root_
        self._centre = tuple(map(float, model._frame_reference()))
        zeta = quat.log_mu(self._cycle_q, np.asarray(self._centre))
        self.matcher = CycleMatcher(zeta, self._omega_m, FREQUENCY_RANGE)
        self._still = min(STILL, 0.5 * _least_half_spread(zeta) / self.matcher.sigma)
        # The forcing terms on a fine phase grid (one extra row closes the cycle): linear
        # interpolation is within ~3e-6 of the exact forcing, far below the fit's error.
        grid = TWO_PI * np.arange(FORCING_TABLE + 1) / FORCING_TABLE
        table = model.phase_forcing(grid)
        self._phase_step = phase_step_for(model.hp_)
        self._state = model.phase_state()
        self._state_array = np.array(self._state)
        self._table_array = np.ascontiguousarray(table)
        self._stepper = model.phase_stepper(self._state_array, self._table_array)
        self._table = table.ravel().tolist() if self._stepper is None else []
        self._table_width = table.shape[1]
        self._table_scale = FORCING_TABLE / TWO_PI
        # The played phase and its rate.
        self._psi = 0.0
        self._rate = self._omega_m
        self._keep = self._omega_m  # the rhythm kept when no estimate drives the phase
        # The estimate.
        self._est: CycleMatch | None = None  # the estimate, carried to its window's end
        self._raw: CycleMatch | None = None  # the match itself
        self._updates = 0
        self._next_update = -math.inf
        self._rates: deque[tuple[float, float]] = deque()  # (t, omega) of recent estimates
        self._stopped = False
        self._misfit = 0.0  # the recent input's mean squared misfit to the model (see LOCK_MISFIT)
        self._since_misfit = 0.0
        self._holds_since: float | None = None
        self._lead = 0.0  # the lead's phase offset (rad)
        self._z = (0.0, 0.0, 0.0)
        self._dt = 0.0
        self._driving = False  # the estimate drives the phase
        self._matching = False  # the estimate says the input matches the model, steadily
        self._period_now = period  # the rhythm's period: the estimate's, or the model's
        # The start's blend.
        self._blend = (0.0, 0.0, 0.0)
        self._blend_t0 = 0.0
        self._blend_s = 0.0
        self._t_prev: float | None = None
        self._q_prev: tuple[float, ...] | None = None
        self.t0_s: float | None = None
        self._first_steps: list[float] | None = []
        self.rows = 0
        self.locked = False
        self.locked_rows = 0
        self.locked_since_s: float | None = None
        self.first_locked_s: float | None = None
        self.last_unlocked_s: float | None = None
        self.lock_spans = 0  # times lock was gained
        self._absent = False

    # -- one input row ----------------------------------------------------------------------------
    def step(self, t_s: float, q_wxyz: np.ndarray, *, absent: bool = False) -> FollowState:
        """Take the input orientation ``q_wxyz`` (4,) w x y z at time ``t_s`` (seconds,
        increasing) and return the followed state; ``absent``: no input came, ``q_wxyz`` is the
        last one's, repeated (followed as still input, never locked). Raises
        :class:`InputError` for a time that is not finite or not after the previous row's (or
        more than :data:`MAX_STEP_S` after it), and for a quaternion that is not 4 finite
        numbers of norm 1 within :data:`NORM_TOLERANCE`; a refused row leaves the follower as
        it was."""
        t_s, q = self._checked(t_s, q_wxyz)
        ref = self._centre if self._q_prev is None else self._q_prev
        if q[0] * ref[0] + q[1] * ref[1] + q[2] * ref[2] + q[3] * ref[3] < 0.0:
            q = (-q[0], -q[1], -q[2], -q[3])  # the input's sign continuity (Assumption 1)
        z = scalar.log_relative(q, self._centre)
        self._z = z
        self._dt = 0.0 if self._t_prev is None else t_s - self._t_prev
        if self._t_prev is None:
            self._start(t_s, q, z)
        else:
            self._check_rate(t_s - self._t_prev)
            self._advance(t_s, z)
        self._t_prev, self._q_prev = t_s, q
        self.rows += 1
        self._absent = absent
        self._track_lock(t_s)
        return self._output(t_s)

    def rate_problem(self) -> str | None:
        """Why the rows so far are too slow to follow the model (fewer than
        :data:`MIN_ROWS_PER_PERIOD` a model period, judged on the median step), or None: for a
        stream that ended before :data:`RATE_ROWS` rows could be judged."""
        steps = self._first_steps
        if not steps:
            return None
        median = sorted(steps)[len(steps) // 2]
        if median <= self.period_s / MIN_ROWS_PER_PERIOD:
            return None
        return (
            f"rows {median:.3g} s apart are too slow to follow the model's {self.period_s:.4g} "
            f"s cycle: at least {MIN_ROWS_PER_PERIOD} rows a period are needed"
        )

    def _check_rate(self, dt: float) -> None:
        """Refuse an input too slow for the model: the median of the first :data:`RATE_ROWS`
        steps above a :data:`MIN_ROWS_PER_PERIOD`-th of the model's period."""
        steps = self._first_steps
        if steps is None:
            return
        steps.append(dt)
        if len(steps) < RATE_ROWS:
            return
        self._first_steps = None
        median = sorted(steps)[len(steps) // 2]
        if median > self.period_s / MIN_ROWS_PER_PERIOD:
            raise InputError(
                f"input: rows {median:.3g} s apart (the median of the first {RATE_ROWS}) are too "
                f"slow to follow the model's {self.period_s:.4g} s cycle: at least "
                f"{MIN_ROWS_PER_PERIOD} rows a period are needed ({LOCK_SAMPLES:g} a cycle for "
                f"a lock); if the times are not seconds, say their unit with {option('time_unit')}"
            )

    def _checked(self, t_s: float, q_wxyz: np.ndarray) -> tuple[float, tuple[float, ...]]:
        try:
            t = float(t_s)
        except (TypeError, ValueError):
            raise InputError(f"t: expected a time in seconds, got {t_s!r}") from None
        if not math.isfinite(t):
            raise InputError(f"t: expected a finite time in seconds, got {t_s!r}")
        if self._t_prev is not None:
            if not t > self._t_prev:
                raise InputError(
                    f"t = {t!r} s: expected a time after the previous row's {self._t_prev!r} s"
                )
            if t - self._t_prev > MAX_STEP_S:
                raise InputError(
                    f"t = {t!r} s: {t - self._t_prev:.6g} s after the previous row (more than "
                    f"{MAX_STEP_S:.0e} s: a bad time stamp?)"
                )
        try:
            if type(q_wxyz) in (tuple, list) and len(q_wxyz) == 4:
                w, x, y, z = map(float, q_wxyz)
            else:
                arr = np.asarray(q_wxyz, dtype=float)
                if arr.shape != (4,):
                    raise InputError(f"q: expected 4 numbers w x y z, got shape {arr.shape}")
                w, x, y, z = arr.tolist()
        except (TypeError, ValueError):
            raise InputError(f"q: expected 4 numbers w x y z, got {q_wxyz!r}") from None
        norm = math.sqrt(w * w + x * x + y * y + z * z)
        if not math.isfinite(norm) or abs(norm - 1.0) > NORM_TOLERANCE:
            raise InputError(
                f"q: expected a unit quaternion (norm 1 within {NORM_TOLERANCE}), got norm "
                f"{norm:.6g}"
            )
        return t, (w / norm, x / norm, y / norm, z / norm)

    def _start(self, t: float, q: tuple[float, ...], z: tuple[float, float, float]) -> None:
        self.t0_s = t
        self.matcher.push(0.0, z)
        psi = self.matcher.nearest_phase(z)
        self._step_dmp(0.0, psi)
        self._psi = psi
        cq = self.model.phase_output(self._state, self._rate)[0]
        r = quat.log(quat.multiply(np.asarray(q), quat.conjugate(cq)))
        self._blend = tuple(map(float, r))
        size = 2.0 * float(np.linalg.norm(r))  # the rotation angle
        self._blend_t0 = t
        self._blend_s = max(
            BLEND_MIN_CYCLES * self.period_s, 1.5 * size / (BLEND_SPEED * self.max_speed)
        )

    def _advance(self, t: float, z: tuple[float, float, float]) -> None:
        t_prev = self._t_prev - self.t0_s
        t_rel = t - self.t0_s
        dt = t_rel - t_prev
        m = self.matcher
        period = self.rhythm_period_s
        if dt > max(0.25 * period, 20.0 * m.step_s if m.step_s == m.step_s else 0.0):
            m.reset()  # a window must not interpolate across the gap
            self._forget_estimate()
        start = self._psi
        self._play(t_prev, dt)
        self._step_dmp(start, self._psi - start)
        self._psi %= TWO_PI
        m.push(t_rel, z)
        if t_rel >= self._next_update:
            self._update(t_rel)

    def _play(self, t0: float, dt: float) -> None:
        """Integrate the played phase and its rate from ``t0`` over ``dt`` seconds (relative to
        the first row)."""
        period = TWO_PI / max(self._rate, self._keep, self._omega_m * FREQUENCY_RANGE[0])
        if dt <= period / PLAY_SUBSTEPS:  # one step: the common case
            rate = self._rate
            target = self._target(t0, 0.0, self._psi)
            a = SLEW * max(rate, target, self._keep) ** 2 * dt
            new = rate + min(max(target - rate, -a), a)
            self._psi += 0.5 * (rate + new) * dt
            self._rate = new
            return
        h = period / PLAY_SUBSTEPS
        n = math.ceil(dt / h - 1e-9)
        limit = int(MAX_GAP_CYCLES * PLAY_SUBSTEPS)
        steps = min(n, limit)
        psi, rate = self._psi, self._rate
        done = 0.0
        for i in range(steps):
            hi = h if i < steps - 1 or n > steps else dt - done
            target = self._target(t0 + done, done, psi)
            a = SLEW * max(rate, target, self._keep) ** 2 * hi
            new = rate + min(max(target - rate, -a), a)
            psi += 0.5 * (rate + new) * hi
            rate = new
            done += hi
        if done < dt:  # a long gap: the rest at the rate reached (at rest, or the kept rhythm)
            psi += rate * (dt - done)
        self._psi, self._rate = psi, rate

    def _target(self, t: float, into: float, psi: float) -> float:
        """The rate the phase is slewed towards at time ``t`` (``into`` seconds after the last
        row), the played phase being ``psi``."""
        est = self._est
        silent = into > 0.5 * self._period_now  # no input for half a period
        if self._stopped or silent:
            return 0.0 if self.on_stop == "hold" else self._keep
        if not self._driving or t - est.t_end > 0.5 * TWO_PI / est.omega:
            return self._keep
        error = (est.psi + est.omega * (t - est.t_end) - psi + math.pi) % TWO_PI - math.pi
        want = est.omega * (1.0 + LOOP_GAIN * error)
        return min(max(want, 0.0), 2.0 * est.omega, self._cap)

    def _drives(self, est: CycleMatch) -> bool:
        if est.whole:
            # Before a model period has been seen only rhythms faster than the model's fit in
            # the history, and a harmonic of the input can explain much of it: closer matches
            # only then.
            need = LOCK_R2 if self.matcher.seen_s < self.period_s else USE_R2
            return est.r2 >= need and DRIVE_GAIN[0] <= est.gain <= DRIVE_GAIN[1]
        return est.residual <= START_RESIDUAL

    def _update(self, t: float) -> None:
        m = self.matcher
        self._updates += 1
        new = None
        raw = self._raw
        if raw is not None and raw.whole and raw.r2 >= USE_R2:
            new = m.match(around=raw.omega)
        if new is None or new.r2 < LOCK_R2 or self._updates % GLOBAL_EVERY == 0:
            wide = m.match()
            if wide is not None and (new is None or wide.r2 > new.r2 + 0.02):
                new = wide
        if m.seen_s < START_CYCLES * self.period_s:
            # Until a cycle of the slowest rhythm has been seen, a start-up match at the model's
            # frequency competes on its residual (uncentred, so the stricter of the two): a
            # harmonic can explain much of a short past.
            start = m.start_match(self._keep)
            if start is not None and (
                new is None or new.r2 < USE_R2 or start.residual < new.residual
            ):
                new = start
        if new is not None:
            self._raw = new
            if new.whole and new.r2 >= LOCK_R2:
                if self._rates and abs(new.omega / self._rates[-1][1] - 1.0) > LOCK_STEADY:
                    self._rates.clear()  # another rhythm, not a drift of this one
                self._rates.append((new.t_end, new.omega))
                while self._rates and self._rates[0][0] < t - TWO_PI / new.omega:
                    self._rates.popleft()
            if new.whole:
                new = self._trended(new)
                if new.r2 >= LOCK_R2 and LOCK_GAIN[0] <= new.gain <= LOCK_GAIN[1]:
                    self._keep = new.omega  # the rhythm kept: only from a close match
            self._est = new
        est = self._est
        self._driving = est is not None and self._drives(est)
        self._period_now = TWO_PI / est.omega if self._driving and est.whole else self.period_s
        self._matching = (
            est is not None
            and est.whole
            and est.r2 >= LOCK_R2
            and LOCK_GAIN[0] <= est.gain <= LOCK_GAIN[1]
            and est.residual <= LOCK_RESIDUAL
            and est.samples_per_cycle >= LOCK_SAMPLES
            and self._steady(est)
        )
        spread, covered = m.motion(0.5 * self._period_now)
        still = covered >= 0.4 * self._period_now and spread <= self._still
        if self._stopped and not still:
            # The rhythm resumes: its phase is acquired afresh from the rows since, as at the
            # start (a window holding the still part and the motion matches neither).
            m.reset()
            self._forget_estimate()
        self._stopped = still
        rate = self._est.omega if self._est is not None else self._omega_m
        self._next_update = t + TWO_PI / rate / UPDATES_PER_CYCLE

    def _forget_estimate(self) -> None:
        self._est = self._raw = None
        self._driving = self._matching = False
        self._period_now = self.period_s
        self._rates.clear()
        self._next_update = -math.inf

    def _trended(self, est: CycleMatch) -> CycleMatch:
        """The estimate carried to its window's end on a changing rhythm: a window's frequency
        is its mean over the window (half a window late) and its phase lags the end by ``dOmega/dt
        W^2 / 12`` (a straight line fitted to a parabola), with ``dOmega/dt`` the slope of the
        last cycle's estimates (the correction held within a quarter of the frequency)."""
        rates = self._rates
        window = TWO_PI / est.omega
        if len(rates) < 6 or rates[-1][0] - rates[0][0] < 0.5 * window:
            return est
        t = np.fromiter((r[0] for r in rates), float, len(rates))
        w = np.fromiter((r[1] for r in rates), float, len(rates))
        t = t - t.mean()
        w = w - w.mean()
        slope = float(t @ w / (t @ t))
        if float(np.std(w - slope * t)) > TREND_SCATTER * est.omega:
            return est  # not a smooth drift (an estimate still settling)
        change = min(max(slope * 0.5 * window, -0.25 * est.omega), 0.25 * est.omega)
        slope = change / (0.5 * window)
        return replace(
            est,
            omega=est.omega + change,
            psi=(est.psi + TREND_PHASE * slope * window * window) % TWO_PI,
        )

    @property
    def rhythm_period_s(self) -> float:
        """The input rhythm's period (s): the estimate's, or the model's before one."""
        return self._period_now

    @property
    def frequency_hz(self) -> float:
        """The rate the model's phase is played at (cycles per second; 0 at rest)."""
        return self._rate / TWO_PI

    @property
    def stopped(self) -> bool:
        """Whether the input has been still for half a period."""
        return self._stopped


def _least_half_spread(zeta: np.ndarray) -> float:
    """The least RMS deviation from its mean over any half cycle of a cycle ``zeta`` (n, 3)."""
    n = len(zeta)
    step = max(1, n // 64)
    half = n // 2
    doubled = np.vstack([zeta, zeta])
    best = math.inf
    for i in range(0, n, step):
        part = doubled[i : i + half]
        best = min(best, math.sqrt(float(np.sum(np.var(part, axis=0)))))
    return best
