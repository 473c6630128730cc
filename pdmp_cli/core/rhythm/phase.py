"""Phase and frequency of a rhythmic orientation signal: period estimation and the adaptive
oscillator (paper §III-B, eq. 6-10; docs/equations.md).

The signal is sign-invariant: tangent coordinates at the Karcher mean of a sign-continuous,
uniformly sampled demonstration, each channel detrended. The period is the spectral peak of the
summed channel power, checked against the autocorrelation for harmonics (a strong second harmonic
can outweigh the fundamental in the spectrum, never in the autocorrelation at the true period), and
refined to a fraction of a sample on the autocorrelation peak at the largest multiple of the period
that still overlaps half the record.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pdmp_cli.core import native, stats
from pdmp_cli.core.errors import InputError, option
from pdmp_cli.core.options import OSCILLATOR_OPTIONS
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.core.schema import resolve

if TYPE_CHECKING:
    from pdmp_cli.core.trajectory import Trajectory

__all__ = [
    "MIN_CONFIDENCE",
    "OSCILLATOR_OPTIONS",
    "AdaptiveOscillator",
    "NoClearPeriod",
    "OscillatorTrack",
    "PeriodEstimate",
    "adaptive_oscillator",
    "estimate_period",
    "estimate_signal_period",
    "fitting_phase",
    "oscillator_phase",
    "period_signal",
    "phase_signal",
    "sample_phase",
    "signal_oscillator_phase",
]


MIN_CONFIDENCE = 0.5
"""Autocorrelation at the period below which a demonstration is said to have no clear period."""


class NoClearPeriod(InputError):
    """No period could be estimated; ``period_s``, ``confidence`` and ``cycles`` describe the
    best candidate where there was one (None otherwise), so a caller can say what was found."""

    def __init__(
        self,
        message: str,
        period_s: float | None = None,
        confidence: float | None = None,
        cycles: float | None = None,
    ) -> None:
        super().__init__(message)
        self.period_s, self.confidence, self.cycles = period_s, confidence, cycles


@dataclass(frozen=True)
class PeriodEstimate:
    """Period (s), confidence (normalised autocorrelation at the period, at most 1) and cycles."""

    period_s: float
    confidence: float
    cycles: float

    @property
    def frequency_hz(self) -> float:
        return 1.0 / self.period_s


def _detrended(x: np.ndarray) -> np.ndarray:
    """``x`` (n, c) minus its mean and linear trend, per channel."""
    n = len(x)
    t = np.arange(n) - (n - 1) / 2.0
    centred = x - x.mean(axis=0)
    slope = (t @ centred) / max(float(t @ t), 1e-300)
    return centred - np.outer(t, slope)


def phase_signal(q_wxyz: np.ndarray) -> np.ndarray:
    """Tangent coordinates at the path's mean, linear trend removed per channel, shape (n, 3):
    the adaptive oscillator's input (its first principal component)."""
    return _detrended(quat.log_mu(q_wxyz, quat.path_mean(q_wxyz)))


def period_signal(q_wxyz: np.ndarray) -> np.ndarray:
    """The rotation matrices' entries, linear trend removed per channel, shape (n, 9): what the
    period is estimated from.

    A function of the rotation alone (``q`` and ``-q`` give the same rows) and smooth
    everywhere: a crank repeats at each turn and a valve turned far and back at each cycle, with
    no chart to leave. For small motions it is the tangent coordinates, to first order.
    """
    return _detrended(quat.matrix_from_quaternion(q_wxyz).reshape(len(q_wxyz), 9))


def _power(spec: np.ndarray) -> np.ndarray:
    """``sum_c |spec[:, c]|^2`` of a C-contiguous complex spectrum (f, c), shape (f,): the real
    and imaginary parts as one float row per frequency (no ``abs`` and its square root)."""
    parts = np.ascontiguousarray(spec).view(np.float64)
    return np.einsum("fk,fk->f", parts, parts)


def _lag_products(signal: np.ndarray) -> np.ndarray:
    """``R(lag) = sum_c sum_t x_c(t) x_c(t + lag)`` of a signal (n, c), lags 0..n-1."""
    n = len(signal)
    size = 1 << int(np.ceil(np.log2(2 * n)))
    return np.fft.irfft(_power(np.fft.rfft(signal, n=size, axis=0)), n=size)[:n]


