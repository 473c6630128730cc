"""The part of a recording a fit keeps: its period (the period rule on S³) and its steady
rhythmic part, searched for when the whole record repeats only weakly."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from pdmp_cli.core.errors import InputError, Message, option
from pdmp_cli.core.options import PERIOD, FitOptions
from pdmp_cli.core.rhythm.period_rule import (
    CLEAR_CONFIDENCE,
    MIN_CYCLES,
    Chart,
    PeriodChoice,
    choose_period,
)
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.core.trajectory import Trajectory

__all__ = ["keep_steady", "period_and_part", "resolve_period", "steady_part", "window_periods"]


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
    demo: Trajectory, options: FitOptions
) -> tuple[Trajectory, Message | None, PeriodChoice]:
    """The part of a uniformly sampled demonstration a fit uses, the note naming it (None: all
    of it), and its period: ``options.period`` when given (``source`` "given"), else the period
    rule's answer on that part. ``options.segment == "auto"`` applies the segment rule (to a
    given period, or to an estimated multi-cycle one; a one-closed-cycle demonstration is used
    whole)."""
    period, segment = options.period, options.segment == "auto"
    if period is not None:
        period = PERIOD.check(period)
        span = demo.duration_s + demo.median_step_s
        notes: list[Message] = []
        if period > span * (1.0 + 1e-9):
            notes.append(
                Message(
                    f"the demonstration ({span:.6g} s with one step) covers "
                    f"{100.0 * span / period:.0f} % of the given {option('period', period)} "
                    "cycle: the rest of the cycle is the smoothing's bridge between its ends, "
                    "not demonstrated; give the period of the rhythm it holds"
                )
            )
        given = PeriodChoice(period, "given", None, demo.duration_s / period, notes)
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
