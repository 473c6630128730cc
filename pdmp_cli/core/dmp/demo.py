"""A demonstration made ready to fit: checked, on a uniform grid, phased and smoothed.

:func:`build_profile` is the first step of every fit, shared by all methods: the demonstration's
samples get the phase ``phi = Omega t`` (``Omega = 2 pi / period``, the period given, estimated
by :func:`resolve_period`, or the adaptive oscillator's phase); their tangent coordinates at the
centre, ``zeta = Log(q * conj(mu))``, are smoothed by a truncated Fourier series fitted over *all*
samples (so noise in a multi-cycle demo averages out and a one-cycle demo closes smoothly), and the
smoothed cycle and its exact phase derivatives are evaluated on a uniform phase grid, where each
method builds its forcing target and solves for the weights. The result is a :class:`DemoProfile`,
passed explicitly to the method (no state kept between the steps of a fit).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from pdmp_cli.core import native, stats
from pdmp_cli.core.errors import InputError, Message, option
from pdmp_cli.core.options import PERIOD
from pdmp_cli.core.rhythm import fourier
from pdmp_cli.core.rhythm.period_rule import (
    CLEAR_CONFIDENCE,
    CLOSED_FRACTION,
    MIN_CYCLES,
    Chart,
    PeriodChoice,
    choose_period,
)
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.core.trajectory import Trajectory, is_uniform, resample_uniform

__all__ = [
    "CLEAR_CONFIDENCE",
    "CLOSED_FRACTION",
    "MAX_GAP_STEPS",
    "MAX_REACH_DEG",
    "MIN_CYCLES",
    "DemoProfile",
    "FitReport",
    "PeriodChoice",
    "build_profile",
    "keep_steady",
    "period_and_part",
    "reach_problem",
    "resolve_period",
    "revolution_lag_dot",
    "steady_part",
]


@dataclass(frozen=True)
class DemoProfile:
    """The smoothed demonstration cycle on a uniform phase grid.

    Attributes
    ----------
    phi : ndarray, shape (m,), the uniform grid ``2 pi j / m`` (radians)
    zeta, dzeta, ddzeta : ndarray, shape (m, 3), tangent coordinates at ``mu`` and their first and
        second derivatives in phase (per radian)
    mu : ndarray, shape (4,), tangent-space centre, w x y z
    demo : Trajectory, the demonstration on a uniform time grid (resampled where it was not)
    sample_phase : ndarray, shape (n,), the phase of each of its samples (rad, from 0)
    harmonics : int, Fourier harmonics of the smoothing
    period_s, step_s : float, the period and the sample step, seconds
    """

    phi: np.ndarray
    zeta: np.ndarray
    dzeta: np.ndarray
    ddzeta: np.ndarray
    mu: np.ndarray
    demo: Trajectory
    sample_phase: np.ndarray
    harmonics: int
    period_s: float
    step_s: float

    @property
    def q_wxyz(self) -> np.ndarray:
        """The smoothed cycle as unit quaternions, shape (m, 4)."""
        return quat.exp_mu(self.zeta, self.mu)

    @property
    def omega_phase(self) -> np.ndarray:
        """World-frame angular velocity per radian of phase, shape (m, 3)."""
        return quat.angular_velocity_from_tangent(self.zeta, self.dzeta)

    def cycle_and_velocity(self) -> tuple[np.ndarray, np.ndarray]:
        """:attr:`q_wxyz` and :attr:`omega_phase` (one compiled pass where installed)."""
        fast = native.kernels()
        if fast is not None:
            return fast.tangent_output(self.zeta, self.dzeta, self.mu, 1.0)
        return self.q_wxyz, self.omega_phase

    def at_samples(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The demonstration as it goes, sample by sample: tangent coordinates at ``mu`` and
        their first and second phase derivatives at every sample, shapes (n, 3).

        Each quarter cycle of samples takes its values from the truncated Fourier series (the
        profile's harmonics) fitted to the one cycle of samples around it: exact for a steady
        rhythm, noise averaged over a cycle, and a change (an amplitude that switches) seen
        within about a cycle. What a learner that takes the samples in time order (recursive
        least squares with forgetting) learns from; the smoothed cycle averages the record.
        """
        zeta = quat.log_mu(self.demo.q_wxyz, self.mu)
        phi = self.sample_phase
        out = [np.empty_like(zeta) for _ in range(3)]
        quarter = 0.5 * np.pi
        lo, hi = float(phi[0]), float(phi[-1])
        for start in np.arange(lo, hi + quarter, quarter):
            block = (phi >= start) & ((phi < start + quarter) | (start + quarter > hi))
            if not np.any(block):
                continue
            centre = min(max(start + 0.5 * quarter, lo + np.pi), hi - np.pi)
            window = (phi >= centre - np.pi) & (phi < centre + np.pi)
            if hi - lo < 2.0 * np.pi or np.count_nonzero(window) <= 2 * self.harmonics + 1:
                window = np.ones(len(phi), dtype=bool)  # a cycle or less: the whole record
            coef = fourier.fit(phi[window], zeta[window], self.harmonics)
            for k in range(3):
                out[k][block] = fourier.evaluate(coef, phi[block], k)
        return out[0], out[1], out[2]


