"""The period rule: the period of a demonstration given without one, for any kind of data.

Every method applies the same rule (docs/recordings.md, "Period rule"), each in its own chart:
an orientation demonstration estimates on its quaternions and measures in radians on S³, an SPD
profile estimates on its whitened tangent coordinates and measures affine-invariant distances.
A :class:`Chart` says what the rule needs of the data; :func:`choose_period` is the rule.

1. Estimate the period (the chart's ``estimate``: spectral peak, checked and refined on the
   autocorrelation; no estimate below :data:`~pdmp_cli.core.rhythm.phase.MIN_CONFIDENCE`).
2. An estimate with at least :data:`MIN_CYCLES` cycles is the period; below
   :data:`CLEAR_CONFIDENCE` a note says so and suggests ``--phase oscillator``.
3. An estimate of fewer cycles is the period when clear (>= :data:`CLEAR_CONFIDENCE`).
4. Otherwise, without multi-cycle evidence, a record that closes on itself (last sample within
   :data:`CLOSED_FRACTION` of its range of the first) is one cycle: period = span + one step
   (a note names a competing short estimate, if any).
5. Otherwise: refused, saying what was found. A spectral peak of :data:`MIN_CYCLES` or more
   cycles that does not repeat clearly enough is never taken as one cycle.

A period above :data:`LONGEST_PERIOD_S` is refused as times read in the wrong unit.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from pdmp_cli.core.errors import InputError, Message, option
from pdmp_cli.core.rhythm.phase import NoClearPeriod, PeriodEstimate, Undersampled

__all__ = [
    "CLEAR_CONFIDENCE",
    "CLOSED_FRACTION",
    "LONGEST_PERIOD_S",
    "MIN_CYCLES",
    "Chart",
    "PeriodChoice",
    "choose_period",
]

CLEAR_CONFIDENCE = 0.8
"""Autocorrelation at the period from which an estimate is called clear (no note)."""

MIN_CYCLES = 3.0
"""Cycles of a spectral peak that are multi-cycle evidence at any confidence above the floor."""

CLOSED_FRACTION = 0.2
"""A record whose last sample is within this fraction of its range (twice its largest distance
from its mean) of its first sample closes on itself: one cycle."""

LONGEST_PERIOD_S = 86400.0
"""A period estimated above a day is no motion's: the times were read in the wrong unit."""


@dataclass(frozen=True)
class PeriodChoice:
    """The period rule's answer for a demonstration given without a period.

    Attributes
    ----------
    period_s : float, seconds
    source : ``"estimated"`` (several cycles) or ``"one-cycle"`` (the record is one closed cycle)
    confidence : float or None, autocorrelation at the period (estimates only)
    cycles : float, cycles the record holds at that period
    notes : list of str, what the user should know (a low confidence, a competing reading)
    """

    period_s: float
    source: str
    confidence: float | None
    cycles: float
    notes: list[str]


@dataclass(frozen=True)
class Chart:
    """What the period rule reads of one demonstration, in the geometry of its data.

    Attributes
    ----------
    estimate : the period estimate of the record (raises
        :class:`~pdmp_cli.core.rhythm.phase.NoClearPeriod` with the best candidate, or
        :class:`~pdmp_cli.core.rhythm.phase.Undersampled`)
    closure : ``(gap, extent)``: the distance from the first sample to the last, and the
        largest distance of a sample from the record's mean (computed only when the rule needs
        them)
    span_s, step_s : the record's duration and its median sample step (s)
    unit : how a distance is written (``"rad"``, ``"(affine-invariant)"``)
    subject, thing : what the record is called in messages (``"demonstration"``, ``"motion"``)
    still : the refusal of a record that does not change
    crop : whether ``--start``/``--end`` can cut the record to one cycle or its steady part
    """

    estimate: Callable[[], PeriodEstimate]
    closure: Callable[[], tuple[float, float]]
    span_s: float
    step_s: float
    unit: str = "rad"
    subject: str = "demonstration"
    thing: str = "motion"
    still: str = "no motion: the orientation is constant, so there is no cycle to learn"
    crop: bool = True