def _padded_power(signal: np.ndarray, size: int) -> np.ndarray:
    """``sum_c |rfft(x_c, size)|^2`` of a signal (n, c) zero-padded to ``size >= 2n - 1``, shape
    (size // 2 + 1,): the transform of its lag products (Wiener-Khinchin), so that the long
    transform is of one channel, not of every channel. Exact to rounding relative to the
    largest power (the spectral peak it is searched for)."""
    n = len(signal)
    lags = _lag_products(signal)
    even = np.zeros(size)
    even[:n] = lags
    even[size - n + 1 :] = lags[:0:-1]
    return np.fft.rfft(even).real


def _autocorrelation(signal: np.ndarray) -> np.ndarray:
    """Unbiased multichannel autocorrelation normalised to 1 at lag 0, lags 0..n-1."""
    n = len(signal)
    acf = _lag_products(signal) / (n - np.arange(n))
    return acf / acf[0] if acf[0] > 0 else acf


def _peak_near(acf: np.ndarray, lag: float, half_width: float) -> tuple[float, float]:
    """Sub-sample position and value of the autocorrelation maximum within ``lag ± half_width``."""
    lo = max(1, int(np.floor(lag - half_width)))
    hi = min(len(acf) - 2, int(np.ceil(lag + half_width)))
    if hi <= lo:
        return lag, float("-inf")
    k = lo + int(np.argmax(acf[lo : hi + 1]))
    y0, y1, y2 = acf[k - 1], acf[k], acf[k + 1]
    denom = y0 - 2.0 * y1 + y2
    shift = 0.5 * (y0 - y2) / denom if denom < 0 else 0.0
    return k + float(np.clip(shift, -0.5, 0.5)), float(y1 - 0.25 * (y0 - y2) * shift)


class Undersampled(NoClearPeriod):
    """The record repeats within fewer samples a cycle than a fit needs."""


SHORTEST_CYCLE = 16
"""Fewest samples a cycle a period may have (the bound a given period has too)."""


def _refuse_undersampled(acf: np.ndarray, dt: float) -> None:
    """Refuse a record that repeats within fewer than :data:`SHORTEST_CYCLE` samples: its
    autocorrelation falls and comes back (a peak of at least 0.8 after a dip of 0.5) at a lag
    that short, so the longer "periods" the spectrum offers are aliases of it (a 5 s motion
    sampled at 1 Hz reads as a 65 s one). A well-sampled motion's autocorrelation only falls
    over so few lags."""
    head = acf[: min(SHORTEST_CYCLE, len(acf) - 1) + 1]
    for lag in range(2, len(head) - 1):
        if head[lag] >= 0.8 and head[lag] >= head[lag - 1] and head[lag] >= head[lag + 1]:
            if float(np.min(head[1:lag])) <= head[lag] - 0.5:
                raise Undersampled(
                    f"the motion repeats every {lag * dt:.4g} s, only {lag} samples a cycle "
                    f"(autocorrelation {head[lag]:.2f}): too few to fit (at least "
                    f"{SHORTEST_CYCLE}); record it at a higher rate",
                    lag * dt,
                    float(head[lag]),
                    float(len(acf) / lag),
                )


def estimate_period(
    t_s: np.ndarray, q_wxyz: np.ndarray, *, min_cycles: float = 2.0
) -> PeriodEstimate:
    """Period of a uniformly sampled multi-cycle demonstration.

    Parameters
    ----------
    t_s : ndarray, shape (n,), uniform, seconds
    q_wxyz : ndarray, shape (n, 4), sign-continuous
    min_cycles : float, fewest cycles the record must hold

    Raises
    ------
    InputError
        No clear period: no spectral peak with at least ``min_cycles`` cycles and 8 samples per
        cycle, or an autocorrelation at the period below :data:`MIN_CONFIDENCE`.
    """
    if len(t_s) < 32:
        raise InputError(f"too few samples to estimate a period: {len(t_s)} (expected at least 32)")
    signal = period_signal(q_wxyz)
    if not np.max(np.abs(signal)) > 1e-12:  # rotation-matrix entries: rounding is ~1e-16
        raise InputError("no motion: the orientation is constant, so there is no period")
    return estimate_signal_period(t_s, signal, min_cycles=min_cycles, detrend=False)