@dataclass
class FitReport:
    """Facts about a fit, for the model's diagnostics and the user."""

    samples: int
    duration_s: float
    step_s: float
    harmonics: int
    resampled: bool
    max_error_rad: float = float("nan")
    rms_error_rad: float = float("nan")
    notes: list[str] = field(default_factory=list)
    period_source: str = "given"
    period_confidence: float | None = None
    position_max_error_m: float | None = None
    position_rms_error_m: float | None = None
    cycles: int | None = None
    cycle_spread_rms_rad: float | None = None
    mean_cycle_error_max_rad: float | None = None
    window_s: tuple[float, float] | None = None  # recording time fitted, when a part was kept
    stiffness_max_error: float | None = None  # affine-invariant, of a carried stiffness profile
    stiffness_rms_error: float | None = None
    stiffness_spread: float | None = None  # its samples' RMS distance from their mean


def smoothed_cycle(
    phi: np.ndarray,
    y: np.ndarray,
    harmonics: int | None,
    n_basis: int,
    per_cycle: float,
    notes: list[Message],
    weights: np.ndarray | None = None,
) -> tuple[np.ndarray, int]:
    """Fourier coefficients (2K + 1, d) of the cycle of samples ``y`` (n, d) at phases ``phi``
    and their ``K``: ``harmonics`` when given, else at most ``min(N / 2, (samples per cycle -
    1) / 2)``, lowered by generalised cross-validation (the data's own order: noise must not
    leak into the cycle) with a note appended to ``notes``."""
    chosen = harmonics is None
    if chosen:
        harmonics = max(1, min(n_basis // 2, int((per_cycle - 1) // 2)))
    gram, rhs, yy = fourier.normal_equations(phi, y, harmonics, weights)
    if chosen:
        selected = fourier.select_harmonics(gram, rhs, yy, len(phi))
        if selected is not None and selected[0] < harmonics:
            notes.append(
                Message(
                    f"smoothed with {selected[0]} harmonics, chosen by generalised "
                    f"cross-validation (of up to {harmonics}); {option('harmonics')} sets them"
                )
            )
            harmonics = selected[0]
    return fourier.fit_selected(gram, rhs, harmonics), harmonics


def _covers(t_s: np.ndarray, period: float, n_basis: int, step: float) -> bool:
    """Whether samples at times ``t_s`` leave no gap in phase (over all their cycles) wider
    than half a wave of the most harmonics a fit may choose: else, between samples, a series
    fitted to them alone is free to swing (a 9 s gap in a 100 s cycle, at 24 harmonics)."""
    most = max(1, min(n_basis // 2, int((period / step - 1) // 2)))
    phases = np.sort(np.mod(2.0 * np.pi * t_s / period, 2.0 * np.pi))
    gaps = np.diff(np.concatenate([phases, phases[:1] + 2.0 * np.pi]))
    return float(gaps.max()) <= np.pi / most


def time_weights(t_s: np.ndarray) -> np.ndarray:
    """Each sample's share of the time it stands for (half the steps to its neighbours), mean 1:
    samples bunched in time weigh no more, together, than the time they cover."""
    steps = np.diff(t_s)
    w = np.empty(len(t_s))
    w[0], w[-1] = steps[0], steps[-1]
    w[1:-1] = 0.5 * (steps[:-1] + steps[1:])
    return w / w.mean()


def own_samples(traj: Trajectory, part: Trajectory) -> Trajectory:
    """The samples of ``traj`` within ``part``'s span of recording time, with ``part``'s start
    (its ``t_s`` from ``part``'s first sample, which ``traj``'s first kept one may follow)."""
    rec = traj.start_s + traj.t_s
    lo, hi = part.start_s, part.start_s + part.duration_s
    inside = (rec >= lo - 1e-9) & (rec <= hi + 1e-9)
    return replace(
        traj,
        t_s=rec[inside] - lo,
        q_wxyz=traj.q_wxyz[inside],
        p_xyz=None if traj.p_xyz is None else traj.p_xyz[inside],
        start_s=lo,
    )


def build_profile(
    traj: Trajectory,
    *,
    n_basis: int,
    harmonics: int | None,
    centre: Callable[[np.ndarray], np.ndarray],
    period: float | None,
    phase: np.ndarray | None,
    force: bool,
    segment: bool = True,
) -> tuple[DemoProfile, FitReport]:
    """Phase, centre and smoothed cycle of a demonstration, and the report a fit starts from.

    Parameters
    ----------
    traj : the demonstration (validated, sign-continuous)
    n_basis : kernels of the model (the phase grid has ``max(16 N, 1024)`` points)
    harmonics : Fourier harmonics, or None for ``min(N / 2, (samples per cycle - 1) / 2)``
    centre : the tangent-space centre of the samples ``(n, 4) -> (4,)``
    period : seconds, or None (estimated, or from ``phase``)
    phase : the phase of every sample (rad, unwrapped), or None for ``2 pi t / period``
    force : fit a demonstration reaching past :data:`MAX_REACH_DEG` anyway, with a note
    segment : keep only the steady rhythmic part of a multi-cycle recording with a clear
        non-rhythmic head or tail (:func:`~pdmp_cli.core.rhythm.segment.steady_window`; the README's
        "Segment rule"), with a note; False keeps everything. Not with ``phase``.

    Raises
    ------
    InputError
        Time gaps, no motion, too few samples per cycle, no period, beyond reach.
    """
    steps = np.diff(traj.t_s)
    gap = float(steps.max())
    if gap > MAX_GAP_STEPS * float(stats.median(steps)):
        at = float(traj.t_s[int(np.argmax(steps))])
        raise InputError(
            f"a time gap of {gap:.6g} s at t = {at:.6g} s ({gap / stats.median(steps):.0f}x the "
            f"median step): one demonstration must be sampled throughout; crop with "
            f"{option('start')}/{option('end')}"
        )
    still = quat.geodesic_distance(traj.q_wxyz, traj.q_wxyz[0]).max()
    if still < 1e-9:
        raise InputError("no motion: the orientation is constant, so there is no cycle to learn")
    resampled = not is_uniform(traj.t_s)
    demo = resample_uniform(traj) if resampled else traj
    step = demo.median_step_s
    notes = list(traj.notes)
    if resampled and phase is not None:
        notes.append(f"resampled non-uniform timestamps to a uniform {step:.6g} s grid (slerp)")
        phase = np.interp(demo.t_s, traj.t_s, phase)
    source, confidence, kept = "given", None, None
    uniform = demo  # what the checks that count samples as time read
    if phase is not None:
        phase = np.asarray(phase, dtype=float)
        turns = (phase[-1] - phase[0]) / (2.0 * np.pi)
        if not (np.all(np.isfinite(phase)) and turns > 0):
            raise InputError("phase: expected finite phases that advance over the record")
        if period is None:
            period = demo.duration_s / turns
        source = "oscillator"
    else:
        demo, kept, choice = period_and_part(demo, period, segment=segment)
        period, source, confidence = choice.period_s, choice.source, choice.confidence
        if kept is not None:
            notes.append(kept)
        notes.extend(choice.notes)
        uniform = demo
        own = own_samples(traj, demo) if resampled else None
        if own is not None and _covers(own.t_s, period, n_basis, step):
            # The period and the part were found on a uniform copy; the cycle is fitted on the
            # samples themselves, each at the phase of its own stamp (slerp between jittered
            # stamps would bend the motion by up to a tenth of a step's rotation).
            demo = own
            resampled = False
            notes.append(
                f"non-uniform timestamps: the period was estimated on a uniform {step:.6g} s "
                "grid; the cycle is fitted on every sample at its own time"
            )
        elif own is not None:
            notes.append(
                f"resampled non-uniform timestamps to a uniform {step:.6g} s grid (slerp): "
                "their phases leave a gap the cycle's harmonics would swing through"
            )
    per_cycle = period / step
    if per_cycle < 16:
        raise InputError(
            f"period: expected at least 16 samples per cycle, got {per_cycle:.3g} "
            f"({period:.6g} s at a {step:.6g} s step)"
        )
    omega = 2.0 * np.pi / period
    phi = omega * demo.t_s if phase is None else phase - phase[0]
    mu = centre(demo.q_wxyz)
    zeta = quat.log_mu(demo.q_wxyz, mu)
    problem = reach_problem(
        uniform.q_wxyz,
        mu,
        per_cycle if phase is None else None,
        zeta=zeta if uniform is demo else None,
    )
    if problem is not None:
        if not force:
            raise InputError(f"{problem}; crop it, or {option('force', True)} to fit anyway")
        notes.append(Message(f"{option('force', True)}: {problem}"))
    # One record's samples weigh the time they cover; given phases (several records combined,
    # the oscillator's) keep one weight a sample: each record's noise is its own.
    weights = None if phase is not None or is_uniform(demo.t_s) else time_weights(demo.t_s)
    coef, harmonics = smoothed_cycle(phi, zeta, harmonics, n_basis, per_cycle, notes, weights)
    m = max(16 * n_basis, 1024)
    grid = 2.0 * np.pi * np.arange(m) / m
    profile = DemoProfile(
        phi=grid,
        zeta=fourier.evaluate_grid(coef, m),
        dzeta=fourier.evaluate_grid(coef, m, 1),
        ddzeta=fourier.evaluate_grid(coef, m, 2),
        mu=mu,
        demo=demo,
        sample_phase=phi,
        harmonics=harmonics,
        period_s=float(period),
        step_s=step,
    )
    report = FitReport(
        samples=len(demo) if kept is not None else len(traj),
        duration_s=demo.duration_s if kept is not None else traj.duration_s,
        step_s=step,
        harmonics=harmonics,
        resampled=resampled,
        notes=notes,
        period_source=source,
        period_confidence=confidence,
        window_s=None if kept is None else (demo.start_s, demo.start_s + demo.duration_s),
    )
    return profile, report


def _short_decimal(lo: float, hi: float, *, toward_lo: bool) -> float:
    """The number with the fewest decimals in ``[lo, hi]``, nearest ``lo`` (or ``hi``) among
    those; that end itself when none has 9 or fewer decimals. One end may be infinite (the one
    not moved toward)."""
    for digits in range(10):
        scale = 10.0**digits
        x = np.ceil(lo * scale) / scale if toward_lo else np.floor(hi * scale) / scale
        if lo <= x <= hi:
            return float(round(x, digits))
    return float(lo if toward_lo else hi)


def keep_steady(demo: Trajectory, period_s: float) -> tuple[Trajectory, Message | None]:
    """``demo`` cropped to its steady rhythmic window and the note saying so, or ``demo`` and
    None when it has no clear non-rhythmic head or tail (:func:`~pdmp_cli.core.rhythm.segment.
    steady_window`, with at least :data:`MIN_CYCLES` cycles kept)."""
    from pdmp_cli.core.rhythm.segment import steady_window

    window = steady_window(demo.t_s, demo.q_wxyz, period_s, min_cycles=MIN_CYCLES)
    if window is None:
        return demo, None
    kept, start, end = _crop_window(demo, window.start_s, window.end_s)
    return kept, _kept_note(demo, start, end, window.cycles, period_s)


def _kept_note(demo: Trajectory, start: float, end: float, cycles: float, period_s: float):
    rec = demo.start_s + demo.t_s
    first, last = float(rec[0]), float(rec[-1])
    left = [f"{a:.10g}-{b:.10g} s" for a, b in ((first, start), (end, last)) if b - a > 1e-9]
    return Message(
        f"kept the steady rhythmic part, {start:.10g}-{end:.10g} s of the recording "
        f"({cycles:.1f} cycles at {period_s:.6g} s); {' and '.join(left)} did not repeat "
        f"at the period or did not move: {option('start', start)} {option('end', end)} "
        f"chooses a window yourself, {option('segment', 'all')} fits everything"
    )


SETTLE_SLACK = 0.002
"""A part re-cut at its own period is kept when its confidence is at most this much lower."""


def _settled(
    demo: Trajectory, kept: Trajectory, choice: PeriodChoice
) -> tuple[Trajectory, PeriodChoice, float, float]:
    """The part re-cut at the period estimated on it, with its recording-time bounds: the
    rhythmic segment of ``demo`` at ``choice.period_s`` that overlaps ``kept`` most (a window
    found at another period takes a few samples of head or tail), then trimmed of a head or
    tail judged on the part alone (on the record's scale a still stretch beside the rhythm can
    pass for it). Each step is kept only when the part repeats as clearly."""
    from pdmp_cli.core.rhythm.segment import rhythmic_segments

    def clearer(part: Trajectory, than: PeriodChoice) -> PeriodChoice | None:
        try:
            again = resolve_period(part)
        except InputError:
            return None
        clear = (again.confidence or 0.0) >= (than.confidence or 0.0) - SETTLE_SLACK
        return again if again.source == "estimated" and clear else None

    start, end = kept.start_s, kept.start_s + kept.duration_s
    lo, hi = start - demo.start_s, end - demo.start_s
    segments = rhythmic_segments(demo.t_s, demo.q_wxyz, choice.period_s)
    best = max(segments, key=lambda g: min(g.end_s, hi) - max(g.start_s, lo), default=None)
    overlap = 0.0 if best is None else min(best.end_s, hi) - max(best.start_s, lo)
    if (
        best is not None
        and overlap > 0
        and (abs(best.start_s - lo) > 1e-9 or abs(best.end_s - hi) > 1e-9)
    ):
        part, a, b = _crop_window(demo, best.start_s, best.end_s)
        again = clearer(part, choice)
        if again is not None:
            kept, choice, start, end = part, again, a, b
    trimmed, note = keep_steady(kept, choice.period_s)
    if note is not None:
        closer = clearer(trimmed, choice)
        if closer is not None:
            kept, choice = trimmed, closer
            start, end = kept.start_s, kept.start_s + kept.duration_s
    return kept, choice, start, end


def steady_part(
    demo: Trajectory, choice: PeriodChoice
) -> tuple[Trajectory, Message | None, PeriodChoice]:
    """The part of a demonstration a fit at an estimated period keeps (:func:`keep_steady`,
    then :func:`_settled` at the period estimated on it), the note saying so with that period,
    and the period rule's answer on that part (the whole record's when the part alone has no
    clear period). ``pdmp phase`` reports the same window and period."""
    kept, note = keep_steady(demo, choice.period_s)
    if note is None:
        return demo, None, choice
    try:
        choice = resolve_period(kept)
    except InputError:
        return kept, note, choice
    if choice.source == "estimated":
        kept, choice, start, end = _settled(demo, kept, choice)
        note = _kept_note(demo, start, end, (end - start) / choice.period_s, choice.period_s)
    return kept, note, choice


SEARCH_SPLITS = (2, 3, 4, 6, 8, 12, 16)
"""Window lengths the steady-rhythm search tries, as fractions of the record (hop: half one)."""

SEARCH_SAMPLES = 20000
"""The search reads the record decimated to at most this many samples."""

SEARCH_AGREEMENT = 0.03
"""Windows whose periods agree within this fraction are one rhythm."""

SEARCH_SLACK = 0.05
"""Of the parts the search finds, the longest of those within this of the clearest is fitted."""

SEARCH_AROUND = (0.91, 0.94, 0.97, 1.0, 1.03, 1.06, 1.09)
"""Multiples of the whole record's weak estimate that the search also tries (a still head or a
drifting tail pulls that estimate by several percent)."""


def window_periods(demo: Trajectory) -> list[float]:
    """The periods at which windows of a uniformly sampled record repeat clearly, one per
    rhythm: windows of a half to a sixteenth of the record, each half overlapping the next, are
    estimated alone (:func:`~pdmp_cli.core.rhythm.phase.estimate_period`) and count when they hold
    :data:`MIN_CYCLES` cycles at :data:`CLEAR_CONFIDENCE`; periods within
    :data:`SEARCH_AGREEMENT` of one already listed are the same rhythm."""
    from pdmp_cli.core.rhythm.phase import estimate_period

    step = max(1, math.ceil(len(demo) / SEARCH_SAMPLES))
    t, q = demo.t_s[::step], demo.q_wxyz[::step]
    n = len(t)
    periods: list[float] = []
    for split in SEARCH_SPLITS:
        width = n // split
        if width < 64:
            break
        for lo in range(0, n - width + 1, max(1, width // 2)):
            try:
                est = estimate_period(t[lo : lo + width], q[lo : lo + width], min_cycles=MIN_CYCLES)
            except InputError:
                continue
            p = est.period_s
            if (
                est.confidence >= CLEAR_CONFIDENCE
                and all(abs(p - other) > SEARCH_AGREEMENT * other for other in periods)
                and _dips(q[lo : lo + width], p / float(t[1] - t[0]))
            ):
                periods.append(p)
    return periods


SEARCH_DIP = 0.5
"""A window's period counts only when its autocorrelation falls by this much somewhere before
the period and comes back: a smooth motion with no rhythm is alike at any short lag."""


def _dips(q_wxyz: np.ndarray, lag: float) -> bool:
    """Whether the autocorrelation of a uniformly sampled window falls by :data:`SEARCH_DIP`
    below its value at ``lag`` (samples) somewhere between lag 0 and ``lag``."""
    from pdmp_cli.core.rhythm.phase import _autocorrelation, period_signal

    acf = _autocorrelation(period_signal(q_wxyz))
    k = round(lag)
    if not 2 <= k < len(acf):
        return False
    return float(acf[k] - acf[1:k].min()) >= SEARCH_DIP


def _crop_window(demo: Trajectory, start_s: float, end_s: float) -> tuple[Trajectory, float, float]:
    """``demo`` cropped to the samples of ``[start_s, end_s]`` (its ``t_s``), and the shortest
    decimals of recording time (``--start``, ``--end``) that select exactly those samples."""
    from pdmp_cli.core.trajectory import crop

    rec = demo.start_s + demo.t_s
    i = int(np.searchsorted(demo.t_s, start_s - 1e-12))
    j = int(np.searchsorted(demo.t_s, end_s + 1e-12)) - 1
    # (crop has a 1 ns tolerance.)
    start = _short_decimal(rec[i - 1] + 2e-9 if i > 0 else -np.inf, rec[i], toward_lo=False)
    end = _short_decimal(rec[j], rec[j + 1] - 2e-9 if j + 1 < len(rec) else np.inf, toward_lo=True)
    return replace(crop(demo, start, end), notes=list(demo.notes)), start, end


def _searched_part(
    demo: Trajectory, whole: PeriodChoice | None, failure: InputError | None
) -> tuple[Trajectory, Message, PeriodChoice] | None:
    """For a record whose whole repeats weakly (``whole``) or not at all (``failure``): its
    longest rhythmic segment (:func:`~pdmp_cli.core.rhythm.segment.rhythmic_segments`) at any of the
    candidate periods (the whole's estimate and :data:`SEARCH_AROUND` multiples, the periods
    of :func:`window_periods`), estimated alone; with the note saying why and how to override.
    None when no segment of two cycles or more repeats clearly alone, or the segment is
    nearly the whole record."""
    from pdmp_cli.core.rhythm.segment import MIN_SEGMENT_CYCLES, rhythmic_segments

    around = whole.period_s if whole is not None else getattr(failure, "period_s", None)
    candidates = [around * f for f in SEARCH_AROUND] if around else []
    candidates += window_periods(demo)
    parts = []  # (confidence, length, part, start, end, choice)
    for period in candidates:
        if not period * 2.0 <= demo.duration_s:
            continue
        for seg in rhythmic_segments(demo.t_s, demo.q_wxyz, period):
            length = seg.end_s - seg.start_s
            if seg.cycles < MIN_SEGMENT_CYCLES or length >= 0.9 * demo.duration_s:
                continue
            kept, start, end = _crop_window(demo, seg.start_s, seg.end_s)
            try:
                choice = resolve_period(kept)
            except InputError:
                continue
            # Its own estimate must be clear and the period it was found at.
            if (
                choice.source == "estimated"
                and choice.confidence >= CLEAR_CONFIDENCE
                and abs(choice.period_s - period) <= 0.05 * period
            ):
                parts.append((choice.confidence, length, kept, start, end, choice))
    if not parts:
        return None
    clearest = max(p[0] for p in parts)
    _, _, kept, start, end, choice = max(
        (p for p in parts if p[0] >= clearest - SEARCH_SLACK), key=lambda p: p[1]
    )
    # The segment found at a candidate period may keep a little head or tail: cut again at
    # the period estimated on it.
    kept, choice, start, end = _settled(demo, kept, choice)
    if whole is not None:
        why = (
            f"the whole record repeats only at autocorrelation {whole.confidence:.2f} (at "
            f"{whole.period_s:.4g} s)"
        )
    else:
        found_whole = str(failure).removeprefix("no clear period: ").split("; ")[0]
        why = f"the whole record has no clear period ({found_whole})"
    note = Message(
        f"{why}; its steady rhythmic part, {start:.10g}-{end:.10g} s of the recording, repeats "
        f"{choice.cycles:.1f} times at {choice.period_s:.6g} s (confidence "
        f"{choice.confidence:.3f}): fitted alone. {option('start', start)} "
        f"{option('end', end)} chooses a window yourself, {option('period')} a period"
    )
    return kept, note, replace(choice, notes=[])


def period_and_part(
    demo: Trajectory, period: float | None, *, segment: bool
) -> tuple[Trajectory, Message | None, PeriodChoice]:
    """The part of a uniformly sampled demonstration a fit uses, the note naming it (None: all
    of it), and its period: ``period`` when given (``source`` "given"), else the period rule's
    answer on that part. ``segment`` applies the segment rule (to a given period, or to an
    estimated multi-cycle one; a one-closed-cycle demonstration is used whole)."""
    if period is not None:
        period = PERIOD.check(period)
        given = PeriodChoice(period, "given", None, demo.duration_s / period, [])
        if not segment:
            return demo, None, given
        kept, note = keep_steady(demo, period)
        return kept, note, given
    from pdmp_cli.core.rhythm.phase import Undersampled

    try:
        choice = resolve_period(demo)
    except Undersampled:
        raise
    except InputError as exc:
        searched = (
            _quietly(_searched_part, demo, None, exc) if segment and _no_period(exc) else None
        )
        if searched is None:
            raise
        return searched
    if segment and choice.source == "estimated":
        kept, note, kept_choice = steady_part(demo, choice)
        weak = choice.confidence is not None and choice.confidence < CLEAR_CONFIDENCE
        clear = note is not None and (kept_choice.confidence or 0.0) >= CLEAR_CONFIDENCE
        if weak and not clear:  # the segment rule at the weak estimate found no clear part
            searched = _quietly(_searched_part, demo, choice, None)
            if searched is not None:
                return searched
        return kept, note, kept_choice
    return demo, None, choice


def _quietly(search, *args):
    """``search(*args)`` without the warnings of the candidates it reads and drops (the part it
    returns is read again by the fit, warning then)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return search(*args)


def _no_period(exc: InputError) -> bool:
    """Whether the period rule refused for want of a clear period (not for no motion, or a
    period no motion has)."""
    text = str(exc)
    return "no clear period" in text or "is not fitted as one cycle" in text


MAX_GAP_STEPS = 50.0
"""Largest time gap, in median sample steps, inside a demonstration that pdmp fits."""

MAX_REACH_DEG = 350.0
"""Farthest rotation (deg) from the tangent centre, along the sign-continuous path, that pdmp fits
without ``force``. The chart ``Log(q * conj(mu))`` holds every orientation but the antipode
``-mu``, 360 deg along the path from the centre, where ``Log`` jumps; a back-and-forth turn of up
to about 2 x 350 deg, centred on its path (:func:`~pdmp_cli.core.rotations.quaternion.path_mean`),
fits."""

CRANK_DOT = 0.5
"""A crank's sign-continuous quaternion is about ``-q`` one period on: below ``-CRANK_DOT``;
between that and 0 the record does not repeat at the period at all (noise, a wrong period)."""


def revolution_lag_dot(q_wxyz: np.ndarray, samples_per_cycle: float) -> float:
    """Median ``<q(t), q(t + T)>`` of a sign-continuous demonstration one period ``T`` apart
    (``samples_per_cycle`` samples); the last against the first sample when the record is not
    longer than a cycle. About 1 for a cycle that returns, about -1 for full revolutions (a
    crank's sign-continuous quaternion ends each turn at ``-q``)."""
    lag = round(samples_per_cycle)
    n = len(q_wxyz)
    if lag >= n or lag < 1:
        return float(q_wxyz[-1] @ q_wxyz[0])
    return float(stats.median(np.einsum("ij,ij->i", q_wxyz[:-lag], q_wxyz[lag:])))


def reach_problem(
    q_wxyz: np.ndarray,
    mu: np.ndarray,
    samples_per_cycle: float | None = None,
    zeta: np.ndarray | None = None,
) -> str | None:
    """Why the sign-continuous demonstration ``q_wxyz`` (n, 4) cannot be held in the tangent
    space at the centre ``mu`` (4,), or None.

    Two things break it. Full revolutions: the cycle ends at ``-q`` of its start
    (:func:`revolution_lag_dot` < 0 at the period, when ``samples_per_cycle`` is known), so its
    tangent coordinates do not close. And a path that comes farther than :data:`MAX_REACH_DEG`
    from the centre, near ``-mu``, where the chart jumps (a path that winds around S^3, as two
    revolutions or more of a crank do, always does).
    """
    dot = None if samples_per_cycle is None else revolution_lag_dot(q_wxyz, samples_per_cycle)
    if dot is not None and -CRANK_DOT <= dot < 0.0:
        return (
            f"the demonstration does not repeat at the period: one period apart its orientations "
            f"are unrelated (median <q(t), q(t + T)> = {dot:.2f}; a rhythm's is near 1, a "
            "crank's near -1)"
        )
    if dot is not None and dot < 0.0:
        return (
            "the demonstration is a crank turning full revolutions: over one cycle its "
            "sign-continuous quaternion ends at -q of where it started, which neither the "
            "tangent space at one centre (RMP-DMP) nor QP-DMP's spring can hold"
        )
    if zeta is None:
        zeta = quat.log_mu(q_wxyz, mu)
    reach = float(np.degrees(2.0 * np.sqrt(np.max(np.einsum("ij,ij->i", zeta, zeta)))))
    if reach <= MAX_REACH_DEG:
        return None
    wound = float(np.linalg.norm(q_wxyz.mean(axis=0))) <= quat.PATH_MEAN_FLOOR
    why = (
        " (its path winds around the sphere of unit quaternions, as a crank turning full "
        "revolutions does)"
        if wound
        else ""
    )
    return (
        f"the demonstration turns {reach:.0f} deg away from its centre along its path{why}: "
        f"the tangent space at one centre holds up to {MAX_REACH_DEG:.0f} deg (at 360 deg the "
        "path meets the centre's antipode, where Log jumps)"
    )


def resolve_period(demo: Trajectory) -> PeriodChoice:
    """The period of an orientation demonstration given without one: the period rule
    (:mod:`pdmp_cli.core.rhythm.period_rule`, which ``pdmp phase``, ``pdmp fit`` and every method
    apply) on S³, the estimate taken from its quaternions and distances in radians."""
    from pdmp_cli.core.rhythm.phase import estimate_period

    def closure() -> tuple[float, float]:
        gap = float(quat.geodesic_distance(demo.q_wxyz[0], demo.q_wxyz[-1]))
        mean = quat.path_mean(demo.q_wxyz)
        return gap, float(np.max(quat.geodesic_distance(demo.q_wxyz, mean)))

    return choose_period(
        Chart(
            estimate=lambda: estimate_period(demo.t_s, demo.q_wxyz),
            closure=closure,
            span_s=demo.duration_s,
            step_s=demo.median_step_s,
        )
    )