def choose_period(chart: Chart) -> PeriodChoice:
    """The period of a record given without one, by the rule of this module's docstring."""
    choice = _rule(chart)
    if choice.period_s > LONGEST_PERIOD_S:
        raise InputError(
            f"the period would be {choice.period_s:.4g} s ({choice.period_s / 86400.0:.3g} "
            f"days; samples {chart.step_s:.4g} s apart): no {chart.thing}'s, so the times are "
            f"not in the unit they were read in; say it with {option('time_unit')} (ms, us, "
            f"ns) or a header such as t_ns, or give {option('period')}"
        )
    return choice


def _rule(chart: Chart) -> PeriodChoice:
    try:
        est = chart.estimate()
    except Undersampled:
        raise  # no period option helps: the record is too coarse
    except NoClearPeriod as exc:
        est, failure = None, exc
    else:
        failure = None
    if est is not None and (est.cycles >= MIN_CYCLES or est.confidence >= CLEAR_CONFIDENCE):
        notes = [
            Message(
                f"estimated period {est.period_s:.6g} s (confidence {est.confidence:.3f}, "
                f"{est.cycles:.1f} cycles); pass {option('period')} to override"
            )
        ]
        if est.confidence < CLEAR_CONFIDENCE:  # many cycles, not clearly alike
            notes.append(
                Message(
                    f"the cycles repeat with autocorrelation only {est.confidence:.2f} (clear "
                    f"from {CLEAR_CONFIDENCE}): the rhythm drifts or varies; "
                    f"{option('phase', 'oscillator')} follows a drifting rhythm"
                )
            )
        return PeriodChoice(est.period_s, "estimated", est.confidence, est.cycles, notes)
    crop = (
        f", or crop to its steady part with {option('start')}/{option('end')}" if chart.crop else ""
    )
    found = failure.cycles if failure is not None else None
    if found is not None and found >= MIN_CYCLES:
        raise NoClearPeriod(
            f"{failure}; with a spectral peak of {found:.0f} cycles the record is not fitted as "
            f"one cycle: give {option('period')} (or {option('phase', 'oscillator')} for a "
            f"drifting rhythm){crop}",
            failure.period_s,
            failure.confidence,
            failure.cycles,
        )
    gap, extent = chart.closure()
    if extent == 0.0:
        raise InputError(chart.still)
    if est is not None:
        why = (
            f"its best period candidate, {est.period_s:.4g} s, gives {est.cycles:.1f} cycles "
            f"at autocorrelation {est.confidence:.2f}, below {CLEAR_CONFIDENCE} for fewer than "
            f"{MIN_CYCLES:g} cycles"
        )
    else:
        why = str(failure).removeprefix("no clear period: ")
    period = chart.span_s + chart.step_s
    if gap <= CLOSED_FRACTION * 2.0 * extent:
        notes = [
            Message(
                f"fitted as one closed cycle (period = span + one step = {period:.6g} s; it "
                f"closes to {gap:.3g} {chart.unit}); pass {option('period')} to override"
            )
        ]
        if est is not None:
            notes.append(
                Message(
                    f"it might also be {est.cycles:.1f} cycles of {est.period_s:.6g} s "
                    f"(autocorrelation {est.confidence:.2f}); pass "
                    f"{option('period', float(f'{est.period_s:.6g}'))} to fit those"
                )
            )
        return PeriodChoice(period, "one-cycle", None, 1.0, notes)
    best = est if est is not None else failure
    crop = (
        f", or crop one cycle or the rhythmic part with {option('start')}/{option('end')}"
        if chart.crop
        else ""
    )
    raise NoClearPeriod(
        f"no clear period: the {chart.subject} neither repeats nor closes ({why.rstrip('.')}; "
        f"its last sample is {gap:.3g} {chart.unit} from the first, over a {2 * extent:.3g} "
        f"{chart.unit} range); give {option('period')}{crop}",
        getattr(best, "period_s", None),
        getattr(best, "confidence", None),
        getattr(best, "cycles", None),
    )
