"""Following a live rhythm: the adaptive oscillator drives a fitted model, one input row at a time.

Per input orientation ``q(t)``:

1. Project it on the model's rhythm: ``u = <Log(q * conj(c)) - zeta_bar, d> / sigma``, where
   ``c`` is the model's tangent centre (RMP ``mu``, QP goal ``g``) and ``zeta_bar``, ``d`` and
   ``sigma`` the mean, first principal direction and standard deviation of the model's own limit
   cycle in that chart: a scalar of unit size carrying the rhythm, normalised by the model, not by
   the input (which a live stream cannot know in advance).
2. Feed it to the :class:`~pdmp_cli.core.phase.AdaptiveOscillator` (the paper's K, M, eta), run in
   time measured in model periods and started at the model's frequency; its frequency is held
   within [1/4, 4] of the model's.
3. Align the oscillator's phase with the model's: the oscillator learns the input as a Fourier
   series ``U(phi)``; the model's cycle has its own series ``u_m(psi)``; the offset ``delta`` that
   best matches ``u_m(phi + delta)`` to ``U(phi)`` (least squares over the harmonics) is kept up
   to date as the rhythm drifts, once the oscillator has learned a fifth of the model's waveform.
4. Step the DMP *in phase* by the phase the oscillator advanced (every DMP term is proportional to
   Omega: at any speed it is the same system in phase), with the forcing term read at
   ``phi_osc + delta``: unit quaternions by construction (RMP: ``Exp(y) * mu``; QP: RKMK4 on S^3).

The output is the model's state, its phase ``phi_osc + delta`` (mod 2 pi) and the oscillator's
frequency; ``lead_s`` gives the state that far ahead (the model's cycle carried forward by
``Omega lead_s`` from the current state's offset to it): delay compensation for a controller.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from pdmp_cli.core import quaternion as quat
from pdmp_cli.core import scalar
from pdmp_cli.core.errors import InputError
from pdmp_cli.core.phase import AdaptiveOscillator
from pdmp_cli.core.quaternion_dmp import PeriodicQuaternionDmp

__all__ = ["FollowState", "Follower"]

TWO_PI = 2.0 * math.pi

FORCING_TABLE = 16384
"""Phase samples per cycle of the forcing table a follower interpolates."""

WAVE_TABLE = 4096
"""Phase samples per cycle of the model's projected waveform, for the offset's refinement."""

STIFFNESS_TABLE = 4096
"""Phase samples per cycle of a carried stiffness profile's limit cycle (tangent coordinates,
linearly interpolated: within ~1e-6, affine-invariant, of the cycle for the sample profile)."""

HISTORY_STEP = TWO_PI / 256
"""Phase between two kept (time, phase) points of the frequency estimate's history."""

ALIGN_EVERY = TWO_PI / 64
"""Phase (rad) between two updates of the phase offset: a rhythm's offset changes over cycles."""

OSCILLATOR_STEP = 0.0025
"""Largest oscillator Euler step, in model periods (4 per row at 100 Hz for a 1 s rhythm)."""

PHASE_STEP = 0.02
"""Largest DMP integration step in phase (rad): ``sqrt(alpha_z beta_z) * 0.02 = 0.48`` at the
defaults, where classical Runge-Kutta is accurate to ~1e-6 of the step's motion."""

MAX_GAP_CYCLES = 4.0
"""A time gap longer than this many model periods is stepped as this many cycles (plus the
remainder of the phase): the DMP has converged to its cycle well before."""

FREQUENCY_RANGE = (0.25, 4.0)
"""The oscillator's frequency is held within this range of multiples of the model's."""

ALIGN_FROM = 0.2
"""The phase offset is measured once the oscillator's learned waveform holds this fraction of the
model's waveform energy."""

TRIM_RATE = 1.0
"""Gain of the offset's refinement on the input, per model period (a time constant of about one
period)."""

MAX_TRIM_STEP = 0.05
"""Largest change of that refinement per input row (rad)."""

LOCK_ERROR = 0.2
"""Locked once aligned and while the oscillator's prediction error variance, over about the last
period, is below this fraction of the input's variance."""