def estimate_signal_period(
    t_s: np.ndarray, signal: np.ndarray, *, min_cycles: float = 2.0, detrend: bool = True
) -> PeriodEstimate:
    """Period of a uniformly sampled multi-channel signal (n, c), first detrended per channel
    unless ``detrend`` is False (the rule of :func:`estimate_period`, for any smooth
    coordinates: an SPD profile's, say)."""
    n = len(t_s)
    dt = float(stats.median(np.diff(t_s)))
    if n < 32:
        raise InputError(f"too few samples to estimate a period: {n} (expected at least 32)")
    signal = _detrended(np.asarray(signal, dtype=float)) if detrend else signal
    if not np.max(np.abs(signal)) > 1e-12:
        raise InputError("no motion: the signal is constant, so there is no period")
    size = 1 << int(np.ceil(np.log2(8 * n)))
    window = np.hanning(n)[:, None]
    power = _padded_power(signal * window, size)
    freqs = np.fft.rfftfreq(size, d=dt)
    band = (freqs >= min_cycles / (n * dt)) & (freqs <= 1.0 / (8.0 * dt))
    if not np.any(band):
        raise NoClearPeriod("no clear period: the record is too short for two cycles")
    f_peak = float(freqs[band][np.argmax(power[band])])
    acf = _autocorrelation(signal)
    _refuse_undersampled(acf, dt)
    lag_spec = 1.0 / (f_peak * dt)
    # Harmonic check: the true period is the smallest multiple of the spectral one whose
    # autocorrelation is within 0.02 of the best multiple's (a shorter lag that is only nearly
    # periodic, e.g. at half the period of a motion with a weak fundamental, scores lower).
    candidates = []
    for d in (1, 2, 3, 4):
        if d * lag_spec * min_cycles <= n:
            candidates.append((d, *_peak_near(acf, d * lag_spec, 0.15 * lag_spec)))
    if not candidates:
        raise NoClearPeriod("no clear period: fewer than two cycles in the record")
    best = max(c[2] for c in candidates)
    if best < MIN_CONFIDENCE:
        raise NoClearPeriod(
            f"no clear period: the spectral peak at {lag_spec * dt:.4g} s ({n / lag_spec:.1f} "
            f"cycles) and its multiples repeat with autocorrelation at most {best:.2f}, below "
            f"{MIN_CONFIDENCE}",
            lag_spec * dt,
            best,
            n / lag_spec,
        )
    d, lag, value = next(c for c in candidates if c[2] >= best - 0.02)
    # Refine on the farthest multiple that still overlaps half the record, then to the period whose
    # truncated Fourier series fits every sample best (the autocorrelation peak is biased by the
    # fraction of a cycle its overlap window holds).
    m = max(1, int((0.5 * n) // lag))
    lag_m, _ = _peak_near(acf, m * lag, 0.25 * lag)
    period = _refine_period(t_s - t_s[0], signal, lag_m / m * dt, harmonics=min(10, int(lag) // 4))
    lag, value = _peak_near(acf, period / dt, 0.1 * lag)
    cycles = n * dt / period
    if value < MIN_CONFIDENCE:
        raise NoClearPeriod(
            f"no clear period: the best candidate, {period:.4g} s over {cycles:.1f} cycles, "
            f"repeats with autocorrelation {value:.2f}, below {MIN_CONFIDENCE}",
            period,
            value,
            cycles,
        )
    if cycles < min_cycles:
        raise NoClearPeriod(
            f"no clear period: the best candidate, {period:.4g} s, fits only "
            f"{math.floor(cycles * 100.0) / 100.0:.2f} "
            f"cycles in the record, fewer than {min_cycles:g}",
            period,
            value,
            cycles,
        )
    return PeriodEstimate(period_s=period, confidence=min(1.0, value), cycles=cycles)


def _refine_period(t: np.ndarray, signal: np.ndarray, period0: float, harmonics: int) -> float:
    """The period minimising the least-squares residual of a ``harmonics``-term Fourier fit
    plus a linear trend to the detrended ``signal``.

    The trend column makes the objective ``|P (x - F c)|^2`` (``P`` the detrending projection):
    detrending a record of a fractional number of cycles removes part of the cycle itself, and
    a series fitted without the trend is pulled off the true period by it (1e-3 relative at 3.4
    cycles of a clean cycle; 1e-9 with the column).
    """
    from pdmp_cli.core.rhythm import fourier
    from pdmp_cli.core.rhythm.brent import minimize_bounded

    harmonics = max(1, harmonics)
    trend = t - 0.5 * (t[0] + t[-1])

    def residual(period: float) -> float:
        return fourier.residual(2.0 * np.pi * t / period, signal, harmonics, trend)

    return minimize_bounded(residual, 0.98 * period0, 1.02 * period0, xatol=1e-8 * period0)


@dataclass(frozen=True)
class OscillatorTrack:
    """Phase (rad, unwrapped) and angular frequency (rad/s) per sample."""

    t_s: np.ndarray
    phase: np.ndarray
    omega: np.ndarray
    final: tuple[np.ndarray, np.ndarray, float] | None = None
    """The oscillator's learned series (``alpha``, ``-beta``) and frequency (in its own time
    unit) after the last sample, to start a second pass from."""

    @property
    def frequency_hz(self) -> np.ndarray:
        return self.omega / (2.0 * np.pi)


class AdaptiveOscillator:
    """The adaptive frequency oscillator, one input sample at a time (Petric 2011)::

        phi_dot = Omega - K e sin(phi),   Omega_dot = -K e sin(phi),   e = u - U_hat
        U_hat = sum_{c=0}^{M} alpha_c cos(c phi) + beta_c sin(c phi)
        alpha_c_dot = eta cos(c phi) e,   beta_c_dot = eta sin(c phi) e

    integrated with explicit Euler, the input held over each step. ``u`` should be of order one
    (the callers normalise it) so that K and eta mean the same for any signal.

    Attributes
    ----------
    phi : float, phase (rad, unwrapped)
    big_omega : float, angular frequency (rad per unit of the caller's time)
    alpha, beta : ndarray, shape (M + 1,), the learned Fourier series of the input
    series : ndarray, shape (M + 1,), complex, ``alpha - i beta`` (``U_hat = Re sum series_c
        e^{i c phi}``), how it is kept
    error : float, the last ``e``
    """

    def __init__(self, omega0: float, *, k: float = 10.0, m: int = 10, eta: float = 2.0) -> None:
        if not (np.isfinite(k) and k > 0):
            raise InputError(f"K: expected a positive coupling gain, got {k!r}")
        if int(m) != m or m < 0:
            raise InputError(f"M: expected a non-negative integer, got {m!r}")
        if not (np.isfinite(eta) and eta > 0):
            raise InputError(f"eta: expected a positive learning rate, got {eta!r}")
        if not (np.isfinite(omega0) and omega0 > 0):
            raise InputError(f"starting frequency: expected a positive number, got {omega0!r}")
        self.k, self.eta = float(k), float(eta)
        self._ik = 1j * np.arange(int(m) + 1, dtype=float)
        self._re = np.zeros(int(m) + 1)  # alpha
        self._im = np.zeros(int(m) + 1)  # -beta
        self._s = np.array([0.0, float(omega0), 0.0])  # phi, Omega, e
        self._fast = native.kernels()
        if self._fast is not None:
            self._ptrs = tuple(native.pointer(a) for a in (self._re, self._im, self._s))

    phi = property(lambda self: float(self._s[0]), lambda self, v: self._s.__setitem__(0, v))
    big_omega = property(lambda self: float(self._s[1]), lambda self, v: self._s.__setitem__(1, v))
    error = property(lambda self: float(self._s[2]))

    @property
    def series(self) -> np.ndarray:
        return self._re + 1j * self._im

    @property
    def alpha(self) -> np.ndarray:
        return self._re.copy()

    @property
    def beta(self) -> np.ndarray:
        return -self._im

    def step(self, u: float, dt: float, substeps: int) -> None:
        """Advance by ``dt`` (in ``substeps`` Euler steps) with the input held at ``u``."""
        h = dt / substeps
        if self._fast is not None:
            re, im, s = self._ptrs
            self._fast.oscillator_step(re, im, len(self._re), s, u, h, substeps, self.k, self.eta)
            return
        k, rate, ik, re, im = self.k, h * self.eta, self._ik, self._re, self._im
        phi, big_omega, e = self._s
        sin = math.sin
        for _ in range(substeps):
            wave = np.exp(ik * phi)  # cos(c phi) + i sin(c phi)
            c, s = wave.real, wave.imag
            e = u - (re @ c - im @ s)
            coupling = k * e * sin(phi)
            re += (rate * e) * c  # alpha += h eta e cos
            im -= (rate * e) * s  # beta += h eta e sin
            phi += h * (big_omega - coupling)
            big_omega -= h * coupling
        self._s[:] = (phi, big_omega, e)


def adaptive_oscillator(
    t_s: np.ndarray,
    u: np.ndarray,
    omega0: float,
    *,
    k: float = 10.0,
    m: int = 10,
    eta: float = 2.0,
    substeps: int = 4,
    warm: tuple[np.ndarray, np.ndarray, float] | None = None,
) -> OscillatorTrack:
    """:class:`AdaptiveOscillator` over a recorded signal, ``substeps`` steps per sample.

    Started far from the true frequency it locks onto harmonics (docs/equations.md): start it from
    :func:`estimate_period`.

    Parameters
    ----------
    t_s : ndarray, shape (n,), seconds, increasing
    u : ndarray, shape (n,), the input signal (normalised to unit standard deviation here, so K
        and eta mean the same for any signal scale)
    omega0 : float, starting angular frequency, rad/s
    warm : a first pass's :attr:`OscillatorTrack.final` on the same signal, or None: start
        locked, with that series and frequency and the phase whose waveform best matches the
        first cycle (no lock-in transient)
    """
    osc = AdaptiveOscillator(omega0, k=k, m=m, eta=eta)
    u = np.asarray(u, dtype=float)
    std = float(np.std(u))
    u = (u - u.mean()) / (std if std > 0 else 1.0)
    if warm is not None:
        osc._re[:], osc._im[:], osc.big_omega = warm
        osc.phi = _matching_phase(np.asarray(t_s, dtype=float), u, *warm)
    n = len(u)
    phase = np.empty(n)
    omega = np.empty(n)
    dts = np.diff(t_s, prepend=t_s[0])
    for i in range(n):
        if i:
            osc.step(u[i], dts[i], substeps)
        phase[i] = osc.phi
        omega[i] = osc.big_omega
    final = (osc._re.copy(), osc._im.copy(), osc.big_omega)
    return OscillatorTrack(t_s=np.asarray(t_s, dtype=float), phase=phase, omega=omega, final=final)


def _matching_phase(
    t: np.ndarray, u: np.ndarray, re: np.ndarray, im: np.ndarray, w: float
) -> float:
    """The phase at ``t[0]`` (rad, to 0.5 deg) at which the waveform ``Re sum (re + i im)_c
    e^{i c phi}``, advancing at ``w``, best matches the signal ``u`` over its first cycle."""
    first = (t - t[0]) < 2.0 * np.pi / w
    c = np.arange(len(re))
    ahead = (re + 1j * im)[None, :] * np.exp(1j * np.outer(w * (t[first] - t[0]), c))
    grid = 2.0 * np.pi * np.arange(720) / 720
    predicted = (ahead @ np.exp(1j * np.outer(c, grid))).real  # (samples, candidates)
    return float(grid[int(np.argmin(np.sum((u[first, None] - predicted) ** 2, axis=0)))])


def oscillator_phase(
    t_s: np.ndarray,
    q_wxyz: np.ndarray,
    *,
    period_s: float,
    k: float = 10.0,
    m: int = 10,
    eta: float = 2.0,
) -> OscillatorTrack:
    """Run the adaptive oscillator on an orientation demonstration (``k``, ``m``, ``eta`` and
    ``period_s`` within :data:`OSCILLATOR_OPTIONS`' bounds).

    The input is the demonstration's main tangent-space direction (first principal component of
    :func:`phase_signal`), a scalar that carries the rhythm whatever the axis of motion; the
    oscillator starts at ``2 pi / period_s`` (an estimate, see :func:`estimate_period`) and runs
    in time scaled by that frequency.
    """
    return signal_oscillator_phase(t_s, phase_signal(q_wxyz), period_s=period_s, k=k, m=m, eta=eta)


def signal_oscillator_phase(
    t_s: np.ndarray,
    signal: np.ndarray,
    *,
    period_s: float,
    k: float = 10.0,
    m: int = 10,
    eta: float = 2.0,
    warm: tuple[np.ndarray, np.ndarray, float] | None = None,
) -> OscillatorTrack:
    """The adaptive oscillator of :func:`oscillator_phase` on any rhythmic signal (n, d) at
    uniform times ``t_s`` (s): driven by its first principal component (the signal's mean
    removed by the caller), started at ``2 pi / period_s`` (or ``warm``, a first pass's
    :attr:`OscillatorTrack.final` from the same ``period_s``; see :func:`adaptive_oscillator`)."""
    checked = resolve(OSCILLATOR_OPTIONS, {"k": k, "m": m, "eta": eta, "period": period_s})
    k, m, eta, period_s = checked["k"], checked["m"], checked["eta"], checked["period"]
    if period_s is None:
        raise InputError("period: the oscillator needs a start period")
    t_s = np.asarray(t_s, dtype=float)
    step = stats.median(np.diff(t_s)) if len(t_s) > 1 else 0.0
    if period_s < 4.0 * step:
        raise InputError(
            f"period: the oscillator's start period {period_s:.6g} s is shorter than 4 samples "
            f"({step:.6g} s apart): it cannot follow a rhythm that fast; start it near the "
            "rhythm's period (pdmp phase estimates it)"
        )
    direction = np.linalg.svd(signal, full_matrices=False)[2][0]
    # The paper's K, M, eta suit rhythms near 1 Hz; run the oscillator in time measured in
    # starting periods, so they behave alike for a 0.2 Hz gait and a 3 Hz shake.
    f0 = 1.0 / period_s
    with np.errstate(over="ignore", invalid="ignore"):
        track = adaptive_oscillator(
            t_s * f0, signal @ direction, 2.0 * np.pi, k=k, m=m, eta=eta, warm=warm
        )
    if not (np.all(np.isfinite(track.phase)) and np.all(np.isfinite(track.omega))):
        raise InputError(
            f"period: the adaptive oscillator diverged from the start period {period_s:.6g} s "
            "(its phase is not finite within the record); start it near the rhythm's period "
            "(pdmp phase estimates it)"
        )
    return OscillatorTrack(t_s=t_s, phase=track.phase, omega=track.omega * f0, final=track.final)


def fitting_phase(t_s: np.ndarray, signal: np.ndarray, period_s: float) -> tuple[np.ndarray, float]:
    """The phase a fit uses at uniform times ``t_s`` of a rhythmic signal (n, d, mean removed)
    and the period it settled on (s): the adaptive oscillator run twice, the second pass
    started locked from the first's end (its series, its frequency, the phase matching the first
    cycle), so that no lock-in transient misplaces the first cycles; the period is the second
    pass's mean frequency over the second half of the record."""
    first = signal_oscillator_phase(t_s, signal, period_s=period_s)
    track = signal_oscillator_phase(t_s, signal, period_s=period_s, warm=first.final)
    return track.phase, 2.0 * np.pi / float(np.mean(track.omega[len(track.omega) // 2 :]))


def sample_phase(traj: Trajectory, period_s: float | None = None) -> tuple[np.ndarray, float]:
    """The adaptive oscillator's phase at every sample of a demonstration (rad, unwrapped), and
    the period it settled on (s): what ``fit --phase oscillator`` fits with.

    The oscillator runs on the trajectory resampled to a uniform grid, started from
    ``period_s`` (default: :func:`estimate_period`), twice (:func:`fitting_phase`: the second
    pass starts locked); the replay period is its mean frequency over the second half of the
    record.
    """
    from pdmp_cli.core.trajectory import resample_uniform

    grid = resample_uniform(traj)
    if period_s is None:
        try:
            period_s = estimate_period(grid.t_s, grid.q_wxyz).period_s
        except InputError as exc:
            raise InputError(
                f"{exc}; the adaptive oscillator starts from the period estimate of several "
                f"cycles: give {option('period')} to start it, or fit with "
                f"{option('phase', 'time')} (one closed cycle is fitted as one)"
            ) from None
    phase, settled = fitting_phase(grid.t_s, phase_signal(grid.q_wxyz), period_s)
    return np.interp(traj.t_s, grid.t_s, phase), settled
