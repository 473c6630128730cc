"""When a follower says ``locked``: the input matches the model at the estimated phase,
steadily, for a quarter of a cycle; lost at once."""

from __future__ import annotations

import math

import numpy as np

from pdmp_cli.core.online.tuning import (
    LOCK_AFTER,
    LOCK_MISFIT,
    LOCK_PHASE,
    LOCK_STEADY,
    MISFIT_CYCLES,
    MISFIT_SAMPLES,
    TWO_PI,
)
from pdmp_cli.core.rhythm.cycle_match import CycleMatch


class LockTracking:
    """A :class:`~pdmp_cli.core.online.follow.Follower`'s lock tracking, mixed into it (it reads
    the follower's state)."""

    def _track_lock(self, t: float) -> None:
        est = self._est
        locked = False
        if self._matching and not self._stopped and not self._absent:
            age = (t - self.t0_s) - est.t_end
            psi = est.psi + est.omega * age
            phase_error = abs((psi - self._psi + math.pi) % TWO_PI - math.pi)
            # The input now against the model at the estimated phase (the window's centre and
            # gain): a sample leaving the rhythm shows here before the window's fit sees it.
            self._since_misfit += self._dt
            if self._since_misfit * est.omega >= TWO_PI / MISFIT_SAMPLES:
                d = self.matcher.deviation_at(psi)
                c, g, z = est.centre, est.gain, self._z
                miss = (
                    (z[0] - c[0] - g * d[0]) ** 2
                    + (z[1] - c[1] - g * d[1]) ** 2
                    + (z[2] - c[2] - g * d[2]) ** 2
                ) / (g * self.matcher.sigma) ** 2
                a = min(1.0, self._since_misfit * est.omega / (TWO_PI * MISFIT_CYCLES))
                self._misfit += a * (miss - self._misfit)
                self._since_misfit = 0.0
            holds = (
                age <= 0.125 * TWO_PI / est.omega
                and phase_error <= LOCK_PHASE
                and t - self._blend_t0 >= self._blend_s
                and self._misfit <= LOCK_MISFIT**2
            )
            if not holds:
                self._holds_since = None
            elif self._holds_since is None:
                self._holds_since = t
            # Gained once it has held for LOCK_AFTER of a cycle (no flicker), lost at once.
            locked = holds and (
                self.locked or (t - self._holds_since) * est.omega >= TWO_PI * LOCK_AFTER
            )
        else:
            self._misfit = LOCK_MISFIT**2  # earned again from here
            self._holds_since = None
        if locked:
            self.locked_rows += 1
            if not self.locked:
                self.locked_since_s = t
                if self.first_locked_s is None:
                    self.first_locked_s = t
                self.lock_spans += 1
        elif self.locked:
            self.last_unlocked_s = t
            self.locked_since_s = None
        self.locked = locked

    def _steady(self, est: CycleMatch) -> bool:
        rates = self._rates
        half = 0.5 * TWO_PI / est.omega
        if len(rates) < 4 or rates[-1][0] - rates[0][0] < 0.9 * half:
            return False
        recent = [(t, w) for t, w in rates if t >= rates[-1][0] - half]
        if len(recent) < 3:
            return False
        # Steady: the estimates lie near their straight line (a drifting rhythm is steady, a
        # jumping one is not).
        ts = np.array([r[0] for r in recent])
        ws = np.array([r[1] for r in recent])
        ts -= ts.mean()
        slope = float(ts @ (ws - ws.mean()) / max(float(ts @ ts), 1e-300))
        scatter = np.abs(ws - ws.mean() - slope * ts)
        return float(scatter.max()) <= LOCK_STEADY * est.omega
