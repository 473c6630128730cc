"""The phase and frequency of a live input, by matching its last cycle with a model's cycle.

A follower knows the waveform it plays, so it does not learn one: it asks, for a candidate
angular frequency ``Omega``, how well the input's last cycle at that frequency (``N`` samples
``x_k`` at ``t_end - k 2 pi / (Omega N)``, tangent coordinates at the model's centre, each
window centred) matches the model's centred cycle ``m(psi)`` shifted to end at phase ``psi``:

    S(psi) = sum_k <x_k, m(psi - 2 pi k / N)> = 2 Re sum_{c>=1} P_c e^{i c psi},
    P_c = <M_c, X_c>,   M_c the model's Fourier coefficients, X_c = DFT(x)_c

(the window spans one cycle, so the model's samples are uniform in phase whatever ``Omega``).
With ``sigma^2`` the model's mean squared deviation from its mean and ``E`` the window's
centred energy, the least-squares gain is ``s = S / (N sigma^2)``, the share of the window's
motion the shifted model explains ``R^2 = S^2 / (E N sigma^2)`` and the residual RMS ``sqrt(E (1
- R^2) / N)``. The estimate is the ``(psi, Omega)`` of largest ``S / sqrt(E)``: a grid of phases,
parabolic interpolation, Newton steps on ``S``; log-spaced frequencies and a parabola in
``log Omega``. Before a whole cycle of the slowest frequency has been seen, shorter windows at the
model's own frequency are matched uncentred (the start-up).

All times are seconds (floats, differences of the caller's stamps), phases rad, frequencies rad/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["CycleMatch", "CycleMatcher"]

TWO_PI = 2.0 * math.pi

WINDOW = 64
"""Samples of a candidate window (one cycle): harmonics up to 31 are resolved."""

HARMONICS = 24
"""Model harmonics the match uses."""

PHASE_GRID = 256
"""Phases of the coarse search, before interpolation and Newton steps."""

GLOBAL_CANDIDATES = 49
"""Log-spaced frequencies over the whole range in a global search (one is the model's own)."""

LOCAL_STEP = 0.02
"""Spacing (in log Omega) of the three candidates around the last estimate when tracking."""

HISTORY_PER_PERIOD = 512
"""Kept history samples per model period: faster inputs are averaged in time bins."""


@dataclass(frozen=True, slots=True)
class CycleMatch:
    """One estimate.

    Attributes
    ----------
    t_end : float, time the estimate refers to (s, the newest sample in its window)
    psi : float, the model's phase at ``t_end`` (rad, in [0, 2 pi))
    omega : float, angular frequency of the model's phase (rad/s)
    r2 : float, share of the window's centred motion the model explains (0..1)
    gain : float, the input's amplitude relative to the model's (least squares)
    residual : float, RMS of what the model leaves unexplained, relative to the model's RMS
        deviation from its mean (``sigma``)
    samples_per_cycle : float, input samples per cycle at ``omega``
    whole : bool, whether the window is a whole cycle (False: a start-up window, uncentred)
    centre : the input's mean tangent coordinates over the window (whole windows)
    """

    t_end: float
    psi: float
    omega: float
    r2: float
    gain: float
    residual: float
    samples_per_cycle: float
    whole: bool
    centre: tuple[float, float, float] = (0.0, 0.0, 0.0)


class CycleMatcher:
    """Keeps a bounded history of the input and matches it with a model's cycle.

    Parameters
    ----------
    zeta : ndarray, shape (n, 3), the model's cycle in tangent coordinates, uniform in phase over
        one cycle from phase 0 (``n >= 2 * HARMONICS + 2``)
    omega_model : float, the model's angular frequency (rad/s)
    frequency_range : (lo, hi), multiples of ``omega_model`` the estimate is held within
    """

    def __init__(
        self,
        zeta: np.ndarray,
        omega_model: float,
        frequency_range: tuple[float, float] = (0.25, 4.0),
    ) -> None:
        zeta = np.asarray(zeta, dtype=float)
        n = len(zeta)
        self.omega_model = float(omega_model)
        self.lo = frequency_range[0] * self.omega_model
        self.hi = frequency_range[1] * self.omega_model
        self._table = np.vstack([zeta, zeta[:1]])  # closed: phase 0 .. 2 pi inclusive
        self._table_list = self._table.tolist()
        self._model_mean = tuple(map(float, zeta.mean(axis=0)))
        self._table_scale = n / TWO_PI
        spectrum = np.fft.rfft(zeta, axis=0) / n  # M_c, c = 0.., (n // 2 + 1, 3)
        h = min(HARMONICS, n // 2 - 1)
        self._m = spectrum[1 : h + 1]  # (H, 3)
        self._h = h
        self._c = np.arange(1, h + 1, dtype=float)
        self._local = np.exp(LOCAL_STEP * np.arange(-1, 2))
        self.sigma = math.sqrt(2.0 * float(np.sum(np.abs(self._m) ** 2))) or 1.0
        self._grid = TWO_PI * np.arange(PHASE_GRID) / PHASE_GRID
        self._k = np.arange(WINDOW, dtype=float) / WINDOW  # window fractions, newest first
        self._global = self.omega_model * np.exp(
            np.linspace(
                math.log(frequency_range[0]), math.log(frequency_range[1]), GLOBAL_CANDIDATES
            )
        )
        self._global[np.argmin(np.abs(self._global - self.omega_model))] = self.omega_model
        # History: a double-written ring, so its newest ``cap`` samples are one slice.
        self.span_s = 1.25 * TWO_PI / self.lo  # one cycle of the slowest rhythm, and some
        self._bin_s = TWO_PI / self.omega_model / HISTORY_PER_PERIOD
        self._cap = math.ceil(self.span_s / self._bin_s) + 8
        self._t = np.zeros(2 * self._cap)
        self._z = np.zeros((2 * self._cap, 3))
        self._head = 0  # next write position in [0, cap)
        self._count = 0
        self._bin = [0.0, 0.0, 0.0, 0.0, 0]  # sums of t, x, y, z and the count
        self._last_pushed = -math.inf
        self.step_s = math.nan  # the input's typical step (s): an average over recent rows
        self._prev_t: float | None = None

    # -- the input ---------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the history (after a gap: a window must not interpolate across it)."""
        self._count = 0
        self._head = 0
        self._bin = [0.0, 0.0, 0.0, 0.0, 0]
        self._last_pushed = -math.inf
        self._prev_t = None

    def push(self, t: float, z: tuple[float, float, float]) -> None:
        """Add one input sample: time ``t`` (s) and tangent coordinates ``z``."""
        if self._prev_t is not None:
            dt = t - self._prev_t
            self.step_s = (
                dt if self.step_s != self.step_s else self.step_s + 0.05 * (dt - self.step_s)
            )
        self._prev_t = t
        b = self._bin
        b[0] += t
        b[1] += z[0]
        b[2] += z[1]
        b[3] += z[2]
        b[4] += 1
        if t - self._last_pushed < self._bin_s:
            return
        c = b[4]
        tm, row = b[0] / c, (b[1] / c, b[2] / c, b[3] / c)
        i = self._head
        self._t[i] = self._t[i + self._cap] = tm
        self._z[i] = self._z[i + self._cap] = row
        self._head = (i + 1) % self._cap
        self._count = min(self._count + 1, self._cap)
        self._last_pushed = t
        self._bin = [0.0, 0.0, 0.0, 0.0, 0]

    def history(self) -> tuple[np.ndarray, np.ndarray]:
        """The kept samples, oldest first: times (n,) and tangent coordinates (n, 3) (views)."""
        end = self._head + self._cap
        start = end - self._count
        return self._t[start:end], self._z[start:end]

    @property
    def seen_s(self) -> float:
        """Time the history spans (s)."""
        if self._count < 2:
            return 0.0
        t, _ = self.history()
        return float(t[-1] - t[0])

    def motion(self, seconds: float) -> tuple[float, float]:
        """The input's RMS deviation from its mean over the last ``seconds`` (relative to the
        model's ``sigma``) and the time those samples span."""
        t, z = self.history()
        if len(t) < 2:
            return math.inf, 0.0
        i = int(np.searchsorted(t, t[-1] - seconds))
        part = z[i:]
        if len(part) < 2:
            return math.inf, 0.0
        spread = math.sqrt(float(np.sum(np.var(part, axis=0))))
        return spread / self.sigma, float(t[-1] - t[i])

    # -- estimates ---------------------------------------------------------------------------------
    def match(self, around: float | None = None) -> CycleMatch | None:
        """The best whole-cycle match: among all frequencies (``around`` None), or three around
        ``around`` (rad/s). None when no candidate's cycle fits in the history."""
        t, z = self.history()
        if len(t) < 8:
            return None
        seen = float(t[-1] - t[0])
        if around is None:
            cand = self._global
        else:
            cand = around * self._local
            cand = cand[(cand >= self.lo * (1 - 1e-12)) & (cand <= self.hi * (1 + 1e-12))]
        cand = cand[TWO_PI / cand <= seen]
        if len(cand) == 0:
            return None
        score, psi, gain, energy = self._evaluate(t, z, cand)
        j = int(np.argmax(score))
        best, peak, frac, k = float(cand[j]), float(score[j]), 0.0, j
        if 0 < j < len(cand) - 1 and score[j] > 0:
            ya, yb, yc = score[j - 1 : j + 2]
            denom = ya - 2.0 * yb + yc
            if denom < 0.0:
                frac = 0.5 * (ya - yc) / denom
                la, lc = math.log(cand[j - 1]), math.log(cand[j + 1])
                best = math.exp(math.log(cand[j]) + frac * 0.5 * (lc - la))
                peak = yb - 0.25 * (ya - yc) * frac
                k = j + (1 if frac > 0 else -1)

        # The phase, gain and energy between the two nearest candidates, as the peak lies.
        w = abs(frac)
        dpsi = (psi[k] - psi[j] + math.pi) % TWO_PI - math.pi
        phase = float(psi[j]) + w * dpsi
        g = float(gain[j]) + w * float(gain[k] - gain[j])
        e = float(energy[j]) + w * float(energy[k] - energy[j])
        r2 = min(max(peak, 0.0) ** 2 / (WINDOW * self.sigma**2), 1.0)
        residual = math.sqrt(max(e * (1.0 - r2), 0.0) / WINDOW) / self.sigma
        per_cycle = TWO_PI / best / self.step_s if self.step_s > 0 else math.inf
        i = int(np.searchsorted(t, t[-1] - TWO_PI / best))
        centre = tuple(map(float, z[i:].mean(axis=0)))
        return CycleMatch(
            float(t[-1]), phase % TWO_PI, best, r2, g, residual, per_cycle, True, centre
        )

    def _evaluate(self, t: np.ndarray, z: np.ndarray, cand: np.ndarray) -> tuple[np.ndarray, ...]:
        """For each candidate frequency (C,): score ``S / sqrt(E)``, phase, gain and energy."""
        times = (t[-1] - np.outer(TWO_PI / cand, self._k)).ravel()  # (C N,), newest first
        i = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(t) - 2)
        t0 = t[i]
        a = ((times - t0) / (t[i + 1] - t0))[:, None]
        x = z[i] * (1.0 - a) + z[i + 1] * a
        x = x.reshape(len(cand), WINDOW, 3)
        spec = np.fft.rfft(x, axis=1)  # X_c, (C, N / 2 + 1, 3)
        mean2 = np.einsum("ca,ca->c", spec[:, 0].real, spec[:, 0].real) / WINDOW
        energy = np.maximum(np.einsum("cka,cka->c", x, x) - mean2, 1e-300)
        p = np.einsum("cha,ha->ch", spec[:, 1 : self._h + 1], self._m)  # P_c
        pad = np.zeros((len(cand), PHASE_GRID // 2 + 1), dtype=complex)
        pad[:, 1 : self._h + 1] = p
        s_grid = PHASE_GRID * np.fft.irfft(pad, n=PHASE_GRID, axis=1)  # S at the grid's phases
        j = np.argmax(s_grid, axis=1)
        rows = np.arange(len(cand))
        y0 = s_grid[rows, j - 1]
        y1 = s_grid[rows, j]
        y2 = s_grid[rows, (j + 1) % PHASE_GRID]
        denom = y0 - 2.0 * y1 + y2
        safe = np.where(denom < 0.0, denom, -1.0)
        psi = self._grid[j] + np.where(denom < 0.0, 0.5 * (y0 - y2) / safe, 0.0) * (
            TWO_PI / PHASE_GRID
        )
        c = self._c
        for _ in range(2):  # Newton steps on S (its grid spacing leaves ~1e-3 rad)
            pe = p * np.exp(1j * np.outer(psi, c))
            d1 = -2.0 * (pe.imag @ c)
            d2 = -2.0 * (pe.real @ (c * c))
            ok = d2 < 0.0
            psi = np.where(ok, psi - d1 / np.where(ok, d2, -1.0), psi)
        s_max = 2.0 * np.real(np.sum(p * np.exp(1j * np.outer(psi, c)), axis=1))
        model_energy = WINDOW * self.sigma**2
        return np.maximum(s_max, 0.0) / np.sqrt(energy), psi, s_max / model_energy, energy

    def start_match(self, omega: float | None = None) -> CycleMatch | None:
        """A start-up estimate at ``omega`` (rad/s; default the model's own frequency) from less
        than a cycle: the history (at least an eighth of a cycle) matched uncentred. None
        before."""
        omega = self.omega_model if omega is None else float(omega)
        t, z = self.history()
        if len(t) < 3:
            return None
        seen = float(t[-1] - t[0])
        if seen < 0.125 * TWO_PI / omega:
            return None
        tau = seen * self._k[::2]  # newest first, 32 samples
        x = np.stack([np.interp(t[-1] - tau, t, z[:, a]) for a in range(3)], axis=-1)
        grid = self._grid[::2]
        phases = grid[:, None] - omega * tau[None, :]  # (G / 2, N / 2)
        idx = np.rint((phases % TWO_PI) * self._table_scale).astype(np.intp)
        diff = self._table[idx] - x[None, :, :]
        cost = np.einsum("gka,gka->g", diff, diff) * 2.0  # per 64 samples
        j = int(np.argmin(cost))
        y0, y1, y2 = cost[j - 1], cost[j], cost[(j + 1) % len(grid)]
        denom = y0 - 2.0 * y1 + y2
        frac = 0.5 * (y0 - y2) / denom if denom > 0.0 else 0.0
        psi = grid[j] + frac * (TWO_PI / len(grid))
        residual = math.sqrt(max(float(y1), 0.0) / WINDOW) / self.sigma
        per_cycle = TWO_PI / omega / self.step_s if self.step_s > 0 else math.inf
        return CycleMatch(float(t[-1]), psi % TWO_PI, omega, 0.0, 1.0, residual, per_cycle, False)

    def deviation_at(self, psi: float) -> tuple[float, float, float]:
        """The model's tangent coordinates at phase ``psi`` less their mean over the cycle."""
        x = (psi % TWO_PI) * self._table_scale
        j = int(x)
        a = x - j
        lo, hi, m = self._table_list[j], self._table_list[j + 1], self._model_mean
        return (
            lo[0] + a * (hi[0] - lo[0]) - m[0],
            lo[1] + a * (hi[1] - lo[1]) - m[1],
            lo[2] + a * (hi[2] - lo[2]) - m[2],
        )

    def nearest_phase(self, z: tuple[float, float, float]) -> float:
        """The model's phase whose tangent coordinates are nearest ``z`` (rad)."""
        d = np.sum((self._table[:-1] - np.asarray(z)) ** 2, axis=1)
        return float(np.argmin(d)) / self._table_scale