@dataclass(slots=True)
class FollowState:
    """A follower's output for one input row.

    Attributes
    ----------
    t_s : float, the input's time (seconds)
    phase : float, the model's phase being played, rad in [0, 2 pi)
    frequency_hz : float, the oscillator's frequency
    q_wxyz : ndarray, shape (4,), unit quaternion w x y z
    omega : ndarray, shape (3,), world-frame angular velocity, rad/s
    p_xyz : ndarray, shape (3,), metres, or None for an orientation model
    locked : bool, whether the oscillator has locked onto the input (see :data:`LOCK_ERROR`)
    stiffness : ndarray, shape (n, n), or None: the stiffness profile the model carries, on its
        limit cycle at ``phase`` (see :data:`STIFFNESS_TABLE`)
    """

    t_s: float
    phase: float
    frequency_hz: float
    q_wxyz: np.ndarray
    omega: np.ndarray
    p_xyz: np.ndarray | None
    locked: bool
    stiffness: np.ndarray | None = None


class Follower:
    """Drive a fitted model from a live orientation signal.

    Parameters
    ----------
    model : a fitted ``RmpDmp`` or ``QpDmp`` (any :class:`PeriodicQuaternionDmp`)
    k, m, eta : the adaptive oscillator's coupling gain, Fourier terms and learning rate
    lead_s : seconds ahead to output (0: the current state), at most one model period
    cycle_samples : samples of the model's cycle kept for the projection and the lead

    Examples
    --------
    >>> follower = Follower(model)                      # doctest: +SKIP
    >>> for t, q in stream:                             # doctest: +SKIP
    ...     out = follower.step(t, q)                   # out.q_wxyz, out.phase, out.frequency_hz
    """

    def __init__(
        self,
        model: PeriodicQuaternionDmp,
        *,
        k: float = 10.0,
        m: int = 10,
        eta: float = 2.0,
        lead_s: float = 0.0,
        cycle_samples: int = 1024,
    ) -> None:
        if not isinstance(model, PeriodicQuaternionDmp):
            raise InputError(
                f"model: expected an orientation model (rmp, qp) to follow, got "
                f"{getattr(model, 'method', type(model).__name__)}"
            )
        model._check_fitted()
        if int(m) != m or m < 1:
            raise InputError(f"m: following needs at least one Fourier term (M >= 1), got {m!r}")
        period = float(model.period_)
        if not (math.isfinite(lead_s) and 0.0 <= lead_s <= period):
            raise InputError(
                f"lead: expected 0 to one model period ({period:.6g} s) of seconds, got {lead_s!r}"
            )
        self.model = model
        self.period_s = period
        self.lead_s = float(lead_s)
        self.oscillator = AdaptiveOscillator(TWO_PI, k=k, m=m, eta=eta)
        # The model's limit cycle, uniform in phase: the projection, the alignment and the lead.
        cycle = model.rollout(n_samples=cycle_samples, dt=period / cycle_samples)
        self._cycle_q = cycle.q_wxyz
        self._cycle_w = cycle.omega * (period / TWO_PI)  # per radian of phase
        self._cycle_p = cycle.p_xyz
        self._stiffness_xi: np.ndarray | None = None
        carried = getattr(model, "stiffness_", None)
        if carried is not None:
            (piece,) = carried.rollout_stream(
                n_samples=STIFFNESS_TABLE + 1, dt=period / STIFFNESS_TABLE, chunk_samples=1 << 20
            )
            self._stiffness_xi = piece.xi  # phase 0 .. 2 pi inclusive
            self._stiffness_root = carried.root_
        self._centre = model._frame_reference()
        zeta = quat.log_mu(self._cycle_q, self._centre)
        self._zeta_mean = zeta.mean(axis=0)
        centred = zeta - self._zeta_mean
        direction = np.linalg.svd(centred, full_matrices=False)[2][0]
        u_model = centred @ direction
        self._sigma = float(np.std(u_model)) or 1.0
        self._centre_floats = tuple(map(float, self._centre))
        self._zeta_mean_floats = tuple(map(float, self._zeta_mean))
        self._direction_floats = tuple(map(float, direction))
        harmonics = np.arange(1, int(m) + 1)
        spectrum = np.fft.rfft(u_model / self._sigma)
        self._model_series = 2.0 * spectrum[1 : int(m) + 1] / cycle_samples  # M_c, c = 1..M
        self._model_series = np.pad(self._model_series, (0, int(m) - len(self._model_series)))
        grid = TWO_PI * np.arange(256) / 256
        self._shift_grid = grid
        self._shifts = np.exp(1j * np.outer(harmonics, grid))  # e^{i c delta}, (M, 256)
        self._model_energy = float(np.sum(np.abs(self._model_series) ** 2))
        self._slope_energy = 0.5 * float(np.sum((harmonics * np.abs(self._model_series)) ** 2))
        # The model's waveform u_m(psi) = Re sum M_c e^{i c psi} and its slope, tabulated.
        wave_grid = TWO_PI * np.arange(WAVE_TABLE + 1) / WAVE_TABLE
        z = self._model_series[None, :] * np.exp(1j * np.outer(wave_grid, harmonics))
        self._wave = z.real.sum(axis=1).tolist()
        self._wave_slope = (-(z.imag @ harmonics)).tolist()
        self._wave_scale = WAVE_TABLE / TWO_PI
        # The forcing terms on a fine phase grid (one extra row closes the cycle): linear
        # interpolation is within ~3e-6 of the exact forcing, far below the fit's error.
        grid = TWO_PI * np.arange(FORCING_TABLE + 1) / FORCING_TABLE
        table = model.phase_forcing(grid)
        self._table_width = table.shape[1]
        self._table_scale = FORCING_TABLE / TWO_PI
        # State: a list of floats, or an array the compiled stepper advances in place.
        self._state = model.phase_state()
        self._state_array = np.array(self._state)
        self._table_array = np.ascontiguousarray(table)
        self._stepper = model.phase_stepper(self._state_array, self._table_array)
        # The reference path (no compiled kernels) reads the table as floats.
        self._table = table.ravel().tolist() if self._stepper is None else []
        self._since_align = 0.0
        self._delta = 0.0  # the waveform match's offset
        self._trim = 0.0  # its refinement on the input (see _update_trim)
        self._aligned = False
        self._t_prev: float | None = None
        self._q_prev: tuple[float, ...] | None = None
        self._error_var = 1.0
        self._input_var = 1.0
        self._history: deque[tuple[float, float]] = deque()  # (t, psi), the last two periods
        self._psi_now = 0.0
        self.locked_since_s: float | None = None
        self.rows = 0

    # -- one input row ----------------------------------------------------------------------------
    def step(self, t_s: float, q_wxyz: np.ndarray) -> FollowState:
        """Take the input orientation ``q_wxyz`` (4,) w x y z at time ``t_s`` (seconds,
        increasing) and return the followed state."""
        q = tuple(map(float, q_wxyz))
        t_s = float(t_s)
        ref = self._centre_floats if self._q_prev is None else self._q_prev
        if q[0] * ref[0] + q[1] * ref[1] + q[2] * ref[2] + q[3] * ref[3] < 0.0:
            q = (-q[0], -q[1], -q[2], -q[3])  # the input's sign continuity (Assumption 1)
        if self._t_prev is not None:
            dt = t_s - self._t_prev
            if not dt > 0.0:
                raise InputError(
                    f"t = {t_s!r} s: expected a time after the previous row's {self._t_prev!r} s"
                )
            self._advance(q, dt)
        self._t_prev, self._q_prev = t_s, q
        self.rows += 1
        return self._output(t_s)

    def _advance(self, q: tuple[float, ...], dt: float) -> None:
        osc = self.oscillator
        lx, ly, lz = scalar.log_relative(q, self._centre_floats)
        mx, my, mz = self._zeta_mean_floats
        dx, dy, dz = self._direction_floats
        u = ((lx - mx) * dx + (ly - my) * dy + (lz - mz) * dz) / self._sigma
        scaled = dt / self.period_s  # the oscillator runs in model periods
        learned = min(scaled, MAX_GAP_CYCLES)
        start = osc.phi + self._delta + self._trim
        osc.step(u, learned, max(1, math.ceil(learned / OSCILLATOR_STEP)))
        lo, hi = FREQUENCY_RANGE
        osc.big_omega = min(max(osc.big_omega, lo * TWO_PI), hi * TWO_PI)
        osc.phi += osc.big_omega * (scaled - learned)  # a long gap: free-running past the limit
        self._since_align += osc.big_omega * learned
        if self._since_align >= ALIGN_EVERY or not self._aligned:
            self._update_alignment()
            self._since_align = 0.0
        self._update_trim(u, learned)
        self._track_lock(u, osc.error, learned)
        end = osc.phi + self._delta + self._trim  # the model's phase psi
        self._psi_now = end
        history = self._history
        if not history or end - history[-1][1] >= HISTORY_STEP:
            t_now = self._t_prev + dt
            history.append((t_now, end))
            window = 2.0 * self.period_s * TWO_PI / osc.big_omega  # two periods of the rhythm
            while len(history) > 2 and history[1][0] <= t_now - window:
                history.popleft()
        # The DMP steps along psi, never backwards (within a cycle the coupling term can turn phi
        # back briefly: the DMP then holds its state); after a long gap it steps MAX_GAP_CYCLES
        # cycles and the remainder, having long converged to its cycle by then.
        advance = end - start
        if advance <= 0.0:
            return
        limit = TWO_PI * MAX_GAP_CYCLES
        if advance > limit:
            advance = limit + (advance - limit) % TWO_PI
        n = max(1, math.ceil(advance / PHASE_STEP))
        if self._stepper is not None:
            self._stepper(end - advance, advance / (2 * n), n, advance / n)
            self._state = self._state_array.tolist()
            return
        self._state = self.model.phase_step(
            self._state, self._forcing(end - advance, advance / (2 * n), 2 * n + 1), advance / n
        )

    def _forcing(self, first: float, spacing: float, count: int) -> list[list[float]]:
        """The model's forcing at ``count`` phases from ``first``, ``spacing`` apart, linearly
        interpolated in its table."""
        table, d, scale = self._table, self._table_width, self._table_scale
        rows = []
        for j in range(count):
            x = ((first + j * spacing) % TWO_PI) * scale
            i = int(x)
            a = x - i
            lo = i * d
            rows.append([table[lo + c] + a * (table[lo + d + c] - table[lo + c]) for c in range(d)])
        return rows

    def _update_alignment(self) -> None:
        osc = self.oscillator
        series = osc.series[1:]  # O_c: U(phi) = Re sum O_c e^{i c phi}
        if not self._aligned:
            if float(np.sum(np.abs(series) ** 2)) < ALIGN_FROM * self._model_energy:
                return
            self._aligned = True
            self._history.clear()  # the phase jumps to the model's once: no rate across it
        score = np.real((np.conj(series) * self._model_series) @ self._shifts)
        j = int(np.argmax(score))
        y0, y1, y2 = score[j - 1], score[j], score[(j + 1) % len(score)]
        denom = y0 - 2.0 * y1 + y2
        frac = 0.5 * (y0 - y2) / denom if denom < 0.0 else 0.0
        delta = self._shift_grid[j] + frac * (TWO_PI / len(score))
        # Keep delta continuous (unwrapped) so the forcing phase does not jump by 2 pi.
        self._delta = self._delta + (delta - self._delta + math.pi) % TWO_PI - math.pi

    def _update_trim(self, u: float, cycles: float) -> None:
        """Refine the offset on the input itself: a slow loop drives ``u - u_m(psi)`` towards 0
        along ``u_m'(psi)`` (least squares over about a period), removing the bias the
        oscillator's own phase ripple leaves in the waveform match."""
        if not self._aligned:
            return
        psi = self.oscillator.phi + self._delta + self._trim
        x = (psi % TWO_PI) * self._wave_scale
        j = int(x)
        a = x - j
        u_m = self._wave[j] + a * (self._wave[j + 1] - self._wave[j])
        slope = self._wave_slope[j] + a * (self._wave_slope[j + 1] - self._wave_slope[j])
        change = TRIM_RATE * cycles * (u - u_m) * slope / self._slope_energy
        self._trim += min(max(change, -MAX_TRIM_STEP), MAX_TRIM_STEP)

    def _track_lock(self, u: float, error: float, cycles: float) -> None:
        # Exponential averages over about one model period.
        a = min(1.0, cycles)
        self._error_var += a * (error * error - self._error_var)
        self._input_var += a * (u * u - self._input_var)
        locked = self._aligned and self._error_var < LOCK_ERROR * self._input_var
        if not locked:
            self.locked_since_s = None
        elif self.locked_since_s is None and self._t_prev is not None:
            self.locked_since_s = self._t_prev

    # -- output -----------------------------------------------------------------------------------
    @property
    def frequency_hz(self) -> float:
        """The rhythm's frequency: the model phase's mean rate over the last period (the
        oscillator's own Omega lags a changing frequency; the phase it plays does not), or the
        oscillator's Omega before a period has passed."""
        h = self._history
        if len(h) < 5 or h[-1][0] - h[0][0] < 1.5 * self.period_s:
            return self.oscillator.big_omega / (TWO_PI * self.period_s)
        (t0, p0), (t1, p1) = h[0], h[len(h) // 2]
        t2, p2 = self._t_prev, self._psi_now
        # The mean rates over the last two periods (whole cycles: the coupling's ripple within a
        # cycle averages out), extrapolated linearly to now: a rhythm that speeds up is not
        # reported half a period late.
        first, second = (p1 - p0) / (t1 - t0), (p2 - p1) / (t2 - t1)
        rate = second + (second - first) * 0.5 * (t2 - t1) / (0.5 * (t2 - t0))
        lo, hi = FREQUENCY_RANGE
        return min(max(rate, lo * TWO_PI / self.period_s), hi * TWO_PI / self.period_s) / TWO_PI

    def _output(self, t_s: float) -> FollowState:
        frequency = self.frequency_hz
        big_omega = TWO_PI * frequency  # rad/s
        phase = self.oscillator.phi + self._delta + self._trim
        q, omega, p = self.model.phase_output(self._state, big_omega)
        if self.lead_s > 0.0:
            ahead = phase + big_omega * self.lead_s
            now_q, _, now_p = self._cycle_at(phase)
            then_q, then_w, then_p = self._cycle_at(ahead)
            offset = quat.multiply(q, quat.conjugate(now_q))  # the state's offset to the cycle
            q = quat.multiply(offset, then_q)
            omega = quat.rotate_vectors(offset, big_omega * then_w)
            if p is not None and now_p is not None and then_p is not None:
                p = p + then_p - now_p
            phase = ahead
        return FollowState(
            t_s=t_s,
            phase=phase % TWO_PI,
            frequency_hz=frequency,
            q_wxyz=q,
            omega=omega,
            p_xyz=p,
            locked=self.locked_since_s is not None,
            stiffness=None if self._stiffness_xi is None else self._stiffness_at(phase),
        )

    def _stiffness_at(self, phase: float) -> np.ndarray:
        """The carried stiffness on its limit cycle at ``phase`` (n, n)."""
        from pdmp_cli.core.spd import exp_at

        x = (phase % TWO_PI) / TWO_PI * STIFFNESS_TABLE
        j = min(int(x), STIFFNESS_TABLE - 1)
        a = x - j
        xi = (1.0 - a) * self._stiffness_xi[j] + a * self._stiffness_xi[j + 1]
        return exp_at(self._stiffness_root, xi[None])[0]

    def _cycle_at(self, phase: float) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """The model's cycle at ``phase``: q (4,), angular velocity per radian (3,), p (3,)."""
        m = len(self._cycle_q)
        x = (phase % TWO_PI) / TWO_PI * m
        j = int(x) % m
        j1 = (j + 1) % m
        a = x - int(x)
        q0, q1 = self._cycle_q[j], self._cycle_q[j1]
        q1 = q1 if float(q0 @ q1) >= 0.0 else -q1
        q = quat.normalize((1.0 - a) * q0 + a * q1)
        w = (1.0 - a) * self._cycle_w[j] + a * self._cycle_w[j1]
        p = None
        if self._cycle_p is not None:
            p = (1.0 - a) * self._cycle_p[j] + a * self._cycle_p[j1]
        return q, w, p
