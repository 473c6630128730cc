"""The half of a follower that touches the model: the DMP stepped in phase along the played
phase, and the output row (the lead, the start's blend, a carried stiffness)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pdmp_cli.core.errors import InputError
from pdmp_cli.core.online.tuning import LEAD_SLEW, MAX_GAP_CYCLES, STIFFNESS_TABLE, TWO_PI
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.core.rotations import scalar


@dataclass(slots=True)
class FollowState:
    """A follower's output for one input row.

    Attributes
    ----------
    t_s : float, the input's time (seconds)
    phase : float, the model's phase being played, rad in [0, 2 pi)
    frequency_hz : float, the rate the phase is played at (cycles per second; 0 at rest)
    q_wxyz : ndarray, shape (4,), unit quaternion w x y z
    omega : ndarray, shape (3,), world-frame angular velocity, rad/s
    p_xyz : ndarray, shape (3,), metres, or None for an orientation model
    locked : bool, whether the output is in step with an input that matches the model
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


class Playback:
    """A :class:`~pdmp_cli.core.online.follow.Follower`'s stepping and output, mixed into it (it
    reads the follower's state)."""

    # -- the DMP ----------------------------------------------------------------------------------
    def _step_dmp(self, start: float, advance: float) -> None:
        """Step the DMP in phase from ``start`` by ``advance`` rad (>= 0)."""
        if not advance > 0.0:
            return
        limit = TWO_PI * MAX_GAP_CYCLES
        end = start + advance
        if advance > limit:
            advance = limit + (advance - limit) % TWO_PI
        n = max(1, math.ceil(advance / self._phase_step))
        first = (end - advance) % TWO_PI
        if self._stepper is not None:
            self._stepper(first, advance / (2 * n), n, advance / n)
            self._state = self._state_array.tolist()
            return
        self._state = self.model.phase_step(
            self._state, self._forcing(first, advance / (2 * n), 2 * n + 1), advance / n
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

    # -- output -----------------------------------------------------------------------------------
    def _output(self, t_s: float) -> FollowState:
        rate = self._rate
        phase = self._psi
        q, omega, p = self.model.phase_output(self._state, rate)
        if not math.isfinite(float(q @ q) + float(omega @ omega)):
            raise InputError(
                f"t = {t_s!r} s: the model's integration diverged (alpha_z "
                f"{self.model.hp_['alpha_z']:g}); the rows before this one were written"
            )
        if self.lead_s > 0.0:
            # The lead's phase offset moves towards rate * lead at most LEAD_SLEW times the
            # rhythm's own rate, so a change of speed never throws the output ahead at once.
            dt = self._dt
            target = rate * self.lead_s
            room = LEAD_SLEW * max(rate, self._keep) * dt
            change = min(max(target - self._lead, -room), room) if dt > 0.0 else 0.0
            if self.rows <= 1:
                change = target - self._lead  # the first row starts at its lead
            self._lead += change
            lead_rate = change / dt if dt > 0.0 else 0.0
            ahead = phase + self._lead
            now_q, _, now_p = self._cycle_at(phase)
            then_q, then_w, then_p = self._cycle_at(ahead)
            offset = quat.multiply(q, quat.conjugate(now_q))  # the state's offset to the cycle
            q = quat.multiply(offset, then_q)
            omega = quat.rotate_vectors(offset, (rate + lead_rate) * then_w)
            if p is not None and now_p is not None and then_p is not None:
                p = p + then_p - now_p
            phase = ahead
        s = (t_s - self._blend_t0) / self._blend_s
        if s < 1.0:
            b = 1.0 - s * s * (3.0 - 2.0 * s)
            db = -6.0 * s * (1.0 - s) / self._blend_s
            r = self._blend
            y = (b * r[0], b * r[1], b * r[2])
            turn = np.array(scalar.exp_times(y, (1.0, 0.0, 0.0, 0.0)))
            q = quat.multiply(turn, q)
            omega = np.array(
                scalar.tangent_angular_velocity(y, (db * r[0], db * r[1], db * r[2]))
            ) + quat.rotate_vectors(turn, omega)
        return FollowState(
            t_s=t_s,
            phase=phase % TWO_PI,
            frequency_hz=rate / TWO_PI,
            q_wxyz=q,
            omega=omega,
            p_xyz=p,
            locked=self.locked,
            stiffness=None if self._stiffness_xi is None else self._stiffness_at(phase),
        )

    def _stiffness_at(self, phase: float) -> np.ndarray:
        """The carried stiffness on its limit cycle at ``phase`` (n, n)."""
        from pdmp_cli.core.methods.spd import exp_at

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
